"""Commands in time: ``simulate``, the paper's ``search`` and the hysteresis ``march``."""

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
from aeroharvest.cli.estimates import march_work, search_runs, search_work, simulate_work
from aeroharvest.cli.progress import running
from aeroharvest.cli.settings import apply_settings, setting_option
from aeroharvest.cli.support import (
    MAX_SEARCH_RUNS,
    before_output,
    check_history_memory,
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
    dataset_out,
    message_scales,
    range_in_groups,
    si_document,
    si_speed,
    si_times,
    state_factor,
)
from aeroharvest.model.scales import STATE_KINDS
from aeroharvest.validation import ParameterError

#: How a march's fields convert for an SI case.
MARCH_KINDS = {
    "speeds": "speed",
    "up": {"amplitude_h": "length"},
    "down": {"amplitude_h": "length"},
}

#: The search's own flags: ``--setting`` refuses their keys (one value, one place).
SEARCH_FLAGS = {
    "tolerance": "--tol",
    "relative": "--absolute",
    "t_end": "--t-end",
    "signal": "--signal",
    "start_speed": "--start",
    "speed_step": "--step",
    "max_speed": "--max-speed",
    "speed_tol": "--speed-tol",
    "method": "--method",
    "dt": "--dt",
}


@click.command()
@case_options
@click.option("--speed", type=float, required=True, help="Speed U/(omega_h b); m/s for an SI case.")
@click.option(
    "--t-end",
    type=float,
    default=None,
    help="End time omega_h t [default: 200]; in s for an SI case [default: 200/omega_h].",
)
@click.option("--method", type=click.Choice(METHODS), default="rk4", show_default=True)
@click.option("--dt", type=float, default=None, help="RK4 step (default 0.02; s for an SI case).")
@click.option("--rtol", type=float, default=None, help="Adaptive methods (default 1e-10).")
@click.option("--atol", type=float, default=None, help="Adaptive methods (default 1e-12).")
@click.option(
    "--save-every",
    type=click.IntRange(min=1),
    default=None,
    help="RK4: keep every N-th step (default 1).",
)
@click.option(
    "--fma",
    is_flag=True,
    help="Fuse multiplies and adds (faster; results differ in the last bits).",
)
@click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Write the history to FILE.nc (NetCDF) or FILE.csv (.nc is added to a FILE without a "
    "suffix).",
)
@click.option(
    "--window",
    type=float,
    default=None,
    help="The final stretch of the run its mean powers and extrema are taken over [default: a "
    "quarter of the run; in s for an SI case].",
)
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON.")
@force_option
@setting_option("aeroharvest.integrators.settings.IntegratorSettings", "method,dt,rtol,atol,fma")
@budget_option
@user_errors
def simulate(
    case,
    assignments,
    no_harvester,
    speed,
    t_end,
    method,
    dt,
    rtol,
    atol,
    save_every,
    fma,
    out,
    window,
    as_json,
    force,
    setting_pairs=(),
) -> None:
    """Simulate a time history at one speed (a summary on stdout; the history to --out).

    The summary has the mean powers (P_h, P_alpha, P_e into the load and, with a [forcing],
    P_forcing put in) and the extrema of every state over the final --window of the run."""
    from aeroharvest.analysis.time.simulate import simulate as run_simulation
    from aeroharvest.analysis.time.window import window_summary
    from aeroharvest.integrators.driver import MAX_TIME
    from aeroharvest.resources import (
        SHARE,
        available_memory,
        check_memory,
        time_history_bytes,
        time_history_samples,
    )
    from aeroharvest.validation import check_range

    out = netcdf_out(out, ".csv")
    from aeroharvest.integrators import IntegratorSettings

    resolved = resolve_case(case, assignments, no_harvester)
    scales = resolved.scales
    if scales is not None:  # m/s and s
        speed, t_end, dt = _si_run(scales, speed, t_end, dt, method)
    t_end = 200.0 if t_end is None else t_end
    check_speed("speed", speed)
    check_range("t_end", t_end, above=0.0, at_most=MAX_TIME)
    if window is not None and scales is not None:
        window = window / scales.time  # s to tau
    window = t_end / 4 if window is None else window
    check_range("--window", window, above=0.0, at_most=t_end, meaning="no longer than the run")
    if dt is not None:
        check_range("dt", dt, above=0.0)
    samples = time_history_samples(t_end, method=method, dt=dt, save_every=save_every)
    states = len(resolved.state_labels) + (2 if resolved.forcing is not None else 0)  # phase
    needed = time_history_bytes(samples, states)
    every = math.ceil(needed / (SHARE * (available_memory() or needed)) * (save_every or 1))
    check_memory(
        needed,
        f"--t-end {t_end:g} ({samples:,.0f} samples of {states} states)",
        (
            f"keep every N-th step with --save-every N (N >= {every}), or shorten --t-end"
            if method == "rk4"
            else "shorten --t-end, or use --method rk4 with --save-every N"
        ),
    )
    integrator = IntegratorSettings.from_options(
        method=method, dt=dt, rtol=rtol, atol=atol, fma=fma or None
    )
    own = {"method": "--method", "dt": "--dt", "rtol": "--rtol", "atol": "--atol"}
    integrator = apply_settings(integrator, setting_pairs, own | {"fma": "--fma"}, scales)
    work = simulate_work(resolved, speed, t_end, integrator, save_every)
    check_work(work)
    check_out(out, "time-history", force)
    with running("simulate", work):
        result = run_simulation(
            resolved, speed=speed, t_end=t_end, integrator=integrator, save_every=save_every
        )
    summary = window_summary(result, min(window, float(result.t[-1] - result.t[0])))
    before_output()
    if as_json:
        echo_json(
            si_document(result.to_dict() | (summary or {}), resolved, _simulate_kinds(result))
        )
        _written(result, out, scales, err=True)
        exit_with_status(result.status)
        return
    click.echo(f"status: {status_text(result.status, result.message)}")
    if scales is not None:
        click.echo(f"        ({message_scales(resolved)})")
    factors = [state_factor(scales, label) for label in result.labels]
    time_factor, time_unit = (1.0, "") if scales is None else (scales.time, " s")
    click.echo(
        f"samples: {len(result.t)} to t = {result.t[-1] * time_factor:.6g}{time_unit} "
        f"({result.method})"
    )
    final = ", ".join(
        f"{k} = {v * f:.6g}{u}"
        for k, v, (f, u) in zip(result.labels, result.y[-1], factors, strict=True)
    )
    click.echo(f"final state: {final}")
    largest = ", ".join(
        f"{k} = {abs(result.y[:, i]).max() * factors[i][0]:.6g}{factors[i][1]}"
        for i, k in enumerate(result.labels[:2])
    )
    click.echo(f"largest |state|: {largest}")
    if summary is not None:
        _echo_window(summary, result, scales)
    _written(result, out, scales)
    exit_with_status(result.status)


