"""Limit cycles: return map, energy balance, convergence, statuses, an independent check."""

import dataclasses

import numpy as np
import pytest

from aeroharvest.analysis.cycles.limit_cycle import CycleSettings, limit_cycle
from aeroharvest.analysis.linear.dispatch import linear_flutter
from aeroharvest.integrators import IntegratorSettings

from .conftest import without_harvester
from .independent.cases import limit_cycle_case
from .independent.results import stored_preset_flutter
from .reference import REFERENCE

# Limit cycles of the independent implementation committed in tests/independent/ (model.py: its
# own Eq. (1)-(3), SciPy's DOP853 and shooting with scipy.optimize): period, amplitudes and the mean
# powers. The values are in reference_values.toml (the docs' Validation table is generated from
# it); tests/test_independent.py recomputes each one with the committed code in every run. Its
# lag states are other coordinates than aeroharvest's: they are not compared.
INDEPENDENT = REFERENCE["independent-limit-cycle"]


@pytest.mark.parametrize(
    "expected",
    INDEPENDENT["cases"],
    ids=lambda c: f"{c['preset']}-{'3dof' if c['harvester'] else '2dof'}-U{c['speed']}",
)
def test_limit_cycle_against_an_independent_implementation(expected):
    result = limit_cycle(limit_cycle_case(expected), speed=expected["speed"])
    assert result.status == "limit-cycle"
    rel = INDEPENDENT["rel"]
    assert result.period == pytest.approx(expected["period"], rel=rel["period"])
    assert set(expected["amplitude"]) <= set(result.amplitude)
    for label, value in expected["amplitude"].items():
        assert result.amplitude[label] == pytest.approx(value, rel=rel["amplitude"])
    assert set(result.power) == set(expected["power"])
    for name, value in expected["power"].items():
        assert result.power[name] == pytest.approx(value, rel=rel["power"])


def test_cycle_returns_to_itself_and_balances_energy(seed_qs):
    result = limit_cycle(seed_qs, speed=2.1)
    assert result.return_residual < 1e-9
    # aerodynamic work per cycle = dissipated (structural damping + load resistance)
    assert abs(result.energy_residual) < 1e-7
    assert all(value > 0 for value in result.power.values())
    # the cycle is stable: one multiplier 1 (along the orbit), the rest inside the unit circle
    moduli = np.sort(np.abs(result.floquet_multipliers))[::-1]
    assert moduli[0] == pytest.approx(1.0, abs=1e-4)
    assert np.all(moduli[1:] < 1.0)
    # a Poincare section independent of shooting: integrate the stored cycle for 3 more periods
    from aeroharvest import simulate

    y0 = result.cycle_y[0]
    later = simulate(
        seed_qs,
        speed=2.1,
        t_end=3 * result.period,
        method="scipy-dop853",
        rtol=1e-12,
        atol=1e-14,
        initial_state=y0,
    )
    scale = np.array([result.amplitude[label] for label in result.labels])
    assert np.max(np.abs(later.y[-1] - y0) / scale) < 1e-7


@pytest.mark.parametrize("tableau,steps", [("rk4", (64, 128, 256)), ("tsit5", (32, 64, 128))])
def test_amplitudes_and_powers_converge_in_the_shooting_steps_to_the_independent_cycle(
    seed_qs, tableau, steps
):
    # the orbit is closed and measured on the shooting's fixed steps: the error falls at least
    # 16-fold per halving of the step (RK4 is of order 4; so is the cubic Hermite interpolant
    # the extremes and the quadrature of the means are taken on, which bounds Tsit5's)
    (expected,) = [
        c
        for c in INDEPENDENT["cases"]
        if c["preset"] == "seed-quasi-steady" and c["harvester"] and c["speed"] == 2.1
    ]
    errors = []
    for count in steps:
        settings = CycleSettings(tableau=tableau, steps_per_cycle=count)
        result = limit_cycle(seed_qs, speed=2.1, settings=settings)
        assert result.status == "limit-cycle"
        errors.append(
            max(
                abs(result.period / expected["period"] - 1),
                abs(result.amplitude["h"] / expected["amplitude"]["h"] - 1),
                abs(result.power["P_e"] / expected["power"]["P_e"] - 1),
                abs(result.power["P_alpha"] / expected["power"]["P_alpha"] - 1),
            )
        )
    assert errors[0] / errors[1] > 0.7 * 16 and errors[1] / errors[2] > 0.7 * 16
    assert errors[2] < 1e-7


@pytest.mark.parametrize("method", ["rk4", "tsit5", "dop853", "scipy-dop853"])
def test_the_settling_method_does_not_change_the_closed_cycle(seed_qs, method):
    # the settling run only brings the motion near the cycle; shooting closes the same orbit
    reference = limit_cycle(seed_qs, speed=2.1)  # settled with RKF45
    integrator = IntegratorSettings(method=method) if method != "rk4" else IntegratorSettings()
    result = limit_cycle(seed_qs, speed=2.1, settings=CycleSettings(integrator=integrator))
    assert result.status == "limit-cycle"
    assert result.period == pytest.approx(reference.period, rel=1e-11)
    for label, value in reference.amplitude.items():
        assert result.amplitude[label] == pytest.approx(value, rel=1e-9)
    for name, value in reference.power.items():
        assert result.power[name] == pytest.approx(value, rel=1e-9)
    # the same multipliers, the trivial one (nearest +1) first
    assert result.floquet_multipliers[0] == pytest.approx(1.0, abs=1e-9)
    np.testing.assert_allclose(
        np.sort(np.abs(result.floquet_multipliers)),
        np.sort(np.abs(reference.floquet_multipliers)),
        rtol=1e-7,
        atol=1e-9,
    )


