"""Hopf points, branches of cycles, folds and hysteresis: closed forms first (a Rayleigh oscillator,
the Bautin normal form), then the defining properties and independent checks on the sections."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

import aeroharvest as ah
from aeroharvest.analysis.bifurcation.branch import ContinuationSettings
from aeroharvest.analysis.bifurcation.continuation import continue_family
from aeroharvest.analysis.bifurcation.families import FieldFamily
from aeroharvest.analysis.bifurcation.hopf import critical_eigenvectors, first_lyapunov_coefficient
from aeroharvest.casefile import with_overrides
from aeroharvest.cli import main
from aeroharvest.integrators import Power, Term, VectorField
from aeroharvest.integrators.shapes import Monomial

from .independent.results import stored_preset_flutter

# --- closed forms ------------------------------------------------------------------------------


@pytest.mark.parametrize("b", [0.3, 2.0])
def test_rayleigh_oscillator_has_its_closed_form_lyapunov_coefficient(b):
    """x' = y, y' = -x + mu y - b y^3: averaging gives A_x^2 = 4 mu / (3 b); with sigma = 1/2,
    omega = 1 and K = -4 sigma / (omega l1) that is l1 = -3 b / 2 (q scaled to q_x = 1)."""
    field = VectorField(
        matrix=[[0.0, 1.0], [-1.0, 0.0]], terms=(Term(index=1, vector=[0.0, -b], shape=Power(3)),)
    )
    q, p = critical_eigenvectors(field.matrix, 1.0, normalise=0)
    assert np.allclose(field.matrix @ q, 1j * q) and abs(np.vdot(p, q) - 1) < 1e-14
    l1, _ = first_lyapunov_coefficient(field, 1.0, q, p)
    assert l1 == pytest.approx(-1.5 * b, rel=1e-13)


L1, L2 = 1.0, -1.0  # subcritical Hopf, then a fold of cycles at mu = L1^2 / (4 L2) = -1/4


def _bautin_normal_form(mu):
    """z' = (mu + i) z + L1 z |z|^2 + L2 z |z|^4 in x = Re z, y = Im z (monomial terms)."""
    terms = []

    def add(exponents, vector):
        terms.append(Term(index=(0, 1), vector=vector, shape=Monomial(exponents)))

    for (ex, ey), c in (((3, 0), L1), ((1, 2), L1), ((5, 0), L2), ((3, 2), 2 * L2), ((1, 4), L2)):
        add((ex, ey), [c, 0.0])  # x (x^2 + y^2)^k
        add((ey, ex), [0.0, c])  # y (x^2 + y^2)^k
    return VectorField(matrix=[[mu, -1.0], [1.0, mu]], terms=tuple(terms))


def test_bautin_normal_form_branch_fold_and_multipliers_are_exact():
    """In polar form r' = mu r + L1 r^3 + L2 r^5, theta' = 1: the cycles lie on
    mu = -L1 r^2 - L2 r^4, every period is 2 pi, the non-trivial multiplier is
    exp(2 pi (2 L1 r^2 + 4 L2 r^4)), and the fold is at r^2 = -L1/(2 L2), mu = L1^2/(4 L2)."""
    zero = _bautin_normal_form(0.0)
    q, p = critical_eigenvectors(zero.matrix, 1.0, normalise=0)
    l1, _ = first_lyapunov_coefficient(zero, 1.0, q, p)
    assert l1 == pytest.approx(4 * L1, rel=1e-13)  # x = 2 Re(w) for q_x = 1: w = z / 2
    family = FieldFamily(fields=_bautin_normal_form, labels=("x", "y"))
    r = 0.1
    m = 4
    t = np.arange(m) * 2 * np.pi / m
    trace = continue_family(
        family,
        np.column_stack([r * np.cos(t), r * np.sin(t)]),
        2 * np.pi,
        -L1 * r**2 - L2 * r**4,
        stop=0.1,
        direction=-1.0,
        settings=ContinuationSettings(steps_per_segment=200, parameter_scale=0.25),
    )
    points, bifurcations, status = trace.points, trace.bifurcations, trace.status
    assert status == "reached"
    for point in points:
        radius = point.amplitude["x"]
        assert abs(point.value + L1 * radius**2 + L2 * radius**4) < 1e-8
        assert point.period == pytest.approx(2 * np.pi, abs=1e-8)
        assert abs(point.multipliers[0] - 1.0) < 1e-8
        radial = np.exp(2 * np.pi * (2 * L1 * radius**2 + 4 * L2 * radius**4))
        assert point.multipliers[1].real == pytest.approx(radial, rel=1e-6, abs=1e-9)
        assert point.stable == (radius**2 > -L1 / (2 * L2) + 1e-9) or point.label == "fold"
    (fold,) = bifurcations
    assert fold.type == "fold"
    assert fold.point.value == pytest.approx(L1**2 / (4 * L2), abs=1e-8)
    assert fold.point.amplitude["x"] ** 2 == pytest.approx(-L1 / (2 * L2), abs=1e-7)


