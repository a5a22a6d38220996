"""A case: the parts of the model composed, plus the initial conditions of the paper's simulations."""

from __future__ import annotations

import math
from collections.abc import Hashable, Sequence
from dataclasses import asdict, dataclass, field, replace

from aeroharvest.model.aerodynamics import (
    AERODYNAMIC_MODELS,
    Aerodynamics,
    PetersAerodynamics,
    QuasiSteadyAerodynamics,
    UnsteadyAerodynamics,
    WagnerApproximation,
)
from aeroharvest.model.aerodynamics.thin_airfoil import ATTACHED_FLOW_PITCH
from aeroharvest.model.forcing import Forcing
from aeroharvest.model.harvester import Harvester
from aeroharvest.model.nonlinearity import StiffnessNonlinearity
from aeroharvest.model.scales import Scales
from aeroharvest.model.structure import Structure
from aeroharvest.validation import ParameterError, check_range, check_real

MECHANICAL_LABELS = ("h", "alpha", "h_dot", "alpha_dot")


@dataclass(frozen=True, kw_only=True)
class InitialConditions:
    """Initial state (dimensionless): displacements, rates, aerodynamic lag states, voltage.

    ``x1, x2`` are the lag states of the unsteady model (:mod:`~aeroharvest.model.aerodynamics.unsteady`)
    and ``v`` the voltage; a state the case does not have must stay 0.

    Parameters
    ----------
    h : float, optional
        Plunge, semichords (positive down).
    alpha : float, optional
        Pitch, radians (positive nose-up).
    h_dot, alpha_dot : float, optional
        Their rates, ``d/dtau``.
    x1, x2 : float, optional
        Lag states of the unsteady model.
    v : float, optional
        Voltage, with a harvester.

    Raises
    ------
    ParameterError
        For a value that is not a finite real number.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> ah.InitialConditions(h=0.1, alpha=0.1).alpha
    0.1
    """

    h: float = 0.0
    alpha: float = 0.0
    h_dot: float = 0.0
    alpha_dot: float = 0.0
    x1: float = 0.0
    x2: float = 0.0
    v: float = 0.0

    def __post_init__(self) -> None:
        for name in self.labels():
            object.__setattr__(self, name, check_real(f"initial.{name}", getattr(self, name)))

    @staticmethod
    def labels() -> tuple[str, ...]:
        """Every state an initial condition can be given for.

        Returns
        -------
        tuple of str
            ``h``, ``alpha``, ``h_dot``, ``alpha_dot``, ``x1``, ``x2``, ``v``.
        """
        return ("h", "alpha", "h_dot", "alpha_dot", "x1", "x2", "v")


