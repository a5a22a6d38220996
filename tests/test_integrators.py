"""Compiled integrators: convergence order, agreement with SciPy's DOP853, blow-up statuses."""

import dataclasses

import numpy as np
import pytest

from aeroharvest import AeroelasticSystem, simulate
from aeroharvest.integrators import RK4, RKF45, VectorField, codegen, integrate


def _problem(case, speed):
    system = AeroelasticSystem(case)
    return system.vector_field(speed), system.initial_state()


def _reference(field, y0, t_end):
    run = integrate(field, y0, t_end=t_end, method="scipy-dop853", rtol=1e-13, atol=1e-15)
    assert run.success
    return run.y[-1]


def _fixed_step(field, y0, tableau, dt, t_end):
    """Final state after fixed steps of any tableau (its propagated weights)."""
    step = codegen.step_kernel(tableau, field)
    y = y0.copy()
    for _ in range(int(round(t_end / dt))):
        y, _ = step(field.matrix, field.vectors(), field.parameters(), y, dt)
    return y


def _fitted_order(errors, steps):
    slope, _ = np.polyfit(np.log(steps), np.log(errors), 1)
    return slope


@pytest.mark.parametrize("tableau", [RK4, RKF45], ids=["rk4", "rkf45-propagated"])
def test_fixed_step_convergence_order(tableau, seed_qs):
    # Nonlinear case (delta = 10, harvester) above flutter; global error at t = 20.
    field, y0 = _problem(seed_qs, 2.1)
    exact = _reference(field, y0, 20.0)
    steps = np.array([0.2, 0.1, 0.05, 0.025])
    errors = []
    for dt in steps:
        final = _fixed_step(field, y0, tableau, dt, 20.0)
        errors.append(np.max(np.abs((final - exact) / (np.abs(exact) + 1e-3))))
    # RKF45 propagates its 4th-order solution (no local extrapolation): order 4 for both.
    assert _fitted_order(np.array(errors), steps) == pytest.approx(4.0, abs=0.15)


def test_rkf45_error_estimate_is_fifth_order_locally(seed_qs):
    field, y0 = _problem(seed_qs, 2.1)
    step = codegen.step_kernel(RKF45, field)
    norms = []
    steps = np.array([0.4, 0.2, 0.1, 0.05])
    for dt in steps:
        _, err = step(field.matrix, field.vectors(), field.parameters(), y0, dt)
        norms.append(np.max(np.abs(err)))
    assert _fitted_order(np.array(norms), steps) == pytest.approx(5.0, abs=0.3)


@pytest.mark.parametrize(
    "fixture,speed", [("seed_qs", 2.1), ("seed_unsteady", 2.4), ("seed_qs", 1.5)]
)
def test_compiled_integrators_agree_with_dop853(fixture, speed, request):
    case = request.getfixturevalue(fixture)
    field, y0 = _problem(case, speed)
    exact = _reference(field, y0, 100.0)
    scale = np.abs(exact) + 1e-2 * np.max(np.abs(exact))
    rk4 = integrate(field, y0, t_end=100.0, method="rk4", dt=0.005)
    rkf = integrate(field, y0, t_end=100.0, method="rkf45", rtol=1e-12, atol=1e-14)
    assert rk4.success and rkf.success
    assert np.max(np.abs(rk4.y[-1] - exact) / scale) < 1e-8
    assert np.max(np.abs(rkf.y[-1] - exact) / scale) < 1e-8


def test_rkf45_tolerance_controls_the_error(seed_qs):
    field, y0 = _problem(seed_qs, 2.1)
    exact = _reference(field, y0, 50.0)
    errors = []
    for rtol in (1e-6, 1e-8, 1e-10):
        run = integrate(field, y0, t_end=50.0, method="rkf45", rtol=rtol, atol=rtol * 1e-2)
        errors.append(np.max(np.abs(run.y[-1] - exact) / (np.abs(exact) + 1e-2)))
    # The tolerance bounds the local error; the global error follows it as about tol^(4/5).
    assert errors[0] > errors[1] > errors[2]
    assert errors[0] / errors[2] > 300
    assert errors[2] < 1e-6


