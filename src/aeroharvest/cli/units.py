"""SI on the command line: an SI case's speeds read in m/s, its answers written in SI.

A case read from an SI case file (``units = "SI"``) carries its
:class:`~aeroharvest.model.scales.Scales`. The commands that have learnt SI (:data:`SI_COMMANDS`)
read every speed they are given in m/s and write their answers in SI, with the dimensionless
result beside them under ``dimensionless``; the others refuse an SI case with what to do instead,
rather than read m/s as ``U / (omega_h b)``.
"""

from __future__ import annotations

from collections.abc import Mapping

from aeroharvest.model.scales import STATE_KINDS
from aeroharvest.validation import ParameterError

#: The commands that read and write an SI case in SI.
SI_COMMANDS = frozenset(
    {
        "show",
        "flutter",
        "eigenvalues",
        "lco",
        "simulate",
        "plot",
        "hopf",
        "branch",
        "march",
        "search",
        "boundary",
        "sweep",
        "frf",
        "load",
    }
)
#: The kinds of quantity of a limit cycle's fields (a mapping: by state or power).
CYCLE_KINDS: dict[str, str | Mapping[str, str]] = {
    "speed": "speed",
    "period": "time",
    "amplitude": STATE_KINDS,
    "power": "power",
    "aerodynamic_power": "power",
    "restoring_power": "power",
    "growth_rate": "rate",
    "measured_rate": "rate",
    "settled_time": "time",
}


def check_si_command(case, command: str, source: str) -> None:
    """Refuse an SI case in a command that would read its speeds as ``U / (omega_h b)``."""
    if case.scales is None or command in SI_COMMANDS:
        return
    raise ParameterError(
        f'{source} is an SI case (units = "SI"), and `aeroharvest {command}` does not read '
        "speeds in m/s nor write SI answers yet (those that do: "
        f"{', '.join(sorted(SI_COMMANDS))}). Run it on the dimensionless twin: "
        f"`aeroharvest show {source} --dimensionless --toml > twin.toml`; there speeds are "
        f"U/(omega_h b), with omega_h b = {case.scales.speed:.6g} m/s",
        field="case",
        value=source,
    )


def si_continuation(case, parameter: str, values: dict):
    """An SI case's continuation parameter (:func:`aeroharvest.model.si_parameters.si_parameter`) and the
    values given on the command line in the groups (``values``: option -> value, a list or a
    pair); ``(None, values)`` for a dimensionless case. ``--speed`` and ``--from-lco`` are
    speeds (m/s) whatever the parameter."""
    if case.scales is None:
        return None, values
    from aeroharvest.model.si_parameters import si_parameter

    sip = si_parameter(case, parameter)
    out: dict = {}
    for option, value in values.items():
        flag = "--" + option.replace("_", "-")

        def convert(v: float, flag: str = flag, option: str = option) -> float:
            if option in ("speed", "from_lco"):
                return si_speed(case.scales, flag, v)
            return sip.dimensionless(sip.check(v, flag))

        if value is None:
            out[option] = None
        elif isinstance(value, list | tuple):
            out[option] = type(value)(convert(v) for v in value)
        else:
            out[option] = convert(value)
    return sip, out


def hopf_kinds(sip, scales) -> dict:
    """How a Hopf point's fields convert for an SI case varying ``sip``."""
    return {
        "value": (1.0 / sip.factor, sip.unit),
        "speed": "speed",
        "frequency": "angular_velocity",
        "crossing_rate": (scales.omega_h * sip.factor, f"1/s per {sip.unit}"),
        "amplitude_coefficient": (scales.b**2 * sip.factor, f"m^2 per {sip.unit}"),
    }


def branch_kinds(sip, scales) -> dict:
    """How a branch's fields convert for an SI case varying ``sip``."""
    value = (1.0 / sip.factor, sip.unit)
    point = {"value": value, "speed": "speed", "period": "time", "amplitude": STATE_KINDS}
    point["extrema"] = {label: [kind] for label, kind in STATE_KINDS.items()}  # [min, max]
    return {
        "speed": "speed",
        "linear_flutter_speed": "speed",
        "hopf": hopf_kinds(sip, scales),
        "points": [point | {"power": "power"}],
        "bifurcations": [point],
    }


def si_times(scales, end: float | None, dt: float | None, method: str, flag: str, default: float):
    """An SI case's end time and step (s) in the groups, each checked in s first (``default``:
    the end time in the groups when ``end`` is not given); RK4's default step is the largest one
    of at most 0.02 that divides the end time into whole steps, and a step given must divide it."""
    import math

    from aeroharvest.integrators import IntegratorSettings
    from aeroharvest.validation import check_range

    end = default * scales.time if end is None else check_range(flag, end, above=0.0, meaning="s")
    if dt is not None:
        check_range("--dt", dt, above=0.0, meaning="s")
        if method == "rk4":
            steps = round(end / dt) if math.isfinite(end / dt) else 0
            if steps < 1 or abs(steps * dt - end) > 1e-9 * abs(end):
                raise ParameterError(
                    f"--dt {dt:g} s must divide {flag} {end:g} s into a whole number of steps",
                    field="dt",
                    value=dt,
                )
    end_groups = end / scales.time
    dt = None if dt is None else dt / scales.time
    if method == "rk4" and dt is None and math.isfinite(end_groups):
        largest = IntegratorSettings().dt
        dt = end_groups / max(1, math.ceil(end_groups / largest * (1 - 1e-12)))
    return end_groups, dt


