"""The limit-cycle command: ``lco``."""

from __future__ import annotations

from pathlib import Path

import click

from aeroharvest.cli.app import (
    METHODS,
    case_options,
    echo_json,
    resolve_case,
)
from aeroharvest.cli.costs import budget_option, check_work
from aeroharvest.cli.estimates import lco_work
from aeroharvest.cli.progress import settling_bar
from aeroharvest.cli.settings import apply_settings, setting_option
from aeroharvest.cli.support import (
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


@click.command()
@case_options
@click.option("--speed", type=float, required=True, help="Speed U/(omega_h b).")
@click.option("--method", type=click.Choice(METHODS), default="rkf45", show_default=True)
@click.option("--dt", type=float, default=None, help="RK4 step (default 0.02).")
@click.option("--rtol", type=float, default=None, help="Adaptive methods (default 1e-10).")
@click.option("--atol", type=float, default=None, help="Adaptive methods (default 1e-12).")
@click.option(
    "--max-time",
    type=float,
    default=50_000.0,
    show_default=True,
    help="Longest time to wait for the cycle to settle.",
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
    integrator = IntegratorSettings.from_options(
        CycleSettings().integrator, method=method, dt=dt, rtol=rtol, atol=atol
    )
    settings = CycleSettings(integrator=integrator, max_time=max_time)
    own = {"max_time": "--max-time", "method": "--method", "dt": "--dt", "rtol": "--rtol"}
    settings = apply_settings(settings, setting_pairs, own | {"atol": "--atol"})
    integrator = settings.integrator
    check_speed("speed", speed)
    resolved = resolve_case(case, assignments, no_harvester)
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
    if out is not None:
        with whole():
            write_dataset(result.to_xarray(), out)
    if as_json:
        echo_json(result.to_dict())
        exit_with_status(result.status)
        return
    click.echo(f"status: {status_text(result.status, result.message)}")
    if result.success:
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
