"""The batch kernels' lane groups and the adaptive batch: every lane is the single-trajectory run,
bit for bit, across full and partial groups, with polynomial and freeplay terms and every status;
the lane loop is vectorised."""

import dataclasses
import platform
import re
import types

import numpy as np
import pytest

from aeroharvest import AeroelasticSystem, ParameterError, linear_flutter, presets
from aeroharvest.analysis.time.simulate import state_bounds
from aeroharvest.integrators import RK4, FieldStack, codegen, integrate
from aeroharvest.integrators.batch import integrate_batch, integrate_batch_adaptive
from aeroharvest.integrators.kernels import MAX_STEPS, OUT_OF_BOUNDS, SUCCESS


def _fields(case, speeds):
    system = AeroelasticSystem(case)
    return [system.vector_field(u) for u in speeds], system.initial_state()


def _cases():
    seed = presets.seed_quasi_steady()
    cubic = presets.lee_price_wong_pitch_cubic()
    freeplay = presets.lee_price_wong_freeplay()
    return {
        "seed": (seed, np.linspace(1.5, 2.5, 37)),
        "pitch-cubic": (cubic, np.linspace(0.8, 1.2, 19) * linear_flutter(cubic).speed),
        "freeplay": (freeplay, np.linspace(0.5, 0.9, 19) * linear_flutter(freeplay).speed),
    }


@pytest.mark.parametrize("name", ["seed", "pitch-cubic", "freeplay"])
def test_fixed_step_lanes_in_full_and_partial_groups_are_the_single_runs(name):
    # block 32: two full groups of 16 lanes, then partial groups (37 = 32 + 5; 19 = 16 + 3)
    case, speeds = _cases()[name]
    fields, y0 = _fields(case, speeds)
    dt, n_steps, window = 0.02, 1500, 400
    bound = state_bounds(case)
    batch = integrate_batch(
        fields, y0, dt=dt, n_steps=n_steps, window=window, bound=bound, block=32, signal=1
    )
    for lane, field in enumerate(fields):
        run = integrate(field, y0, t_end=n_steps * dt, dt=dt, bound=bound)
        assert batch.status[lane] == run.status and batch.steps[lane] == run.steps
        np.testing.assert_array_equal(batch.final_state[lane], run.y[-1])
        if run.success:
            tail = run.y[-window:]
            np.testing.assert_allclose(batch.mean_square[lane], np.mean(tail**2, 0), rtol=1e-12)
            np.testing.assert_array_equal(batch.max_abs[lane], np.max(np.abs(tail), 0))


@pytest.mark.parametrize("method", ["tsit5", "dop853"])
@pytest.mark.parametrize("name", ["seed", "pitch-cubic", "freeplay"])
def test_adaptive_batch_lanes_are_the_single_runs(name, method):
    case, speeds = _cases()[name]
    fields, y0 = _fields(case, speeds)
    options = dict(method=method, rtol=1e-9, atol=1e-11)
    t_end = 40.0
    batch = integrate_batch_adaptive(fields, y0, t_end=t_end, block=32, **options)
    assert batch.settings.method == method
    for lane, field in enumerate(fields):
        run = integrate(field, y0, t_end=t_end, **options)
        assert batch.status[lane] == run.status == SUCCESS
        assert batch.steps[lane] == run.steps
        assert batch.rejected_steps[lane] == run.rejected_steps
        assert batch.time[lane] == run.t[-1] == t_end
        np.testing.assert_array_equal(batch.final_state[lane], run.y[-1])


def test_adaptive_batch_statuses_are_those_of_the_single_runs():
    # A linear section far above flutter passes the bound, a short step limit stops another,
    # the others complete; one field shared by all, varied initial states.
    seed = presets.seed_quasi_steady()
    linear = dataclasses.replace(seed, structure=dataclasses.replace(seed.structure, delta=0.0))
    system = AeroelasticSystem(linear)
    fields = [system.vector_field(u) for u in (1.5, 3.5, 2.0, 3.5, 1.8)]
    stack = FieldStack.of(fields)
    y0 = system.initial_state()
    bound = np.array([50.0, 50.0, np.inf, np.inf, np.inf])
    for max_steps in (10_000, 150):
        options = dict(method="dop853", rtol=1e-8, atol=1e-10, max_steps=max_steps)
        batch = integrate_batch_adaptive(stack, y0, t_end=400.0, bound=bound, **options)
        for lane, field in enumerate(fields):
            run = integrate(field, y0, t_end=400.0, bound=bound, **options)
            assert batch.status[lane] == run.status
            assert batch.steps[lane] == run.steps and batch.time[lane] == run.t[-1]
            np.testing.assert_array_equal(batch.final_state[lane], run.y[-1])
        expected = [SUCCESS, OUT_OF_BOUNDS, SUCCESS, OUT_OF_BOUNDS, SUCCESS]
        if max_steps == 150:
            expected = [MAX_STEPS if s == SUCCESS else s for s in expected]
        assert list(batch.status) == expected
        assert "grows without limit" in batch.messages()[1]


