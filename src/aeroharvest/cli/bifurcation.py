"""Commands of the bifurcation analyses: ``hopf``, ``branch`` and ``boundary``."""

from __future__ import annotations

from pathlib import Path

import click

from aeroharvest.cli.app import (
    case_options,
    comma_values,
    echo_json,
    low_high,
    parameter_options,
    resolve_case,
)
from aeroharvest.cli.costs import budget_option, check_work
from aeroharvest.cli.estimates import boundary_work, branch_work, hopf_work
from aeroharvest.cli.settings import apply_settings, setting_option
from aeroharvest.cli.support import (
    before_output,
    check_out,
    check_speed,
    exit_with_status,
    force_option,
    netcdf_out,
    run_kept,
    status_text,
    user_errors,
    whole,
)
from aeroharvest.cli.units import (
    boundary_dataset,
    boundary_kinds,
    branch_kinds,
    dataset_out,
    hopf_kinds,
    message_scales,
    si_continuation,
    si_document,
)
from aeroharvest.validation import ParameterError, check_range


def _check_values(case, key: str, values, flag: str, speed: float | None) -> None:
    """Speeds within the command line's bound, and values of a case key the model can compute
    with (a state matrix that does not overflow): ``--range 0:1e308`` is an input out of range,
    not a numerical failure."""
    import warnings

    import numpy as np

    from aeroharvest.model import AeroelasticSystem
    from aeroharvest.model.keys import MAX_KEY_VALUE, value_of, with_values

    if key == "speed":
        for v in values:
            check_speed(flag, v)
        return
    for v in values:
        # no physical coefficient is near 1e100; the analyses' products of such would overflow
        check_range(f"{flag} {key}", v, at_least=-MAX_KEY_VALUE, at_most=MAX_KEY_VALUE)
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            try:
                matrix = AeroelasticSystem(with_values(case, {key: float(v)})).state_matrix(
                    1.0 if speed is None else speed
                )
            except (ParameterError, TypeError):
                continue  # the analysis says what is wrong with it
        if not np.all(np.isfinite(matrix)):
            raise ParameterError(
                f"{flag} {key} = {v:g} is too large for the model (its state matrix overflows "
                f"there): give values of the key's physical size (the case has "
                f"{value_of(case, key):g})"
            )


def _hopf_si_text(result, sip, case) -> None:
    """A Hopf point of an SI case, in SI."""
    scales = case.scales
    if result.value is not None:
        click.echo(f"Hopf {sip.si_key}:  {sip.si(result.value):.12g} {sip.unit}")
        click.echo(
            f"frequency:            {scales.hertz(result.frequency):.12g} Hz "
            f"({result.frequency * scales.omega_h:.12g} rad/s)"
        )
        click.echo(
            f"crossing rate sigma:  {result.crossing_rate * scales.omega_h * sip.factor:.8g} "
            f"1/s per {sip.unit}"
        )
    if result.first_lyapunov_coefficient is not None:
        click.echo(
            f"l1:                   {result.first_lyapunov_coefficient:.8g}  (dimensionless)"
        )
    if result.amplitude_coefficient is not None:
        click.echo(
            f"K_h:                  {result.amplitude_coefficient * scales.b**2 * sip.factor:.8g}"
            f" m^2 per {sip.unit}  (A_h^2 = K_h (p - p_H))"
        )
    click.echo(f"criticality:          {result.criticality}")
    click.echo(f"status: {status_text(result.status, result.message)}")
    click.echo(f"        ({message_scales(case)})")


#: Settings ``hopf`` does not take by ``--setting``: the speed range is ``--range``, and the
#: exact-Theodorsen comparison is ``flutter``'s.
HOPF_OWN = {
    "min_speed": "--range",
    "max_speed": "--range",
    "compare_theodorsen": "the flutter command",
}