def test_linear_section_decays_below_and_grows_above_flutter(seed_qs):
    linear = dataclasses.replace(
        seed_qs, structure=dataclasses.replace(seed_qs.structure, delta=0.0)
    )
    hopf = linear_flutter(linear).speed
    below = limit_cycle(linear, speed=0.95 * hopf)
    above = limit_cycle(linear, speed=1.05 * hopf)
    assert below.status == "decaying" and below.growth_rate < 0
    assert above.status == "unbounded" and above.growth_rate > 0
    assert "no limit cycle" in below.message and "without bound" in above.message


def test_nonlinear_section_below_flutter_decays_with_the_linear_rate(seed_qs):
    hopf = linear_flutter(seed_qs).speed
    result = limit_cycle(seed_qs, speed=0.9 * hopf, settings=CycleSettings(decay_floor=1e-5))
    assert result.status == "decaying"
    assert result.measured_rate == pytest.approx(result.growth_rate, rel=1e-2)


def test_softening_above_flutter_is_unbounded(seed_qs):
    softening = dataclasses.replace(
        seed_qs, structure=dataclasses.replace(seed_qs.structure, delta=-10.0)
    )
    result = limit_cycle(softening, speed=2.1, settings=CycleSettings(displacement_bound=10.0))
    assert result.status == "unbounded"


def test_not_settled_says_why(seed_qs):
    hopf = linear_flutter(seed_qs).speed
    result = limit_cycle(
        seed_qs,
        speed=hopf * 1.0005,
        settings=CycleSettings(chunk=100.0, max_time=200.0, shooting=False),
    )
    assert result.status == "not-settled"
    assert "max_time" in result.message


def test_zero_coupling_gives_the_cycle_without_harvester(seed_qs):
    from aeroharvest import Harvester

    uncoupled = dataclasses.replace(
        seed_qs, harvester=Harvester(kappa=0.0, lam=0.48e9, eta=3.66e-9)
    )
    with_circuit = limit_cycle(uncoupled, speed=2.1)
    bare = limit_cycle(without_harvester(seed_qs), speed=2.1)
    assert with_circuit.power["P_e"] == 0.0
    assert with_circuit.period == pytest.approx(bare.period, rel=1e-9)
    for name in ("P_h", "P_alpha"):
        assert with_circuit.power[name] == pytest.approx(bare.power[name], rel=1e-8)


from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@settings(max_examples=12, deadline=None, derandomize=True)
@given(
    fraction=st.floats(0.02, 0.9),
    delta=st.floats(1.0, 40.0),
    kappa=st.floats(0.0, 1e-5),
    preset=st.sampled_from(["seed-quasi-steady", "seed-unsteady"]),
)
def test_mean_powers_are_never_negative_and_balance_the_aerodynamic_work(
    fraction, delta, kappa, preset
):
    # Speeds between the Hopf and the static divergence speed: past divergence, pitch (which has
    # no hardening) runs away and there is no cycle.
    from aeroharvest import Harvester, load_case

    base = load_case(preset)
    case = dataclasses.replace(
        base,
        structure=dataclasses.replace(base.structure, delta=delta),
        harvester=Harvester(kappa=kappa, lam=0.48e9, eta=3.66e-9),
    )
    linear = linear_flutter(case)
    speed = linear.speed + fraction * (linear.divergence_speed - linear.speed)
    result = limit_cycle(case, speed=speed)
    assert result.status == "limit-cycle"
    assert all(value >= 0 for value in result.power.values())
    assert abs(result.energy_residual) < 1e-6


def test_energy_residual_is_scaled_by_the_power_flow_not_its_net(request):
    # No damping, no harvester: nothing is dissipated and the net aerodynamic power of a cycle
    # is ~0, yet the residual must stay small, not 1.
    from aeroharvest import presets

    base = presets.lee_price_wong_1999()
    case = dataclasses.replace(base, structure=dataclasses.replace(base.structure, delta=10.0))
    result = limit_cycle(case, speed=1.02 * linear_flutter(case).speed)
    assert result.status == "limit-cycle"
    assert result.power == {"P_h": 0.0, "P_alpha": 0.0}
    assert abs(result.energy_residual) < 1e-6


def test_results_convert_and_cannot_be_changed(seed_qs):
    result = limit_cycle(seed_qs, speed=2.1)
    with pytest.raises(TypeError):
        result.power["P_e"] = 0.0
    with pytest.raises(ValueError):
        result.cycle_y[0, 0] = 1.0
    frame = result.to_pandas()
    assert list(frame.columns) == list(seed_qs.state_labels)
    assert frame.index[-1] == pytest.approx(result.period)
    flutter_row = linear_flutter(seed_qs).to_pandas()
    # the independent implementation's flutter speed of this preset (reference_values.toml)
    expected = stored_preset_flutter("seed-quasi-steady")["speed"]
    assert flutter_row["flutter_speed"] == pytest.approx(expected, rel=1e-13)