def test_unbounded_linear_growth_stops_with_status_and_keeps_data(seed_qs):
    linear = dataclasses.replace(
        seed_qs, structure=dataclasses.replace(seed_qs.structure, delta=0.0)
    )
    for method in ("rk4", "rkf45", "tsit5", "dop853", "scipy-dop853"):
        options = {"dt": 0.05} if method == "rk4" else {"rtol": 1e-8, "atol": 1e-10}
        run = simulate(
            linear, speed=3.5, t_end=5000.0, method=method, displacement_bound=50.0, **options
        )
        assert run.status == "out-of-bounds", method
        assert run.t[-1] < 5000.0
        assert np.max(np.abs(run["h"][:-1])) <= 50.0 and len(run.t) > 10
        assert "grows without limit" in run.message


def test_non_finite_state_stops_with_status(seed_qs):
    softening = dataclasses.replace(
        seed_qs, structure=dataclasses.replace(seed_qs.structure, delta=-1e6)
    )
    run = simulate(softening, speed=0.5, t_end=100.0, dt=0.5, displacement_bound=np.inf)
    assert run.status == "non-finite"
    assert np.all(np.isfinite(run.y[:-1]))


def test_rk4_needs_whole_steps(seed_qs):
    from aeroharvest import ParameterError

    with pytest.raises(ParameterError, match="whole number of steps"):
        simulate(seed_qs, speed=1.0, t_end=1.0, dt=0.3)


def test_save_every_keeps_the_last_step_and_the_end_time(seed_qs):
    run = simulate(seed_qs, speed=2.1, t_end=10.0, dt=0.02, save_every=7)
    assert run.t[-1] == pytest.approx(10.0) and run.status == "completed"
    full = simulate(seed_qs, speed=2.1, t_end=10.0, dt=0.02)
    np.testing.assert_array_equal(run.y[-1], full.y[-1])
    np.testing.assert_array_equal(run.y[1], full.y[7])


@pytest.mark.parametrize(
    "options,words",
    [
        ({"method": "rk4", "rtol": 1e-6}, ["rtol", "does not apply", "rk4"]),
        ({"method": "rkf45", "save_every": 3}, ["save_every", "rk4"]),
        ({"method": "rkf45", "first_step": -1.0}, ["first_step", "> 0"]),
        ({"method": "rkf45", "dt": 0.1}, ["dt", "does not apply", "first_step"]),
        ({"method": "rk4", "frist_step": 0.1}, ["unknown integrator option", "frist_step"]),
        ({"method": "rk4", "displacement_bound": -1.0}, ["displacement_bound", "> 0"]),
        ({"method": "euler"}, ["method", "rk4", "rkf45", "dop853"]),
    ],
)
def test_options_that_do_not_apply_or_are_out_of_range_are_errors(seed_qs, options, words):
    from aeroharvest import ParameterError

    with pytest.raises(ParameterError) as info:
        simulate(seed_qs, speed=1.0, t_end=1.0, **options)
    for word in words:
        assert word in str(info.value)


def test_results_are_read_only(seed_qs):
    run = simulate(seed_qs, speed=1.0, t_end=1.0)
    with pytest.raises(ValueError):
        run.y[0, 0] = 1.0


def test_without_a_writable_cache_the_kernels_compile_in_memory_to_the_same_bits(
    seed_qs, monkeypatch
):
    reference = simulate(seed_qs, speed=2.1, t_end=20.0)
    adaptive = simulate(seed_qs, speed=2.1, t_end=20.0, method="rkf45")
    monkeypatch.setattr(codegen.loader, "_LOADED", {})
    monkeypatch.setattr(codegen.loader, "_COMPILED", {})
    monkeypatch.setattr(codegen.loader, "_cache_folder", lambda: None)
    np.testing.assert_array_equal(simulate(seed_qs, speed=2.1, t_end=20.0).y, reference.y)
    again = simulate(seed_qs, speed=2.1, t_end=20.0, method="rkf45")
    np.testing.assert_array_equal(again.y, adaptive.y)
    np.testing.assert_array_equal(again.t, adaptive.t)