@click.command()
@case_options
@parameter_options
@click.option("--range", "search_range", default=None, metavar="LOW:HIGH", help="Search range.")
@click.option("--json", "as_json", is_flag=True, help="Print the result as JSON.")
@setting_option(
    "aeroharvest.analysis.linear.common.FlutterSettings", "min_speed,max_speed,compare_theodorsen"
)
@budget_option
@user_errors
def hopf(
    case, assignments, no_harvester, parameter, speed, search_range, as_json, setting_pairs=()
) -> None:
    """Hopf point, first Lyapunov coefficient l1 and criticality (super- or subcritical)."""
    from aeroharvest.analysis.bifurcation.hopf import hopf as find
    from aeroharvest.analysis.linear.common import FlutterSettings

    resolved = resolve_case(case, assignments, no_harvester)
    bounds = None if search_range is None else low_high(search_range, "--range")
    sip, given = si_continuation(resolved, parameter, {"speed": speed, "range": bounds})
    if sip is not None:
        parameter, speed, bounds = sip.key, given["speed"], given["range"]
    if speed is not None:
        check_speed("--speed", speed)
    if bounds is not None:
        _check_values(resolved, parameter, bounds, "--range", speed)
    settings = apply_settings(FlutterSettings(), setting_pairs, HOPF_OWN, resolved.scales)
    check_work(hopf_work(settings if parameter == "speed" else None))
    result = find(resolved, parameter, speed=speed, range=bounds, settings=settings)
    before_output()
    if as_json:
        kinds = {} if sip is None else hopf_kinds(sip, resolved.scales)
        echo_json(si_document(result.to_dict(), resolved, kinds))
    elif sip is not None:
        _hopf_si_text(result, sip, resolved)
    else:
        name = "speed" if parameter == "speed" else parameter
        if result.value is not None:
            click.echo(f"Hopf {name}:          {result.value:.12g}")
            click.echo(f"frequency:            {result.frequency:.12g}  (omega / omega_h)")
            click.echo(f"crossing rate sigma:  {result.crossing_rate:.8g}  (dRe(lambda)/d{name})")
        if result.first_lyapunov_coefficient is not None:
            click.echo(f"l1:                   {result.first_lyapunov_coefficient:.8g}")
        if result.amplitude_coefficient is not None:
            click.echo(
                f"K_h:                  {result.amplitude_coefficient:.8g}  (A_h^2 = K_h (p - p_H))"
            )
        click.echo(f"criticality:          {result.criticality}")
        click.echo(f"status: {status_text(result.status, result.message)}")
    exit_with_status(result.status)


