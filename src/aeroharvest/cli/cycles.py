"""The limit-cycle commands: ``lco``, and ``load`` (the load of largest harvested power)."""

from __future__ import annotations

import math
from pathlib import Path

import click

from aeroharvest.cli.app import (
    METHODS,
    case_options,
    echo_json,
    resolve_case,
)
from aeroharvest.cli.costs import budget_option, check_work
from aeroharvest.cli.estimates import lco_work, load_work
from aeroharvest.cli.progress import settling_bar
from aeroharvest.cli.settings import apply_settings, setting_option
from aeroharvest.cli.support import (
    before_output,
    check_history_memory,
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
    CYCLE_KINDS,
    dataset_out,
    load_dataset,
    load_kinds,
    message_scales,
    si_document,
    si_speed,
)
from aeroharvest.validation import ParameterError, check_range


@click.command()
@case_options
@click.option("--speed", type=float, required=True, help="Speed U/(omega_h b); m/s for an SI case.")
@click.option("--method", type=click.Choice(METHODS), default="rkf45", show_default=True)
@click.option(
    "--dt", type=float, default=None, help="RK4 step (default 0.02; in s for an SI case)."
)
@click.option("--rtol", type=float, default=None, help="Adaptive methods (default 1e-10).")
@click.option("--atol", type=float, default=None, help="Adaptive methods (default 1e-12).")
@click.option(
    "--max-time",
    type=float,
    default=None,
    help="Longest time to wait for the cycle to settle [default: 50000, or 50000/omega_h s for an "
    "SI case].",
)
@click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Write the closed cycle to FILE.nc (.nc is added to a FILE without a suffix).",
)
@force_option
@click.option("--json", "as_json", is_flag=True, help="Print the result as JSON.")
@setting_option("aeroharvest.analysis.cycles.common.CycleSettings", "max_time,method,dt,rtol,atol")
@budget_option
@user_errors
def lco(
    case,
    assignments,
    no_harvester,
    speed,
    method,
    dt,
    rtol,
    atol,
    max_time,
    out,
    force,
    as_json,
    setting_pairs=(),
) -> None:
    """Limit cycle at one speed: period, amplitudes, mean powers per cycle, energy balance."""
    from aeroharvest.analysis.cycles.common import CycleSettings
    from aeroharvest.analysis.cycles.limit_cycle import limit_cycle
    from aeroharvest.integrators import IntegratorSettings
    from aeroharvest.storage import write_dataset

    out = netcdf_out(out)
    resolved = resolve_case(case, assignments, no_harvester)
    scales = resolved.scales
    if scales is not None:  # m/s and s
        speed = si_speed(scales, "--speed", speed)
        dt = None if dt is None else check_range("--dt", dt, above=0.0, meaning="s") / scales.time
        if max_time is not None:
            max_time = check_range("--max-time", max_time, above=0.0, meaning="s") / scales.time
    max_time = 50_000.0 if max_time is None else max_time
    integrator = IntegratorSettings.from_options(
        CycleSettings().integrator, method=method, dt=dt, rtol=rtol, atol=atol
    )
    try:
        settings = CycleSettings(integrator=integrator, max_time=max_time)
    except ParameterError as exc:
        if scales is None or not str(exc.field).endswith("max_time"):
            raise
        raise ParameterError(
            f"--max-time {max_time * scales.time:g} s is {max_time:g} in units of 1/omega_h "
            f"({scales.time:g} s), and there {exc}",
            field=exc.field,
            value=exc.value,
        ) from None
    own = {"max_time": "--max-time", "method": "--method", "dt": "--dt", "rtol": "--rtol"}
    settings = apply_settings(settings, setting_pairs, own | {"atol": "--atol"}, scales)
    integrator = settings.integrator
    check_speed("speed", speed)
    check_history_memory(
        f"each {settings.chunk:g} of settling with --dt {integrator.dt:g}"
        if method == "rk4"
        else f"each {settings.chunk:g} of settling",
        settings.chunk,
        method,
        integrator.dt,
        len(resolved.state_labels),
        "raise --dt" if method == "rk4" else "use a looser --rtol",
    )
    check_work(lco_work(resolved, speed, settings))
    check_out(out, "limit-cycle", force)
    with settling_bar(max_time) as progress:
        result = limit_cycle(resolved, speed=speed, settings=settings, progress=progress)
    before_output()
    if out is not None:
        with whole():
            write_dataset(dataset_out(result.to_xarray(), resolved), out)
    if as_json:
        echo_json(si_document(result.to_dict(), resolved, CYCLE_KINDS))
        exit_with_status(result.status)
        return
    click.echo(f"status: {status_text(result.status, result.message)}")
    if scales is not None:
        click.echo(f"        ({message_scales(resolved)})")
    if result.success and scales is not None:
        _si_text(result, scales)
    elif result.success:
        click.echo(f"period:    {result.period:.10g}")
        for label, value in result.amplitude.items():
            click.echo(f"amplitude {label:10s} {value:.10g}")
        for label, value in result.power.items():
            click.echo(f"mean {label:10s}      {value:.10g}")
        click.echo(
            f"energy residual: {result.energy_residual:.2e}   "
            f"return residual: {result.return_residual:.2e}"
        )
    exit_with_status(result.status)