def _written(result, out: Path | None, scales, err: bool = False) -> None:
    """The history to ``out`` (in SI for an SI case), if asked for; ``err``: said on stderr."""
    from aeroharvest.storage import write_time_history

    if out is not None:
        with whole():
            write_time_history(result, out, scales)
        click.echo(f"wrote {out}", err=err)


def _simulate_kinds(result) -> dict:
    """How a simulation's summary converts for an SI case."""
    states = {label: kind for label, kind in STATE_KINDS.items() if label in result.labels}
    return {
        "speed": "speed",
        "t_end": "time",
        "final_state": states,
        "window": ["time"],
        "window_means": dict.fromkeys(("P_h", "P_alpha", "P_e", "P_forcing"), "power"),
        "extrema": {label: {"min": kind, "max": kind} for label, kind in states.items()},
    }


def _echo_window(summary: dict, result, scales) -> None:
    """The window's mean powers and extrema, as text."""
    start, stop = summary["window"]
    time_factor, time_unit = (1.0, "") if scales is None else (scales.time, " s")
    power_factor, power_unit = (1.0, "") if scales is None else (scales.power * 1e3, " mW")
    means = ", ".join(
        f"{name} = {value * power_factor:.6g}{power_unit}"
        for name, value in summary["window_means"].items()
    )
    click.echo(
        f"mean powers over t = {start * time_factor:.6g} to {stop * time_factor:.6g}{time_unit}: "
        f"{means} (the means of its halves differ by {summary['window_change']:.2g} of the "
        "largest)"
    )
    ranges = []
    for label, bounds in summary["extrema"].items():
        factor, unit = state_factor(scales, label)
        ranges.append(f"{label} {bounds['min'] * factor:.6g} to {bounds['max'] * factor:.6g}{unit}")
    click.echo(f"extrema over the window: {', '.join(ranges)}")