def _rossler(c, a=0.2, b=0.2):
    """Rossler's x' = -y - z, y' = x + a y, z' = b + z (x - c), about its equilibrium."""
    x0 = (c - np.sqrt(c * c - 4 * a * b)) / 2
    matrix = [[0.0, -1.0, -1.0], [1.0, a, 0.0], [x0 / a, 0.0, x0 - c]]
    return VectorField(
        matrix=matrix, terms=(Term(index=(0, 2), vector=[0.0, 0.0, 1.0], shape=Monomial((1, 1))),)
    )


def test_period_doubling_of_the_rossler_cycle_is_located_where_a_multiplier_is_minus_one():
    from aeroharvest.analysis.time.peaks import peaks
    from aeroharvest.integrators import integrate
    from aeroharvest.integrators.driver import flow

    field = _rossler(2.5)
    settle = integrate(field, np.array([1.0, 0.0, 0.0]), t_end=400.0, method="rkf45")
    run = integrate(field, settle.y[-1], t_end=40.0, method="rkf45")
    found = peaks(run.t, run.y[:, 0], run.derivative[:, 0])
    period = float(np.diff(found.times)[-1])
    start = run.y[np.argmin(np.abs(run.t - found.times[-2]))]
    m = 6
    states = [start]
    for _ in range(m - 1):
        states.append(
            flow(field, states[-1], duration=period / m, n_steps=300, tangent=np.zeros((3, 0))).y
        )
    trace = continue_family(
        FieldFamily(fields=_rossler, labels=("x", "y", "z")),
        np.array(states),
        period,
        2.5,
        stop=3.0,
        settings=ContinuationSettings(segments=m, steps_per_segment=300),
    )
    bifurcations, status = trace.bifurcations, trace.status
    assert status == "reached"
    (doubling,) = bifurcations
    assert doubling.type == "period-doubling"
    assert np.min(np.abs(doubling.point.multipliers + 1.0)) < 1e-6
    c = doubling.point.value
    assert 2.8 < c < 2.9  # the first doubling of Rossler's cycle near c = 2.83 (a = b = 0.2)
    # beyond it the settled motion has two alternating peak heights: period two
    for value, alternating in ((c - 0.05, False), (c + 0.1, True)):
        f = _rossler(value)
        late = integrate(
            f,
            integrate(f, start, t_end=2000.0, method="rkf45").y[-1],
            t_end=60.0,
            method="rkf45",
            rtol=1e-11,
        )
        heights = peaks(late.t, late.y[:, 0], late.derivative[:, 0]).values
        assert (abs(heights[-1] - heights[-2]) > 1e-3) == alternating


