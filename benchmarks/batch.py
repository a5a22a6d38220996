"""The batch grid of 10,000 trajectories, and ``response_batch`` against ``integrate_batch`` on it.

The grid: 20 kappa in 2e-6..10e-6 x 20 lam in 0.1e9..2e9 x 25 U in 1.5..2.5 of
``seed_quasi_steady``, RK4 ``dt = 0.02``, ``t_end = 200`` (``--quick``: 40), window half the run.
It is also the batch of the C SIMD and diffrax rows (``peers.py``).
"""

from __future__ import annotations

import dataclasses

import numba
import numpy as np
from common import DT, Row, interleaved, log, median, ratio, verdict

import aeroharvest.integrators.batch as batch_module
from aeroharvest import AeroelasticSystem, presets
from aeroharvest.analysis.time.response import ResponseSettings, response_batch
from aeroharvest.analysis.time.simulate import state_bounds
from aeroharvest.integrators import FieldStack
from aeroharvest.integrators.batch import CALL_SECONDS, integrate_batch
from aeroharvest.model.impedance_stack import state_matrices

KAPPAS = np.linspace(2e-6, 10e-6, 20)
LAMS = np.linspace(0.1e9, 2e9, 20)
SPEEDS = np.linspace(1.5, 2.5, 25)


def batch_grid(t_end: float) -> dict:
    """The 10,000 runs: their cases and speeds (for ``response_batch``), the stack of their vector
    fields, the initial state, bound, step, steps and window (for ``integrate_batch``)."""
    case = presets.seed_quasi_steady()
    cases, speeds, stacks = [], [], []
    for kappa in KAPPAS:
        for lam in LAMS:
            point = dataclasses.replace(
                case, harvester=dataclasses.replace(case.harvester, kappa=kappa, lam=lam)
            )
            stacks.append(AeroelasticSystem(point).vector_fields(SPEEDS))
            cases += [point] * len(SPEEDS)
            speeds += [float(u) for u in SPEEDS]
    stack = FieldStack(
        # the bits response_batch builds (AeroelasticSystem.vector_fields' differ in the last bit)
        matrices=state_matrices(cases, speeds),
        vectors=np.concatenate([s.vectors for s in stacks]),
        parameters=np.concatenate([s.parameters for s in stacks]),
        template=stacks[0].template,
    )
    n_steps = int(round(t_end / DT))
    return {
        "cases": cases,
        "speeds": speeds,
        "stack": stack,
        "y0": AeroelasticSystem(case).initial_state(),
        "bound": state_bounds(case, ResponseSettings().displacement_bound),
        "dt": DT,
        "t_end": t_end,
        "n_steps": n_steps,
        "window": n_steps // 2,
    }


def integrated_grid(batch: dict):
    """``integrate_batch`` on the grid of :func:`batch_grid` (RK4, its step, window and bound)."""
    return integrate_batch(
        batch["stack"],
        batch["y0"],
        dt=batch["dt"],
        n_steps=batch["n_steps"],
        window=batch["window"],
        bound=batch["bound"],
    )


def bench_response(batch: dict, rounds: int, rows: list[Row], notes: list[str]) -> None:
    """2d. ``response_batch`` against ``integrate_batch`` on the same runs, one thread each."""
    cases, speeds = batch["cases"], batch["speeds"]
    settings = ResponseSettings(
        t_end=batch["t_end"], dt=batch["dt"], window=batch["window"] * batch["dt"]
    )

    def integrated():
        return integrated_grid(batch)

    def response():
        return response_batch(cases, speeds, settings)

    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        log(f"2d. response_batch vs integrate_batch, {len(cases)} runs, {rounds} rounds")
        times = interleaved({"response": response, "batch": integrated}, rounds)
        rows_out, result = response(), integrated()
    finally:
        numba.set_num_threads(threads)
    same = all(
        row["P_e"] == float(result.mean_square[k, -1]) / c.harvester.lam
        for k, (row, c) in enumerate(zip(rows_out, cases, strict=True))
    )
    counts = np.bincount(result.status, minlength=3)
    overhead = ratio(times["response"], times["batch"])
    rows.append(
        Row(
            f"2d. response_batch / integrate_batch on the same {len(cases)} runs of "
            f"{batch['n_steps']} RK4 steps (set-up and rows included, 1 thread)",
            f"{overhead:.3f}x ({median(times['response']):.2f} vs {median(times['batch']):.2f} s; "
            f"same mean powers: {'yes' if same else 'NO'})",
            "<= 1.1x",
            verdict(overhead <= 1.1 and same),
        )
    )
    notes.append(
        f"Batch grid (2d, 9): kappa 2e-6..10e-6 (20) x lam 0.1e9..2e9 (20) x U 1.5..2.5 (25), "
        f"dt={DT}, t_end={batch['t_end']:g}, window {batch['window']} steps; statuses: "
        f"{counts[0]} completed, {counts[1]} non-finite, {counts[2]} past the bound."
    )


def bench_calls(batch: dict, rounds: int, rows: list[Row]) -> None:
    """2e. ``integrate_batch`` as it runs, in calls of about ``CALL_SECONDS`` (a signal stops it
    between two), against the same runs in one call of the kernel (as before issue 18)."""

    def run():
        return integrated_grid(batch)

    sliced = batch_module.first_call_steps

    def in_one_call():
        batch_module.first_call_steps = lambda m, n: batch["n_steps"]
        try:
            return run()
        finally:
            batch_module.first_call_steps = sliced

    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        log(f"2e. integrate_batch in calls / in one call, {rounds} rounds")
        times = interleaved({"calls": run, "one": in_one_call}, rounds)
        a, b = run(), in_one_call()
    finally:
        numba.set_num_threads(threads)
    same = all(
        np.array_equal(getattr(a, k), getattr(b, k), equal_nan=True)
        for k in ("final_state", "max_abs", "mean_square", "status", "steps")
    )
    cost = ratio(times["calls"], times["one"])
    rows.append(
        Row(
            f"2e. integrate_batch in calls of about {CALL_SECONDS} s (the default: a signal stops "
            f"it between two) / in one call, the same {len(batch['speeds'])} runs of "
            f"{batch['n_steps']} RK4 steps, 1 thread",
            f"{cost:.3f}x ({median(times['calls']):.2f} vs {median(times['one']):.2f} s; "
            f"same bits: {'yes' if same else 'NO'})",
            "<= 1.02x, the same bits",
            verdict(cost <= 1.02 and same),
        )
    )
