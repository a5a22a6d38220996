"""Results in SI: the kind of quantity of each field and variable, and their conversion.

A result of an SI case (one with :class:`~aeroharvest.model.scales.Scales`) is computed in the
dimensionless groups like any other; :func:`si_document` and :func:`si_dataset` bring its JSON
document and its dataset back in SI (speeds m/s, times s, ``h`` m, ``alpha`` rad, ``v`` V,
powers W, rates 1/s, frequencies Hz or rad/s), each variable with its CF ``units`` attribute, and
keep the dimensionless numbers beside them (``dimensionless`` in a document; the scales in a
dataset's attributes). Numbers inside a result's message stay dimensionless.
"""

from __future__ import annotations

from collections.abc import Mapping
from numbers import Real

from aeroharvest.model.scales import STATE_KINDS, Scales
from aeroharvest.model.si_parameters import SIParameter

#: The kind of quantity (:data:`aeroharvest.model.scales.KINDS`) of the variables of the
#: datasets the analyses write, by name; ``amplitude_<state>`` and ``max_abs_<state>`` have their
#: state's kind, and a continuation's parameter (``value``, ``hopf_value``, ``fold_value``) that
#: of the parameter varied.
VARIABLE_KINDS: Mapping[str, str] = {
    "time": "time",
    "speed": "speed",
    **STATE_KINDS,
    "period": "time",
    "P_h": "power",
    "P_alpha": "power",
    "P_e": "power",
    "growth_rate": "rate",
    "frequency": "angular_velocity",
    "up": "length",  # a march's amplitudes of h
    "down": "length",
    "flutter_speed": "speed",  # a sweep's
    "flutter_frequency": "frequency",
    "divergence_speed": "speed",
    "exact_theodorsen_speed": "speed",
    "nonlinear_flutter_speed": "speed",
    "hopf_speed": "speed",
}
#: Variables that are pure numbers in every system of units (CF ``units = "1"``).
PURE_NUMBERS = frozenset(
    {"x1", "x2", "damping_ratio", "multiplier_real", "multiplier_imag", "max_multiplier"}
)
#: A continuation's variables that hold values of its parameter.
PARAMETER_VARIABLES = ("value", "hopf_value", "fold_value")


def variable_kind(name: str) -> str | None:
    """The kind of quantity of a dataset variable ``name``, or None if it has none listed."""
    if name in VARIABLE_KINDS:
        return VARIABLE_KINDS[name]
    for prefix in ("amplitude_", "max_abs_"):
        if name.startswith(prefix):
            return STATE_KINDS.get(name.removeprefix(prefix))
    return None


def si_dataset(dataset, scales: Scales, parameter: SIParameter | None = None):
    """``dataset`` (of an SI case) with its variables in SI and their ``units`` attributes.

    Parameters
    ----------
    dataset : xarray.Dataset
        A dataset an analysis wrote (dimensionless).
    scales : Scales
        The case's scales.
    parameter : SIParameter, optional
        The parameter a continuation varied (its ``value`` variables are in its unit).

    Returns
    -------
    xarray.Dataset
        A new dataset: the variables of a known kind multiplied by their scale, with ``units``;
        pure numbers with ``units = "1"``; ``units_system = "SI"``, every scale
        (``scale_<name>`` and ``scale_<name>_units``) and the parameter's key, unit and factor
        (``parameter_si_key``, ``parameter_units``, ``parameter_factor``: dimensionless value =
        factor x SI value) among its attributes.
    """
    out = dataset.copy()
    for name in list(out.variables):
        kind = variable_kind(str(name))
        if str(name) in PARAMETER_VARIABLES and parameter is not None:
            factor, unit = 1.0 / parameter.factor, parameter.unit
        elif kind is not None:
            factor, unit = scales.factor(kind)
        elif str(name) in PURE_NUMBERS:
            factor, unit = 1.0, "1"
        else:
            continue
        variable = out[name]
        if variable.dtype.kind != "f":
            continue
        out[name] = (variable * factor).assign_attrs(variable.attrs | {"units": unit})
    attrs: dict = {"units_system": "SI"}
    if isinstance(out.attrs.get("speed"), float):  # a time history's speed
        attrs |= {"speed": out.attrs["speed"] * scales.speed, "speed_units": "m/s"}
    if parameter is not None:
        attrs |= {
            "parameter_si_key": parameter.si_key,
            "parameter_units": parameter.unit,
            "parameter_factor": parameter.factor,
        }
    table = scales.to_dict()
    units = table.pop("units")
    for name, value in table.items():
        attrs[f"scale_{name}"] = value
        attrs[f"scale_{name}_units"] = units[name]
    return out.assign_attrs(attrs)


