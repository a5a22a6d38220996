"""Batched RK4: every trajectory of a batch is the single-trajectory RK4 run, reductions included."""

import dataclasses

import numpy as np
import pytest

from aeroharvest import AeroelasticSystem, ParameterError, simulate
from aeroharvest.analysis.time.peaks import peaks
from aeroharvest.analysis.time.simulate import state_bounds
from aeroharvest.integrators import Term, VectorField, integrate
from aeroharvest.integrators.batch import integrate_batch
from aeroharvest.integrators.kernels import NON_FINITE, OUT_OF_BOUNDS, STATUS_MESSAGES, SUCCESS

DT = 0.02
STEPS = 2000
WINDOW = 500


def _with(case, *, kappa=None, delta=None):
    if kappa is not None:
        case = dataclasses.replace(case, harvester=dataclasses.replace(case.harvester, kappa=kappa))
    if delta is not None:
        case = dataclasses.replace(case, structure=dataclasses.replace(case.structure, delta=delta))
    return case


def _problems(cases_and_speeds):
    """The vector fields and initial states; a linear case (no term) gets the others' plunge
    cubic with a zero vector, so that all share one kernel (as a delta = 0 case once did)."""
    fields, starts = [], []
    for case, speed in cases_and_speeds:
        system = AeroelasticSystem(case)
        fields.append(system.vector_field(speed))
        starts.append(system.initial_state())
    template = next(f for f in fields if f.terms)
    padded = [
        f
        if f.terms
        else VectorField(
            matrix=f.matrix,
            terms=tuple(
                Term(index=t.index, vector=0.0 * t.vector, shape=t.shape) for t in template.terms
            ),
        )
        for f in fields
    ]
    return padded, np.array(starts)


def _single(field, y0, *, dt, n_steps, bound):
    return integrate(field, y0, t_end=n_steps * dt, method="rk4", dt=dt, bound=bound)


# Below flutter (decay), above it (limit cycle) and far above; weak, nominal and strong coupling.
# block=4 on 9 trajectories: full blocks, a partial one, and more blocks than threads.
def test_each_trajectory_is_the_single_trajectory_run(seed_qs):
    bound = state_bounds(seed_qs)
    setups = [
        (_with(seed_qs, kappa=kappa), speed)
        for kappa in (2e-6, 5e-6, 1e-5)
        for speed in (1.5, 2.1, 2.5)
    ]
    fields, starts = _problems(setups)
    batch = integrate_batch(
        fields, starts, dt=DT, n_steps=STEPS, window=WINDOW, bound=bound, block=4
    )
    assert batch.success.all()
    assert np.all(batch.steps == STEPS)
    for t in range(len(setups)):
        run = _single(fields[t], starts[t], dt=DT, n_steps=STEPS, bound=bound)
        assert run.success
        scale = np.max(np.abs(run.y), axis=0)
        assert np.all(
            np.abs(batch.final_state[t] - run.y[-1]) <= 1e-12 * np.abs(run.y[-1]) + 1e-14 * scale
        )
        tail = run.y[-WINDOW:]
        np.testing.assert_allclose(batch.mean_square[t], np.mean(tail**2, axis=0), rtol=1e-12)
        np.testing.assert_allclose(batch.max_abs[t], np.max(np.abs(tail), axis=0), rtol=1e-12)


def test_shared_inputs_broadcast_and_whole_run_window(seed_qs):
    system = AeroelasticSystem(seed_qs)
    speeds = np.array([1.8, 2.2])
    fields = system.vector_fields(speeds)
    batch = integrate_batch(fields, system.initial_state(), dt=0.05, n_steps=400, window=400)
    for t, speed in enumerate(speeds):
        run = _single(
            system.vector_field(speed), system.initial_state(), dt=0.05, n_steps=400, bound=None
        )
        np.testing.assert_allclose(batch.final_state[t], run.y[-1], rtol=1e-12)
        np.testing.assert_allclose(
            batch.mean_square[t], np.mean(run.y[1:] ** 2, axis=0), rtol=1e-12
        )


