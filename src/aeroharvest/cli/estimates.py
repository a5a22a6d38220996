"""Each command's estimate of its cost, from its inputs, before it starts (the rule and the
kinds of estimate: :mod:`aeroharvest.cli.costs`).

The runs in time count their steps at :func:`~aeroharvest.cli.costs.step_rate` (``simulate``,
``lco``, ``search``, ``march``) and hold a run's history in memory; the other analyses count their
points (Hopf points, continuation points, eigenvalue solves); a sweep prices a point as the command
of its quantity would and shares them among its workers.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from typing import Any

from aeroharvest.cli.costs import (
    REPRODUCE_SECONDS,
    SECONDS,
    History,
    Rate,
    Work,
    count,
    format_duration,
    step_rate,
)

# --- runs in time -----------------------------------------------------------------------------


def simulate_work(case: Any, speed: float, t_end: float, integrator: Any, save_every) -> Work:
    """``simulate``: the steps to ``t_end``; an adaptive run keeps every step in memory."""
    rate = step_rate(case, speed, integrator)
    steps = rate.steps(t_end)
    rk4 = rate.method == "rk4"
    histories: tuple[History, ...] = ()
    if not rk4:  # (RK4's history, with --save-every, is checked by the command)
        histories = (
            History(
                f"--t-end {t_end:g}",
                steps + 1,
                len(case.state_labels),
                "shorten --t-end, or use --method rk4 with --save-every N" + rate.stiff,
                rate.why,
            ),
        )
    return Work(
        rate.seconds(steps),
        f"{count(steps)} {rate.unit}{rate.noted}",
        f"--t-end {t_end:g}" + (f" at --dt {integrator.dt:g}" if rk4 else ""),
        "shorten --t-end" + (" or raise --dt" if rk4 else "") + rate.stiff,
        histories=histories,
    )


#: Newton's iterations of one shooting, and the shootings ``lco`` tries at most.
_SHOOTING = 12 * 3


def _lco_seconds(case: Any, rate: Rate, settings: Any) -> float:
    shooting = _SHOOTING * settings.steps_per_cycle * (len(case.state_labels) + 1)
    chunks = settings.max_time / settings.chunk  # each at least one step and one call
    steps = max(rate.steps(settings.max_time), chunks)
    calls = chunks * SECONDS["settling chunk"]
    return rate.seconds(steps) + shooting * SECONDS["rk4 step"] + calls


def lco_work(case: Any, speed: float, settings: Any) -> Work:
    """``lco``: settling up to ``max_time`` (in memory: one chunk's history), closing the orbit
    (at most three shootings) and one period."""
    rate = step_rate(case, speed, settings.integrator)
    rk4 = rate.method == "rk4"
    chunk = History(
        f"each {settings.chunk:g} of settling"
        + (f" with --dt {settings.integrator.dt:g}" if rk4 else ""),
        rate.steps(settings.chunk) + 1,
        len(case.state_labels),
        "raise --dt" if rk4 else "use --method dop853 (the largest stable step)" + rate.stiff,
        rate.why,
    )
    steps = rate.steps(settings.max_time)
    return Work(
        _lco_seconds(case, rate, settings),
        f"up to {count(steps)} {rate.unit} of settling{rate.noted}"
        + (f" in {count(settings.max_time / settings.chunk)} chunks" if settings.chunk < 1 else ""),
        f"--max-time {settings.max_time:g}"
        + (f" by --setting chunk={settings.chunk:g}" if settings.chunk < 1 else ""),
        "lower --max-time" + (" or raise --dt" if rk4 else ", or use --method dop853") + rate.stiff,
        histories=(chunk,),
    )


def search_runs(settings: Any) -> int:
    """The most runs a search makes: its speed grid, then the bisection to ``speed_tol``."""
    grid = math.floor((settings.max_speed - settings.start_speed) / settings.speed_step) + 1
    bisection = math.ceil(math.log2(max(settings.speed_step / settings.speed_tol, 1.0)))
    return grid + bisection


def _search_rate(case: Any, settings: Any) -> Rate:
    # at the first speed: the runs above it are no cheaper (their modes are faster, if anything)
    return step_rate(case, settings.start_speed, settings.integrator)


def search_work(case: Any, settings: Any) -> Work:
    """``search``: every run of its grid up to ``max_speed`` and the bisection, each to
    ``t_end``."""
    rate = _search_rate(case, settings)
    runs = search_runs(settings)
    per_run = rate.steps(settings.t_end)
    histories: tuple[History, ...] = ()
    if rate.method != "rk4":
        histories = (
            History(
                f"each run of --t-end {settings.t_end:g}",
                per_run + 1,
                len(case.state_labels),
                "shorten --t-end" + rate.stiff,
                rate.why,
            ),
        )
    return Work(
        rate.seconds(runs * per_run),
        f"up to {count(runs)} runs of {count(per_run)} {rate.unit}{rate.noted}",
        f"a search from --start {settings.start_speed:g} to --max-speed {settings.max_speed:g} "
        f"by --step {settings.speed_step:g} with --t-end {settings.t_end:g}",
        "raise --step, lower --max-speed or shorten --t-end" + rate.stiff,
        histories=histories,
    )


def lowest(text: str) -> float:
    """The lowest value of a ``START:STOP:N`` or ``a,b,c`` range, without making its values (0
    where it cannot be read: parsing it says why)."""
    try:
        ends = text.split(":")[:2] if ":" in text else text.split(",")
        return max(0.0, min(float(v) for v in ends))
    except ValueError:
        return 0.0


def march_work(case: Any, speeds: str, settings: Any) -> Work:
    """``march``: two runs of ``settle_time`` for each of ``speeds`` (``LOW:HIGH:N``), in memory
    one run's history."""
    from aeroharvest.sweeps import range_count

    rate = step_rate(case, lowest(speeds), settings.integrator)
    speeds_count = range_count(speeds)
    per_run = rate.steps(settings.settle_time)
    runs = 2 * speeds_count
    return Work(
        rate.seconds(runs * per_run),
        f"{count(runs)} runs of {count(per_run)} {rate.unit}",
        f"--speeds with {count(speeds_count)} speeds, up and down, at --settle "
        f"{settings.settle_time:g}",
        "use fewer speeds (the N of LOW:HIGH:N), shorten --settle or raise --dt",
        histories=(
            History(
                f"each run of --settle {settings.settle_time:g}",
                per_run + 1,
                len(case.state_labels),
                "shorten --settle or raise --dt",
            ),
        ),
    )


# --- points of the other analyses -------------------------------------------------------------


def continuation_point_seconds(case: Any) -> float:
    """One continuation point: Newton on the shooting rows with the tangents (about states^2)."""
    return SECONDS["continuation point"] * (len(case.state_labels) / 5.0) ** 2


def branch_work(case: Any, max_points: int, from_lco: float | None = None) -> Work:
    """``branch``: up to ``--max-points`` continuation points (and the cycle it starts from)."""
    seconds = max_points * continuation_point_seconds(case)
    counted = f"up to {count(max_points)} continuation points"
    if from_lco is not None:
        from aeroharvest.analysis.cycles.common import CycleSettings

        settings = CycleSettings()
        seconds += _lco_seconds(case, step_rate(case, from_lco, settings.integrator), settings)
        counted += " and a limit cycle"
    return Work(seconds, counted, f"--max-points {max_points}", "lower --max-points")


def boundary_work(case: Any, points: int, folds: bool) -> Work:
    """``boundary``: a Hopf point per value (and, with ``--folds``, a branch of up to 80 points to
    the fold of each subcritical one: priced at 8 points, as the criticality is not known before,
    since the estimate stays on the low side; a supercritical value has no branch)."""
    per_point = SECONDS["Hopf point"] + (8 * continuation_point_seconds(case) if folds else 0.0)
    return Work(
        points * per_point,
        f"{count(points)} Hopf points"
        + (", with a branch to the fold of each subcritical one" if folds else ""),
        f"--points {points}",
        "give fewer --points",
    )


def eigenvalues_work(speeds: int) -> Work:
    """``eigenvalues``: one eigenvalue solve per speed."""
    return Work(
        speeds * SECONDS["eigenvalues"],
        f"{count(speeds)} eigenvalue solves",
        f"--speeds with {count(speeds)} speeds",
        "use fewer speeds (the N of START:STOP:N)",
    )


def flutter_work(settings: Any) -> Work:
    """``flutter``: the scan of its grid (a few hundred speeds: it is geometric) and the
    refinement."""
    grid = settings.grid_size()  # not made: a tiny --setting step would fill the memory
    return Work(
        SECONDS["flutter"] * max(1.0, grid / 300.0),
        f"a scan of {count(grid)} speeds",
        f"--max-speed {settings.max_speed:g}"
        + (
            f" by --setting step={settings.step:g}"
            if settings.step != type(settings)().step
            else ""
        ),
        "lower --max-speed or raise --setting step",
    )


def hopf_work(settings: Any = None) -> Work:
    """``hopf``: one Hopf point (in the speed: after the flutter scan of ``settings``)."""
    if settings is not None and settings.grid_size() > 300:
        scan = flutter_work(settings)
        return Work(
            SECONDS["Hopf point"] + scan.seconds, scan.counted, "--setting step", "raise it"
        )
    return Work(SECONDS["Hopf point"], "one Hopf point", "hopf", "")


def sweep_point_seconds(quantity: str, case: Any, settings: Any, speed: float | None) -> float:
    """One core's seconds for a point of a sweep of ``quantity`` with its ``settings``."""
    if quantity == "flutter":
        return SECONDS["flutter"]
    if quantity == "search":
        rate = _search_rate(case, settings)
        return rate.seconds(search_runs(settings) * rate.steps(settings.t_end))
    if quantity == "lco":
        return _lco_seconds(case, step_rate(case, speed or 0.0, settings.integrator), settings)
    return settings.t_end / settings.dt * SECONDS["rk4 step"]  # response: RK4 to t_end


def sweep_work(
    case: Any, quantity: str, settings: Mapping, ranges: Mapping[str, str], workers: int | None
) -> Work | None:
    """``sweep``: its points (the product of the ``--vary`` ``ranges``' counts), each priced as the
    command of its quantity would be with the sweep's ``settings`` (at the lowest varied speed),
    shared by the workers; None where a range cannot be counted (parsing it says why)."""
    from aeroharvest.sweeps import quantity_named, range_count

    counts = [range_count(text) for text in ranges.values()]
    if not counts or min(counts) <= 0:
        return None
    points = math.prod(counts)
    speed = lowest(ranges["speed"]) if "speed" in ranges else None
    per_point = sweep_point_seconds(
        quantity, case, quantity_named(quantity).settings(settings), speed
    )
    return Work(
        points * per_point,
        f"{count(points)} points of {quantity} at "
        + ("up to " if quantity in ("search", "lco") else "")
        + f"{format_duration(per_point)} each",
        "the sweep",
        "use fewer points (the N of --vary KEY=START:STOP:N), or cheaper --setting values",
        cores=workers or os.cpu_count() or 1,
    )


def reproduce_work(quick: bool, workers: int | None) -> Work:
    """``reproduce``: the paper's study, a known amount of work, on its workers."""
    cores = os.cpu_count() or 1
    return Work(
        REPRODUCE_SECONDS[quick],
        "the paper's study" + (" on coarse grids" if quick else ""),
        "reproduce" + (" --quick" if quick else ""),
        "use --quick",
        cores=min(workers or cores, cores),
    )


#: The evaluations a load matching makes beyond its grid: the bounded Brent refinement (at most
#: about 20 at the default tolerance) and the two sides of its check.
LOAD_REFINEMENT = 24


def load_work(case: Any, speed: float, settings: Any, points: int) -> Work:
    """``load``: the grid's loads and the refinement, each a limit cycle (settling up to its
    ``max_time``), a settled forced run (to ``t_end``) or, linear and forced, a transfer function."""
    evaluations = points + LOAD_REFINEMENT
    if case.forcing is not None and case.is_linear:
        each, what = SECONDS["Hopf point"], "transfer functions"
    elif case.forcing is not None:
        rate = step_rate(case, speed, settings.integrator)
        each, what = (
            rate.seconds(rate.steps(settings.t_end)),
            f"forced runs to t = {settings.t_end:g}",
        )
    else:
        cycle = settings.cycle
        each = _lco_seconds(case, step_rate(case, speed, cycle.integrator), cycle)
        what = "limit cycles"
    return Work(
        evaluations * each,
        f"up to {count(evaluations)} {what}",
        f"--loads with {points} loads",
        "give fewer --loads" + (", or a shorter --setting t_end" if case.forcing else ""),
    )
