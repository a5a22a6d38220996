"""The reproduction's jobs: one computation each, independent, run on the sweeps' executor.

Each job function is module level (a worker process imports it) and returns a dictionary of
scalars (a time history: of arrays). :func:`run_jobs` runs a list of ``(function, arguments)``
on all cores through :func:`aeroharvest.sweeps.executors.run_tasks`, with a progress bar: SIGINT
or SIGTERM stops the workers at once, and a pool whose worker died is rebuilt for the jobs left.
"""

from __future__ import annotations

import os
import signal
from collections.abc import Callable
from typing import Any

import numpy as np

from aeroharvest.analysis.cycles.limit_cycle import limit_cycle
from aeroharvest.analysis.linear.dispatch import linear_flutter
from aeroharvest.analysis.time.peaks import peaks
from aeroharvest.analysis.time.power import exact_window, mean_powers
from aeroharvest.analysis.time.search import (
    SearchSettings,
    nonlinear_flutter_search,
    peak_objective,
)
from aeroharvest.analysis.time.simulate import simulate
from aeroharvest.model import Case
from aeroharvest.processes import Interrupted
from aeroharvest.sweeps.executors import run_tasks

#: What a job gives: scalars (or, for a time history, arrays) by name.
Row = dict[str, Any]
#: A job: its function and the arguments it is called with.
Job = tuple[Callable[..., Row], tuple]


def window_power(case: Case, speed: float, t_end: float, dt: float, cycles: int) -> Row:
    """Means of Eq. (4) over the last ``cycles`` whole cycles (peak to peak of ``h``) of a run."""
    run = simulate(case, speed=speed, t_end=t_end, dt=dt)
    out: Row = {"status": run.status}
    found = peaks(run.t, run["h"], run["h_dot"])
    if not run.success or len(found) < cycles + 1:
        return out | {
            "P_h": np.nan,
            "P_alpha": np.nan,
            "P_e": np.nan,
            "amp_h_dot": np.nan,
            "amp_v": np.nan,
        }
    start, stop = found.times[-cycles - 1], found.times[-1]
    t, y, dy = exact_window(case, speed, run.t, run.y, run.derivative, start, stop)
    out |= {"P_e": np.nan} | mean_powers(case, t, y, dy)
    out["amp_h_dot"] = float(0.5 * np.ptp(run["h_dot"][(run.t >= start) & (run.t <= stop)]))
    out["amp_v"] = (
        float(0.5 * np.ptp(run["v"][(run.t >= start) & (run.t <= stop)]))
        if case.harvester is not None
        else np.nan
    )
    return out


def job_search(case: Case, search: SearchSettings) -> Row:
    """Hopf speed and the paper's searched speed of one case."""
    result = nonlinear_flutter_search(case, search)
    return {"hopf": result.hopf_speed, "search": result.speed, "status": result.status}


def job_flutter_point(
    case: Case, search: SearchSettings, t_end: float, dt: float, cycles: int
) -> Row:
    """Flutter speed of one case (Hopf if linear, searched if not) and the powers there."""
    hopf = linear_flutter(case).speed
    out: Row = {"hopf": hopf, "search": np.nan}
    speed = hopf
    if not case.is_linear:
        found = nonlinear_flutter_search(case, search)
        out["search"] = found.speed if found.speed is not None else np.nan
        speed = found.speed
    if speed is None or not np.isfinite(speed):
        return out
    out |= window_power(case, speed, t_end, dt, cycles)
    if not case.is_linear:
        cycle = limit_cycle(case, speed=speed)
        out |= {f"lco_{k}": v for k, v in cycle.power.items()}
        out["lco_status"] = cycle.status
    return out


def job_power_at_speed(case: Case, speed: float, t_end: float, dt: float, cycles: int) -> Row:
    """Windowed powers at one speed and, for a nonlinear case, the limit-cycle powers."""
    out = window_power(case, speed, t_end, dt, cycles)
    if not case.is_linear:
        cycle = limit_cycle(case, speed=speed)
        out |= {f"lco_{k}": cycle.power.get(k, np.nan) for k in ("P_h", "P_alpha", "P_e")}
        out["lco_status"] = cycle.status
    return out


def job_history(case: Case, speed: float, t_end: float, dt: float) -> Row:
    """A time history (every 5th step) for Figs. 4-11."""
    run = simulate(case, speed=speed, t_end=t_end, dt=dt, save_every=5)
    return {"t": run.t, "h_dot": run["h_dot"], "v": run["v"], "status": run.status}


def job_alternative(case: Case) -> Row:
    """Linear flutter and divergence speeds of one alternative reading."""
    result = linear_flutter(case)
    return {"flutter": result.speed, "divergence": result.divergence_speed}


def job_criterion(case: Case, speed: float, search: SearchSettings) -> Row:
    """Eq. (5)'s ingredients at one speed: the last peak and the difference of the last two."""
    e = peak_objective(case, speed, search)
    return {"difference": e.difference, "last_peak": e.last_peak}


def call(function: Callable[..., Row], args: tuple) -> Row:
    """``function(*args)``: one job, as a worker runs it."""
    return function(*args)


def run_jobs(jobs: list[Job], workers: int | None, desc: str) -> list[Row]:
    """Run independent jobs on all cores (or ``workers``), with a progress bar.

    Parameters
    ----------
    jobs : list of tuple
        ``(function, arguments)`` of each job; module-level functions.
    workers : int or None
        Worker processes (None: all cores; 1: in this process).
    desc : str
        The progress bar's label.

    Returns
    -------
    list of dict
        Each job's result, in the order of ``jobs``.

    Raises
    ------
    aeroharvest.processes.Interrupted
        On SIGINT or SIGTERM, once the workers are stopped (saying how many jobs were done).
    aeroharvest.sweeps.SweepError
        If a worker process kept dying (see :func:`~aeroharvest.sweeps.executors.run_tasks`).
    """
    from tqdm import tqdm

    from aeroharvest.display import progress_bar

    tqdm.monitor_interval = 0  # no monitor thread: the pool forks
    results: list[Row | None] = [None] * len(jobs)
    bar = progress_bar(total=len(jobs), desc=desc, unit="job")

    def arrived(index: int, result: Row) -> None:
        results[index] = result
        bar.update()

    try:
        run_tasks(call, jobs, workers=workers or os.cpu_count() or 1, arrived=arrived, unit="jobs")
    except KeyboardInterrupt as exc:
        number = getattr(exc, "signal_number", int(signal.SIGINT))
        done = sum(result is not None for result in results)
        raise Interrupted(
            number,
            f"{desc} stopped by {signal.Signals(number).name}: {done} of {len(jobs)} jobs were "
            "computed; nothing is written: run it again",
        ) from None
    finally:
        bar.close()
    return [result for result in results if result is not None]