# Linear (delta = 0) far above flutter passes the bound; strong softening without a bound blows up
# to inf/nan. A trajectory that completes shares each batch.
@pytest.mark.parametrize(
    "delta,speed,bound,expected",
    [
        (0.0, 3.5, np.array([50.0, 50.0, np.inf, np.inf, np.inf]), OUT_OF_BOUNDS),
        (-1e6, 0.5, None, NON_FINITE),
    ],
    ids=["out-of-bounds", "non-finite"],
)
def test_stopped_runs_keep_their_status_and_last_state(seed_qs, delta, speed, bound, expected):
    setups = [(_with(seed_qs, delta=delta), speed), (seed_qs, 2.1)]
    fields, starts = _problems(setups)
    dt, n_steps = 0.5, 600
    batch = integrate_batch(
        fields, starts, dt=dt, n_steps=n_steps, window=100, bound=bound, block=1
    )
    assert list(batch.status) == [expected, SUCCESS]
    for t in range(len(setups)):
        run = _single(fields[t], starts[t], dt=dt, n_steps=n_steps, bound=bound)
        assert run.status == batch.status[t]
        assert batch.steps[t] == run.steps
        np.testing.assert_array_equal(batch.final_state[t], run.y[-1])
    assert np.isnan(batch.mean_square[0]).all() and np.isnan(batch.max_abs[0]).all()
    assert np.isfinite(batch.mean_square[1]).all()
    assert batch.messages()[0] == STATUS_MESSAGES[expected]


def test_invalid_options_are_refused(seed_qs):
    system = AeroelasticSystem(seed_qs)
    fields = system.vector_fields(np.array([1.0, 2.0]))
    y0 = system.initial_state()
    with pytest.raises(ParameterError, match="window"):
        integrate_batch(fields, y0, dt=0.1, n_steps=10, window=11)
    with pytest.raises(ParameterError, match="y0s has shape"):
        integrate_batch(fields, np.zeros((3, 5)), dt=0.1, n_steps=10, window=5)
    with pytest.raises(ParameterError, match="matrix has shape"):
        integrate_batch(VectorField(matrix=np.zeros((5, 4))), y0, dt=0.1, n_steps=10, window=5)
    mixed = [
        system.vector_field(1.0),
        AeroelasticSystem(_with(seed_qs, delta=0.0)).vector_field(1.0),
    ]
    with pytest.raises(ParameterError, match="signatures"):
        integrate_batch(mixed, y0, dt=0.1, n_steps=10, window=5)


# Peak tracking: seed case (delta = 10) below and above flutter, and a linear (delta = 0) case
# growing past a displacement bound of 1 (it stops at step 8990 of 10000). Shared bound, so the
# seed runs (amplitudes < 0.2) complete.
PEAK_BOUND = 1.0
PEAK_T_END = 200.0


def _peak_setups(case):
    linear = _with(case, delta=0.0)
    return [(case, 1.9), (case, 2.05), (case, 2.1), (case, 2.3), (linear, 2.5)]


def _last_two(t, x, dx):
    """Count and last two peaks (value, time; nan where fewer) as ``peaks`` finds them."""
    found = peaks(t, x, dx)
    pad = np.full(2, np.nan)
    values = np.concatenate([pad, found.values])[::-1]
    times = np.concatenate([pad, found.times])[::-1]
    return len(found), values[0], times[0], values[1], times[1]


def _batch_peaks(batch, t):
    return (
        batch.peak_count[t],
        batch.last_peak[t],
        batch.last_peak_time[t],
        batch.previous_peak[t],
        batch.previous_peak_time[t],
    )


def _assert_same_peaks(got, expected):
    assert got[0] == expected[0]
    np.testing.assert_allclose(got[1:], expected[1:], rtol=1e-12, atol=0.0)


