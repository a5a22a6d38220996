"""Benchmarks of the compiled integrators (issue 11, items 1-3): ``python benchmarks/kernels.py
[--quick]``, or ``kernels.main()`` from ``run.py``.

Rows, each a ratio of medians of interleaved rounds (CPU time, ``time.process_time``, one Numba
thread unless said otherwise), with the load average at the start and the end:

1. One trajectory of the paper's case (``seed_quasi_steady``, U = 2.1, t = 0..3000; ``--quick``:
   600) at equal final-state error: RK4 at dt = 0.02 sets the error; RKF45, Tsit5, DOP853 and
   SciPy's DOP853 and RK45 get the tolerance (``atol = 1e-3 rtol``) at which their error matches it
   (bisection on ``log10 rtol``, within 10 %). Times relative to the RK4 driver run that keeps only
   the end, and to SciPy's DOP853.
2. Cost of generality: RK4 and DOP853 per step on the paper's section (5 states) with its plunge
   cubic, with a pitch cubic instead, and with a plunge freeplay instead, each against the same
   section without the term.
3. Batch RK4 (``integrate_batch``, 10,000 trajectories x 10,000 steps; ``--quick``: 2,000 x 2,000):
   ns per trajectory-step on one thread and the speed-up on two; the same with 512-bit vectors
   (``NUMBA_CPU_FEATURES=-prefer-256-bit`` in a subprocess: LLVM prefers 256-bit vectors on these
   CPUs otherwise); the adaptive batch (Tsit5, DOP853) against the single-trajectory kernel per step.
4. ``simulate`` keeping every step against keeping only the end (RK4, t = 0..3000), warm (a
   process's later runs) and cold (a process's first run: fresh pages).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import subprocess
import sys
import textwrap
import time
from collections.abc import Callable

import numba
import numpy as np
from common import (
    ATOL_RATIO,
    DT,
    SPEED,
    Problem,
    Row,
    interleaved,
    load_average,
    log,
    match_tolerance,
    median,
    paper_problem,
    ratio,
    run_wide,
    table,
)
from scipy.integrate import solve_ivp

from aeroharvest import AeroelasticSystem, presets, simulate
from aeroharvest.analysis.time.simulate import state_bounds
from aeroharvest.integrators import integrate
from aeroharvest.integrators.batch import integrate_batch, integrate_batch_adaptive
from aeroharvest.model import DegreeOfFreedomStiffness, StiffnessNonlinearity


@dataclasses.dataclass(frozen=True)
class Sizes:
    t_end: float
    rounds: int
    scipy_rounds: int
    batch_trajectories: int
    batch_steps: int
    adaptive_trajectories: int


FULL = Sizes(3000.0, 9, 3, 10_000, 10_000, 2_000)
QUICK = Sizes(600.0, 5, 3, 2_000, 2_000, 512)


def cpu_rounds(fns: dict[str, Callable[[], object]], rounds: int) -> dict[str, list[float]]:
    """CPU times of every function, one call of each per round, after one warm-up call each."""
    return interleaved(fns, rounds, clock=time.process_time)


# --- 1. one trajectory at equal error ----------------------------------------------------------


def _paper_problem():
    case = presets.seed_quasi_steady()
    system = AeroelasticSystem(case)
    return system.vector_field(SPEED), system.initial_state(), state_bounds(case)


#: The methods whose tolerance is matched to RK4's error: ours, then SciPy's.
OURS = ("rkf45", "tsit5", "dop853")
SCIPY = ("DOP853", "RK45")


def _scipy_run(problem: Problem, method: str, rtol: float):
    return solve_ivp(
        lambda _t, y: problem.field(y),
        (0.0, problem.t_end),
        problem.y0,
        method=method,
        rtol=rtol,
        atol=rtol * ATOL_RATIO,
    )


def matched_settings(problem: Problem) -> tuple[float, dict[str, tuple[float, float, int]]]:
    """RK4's error at dt = 0.02 (end only), and for each of :data:`OURS` and ``scipy-<m>`` of
    :data:`SCIPY` the ``(rtol, error, steps)`` at which its final-state error matches it."""
    target = problem.error(problem.rk4_end().y[-1])
    log(f"1. RK4 dt = {DT}: final-state error {target:.3e} in {problem.n_steps} steps")

    def ours(method):
        def error_of(rtol):
            run = problem.adaptive(method, rtol)
            return problem.error(run.y[-1]), run.steps

        return error_of

    def scipy(method):
        def error_of(rtol):
            sol = _scipy_run(problem, method, rtol)
            return problem.error(sol.y[:, -1]), sol.t.size - 1

        return error_of

    settings = {}
    for method in OURS:
        settings[method] = match_tolerance(ours(method), target)
    for method in SCIPY:
        settings[f"scipy-{method}"] = match_tolerance(scipy(method), target, -13.0, -4.0)
    for name, (rtol, err, steps) in settings.items():
        log(f"   {name}: rtol {rtol:.3e}, error {err:.3e}, {steps} steps")
    return target, settings


def one_trajectory(sizes: Sizes, problem: Problem | None = None, matched=None) -> list[Row]:
    """Row 1; ``problem`` and ``matched`` (:func:`matched_settings`) are computed if not given."""
    problem = problem if problem is not None else paper_problem(sizes.t_end)
    target, settings = matched if matched is not None else matched_settings(problem)

    def run_ours(method):
        return lambda: problem.adaptive(method, settings[method][0])

    def run_scipy(method):
        return lambda: _scipy_run(problem, method, settings[f"scipy-{method}"][0])

    fast = cpu_rounds(
        {
            "rk4": problem.rk4_end,
            "rkf45": run_ours("rkf45"),
            "tsit5": run_ours("tsit5"),
            "dop853": run_ours("dop853"),
        },
        sizes.rounds,
    )
    slow = cpu_rounds(
        {
            "dop853": run_ours("dop853"),
            "scipy-DOP853": run_scipy("DOP853"),
            "scipy-RK45": run_scipy("RK45"),
        },
        sizes.scipy_rounds,
    )
    rows = []
    for method in OURS:
        rows.append(
            Row(
                f"1. {method} vs RK4 end-only, equal error {target:.1e}",
                f"{ratio(fast[method], fast['rk4']):.3f}x "
                f"({median(fast[method]) * 1e3:.2f} ms, {settings[method][2]} steps)",
                "",
                "n/a",
            )
        )
    best = min(("tsit5", "dop853"), key=lambda m: median(fast[m]))
    # through the DOP853 runs, which both sets of rounds share
    against_scipy = ratio(fast[best], fast["dop853"]) / ratio(slow["scipy-DOP853"], slow["dop853"])
    rows.append(
        Row(
            f"1. {best} (the faster) vs SciPy DOP853, equal error",
            f"{against_scipy:.4f}x",
            "",
            "n/a",
        )
    )
    rows.append(
        Row(
            "1. SciPy DOP853 / RK45 vs RK4 end-only, equal error",
            f"{ratio(slow['scipy-DOP853'], slow['dop853']) * ratio(fast['dop853'], fast['rk4']):.1f}x"
            f" / {ratio(slow['scipy-RK45'], slow['dop853']) * ratio(fast['dop853'], fast['rk4']):.1f}x",
            "",
            "n/a",
        )
    )
    return rows


# --- 2. the cost of generality -------------------------------------------------------------------


def _section_variants():
    seed = presets.seed_quasi_steady()
    bare = dataclasses.replace(seed, structure=dataclasses.replace(seed.structure, delta=0.0))
    pitch = dataclasses.replace(
        bare, stiffness=StiffnessNonlinearity(pitch=DegreeOfFreedomStiffness(cubic=10.0))
    )
    freeplay = dataclasses.replace(
        bare, stiffness=StiffnessNonlinearity(plunge=DegreeOfFreedomStiffness(freeplay=0.02))
    )
    out = {}
    for name, case in (
        ("plunge cubic (paper)", seed),
        ("pitch cubic", pitch),
        ("plunge freeplay", freeplay),
        ("no term", bare),
    ):
        system = AeroelasticSystem(case)
        out[name] = (system.vector_field(SPEED), system.initial_state(), state_bounds(case))
    return out


def generality(sizes: Sizes) -> list[Row]:
    variants = _section_variants()
    t_end = sizes.t_end / 3
    n_steps = int(round(t_end / DT))

    def rk4(name):
        field, y0, bound = variants[name]
        return lambda: integrate(field, y0, t_end=t_end, dt=DT, bound=bound, save_every=n_steps)

    def dop(name):
        field, y0, bound = variants[name]
        return lambda: integrate(
            field, y0, t_end=t_end, method="dop853", rtol=1e-9, atol=1e-12, bound=bound
        )

    rows = []
    for label, make in (("RK4", rk4), ("DOP853", dop)):
        times = cpu_rounds({name: make(name) for name in variants}, sizes.rounds)
        steps = {name: make(name)().steps for name in variants}

        def per_step(name, times=times, steps=steps):
            return [t / steps[name] for t in times[name]]

        base = per_step("no term")
        paper = per_step("plunge cubic (paper)")
        for name in ("plunge cubic (paper)", "pitch cubic", "plunge freeplay"):
            this = per_step(name)
            polynomial = name != "plunge freeplay"
            r = ratio(this, paper)
            rows.append(
                Row(
                    f"2. {label} per step, {name}",
                    f"{r:.3f}x the paper's case; {ratio(this, base):.3f}x without the term "
                    f"({median(this) * 1e9:.0f} ns/step, {steps[name]} steps)",
                    "<= 1.2x" if polynomial else "",
                    ("met" if r <= 1.2 else "MISSED") if polynomial else "n/a",
                )
            )
    return rows


# --- 3. batches --------------------------------------------------------------------------------


def _batch_problem(m: int):
    case = presets.seed_quasi_steady()
    system = AeroelasticSystem(case)
    return (
        system.vector_fields(np.linspace(1.5, 2.5, m)),
        system.initial_state(),
        state_bounds(case),
    )


def _batch_ns(
    m: int, n_steps: int, rounds: int, threads: tuple[int, ...], fma: bool = False
) -> dict[int, list[float]]:
    """ns per trajectory-step of ``integrate_batch`` on ``threads`` Numba threads, interleaved:
    CPU time on one thread (what the loaded machine cannot take away), wall time on more."""
    fields, y0, bound = _batch_problem(m)

    def run():
        return integrate_batch(
            fields, y0, dt=DT, n_steps=n_steps, window=n_steps // 2, bound=bound, fma=fma
        )

    run()
    out: dict[int, list[float]] = {k: [] for k in threads}
    wall: dict[int, list[float]] = {k: [] for k in threads}
    for _ in range(rounds):
        for k in threads:
            numba.set_num_threads(k)
            start, cpu = time.perf_counter(), time.process_time()
            run()
            elapsed = time.perf_counter() - start
            used = time.process_time() - cpu
            out[k].append((used if k == 1 else elapsed) / (m * n_steps) * 1e9)
            wall[k].append(elapsed / (m * n_steps) * 1e9)
    numba.set_num_threads(1)
    out.update({-k: v for k, v in wall.items()})  # wall times under negative keys
    return out


_WIDE = textwrap.dedent(
    """
    import json, sys
    sys.path.insert(0, {here!r})
    import kernels
    strict = kernels._batch_ns({m}, {n_steps}, {rounds}, (1,))
    fused = kernels._batch_ns({m}, {n_steps}, {rounds}, (1,), fma=True)
    print(json.dumps([strict[1], fused[1]]))
    """
)


def batches(sizes: Sizes) -> list[Row]:
    m, n_steps = sizes.batch_trajectories, sizes.batch_steps
    log(f"3. batch RK4: {m} trajectories x {n_steps} steps")
    ns = _batch_ns(
        m, n_steps, sizes.rounds, (1, 2) if numba.config.NUMBA_NUM_THREADS >= 2 else (1,)
    )
    numba.set_num_threads(1)
    field, y0, bound = _paper_problem()
    single = cpu_rounds(
        {
            "rk4": lambda: integrate(
                field, y0, t_end=n_steps * DT, dt=DT, bound=bound, save_every=n_steps
            )
        },
        sizes.rounds,
    )
    single_ns = median(single["rk4"]) / n_steps * 1e9
    fused = _batch_ns(m, n_steps, sizes.rounds, (1,), fma=True)
    rows = [
        Row(
            "3. batch RK4, ns per trajectory-step, 1 thread",
            f"{median(ns[1]):.1f} ns ({median(ns[1]) / single_ns:.3f}x one trajectory's step, "
            f"{single_ns:.0f} ns); with fma=True {median(fused[1]):.1f} ns",
            "",
            "n/a",
        )
    ]
    if 2 in ns:
        speedup = ratio(ns[-1], ns[-2])  # wall times, round by round
        rows.append(
            Row(
                "3. batch RK4, 1 -> 2 threads",
                f"{speedup:.2f}x",
                ">= 1.8x (quiet machine)",
                "met" if speedup >= 1.8 else "MISSED",
            )
        )
    here = os.path.dirname(os.path.abspath(__file__))
    script = _WIDE.format(here=here, m=m, n_steps=n_steps, rounds=sizes.rounds)
    try:
        wide, wide_fused = run_wide(script)
        rows.append(
            Row(
                "3. batch RK4 with 512-bit vectors (NUMBA_CPU_FEATURES=-prefer-256-bit)",
                f"{median(wide):.1f} ns ({median(ns[1]) / median(wide):.2f}x faster than 256-bit); "
                f"with fma=True {median(wide_fused):.1f} ns",
                "",
                "n/a",
            )
        )
    except (subprocess.SubprocessError, ValueError, IndexError) as error:
        rows.append(Row("3. batch RK4 with 512-bit vectors", f"skipped: {error}", "", "n/a"))
    # the adaptive batch against the single-trajectory kernel, per (accepted) step
    numba.set_num_threads(1)
    fields, y0, bound = _batch_problem(sizes.adaptive_trajectories)
    speeds = np.linspace(1.5, 2.5, sizes.adaptive_trajectories)
    system = AeroelasticSystem(presets.seed_quasi_steady())
    sample = [system.vector_field(u) for u in speeds[:: max(1, len(speeds) // 32)]]
    t_end = 200.0
    for method in ("tsit5", "dop853"):
        options = dict(method=method, rtol=1e-9, atol=1e-12)
        batch = integrate_batch_adaptive(fields, y0, t_end=t_end, bound=bound, **options)

        def singles(options=options):
            return sum(integrate(f, y0, t_end=t_end, bound=bound, **options).steps for f in sample)

        steps = singles()
        times = cpu_rounds(
            {
                "batch": lambda options=options: integrate_batch_adaptive(
                    fields, y0, t_end=t_end, bound=bound, **options
                ),
                "single": singles,
            },
            max(3, sizes.rounds // 2),
        )
        batch_ns = median(times["batch"]) / batch.steps.sum() * 1e9
        single_ns = median(times["single"]) / steps * 1e9
        rows.append(
            Row(
                f"3. adaptive batch {method}, ns per trajectory-step, 1 thread",
                f"{batch_ns:.0f} ns ({batch_ns / single_ns:.3f}x one integrate() call per trajectory, "
                f"{single_ns:.0f} ns; {batch.rejected_steps.sum() / batch.steps.sum():.1%} "
                "rejected)",
                "",
                "n/a",
            )
        )
    return rows


# --- 4. simulate: every step against the end only -----------------------------------------------

_COLD = textwrap.dedent(
    """
    import time
    from aeroharvest import presets, simulate
    case = presets.seed_quasi_steady()
    simulate(case, speed=2.1, t_end=1.0)  # load the kernel
    save = None if {every} else int(round({t_end} / 0.02))
    start = time.process_time()
    simulate(case, speed=2.1, t_end={t_end}, save_every=save)
    print(time.process_time() - start)
    """
)


def simulate_storage(sizes: Sizes) -> list[Row]:
    case = presets.seed_quasi_steady()
    t_end = sizes.t_end
    n_steps = int(round(t_end / DT))
    field, y0, bound = _paper_problem()
    times = cpu_rounds(
        {
            "every": lambda: simulate(case, speed=SPEED, t_end=t_end),
            "end": lambda: simulate(case, speed=SPEED, t_end=t_end, save_every=n_steps),
            "driver-end": lambda: integrate(
                field, y0, t_end=t_end, dt=DT, bound=bound, save_every=n_steps
            ),
            "every+derivative": lambda: simulate(case, speed=SPEED, t_end=t_end).derivative,
        },
        sizes.rounds,
    )
    cold = {True: [], False: []}
    for _ in range(max(3, sizes.rounds // 2)):
        for every in (True, False):
            script = _COLD.format(every=every, t_end=t_end)
            done = subprocess.run(
                [sys.executable, "-c", script], capture_output=True, text=True, check=True
            )
            cold[every].append(float(done.stdout.strip().splitlines()[-1]))
    warm = ratio(times["every"], times["end"])
    return [
        Row(
            "4. simulate every step vs end only (RK4, warm)",
            f"{warm:.3f}x ({ratio(times['every'], times['driver-end']):.3f}x the driver's "
            "end-only run)",
            "<= 1.3x",
            "met" if warm <= 1.3 else "MISSED",
        ),
        Row(
            "4. the same, a process's first run (cold pages)",
            f"{ratio(cold[True], cold[False]):.3f}x",
            "",
            "n/a",
        ),
        Row(
            "4. every step, then the derivatives (computed on first use)",
            f"{ratio(times['every+derivative'], times['end']):.3f}x the end-only run",
            "",
            "n/a",
        ),
    ]


# --- the table ---------------------------------------------------------------------------------


def rows(quick: bool = False) -> list[Row]:
    """Every row (see the module docstring)."""
    sizes = QUICK if quick else FULL
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        out = []
        for part in (one_trajectory, generality, simulate_storage, batches):
            out += part(sizes)
        return out
    finally:
        numba.set_num_threads(threads)


def main(argv: list[str] | None = None) -> list[Row]:
    """Run the rows, print them as a table with the load average; returns the rows."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smaller sizes")
    options = parser.parse_args(argv)
    before = load_average()
    log(f"load average {before}")
    found = rows(options.quick)
    print("\n".join(table(found)))
    print(
        f"\nload average {before} at the start, {load_average()} at the end ({os.cpu_count()} CPUs)"
    )
    return found


if __name__ == "__main__":
    main()