@click.command()
@case_options
@parameter_options
@click.option(
    "--to", "stop", type=float, required=True, help="Continue until the parameter reaches this."
)
@click.option(
    "--at", "at", default=None, metavar="V1,V2,...", help="Points located exactly at these values."
)
@click.option(
    "--max-points", type=int, default=200, show_default=True, help="Most points on the branch."
)
@click.option(
    "--from-lco",
    "from_lco",
    type=float,
    default=None,
    metavar="SPEED",
    help="Start from the cycle lco finds at SPEED (default: the Hopf point).",
)
@click.option(
    "--hopf-range",
    default=None,
    metavar="LOW:HIGH",
    help="Where to look for the Hopf point the branch starts from (of the speed or the key).",
)
@click.option(
    "--switch",
    "switch",
    default=None,
    metavar="LABEL",
    help="Then switch at this branch point of the branch (BP1) onto the branch crossing it, and "
    "report that one.",
)
@click.option(
    "--switch-to",
    "switch_to",
    type=float,
    default=None,
    help="Where the switched branch ends (the parameter's value; required with --switch).",
)
@click.option(
    "--side",
    type=click.Choice(["1", "-1"]),
    default="1",
    show_default=True,
    help="Which way along the switched branch (the two mirror-image cycles of a symmetric case).",
)
@click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Write the branch to FILE.nc (.nc is added to a FILE without a suffix).",
)
@force_option
@click.option("--json", "as_json", is_flag=True, help="Print the branch as JSON.")
@setting_option("aeroharvest.analysis.bifurcation.branch.ContinuationSettings")
@budget_option
@user_errors
def branch(
    case,
    assignments,
    no_harvester,
    parameter,
    speed,
    stop,
    at,
    max_points,
    from_lco,
    hopf_range,
    switch,
    switch_to,
    side,
    out,
    force,
    as_json,
    setting_pairs=(),
) -> None:
    """Continue a branch of limit cycles: amplitudes, powers, stability, folds, branch points,
    period doublings, tori (--switch: then the branch crossing it at a branch point).

    Ctrl-C (or SIGTERM) stops it at its next point: the branch found until then is printed and
    written, with the status "interrupted" (exit code 130, 143).
    """
    from aeroharvest.analysis.bifurcation.branch import ContinuationSettings
    from aeroharvest.analysis.bifurcation.case_branch import continue_cycles, switch_branch
    from aeroharvest.analysis.cycles.common import LimitCycle
    from aeroharvest.analysis.cycles.limit_cycle import limit_cycle
    from aeroharvest.display import progress_bar
    from aeroharvest.storage import write_dataset

    resolved = resolve_case(case, assignments, no_harvester)
    out = netcdf_out(out)
    check_out(out, "branch", force)
    at_values = comma_values(at, "--at")
    bounds = None if hopf_range is None else low_high(hopf_range, "--hopf-range")
    if (switch is None) != (switch_to is None):
        raise ParameterError("--switch and --switch-to go together: give both, or neither")
    given = {"stop": stop, "at": at_values, "range": bounds, "speed": speed, "from_lco": from_lco}
    sip, given = si_continuation(resolved, parameter, given | {"switch_to": switch_to})
    if sip is not None:
        parameter = sip.key
        stop, at_values, bounds = given["stop"], given["at"], given["range"]
        speed, from_lco, switch_to = given["speed"], given["from_lco"], given["switch_to"]
    if speed is not None:
        check_speed("--speed", speed)
    if from_lco is not None:
        check_speed("--from-lco", from_lco)
    _check_values(resolved, parameter, [stop], "--to", speed)
    _check_values(resolved, parameter, at_values, "--at", speed)
    if bounds is not None:
        _check_values(resolved, parameter, bounds, "--hopf-range", speed)
    settings = apply_settings(ContinuationSettings(), setting_pairs, scales=resolved.scales)
    check_work(branch_work(resolved, max_points, from_lco))
    start: str | LimitCycle = "hopf"
    if from_lco is not None:
        cycle = limit_cycle(resolved, speed=from_lco)
        if not cycle.success:
            raise ParameterError(
                f"--from-lco {from_lco:g}: no limit cycle there ({cycle.status}: {cycle.message})"
            )
        start = cycle
    with progress_bar(total=max_points, desc="branch", unit="point") as bar:

        def progress(point):
            bar.set_postfix(value=f"{point.value:.6g}")
            bar.update()

        result = continue_cycles(
            resolved,
            start,
            parameter,
            speed=speed,
            stop=stop,
            at=at_values,
            max_points=max_points,
            hopf_range=bounds,
            settings=settings,
            progress=progress,
        )
        if switch is not None and result.status != "interrupted":  # (stopped: said as it is)
            result = switch_branch(
                result,
                switch,
                stop=switch_to,
                side=int(side),
                at=at_values,
                max_points=max_points,
                progress=progress,
            )
    if out is not None:
        with whole():
            write_dataset(dataset_out(result.to_xarray(), resolved, sip), out)
        click.echo(f"wrote {out}", err=as_json)
    if as_json:
        kinds = {} if sip is None else branch_kinds(sip, resolved.scales)
        echo_json(si_document(result.to_dict(), resolved, kinds))
    elif sip is not None:
        _branch_si_text(result, sip, resolved)
    else:
        click.echo(f"{'value':>14s} {'period':>12s} {'A_h':>12s} {'P_e':>12s}  stable  |mu|max")
        for p in result.points:
            click.echo(
                f"{p.value:14.8g} {p.period:12.8g} {p.amplitude.get('h', float('nan')):12.6g} "
                f"{p.power.get('P_e', float('nan')):12.6g}  {'yes' if p.stable else 'no ':3s}    "
                f"{p.max_multiplier:.6f} {p.label}"
            )
        for b in result.bifurcations:
            click.echo(
                f"{b.label} {b.type} at {b.point.value:.10g} "
                f"(A_h = {b.point.amplitude.get('h'):.6g}){_guessed(b)}"
            )
        click.echo(f"status: {status_text(result.status, result.message)}")
    exit_with_status(result.status)


def _guessed(bifurcation) -> str:
    """What a bifurcation's line adds where its location did not close to the tolerance."""
    return "" if bifurcation.located else " (not located to the tolerance: the best point found)"


def _branch_si_text(result, sip, case) -> None:
    """A branch of an SI case, in SI (periods s, amplitudes mm, powers mW)."""
    scales = case.scales
    value = f"{sip.si_key} [{sip.unit}]"
    click.echo(
        f"{value:>18s} {'period [s]':>12s} {'A_h [mm]':>12s} {'P_e [mW]':>12s}  stable  |mu|max"
    )
    for p in result.points:
        amplitude = 1e3 * scales.b * p.amplitude.get("h", float("nan"))
        power = 1e3 * scales.power * p.power.get("P_e", float("nan"))
        click.echo(
            f"{sip.si(p.value):18.10g} {p.period * scales.time:12.8g} {amplitude:12.6g} "
            f"{power:12.6g}  {'yes' if p.stable else 'no ':3s}    {p.max_multiplier:.6f} {p.label}"
        )
    for b in result.bifurcations:
        amplitude = 1e3 * scales.b * b.point.amplitude.get("h", float("nan"))
        click.echo(
            f"{b.label} {b.type} at {sip.si(b.point.value):.10g} {sip.unit} "
            f"(A_h = {amplitude:.6g} mm){_guessed(b)}"
        )
    click.echo(f"status: {status_text(result.status, result.message)}")
    click.echo(f"        ({message_scales(case)})")


