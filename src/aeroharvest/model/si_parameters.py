"""The parameters an analysis can vary in an SI case, and how each maps to its group of Eq. (1).

A continuation (``branch --param``, ``hopf``, ``boundary``) or a sweep (``--vary``) of an SI case
varies an SI key in its own unit: :func:`si_parameter` says which group it sets and by what factor
(``harvester.R`` sets ``lambda = R m omega_h^3 b^2 / V_r^2``), and :class:`SIParameter` checks a
value against the key's range. Only keys that set one group in proportion can be varied.
"""

from __future__ import annotations

import dataclasses
import math

from aeroharvest.model.case import Case
from aeroharvest.model.si import (
    ANY_REAL,
    NON_NEGATIVE,
    POLYNOMIAL_POWERS,
    POSITIVE,
    SEMICHORDS,
    SI_SCHEMA,
)
from aeroharvest.validation import ParameterError, check_range, check_real


@dataclasses.dataclass(frozen=True)
class SIParameter:
    """A parameter of an SI case that an analysis varies, and how it maps to its group.

    Parameters
    ----------
    si_key : str
        The key as the SI case names it (``harvester.R``; ``speed``).
    key : str
        The key of the dimensionless case it sets (``harvester.lam``; ``speed``).
    factor : float
        ``dimensionless value = factor * SI value``.
    unit : str
        The SI unit of the values.
    bound : str, optional
        The key's range (``"> 0"``, ``">= 0"``, ``"-1 to 1"`` or ``"any"``), checked by
        :meth:`check`.
    least : float or None, optional
        The least value allowed, where it depends on the case (``m_plunge >= m_wing``).
    """

    si_key: str
    key: str
    factor: float
    unit: str
    bound: str = ANY_REAL
    least: float | None = None

    def check(self, value: float, flag: str = "") -> float:
        """``value`` (SI), if the key's range allows it; a ParameterError naming the key, the
        value in its unit and what is allowed otherwise.

        Parameters
        ----------
        value : float
            In :attr:`unit`.
        flag : str, optional
            The option that gave it, named in the message.

        Returns
        -------
        float
            ``value``.
        """
        name = f"{flag} {self.si_key}".strip()
        meaning = self.unit if self.unit != "1" else ""
        if self.least is not None:
            return check_range(name, value, at_least=self.least, meaning="kg (>= m_wing)")
        if self.bound == POSITIVE:
            return check_range(name, value, above=0.0, meaning=meaning)
        if self.bound == NON_NEGATIVE:
            return check_range(name, value, at_least=0.0, meaning=meaning)
        if self.bound == SEMICHORDS:
            return check_range(name, value, above=-1.0, below=1.0, meaning=meaning)
        return check_real(name, value)

    def dimensionless(self, value: float) -> float:
        """The group's value for an SI ``value``.

        Parameters
        ----------
        value : float
            In :attr:`unit`.

        Returns
        -------
        float
            ``factor * value``.
        """
        return self.factor * value

    def si(self, value: float) -> float:
        """The SI value for a value of the group.

        Parameters
        ----------
        value : float
            The group's value.

        Returns
        -------
        float
            ``value / factor``, in :attr:`unit`.
        """
        return value / self.factor


