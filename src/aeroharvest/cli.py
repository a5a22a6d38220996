"""The ``aeroharvest`` command line. User mistakes go to stderr with exit code 2, no traceback.

Every command that reports a result exits with the code of its status class
(:mod:`aeroharvest.status`): 0 answer found, 3 none in the range asked, 4 no answer established.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import click

from aeroharvest.cli_support import (
    FLAGS,
    MAX_SEARCH_RUNS,
    Commands,
    SettingOption,
    check_history_memory,
    check_out,
    check_speed,
    exit_with_status,
    force_option,
    name_flags,
    show_log_on_stderr,
    status_text,
    user_errors,
    whole,
)
from aeroharvest.status import describe
from aeroharvest.validation import ParameterError

#: The integrators' methods (as aeroharvest.integrators.settings.METHODS lists them; not imported
#: from there so that the command line starts without loading the compiled kernels).
METHODS = ["rk4", "rkf45", "tsit5", "dop853", "scipy-dop853"]


def case_options(command):
    """The options every command that takes a CASE shares."""
    command = click.option(
        "--set",
        "assignments",
        multiple=True,
        metavar="SECTION.KEY=VALUE",
        help="Override one key of the case, e.g. --set harvester.kappa=8e-6 (repeatable).",
    )(command)
    command = click.option(
        "--no-harvester", is_flag=True, help="Drop the harvester: the 2-DOF section."
    )(command)
    return click.argument("case", metavar="CASE")(command)


def resolve_case(case: str, assignments, no_harvester: bool):
    """The case named on the command line, with its overrides."""
    from aeroharvest.casefile import load_case, with_overrides

    targets = [a.split("=", 1)[0].strip() for a in assignments if "=" in a]
    for target in targets:
        if targets.count(target) > 1:
            raise ParameterError(
                f"--set {target} is given {targets.count(target)} times: give it once"
            )
    if no_harvester:
        for assignment in assignments:
            target = assignment.split("=", 1)[0].strip()
            if target.startswith("harvester.") or target == "initial.v":
                raise ParameterError(
                    f"--set {assignment!r} and --no-harvester contradict each other: "
                    "without the harvester there is no such key"
                )
    return with_overrides(load_case(case), list(assignments), drop_harvester=no_harvester)


def _echo_json(data: dict) -> None:
    click.echo(json.dumps(data, indent=2, default=float))


@click.group(
    cls=Commands,
    epilog="\b\nExit codes (by the status of the result; the user guide, 'Exit codes'):\n"
    + describe(),
)
@click.version_option(package_name="aeroharvest")
def main() -> None:
    """Nonlinear aeroelastic analysis of a typical section harvesting energy piezoelectrically.

    CASE is a TOML case file or a preset name (see `aeroharvest presets`).
    """
    show_log_on_stderr()


@main.command()
def presets() -> None:
    """List the preset cases."""
    from aeroharvest.presets import PRESETS

    for name, factory in PRESETS.items():
        click.echo(f"{name:28s} {(factory.__doc__ or '').splitlines()[0]}")


@main.command()
@case_options
@click.option("--toml", "as_toml", is_flag=True, help="Print the case as a TOML case file.")
@user_errors
def show(case, assignments, no_harvester, as_toml) -> None:
    """Print a case (after overrides)."""
    from aeroharvest.casefile import to_toml

    resolved = resolve_case(case, assignments, no_harvester)
    if as_toml:
        click.echo(to_toml(resolved), nl=False)
    else:
        _echo_json(resolved.to_dict())


@main.command()
@case_options
@click.option(
    "--max-speed",
    type=float,
    default=200.0,
    show_default=True,
    help="Highest speed U/(omega_h b) scanned.",
)
@click.option("--json", "as_json", is_flag=True, help="Print the result as JSON.")
@user_errors
def flutter(case, assignments, no_harvester, max_speed, as_json) -> None:
    """Linear flutter (Hopf) speed and frequency from the eigenvalues of A(U).

    Exact Theodorsen cases solve det Z(i omega, U) = 0 instead; Jones-Wagner and Peters cases also
    print the exact-Theodorsen speed of the same section.
    """
    from aeroharvest.analysis.stability import FlutterSettings, linear_flutter

    result = linear_flutter(
        resolve_case(case, assignments, no_harvester),
        FlutterSettings(max_speed=max_speed, compare_theodorsen=True),
    )
    if as_json:
        _echo_json(result.to_dict())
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
    message = name_flags(result.message, FLAGS["flutter"])
    click.echo(f"status:            {status_text(result.status, message)}")
    exit_with_status(result.status)


@main.command()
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
    help="Write the modes to FILE.nc (draw with `aeroharvest plot`).",
)
@force_option
@click.option("--json", "as_json", is_flag=True, help="Print growth rates and frequencies as JSON.")
@user_errors
def eigenvalues(case, assignments, no_harvester, speeds, out, force, as_json) -> None:
    """Eigenvalues of A(U) against speed, mode by mode (root locus, V-g-f)."""
    from aeroharvest.analysis.stability import eigenvalue_sweep
    from aeroharvest.resources import check_memory
    from aeroharvest.storage import write_dataset
    from aeroharvest.sweeps import parse_range, range_count

    if out is not None and out.suffix != ".nc":
        raise ParameterError(f"--out {str(out)!r}: the file must end in .nc")
    resolved = resolve_case(case, assignments, no_harvester)
    count = range_count(speeds)  # before the speeds exist
    check_memory(
        count * 200.0 * len(resolved.state_labels) ** 2,
        f"--speeds with {count:,} speeds",
        "use fewer speeds (the N of START:STOP:N)",
    )
    check_out(out, "eigenvalues", force)
    values = parse_range(speeds)
    for value in values:
        check_speed("speed", float(value))
    result = eigenvalue_sweep(resolved, values)
    if out is not None:
        with whole():
            write_dataset(result.to_xarray(), out)
        click.echo(f"wrote {out}", err=as_json)
    if as_json:
        _echo_json(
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


@main.command()
@case_options
@click.option("--speed", type=float, required=True, help="Speed U/(omega_h b).")
@click.option("--t-end", type=float, default=200.0, show_default=True, help="End time (omega_h t).")
@click.option("--method", type=click.Choice(METHODS), default="rk4", show_default=True)
@click.option("--dt", type=float, default=None, help="RK4 step (default 0.02).")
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
    help="Write the history to FILE.nc (NetCDF) or FILE.csv.",
)
@force_option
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
    force,
) -> None:
    """Simulate a time history at one speed (a summary on stdout; the history to --out)."""
    from aeroharvest.analysis.simulate import simulate as run_simulation
    from aeroharvest.resources import (
        SHARE,
        available_memory,
        check_memory,
        time_history_bytes,
        time_history_samples,
    )
    from aeroharvest.storage import write_time_history
    from aeroharvest.validation import check_range

    if out is not None and out.suffix not in (".nc", ".csv"):
        raise ParameterError(f"--out {str(out)!r}: the file must end in .nc or .csv")
    from aeroharvest.integrators import IntegratorSettings

    resolved = resolve_case(case, assignments, no_harvester)
    check_speed("speed", speed)
    check_range("t_end", t_end, above=0.0)
    if dt is not None:
        check_range("dt", dt, above=0.0)
    samples = time_history_samples(t_end, method=method, dt=dt, save_every=save_every)
    states = len(resolved.state_labels)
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
    check_out(out, "time-history", force)
    result = run_simulation(
        resolved,
        speed=speed,
        t_end=t_end,
        integrator=IntegratorSettings.from_options(
            method=method, dt=dt, rtol=rtol, atol=atol, fma=fma or None
        ),
        save_every=save_every,
    )
    click.echo(f"status: {status_text(result.status, result.message)}")
    click.echo(f"samples: {len(result.t)} to t = {result.t[-1]:.6g} ({result.method})")
    final = ", ".join(f"{k} = {v:.6g}" for k, v in zip(result.labels, result.y[-1], strict=True))
    click.echo(f"final state: {final}")
    largest = ", ".join(
        f"{k} = {abs(result.y[:, i]).max():.6g}" for i, k in enumerate(result.labels[:2])
    )
    click.echo(f"largest |state|: {largest}")
    if out is not None:
        with whole():
            write_time_history(result, out)
        click.echo(f"wrote {out}")
    exit_with_status(result.status)


@main.command()
@case_options
@click.option(
    "--tol", "tolerance", type=float, default=1e-3, show_default=True, help="E of Eq. (5)."
)
@click.option(
    "--absolute", is_flag=True, help="E is absolute (default: relative to the last peak)."
)
@click.option(
    "--t-end", type=float, default=1000.0, show_default=True, help="Simulated time per run."
)
@click.option("--signal", default="h", show_default=True, help="State whose peaks are compared.")
@click.option(
    "--start",
    "start_speed",
    type=float,
    default=1.0,
    show_default=True,
    help="First speed U/(omega_h b) run.",
)
@click.option(
    "--step",
    "speed_step",
    type=float,
    default=0.05,
    show_default=True,
    help="Speed increment between runs until the criterion holds.",
)
@click.option("--max-speed", type=float, default=10.0, show_default=True, help="Last speed tried.")
@click.option(
    "--speed-tol",
    type=float,
    default=1e-5,
    show_default=True,
    help="Width of the final bisection bracket on the speed.",
)
@click.option("--method", type=click.Choice(METHODS), default="rk4", show_default=True)
@click.option("--dt", type=float, default=None, help="RK4 step (default 0.02).")
@click.option("--json", "as_json", is_flag=True, help="Print the result as JSON.")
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
) -> None:
    """The paper's nonlinear flutter speed (sequential search, Eq. 5), beside the Hopf speed."""
    from tqdm import tqdm

    from aeroharvest.analysis.search import SearchSettings, nonlinear_flutter_search
    from aeroharvest.integrators import IntegratorSettings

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
    resolved = resolve_case(case, assignments, no_harvester)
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
    with tqdm(desc="search", unit="run", disable=None, leave=False) as bar:

        def progress(evaluation):
            bar.set_postfix(speed=f"{evaluation.speed:.6f}")
            bar.update()

        result = nonlinear_flutter_search(resolved, settings, progress=progress)
    if as_json:
        _echo_json(result.to_dict())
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
    message = name_flags(result.message, FLAGS["search"])
    click.echo(f"status: {status_text(result.status, message)}")
    exit_with_status(result.status)