def _boundary_si_text(result, sip, case) -> None:
    """A Hopf boundary of an SI case, in SI."""
    speed = case.scales.speed
    head = f"{sip.si_key} [{sip.unit}]"
    click.echo(f"{head:>22s} {'Hopf speed [m/s]':>17s} {'l1':>12s}  criticality   fold [m/s]")
    for p in result.points:
        l1 = p.hopf.first_lyapunov_coefficient
        hopf = p.hopf.value * speed if p.hopf.value is not None else float("nan")
        fold = f"{p.fold * speed:.8g}" if p.fold is not None else ""
        click.echo(
            f"{sip.si(p.value):22.10g} {hopf:17.10g} {l1 if l1 is not None else float('nan'):12.6g}"
            f"  {str(p.hopf.criticality):13s} {fold}"
        )
    for p in result.bautin:
        click.echo(
            f"Bautin point at {sip.si_key} = {sip.si(p.value):.10g} {sip.unit}, Hopf speed "
            f"{p.hopf.value * speed:.10g} m/s"
        )
    click.echo(f"status: {status_text(result.status, result.message)}")
    click.echo(f"        ({message_scales(case)})")


@click.command()
@case_options
@click.option(
    "--param",
    "second",
    required=True,
    metavar="KEY=LOW:HIGH",
    help="The second parameter and its range.",
)
@click.option(
    "--points", type=int, default=21, show_default=True, help="Values of the second parameter."
)
@click.option(
    "--folds", is_flag=True, help="Also the fold of cycles where the Hopf point is subcritical."
)
@click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Write to FILE.nc (.nc is added to a FILE without a suffix).",
)
@force_option
@click.option("--json", "as_json", is_flag=True, help="Print the boundary as JSON.")
@budget_option
@user_errors
def boundary(case, assignments, no_harvester, second, points, folds, out, force, as_json) -> None:
    """The Hopf (flutter) boundary against a second parameter, with l1 and Bautin points.

    Ctrl-C (or SIGTERM) stops it at its next value: the values done until then are printed and
    written, with the status "interrupted" (exit code 130, 143). With --out FILE the values are
    kept in FILE.steps as they are made, and the same command run again resumes after them.
    """
    import numpy as np

    from aeroharvest.analysis.bifurcation.boundary import BoundaryPoint, hopf_boundary

    if "=" not in second:
        raise ParameterError(
            f"--param {second!r}: write KEY=LOW:HIGH, e.g. stiffness.pitch.cubic=-3:3"
        )
    key, text = second.split("=", 1)
    key = key.strip()
    low, high = low_high(text, "--param")
    if points < 2:
        raise ParameterError(f"--points {points}: at least 2")
    out = netcdf_out(out)
    check_out(out, "boundary", force)
    resolved = resolve_case(case, assignments, no_harvester)
    sip, given = si_continuation(resolved, key, {"range": (low, high)})
    if sip is not None:
        key, (low, high) = sip.key, given["range"]
    _check_values(resolved, key, (low, high), "--param", None)
    check_work(boundary_work(resolved, points, folds))
    values = np.linspace(low, high, points)
    result = run_kept(
        out,
        force,
        ("boundary", resolved, BoundaryPoint, key, values, folds),
        {"total": points, "desc": "boundary", "unit": "point"},
        lambda progress, done, keep: hopf_boundary(
            resolved, key, values, folds=folds, progress=progress, done=done, keep=keep
        ),
        as_json,
        None if sip is None else lambda done: boundary_dataset(done.to_xarray(), sip, resolved),
    )
    if as_json:
        kinds = {} if sip is None else boundary_kinds(sip, resolved.scales)
        echo_json(si_document(result.to_dict(), resolved, kinds))
        exit_with_status(result.status)
        return
    if sip is not None:
        _boundary_si_text(result, sip, resolved)
        exit_with_status(result.status)
        return
    click.echo(f"{key:>16s} {'Hopf speed':>14s} {'l1':>12s}  criticality   fold")
    for p in result.points:
        l1 = p.hopf.first_lyapunov_coefficient
        click.echo(
            f"{p.value:16.8g} {p.hopf.value if p.hopf.value is not None else float('nan'):14.10g} "
            f"{l1 if l1 is not None else float('nan'):12.6g}  {str(p.hopf.criticality):13s} "
            f"{p.fold if p.fold is not None else ''}"
        )
    for p in result.bautin:
        click.echo(f"Bautin point at {key} = {p.value:.10g}, Hopf speed {p.hopf.value:.10g}")
    click.echo(f"status: {status_text(result.status, result.message)}")
    exit_with_status(result.status)