def _cycle_and_oscillator(mu):
    """A cycle x^2 + y^2 = 1 (period 2 pi) beside an oscillator u' = mu u - sqrt(2) w - u s^2,
    w' = sqrt(2) u + mu w - w s^2: the cycle's multipliers are 1, exp(-4 pi) and
    exp(2 pi mu) exp(+-2 pi sqrt(2) i), a complex pair that leaves the unit circle at mu = 0
    (a torus: the cycle times the oscillator's circle)."""
    matrix = np.zeros((4, 4))
    matrix[:2, :2] = [[1.0, -1.0], [1.0, 1.0]]
    matrix[2:, 2:] = [[mu, -np.sqrt(2)], [np.sqrt(2), mu]]
    terms = []
    for pair in ((0, 1), (2, 3)):
        first, second = np.zeros(4), np.zeros(4)
        first[pair[0]] = second[pair[1]] = -1.0
        for exponents, vector in (
            ((3, 0), first),
            ((1, 2), first),
            ((2, 1), second),
            ((0, 3), second),
        ):
            terms.append(Term(index=pair, vector=vector, shape=Monomial(exponents)))
    return VectorField(matrix=matrix, terms=tuple(terms))


def test_torus_bifurcation_is_located_where_a_complex_pair_crosses_the_unit_circle():
    m = 4
    t = np.arange(m) * 2 * np.pi / m
    states = np.column_stack([np.cos(t), np.sin(t), np.zeros(m), np.zeros(m)])
    trace = continue_family(
        FieldFamily(fields=_cycle_and_oscillator, labels=("x", "y", "u", "w")),
        states,
        2 * np.pi,
        -0.3,
        stop=0.2,
        scale=np.ones(4),
        settings=ContinuationSettings(segments=m, steps_per_segment=200, parameter_scale=0.3),
    )
    points, bifurcations, status = trace.points, trace.bifurcations, trace.status
    assert status == "reached"
    (torus,) = bifurcations
    assert torus.type == "torus" and abs(torus.point.value) < 1e-8
    moduli = np.sort(np.abs(torus.point.multipliers))
    assert moduli[1:] == pytest.approx([1.0, 1.0, 1.0], abs=1e-7)
    for point in points:
        pair = np.exp(2 * np.pi * point.value)
        assert point.stable == (pair < 1.0) or point.label == "torus"


# --- the sections ----------------------------------------------------------------------------


def test_l1_predicts_the_amplitude_of_converged_cycles_near_the_hopf_point():
    # Cycles of the nonlinear (delta = 10) section just above the linear section's crossing as
    # the independent implementation finds it: A_h^2 = c0 + c1 d + c2 d^2, d = U - U_H. That the
    # cycles shrink to nothing there (c0 = 0) is what "delta does not move the Hopf point" means
    # for the dynamics; c1 is the amplitude law of the first Lyapunov coefficient.
    case = ah.load_case("seed-quasi-steady")
    hopf_speed = stored_preset_flutter("seed-quasi-steady")["speed"]
    point = ah.hopf(case)
    assert point.criticality == "supercritical"
    assert point.value == pytest.approx(hopf_speed, rel=1e-13)
    offsets = np.array([5e-4, 1e-3, 2e-3])
    squares = [ah.limit_cycle(case, speed=hopf_speed + d).amplitude["h"] ** 2 for d in offsets]
    c0, c1, _ = np.linalg.solve(np.vander(offsets, 3, increasing=True), squares)
    assert abs(c0 / c1) < 1e-7  # the amplitude vanishes within 1e-7 of U_H
    assert c1 == pytest.approx(point.amplitude_coefficient, rel=1e-5)


SUBCRITICAL = ["stiffness.pitch.cubic=-3", "stiffness.pitch.quintic=50"]


@pytest.fixture(scope="module")
def subcritical_branch():
    case = with_overrides(ah.load_case("lee-price-wong-1999"), SUBCRITICAL)
    point = ah.hopf(case)
    return point, ah.continue_cycles(case, stop=1.05 * point.value)


