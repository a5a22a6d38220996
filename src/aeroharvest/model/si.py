"""Cases described in SI units: the physical keys, and their conversion to Eq. (1)'s groups.

A case file with ``units = "SI"`` at its top holds the rig as it is built (schema
:data:`SI_SCHEMA`); :func:`case_from_si` turns it into the dimensionless :class:`Case` every
analysis works on, with its :class:`~aeroharvest.model.scales.Scales` to bring the answers back
in SI, and :func:`si_from_case` is the inverse. The dimensional equations (masses, springs,
dampers and loads of the whole span ``span``; ``m`` the wing's mass ``m_wing``, ``m_T`` the
plunging mass ``m_plunge``)::

    m_T h.. + S_alpha alpha.. + c_h h. + k_h h + k_2 h^2 + k_3 h^3 + k_5 h^5 - theta V = -L
    S_alpha h.. + I_alpha alpha.. + c_alpha alpha. + k_alpha alpha + K_2 alpha^2 + ... = M
    C_p V. + V / R + theta h. = 0

divided by ``m omega_h^2 b``, ``m omega_h^2 b^2`` and ``m omega_h^3 b^2 / V_r`` (time
``tau = omega_h t``, ``h = b h_bar``, ``V = V_r v_bar``) give Eq. (1) with::

    omega_h^2 = k_h / m        beta = m_T / m            x_alpha = S_alpha / (m b)
    r_alpha^2 = I_alpha / (m b^2)                        gamma^2 = k_alpha / (I_alpha omega_h^2)
    zeta_h = c_h / (m omega_h) zeta_alpha = c_alpha / (m b^2 omega_h)
    d_n = k_n b^(n-1) / k_h    (plunge; d_3 is the paper's delta)   b_n = K_n / k_alpha (pitch)
    mu = m / (span pi rho b^2)
    kappa = theta V_r / (k_h b)   eta = C_p V_r^2 / (k_h b^2)   lambda = R k_h omega_h b^2 / V_r^2

and, for ``[forcing]`` (:mod:`~aeroharvest.model.forcing`)::

    frequency = 2 pi f / omega_h    plunge_force = F / (m omega_h^2 b)
    base_acceleration = a / (omega_h^2 b)

with ``V_r`` = 1 V. Freeplay and preload are in m (plunge, ``/ b``) and rad (pitch); initial
values in m, rad, m/s, rad/s and V (the aerodynamic lag states ``x1, x2`` stay dimensionless).
Every value may be a number in the key's SI unit or a string with its unit (``"12.5 cm"``,
``"1.8 kN/m"``, ``"100 nF"``), read by :mod:`aeroharvest.model.quantity`.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

from aeroharvest.model.case import Case
from aeroharvest.model.keys import SCHEMA, case_from_table
from aeroharvest.model.quantity import in_unit
from aeroharvest.model.scales import VOLTAGE_SCALE, Scales
from aeroharvest.validation import ParameterError, check_range, check_real

#: What an SI case file's top says: ``units = "SI"``; ``"dimensionless"`` is the default.
UNIT_SYSTEMS = ("dimensionless", "SI")

#: The ranges of SI keys (:attr:`SIKey.bound`).
POSITIVE, NON_NEGATIVE, ANY_REAL, SEMICHORDS = "> 0", ">= 0", "any", "-1 to 1"


@dataclasses.dataclass(frozen=True)
class SIKey:
    """One key of an SI case file: its unit, what it is, its default and its range.

    Parameters
    ----------
    unit : str
        The SI unit of the value as a number (pint's spelling; ``""`` for a pure number).
    meaning : str
        What the key is, in words.
    default : float or None, optional
        None: the key is required.
    bound : str, optional
        ``"> 0"``, ``">= 0"`` or ``"any"``.
    """

    unit: str
    meaning: str
    default: float | None = None
    bound: str = POSITIVE


#: The polynomial springs' keys and powers.
POLYNOMIAL_POWERS = {"quadratic": 2, "cubic": 3, "quintic": 5}


def _stiffness_keys(force: str, coordinate: str, length: str) -> Mapping[str, SIKey]:
    keys = {
        name: SIKey(
            f"{force}/{coordinate}^{n}", f"{name} spring, {force}/{coordinate}^{n}", 0.0, ANY_REAL
        )
        for name, n in POLYNOMIAL_POWERS.items()
    }
    keys["freeplay"] = SIKey(length, f"half-gap of freeplay, {length}", 0.0, NON_NEGATIVE)
    keys["preload"] = SIKey(length, f"offset of the freeplay gap, {length}", 0.0, ANY_REAL)
    return MappingProxyType(keys)


#: Every section of an SI case file and its numeric keys. ``aero`` also takes ``model`` and the
#: dimensionless keys of the model (``chord``, ``extra_pitch_damping``, ``wagner_*``, ``states``,
#: ``max_pitch`` in rad), as a dimensionless case file does; ``x_alpha`` and ``S_alpha`` are
#: alternatives (give one).
SI_SCHEMA: Mapping[str, Mapping[str, SIKey]] = MappingProxyType(
    {
        "structure": MappingProxyType(
            {
                "b": SIKey("m", "semichord, m"),
                "a": SIKey("", "elastic axis, semichords aft of mid-chord", None, SEMICHORDS),
                "span": SIKey("m", "span, m", 1.0),
                "m_wing": SIKey("kg", "mass of the pitching wing, kg"),
                "m_plunge": SIKey("kg", "mass of all that plunges (wing and mount), kg"),
                "x_alpha": SIKey(
                    "", "centre of mass aft of the elastic axis, semichords", None, ANY_REAL
                ),
                "S_alpha": SIKey(
                    "kg*m", "static moment about the elastic axis, kg m", None, ANY_REAL
                ),
                "I_alpha": SIKey("kg*m^2", "moment of inertia about the elastic axis, kg m^2"),
                "k_h": SIKey("N/m", "plunge stiffness, N/m"),
                "k_alpha": SIKey("N*m/rad", "pitch stiffness, N m/rad"),
                "c_h": SIKey("N*s/m", "plunge damping, N s/m", 0.0, NON_NEGATIVE),
                "c_alpha": SIKey("N*m*s/rad", "pitch damping, N m s/rad", 0.0, NON_NEGATIVE),
            }
        ),
        "stiffness.plunge": _stiffness_keys("N", "m", "m"),
        "stiffness.pitch": _stiffness_keys("N*m", "rad", "rad"),
        "aero": MappingProxyType(
            {
                "rho": SIKey("kg/m^3", "air density, kg/m^3"),
                "max_pitch": SIKey("rad", "largest pitch of attached flow, rad", None, POSITIVE),
            }
        ),
        "harvester": MappingProxyType(
            {
                "theta": SIKey("N/V", "electromechanical coupling, N/V", None, NON_NEGATIVE),
                "C_p": SIKey("F", "capacitance of the transducer, F"),
                "R": SIKey("ohm", "load resistance, ohm"),
            }
        ),
        "initial": MappingProxyType(
            {
                "h": SIKey("m", "plunge, m (positive down)", 0.0, ANY_REAL),
                "alpha": SIKey("rad", "pitch, rad (positive nose-up)", 0.0, ANY_REAL),
                "h_dot": SIKey("m/s", "plunge rate, m/s", 0.0, ANY_REAL),
                "alpha_dot": SIKey("rad/s", "pitch rate, rad/s", 0.0, ANY_REAL),
                "x1": SIKey("", "first aerodynamic lag state (dimensionless)", 0.0, ANY_REAL),
                "x2": SIKey("", "second aerodynamic lag state (dimensionless)", 0.0, ANY_REAL),
                "v": SIKey("V", "voltage, V", 0.0, ANY_REAL),
            }
        ),
        "forcing": MappingProxyType(
            {
                "frequency": SIKey("Hz", "forcing frequency, Hz"),
                "plunge_force": SIKey("N", "amplitude of the plunge force, N", 0.0, ANY_REAL),
                "base_acceleration": SIKey(
                    "m/s^2", "amplitude of the mount's acceleration, m/s^2", 0.0, ANY_REAL
                ),
            }
        ),
    }
)
#: The ``aero`` keys an SI case takes as a dimensionless case does (``mu`` and ``a`` are made).
PASSED_AERO = tuple(k for k in SCHEMA["aero"] if k not in ("mu", "a", "max_pitch"))
#: Where ``a`` and ``max_pitch`` go; every other SI key has a section of the same name.
_SECTIONS = (
    "structure",
    "stiffness.plunge",
    "stiffness.pitch",
    "aero",
    "harvester",
    "initial",
    "forcing",
)
#: The sections an SI case may leave out altogether.
_OPTIONAL = ("harvester", "forcing")


def _number(key: str, value: object, spec: SIKey, source: str) -> float:
    """``value`` (a number in ``spec.unit`` or a string with a unit) as a float in ``spec.unit``,
    checked against the key's range."""
    if isinstance(value, str):
        value = in_unit(key, value, spec.unit, source)
    where = f"{source}: " if source else ""
    try:
        number = check_real(key, value)
        if spec.bound == POSITIVE:
            return check_range(key, number, above=0.0, meaning=spec.meaning)
        if spec.bound == NON_NEGATIVE:
            return check_range(key, number, at_least=0.0, meaning=spec.meaning)
        if spec.bound == SEMICHORDS:
            return check_range(key, number, above=-1.0, below=1.0, meaning=spec.meaning)
    except ParameterError as exc:
        raise ParameterError(f"{where}{exc}", field=key, value=value) from None
    return number


def _section(table: Mapping, section: str) -> Mapping:
    node: Any = table
    for part in section.split("."):
        node = node.get(part, {}) if isinstance(node, Mapping) else {}
    if not isinstance(node, Mapping):
        raise ParameterError(f"[{section}] must be a table of keys, not {node!r}")
    return node


def _values(table: Mapping, source: str) -> dict[str, dict[str, Any]]:
    """Every section's keys checked against :data:`SI_SCHEMA` and converted to floats in SI;
    defaults filled in, required keys demanded (``m_plunge``, ``x_alpha``/``S_alpha`` apart)."""
    where = f"{source}: " if source else ""
    for key in table:
        if key not in ("units", "name", *{s.split(".")[0] for s in _SECTIONS}):
            raise ParameterError(
                f"{where}unknown section or key {key!r} of an SI case; allowed are "
                f"{', '.join('[' + s + ']' for s in _SECTIONS)}, units and name"
            )
    for section in ("structure", "aero"):
        if section not in table:
            raise ParameterError(f"{where}the required section [{section}] is missing")
    stiffness = table.get("stiffness", {})
    for dof in stiffness if isinstance(stiffness, Mapping) else ():
        if dof not in ("plunge", "pitch"):
            raise ParameterError(
                f"{where}unknown section [stiffness.{dof}]; allowed are [stiffness.plunge], "
                "[stiffness.pitch]"
            )
    out: dict[str, dict[str, Any]] = {}
    for section in _SECTIONS:
        if section in _OPTIONAL and section not in table:
            continue
        given = _section(table, section)
        specs = SI_SCHEMA[section]
        allowed = tuple(specs) + (PASSED_AERO if section == "aero" else ())
        values: dict[str, Any] = {}
        for key, value in given.items():
            if key not in allowed:
                hint = ""
                if section == "aero" and key in ("mu", "a"):
                    hint = (
                        ": an SI case makes mu from m_wing, span, rho and b, and takes a in "
                        "[structure]"
                    )
                raise ParameterError(
                    f"{where}unknown key {section}.{key} = {value!r} of an SI case{hint}; "
                    f"allowed keys in [{section}] are {', '.join(allowed)}",
                    field=f"{section}.{key}",
                    value=value,
                    allowed=allowed,
                )
            spec = specs.get(key)
            values[key] = (
                value if spec is None else _number(f"{section}.{key}", value, spec, source)
            )
        for key, spec in specs.items():
            if key in values or key in ("m_plunge", "x_alpha", "S_alpha", "max_pitch"):
                continue
            if spec.default is None:
                raise ParameterError(
                    f"{where}the required key {section}.{key} ({spec.meaning}) is missing",
                    field=f"{section}.{key}",
                )
            values[key] = spec.default
        out[section] = values
    return out


def _structure(values: Mapping[str, Any], where: str) -> tuple[dict, float, float]:
    """The groups of ``[structure]``, with ``m`` and ``omega_h``."""
    m, b, k_h = values["m_wing"], values["b"], values["k_h"]
    m_plunge = values.get("m_plunge", m)
    if m_plunge < m:
        raise ParameterError(
            f"{where}structure.m_plunge = {m_plunge!r} kg is less than structure.m_wing = {m!r} "
            "kg: m_plunge is all that plunges, the wing included",
            field="structure.m_plunge",
            value=m_plunge,
        )
    if ("x_alpha" in values) == ("S_alpha" in values):
        raise ParameterError(
            f"{where}give one of structure.x_alpha (semichords) and structure.S_alpha (kg m): "
            f"{'both are' if 'x_alpha' in values else 'neither is'} given",
            field="structure.x_alpha",
        )
    omega_h = math.sqrt(k_h / m)
    x_alpha = values["x_alpha"] if "x_alpha" in values else values["S_alpha"] / (m * b)
    s_alpha = x_alpha * m * b
    if s_alpha**2 >= m_plunge * values["I_alpha"]:
        raise ParameterError(
            f"{where}the mass matrix is singular or indefinite: S_alpha^2 = {s_alpha**2:g} kg^2 m^2 "
            f"(S_alpha = x_alpha m_wing b = {s_alpha:g} kg m) must be less than m_plunge I_alpha = "
            f"{m_plunge * values['I_alpha']:g} kg^2 m^2: lower x_alpha (or S_alpha), or raise "
            "I_alpha or m_plunge",
            field="structure.x_alpha" if "x_alpha" in values else "structure.S_alpha",
            value=x_alpha if "x_alpha" in values else values["S_alpha"],
        )
    groups = {
        "beta": m_plunge / m,
        "x_alpha": x_alpha,
        "r_alpha": math.sqrt(values["I_alpha"] / (m * b**2)),
        "gamma": math.sqrt(values["k_alpha"] / (values["I_alpha"] * omega_h**2)),
        "zeta_h": values["c_h"] / (m * omega_h),
        "zeta_alpha": values["c_alpha"] / (m * b**2 * omega_h),
    }
    return groups, m, omega_h


def case_from_si(table: Mapping, source: str = "case") -> Case:
    """The dimensionless :class:`Case` of an SI case file's table, with its :class:`Scales`.

    Parameters
    ----------
    table : mapping
        The nested dictionary of an SI case file (schema :data:`SI_SCHEMA`; ``units`` may be
        there or not).
    source : str, optional
        Where the table came from, named in error messages.

    Returns
    -------
    Case
        The case in Eq. (1)'s groups (formulas in the module docstring), its ``scales`` set.

    Raises
    ------
    ParameterError
        For an unknown key, a wrong unit, a missing key or a value out of range (naming the key),
        or groups the model refuses (said with the SI keys they came from).

    See Also
    --------
    si_from_case : The inverse.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> table = {
    ...     "structure": {"b": 0.125, "a": -0.4, "m_wing": 2.4, "x_alpha": 0.2,
    ...                   "I_alpha": 0.0084, "k_h": 1800.0, "k_alpha": 5.2},
    ...     "aero": {"model": "unsteady", "rho": 1.225},
    ... }
    >>> case = ah.case_from_si(table)
    >>> round(case.scales.omega_h, 6), round(case.structure.gamma, 6), round(case.aero.mu, 4)
    (27.386128, 0.908514, 39.9122)
    """
    where = f"{source}: " if source else ""
    values = _values(table, source)
    structure, m, omega_h = _structure(values["structure"], where)
    b, k_h, k_alpha = (values["structure"][k] for k in ("b", "k_h", "k_alpha"))
    span, volt = values["structure"]["span"], VOLTAGE_SCALE
    plunge = {
        name: values["stiffness.plunge"][name] * b ** (n - 1) / k_h
        for name, n in POLYNOMIAL_POWERS.items()
    }
    structure["delta"] = plunge.pop("cubic")  # the paper's delta
    plunge |= {k: values["stiffness.plunge"][k] / b for k in ("freeplay", "preload")}
    pitch = {name: values["stiffness.pitch"][name] / k_alpha for name in POLYNOMIAL_POWERS}
    pitch |= {k: values["stiffness.pitch"][k] for k in ("freeplay", "preload")}
    aero = {k: v for k, v in values["aero"].items() if k != "rho"}
    aero |= {
        "mu": m / (span * math.pi * values["aero"]["rho"] * b**2),
        "a": values["structure"]["a"],
    }
    initial = dict(values["initial"])
    initial["h"] /= b
    initial["h_dot"] /= omega_h * b
    initial["alpha_dot"] /= omega_h
    initial["v"] /= volt
    dimensionless: dict[str, Any] = {
        "name": table.get("name", "case"),
        "structure": structure,
        "aero": aero,
        "stiffness": {
            dof: {k: v for k, v in keys.items() if v != 0.0}
            for dof, keys in (("plunge", plunge), ("pitch", pitch))
        },
        "initial": {k: v for k, v in initial.items() if v != 0.0},
    }
    if "harvester" in values:
        theta, c_p, r = (values["harvester"][k] for k in ("theta", "C_p", "R"))
        dimensionless["harvester"] = {
            "kappa": theta * volt / (k_h * b),
            "eta": c_p * volt**2 / (k_h * b**2),
            "lam": r * k_h * omega_h * b**2 / volt**2,
        }
    if "forcing" in values:
        forcing = values["forcing"]
        dimensionless["forcing"] = {
            "frequency": 2.0 * math.pi * forcing["frequency"] / omega_h,
            "plunge_force": forcing["plunge_force"] / (m * omega_h**2 * b),
            "base_acceleration": forcing["base_acceleration"] / (omega_h**2 * b),
        }
    try:
        case = case_from_table(dimensionless, source)
    except ParameterError as exc:
        raise ParameterError(
            f"{exc} (a group of Eq. (1) made from this SI case's keys: the formulas are in "
            "aeroharvest.model.si and the case-file reference)",
            field=exc.field,
            value=exc.value,
        ) from None
    source = json.dumps({**table, "units": "SI", "name": case.name}, default=str)
    scales = Scales(b=b, mass=m, omega_h=omega_h, span=span, voltage=volt, source=source)
    return dataclasses.replace(case, scales=scales)


def si_from_case(case: Case) -> dict:
    """The SI case file's table of a case with :class:`Scales` (inverse of :func:`case_from_si`).

    Parameters
    ----------
    case : Case
        A case whose ``scales`` are set (one read from an SI case file, or given them).

    Returns
    -------
    dict
        ``units = "SI"`` and one table per section, every value a number in its SI unit
        (``x_alpha`` in semichords, the plunge cubic from ``delta`` or ``stiffness.plunge.cubic``).

    Raises
    ------
    ParameterError
        For a case without scales.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> case = ah.load_case("seed-quasi-steady")
    >>> si = ah.si_from_case(case.with_scales(ah.Scales(b=0.76, mass=92.53, omega_h=50.0)))
    >>> round(si["structure"]["k_h"], 6), round(si["aero"]["rho"], 4)
    (231325.0, 1.2754)
    """
    scales = case.scales
    if scales is None:
        raise ParameterError(
            f"case {case.name!r} has no scales: give them with case.with_scales(Scales(...))",
            field="scales",
        )
    b, m, omega_h, volt = scales.b, scales.mass, scales.omega_h, scales.voltage
    s = case.structure
    k_h = m * omega_h**2
    i_alpha = s.r_alpha**2 * m * b**2
    k_alpha = s.gamma**2 * s.r_alpha**2 * m * b**2 * omega_h**2
    structure = {
        "b": b,
        "a": case.aero.a,
        "span": scales.span,
        "m_wing": m,
        "m_plunge": s.beta * m,
        "x_alpha": s.x_alpha,
        "I_alpha": i_alpha,
        "k_h": k_h,
        "k_alpha": k_alpha,
        "c_h": s.zeta_h * m * omega_h,
        "c_alpha": s.zeta_alpha * m * b**2 * omega_h,
    }
    plunge, pitch = case.stiffness.plunge, case.stiffness.pitch
    stiffness_plunge = {
        name: getattr(plunge, name) * k_h / b ** (n - 1) for name, n in POLYNOMIAL_POWERS.items()
    }
    stiffness_plunge["cubic"] = (s.delta + plunge.cubic) * k_h / b**2  # one of them is 0
    stiffness_plunge |= {"freeplay": plunge.freeplay * b, "preload": plunge.preload * b}
    stiffness_pitch = {name: getattr(pitch, name) * k_alpha for name in POLYNOMIAL_POWERS}
    stiffness_pitch |= {"freeplay": pitch.freeplay, "preload": pitch.preload}
    dimensionless = case.to_dict()
    aero: dict[str, Any] = {"model": case.aero.model_name}
    aero["rho"] = m / (scales.span * math.pi * case.aero.mu * b**2)
    aero |= {k: v for k, v in dimensionless["aero"].items() if k not in ("model", "mu", "a")}
    initial = dict(dimensionless["initial"])
    for key, factor in (("h", b), ("h_dot", omega_h * b), ("alpha_dot", omega_h), ("v", volt)):
        if key in initial:
            initial[key] *= factor
    out: dict = {"units": "SI", "name": case.name, "structure": structure, "aero": aero}
    if case.harvester is not None:
        h = case.harvester
        out["harvester"] = {
            "theta": h.kappa * k_h * b / volt,
            "C_p": h.eta * k_h * b**2 / volt**2,
            "R": h.lam * volt**2 / (k_h * omega_h * b**2),
        }
    out["stiffness"] = {
        dof: {k: v for k, v in keys.items() if v != 0.0}
        for dof, keys in (("plunge", stiffness_plunge), ("pitch", stiffness_pitch))
    }
    out["stiffness"] = {dof: keys for dof, keys in out["stiffness"].items() if keys}
    if not out["stiffness"]:
        del out["stiffness"]
    out["initial"] = initial
    if case.forcing is not None:
        f = case.forcing
        out["forcing"] = {
            "frequency": f.frequency * omega_h / (2.0 * math.pi),
            "plunge_force": f.plunge_force * m * omega_h**2 * b,
            "base_acceleration": f.base_acceleration * omega_h**2 * b,
        }
    return out
