"""Linear flutter of many cases (rows 3a-3h): ``aeroharvest.flutter`` one case at a time,
``linear_flutter_batch`` on all at once, and the other ways of finding the first crossing in
``flutter_alternatives.py`` against it (the issue's target: >= 10x the straightforward NumPy
approach, same speeds to 1e-10).
"""

from __future__ import annotations

import dataclasses
import time

import flutter_alternatives
import numpy as np
from common import Row, interleaved, log, median, ratio, timed, verdict

import aeroharvest
from aeroharvest import presets
from aeroharvest.analysis.linear.common import FlutterSettings
from aeroharvest.analysis.linear.dispatch import divergence_speed, linear_flutter_batch


def bench_flutter(sizes, rows: list[Row], notes: list[str]) -> None:
    case = presets.seed_quasi_steady()
    grid = [
        dataclasses.replace(case, harvester=dataclasses.replace(case.harvester, kappa=k, lam=lam))
        for k in np.linspace(2e-6, 10e-6, 100)
        for lam in np.geomspace(0.1e9, 2e9, 100)
    ]  # the 10,000 cases
    rng = np.random.default_rng(1)
    chosen = rng.choice(len(grid), size=sizes.flutter_cases, replace=False)
    cases = [grid[i] for i in chosen]
    log(f"3. linear flutter: {len(cases)} of the 10,000 cases one by one")
    aeroharvest.flutter(cases[0])
    per_case, divergence, speeds = [], [], []
    for c in cases:
        start = time.perf_counter()
        result = aeroharvest.flutter(c)
        per_case.append(time.perf_counter() - start)
        speeds.append(np.nan if result.speed is None else result.speed)
        # The static-divergence search inside linear_flutter, timed on its own to locate the cost.
        divergence.append(timed(lambda c=c: divergence_speed(c)))
    total = 10_000 * float(np.mean(per_case))
    rows.append(
        Row(
            "3a. linear flutter speed, 10,000 cases (kappa x lam), aeroharvest.flutter per case",
            f"{total:.0f} s extrapolated ({len(cases)} cases timed: {1e3 * median(per_case):.1f} "
            f"ms/case median, {1 / np.mean(per_case):.0f} cases/s)",
            "reference (one call per case), no target",
            "n/a",
        )
    )

    count = sizes.flutter_batch_cases
    log(f"3. linear flutter: linear_flutter_batch on {count} cases, {sizes.flutter_batch_repeats}x")
    batch_cases = grid[:: len(grid) // count]  # spread over the grid
    batch_times = []
    linear_flutter_batch(grid[:20])
    for _ in range(sizes.flutter_batch_repeats):
        batch_times.append(timed(lambda: linear_flutter_batch(batch_cases)))
    batch_total = median(batch_times) * 10_000 / len(batch_cases)
    together = linear_flutter_batch(cases)
    agree = np.allclose(
        [np.nan if r.speed is None else r.speed for r in together],
        speeds,
        rtol=1e-9,
        equal_nan=True,
    )
    extrapolated = "" if len(batch_cases) == 10_000 else f", extrapolated from {len(batch_cases)}"
    rows.append(
        Row(
            "3b. the same 10,000 with linear_flutter_batch (all cases at once)",
            f"{batch_total:.1f} s (median of {len(batch_times)}{extrapolated}; "
            f"{10_000 / batch_total:.0f} cases/s; speeds equal to 3a's: {'yes' if agree else 'NO'})",
            "a few seconds (<= 5 s)",
            verdict(batch_total <= 5.0),
        )
    )
    bench_flutter_methods(sizes, rows, notes, batch_cases)
    bench_flutter_unsteady(sizes, rows, count)
    notes.append(
        f"Flutter: 3a times {len(cases)} random cases of a 100 x 100 (kappa, lam) grid one by one "
        f"and extrapolates to 10,000; {int(np.isfinite(speeds).sum())} of them flutter in range. "
        f"Of the time per case, {100 * sum(divergence) / sum(per_case):.0f} % is in "
        f"`divergence_speed` (scan grid of {len(FlutterSettings().grid())} speeds)."
    )


def bench_flutter_methods(sizes, rows: list[Row], notes: list[str], cases) -> None:
    """3d-3g: the straightforward NumPy approach and the alternatives of
    ``benchmarks/flutter_alternatives.py`` against ``linear_flutter_batch``, interleaved."""
    settings = FlutterSettings()

    def ours_speeds(selection):
        return np.array(
            [np.nan if r.speed is None else r.speed for r in linear_flutter_batch(selection)]
        )

    methods = {
        "linear_flutter_batch": ours_speeds,
        "straightforward": lambda c: flutter_alternatives.straightforward(c, settings),
        "eigenvalue scan": lambda c: flutter_alternatives.eigenvalue_scan(c, settings),
        "bialternate": lambda c: flutter_alternatives.bialternate(c, settings),
        "continuation": lambda c: flutter_alternatives.continuation(c, settings),
    }
    reference = ours_speeds(cases)
    agree = {}
    for name, method in methods.items():
        found = method(cases)
        with np.errstate(invalid="ignore"):
            worst = float(np.nanmax(np.abs(found - reference) / reference))
        same = bool(np.array_equal(np.isnan(found), np.isnan(reference)))
        agree[name] = (same and worst <= 1e-10, worst)
    rounds = sizes.flutter_batch_repeats
    log(f"3d-g. flutter methods on {len(cases)} cases, {rounds} interleaved rounds")
    times = interleaved({name: (lambda m=m: m(cases)) for name, m in methods.items()}, rounds)
    ours = times["linear_flutter_batch"]
    scale = 10_000 / len(cases)
    extrapolated = "" if len(cases) == 10_000 else f", extrapolated from {len(cases)}"
    labels = {
        "straightforward": (
            "3d. 10,000 flutter speeds: straightforward NumPy (eigvals on 120 speeds, then brentq "
            "per case) / linear_flutter_batch",
            ">= 10x, same speeds to 1e-10",
        ),
        "eigenvalue scan": (
            "3e. the same: the previous eigenvalue scan (eigvals up the grid, Newton on det Z) / "
            "linear_flutter_batch",
            "reference, no target",
        ),
        "bialternate": (
            "3f. the same: bialternate product 2A(U) (.) I, all roots from one companion "
            "eigenproblem per case / linear_flutter_batch",
            "reference, no target",
        ),
        "continuation": (
            "3g. the same: eigenvalue continuation in U (Newton on det Z(s, U) up the grid) / "
            "linear_flutter_batch",
            "reference, no target",
        ),
    }
    for name, (label, target) in labels.items():
        speedup = ratio(times[name], ours)
        ok, worst = agree[name]
        measured = (
            f"{speedup:.1f}x ({scale * median(times[name]):.2f} s vs "
            f"{scale * median(ours):.2f} s{extrapolated}; speeds {'equal' if ok else 'DIFFER'}, "
            f"largest relative difference {worst:.1e})"
        )
        status = verdict(speedup >= 10 and ok) if name == "straightforward" else "n/a"
        rows.append(Row(label, measured, target, status))
    notes.append(
        "Flutter methods (3d-3g): each ends with Newton on det Z where it finds a bracket, except "
        "the straightforward one (brentq to rtol 1e-14); all on the 100 x 100 (kappa, lam) grid of "
        "seed_quasi_steady (n = 5 states); median of per-round ratios."
    )


def bench_flutter_unsteady(sizes, rows: list[Row], count: int) -> None:
    """3h: the two fastest alternatives and the straightforward one on the 7-state unsteady model
    (the bialternate product grows as n^6, the Hurwitz scan as n^3)."""
    case = presets.seed_unsteady()
    grid = [
        dataclasses.replace(case, harvester=dataclasses.replace(case.harvester, kappa=k, lam=lam))
        for k in np.linspace(2e-6, 10e-6, 100)
        for lam in np.geomspace(0.1e9, 2e9, 100)
    ]
    cases = grid[:: len(grid) // count]
    settings = FlutterSettings()

    def ours():
        return np.array(
            [np.nan if r.speed is None else r.speed for r in linear_flutter_batch(cases)]
        )

    methods = {
        "ours": ours,
        "straightforward": lambda: flutter_alternatives.straightforward(cases, settings),
        "bialternate": lambda: flutter_alternatives.bialternate(cases, settings),
    }
    reference = ours()
    agree = {}
    for name, method in methods.items():
        found = method()
        with np.errstate(invalid="ignore"):
            worst = float(np.nanmax(np.abs(found - reference) / reference))
        agree[name] = bool(np.array_equal(np.isnan(found), np.isnan(reference))) and worst <= 1e-10
    log(f"3h. flutter methods, unsteady model, {len(cases)} cases")
    times = interleaved(methods, sizes.flutter_batch_repeats)
    scale = 10_000 / len(cases)
    rows.append(
        Row(
            "3h. seed_unsteady (7 states), 100 x 100 (kappa, lam): straightforward NumPy / "
            "linear_flutter_batch; bialternate product / linear_flutter_batch",
            f"{ratio(times['straightforward'], times['ours']):.1f}x; "
            f"{ratio(times['bialternate'], times['ours']):.1f}x "
            f"({scale * median(times['ours']):.2f} s per 10,000; speeds equal to 1e-10: "
            f"{'yes' if agree['straightforward'] and agree['bialternate'] else 'NO'})",
            ">= 10x for the straightforward one (same target as 3d)",
            verdict(ratio(times["straightforward"], times["ours"]) >= 10 and all(agree.values())),
        )
    )