def _kutta_named_rk4():
    """Kutta's 3/8 rule under RK4's name: another method with the same file stem."""
    return dataclasses.replace(
        RK4,
        nodes=np.array([0.0, 1 / 3, 2 / 3, 1.0]),
        matrix=np.array([[0, 0, 0, 0], [1 / 3, 0, 0, 0], [-1 / 3, 1, 0, 0], [1, -1, 1, 0]]),
        weights=np.array([1 / 8, 3 / 8, 3 / 8, 1 / 8]),
    )


def test_every_kind_of_kernel_is_remembered_with_its_tableau(monkeypatch):
    # nothing compiled: each load that misses the memo gives a new object
    monkeypatch.setattr(codegen.loader, "_LOADED", {})
    monkeypatch.setattr(codegen.loader, "_load_source", lambda stem, make, entry: object())
    field = VectorField(matrix=np.array([[0.0, 1.0], [-1.0, -0.1]]))
    kutta = _kutta_named_rk4()
    getters = [
        codegen.fixed_step_kernel,
        codegen.adaptive_kernel,
        codegen.step_kernel,
        codegen.dense_kernel,
        codegen.adaptive_batch_kernel,
        codegen.batch_kernel,
        codegen.variational_kernel,
        codegen.shooting_kernel,
        codegen.moments_kernel,
    ]
    for getter in getters:
        first = getter(RK4, field)
        assert getter(RK4, field) is first
        assert getter(kutta, field) is not first
    assert codegen.derivative_kernel(field) is codegen.derivative_kernel(field)
    assert len({stem for stem, _, _ in codegen.loader._LOADED}) == len(getters) + 1
    with pytest.raises(ValueError, match="no fma variant"):
        codegen.load_kernel("step", field, RK4, fma=True)


def test_two_tableaus_of_one_name_give_their_own_steps():
    field = VectorField(matrix=np.array([[0.0, 1.0], [-1.0, -0.1]]))
    arguments = (field.matrix, field.vectors(), field.parameters(), np.array([1.0, 0.0]), 0.1)
    rk4, _ = codegen.step_kernel(RK4, field)(*arguments)
    kutta, _ = codegen.step_kernel(_kutta_named_rk4(), field)(*arguments)
    assert not np.array_equal(rk4, kutta)
    np.testing.assert_allclose(rk4, kutta, rtol=1e-4)  # both of order 4


def test_bad_shapes_and_indices_are_errors(seed_qs):
    from aeroharvest import ParameterError

    field, y0 = _problem(seed_qs, 1.0)
    with pytest.raises(ParameterError, match="y0 has shape"):
        integrate(field, y0[:4], t_end=1.0, dt=0.01)
    with pytest.raises(ParameterError, match="VectorField"):
        integrate(field.matrix, y0, t_end=1.0, dt=0.01)
    with pytest.raises(ParameterError, match="state index"):
        VectorField(matrix=field.matrix, terms=(dataclasses.replace(field.terms[0], index=7),))


@pytest.mark.parametrize("method", ["rk4", "rkf45", "tsit5", "dop853", "scipy-dop853"])
def test_a_start_outside_the_bound_stops_at_once_for_every_method(method):
    field = VectorField(matrix=np.array([[0.0, 1.0], [-1.0, 0.0]]))
    options = {"dt": 0.01} if method == "rk4" else {}
    run = integrate(field, np.array([1.0, 0.0]), t_end=1.0, method=method, bound=0.5, **options)
    assert run.status == 2 and run.t[-1] == 0.0