def _si_run(scales, speed: float, t_end: float | None, dt: float | None, method: str):
    """An SI case's ``--speed`` (m/s), ``--t-end`` and ``--dt`` (s) in the groups
    (:func:`~aeroharvest.cli.units.si_times`)."""
    t_end, dt = si_times(scales, t_end, dt, method, "--t-end", 200.0)
    return si_speed(scales, "--speed", speed), t_end, dt


@click.command()
@case_options
@click.option(
    "--tol",
    "tolerance",
    type=float,
    default=1e-3,
    show_default=True,
    help="E of Eq. (5) (with --absolute, in the signal's unit: m for h in an SI case).",
)
@click.option(
    "--absolute", is_flag=True, help="E is absolute (default: relative to the last peak)."
)
@click.option(
    "--t-end",
    type=float,
    default=None,
    help="Simulated time per run [default: 1000; in s for an SI case, 1000/omega_h].",
)
@click.option("--signal", default="h", show_default=True, help="State whose peaks are compared.")
@click.option(
    "--start",
    "start_speed",
    type=float,
    default=None,
    help="First speed U/(omega_h b) run [default: 1] (m/s for an SI case).",
)
@click.option(
    "--step",
    "speed_step",
    type=float,
    default=None,
    help="Speed increment between runs until the criterion holds [default: 0.05] (m/s for an "
    "SI case).",
)
@click.option(
    "--max-speed",
    type=float,
    default=None,
    help="Last speed tried [default: 10] (m/s for an SI case).",
)
@click.option(
    "--speed-tol",
    type=float,
    default=None,
    help="Width of the final bisection bracket on the speed [default: 1e-5] (m/s for an SI case).",
)
@click.option("--method", type=click.Choice(METHODS), default="rk4", show_default=True)
@click.option("--dt", type=float, default=None, help="RK4 step (default 0.02; s for an SI case).")
@click.option("--json", "as_json", is_flag=True, help="Print the result as JSON.")
@setting_option(
    "aeroharvest.analysis.time.search.SearchSettings",
    "tolerance,relative,t_end,signal,start_speed,speed_step,max_speed,speed_tol,method,dt",
)
@budget_option
@user_errors
def search(
    case,
    assignments,
    no_harvester,
    tolerance,
    absolute,
    t_end,
    signal,
    start_speed,
    speed_step,
    max_speed,
    speed_tol,
    method,
    dt,
    as_json,
    setting_pairs=(),
) -> None:
    """The paper's nonlinear flutter speed (sequential search, Eq. 5), beside the Hopf speed.

    Ctrl-C (or SIGTERM) stops it at its next run: the runs made until then are printed, with the
    status "interrupted" (exit code 130, 143).
    """
    from aeroharvest.analysis.time.search import SearchSettings, nonlinear_flutter_search
    from aeroharvest.display import progress_bar
    from aeroharvest.integrators import IntegratorSettings

    resolved = resolve_case(case, assignments, no_harvester)
    scales = resolved.scales
    speeds = [start_speed, speed_step, max_speed, speed_tol]
    if scales is not None:  # m/s and s
        flags = ("--start", "--step", "--max-speed", "--speed-tol")
        speeds = [
            None if u is None else si_speed(scales, f, u, positive=f in ("--step", "--speed-tol"))
            for u, f in zip(speeds, flags, strict=True)
        ]
        t_end, dt = si_times(scales, t_end, dt, method, "--t-end", 1000.0)
        if absolute:  # E in the signal's unit (m for h)
            tolerance = tolerance / state_factor(scales, signal)[0]
    start_speed, speed_step, max_speed, speed_tol = (
        default if u is None else u
        for u, default in zip(speeds, (1.0, 0.05, 10.0, 1e-5), strict=True)
    )
    t_end = 1000.0 if t_end is None else t_end
    settings = SearchSettings(
        tolerance=tolerance,
        relative=not absolute,
        t_end=t_end,
        signal=signal,
        start_speed=start_speed,
        speed_step=speed_step,
        max_speed=max_speed,
        speed_tol=speed_tol,
        integrator=IntegratorSettings.from_options(method=method, dt=dt),
    )
    settings = apply_settings(settings, setting_pairs, SEARCH_FLAGS, resolved.scales)
    runs = (max_speed - start_speed) / speed_step
    if runs > MAX_SEARCH_RUNS:
        raise ParameterError(
            f"--start {start_speed:g} to --max-speed {max_speed:g} by --step {speed_step:g} is "
            f"{runs:.3g} runs, more than {MAX_SEARCH_RUNS:,}: raise --step or lower --max-speed"
        )
    check_speed("search.max_speed", max_speed)
    check_history_memory(
        f"each run of --t-end {t_end:g}"
        + (f" with --dt {settings.integrator.dt:g}" if method == "rk4" else ""),
        t_end,
        method,
        settings.integrator.dt,
        len(resolved.state_labels),
        "shorten --t-end" + (" or raise --dt" if method == "rk4" else ""),
    )
    check_work(search_work(resolved, settings))
    with progress_bar(
        total=search_runs(settings), desc="search", unit="run", disable=None, leave=False
    ) as bar:

        def progress(evaluation):
            bar.set_postfix(speed=f"{evaluation.speed:.6f}")
            bar.update()

        result = nonlinear_flutter_search(resolved, settings, progress=progress)
    if as_json:
        echo_json(si_document(result.to_dict(), resolved, _search_kinds(signal, absolute)))
        exit_with_status(result.status)
        return
    if scales is not None:
        _search_si_text(result, resolved, settings)
        exit_with_status(result.status)
        return
    click.echo(f"nonlinear flutter speed: {result.speed}  (paper's criterion, Eq. 5)")
    click.echo(f"Hopf (linear) speed:     {result.hopf_speed}")
    if result.difference is not None:
        click.echo(f"difference:              {result.difference:+.6g}")
    click.echo(
        f"settings: E = {tolerance:g} ({'absolute' if absolute else 'relative'}), "
        f"t_end = {t_end:g}, signal = {signal}, start = {start_speed:g}, "
        f"step = {speed_step:g}, method = {method}"
        + (f", dt = {settings.integrator.dt:g}" if method == "rk4" else "")
    )
    click.echo(f"status: {status_text(result.status, result.message)}")
    exit_with_status(result.status)