@main.command()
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
    help="Write the closed cycle to FILE.nc.",
)
@force_option
@click.option("--json", "as_json", is_flag=True, help="Print the result as JSON.")
@user_errors
def lco(
    case, assignments, no_harvester, speed, method, dt, rtol, atol, max_time, out, force, as_json
) -> None:
    """Limit cycle at one speed: period, amplitudes, mean powers per cycle, energy balance."""
    from aeroharvest.analysis.limit_cycle import CycleSettings, limit_cycle
    from aeroharvest.integrators import IntegratorSettings
    from aeroharvest.storage import write_dataset

    if out is not None and out.suffix != ".nc":
        raise ParameterError(f"--out {str(out)!r}: the file must end in .nc")
    integrator = IntegratorSettings.from_options(
        CycleSettings().integrator, method=method, dt=dt, rtol=rtol, atol=atol
    )
    settings = CycleSettings(integrator=integrator, max_time=max_time)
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
    check_out(out, "limit-cycle", force)
    result = limit_cycle(resolved, speed=speed, settings=settings)
    if out is not None:
        with whole():
            write_dataset(result.to_xarray(), out)
    if as_json:
        _echo_json(result.to_dict())
        exit_with_status(result.status)
        return
    click.echo(f"status: {status_text(result.status, result.message)}")
    if result.status == "limit-cycle":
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