def test_adaptive_batch_refuses_methods_without_a_controller():
    field, y0 = _fields(presets.seed_quasi_steady(), [2.0])
    with pytest.raises(ParameterError, match="tsit5"):
        integrate_batch_adaptive(field, y0, t_end=1.0, method="rkf45")
    with pytest.raises(ParameterError, match="does not apply"):
        integrate_batch_adaptive(field, y0, t_end=1.0, method="dop853", dt=0.1)


@pytest.mark.skipif(platform.machine() not in ("x86_64", "AMD64"), reason="x86 assembly")
def test_the_lane_loop_is_vectorised():
    # Compiled here from the generated source (not the disk cache): packed double multiplies
    # (mulpd on xmm, ymm or zmm registers) in the group's code.
    fields, y0 = _fields(presets.seed_quasi_steady(), [2.0, 2.1])
    module = types.ModuleType("aeroharvest_test_batch_asm")
    source = codegen.batch_source(RK4, fields[0], cache=False)
    exec(compile(source, "<batch>", "exec"), module.__dict__)  # noqa: S102
    stack = FieldStack.of(fields)
    lanes = [
        np.ascontiguousarray(np.moveaxis(a, 0, -1))
        for a in (stack.matrices, stack.vectors, stack.parameters)
    ]
    y0s = np.ascontiguousarray(np.stack([y0, y0], axis=1))
    # steps 1 to 10 of 10: the state carried (starting at y0), then the outputs
    carried = [y0s.copy()] + [np.zeros_like(y0s) for _ in range(3)]
    outputs = [np.empty_like(y0s) for _ in range(3)]
    outputs += [np.zeros(2, dtype=np.int64), np.full(2, 10), np.zeros(2, dtype=np.int64)]
    outputs += [np.full((2, 2), np.nan), np.full((2, 2), np.nan)]
    module.advance(*lanes, 0.02, 10, 5, np.full(5, np.inf), 64, -1, 1, 10, *carried, *outputs)
    group = module._group
    assembly = group.inspect_asm(group.signatures[0])
    assert len(re.findall(r"vmulpd|mulpd", assembly)) >= 50
    assert "vfmadd" not in assembly  # strict order: no fused multiply-add (see test_fma.py)


@pytest.mark.parametrize("fma", [False, True])
@pytest.mark.parametrize("name", ["seed", "pitch-cubic", "freeplay"])
def test_a_run_made_in_many_calls_is_the_run_of_one_call(name, fma, monkeypatch):
    # A long batch is made in calls of a fraction of a second each, so that a signal is handled
    # between two calls (issue 18): the state, slope and window sums carried from one call to the
    # next give the bits of one call of all steps, lanes stopped on the way and peaks included.
    # Calls of 1 to 13 steps: the window (400 steps) and the stops fall inside calls and on edges.
    import aeroharvest.integrators.batch as batch_module

    case, speeds = _cases()[name]
    fields, y0 = _fields(case, speeds)
    options = dict(dt=0.02, n_steps=1500, window=400, block=32, signal=1, fma=fma)
    # a bound on h that about half the lanes pass on the way
    bound = np.full(len(y0), np.inf)
    bound[0] = np.median(integrate_batch(fields, y0, **options).max_abs[:, 0])
    options["bound"] = bound
    monkeypatch.setattr(batch_module, "CALL_WORK", 10**12)  # one call
    whole = integrate_batch(fields, y0, **options)
    assert (whole.status == OUT_OF_BOUNDS).any() and (whole.status == SUCCESS).any()
    sizes = iter(np.random.default_rng(18).integers(1, 14, size=1500).tolist())
    calls = []
    monkeypatch.setattr(batch_module, "first_call_steps", lambda m, n: 7)
    monkeypatch.setattr(batch_module, "next_call_steps", lambda steps, seconds: next(sizes))
    real = batch_module.python_handlers_deferred

    def counted():
        calls.append(1)
        return real()

    monkeypatch.setattr(batch_module, "python_handlers_deferred", counted)
    pieces = integrate_batch(fields, y0, **options)
    assert len(calls) > 200
    for field in dataclasses.fields(whole):
        np.testing.assert_array_equal(
            getattr(pieces, field.name), getattr(whole, field.name), err_msg=field.name
        )