def test_subcritical_branch_follows_l1_and_folds_back(subcritical_branch):
    point, branch = subcritical_branch
    assert point.criticality == "subcritical" and point.amplitude_coefficient < 0
    near = [p for p in branch.points[:4]]
    offsets = np.array([p.value - point.value for p in near])
    squares = np.array([p.amplitude["h"] ** 2 for p in near])
    slope, _ = np.linalg.lstsq(np.column_stack([offsets, offsets**2]), squares, rcond=None)[0]
    assert slope == pytest.approx(point.amplitude_coefficient, rel=2e-3)
    assert all(not p.stable for p in near)  # born unstable below the Hopf point
    folds = [b for b in branch.bifurcations if b.type == "fold"]
    assert len(folds) == 1 and folds[0].point.value < point.value
    after = [p for p in branch.points if p.amplitude["h"] > folds[0].point.amplitude["h"] * 1.01]
    assert after and all(p.stable for p in after)  # the large cycles beyond the fold are stable
    assert branch.status == "reached"
    for p in branch.points:
        assert abs(p.multipliers[0] - 1) < 1e-8


@pytest.mark.slow
def test_fold_matches_the_brute_force_hysteresis(subcritical_branch):
    point, branch = subcritical_branch
    fold = branch.bifurcations[0].point.value
    speeds = np.concatenate([fold + np.array([-0.06, -0.02, 0.02, 0.06]), [point.value + 0.3]])
    case = with_overrides(ah.load_case("lee-price-wong-1999"), SUBCRITICAL)
    result = ah.march(
        case,
        speeds,
        ah.MarchSettings(settle_time=600.0, window=60.0, integrator=ah.IntegratorSettings(dt=0.01)),
    )
    # up: at rest until past the Hopf point, then the large cycle; down: on it until the fold
    assert np.all(result.up[:4] < 1e-3) and result.up[4] > 0.3
    assert np.all(result.down[2:] > 0.3) and np.all(result.down[:2] < 1e-3)


def test_branch_cycles_agree_with_lco_and_the_searched_speed_is_on_a_stable_branch():
    case = ah.load_case("seed-quasi-steady")
    searched = ah.nonlinear_flutter_search(case).speed
    branch = ah.continue_cycles(case, stop=2.25, at=[searched, 2.2])
    users = {round(p.value, 9): p for p in branch.points if p.label == "user"}
    assert users[round(searched, 9)].stable  # the paper's speed lies on the stable branch
    reference = ah.limit_cycle(case, speed=2.2)
    got = users[2.2]
    assert got.period == pytest.approx(reference.period, rel=1e-6)
    for label in ("h", "alpha", "v"):
        assert got.amplitude[label] == pytest.approx(reference.amplitude[label], rel=1e-6)
    for name in ("P_h", "P_alpha", "P_e"):
        assert got.power[name] == pytest.approx(reference.power[name], rel=1e-6)
    assert branch.status == "reached" and not branch.bifurcations
    for p in branch.points:
        assert abs(p.multipliers[0] - 1) < 1e-8 and p.stable


@pytest.mark.parametrize(
    "name, overrides",
    [("seed-quasi-steady", []), ("seed-unsteady", []), ("seed-unsteady", ["aero.model=peters"])],
)
def test_the_branch_powers_load_rows_from_their_speed_expansion_equal_the_loads(name, overrides):
    from aeroharvest.analysis.bifurcation.families import CaseFamily, ParameterAxis

    case = with_overrides(ah.load_case(name), overrides)
    family = CaseFamily(ParameterAxis(case), 1e3)
    for speed in (0.37, 2.1, 9.3):
        expanded = family.load_rows(speed)
        direct = family.moments.load_rows(case, speed)
        for got, want in zip(expanded, direct, strict=True):
            assert np.max(np.abs(got - want)) <= 1e-14 * np.max(np.abs(want))