def _parse_settings(pairs) -> dict:
    from aeroharvest.casefile import _parse_value

    out = {}
    for pair in pairs:
        if "=" not in pair:
            raise ParameterError(f"--setting {pair!r}: write key=value, e.g. t_end=500")
        key, raw = pair.split("=", 1)
        if key.strip() in out:
            raise ParameterError(f"--setting {key.strip()!r} is given twice: give it once")
        out[key.strip()] = _parse_value(raw.strip())
    return out


@main.command(name="sweep")
@case_options
@click.option(
    "--vary",
    "varies",
    multiple=True,
    required=True,
    metavar="KEY=START:STOP:N",
    help="A varied key and its values (START:STOP:N inclusive, or a,b,c); repeatable. "
    "KEY is section.key or speed.",
)
@click.option(
    "--log",
    "log_keys",
    multiple=True,
    metavar="KEY",
    help="Space this key's START:STOP:N logarithmically.",
)
@click.option(
    "--quantity",
    type=click.Choice(["flutter", "search", "lco", "response"]),
    default="flutter",
    show_default=True,
)
@click.option(
    "--setting",
    "setting_pairs",
    cls=SettingOption,
    multiple=True,
    metavar="KEY=VALUE",
)
@click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    required=True,
    help="NetCDF file; an interrupted sweep rerun with the same arguments resumes. Locked "
    "(FILE.lock) while the sweep runs.",
)
@click.option(
    "--force",
    is_flag=True,
    help="Overwrite --out if it is not this sweep's result; discard another sweep's unfinished "
    "store at FILE.partial.",
)
@click.option("--workers", type=int, default=None, help="Local processes (default: all cores).")
@click.option("--batch-size", type=int, default=None, help="Points per task.")
@click.option(
    "--scheduler",
    default=None,
    metavar="tcp://HOST:PORT",
    help="Run on a Dask distributed scheduler (needs aeroharvest[dask]).",
)
@user_errors
def sweep_command(
    case,
    assignments,
    no_harvester,
    varies,
    log_keys,
    quantity,
    setting_pairs,
    out,
    force,
    workers,
    batch_size,
    scheduler,
) -> None:
    """Sweep a quantity over the Cartesian product of varied keys; results saved to --out.

    Ctrl-C (or SIGTERM) stops it within a second or so, keeping every finished batch: run the
    same command again to resume.
    """
    from aeroharvest.sweeps import check_sweep_size, parse_range, range_count, sweep

    resolved = resolve_case(case, assignments, no_harvester)
    texts = {}
    for item in varies:
        if "=" not in item:
            raise ParameterError(
                f"--vary {item!r}: write KEY=START:STOP:N, e.g. harvester.kappa=2e-6:10e-6:9"
            )
        key, text = item.split("=", 1)
        if key.strip() in texts:
            raise ParameterError(
                f"--vary {key.strip()!r} is given twice: give all its values in one --vary"
            )
        if no_harvester and key.strip().startswith("harvester."):
            raise ParameterError(
                f"--vary {key.strip()!r} and --no-harvester contradict each other: without the "
                "harvester there is no such key"
            )
        if any(a.split("=", 1)[0].strip() == key.strip() for a in assignments):
            raise ParameterError(
                f"--vary {key.strip()!r} and --set {key.strip()}=... contradict each other: the "
                "key is either varied or set"
            )
        texts[key.strip()] = text.strip()
    for key in log_keys:
        if key not in texts:
            raise ParameterError(f"--log {key!r} names no --vary key")
    if quantity is not None and all(range_count(t) > 0 for t in texts.values()):
        # before the values exist: 10^9 points are refused here, not by the memory they take
        check_sweep_size(tuple(range_count(t) for t in texts.values()), quantity, resolved)
    vary = {key: parse_range(text, log=key in log_keys) for key, text in texts.items()}
    settings = _parse_settings(setting_pairs)
    client = None
    if scheduler is not None:
        try:
            from distributed import Client
        except ImportError:
            raise ParameterError(
                "--scheduler needs Dask: pip install 'aeroharvest[dask]'"
            ) from None
        from aeroharvest.storage import check_output
        from aeroharvest.sweeps import make_plan

        plan = make_plan(resolved, vary, quantity, settings)  # mistakes first, then connect
        if out.suffix != ".nc":
            raise ParameterError(f"--out {str(out)!r}: the file must end in .nc")
        check_output(out, kind="sweep", force=force, identity=plan.fingerprint())
        try:
            from distributed.comm.addressing import parse_address, parse_host_port

            port = parse_host_port(parse_address(scheduler)[1])[1]  # malformed: before Client
            if not 0 < int(port) < 65536:
                raise ValueError(f"port {port} is not 1 to 65535")
            # not the default client: a failed connection must leave nothing behind for xarray
            client = Client(scheduler, timeout=10, set_as_default=False)
        except (OSError, TimeoutError, ValueError, TypeError) as exc:
            reason = " ".join(str(exc).split()) or type(exc).__name__
            raise ParameterError(
                f"--scheduler {scheduler!r}: cannot connect ({reason}); give tcp://HOST:PORT"
            ) from None
    try:
        data = sweep(
            resolved,
            vary,
            quantity,
            settings=settings,
            store=out,
            workers=workers,
            batch_size=batch_size,
            client=client,
            force=force,
        )
    finally:
        if client is not None:
            client.close()
    failed = int((data["status"].values == "error").sum())
    shape = " x ".join(f"{n} {k}" for k, n in data.sizes.items())
    click.echo(f"wrote {out}: {data['status'].size} points ({shape}), {failed} failed")


