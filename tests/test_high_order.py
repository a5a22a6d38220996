"""The compiled high-order methods, Tsitouras 5(4) and Dormand-Prince 8(5,3): their order from an
error-vs-step slope, the orders of their error estimates and dense outputs, agreement with SciPy's
DOP853, statuses, switching surfaces, and peaks on the dense output."""

import dataclasses

import numpy as np
import pytest

from aeroharvest import AeroelasticSystem, linear_flutter, presets, simulate
from aeroharvest.analysis.time.peaks import peaks, peaks_of, troughs_of
from aeroharvest.integrators import (
    DOP853,
    METHODS,
    TSIT5,
    Freeplay,
    Power,
    Term,
    VectorField,
    codegen,
    integrate,
)


def _fitted_order(errors, steps):
    slope, _ = np.polyfit(np.log(steps), np.log(errors), 1)
    return slope


@pytest.fixture(scope="module")
def seed_problem():
    system = AeroelasticSystem(presets.seed_quasi_steady())
    return system.vector_field(2.1), system.initial_state()


@pytest.fixture(scope="module")
def pitch_cubic_problem():
    case = presets.lee_price_wong_pitch_cubic()
    system = AeroelasticSystem(case)
    return system.vector_field(1.1 * linear_flutter(case).speed), system.initial_state()


def _fixed_steps(field, y0, tableau, dt, t_end, every):
    """States after fixed steps of ``tableau`` (one call of ``step_kernel`` per step), every
    ``every`` time units."""
    step = codegen.step_kernel(tableau, field)
    y, out = y0.copy(), []
    per_sample = int(round(every / dt))
    for i in range(1, int(round(t_end / dt)) + 1):
        y, _ = step(field.matrix, field.vectors(), field.parameters(), y, dt)
        if i % per_sample == 0:
            out.append(y)
    return np.array(out)


def test_the_tableaus_are_consistent():
    for tableau in (TSIT5, DOP853):
        np.testing.assert_allclose(tableau.matrix.sum(axis=1), tableau.nodes, atol=1e-15)
        assert tableau.weights.sum() == pytest.approx(1.0, abs=1e-15)
        # the continuous extension ends on the step (b_i(1) = b_i) and is exact for y' = 1
        ends = tableau.dense_weights.sum(axis=1)
        np.testing.assert_allclose(ends[: tableau.stages], tableau.weights, atol=1e-13)
        np.testing.assert_allclose(ends[tableau.stages :], 0.0, atol=1e-13)
        line = np.zeros(tableau.dense_weights.shape[1])  # sum_i b_i(theta) = theta
        line[0] = 1.0
        np.testing.assert_allclose(tableau.dense_weights.sum(axis=0), line, atol=1e-12)
    assert TSIT5.fsal and not DOP853.fsal
    np.testing.assert_allclose(DOP853.dense_matrix.sum(axis=1), DOP853.dense_nodes, atol=1e-15)


