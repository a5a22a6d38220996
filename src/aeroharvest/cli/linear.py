"""Commands of the linear analyses: ``flutter`` and ``eigenvalues``."""

from __future__ import annotations

from pathlib import Path

import click

from aeroharvest.cli.app import (
    case_options,
    echo_json,
    resolve_case,
)
from aeroharvest.cli.costs import budget_option, check_work
from aeroharvest.cli.estimates import eigenvalues_work, flutter_work
from aeroharvest.cli.settings import apply_settings, setting_option
from aeroharvest.cli.support import (
    before_output,
    check_out,
    check_speed,
    exit_with_status,
    force_option,
    netcdf_out,
    status_text,
    user_errors,
    whole,
)
from aeroharvest.cli.units import (
    dataset_out,
    frf_dataset,
    frf_kinds,
    message_scales,
    si_document,
    si_speed,
)

#: The kinds of quantity of a flutter result's fields (:meth:`aeroharvest.model.scales.Scales.factor`).
FLUTTER_KINDS = {
    "flutter_speed": "speed",
    "flutter_frequency": "frequency",
    "divergence_speed": "speed",
    "exact_theodorsen_speed": "speed",
    "critical_real_part": "rate",
}


def _speed(scales, speed: float) -> float:
    return speed if scales is None else scales.dimensional_speed(speed)


def _dimensionless(scales, speed: float) -> float:
    return speed if scales is None else si_speed(scales, "--max-speed", speed, positive=True)


@click.command()
@case_options
@click.option(
    "--max-speed",
    type=float,
    default=None,
    help="Highest speed scanned: U/(omega_h b) [default: 200], in m/s for an SI case "
    "[default: 200 omega_h b].",
)
@click.option("--json", "as_json", is_flag=True, help="Print the result as JSON.")
@setting_option("aeroharvest.analysis.linear.common.FlutterSettings", "max_speed")
@budget_option
@user_errors
def flutter(case, assignments, no_harvester, max_speed, as_json, setting_pairs=()) -> None:
    """Linear flutter (Hopf) speed and frequency from the eigenvalues of A(U).

    Exact Theodorsen cases solve det Z(i omega, U) = 0 instead; Jones-Wagner and Peters cases also
    print the exact-Theodorsen speed of the same section.
    """
    from aeroharvest.analysis.linear.common import FlutterSettings
    from aeroharvest.analysis.linear.dispatch import linear_flutter

    resolved = resolve_case(case, assignments, no_harvester)
    settings = FlutterSettings(
        max_speed=200.0 if max_speed is None else _dimensionless(resolved.scales, max_speed),
        compare_theodorsen=True,
    )
    settings = apply_settings(
        settings, setting_pairs, {"max_speed": "--max-speed"}, resolved.scales
    )
    check_work(flutter_work(settings))
    result = linear_flutter(resolved, settings)
    before_output()
    if as_json:
        echo_json(si_document(result.to_dict(), resolved, FLUTTER_KINDS))
        exit_with_status(result.status)
        return
    click.echo(
        f"case:              {result.case.name} ({result.case.aero.model_name}, "
        f"{result.case.aero.reading}, "
        f"{'with' if result.case.harvester else 'without'} harvester)"
    )
    scales = resolved.scales
    if result.speed is not None and scales is not None:
        click.echo(
            f"flutter speed:     {scales.dimensional_speed(result.speed):.12g} m/s  "
            f"(U / omega_h b = {result.speed:.12g})"
        )
        click.echo(
            f"flutter frequency: {scales.hertz(result.frequency):.12g} Hz  "
            f"(omega / omega_h = {result.frequency:.12g})"
        )
    elif result.speed is not None:
        click.echo(f"flutter speed:     {result.speed:.12g}  (U / omega_h b)")
        click.echo(f"flutter frequency: {result.frequency:.12g}  (omega / omega_h)")
        if result.characteristic_residual is not None:
            click.echo(
                f"check:             |det Z(i omega, U)| = {result.characteristic_residual:.1e} "
                f"(relative), p-k growth rate {result.critical_real_part:+.1e}"
            )
    unit = " m/s" if scales is not None else ""
    if result.exact_theodorsen_speed is not None and result.speed is not None:
        relative = result.speed / result.exact_theodorsen_speed - 1.0
        click.echo(
            f"exact Theodorsen:  {_speed(scales, result.exact_theodorsen_speed):.12g}{unit}  "
            f"(same section; {result.case.aero.model_name} differs by {100 * relative:+.3f}%)"
        )
    if result.divergence_speed is not None:
        click.echo(f"divergence speed:  {_speed(scales, result.divergence_speed):.12g}{unit}")
    click.echo(f"status:            {status_text(result.status, result.message)}")
    if scales is not None:
        click.echo(f"                   ({message_scales(resolved)})")
    exit_with_status(result.status)