def _search_kinds(signal: str, absolute: bool) -> dict:
    """How a search's fields convert for an SI case (peaks in the signal's unit)."""
    from aeroharvest.model.scales import STATE_KINDS

    peak = STATE_KINDS.get(signal, (1.0, "1"))
    evaluation = {"speed": "speed", "difference": peak, "last_peak": peak}
    if absolute:
        evaluation["objective"] = peak
    return {
        "nonlinear_flutter_speed": "speed",
        "hopf_speed": "speed",
        "difference": "speed",
        "evaluations": [evaluation],
    }


def _search_si_text(result, case, settings) -> None:
    """A search of an SI case, in m/s and s."""
    scales = case.scales

    def speed(value):
        return "none" if value is None else f"{value * scales.speed:.8g} m/s"

    click.echo(f"nonlinear flutter speed: {speed(result.speed)}  (paper's criterion, Eq. 5)")
    click.echo(f"Hopf (linear) speed:     {speed(result.hopf_speed)}")
    if result.difference is not None:
        click.echo(f"difference:              {result.difference * scales.speed:+.6g} m/s")
    integrator = settings.integrator
    factor, unit = (1.0, "") if settings.relative else state_factor(scales, settings.signal)
    click.echo(
        f"settings: E = {settings.tolerance * factor:g}{unit} "
        f"({'relative' if settings.relative else 'absolute'}), "
        f"t_end = {settings.t_end * scales.time:g} s, signal = {settings.signal}, start = "
        f"{speed(settings.start_speed)}, step = {speed(settings.speed_step)}, method = "
        f"{integrator.method}"
        + (f", dt = {integrator.dt * scales.time:.6g} s" if integrator.method == "rk4" else "")
    )
    click.echo(f"status: {status_text(result.status, result.message)}")
    click.echo(f"        ({message_scales(case)})")