@pytest.mark.parametrize(
    "tableau,steps",
    [(TSIT5, [0.2, 0.1, 0.05, 0.025]), (DOP853, [0.8, 0.4, 0.2, 0.1])],
    ids=["tsit5", "dop853"],
)
def test_fixed_step_convergence_order(tableau, steps, seed_problem):
    # The paper's case above flutter; the largest error over samples every 0.8 up to t = 20,
    # against DOP853 with a step of 0.02 (itself checked against SciPy's DOP853 at rtol 1e-13).
    field, y0 = seed_problem
    reference = _fixed_steps(field, y0, DOP853, 0.02, 20.0, 0.8)
    scipy_end = integrate(field, y0, t_end=20.0, method="scipy-dop853", rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(reference[-1], scipy_end.y[-1], rtol=1e-11, atol=1e-13)
    scale = np.max(np.abs(reference), axis=0)
    errors = [
        np.max(np.abs(_fixed_steps(field, y0, tableau, dt, 20.0, 0.8) - reference) / scale)
        for dt in steps
    ]
    assert _fitted_order(np.array(errors), np.array(steps)) == pytest.approx(
        tableau.order, abs=0.25
    )


def _estimates(tableau, field, y0, steps):
    step = codegen.step_kernel(tableau, field)
    return np.array(
        [
            np.max(np.abs(step(field.matrix, field.vectors(), field.parameters(), y0, h)[1]))
            for h in steps
        ]
    )


def test_error_estimates_have_their_orders(seed_problem):
    field, y0 = seed_problem
    steps = np.array([0.4, 0.2, 0.1, 0.05])
    # Tsit5: b - b_hat with b_hat of order 4: a local error O(h^5)
    assert _fitted_order(_estimates(TSIT5, field, y0, steps), steps) == pytest.approx(5.0, abs=0.2)
    # DOP853: the 5th-order estimate O(h^6), the 3rd-order one O(h^4) ...
    fifth = _estimates(DOP853, field, y0, steps)
    third_pair = dataclasses.replace(
        DOP853, error_weights=DOP853.secondary_error_weights, secondary_error_weights=None
    )
    third = _estimates(third_pair, field, y0, steps)
    assert _fitted_order(fifth, steps) == pytest.approx(6.0, abs=0.2)
    assert _fitted_order(third, steps) == pytest.approx(4.0, abs=0.2)
    # ... and Hairer's combination |e5|^2 / sqrt(|e5|^2 + 0.01 |e3|^2), O(h^8) while e3 dominates
    combined = fifth**2 / np.sqrt(fifth**2 + 0.01 * third**2)
    assert np.all(0.01 * third**2 > 100 * fifth**2)
    assert _fitted_order(combined, steps) == pytest.approx(8.0, abs=0.3)


def _closed_form(name):
    """A problem with its exact solution: the harmonic oscillator, or the nonlinear
    ``y' = y^2`` from 1/2 (``y = 1 / (2 - t)``)."""
    if name == "oscillator":
        field = VectorField(matrix=[[0.0, 1.0], [-1.0, 0.0]])
        return field, np.array([1.0, 0.0]), lambda t: np.array([np.cos(t), -np.sin(t)])
    field = VectorField(matrix=[[0.0]], terms=(Term(index=0, vector=[1.0], shape=Power(2)),))
    return field, np.array([0.5]), lambda t: np.array([1.0 / (2.0 - t)])


@pytest.mark.parametrize(
    "method,steps,order",
    [("tsit5", [0.1, 0.05, 0.025, 0.0125], 4), ("dop853", [0.3, 0.2, 0.15, 0.1], 7)],
)
@pytest.mark.parametrize("problem,within", [("oscillator", 0.2), ("riccati", 0.5)])
def test_dense_output_has_its_order(method, steps, order, problem, within):
    # One step of size h (tolerances so loose that it is accepted); the interpolant against the
    # exact solution at theta = 1/4, 1/2, 3/4: a local error O(h^(order + 1)). On y' = y^2 the
    # DOP853 slope still falls towards 8 (8.5 to 8.3 between these steps) where the errors reach
    # rounding (1e-14); one order less would give 7.
    field, y0, exact = _closed_form(problem)
    errors = []
    for h in steps:
        run = integrate(field, y0, t_end=h, method=method, first_step=h, rtol=1.0, atol=1.0)
        assert run.steps == 1 and run.interpolant == "dense" and run.dense_order == order
        errors.append(
            max(
                np.max(np.abs(run.interpolate(theta * h) - exact(theta * h)))
                for theta in (0.25, 0.5, 0.75)
            )
        )
    assert _fitted_order(np.array(errors), np.array(steps)) == pytest.approx(order + 1, abs=within)


def test_dense_output_at_the_step_midpoints_of_a_run(seed_problem):
    # At every step midpoint the DOP853 interpolant is as accurate as the steps (rtol 1e-10);
    # the cubic Hermite interpolant of the same samples is far worse across such long steps.
    field, y0 = seed_problem
    run = integrate(field, y0, t_end=60.0, method="dop853", rtol=1e-10, atol=1e-12)
    from scipy.integrate import solve_ivp

    exact = solve_ivp(
        lambda _t, y: field(y),
        (0, 60.0),
        y0,
        method="DOP853",
        rtol=1e-13,
        atol=1e-15,
        dense_output=True,
    )
    mid = 0.5 * (run.t[:-1] + run.t[1:])
    scale = np.max(np.abs(run.y), axis=0)
    dense_error = np.max(np.abs(run.interpolate(mid) - exact.sol(mid).T) / scale)
    hermite = dataclasses.replace(run, method="rk4")  # the same samples, interpolated by cubics
    assert hermite.interpolant == "hermite"
    hermite_error = np.max(np.abs(hermite.interpolate(mid) - exact.sol(mid).T) / scale)
    assert dense_error < 1e-8
    assert hermite_error > 100 * dense_error
    # the interpolant passes through the samples
    np.testing.assert_array_equal(run.interpolate(run.t[:-1]), run.y[:-1])
    np.testing.assert_allclose(run.interpolate(run.t[1:]), run.y[1:], rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("problem", ["seed_problem", "pitch_cubic_problem"])
def test_compiled_dop853_agrees_with_scipy_to_its_tolerance(problem, request):
    field, y0 = request.getfixturevalue(problem)
    t_end = 200.0
    exact = integrate(field, y0, t_end=t_end, method="scipy-dop853", rtol=1e-13, atol=1e-15)
    scale = np.max(np.abs(exact.y), axis=0)
    for rtol in (1e-7, 1e-10):
        ours = integrate(field, y0, t_end=t_end, method="dop853", rtol=rtol, atol=rtol * 1e-2)
        scipy = integrate(
            field, y0, t_end=t_end, method="scipy-dop853", rtol=rtol, atol=rtol * 1e-2
        )
        assert ours.success and ours.t[-1] == t_end
        ours_error = np.max(np.abs(ours.y[-1] - exact.y[-1]) / scale)
        scipy_error = np.max(np.abs(scipy.y[-1] - exact.y[-1]) / scale)
        # as accurate as SciPy's at the same tolerance (to a factor 3) and within it over the
        # run (global error bounded by a few hundred local tolerances)
        assert ours_error < 3 * scipy_error + 1e-13
        assert ours_error < 300 * rtol
        # with a similar number of steps (the PI controller against SciPy's elementary one)
        assert 0.7 < ours.steps / scipy.steps < 1.3


def test_tsit5_tolerance_controls_the_error(seed_problem):
    field, y0 = seed_problem
    exact = integrate(field, y0, t_end=50.0, method="scipy-dop853", rtol=1e-13, atol=1e-15).y[-1]
    errors = []
    for rtol in (1e-6, 1e-8, 1e-10):
        run = integrate(field, y0, t_end=50.0, method="tsit5", rtol=rtol, atol=rtol * 1e-2)
        errors.append(np.max(np.abs(run.y[-1] - exact) / (np.abs(exact) + 1e-2)))
    assert errors[0] > errors[1] > errors[2]
    assert errors[0] / errors[2] > 1000
    assert errors[2] < 1e-8


def _blow_up():
    """``y' = y^2`` from 1: infinite at t = 1."""
    return VectorField(matrix=[[0.0]], terms=(Term(index=0, vector=[1.0], shape=Power(2)),))


@pytest.mark.parametrize("method", ["rkf45", "tsit5", "dop853"])
def test_statuses_of_the_compiled_adaptive_methods(method):
    one = np.array([1.0])
    run = integrate(_blow_up(), one, t_end=2.0, method=method)
    assert run.status == 4 and "below its minimum" in run.message  # step too small
    assert 0.99 < run.t[-1] < 1.0
    run = integrate(_blow_up(), one, t_end=2.0, method=method, bound=1e6)
    assert run.status == 2 and run.t[-1] < 1.0 and np.all(run.y[:-1, 0] <= 1e6)
    run = integrate(_blow_up(), one, t_end=0.5, method=method, max_steps=5)
    assert run.status == 3 and run.steps == 5 and run.t[-1] < 0.5
    run = integrate(_blow_up(), np.array([np.nan]), t_end=0.5, method=method)
    assert run.status == 1 and run.t[-1] == 0.0
    # an accepted step's slope is f of the accepted state (FSAL for Tsit5)
    run = integrate(_blow_up(), np.array([0.5]), t_end=1.0, method=method)
    assert run.success
    np.testing.assert_allclose(run.derivative, run.y**2, rtol=1e-15)


# --- freeplay: the closed-form oscillator of test_vector_field.py ---------------------------------
GAP, START = 0.3, 1.0


def _oscillator(gap=GAP):
    terms = () if gap == 0.0 else (Term(index=0, vector=[0.0, -1.0], shape=Freeplay(gap=gap)),)
    return VectorField(matrix=[[0.0, 1.0], [-1.0, 0.0]], terms=terms)


def _exact(t, gap=GAP, a=START):
    w = a - gap
    t1 = np.pi / 2
    t2 = t1 + 2 * gap / w
    t3 = t2 + np.pi
    t4 = t3 + 2 * gap / w
    t = t % (2 * np.pi + 4 * gap / w)
    if t <= t1:
        return np.array([gap + w * np.cos(t), -w * np.sin(t)])
    if t <= t2:
        return np.array([gap - w * (t - t1), -w])
    if t <= t3:
        return np.array([-gap - w * np.sin(t - t2), -w * np.cos(t - t2)])
    if t <= t4:
        return np.array([-gap + w * (t - t3), w])
    return np.array([gap + w * np.sin(t - t4), w * np.cos(t - t4)])


PERIOD = 2 * np.pi + 4 * GAP / (START - GAP)
T_END = 3 * PERIOD + 1.234


@pytest.mark.parametrize("method,order", [("tsit5", 5), ("dop853", 8)])
@pytest.mark.parametrize("gap", [0.0, GAP], ids=["smooth", "freeplay"])
def test_the_order_is_kept_across_switches(method, order, gap):
    # Steps of one size h (tolerances so loose that every step is accepted at max_step), cut at
    # every switch: the global error still falls as h^order.
    exact = _exact(T_END, gap=gap)
    counts = np.array([40, 56, 80, 112]) if method == "dop853" else np.array([200, 400, 800, 1600])
    errors = []
    for count in counts:
        h = T_END / count
        run = integrate(
            _oscillator(gap),
            np.array([START, 0.0]),
            t_end=T_END,
            method=method,
            rtol=1.0,
            atol=1.0,
            first_step=h,
            max_step=h,
        )
        assert run.success
        errors.append(np.max(np.abs(run.y[-1] - exact)))
    assert _fitted_order(np.array(errors), T_END / counts) == pytest.approx(order, abs=0.35)


@pytest.mark.parametrize("method,gain", [("tsit5", 2), ("dop853", 10)])
def test_peaks_on_the_dense_output_of_the_freeplay_oscillator(method, gain):
    # x peaks at START at t = k PERIOD and troughs at -START half a period later; loose
    # tolerances give long steps, where the method's interpolant is needed (Tsit5's is of order
    # 4 against the cubic's 3; DOP853's of order 7).
    run = integrate(
        _oscillator(), np.array([START, 0.0]), t_end=T_END, method=method, rtol=1e-7, atol=1e-9
    )
    found = peaks_of(run, 0)
    lows = troughs_of(run, 0)
    expected = np.arange(1, 4) * PERIOD
    assert len(found) == 3 and len(lows) == 3
    np.testing.assert_allclose(found.times, expected, atol=1e-6)
    np.testing.assert_allclose(lows.times, expected - PERIOD / 2, atol=1e-6)
    dense_error = np.max(np.abs(found.values - START))
    hermite = peaks(run.t, run.y[:, 0], run.derivative[:, 0])
    hermite_error = np.max(np.abs(hermite.values - START))
    assert dense_error < 1e-7
    assert hermite_error > gain * dense_error
    np.testing.assert_allclose(lows.values, -START, atol=1e-7)


def test_peaks_of_a_hermite_run_are_those_of_peaks(seed_qs):
    run = simulate(seed_qs, speed=2.1, t_end=100.0)
    assert run.trajectory.interpolant == "hermite"
    expected = peaks(run.t, run["h"], run.derivative[:, 0])
    found = peaks_of(run, "h")
    np.testing.assert_array_equal(found.times, expected.times)
    np.testing.assert_array_equal(found.values, expected.values)


def test_simulate_with_the_compiled_dop853_finds_the_paper_peaks(seed_qs):
    # the plunge peaks of the paper's case: on DOP853's own dense output at rtol 1e-9 they agree
    # with fine RK4 (dt = 0.005, Hermite) to its accuracy
    fine = simulate(seed_qs, speed=2.1, t_end=200.0, dt=0.005)
    run = simulate(seed_qs, speed=2.1, t_end=200.0, method="dop853", rtol=1e-9, atol=1e-11)
    expected, found = peaks_of(fine, "h"), peaks_of(run, "h")
    assert len(found) == len(expected) >= 20
    # (the cubic Hermite interpolant of the same DOP853 samples is off by about 3e-6 and 3e-4)
    np.testing.assert_allclose(found.values, expected.values, rtol=0, atol=1e-9)
    np.testing.assert_allclose(found.times, expected.times, rtol=0, atol=2e-7)
    np.testing.assert_allclose(run.interpolate(found.times)[:, 0], found.values, atol=1e-15)


def test_the_command_line_offers_every_method():
    from aeroharvest import cli

    assert tuple(cli.METHODS) == METHODS
    assert "scipy-dop853" in METHODS and "dop853" in METHODS and "tsit5" in METHODS


def test_the_freeplay_pieces_are_the_shape_between_its_switches():
    shape = Freeplay(gap=0.2, preload=0.05)
    below, inside, above = (
        shape._evaluate(source, x)
        for source, x in zip(
            shape.piece_sources("x", ["p0", "p1"]),
            (np.array([-0.8, -0.16]), np.array([-0.14, 0.0, 0.24]), np.array([0.26, 0.9])),
            strict=True,
        )
    )
    np.testing.assert_allclose(below, shape.value(np.array([-0.8, -0.16])), atol=1e-15)
    np.testing.assert_allclose(inside, shape.value(np.array([-0.14, 0.0, 0.24])), atol=1e-15)
    np.testing.assert_allclose(above, shape.value(np.array([0.26, 0.9])), atol=1e-15)
    # continued beyond the switches as the same smooth (here linear) piece
    inner = shape.piece_sources("x", ["p0", "p1"])[1]
    np.testing.assert_allclose(shape._evaluate(inner, np.array([0.5, -0.5])), [-0.5, 0.5])


@pytest.mark.parametrize("method", ["tsit5", "dop853"])
def test_dense_output_across_the_switches_of_the_freeplay_oscillator(method):
    # Every step ends on or before a switch; its interpolant, on the start side's smooth pieces,
    # is at every midpoint about as accurate as the samples (the cubic Hermite one is not).
    run = integrate(
        _oscillator(), np.array([START, 0.0]), t_end=T_END, method=method, rtol=1e-10, atol=1e-12
    )
    mid = 0.5 * (run.t[:-1] + run.t[1:])
    exact = np.array([_exact(t) for t in mid])
    samples = np.max(np.abs(run.y - np.array([_exact(t) for t in run.t])))
    dense = np.max(np.abs(run.interpolate(mid) - exact))
    hermite = np.max(np.abs(dataclasses.replace(run, method="rk4").interpolate(mid) - exact))
    assert dense < 3 * samples + 1e-12
    assert hermite > 10 * dense