@pytest.mark.parametrize("reference_shift", [None, 0.0, 1e-3])
def test_the_compiled_shooting_jacobian_equals_finite_differences_of_its_residual(
    reference_shift,
):
    from aeroharvest.analysis.bifurcation.families import CaseFamily, ParameterAxis
    from aeroharvest.analysis.cycles.shooting import ShootingProblem

    case = ah.load_case("seed-quasi-steady")
    point = ah.continue_cycles(case, stop=2.1, max_points=20).points[-1]
    family = CaseFamily(ParameterAxis(case), 1e3)
    scale = np.max(np.abs(point.states), axis=0)
    problem = ShootingProblem(
        family, ah.ContinuationSettings(), scale / scale[0], point.period, point.value
    )
    x = problem.pack(point.states, point.period, point.value)
    # the phase row against the point itself, another point, or (None) f(x_0)[h] = 0
    reference = None if reference_shift is None else x + reference_shift
    residual, jac, _ = problem.evaluate(x, reference)
    assert np.max(np.abs(residual[:-1])) < 1e-8  # a converged cycle of the branch
    for k in range(len(x)):
        step = 1e-6 * max(1.0, abs(x[k]))
        plus, minus = x.copy(), x.copy()
        plus[k] += step
        minus[k] -= step
        column = (problem.evaluate(plus, reference)[0] - problem.evaluate(minus, reference)[0]) / (
            2 * step
        )
        assert np.max(np.abs(column - jac[:, k])) <= 1e-6 * max(np.max(np.abs(jac[:, k])), 1.0)


def test_freeplay_branch_continues_from_an_lco_cycle():
    case = ah.load_case("lee-price-wong-freeplay")
    flutter = ah.flutter(case).speed
    point = ah.hopf(case)
    assert point.criticality == "not-smooth" and point.first_lyapunov_coefficient is None
    with pytest.raises(ah.ParameterError, match="not-smooth"):
        ah.continue_cycles(case, stop=0.9 * flutter)
    start = ah.limit_cycle(case, speed=0.7 * flutter)
    branch = ah.continue_cycles(case, start, stop=0.8 * flutter, at=[0.75 * flutter])
    assert branch.status == "reached"
    (user,) = [p for p in branch.points if p.label == "user"]
    reference = ah.limit_cycle(case, speed=0.75 * flutter)
    assert user.period == pytest.approx(reference.period, rel=1e-6)
    assert user.amplitude["alpha"] == pytest.approx(reference.amplitude["alpha"], rel=1e-6)


def test_bautin_point_of_a_pitch_cubic_is_where_the_cubic_vanishes():
    """Only cubic terms enter l1 (no quadratic ones): l1 is linear in b3 and vanishes with it,
    whatever the quintic; the Bautin point is at b3 = 0."""
    case = with_overrides(ah.load_case("lee-price-wong-1999"), ["stiffness.pitch.quintic=10"])
    boundary = ah.hopf_boundary(case, "stiffness.pitch.cubic", [-1.0, -0.5, 0.5, 1.0])
    l1 = np.array([p.hopf.first_lyapunov_coefficient for p in boundary.points])
    b3 = np.array([p.value for p in boundary.points])
    np.testing.assert_allclose(l1 / b3, l1[0] / b3[0], rtol=1e-8)
    (bautin,) = boundary.bautin
    assert abs(bautin.value) < 1e-9
    # the cubic has no linear part: every Hopf point is the linear section's flutter speed, as
    # the independent implementation finds it from its own A(U) (reference_values.toml)
    expected = stored_preset_flutter("lee-price-wong-1999", harvester=False)["speed"]
    for p in boundary.points:
        assert p.hopf.value == pytest.approx(expected, rel=1e-12)


# --- the command line ------------------------------------------------------------------------


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def test_cli_hopf_branch_boundary_and_march_give_their_json_keys(tmp_path):
    result = run("hopf", "seed-quasi-steady", "--json")
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    for key in (
        "value",
        "speed",
        "frequency",
        "first_lyapunov_coefficient",
        "criticality",
        "crossing_rate",
        "amplitude_coefficient",
    ):
        assert data[key] is not None, key
    out = tmp_path / "branch.nc"
    result = run("branch", "seed-quasi-steady", "--to", 2.1, "--at", "2.05", "--out", out, "--json")
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    point = data["points"][0]
    for key in ("speed", "period", "amplitude", "power", "stable", "max_multiplier"):
        assert key in point
    assert set(point["amplitude"]) >= {"h", "alpha", "v"}
    assert set(point["power"]) == {"P_h", "P_alpha", "P_e"}
    assert data["bifurcations"] == []
    image = tmp_path / "branch.png"
    assert run("plot", out, "--out", image).exit_code == 0 and image.stat().st_size > 0
    result = run(
        "march",
        "seed-quasi-steady",
        "--speeds",
        "2.05:2.1:2",
        "--settle",
        400,
        "--window",
        50,
        "--json",
    )
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data["speeds"] == [2.05, 2.1]
    assert len(data["up"]["amplitude_h"]) == 2 and len(data["down"]["amplitude_h"]) == 2
    result = run(
        "boundary",
        "seed-quasi-steady",
        "--param",
        "harvester.kappa=2e-6:8e-6",
        "--points",
        3,
        "--json",
    )
    assert result.exit_code == 0, result.output
    assert [p["criticality"] for p in json.loads(result.stdout)["points"]] == ["supercritical"] * 3


