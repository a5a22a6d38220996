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
@click.option(
    "--max-speed",
    type=float,
    default=200.0,
    show_default=True,
    help="Highest speed U/(omega_h b) scanned.",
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
    settings = FlutterSettings(max_speed=max_speed, compare_theodorsen=True)
    settings = apply_settings(settings, setting_pairs, {"max_speed": "--max-speed"})
    check_work(flutter_work(settings))
    result = linear_flutter(resolved, settings)
    if as_json:
        echo_json(result.to_dict())
        exit_with_status(result.status)
        return
    click.echo(
        f"case:              {result.case.name} ({result.case.aero.model_name}, "
        f"{result.case.aero.reading}, "
        f"{'with' if result.case.harvester else 'without'} harvester)"
    )
    if result.speed is not None:
        click.echo(f"flutter speed:     {result.speed:.12g}  (U / omega_h b)")
        click.echo(f"flutter frequency: {result.frequency:.12g}  (omega / omega_h)")
        if result.characteristic_residual is not None:
            click.echo(
                f"check:             |det Z(i omega, U)| = {result.characteristic_residual:.1e} "
                f"(relative), p-k growth rate {result.critical_real_part:+.1e}"
            )
    if result.exact_theodorsen_speed is not None and result.speed is not None:
        relative = result.speed / result.exact_theodorsen_speed - 1.0
        click.echo(
            f"exact Theodorsen:  {result.exact_theodorsen_speed:.12g}  (same section; "
            f"{result.case.aero.model_name} differs by {100 * relative:+.3f}%)"
        )
    if result.divergence_speed is not None:
        click.echo(f"divergence speed:  {result.divergence_speed:.12g}")
    click.echo(f"status:            {status_text(result.status, result.message)}")
    exit_with_status(result.status)


@click.command()
@case_options
@click.option(
    "--speeds",
    default="0.05:3:300",
    show_default=True,
    metavar="START:STOP:N",
    help="Speeds U/(omega_h b) (inclusive), or a,b,c.",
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
    count = range_count(speeds)  # before the speeds exist
    check_memory(
        count * 200.0 * len(resolved.state_labels) ** 2,
        f"--speeds with {count:,} speeds",
        "use fewer speeds (the N of START:STOP:N)",
    )
    check_work(eigenvalues_work(count))
    check_out(out, "eigenvalues", force)
    values = parse_range(speeds, option="--speeds")
    for value in values:
        check_speed("speed", float(value))
    result = eigenvalue_sweep(resolved, values)
    if out is not None:
        with whole():
            write_dataset(result.to_xarray(), out)
        click.echo(f"wrote {out}", err=as_json)
    if as_json:
        echo_json(
            {
                "speed": result.speeds.tolist(),
                "growth_rate": result.growth_rate.tolist(),
                "frequency": result.frequency.tolist(),
            }
        )
    elif out is None:
        for u, row in zip(result.speeds, result.eigenvalues, strict=True):
            modes = "  ".join(f"{z.real:+.5f}{z.imag:+.5f}j" for z in row)
            click.echo(f"U = {u:.5g}: {modes}")