#: How a field of a result's document converts (:func:`si_document`): the name of a kind of
#: quantity, ``(factor, unit)``, a mapping of its labels to their specs, or a one-element list
#: whose spec converts every element of a list.
Spec = str | tuple[float, str] | Mapping[str, "Spec"] | list


def si_document(document: Mapping, scales: Scales, kinds: Mapping[str, Spec]) -> dict:
    """A result's JSON document in SI.

    Parameters
    ----------
    document : mapping
        The result's ``to_dict()``.
    scales : Scales
        The case's scales.
    kinds : mapping
        How each field with a unit converts: a kind of quantity
        (:data:`aeroharvest.model.scales.KINDS`), ``(factor, unit)``, a mapping of labels to
        their own specs (a label without one keeps its value: a pure number), or ``[spec]`` for
        every element of a list.

    Returns
    -------
    dict
        ``units = "SI"``, every field (converted where it has a spec, lists and None included;
        ``case`` and ``settings`` left to the dimensionless document), ``si_units`` (the unit of
        each converted field, in the same nesting), ``scales`` and, under ``dimensionless``, the
        whole ``document``.
    """
    out: dict = {"units": "SI"}
    si_units: dict[str, object] = {}
    for key, value in document.items():
        if key in kinds:
            value, si_units[key] = _converted(value, kinds[key], scales)
        if key not in ("case", "settings"):
            out[key] = value
    out["si_units"] = si_units
    out["scales"] = scales.to_dict()
    out["dimensionless"] = dict(document)
    return out


def _converted(value, spec: Spec, scales: Scales) -> tuple[object, object]:
    """``value`` converted by ``spec``, and its unit (or units, nested as the value is)."""
    if isinstance(spec, list):
        inner = spec[0]
        items = value if isinstance(value, list | tuple) else []
        pairs = [_converted(item, inner, scales) for item in items]
        unit = _converted(items[0], inner, scales)[1] if items else None
        return ([p[0] for p in pairs] if items else value), unit
    if isinstance(spec, Mapping):
        if not isinstance(value, Mapping):
            return value, None
        converted, units = {}, {}
        for label, item in value.items():
            if label in spec:
                converted[label], units[label] = _converted(item, spec[label], scales)
            else:
                converted[label] = item
        return converted, units
    factor, unit = spec if isinstance(spec, tuple) else scales.factor(spec)
    return _scaled(value, factor), unit


def _scaled(value, factor: float):
    if value is None:
        return None
    if isinstance(value, list | tuple):
        return [_scaled(item, factor) for item in value]
    if isinstance(value, Mapping):
        return {key: _scaled(item, factor) for key, item in value.items()}
    if isinstance(value, bool) or not isinstance(value, int | float):
        return value  # a word (a status, a label) has no unit
    return value * factor


def settings_in_groups(kind: type, values: Mapping[str, object], scales: Scales) -> dict:
    """Settings given for an SI case (times in s, speeds in m/s, lengths in m) in the groups.

    Parameters
    ----------
    kind : type
        The settings class (its ``UNITS``: the kind of quantity of each field with a unit, and
        :class:`~aeroharvest.integrators.settings.IntegratorSettings`' for the integrator's
        options of settings that have an ``integrator``).
    values : mapping
        Field names (or integrator options) and their values, in SI.
    scales : Scales
        The case's scales.

    Returns
    -------
    dict
        The same keys, every number with a unit divided by its scale; the others as given (the
        settings check them).

    Examples
    --------
    >>> import aeroharvest as ah
    >>> from aeroharvest.units import settings_in_groups
    >>> scales = ah.Scales(b=0.5, mass=2.0, omega_h=10.0)
    >>> settings_in_groups(ah.MarchSettings, {"settle_time": 30.0, "method": "rk4"}, scales)
    {'settle_time': 300.0, 'method': 'rk4'}
    """
    from aeroharvest.integrators.settings import IntegratorSettings

    units = dict(getattr(kind, "UNITS", {}))
    fields = getattr(kind, "__dataclass_fields__", {})
    if kind is IntegratorSettings or "integrator" in fields:
        units = dict(IntegratorSettings.UNITS) | units
    out = {}
    for key, value in values.items():
        unit = units.get(key)
        if unit is not None and isinstance(value, Real) and not isinstance(value, bool):
            value = float(value) / scales.factor(unit)[0]
        out[key] = value
    return out