@pytest.mark.parametrize(
    "args,words",
    [
        (["hopf", "seed-quasi-steady", "--param", "harvester.kappa"], ["--speed"]),
        (["hopf", "seed-quasi-steady", "--param", "harvester.kapa", "--speed", "2"], ["numeric"]),
        (
            [
                "hopf",
                "seed-quasi-steady",
                "--param",
                "harvester.kappa",
                "--speed",
                "2",
                "--range",
                "3:1",
            ],
            ["LOW < HIGH"],
        ),
        (["branch", "lee-price-wong-freeplay", "--to", "30"], ["not-smooth", "lco"]),
        (["branch", "seed-quasi-steady", "--to", "2.2", "--at", "x"], ["comma-separated"]),
        (["march", "seed-quasi-steady", "--speeds", "2.1:2.0:3"], ["increasing"]),
        (["boundary", "seed-quasi-steady", "--param", "harvester.kappa"], ["KEY=LOW:HIGH"]),
        (["hopf", "seed-quasi-steady", "--set", "aero.model=theodorsen"], ["frequency-domain"]),
    ],
)
def test_cli_mistakes_are_one_line_errors(args, words):
    result = run(*args)
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output and len(result.output.strip().splitlines()) == 1
    for word in words:
        assert word in result.output


@pytest.mark.parametrize(
    ("args", "flag"),
    [
        (("--to", -3), "--to"),
        (("--to", 2.1, "--at", "2.05,-1"), "--at"),
        (("--to", 2.1, "--max-points", 1), "--max-points"),
    ],
)
def test_branch_refuses_a_speed_that_is_not_positive_naming_the_flag(args, flag):
    result = run("branch", "seed-quasi-steady", *args)
    assert result.exit_code == 2
    assert result.output.startswith(f"error: {flag} = ") and len(result.output.splitlines()) == 1


def test_lco_closes_its_orbit_with_the_branch_s_shooting_engine():
    # one engine: with the branch's discretisation (4 segments of 60 Tsit5 steps), lco closes
    # the same discrete orbit as the branch's user point, with the same exact multipliers. The
    # two start the period at other phases (lco at the peak of h), so the step grids differ and
    # the measures (extremes and means on each step's cubic Hermite interpolant) agree to their
    # discretisation error at 240 steps, about 1.5e-9 (the convergence test of test_limit_cycle)
    case = ah.load_case("seed-quasi-steady")
    branch = ah.continue_cycles(case, stop=2.1, at=[2.05])
    (point,) = [p for p in branch.points if p.label == "user"]
    settings = ah.CycleSettings(segments=4, steps_per_cycle=240, tableau="tsit5")
    cycle = ah.limit_cycle(case, speed=2.05, settings=settings)
    assert cycle.status == "limit-cycle"
    assert cycle.period == pytest.approx(point.period, rel=1e-11)
    for label in case.state_labels:
        assert cycle.amplitude[label] == pytest.approx(point.amplitude[label], rel=1e-8)
    for name in point.power:
        assert cycle.power[name] == pytest.approx(point.power[name], rel=1e-8)
    assert abs(cycle.energy_residual) < 1e-10 and abs(point.energy_residual) < 1e-10
    # the trivial multiplier (nearest +1) first, then the others by modulus, as the branch's
    np.testing.assert_allclose(cycle.floquet_multipliers, point.multipliers, atol=1e-9)