def range_in_groups(text: str, factor: float) -> str:
    """A ``LOW:HIGH:N`` or ``a,b,c`` text of SI values as the same text in the groups (for the
    cost estimates, before the values exist); a text that is neither is returned as it is."""
    try:
        if ":" in text:
            low, high, *rest = text.split(":")
            return ":".join([repr(float(low) * factor), repr(float(high) * factor), *rest])
        return ",".join(repr(float(v) * factor) for v in text.split(","))
    except ValueError:
        return text  # the range's own parser says what is wrong


def si_speed(scales, flag: str, value: float, *, positive: bool = False) -> float:
    """A speed given in m/s for an SI case, checked in m/s, as ``U / (omega_h b)``."""
    from aeroharvest.cli.support import MAX_SPEED
    from aeroharvest.validation import check_range

    highest = MAX_SPEED * scales.speed
    if positive:
        check_range(flag, value, above=0.0, at_most=highest, meaning="m/s")
    else:
        check_range(flag, value, at_least=0.0, at_most=highest, meaning="m/s")
    return scales.dimensionless_speed(value)


def boundary_kinds(sip, scales) -> dict:
    """How a Hopf boundary's fields convert for an SI case along the SI key ``sip``."""
    speed = (scales.speed, "m/s")
    point = {
        "value": (1.0 / sip.factor, sip.unit),
        "hopf_value": speed,
        "speed": speed,
        "frequency": "angular_velocity",
        "amplitude_coefficient": (scales.b**2 / scales.speed, "m^2 per m/s"),
        "fold_value": speed,
        "fold_amplitude_h": "length",
    }
    return {"points": [point], "bautin": [point]}


def boundary_dataset(dataset, sip, case):
    """A Hopf boundary's dataset in SI: the second parameter's coordinate named by its SI key and
    in its unit, speeds in m/s, frequencies in rad/s, the Bautin points' summary in SI."""
    import json

    from aeroharvest.units import si_dataset, si_document

    scales = case.scales
    data = si_dataset(dataset, scales)
    values = data[sip.key].values / sip.factor
    data = data.drop_vars(sip.key).assign_coords({sip.si_key: (sip.key, values)})
    data = data.swap_dims({sip.key: sip.si_key})
    data[sip.si_key].attrs["units"] = sip.unit
    for name in ("hopf_value", "fold_value"):
        data[name] = (data[name] * scales.speed).assign_attrs(units="m/s")
    coefficient = data["amplitude_coefficient"] * scales.b**2 / scales.speed
    data["amplitude_coefficient"] = coefficient.assign_attrs(units="m s")  # m^2 per m/s
    data["first_lyapunov_coefficient"].attrs |= {
        "units": "1",
        "long_name": "first Lyapunov coefficient, in the dimensionless groups",
    }
    kinds = boundary_kinds(sip, scales)
    bautin = json.loads(data.attrs.get("bautin", "[]"))
    converted = si_document({"bautin": bautin}, scales, kinds)["bautin"]
    return data.assign_attrs(
        parameter=sip.si_key,
        parameter_units=sip.unit,
        parameter_factor=sip.factor,
        bautin=json.dumps(converted),
    )


def si_sweep_keys(case, texts: dict) -> dict:
    """An SI case's ``--vary`` keys (SI keys, ``speed`` in m/s) and how each maps to its group
    (:func:`aeroharvest.model.si_parameters.si_parameter`); ``{}`` for a dimensionless case."""
    if case.scales is None:
        return {}
    from aeroharvest.model.si_parameters import si_parameter

    sips = {key: si_parameter(case, key) for key in texts}
    groups = [sip.key for sip in sips.values()]
    for key, sip in sips.items():
        if groups.count(sip.key) > 1:
            raise ParameterError(
                f"--vary {key}: it sets {sip.key}, as another --vary key does: vary one of them"
            )
    return sips


def si_sweep_values(sips: dict, key: str, values):
    """A ``--vary`` key's SI values, each checked in its unit, in its group."""
    import numpy as np

    if key not in sips:
        return values
    sip = sips[key]
    return np.array([sip.dimensionless(sip.check(float(v), "--vary")) for v in values])


def sweep_dataset(dataset, sips: dict, case):
    """A sweep's dataset in SI: its variables in SI with their units, each varied key's
    coordinate named by its SI key and in its unit."""
    import json

    from aeroharvest.units import si_dataset

    data = si_dataset(dataset, case.scales)
    for si_key, sip in sips.items():
        if sip.key == "speed":
            continue
        values = data[sip.key].values / sip.factor
        data = data.drop_vars(sip.key).assign_coords({si_key: (sip.key, values)})
        data = data.swap_dims({sip.key: si_key})
        data[si_key].attrs["units"] = sip.unit
    keys = json.loads(dataset.attrs["varied"])
    by_group = {sip.key: si_key for si_key, sip in sips.items()}
    return data.assign_attrs(varied=json.dumps([by_group.get(k, k) for k in keys]))