@click.command()
@case_options
@click.option(
    "--speeds",
    default=None,
    metavar="START:STOP:N",
    help="Speeds U/(omega_h b) (inclusive), or a,b,c; in m/s for an SI case [default: "
    "0.05:3:300 in U/(omega_h b), for an SI case too].",
)
@click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Write the modes to FILE.nc (draw with `aeroharvest plot`; .nc is added to a FILE "
    "without a suffix).",
)
@force_option
@click.option("--json", "as_json", is_flag=True, help="Print growth rates and frequencies as JSON.")
@budget_option
@user_errors
def eigenvalues(case, assignments, no_harvester, speeds, out, force, as_json) -> None:
    """Eigenvalues of A(U) against speed, mode by mode (root locus, V-g-f)."""
    from aeroharvest.analysis.linear.dispatch import eigenvalue_sweep
    from aeroharvest.resources import check_memory
    from aeroharvest.storage import write_dataset
    from aeroharvest.sweeps import parse_range, range_count

    out = netcdf_out(out)
    resolved = resolve_case(case, assignments, no_harvester)
    given_speeds = speeds is not None
    speeds = "0.05:3:300" if speeds is None else speeds
    count = range_count(speeds)  # before the speeds exist
    check_memory(
        count * 200.0 * len(resolved.state_labels) ** 2,
        f"--speeds with {count:,} speeds",
        "use fewer speeds (the N of START:STOP:N)",
    )
    check_work(eigenvalues_work(count))
    check_out(out, "eigenvalues", force)
    scales = resolved.scales if given_speeds else None  # the default is in the groups
    values = parse_range(speeds, option="--speeds")
    if scales is not None and len(values):  # m/s: checked at both ends, then converted
        si_speed(scales, "--speeds", float(values.min()))
        si_speed(scales, "--speeds", float(values.max()))
        values = values / scales.speed
    scales = resolved.scales
    for value in values:
        check_speed("speed", float(value))
    result = eigenvalue_sweep(resolved, values)
    before_output()
    if out is not None:
        with whole():
            write_dataset(dataset_out(result.to_xarray(), resolved), out)
        click.echo(f"wrote {out}", err=as_json)
    if as_json:
        document = {
            "speed": result.speeds.tolist(),
            "growth_rate": result.growth_rate.tolist(),
            "frequency": result.frequency.tolist(),
        }
        kinds = {"speed": "speed", "growth_rate": "rate", "frequency": "angular_velocity"}
        echo_json(si_document(document, resolved, kinds))
    elif out is None and scales is not None:
        click.echo("eigenvalues in 1/s (real part: growth rate; imaginary: rad/s)")
        for u, row in zip(result.speeds, result.eigenvalues, strict=True):
            modes = "  ".join(
                f"{z.real * scales.omega_h:+.5g}{z.imag * scales.omega_h:+.5g}j" for z in row
            )
            click.echo(f"U = {u * scales.speed:.5g} m/s: {modes}")
    elif out is None:
        for u, row in zip(result.speeds, result.eigenvalues, strict=True):
            modes = "  ".join(f"{z.real:+.5f}{z.imag:+.5f}j" for z in row)
            click.echo(f"U = {u:.5g}: {modes}")