@click.command()
@case_options
@click.option(
    "--speeds",
    required=True,
    metavar="LOW:HIGH:N",
    help="Speeds swept up, then down (m/s for an SI case).",
)
@click.option(
    "--settle",
    type=float,
    default=None,
    help="Time run at each speed [default: 2000; in s for an SI case, 2000/omega_h].",
)
@click.option(
    "--window",
    type=float,
    default=None,
    help="Amplitude over the last WINDOW [default: 200; in s for an SI case, 200/omega_h].",
)
@click.option("--dt", type=float, default=None, help="RK4 step (default 0.02; s for an SI case).")
@click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Write to FILE.nc (.nc is added to a FILE without a suffix).",
)
@force_option
@click.option("--json", "as_json", is_flag=True, help="Print the sweep as JSON.")
@setting_option("aeroharvest.analysis.time.march.MarchSettings", "settle_time,window,dt")
@budget_option
@user_errors
def march(
    case,
    assignments,
    no_harvester,
    speeds,
    settle,
    window,
    dt,
    out,
    force,
    as_json,
    setting_pairs=(),
) -> None:
    """Hysteresis by brute force: march up in speed, each run from the last state, then down.

    Ctrl-C (or SIGTERM) stops it at its next run: the runs made until then are printed and
    written (the others nan, status "interrupted"; exit code 130, 143). With --out FILE the runs
    are kept in FILE.steps as they are made, and the same command run again resumes after them.
    """
    from aeroharvest.analysis.time.march import MarchRun, MarchSettings
    from aeroharvest.analysis.time.march import march as run_march
    from aeroharvest.integrators import IntegratorSettings
    from aeroharvest.sweeps import parse_range

    resolved = resolve_case(case, assignments, no_harvester)
    scales = resolved.scales
    if scales is not None:  # s; RK4's default step divides the settling time
        window = None if window is None else window / scales.time
        settle, dt = si_times(scales, settle, dt, "rk4", "--settle", 2000.0)
    settings = MarchSettings(
        settle_time=2000.0 if settle is None else settle,
        window=200.0 if window is None else window,
        integrator=IntegratorSettings.from_options(dt=dt),
    )
    own = {"settle_time": "--settle", "window": "--window", "dt": "--dt"}
    settings = apply_settings(settings, setting_pairs, own, scales)
    estimated = speeds if scales is None else range_in_groups(speeds, 1.0 / scales.speed)
    check_work(march_work(resolved, estimated, settings))  # before the speeds exist
    values = parse_range(speeds, option="--speeds")
    if scales is not None:  # m/s
        import numpy as np

        values = np.array([si_speed(scales, "--speeds", float(u)) for u in values])
    for value in values:
        check_speed("--speeds", float(value))
    out = netcdf_out(out)
    check_out(out, "march", force)
    result = run_kept(
        out,
        force,
        ("march", resolved, MarchRun, values, settings),
        {"total": 2 * len(values), "desc": "march", "unit": "run"},
        lambda progress, done, keep: run_march(
            resolved, values, settings, progress=progress, done=done, keep=keep
        ),
        as_json,
        lambda done: dataset_out(done.to_xarray(), resolved),
    )
    if as_json:
        echo_json(si_document(result.to_dict(), resolved, MARCH_KINDS))
        exit_with_status(result.status)
        return
    speed_unit, amplitude = ("m/s", 1e3 * scales.b) if scales is not None else ("", 1.0)
    heads = (
        ("speed [m/s]", "A_h up [mm]", "A_h down [mm]")
        if scales
        else ("speed", "A_h up", "A_h down")
    )
    click.echo(f"{heads[0]:>12s} {heads[1]:>12s} {heads[2]:>12s}  {'up':16s} down")
    rows = zip(
        result.speeds, result.up, result.down, result.up_status, result.down_status, strict=True
    )
    speed_factor = 1.0 if scales is None else scales.speed
    for u, a, b, up, down in rows:  # each run's status: which amplitudes are answers
        click.echo(
            f"{u * speed_factor:12.8g} {a * amplitude:12.6g} {b * amplitude:12.6g}  {up:16s} {down}"
        )
    click.echo(f"status: {status_text(result.status, result.message)}")
    if scales is not None:
        click.echo(f"        ({message_scales(resolved)})")
    exit_with_status(result.status)
