"""Benchmarks of aeroharvest (issue 11, "Performance at equal accuracy"): ``python
benchmarks/run.py [--quick]``.

Prints a table of ratios against the targets and writes ``benchmarks/results.md``. This file only
drives the rows, which live in one module per kind: ``kernels.py`` (the compiled integrators: one
trajectory at equal error, the cost of each term, batches and threads, ``simulate``'s storage),
``single.py`` (RK4 against C), ``peers.py`` (other ODE solvers, the C SIMD batch kernel, diffrax),
``batch.py`` (``response_batch``), ``flutter.py`` (linear flutter of many cases),
``continuation.py`` (a branch of cycles), ``before.py`` (against the code before issue 11) and
``commands.py`` (the command line). Every timing is the median of several repeats after a warm-up
call; competing variants run interleaved, round by round, and each ratio is the median of the
per-round ratios, so that the noise of a shared machine hits both sides alike. See
``benchmarks/README.md`` for what each row measures.
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import os
import platform
import time
from pathlib import Path

import batch
import before
import commands
import continuation
import flutter
import kernels
import numba
import numpy as np
import peers
import scipy
import single
from common import Row, load_average, log, paper_problem, table

import aeroharvest

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results.md"


REMOVED = (
    "Removed with the port to the VectorField API: benchmarks/prototypes.py and its row 1g "
    "(hand-written RK4 kernels that only measured what bounded the old generic tableau kernel); "
    "rows 1a/1d (that generic kernel, kernels.integrate_fixed, no longer exists); rows 1a-1c's own "
    "RK45 search (RK45's tolerance now comes from row 1, its ratio to RK4 is in rows 1 and 8); row "
    "4, RKF45 against RK45 at equal tolerance (row 1 compares them at equal error); rows 2a-2b, "
    "now row 3 of kernels.py."
)


@dataclasses.dataclass(frozen=True)
class Sizes:
    """Problem sizes and repeat counts of one run (``kernels.Sizes`` for its rows)."""

    kernels: kernels.Sizes
    repeats: int  # rounds of the fast timings
    scipy_repeats: int  # rounds that include a SciPy run
    batch_t_end: float
    flutter_cases: int
    flutter_batch_cases: int  # cases given to linear_flutter_batch at once
    flutter_batch_repeats: int
    warm_starts: int
    run_reproduce: bool


FULL = Sizes(
    kernels=kernels.FULL,
    repeats=9,
    scipy_repeats=3,
    batch_t_end=200.0,
    flutter_cases=200,
    flutter_batch_cases=10_000,
    flutter_batch_repeats=3,
    warm_starts=3,
    run_reproduce=True,
)
QUICK = Sizes(
    kernels=kernels.QUICK,
    repeats=5,
    scipy_repeats=3,
    batch_t_end=40.0,
    flutter_cases=40,
    flutter_batch_cases=1_000,
    flutter_batch_repeats=3,
    warm_starts=3,
    run_reproduce=False,
)


def machine_info(notes: list[str], load_at_start: str) -> list[str]:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    affinity = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return [
        f"Date: {datetime.datetime.now(datetime.UTC).strftime('%Y-%m-%d %H:%M UTC')}",
        f"CPU: {cpu}; {os.cpu_count()} logical CPUs ({affinity} usable); Numba threads "
        f"{numba.config.NUMBA_NUM_THREADS}",
        f"Load average (1/5/15 min) at the start: {load_at_start}; at the end: {load_average()} "
        "(other work on this shared machine shows here; it hits the 2-core rows most)",
        f"OS: {platform.platform()}",
        f"Python {platform.python_version()}, NumPy {np.__version__}, SciPy {scipy.__version__}, "
        f"Numba {numba.__version__}, aeroharvest {aeroharvest.__version__}",
        *notes,
    ]


def measure(sizes: Sizes, quick: bool, rows: list[Row], notes: list[str]) -> None:
    """Every row, in the order of the table."""
    threads = numba.get_num_threads()
    numba.set_num_threads(1)  # single-thread rows; the scaling row sets its own
    try:
        log("1. one trajectory: the reference (SciPy DOP853, rtol 1e-13) and matched tolerances")
        problem = paper_problem(sizes.kernels.t_end)
        matched = kernels.matched_settings(problem)
        rows += kernels.one_trajectory(sizes.kernels, problem, matched)
        single.bench_c_single(problem, sizes.repeats, rows, notes)
        tolerances = peers.bench_single_peers(
            problem, matched, sizes.repeats, sizes.scipy_repeats, rows, notes
        )
        log("2. the cost of each kind of term")
        rows += kernels.generality(sizes.kernels)
        log("4. simulate storing every step")
        rows += kernels.simulate_storage(sizes.kernels)
        numba.set_num_threads(threads)
        rows += kernels.batches(sizes.kernels)  # 1 and 2 threads
        numba.set_num_threads(1)
        grid = batch.batch_grid(sizes.batch_t_end)
        batch.bench_response(grid, sizes.repeats, rows, notes)
        batch.bench_calls(grid, sizes.repeats, rows)
        peers.bench_batch_peers(max(3, sizes.repeats // 2), rows, notes, grid, tolerances)
        del grid
        flutter.bench_flutter(sizes, rows, notes)
        log("8. a branch of cycles")
        rows += continuation.rows(quick)
        log("10. before issue 11")
        rows += before.rows(quick)
    finally:
        numba.set_num_threads(threads)
    commands.bench_cold_start(sizes, rows)
    commands.bench_cli_start(rows)
    if sizes.run_reproduce:  # the full mode: what users run, from the command line
        commands.bench_sweeps(rows)
    commands.bench_reproduce(sizes, rows)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smaller sizes")
    args = parser.parse_args(argv)
    sizes = QUICK if args.quick else FULL
    began = time.perf_counter()
    load_at_start = load_average()
    log(f"load average {load_at_start}")
    rows: list[Row] = []
    notes: list[str] = []
    measure(sizes, args.quick, rows, notes)
    notes.append(REMOVED)
    elapsed = time.perf_counter() - began
    mode = "--quick" if args.quick else "full"
    notes.append(
        f"Mode: {mode} (one trajectory over t_end = {sizes.kernels.t_end:g}); the whole run took "
        f"{elapsed:.0f} s."
    )
    info = machine_info(notes, load_at_start)
    lines = table(rows)
    print()
    print("\n".join(lines))
    print()
    print("\n".join(info))
    markdown = [
        "# aeroharvest benchmarks",
        "",
        f"Written by `python benchmarks/run.py{' --quick' if args.quick else ''}`. Times are "
        "medians of repeats after a warm-up; ratios are medians of per-round ratios of variants "
        "run side by side. See README.md in this directory for what each row measures.",
        "",
        *lines,
        "",
        "## Machine and notes",
        "",
        *[f"- {line}" for line in info],
        "",
    ]
    RESULTS.write_text("\n".join(markdown))
    print(f"\nwrote {RESULTS}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