@click.command()
@case_options
@click.option(
    "--speed",
    type=float,
    default=0.0,
    show_default=True,
    help="Speed U/(omega_h b) (m/s for an SI case); 0 for a wind-off shaker test.",
)
@click.option(
    "--frequencies",
    required=True,
    metavar="LOW:HIGH:N",
    help="Forcing frequencies Omega/omega_h (inclusive), or a,b,c; in Hz for an SI case.",
)
@click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Write the response to FILE.nc (.nc is added to a FILE without a suffix).",
)
@click.option(
    "--input",
    "drive",
    type=click.Choice(["plunge-force", "base-acceleration"]),
    default="plunge-force",
    show_default=True,
    help="What drives the section: a force on the plunge (per N in SI) or the mount's "
    "acceleration (per m/s^2; h is then relative to the mount).",
)
@force_option
@click.option("--json", "as_json", is_flag=True, help="Print the response as JSON.")
@user_errors
def frf(case, assignments, no_harvester, speed, frequencies, drive, out, force, as_json) -> None:
    """Linear frequency response to a harmonic plunge force or base acceleration (a shaker test):
    amplitudes, phases and mean powers per unit input, resonances at short and open circuit."""
    from aeroharvest.analysis.linear.frequency_response import frequency_response
    from aeroharvest.resources import check_memory
    from aeroharvest.storage import write_dataset
    from aeroharvest.sweeps import parse_range, range_count

    out = netcdf_out(out)
    resolved = resolve_case(case, assignments, no_harvester)
    count = range_count(frequencies)
    check_memory(count * 400.0, f"--frequencies with {count:,} frequencies", "use fewer")
    check_out(out, "frequency-response", force)
    scales = resolved.scales
    values = parse_range(frequencies, option="--frequencies")
    if scales is not None:  # m/s and Hz
        speed = si_speed(scales, "--speed", speed)
        values = values / scales.factor("frequency")[0]
    check_speed("speed", speed)
    drive = drive.replace("-", "_")
    result = frequency_response(resolved, speed, values, input=drive)
    before_output()
    if out is not None:
        dataset = result.to_xarray()
        with whole():
            write_dataset(dataset if scales is None else frf_dataset(dataset, resolved), out)
        click.echo(f"wrote {out}", err=as_json)
    if as_json:
        kinds = {} if scales is None else frf_kinds(scales, drive)
        echo_json(si_document(result.to_dict(), resolved, kinds))
        exit_with_status(result.status)
        return
    if out is None:
        _frf_text(result, scales)
    exit_with_status(result.status)


def _frf_text(result, scales) -> None:
    """The response table: per unit input (per newton, or per m/s^2, in SI)."""
    document = result.to_dict()
    if scales is not None:
        document = si_document(document, result.case, frf_kinds(scales, result.input))
    units = document.get("si_units", {})
    frequency_unit = " [Hz]" if scales is not None else " [Ω/ω_h]"
    amplitudes = document["amplitude"]
    heads = [f"frequency{frequency_unit}"] + [
        f"|{k}|" + (f" [{units['amplitude'][k]}]" if units else "") for k in amplitudes
    ]
    if "P_e" in document["power"]:
        heads.append("P_e" + (f" [{units['power']}]" if units else ""))
    click.echo("  ".join(f"{h:>16s}" for h in heads))
    for k, w in enumerate(document["frequencies"]):
        row = [w] + [amplitudes[name][k] for name in amplitudes]
        if "P_e" in document["power"]:
            row.append(document["power"]["P_e"][k])
        click.echo("  ".join(f"{x:16.8g}" for x in row))
    for name in ("short_circuit_frequencies", "open_circuit_frequencies"):
        shown = ", ".join(f"{f:.8g}" for f in document[name])
        click.echo(f"{name.replace('_', ' ')}{frequency_unit}: {shown}")
    click.echo(f"status: {status_text(result.status, result.message)}")