@dataclass(frozen=True, kw_only=True)
class Case:
    """The typical section with its aerodynamics, harvester, nonlinearities and initial state.

    The harvester is optional (None: the 2-DOF section), and so are the structural
    nonlinearities beyond the cubic plunge ``delta`` and the initial conditions (default 0).

    Vary a case with :func:`dataclasses.replace` (or :func:`aeroharvest.casefile.with_overrides`).

    Parameters
    ----------
    structure : Structure
        The section, Eq. (1).
    aero : QuasiSteadyAerodynamics, UnsteadyAerodynamics, PetersAerodynamics or TheodorsenAerodynamics
        The aerodynamic model.
    harvester : Harvester or None, optional
        The piezoelectric circuit; None for the 2-DOF section.
    stiffness : StiffnessNonlinearity, optional
        Structural nonlinearities beyond the cubic plunge ``delta``.
    initial : InitialConditions, optional
        Where every simulation starts.
    name : str, optional
        The case's name.
    scales : Scales or None, optional
        The reference quantities of a case described in SI units (an SI case file sets them):
        what turns its dimensionless answers into m/s, Hz, m, V and W. None: a dimensionless case.
    forcing : Forcing or None, optional
        A harmonic plunge force or base acceleration (:mod:`~aeroharvest.model.forcing`), which
        the time-domain analyses integrate; None: the free section.

    Raises
    ------
    ParameterError
        For a part of the wrong type, ``delta`` given twice, or an initial value for a state the case does not have.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> case = ah.Case(
    ...     structure=ah.Structure(beta=2.594, x_alpha=0.25, r_alpha=0.5467, gamma=0.509),
    ...     aero=ah.QuasiSteadyAerodynamics(mu=39.98, a=-0.25),
    ...     harvester=ah.Harvester(kappa=5e-6, lam=0.48e9, eta=3.66e-9),
    ...     initial=ah.InitialConditions(h=0.1),
    ... )
    >>> case.state_labels, case.is_linear
    (('h', 'alpha', 'h_dot', 'alpha_dot', 'v'), True)
    """

    structure: Structure
    aero: Aerodynamics
    harvester: Harvester | None = None
    stiffness: StiffnessNonlinearity = field(default_factory=StiffnessNonlinearity)
    initial: InitialConditions = field(default_factory=InitialConditions)
    name: str = "case"
    scales: Scales | None = None
    forcing: Forcing | None = None

    def __post_init__(self) -> None:
        if self.forcing is not None and not isinstance(self.forcing, Forcing):
            raise ParameterError(
                f"forcing = {self.forcing!r} must be a Forcing or None",
                field="forcing",
                value=self.forcing,
            )
        if self.scales is not None and not isinstance(self.scales, Scales):
            raise ParameterError(
                f"scales = {self.scales!r} must be Scales or None",
                field="scales",
                value=self.scales,
            )
        if not isinstance(self.structure, Structure):
            raise ParameterError(f"structure = {self.structure!r} must be a Structure")
        if not isinstance(self.stiffness, StiffnessNonlinearity):
            raise ParameterError(f"stiffness = {self.stiffness!r} must be a StiffnessNonlinearity")
        if self.structure.delta != 0.0 and self.stiffness.plunge.cubic != 0.0:
            raise ParameterError(
                f"structure.delta = {self.structure.delta!r} and stiffness.plunge.cubic = "
                f"{self.stiffness.plunge.cubic!r} are both given: they are the same coefficient "
                "(the paper's delta is the plunge cubic); give one"
            )
        if not isinstance(self.aero, AERODYNAMIC_MODELS):
            raise ParameterError(f"aero = {self.aero!r} must be an aerodynamic model")
        if self.harvester is not None and not isinstance(self.harvester, Harvester):
            raise ParameterError(f"harvester = {self.harvester!r} must be a Harvester or None")
        present = set(self.state_labels)
        for name in InitialConditions.labels():
            value = getattr(self.initial, name)
            if name not in present and value != 0.0:
                raise ParameterError(
                    f"initial.{name} = {value!r} is given, but this case has no state {name!r} "
                    f"(its states are {', '.join(self.state_labels)})"
                )

    @property
    def state_labels(self) -> tuple[str, ...]:
        """The state layout, named once: mechanical, aerodynamic lag, electrical.

        Returns
        -------
        tuple of str
            ``h, alpha, h_dot, alpha_dot``, then the lag states, then ``v``.
        """
        labels = MECHANICAL_LABELS + tuple(self.aero.state_labels)
        if self.harvester is not None:
            labels += tuple(self.harvester.state_labels)
        return labels

    @property
    def is_linear(self) -> bool:
        """Whether the section has no structural nonlinearity (``delta = 0``, no stiffness terms).

        Returns
        -------
        bool
            True for the linear section.
        """
        return self.structure.delta == 0.0 and self.stiffness.is_linear

    def with_scales(self, scales: Scales | None) -> Case:
        """The same case with the reference quantities ``scales`` (None: dimensionless).

        Parameters
        ----------
        scales : Scales or None
            The reference quantities.

        Returns
        -------
        Case
            A new case; the physics (every group of Eq. (1)) is unchanged.
        """
        return replace(self, scales=scales)

    def to_dict(self) -> dict:
        """The case as the nested dictionary of a case file.

        Returns
        -------
        dict
            One table per part, as a case file holds them.
        """
        aero = {"model": self.aero.model_name, "mu": self.aero.mu, "a": self.aero.a}
        if self.aero.max_pitch != ATTACHED_FLOW_PITCH:  # the default is not written out
            aero["max_pitch"] = self.aero.max_pitch
        if isinstance(self.aero, QuasiSteadyAerodynamics):
            aero["chord"] = self.aero.chord
            aero["extra_pitch_damping"] = self.aero.extra_pitch_damping
        elif isinstance(self.aero, PetersAerodynamics):
            aero["states"] = self.aero.states
        elif (
            isinstance(self.aero, UnsteadyAerodynamics)
            and self.aero.wagner != WagnerApproximation()
        ):
            aero |= {f"wagner_{k}": v for k, v in asdict(self.aero.wagner).items()}
        out: dict = {"name": self.name, "structure": asdict(self.structure), "aero": aero}
        if self.harvester is not None:
            out["harvester"] = asdict(self.harvester)
        stiffness = {
            dof: {k: getattr(part, k) for k in part.keys() if getattr(part, k) != 0.0}
            for dof in ("plunge", "pitch")
            for part in [getattr(self.stiffness, dof)]
        }
        stiffness = {dof: keys for dof, keys in stiffness.items() if keys}
        if stiffness:
            out["stiffness"] = stiffness
        # Peters' inflow states always start at 0 (the indicial start): no initial key.
        given = InitialConditions.labels()
        out["initial"] = {k: getattr(self.initial, k) for k in self.state_labels if k in given}
        if self.forcing is not None:
            out["forcing"] = asdict(self.forcing)
        out["reading"] = self.aero.reading
        if self.scales is not None:
            out["scales"] = self.scales.to_dict()
        return out