@main.command()
@click.argument("file", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Image file (default: FILE with .png).",
)
@click.option(
    "--over",
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    default=None,
    help="A march (.nc) to draw over a branch.",
)
@force_option
@user_errors
def plot(file, out, over, force) -> None:
    """Draw a saved sweep, time history, limit cycle, modes, branch or march (.nc, or simulate's
    .csv) without recomputing."""
    from aeroharvest.plotting import plot_dataset
    from aeroharvest.storage import read_dataset

    target = out or file.with_suffix(".png")
    if target.resolve() == file.resolve():
        raise ParameterError(f"--out {str(target)!r} is the file to draw: choose another")
    data = read_dataset(file)
    extra = None if over is None else read_dataset(over)
    if extra is not None and extra.attrs.get("analysis") != "march":
        raise ParameterError(f"--over {over}: a march dataset (aeroharvest march --out) is needed")
    check_out(target, "figure", force)
    try:
        with whole():
            written = plot_dataset(data, target, over=extra)
    except (ValueError, KeyError) as exc:
        raise ParameterError(f"{file}: {exc}") from None
    click.echo(f"wrote {written}")


@main.command()
@click.option(
    "--out",
    type=click.Path(file_okay=False, path_type=Path),
    default=Path("paper"),
    show_default=True,
    help="Folder for the figures, their data and the report.",
)
@click.option("--quick", is_flag=True, help="Coarse grids (a smoke test of the whole pipeline).")
@click.option("--workers", type=int, default=None, help="Processes (default: all cores).")
@user_errors
def reproduce(out, quick, workers) -> None:
    """Reproduce the paper: figures 2-17, their data (NetCDF) and report.md / report.html."""
    import time

    from aeroharvest.reproduce import ReproduceSettings
    from aeroharvest.reproduce import reproduce as run_reproduction
    from aeroharvest.storage import check_folder

    if workers is not None and not 1 <= workers <= 256:
        raise ParameterError(
            f"--workers = {workers!r} is out of range: a whole number from 1 to 256"
        )
    check_folder(out)
    started = time.perf_counter()
    report = run_reproduction(out, ReproduceSettings(quick=quick, workers=workers))
    click.echo(
        f"wrote {report} and {len(list(out.glob('fig*.png')))} figures to {out}/ in "
        f"{time.perf_counter() - started:.1f} s"
    )


# The nonlinear-dynamics commands (hopf, branch, boundary, march) register themselves on ``main``.
from aeroharvest import cli_nonlinear as _cli_nonlinear  # noqa: E402, F401
