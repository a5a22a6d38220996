"""The ``fma`` option: contracted trajectory kernels, their accuracy, and the strict default."""

import re
import types

import llvmlite.binding as llvm
import numpy as np
import pytest
from click.testing import CliRunner

import aeroharvest as ah
from aeroharvest.cli import main
from aeroharvest.integrators import TABLEAUS, IntegratorSettings, codegen, integrate
from aeroharvest.integrators.batch import integrate_batch, integrate_batch_adaptive
from aeroharvest.model import AeroelasticSystem
from aeroharvest.validation import ParameterError

HAS_FMA = "fma" in llvm.get_host_cpu_features()
needs_fma = pytest.mark.skipif(not HAS_FMA, reason="the CPU has no FMA: nothing to contract")


@pytest.fixture(scope="module")
def paper():
    system = AeroelasticSystem(ah.load_case("seed-quasi-steady"))
    return system.vector_field(2.1), system.initial_state()


def test_fma_is_a_validated_option_that_only_shows_when_on():
    with pytest.raises(ParameterError, match="fma = 'yes'"):
        IntegratorSettings(fma="yes")
    with pytest.raises(ParameterError, match="does not apply to method = 'scipy-dop853'"):
        IntegratorSettings(method="scipy-dop853", fma=True)
    assert "fma" not in IntegratorSettings().to_dict()
    on = IntegratorSettings(fma=True)
    assert on.to_dict() == {"method": "rk4", "dt": 0.02, "fma": True}
    assert on.replace(method="dop853").fma  # it applies to every compiled method
    assert not on.replace(method="scipy-dop853", fma=False).fma
    with pytest.raises(ParameterError, match="fma = 1"):
        ah.ResponseSettings(fma=1)


@needs_fma
def test_rk4_with_fma_moves_only_the_last_bits_and_the_default_stays_strict(paper):
    field, y0 = paper
    strict = integrate(field, y0, t_end=200.0, dt=0.02, save_every=10_000)
    explicit = integrate(field, y0, t_end=200.0, dt=0.02, save_every=10_000, fma=False)
    fused = integrate(field, y0, t_end=200.0, dt=0.02, save_every=10_000, fma=True)
    assert np.array_equal(strict.y, explicit.y)
    assert not np.array_equal(strict.y[-1], fused.y[-1])  # contraction did happen
    assert np.max(np.abs(fused.y[-1] - strict.y[-1]) / np.abs(strict.y[-1])) < 1e-11


@pytest.mark.parametrize("method", ["tsit5", "dop853"])
def test_adaptive_methods_with_fma_meet_their_tolerance_against_scipy(paper, method):
    field, y0 = paper
    reference = integrate(field, y0, t_end=300.0, method="scipy-dop853", rtol=1e-13, atol=1e-15)
    size = np.max(np.abs(reference.y), axis=0)
    errors = {}
    for fma in (False, True):
        run = integrate(field, y0, t_end=300.0, method=method, rtol=1e-9, atol=1e-12, fma=fma)
        assert run.success
        errors[fma] = np.max(np.abs(run.y[-1] - reference.y[-1]) / size)
    assert errors[True] < 1e-6
    assert errors[True] < 2 * errors[False] + 1e-12  # no less accurate than the strict kernel


def test_batch_kernels_with_fma_agree_with_their_strict_runs(paper):
    field, y0 = paper
    fields, starts = [field] * 3, np.array([y0, 0.5 * y0, 2 * y0])
    runs = {
        fma: integrate_batch(fields, starts, dt=0.02, n_steps=10_000, window=100, fma=fma)
        for fma in (False, True)
    }
    scale = np.max(np.abs(runs[False].final_state), axis=1)[:, None]
    assert np.max(np.abs(runs[True].final_state - runs[False].final_state) / scale) < 1e-11
    if HAS_FMA:  # the option reached the kernel: its bits differ
        assert not np.array_equal(runs[True].final_state, runs[False].final_state)
    assert np.allclose(runs[True].mean_square, runs[False].mean_square, rtol=1e-10)
    adaptive = {
        fma: integrate_batch_adaptive(fields, starts, t_end=200.0, method="dop853", fma=fma)
        for fma in (False, True)
    }
    assert np.allclose(adaptive[True].final_state, adaptive[False].final_state, rtol=1e-8)
    if HAS_FMA:
        assert not np.array_equal(adaptive[True].final_state, adaptive[False].final_state)
    with pytest.raises(ParameterError, match="fma = 'on'"):
        integrate_batch(fields, starts, dt=0.02, n_steps=10, window=1, fma="on")


def test_response_batch_with_fma_gives_the_same_powers():
    case = ah.load_case("seed-quasi-steady")
    rows = {
        fma: ah.response_batch(
            [case, case], [1.8, 2.2], ah.ResponseSettings(t_end=200.0, window=50.0, fma=fma)
        )
        for fma in (False, True)
    }
    for strict, fused in zip(rows[False], rows[True], strict=True):
        for name in ("P_h", "P_alpha", "P_e"):
            assert fused[name] == pytest.approx(strict[name], rel=1e-10)
    if HAS_FMA:  # the setting reached the batch kernel
        assert any(
            fused["P_e"] != strict["P_e"] for strict, fused in zip(*rows.values(), strict=True)
        )


@needs_fma
def test_the_contracted_batch_kernel_is_compiled_to_packed_fma_instructions(paper):
    """The contracted batch kernel's assembly, compiled here (cached code cannot be inspected);
    the strict one has none (tests/test_batch_kernels.py)."""
    field, y0 = paper
    source = codegen.contracted(codegen.batch_source(TABLEAUS["rk4"], field, cache=False))
    module = types.ModuleType("batch_asm_fma")
    exec(compile(source, module.__name__, "exec"), module.__dict__)  # noqa: S102
    n = len(y0)
    *lanes, start = [
        np.ascontiguousarray(np.moveaxis(a[None], 0, -1))
        for a in (field.matrix, field.vectors(), field.parameters(), y0)
    ]
    bound = np.full(n, np.inf)
    carried = [start] + [np.zeros((n, 1)) for _ in range(3)]  # state, slope and window sums
    outputs = [np.zeros((n, 1)) for _ in range(3)]
    tallies = [np.zeros(1, dtype=np.int64), np.full(1, 4, dtype=np.int64)]
    peaks = [np.zeros(1, dtype=np.int64), np.full((2, 1), np.nan), np.full((2, 1), np.nan)]
    # one block on this thread (steps 1 to 4 of 4): the serial part of the kernel, where the
    # steps are
    module._block(
        *lanes, 0.02, 4, 1, bound, bound, -1, 1, 4, 0, 1, *carried, *outputs, *tallies, *peaks
    )
    assembly = "".join(module._block.inspect_asm().values())
    assert len(re.findall(r"vfn?m(add|sub)\d+pd", assembly)) > 50  # packed: on the lanes


def test_simulate_takes_fma_on_the_command_line_and_refuses_it_for_scipy():
    runner = CliRunner()
    done = runner.invoke(main, ["simulate", "seed-quasi-steady", "--speed", "2.1", "--fma"])
    assert done.exit_code == 0, done.output
    refused = runner.invoke(
        main,
        ["simulate", "seed-quasi-steady", "--speed", "2.1", "--fma", "--method", "scipy-dop853"],
    )
    assert refused.exit_code == 2
    assert "fma" in refused.output and "scipy-dop853" in refused.output