@dataclass(frozen=True, kw_only=True)
class DimensionalSection:
    """The paper's dimensional list, converted to the dimensionless groups.

    Parameters
    ----------
    rho : float
        Air density, kg/m^3.
    b : float
        Semichord, m.
    m : float
        Wing mass per unit span, kg/m.
    omega_h : float
        Uncoupled plunge frequency, rad/s (sets the speed scale ``U = U_bar omega_h b``).
    x_f : float
        Flexural axis from the leading edge, m.
    c : float
        Chord, m (``2 b`` in the canonical reading; the paper's list prints ``b/2``).

    Raises
    ------
    ParameterError
        For a non-positive ``rho``, ``b``, ``m``, ``omega_h`` or ``c``.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> section = ah.DimensionalSection(rho=1.225, b=0.1, m=1.5, omega_h=20.0, x_f=0.075, c=0.2)
    >>> round(section.mu, 3), round(section.a, 6)
    (38.977, -0.25)
    >>> section.dimensionless_speed(40.0), section.dimensional_speed(2.0)
    (20.0, 4.0)
    """

    rho: float
    b: float
    m: float
    omega_h: float
    x_f: float
    c: float

    def __post_init__(self) -> None:
        for name in ("rho", "b", "m", "omega_h", "c"):
            object.__setattr__(
                self, name, check_range(f"dimensional.{name}", getattr(self, name), above=0.0)
            )
        object.__setattr__(self, "x_f", check_real("dimensional.x_f", self.x_f))

    @property
    def mu(self) -> float:
        """Mass ratio ``m / (pi rho b^2)``.

        Returns
        -------
        float
            ``m / (pi rho b^2)``.
        """
        return self.m / (math.pi * self.rho * self.b**2)

    @property
    def a(self) -> float:
        """Elastic axis in semichords aft of mid-chord, ``x_f/b - 1``.

        Returns
        -------
        float
            ``x_f/b - 1``.
        """
        return self.x_f / self.b - 1.0

    def quasi_steady(self) -> QuasiSteadyAerodynamics:
        """Quasi-steady aerodynamics with this section's ``mu``, ``a`` and chord.

        Returns
        -------
        QuasiSteadyAerodynamics
            With ``chord = c/b``.
        """
        return QuasiSteadyAerodynamics(mu=self.mu, a=self.a, chord=self.c / self.b)

    def unsteady(self) -> UnsteadyAerodynamics:
        """Unsteady aerodynamics with this section's ``mu`` and ``a`` (chord is ``2b`` there).

        Returns
        -------
        UnsteadyAerodynamics
            With R.T. Jones' Wagner approximation.
        """
        return UnsteadyAerodynamics(mu=self.mu, a=self.a)

    @property
    def scales(self) -> Scales:
        """The reference quantities of this section, per metre of span.

        Its speed, time and power scales, and the conversions of
        :class:`~aeroharvest.model.scales.Scales`.

        Returns
        -------
        Scales
            ``b``, ``m`` and ``omega_h``.
        """
        return Scales(b=self.b, mass=self.m, omega_h=self.omega_h)

    def dimensionless_speed(self, speed: float) -> float:
        """``U / (omega_h b)`` for a speed in m/s (:meth:`Scales.dimensionless_speed`).

        Parameters
        ----------
        speed : float
            Speed, m/s.

        Returns
        -------
        float
            ``U / (omega_h b)``.
        """
        return self.scales.dimensionless_speed(speed)

    def dimensional_speed(self, speed: float) -> float:
        """Speed in m/s for a dimensionless ``U_bar`` (:meth:`Scales.dimensional_speed`).

        Parameters
        ----------
        speed : float
            ``U / (omega_h b)``.

        Returns
        -------
        float
            Speed, m/s.
        """
        return self.scales.dimensional_speed(speed)


def check_case(case: object, field: str = "case") -> Case:
    """``case`` itself, if it is a :class:`Case`; the analyses take cases, not names.

    Parameters
    ----------
    case : object
        What was given as a case.
    field : str, optional
        Its name, in the message.

    Returns
    -------
    Case
        The case.

    Raises
    ------
    ParameterError
        If ``case`` is not a :class:`Case` (a name or a file is loaded by
        :func:`aeroharvest.load_case`, and by the functions of the ``aeroharvest`` namespace).
    """
    if not isinstance(case, Case):
        raise ParameterError(
            f"{field} = {case!r} must be a Case: load a case file or a preset with "
            "aeroharvest.load_case (the functions of the aeroharvest namespace take names too)",
            field=field,
            value=case,
        )
    return case


def distinct(items: Sequence[Hashable]) -> tuple[list, list[int]]:
    """The distinct ``items`` (by equality) and each item's position among them.

    Objects are looked up by identity before they are hashed: a sweep repeats one (frozen,
    deeply nested, so slow to hash) model object at many speeds.

    Parameters
    ----------
    items : sequence of hashable
        Cases, or any frozen model objects.

    Returns
    -------
    uniques : list
        The distinct items, in first-seen order.
    positions : list of int
        For each item, the index of its equal in ``uniques``.
    """
    by_id: dict[int, int] = {}  # the items hold their objects alive: ids are not reused here
    by_value: dict[Hashable, int] = {}
    uniques: list = []
    index = []
    for item in items:
        found = by_id.get(id(item))
        if found is None:
            found = by_value.setdefault(item, len(uniques))
            if found == len(uniques):
                uniques.append(item)
            by_id[id(item)] = found
        index.append(found)
    return uniques, index