def frf_kinds(scales, input: str = "plunge_force") -> dict:
    """How a frequency response's fields convert for an SI case: per newton of plunge force, or
    per m/s^2 of the mount's acceleration."""
    force, unit = (scales.force, "N")
    if input == "base_acceleration":
        force, unit = (scales.omega_h**2 * scales.b, "(m/s^2)")
    per_force = {
        "h": (scales.b / force, f"m/{unit}"),
        "alpha": (1.0 / force, f"rad/{unit}"),
        "v": (scales.voltage / force, f"V/{unit}"),
    }
    return {
        "speed": "speed",
        "frequencies": "frequency",
        "amplitude": per_force,
        "power": (scales.power / force**2, f"W/{unit}^2"),
        "short_circuit_frequencies": "frequency",
        "open_circuit_frequencies": "frequency",
    }


def frf_dataset(dataset, case):
    """A frequency response's dataset in SI: frequency in Hz, amplitudes per newton, powers per
    newton squared, phases in rad."""
    import json

    scales = case.scales
    kinds = frf_kinds(scales, dataset.attrs.get("input", "plunge_force"))
    data = dataset.copy()
    hertz = scales.factor("frequency")[0]
    data = data.assign_coords(frequency=data["frequency"] * hertz)
    data["frequency"].attrs["units"] = "Hz"
    for name in list(data.data_vars):
        if name.startswith("amplitude_"):
            factor, unit = kinds["amplitude"][name.removeprefix("amplitude_")]
        elif name.startswith("phase_"):
            factor, unit = 1.0, "rad"
        else:  # P_h, P_alpha, P_e
            factor, unit = kinds["power"]
        data[name] = (data[name] * factor).assign_attrs(units=unit)
    attrs = {"units_system": "SI", "speed": dataset.attrs["speed"] * scales.speed}
    attrs["speed_units"] = "m/s"
    for key in ("short_circuit_frequencies", "open_circuit_frequencies"):
        attrs[key] = json.dumps([f * hertz for f in json.loads(dataset.attrs[key])])
    return data.assign_attrs(attrs)


def state_factor(scales, label: str) -> tuple[float, str]:
    """What a state's dimensionless value is multiplied by in SI, and its unit as text shows it
    (``" m"``; ``""`` for a dimensionless case or a dimensionless state)."""
    if scales is None or label not in STATE_KINDS:
        return 1.0, ""
    factor, unit = scales.factor(STATE_KINDS[label])
    return factor, f" {unit}"


def message_scales(case) -> str:
    """For an SI case, what the numbers in a result's message are (they stay dimensionless)."""
    scales = case.scales
    if scales is None:
        return ""
    return (
        f"the message's numbers are dimensionless: speeds U/(omega_h b), 1 = {scales.speed:.6g} "
        f"m/s; times tau, 1 = {scales.time:.6g} s"
    )


def si_document(document: Mapping, case, kinds: Mapping) -> dict:
    """A result's JSON document in SI for an SI case (:func:`aeroharvest.units.si_document`, with
    what the message's numbers are), ``document`` itself otherwise."""
    if case.scales is None:
        return dict(document)
    from aeroharvest.units import si_document as in_si

    out = in_si(document, case.scales, kinds)
    out["message_units"] = message_scales(case)
    return out


def dataset_out(dataset, case, parameter=None):
    """A result's dataset as written: in SI with its units for an SI case
    (:func:`aeroharvest.units.si_dataset`), as it is otherwise."""
    if case.scales is None:
        return dataset
    from aeroharvest.units import si_dataset

    return si_dataset(dataset, case.scales, parameter)


def load_kinds(case) -> dict:
    """How a load matching's fields convert for an SI case: loads in ohm, powers in W."""
    from aeroharvest.model.si_parameters import si_parameter

    ohm = (1.0 / si_parameter(case, "harvester.R").factor, "ohm")
    return {
        "speed": "speed",
        "loads": [ohm],
        "powers": ["power"],
        "optimum_load": ohm,
        "optimum_power": "power",
        "bracket": [ohm],
    }


def load_dataset(dataset, case):
    """A load matching's dataset in SI: over ``R`` in ohm, ``P_e`` in W."""
    from aeroharvest.model.si_parameters import si_parameter

    scales = case.scales
    ohm = 1.0 / si_parameter(case, "harvester.R").factor
    data = dataset.assign_coords(lam=dataset["lam"] * ohm).rename({"lam": "R"})
    data["R"].attrs["units"] = "ohm"
    data["P_e"] = (data["P_e"] * scales.power).assign_attrs(units="W")
    attrs = {"units_system": "SI", "speed": dataset.attrs["speed"] * scales.speed}
    attrs |= {"speed_units": "m/s", "optimum_load": dataset.attrs["optimum_load"] * ohm}
    attrs |= {"optimum_load_units": "ohm"}
    attrs["optimum_power"] = dataset.attrs["optimum_power"] * scales.power
    return data.assign_attrs(attrs)