def si_parameter(case: Case, si_key: str) -> SIParameter:
    """How the SI key ``si_key`` of an SI case maps to one group, for an analysis that varies it.

    Only keys that set one group in proportion (``harvester.R`` sets ``lambda``, ``structure.c_h``
    sets ``zeta_h``, a spring coefficient its relative coefficient, ``speed`` the speed) can be
    varied: the others (``k_h``, ``m_wing``, ``b``, ``I_alpha``, ``span``, ``rho``, ...) change
    several groups, or the scales, at once.

    Parameters
    ----------
    case : Case
        An SI case (with ``scales``).
    si_key : str
        ``speed`` or an SI key.

    Returns
    -------
    SIParameter
        The dimensionless key and the factor.

    Raises
    ------
    ParameterError
        For a key that cannot be varied alone, or a case without scales.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> case = ah.load_case("seed-quasi-steady").with_scales(ah.Scales(b=0.5, mass=2.0, omega_h=10.0))
    >>> p = ah.si_parameter(case, "harvester.R")
    >>> p.key, p.factor, p.unit
    ('harvester.lam', 500.0, 'ohm')
    """
    scales = case.scales
    if scales is None:
        raise ParameterError(f"case {case.name!r} is not an SI case", field="case")
    b, m, omega, volt = scales.b, scales.mass, scales.omega_h, scales.voltage
    k_h = m * omega**2
    k_alpha = case.structure.gamma**2 * case.structure.r_alpha**2 * m * b**2 * omega**2
    plunge_cubic = "structure.delta" if case.stiffness.plunge.cubic == 0.0 else None
    table: dict[str, tuple[str, float]] = {
        "speed": ("speed", 1.0 / scales.speed),
        "harvester.R": ("harvester.lam", m * omega**3 * b**2 / volt**2),
        "harvester.theta": ("harvester.kappa", volt / (k_h * b)),
        "harvester.C_p": ("harvester.eta", volt**2 / (k_h * b**2)),
        "structure.c_h": ("structure.zeta_h", 1.0 / (m * omega)),
        "structure.c_alpha": ("structure.zeta_alpha", 1.0 / (m * b**2 * omega)),
        "structure.m_plunge": ("structure.beta", 1.0 / m),
        "structure.S_alpha": ("structure.x_alpha", 1.0 / (m * b)),
        "structure.x_alpha": ("structure.x_alpha", 1.0),
        "structure.a": ("aero.a", 1.0),
    }
    for name, n in POLYNOMIAL_POWERS.items():
        key = f"stiffness.plunge.{name}"
        group = plunge_cubic if name == "cubic" and plunge_cubic else key
        table[key] = (group, b ** (n - 1) / k_h)
        table[f"stiffness.pitch.{name}"] = (f"stiffness.pitch.{name}", 1.0 / k_alpha)
    for name in ("freeplay", "preload"):
        table[f"stiffness.plunge.{name}"] = (f"stiffness.plunge.{name}", 1.0 / b)
        table[f"stiffness.pitch.{name}"] = (f"stiffness.pitch.{name}", 1.0)
    initial = {"h": 1.0 / b, "alpha": 1.0, "h_dot": 1.0 / (omega * b), "alpha_dot": 1.0 / omega}
    initial |= {"v": 1.0 / volt, "x1": 1.0, "x2": 1.0}
    table |= {f"initial.{k}": (f"initial.{k}", f) for k, f in initial.items()}
    table["aero.max_pitch"] = ("aero.max_pitch", 1.0)
    table["forcing.frequency"] = ("forcing.frequency", 2.0 * math.pi / omega)  # Hz
    table["forcing.plunge_force"] = ("forcing.plunge_force", 1.0 / (k_h * b))
    table["forcing.base_acceleration"] = ("forcing.base_acceleration", 1.0 / (omega**2 * b))
    if si_key not in table:
        section, _, name = si_key.rpartition(".")
        why = (
            "it changes several groups (or the scales) at once"
            if name in SI_SCHEMA.get(section, {})
            else "it is not a key of an SI case"
        )
        raise ParameterError(
            f"{si_key} cannot be varied alone in an SI case: {why}; keys that can: "
            + ", ".join(sorted(table)),
            field="parameter",
            value=si_key,
            allowed=tuple(sorted(table)),
        )
    key, factor = table[si_key]
    section, _, name = si_key.rpartition(".")
    spec = None if si_key == "speed" else SI_SCHEMA[section][name]
    unit = "m/s" if spec is None else spec.unit or "1"
    bound = NON_NEGATIVE if spec is None else spec.bound
    least = m if si_key == "structure.m_plunge" else None  # all that plunges, the wing included
    return SIParameter(si_key=si_key, key=key, factor=factor, unit=unit, bound=bound, least=least)