def _si_text(result, scales) -> None:
    """A limit cycle of an SI case, in s, Hz, mm, deg, V and mW."""
    from aeroharvest.model.scales import STATE_KINDS

    period = result.period * scales.time
    click.echo(f"speed:     {scales.dimensional_speed(result.speed):.10g} m/s")
    click.echo(f"period:    {period:.10g} s  ({1.0 / period:.10g} Hz)")
    readable = {"length": (1e3, "mm"), "angle": (180.0 / math.pi, "deg")}
    for label, value in result.amplitude.items():
        kind = STATE_KINDS.get(label)
        if kind is None:
            click.echo(f"amplitude {label:10s} {value:.10g}  (dimensionless)")
            continue
        factor, unit = scales.factor(kind)
        scale, shown = readable.get(kind, (1.0, unit))
        click.echo(f"amplitude {label:10s} {value * factor * scale:.10g} {shown}")
    for label, value in result.power.items():
        click.echo(f"mean {label:10s}      {1e3 * value * scales.power:.10g} mW")
    click.echo(
        f"energy residual: {result.energy_residual:.2e}   "
        f"return residual: {result.return_residual:.2e}"
    )


@click.command()
@case_options
@click.option("--speed", type=float, required=True, help="Speed U/(omega_h b); m/s for an SI case.")
@click.option(
    "--loads",
    required=True,
    metavar="LOW:HIGH:N",
    help="The grid of loads lambda, spaced geometrically (or a,b,c); in ohm (R) for an SI case.",
)
@click.option(
    "--tol",
    "tolerance",
    type=float,
    default=1e-3,
    show_default=True,
    help="How closely the optimum is placed, in log lambda (1e-3: to 0.1 %).",
)
@click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Write the power against the load to FILE.nc (.nc is added to a FILE without a suffix).",
)
@force_option
@click.option("--json", "as_json", is_flag=True, help="Print the result as JSON.")
@setting_option("aeroharvest.analysis.cycles.load_matching.LoadSettings", "tolerance,cycle")
@budget_option
@user_errors
def load(
    case, assignments, no_harvester, speed, loads, tolerance, out, force, as_json, setting_pairs=()
) -> None:
    """The harvested power against the load resistance, and the load that maximises it.

    With a [forcing]: its steady forced response (exact for a linear section, settled in time
    otherwise); without: the limit cycle at the speed."""
    from aeroharvest.analysis.cycles.load_matching import LoadSettings, optimum_load
    from aeroharvest.display import progress_bar
    from aeroharvest.storage import write_dataset
    from aeroharvest.sweeps import parse_range

    out = netcdf_out(out)
    resolved = resolve_case(case, assignments, no_harvester)
    scales = resolved.scales
    grid = parse_range(loads, log=":" in loads, option="--loads")
    if scales is not None:  # m/s and ohm
        from aeroharvest.model.si_parameters import si_parameter

        speed = si_speed(scales, "--speed", speed)
        grid = grid * si_parameter(resolved, "harvester.R").factor
    check_speed("speed", speed)
    settings = LoadSettings(tolerance=tolerance)
    settings = apply_settings(settings, setting_pairs, {"tolerance": "--tol"}, scales)
    check_work(load_work(resolved, speed, settings, len(grid)))
    check_out(out, "load-matching", force)
    with progress_bar(desc="load", unit="load") as bar:

        def progress(lam: float, power: float) -> None:
            bar.set_postfix(lam=f"{lam:.4g}")
            bar.update()

        result = optimum_load(resolved, speed, grid, settings=settings, progress=progress)
    before_output()
    dataset = result.to_xarray()
    if out is not None:
        with whole():
            write_dataset(dataset if scales is None else load_dataset(dataset, resolved), out)
        click.echo(f"wrote {out}", err=as_json)
    if as_json:
        kinds = {} if scales is None else load_kinds(resolved)
        echo_json(si_document(result.to_dict(), resolved, kinds))
        exit_with_status(result.status)
        return
    document = result.to_dict()
    if scales is not None:
        document = si_document(document, resolved, load_kinds(resolved))
    heads = ("R [ohm]", "P_e [mW]") if scales is not None else ("lambda", "P_e")
    scale = 1e3 if scales is not None else 1.0
    click.echo(f"{heads[0]:>16s}  {heads[1]:>16s}  status ({result.response})")
    for r, p, why in zip(document["loads"], document["powers"], result.point_status, strict=True):
        shown = "nan" if p is None else f"{p * scale:16.8g}"
        click.echo(f"{r:16.8g}  {shown:>16s}  {why}")
    if result.success:
        unit = (" ohm", " mW") if scales is not None else ("", "")
        click.echo(
            f"optimum: {heads[0].split()[0]} = {document['optimum_load']:.8g}{unit[0]}, "
            f"P_e = {document['optimum_power'] * scale:.8g}{unit[1]}"
        )
    click.echo(f"status: {status_text(result.status, result.message)}")
    if scales is not None:
        click.echo(f"        ({message_scales(resolved)}; loads lambda)")
    exit_with_status(result.status)
