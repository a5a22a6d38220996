"""The paper's cases give, bit for bit, what they gave before the vector field was generalised.

The digests were recorded with the kernels of commit be88e8f (hand-written cubic right-hand side,
generated RK4/RKF45 kernels and the hand-written batch kernel), on this project's machines, before
the right-hand side became one description (``VectorField``) from which every kernel is generated.
They pin the order of floating-point operations of the paper's case: a change of NumPy, Numba or
LLVM that changes them must be looked at, not waved through.
"""

import hashlib

import numpy as np
import pytest

from aeroharvest import AeroelasticSystem, presets, simulate
from aeroharvest.analysis.time.simulate import state_bounds
from aeroharvest.integrators.batch import integrate_batch

RECORDED = {
    "seed-quasi-steady/rk4/1.5": "5f68f4223658267c858fa37f888ec543",
    "seed-quasi-steady/rkf45/1.5": "d87bdad1b675ca17c91ecc4a522680c0",
    "seed-quasi-steady/rk4/2.1": "e6ef21d98c909b225da016fb13bd1a58",
    "seed-quasi-steady/rkf45/2.1": "8e136c26691fbd605bed48b28d61b5b0",
    "seed-quasi-steady/rk4/2.4": "e73f66993ff267cf1e36d258f9d01c57",
    "seed-quasi-steady/rkf45/2.4": "701d63d287b722cec7481ce1ef67c83e",
    "seed-quasi-steady/batch": "322465154033442711d371a4e3f6ace3",
    "seed-unsteady/rk4/1.5": "bff7e5a4b207a11f57c5a510c3285278",
    "seed-unsteady/rkf45/1.5": "ded34e680e7b5cb09f6b7f157493214b",
    "seed-unsteady/rk4/2.1": "d40a118d3ce3286b4fc95964149182b0",
    "seed-unsteady/rkf45/2.1": "7ddb71cd7c634cc709fb21b59c30687a",
    "seed-unsteady/rk4/2.4": "5ec7ac4738c9f4bf74bc79e592eb7bba",
    "seed-unsteady/rkf45/2.4": "dce5234c25706cff95acb45659351f24",
    "seed-unsteady/batch": "7efa91bbb34ab364e1262fb43046e143",
}


def _digest(*arrays):
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    return h.hexdigest()[:32]


@pytest.mark.parametrize("name", ["seed-quasi-steady", "seed-unsteady"])
@pytest.mark.parametrize("speed", [1.5, 2.1, 2.4])
def test_single_trajectories_keep_their_bits(name, speed):
    case = presets.PRESETS[name]()
    rk4 = simulate(case, speed=speed, t_end=200.0, dt=0.02)
    assert _digest(rk4.t, rk4.y, rk4.derivative) == RECORDED[f"{name}/rk4/{speed}"]
    # (simulate's default rtol is now 1e-10; these were recorded at 1e-9, 1e-12)
    rkf = simulate(case, speed=speed, t_end=200.0, method="rkf45", rtol=1e-9, atol=1e-12)
    assert _digest(rkf.t, rkf.y, rkf.derivative) == RECORDED[f"{name}/rkf45/{speed}"]


@pytest.mark.parametrize("name", ["seed-quasi-steady", "seed-unsteady"])
def test_batches_keep_their_bits(name):
    case = presets.PRESETS[name]()
    system = AeroelasticSystem(case)
    b = integrate_batch(
        system.vector_fields(np.linspace(1.5, 2.5, 11)),
        system.initial_state(),
        dt=0.02,
        n_steps=5000,
        window=1000,
        bound=state_bounds(case),
        signal=0,
    )
    got = _digest(
        b.final_state,
        b.max_abs,
        b.mean_square,
        b.last_peak,
        b.previous_peak,
        b.last_peak_time,
        b.previous_peak_time,
    )
    assert got == RECORDED[f"{name}/batch"]