def test_a_run_that_reaches_max_steps_keeps_its_steps_and_says_so(seed_qs):
    from aeroharvest import status

    full = simulate(seed_qs, speed=2.1, t_end=100.0, method="rkf45")
    limited = simulate(seed_qs, speed=2.1, t_end=100.0, method="rkf45", max_steps=50)
    assert full.status == "completed" and len(full.t) > 51
    assert limited.status == "max-steps" and not limited.success
    assert "max_steps" in limited.message and status.exit_code(limited.status) == 4
    # the same 50 steps as the run without the limit, cut short there
    np.testing.assert_array_equal(limited.t, full.t[:51])
    np.testing.assert_array_equal(limited.y, full.y[:51])


def test_a_finite_time_blow_up_ends_step_too_small_at_the_blow_up_time():
    # x' = x^2, x(0) = 1: x = 1/(1 - t), infinite at t = 1. The adaptive step shrinks with the
    # distance to t = 1 and falls below its minimum, 1e-12 max(1, t_end), before x overflows.
    from aeroharvest.integrators import Power, Term
    from aeroharvest.integrators.kernels import STEP_TOO_SMALL

    field = VectorField(matrix=[[0.0]], terms=(Term(index=0, vector=[1.0], shape=Power(2)),))
    run = integrate(field, np.array([1.0]), t_end=2.0, method="rkf45", rtol=1e-10, atol=1e-12)
    assert run.status == STEP_TOO_SMALL and "below its minimum" in run.message
    assert 0.0 < 1.0 - run.t[-1] < 1e-6
    # and on the way it is the closed form, to an error that grows as the solution does (the
    # flow's derivative d x(t) / d x(0) is x(t)^2)
    left = 1.0 - run.t[run.t < 1.0 - 1e-5]
    error = np.abs(run.y[: len(left), 0] * left - 1.0)
    assert np.all(error <= 1e-8 / left)


def test_scipy_reports_a_blow_up_as_step_too_small_and_refuses_a_stiff_case(seed_qs):
    from aeroharvest import ParameterError
    from aeroharvest.integrators import Power, Term
    from aeroharvest.integrators.kernels import STEP_TOO_SMALL

    field = VectorField(matrix=[[0.0]], terms=(Term(index=0, vector=[1.0], shape=Power(2)),))
    run = integrate(field, np.array([1.0]), t_end=2.0, method="scipy-dop853", rtol=1e-10)
    assert run.status == STEP_TOO_SMALL and "SciPy" in run.message
    assert np.all(np.isfinite(run.y)) and abs(1.0 - run.t[-1]) < 1e-6  # at the blow-up time
    # a short circuit (lam = 1e-6) keeps an explicit step near 1e-13: refused, not run for hours
    stiff = dataclasses.replace(seed_qs, harvester=dataclasses.replace(seed_qs.harvester, lam=1e-6))
    with pytest.raises(ParameterError, match="stiff for an explicit method"):
        simulate(stiff, speed=1.0, t_end=10.0, method="scipy-dop853")


def test_step_too_small_and_max_steps_reach_simulate_and_lco(seed_qs):
    from aeroharvest import CycleSettings, IntegratorSettings, limit_cycle

    softening = dataclasses.replace(
        seed_qs, structure=dataclasses.replace(seed_qs.structure, delta=-1e6)
    )
    run = simulate(softening, speed=0.5, t_end=100.0, method="rkf45", displacement_bound=np.inf)
    assert run.status == "step-too-small" and run.t[-1] < 100.0
    assert np.all(np.isfinite(run.y)) and np.abs(run.y[-1, 0]) > 1e3  # blowing up, still finite
    short = CycleSettings(integrator=IntegratorSettings(method="rkf45", max_steps=100))
    cycle = limit_cycle(seed_qs, speed=2.1, settings=short)
    assert cycle.status == "not-settled"
    assert "integration stopped" in cycle.message and "max_steps" in cycle.message