@pytest.mark.parametrize("label", ["h", "alpha", "v"])
def test_peaks_are_those_of_the_single_trajectory_history(seed_qs, label):
    setups = _peak_setups(seed_qs)
    signal = seed_qs.state_labels.index(label)
    fields, starts = _problems(setups)
    n_steps = int(round(PEAK_T_END / DT))
    batch = integrate_batch(
        fields,
        starts,
        dt=DT,
        n_steps=n_steps,
        window=WINDOW,
        bound=state_bounds(seed_qs, PEAK_BOUND),
        block=2,
        signal=signal,
    )
    assert batch.signal == signal
    assert list(batch.status) == [SUCCESS] * 4 + [OUT_OF_BOUNDS]
    for t, (case, speed) in enumerate(setups):
        run = simulate(case, speed=speed, t_end=PEAK_T_END, dt=DT, displacement_bound=PEAK_BOUND)
        assert run.status == ("completed" if t < 4 else "out-of-bounds")
        assert batch.steps[t] == run.settings["steps"] == len(run.t) - 1
        expected = _last_two(run.t, run.y[:, signal], run.derivative[:, signal])
        assert expected[0] >= 2
        _assert_same_peaks(_batch_peaks(batch, t), expected)
    # The stopped run: the peaks of the unbounded run's history up to the step where it stopped.
    stop = int(batch.steps[4])
    assert stop < n_steps
    free = simulate(setups[4][0], speed=2.5, t_end=PEAK_T_END, dt=DT)
    assert free.success
    part = slice(0, stop + 1)
    truncated = _last_two(free.t[part], free.y[part, signal], free.derivative[part, signal])
    _assert_same_peaks(_batch_peaks(batch, 4), truncated)
    assert batch.peak_count[4] < len(peaks(free.t, free.y[:, signal], free.derivative[:, signal]))


def test_peak_tracking_changes_nothing_else_and_short_runs_give_nan(seed_qs):
    setups = _peak_setups(seed_qs)
    fields, starts = _problems(setups)
    bound = state_bounds(seed_qs, PEAK_BOUND)
    options = dict(dt=DT, n_steps=STEPS, window=WINDOW, bound=bound, block=4)
    plain = integrate_batch(fields, starts, **options)
    tracked = integrate_batch(fields, starts, signal=0, **options)
    assert plain.signal is None and plain.peak_count is None and plain.last_peak is None
    for name in ("final_state", "max_abs", "mean_square", "status", "steps"):
        np.testing.assert_array_equal(getattr(tracked, name), getattr(plain, name))
    # Up to t = 15 the plunge has one peak (near t = 9.5 and 10.2): nan for the previous one.
    short_steps = 750
    short = integrate_batch(
        fields, starts, dt=DT, n_steps=short_steps, window=10, bound=bound, signal=0
    )
    assert list(short.peak_count) == [1] * len(setups)
    assert np.isfinite(short.last_peak).all() and np.isfinite(short.last_peak_time).all()
    assert np.isnan(short.previous_peak).all() and np.isnan(short.previous_peak_time).all()
    for t, (case, speed) in enumerate(setups):
        run = simulate(
            case, speed=speed, t_end=short_steps * DT, dt=DT, displacement_bound=PEAK_BOUND
        )
        _assert_same_peaks(
            _batch_peaks(short, t), _last_two(run.t, run.y[:, 0], run.derivative[:, 0])
        )


@pytest.mark.parametrize("signal", [-1, 5, 1.0, True])
def test_invalid_signal_is_refused(seed_qs, signal):
    system = AeroelasticSystem(seed_qs)
    fields = system.vector_fields(np.array([1.0, 2.0]))
    with pytest.raises(ParameterError, match="signal"):
        integrate_batch(fields, system.initial_state(), dt=0.1, n_steps=10, window=5, signal=signal)
