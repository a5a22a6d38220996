"""Peters' finite-state inflow: coefficients, C_N(k), the realisation, flutter, case files, CLI."""

import dataclasses
import json
import math
import tomllib
from fractions import Fraction

import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner
from scipy import integrate, linalg

from aeroharvest import FlutterSettings, flutter, load_case, simulate, sweep, with_overrides
from aeroharvest.analysis.linear.frequency_domain import theodorsen_twin
from aeroharvest.casefile import case_from_table, to_toml
from aeroharvest.cli import main
from aeroharvest.model import AeroelasticSystem, Case, PetersAerodynamics, Structure
from aeroharvest.model.aerodynamics import theodorsen_function
from aeroharvest.model.aerodynamics.peters import peters_coefficients
from aeroharvest.model.aerodynamics.thin_airfoil import ThinAirfoilTerms
from aeroharvest.validation import ParameterError


def peters_case(name="lee-price-wong-1999", states=6):
    base = load_case(name)
    return dataclasses.replace(
        base,
        aero=PetersAerodynamics(mu=base.aero.mu, a=base.aero.a, states=states),
        initial=dataclasses.replace(base.initial, x1=0.0, x2=0.0),
    )


def hodges_pierce_hp1(states=6):
    """Hodges & Pierce's section (problem 5.5 there; "HP-1" in AeroBeams.jl): a = -1/5,
    e = -1/10 (x_theta = e - a = 1/10), mu = 20, r^2 = 6/25, sigma = omega_h/omega_theta = 2/5."""
    return Case(
        structure=Structure(beta=1.0, x_alpha=0.1, r_alpha=math.sqrt(6 / 25), gamma=2.5),
        aero=PetersAerodynamics(mu=20.0, a=-0.2, states=states),
        name="hp-1",
    )


def _published_matrices(n):
    """A, b, c of Peters, Karunamoorthy & Cao (1995), written out here from the formulas."""
    b = np.zeros(n)
    for k in range(1, n):
        b[k - 1] = (-1) ** (k - 1) * math.factorial(n + k - 1) / math.factorial(n - k - 1)
        b[k - 1] /= math.factorial(k) ** 2
    b[n - 1] = (-1) ** (n + 1)
    c = 2.0 / np.arange(1, n + 1)
    d = np.zeros(n)
    d[0] = 0.5
    big_d = np.zeros((n, n))
    for row in range(1, n + 1):
        for col in range(1, n + 1):
            if row == col + 1:
                big_d[row - 1, col - 1] = 1.0 / (2 * row)
            elif row == col - 1:
                big_d[row - 1, col - 1] = -1.0 / (2 * row)
    return big_d + np.outer(d, b) + np.outer(c, d) + 0.5 * np.outer(c, b), b, c


def _lift_deficiency(n, p):
    """C_N(p) = 1 - (1/2) p b^T (p A + I)^(-1) c, from the matrices above."""
    a, b, c = _published_matrices(n)
    return 1.0 - 0.5 * p * (b @ np.linalg.solve(p * a + np.eye(n), c))


# --- coefficients -----------------------------------------------------------------------------


def test_coefficients_by_hand_for_two_and_four_states():
    # N = 2: b = (2!/0!, (-1)^3) = (2, -1), c = (2, 1), d = (1/2, 0), D = [[0, -1/2], [1/4, 0]]
    p = peters_coefficients(2)
    assert np.array_equal(p.b, [2.0, -1.0]) and np.array_equal(p.c, [2.0, 1.0])
    assert np.array_equal(p.A, [[4.0, -2.0], [1.75, -0.5]])
    # N = 4: b_n = (-1)^(n-1) (N+n-1)!/((N-n-1)! (n!)^2): 4!/2! = 12, -5!/(1! 4) = -30,
    # 6!/(0! 36) = 20, and b_4 = (-1)^5 = -1
    assert np.array_equal(peters_coefficients(4).b, [12.0, -30.0, 20.0, -1.0])
    assert peters_coefficients(1).A[0, 0] == 2.5  # 1/2 b + c/2 + c b/2 with b = 1, c = 2


@pytest.mark.parametrize("n", range(1, 11))
def test_coefficients_are_the_published_formulas_and_exact_derivations(n):
    a, b, c = _published_matrices(n)
    p = peters_coefficients(n)
    # ours are exact rationals rounded once; the formulas above round at every operation
    assert np.abs(p.A - a).max() <= 4 * np.finfo(float).eps * np.abs(a).max()
    assert np.array_equal(p.b, b) and np.array_equal(p.c, c)
    assert np.abs(p.A @ p.A_inverse - np.eye(n)).max() < 1e-9 * np.abs(a).max()
    assert p.gamma_0 == pytest.approx(0.5 * b @ np.linalg.solve(a, c), rel=1e-9)


# --- C_N(k) against C(k) ----------------------------------------------------------------------

K = np.linspace(0.02, 3.0, 150)


def _largest_error(n):
    return max(abs(_lift_deficiency(n, 1j * k) - theodorsen_function(k)) for k in K)


def test_frequency_response_approaches_theodorsen_as_n_grows():
    errors = {n: _largest_error(n) for n in (2, 4, 6, 8, 10, 12, 14)}
    print({n: f"{e:.2e}" for n, e in errors.items()})
    assert errors[10] < errors[8] < errors[6] < errors[4] < errors[2]
    assert errors[10] < 0.01
    # the reason for N <= 10: with the 1995 coefficients the error grows again past it
    assert errors[12] > errors[10] and errors[14] > errors[12]
    # and the model gives the same function as the formulas: to rounding against the exact
    # rational evaluation (the plain float one above loses ~1e-9 at N = 10, cond(A) = 5e7)
    for n in (4, 6, 10):
        aero = PetersAerodynamics(mu=100.0, a=-0.5, states=n)
        for p in (0.02j, 0.3j, 1.0j, 3.0j, 0.2 + 0.5j):
            assert abs(aero.lift_deficiency(p) - _exact_lift_deficiency(n, p)) < 1e-13


def test_static_and_impulsive_limits():
    for n in (2, 4, 6, 8, 10):
        aero = PetersAerodynamics(mu=100.0, a=-0.5, states=n)
        # C_N(0) = 1 = C(0) (to rounding): the same divergence speed
        assert abs(aero.lift_deficiency(0.0) - 1.0) < 4e-16
        # the indicial start: C_N(inf) = 1 - gamma_0, near Wagner's phi(0) = 1/2
        assert aero.lift_deficiency(1e9j) == pytest.approx(1.0 - aero.coefficients.gamma_0)
    assert abs(peters_coefficients(6).gamma_0 - 0.5) < 2e-3
    assert abs(peters_coefficients(10).gamma_0 - 0.5) < 1e-5


# --- the realisation --------------------------------------------------------------------------


@pytest.mark.parametrize("n", [1, 4, 6, 8, 10])
@pytest.mark.parametrize("s", [2.6j, 0.4 + 1.1j, -0.3 + 0.9j, 0.7])
def test_impedance_is_the_elimination_of_the_inflow_states(n, s):
    aero = PetersAerodynamics(mu=100.0, a=-0.5, states=n)
    speed = 31.0
    z, slope = aero.impedance(s, speed)
    # closed form: Theodorsen's thin-airfoil loads with Q_c = C_N(s/U) Q, C_N in exact arithmetic
    # where it matters (the formulas' A is ill-conditioned for large N)
    terms = ThinAirfoilTerms(100.0, -0.5)
    weights = terms.circulatory_weights(speed)

    def closed(s_):
        c = _exact_lift_deficiency(n, s_ / speed)
        downwash = terms.downwash_velocity() * s_ + terms.downwash_displacement(speed)
        return (
            terms.mass() * s_**2
            + terms.noncirculatory_damping(speed) * s_
            - c * np.outer(weights, downwash)
        )

    expected = closed(s)
    assert np.max(np.abs(z - expected)) < 1e-12 * np.max(np.abs(expected))
    h = 1e-6
    fd = (closed(s + h) - closed(s - h)) / (2 * h)
    assert np.max(np.abs(slope - fd)) < 1e-7 * np.max(np.abs(fd))


def _exact_lift_deficiency(n, p):
    """C_N(p) in rational arithmetic from the formulas (only p is rounded, to a Fraction)."""
    rng = range(1, n + 1)
    fb = [
        Fraction((-1) ** (k - 1) * math.factorial(n + k - 1), math.factorial(n - k - 1))
        / math.factorial(k) ** 2
        if k < n
        else Fraction((-1) ** (n + 1))
        for k in rng
    ]
    fc = [Fraction(2, k) for k in rng]
    fd = [Fraction(1, 2) if k == 1 else Fraction(0) for k in rng]

    def big_d(row, col):
        if row == col + 1:
            return Fraction(1, 2 * row)
        return Fraction(-1, 2 * row) if row == col - 1 else Fraction(0)

    fa = [
        [
            big_d(i, j) + fd[i - 1] * fb[j - 1] + fc[i - 1] * fd[j - 1] + fc[i - 1] * fb[j - 1] / 2
            for j in rng
        ]
        for i in rng
    ]
    pr, pi = Fraction(complex(p).real), Fraction(complex(p).imag)
    # (p A + I) x = c over the complex rationals, as pairs (re, im)
    rows = [
        [(pr * fa[i][j] + (i == j), pi * fa[i][j]) for j in range(n)] + [(fc[i], Fraction(0))]
        for i in range(n)
    ]

    def mul(x, y):
        return (x[0] * y[0] - x[1] * y[1], x[0] * y[1] + x[1] * y[0])

    def div(x, y):
        den = y[0] ** 2 + y[1] ** 2
        return ((x[0] * y[0] + x[1] * y[1]) / den, (x[1] * y[0] - x[0] * y[1]) / den)

    for col in range(n):
        pivot = rows[col][col]
        rows[col] = [div(x, pivot) for x in rows[col]]
        for r in range(n):
            if r != col:
                f = rows[r][col]
                rows[r] = [
                    (x[0] - mul(f, y)[0], x[1] - mul(f, y)[1])
                    for x, y in zip(rows[r], rows[col], strict=True)
                ]
    x = [rows[i][n] for i in range(n)]
    s = (sum(fb[i] * x[i][0] for i in range(n)), sum(fb[i] * x[i][1] for i in range(n)))
    value = (1 - (pr * s[0] - pi * s[1]) / 2, -(pr * s[1] + pi * s[0]) / 2)
    return complex(float(value[0]), float(value[1]))


@pytest.mark.parametrize("n", [4, 10])
def test_states_obey_peters_inflow_equations(n):
    # at any state y, with y' = A(U) y: lambda = T xi + g Q must satisfy A lambda' + U lambda = c Q'
    case = peters_case(states=n)
    system = AeroelasticSystem(case)
    speed, a = 25.0, case.aero.a
    rng = np.random.default_rng(n)
    y = rng.normal(size=system.size)
    dy = system.state_matrix(speed) @ y
    idx = {label: system.index(label) for label in system.labels}
    lag = [idx[f"lag_{k}"] for k in range(1, n + 1)]
    q = y[idx["h_dot"]] + speed * y[idx["alpha"]] + (0.5 - a) * y[idx["alpha_dot"]]
    # Q' = h'' + U alpha' + (1/2 - a) alpha''
    q_dot = dy[idx["h_dot"]] + speed * y[idx["alpha_dot"]] + (0.5 - a) * dy[idx["alpha_dot"]]
    inflow = case.aero.inflow(y[lag], q)
    inflow_dot = case.aero.inflow(dy[lag], q_dot)
    p = peters_coefficients(n)
    residual = p.A @ inflow_dot + speed * inflow - p.c * q_dot
    scale = np.abs(p.A).max() * np.abs(inflow_dot).max() + speed * np.abs(inflow).max()
    assert np.abs(residual).max() < 1e-12 * scale


def _wagner(s):
    """Wagner's function from Theodorsen's: phi(s) = (2/pi) int_0^inf F(k)/k sin(k s) dk."""
    # [0, 1] with sin(k s)/k = s sinc(k s / pi) (finite at 0), the tail with QAWF's sine weight
    near, _ = integrate.quad(
        lambda k: theodorsen_function(k).real * s * np.sinc(k * s / np.pi), 0.0, 1.0, limit=200
    )
    tail, _ = integrate.quad(
        lambda k: theodorsen_function(k).real / k, 1.0, np.inf, weight="sin", wvar=s, limlst=200
    )
    return 2.0 / np.pi * (near + tail)


def test_zero_states_are_the_indicial_start_and_the_step_response_is_wagners():
    # A step in the downwash from zero states (reduced time s = U t, U = 1): Q_c = 1 - lambda_0,
    # with xi(s) = (exp(R s) - I) R^-1 drive; Q_c(0+) = 1 - gamma_0 near phi(0) = 1/2
    times = (0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0)
    wagner = np.array([_wagner(s) for s in times])
    jones = 1.0 - 0.165 * np.exp(-0.0455 * np.array(times)) - 0.335 * np.exp(-0.3 * np.array(times))

    def largest_error(n):
        p = peters_coefficients(n)
        steps = [
            1.0
            - p.gamma_0
            + p.readout
            @ ((linalg.expm(p.rates * s) - np.eye(n)) @ np.linalg.solve(p.rates, p.drive))
            for s in times
        ]
        return np.abs(np.array(steps) - wagner).max()

    errors = {n: largest_error(n) for n in (4, 8, 10)}
    print({n: f"{e:.4f}" for n, e in errors.items()}, f"Jones {np.abs(jones - wagner).max():.4f}")
    assert errors[8] < 0.01 and errors[10] < 0.01  # as close as Jones' approximation (0.0064)
    assert errors[4] > errors[8]  # few states miss the slow approach to phi = 1
    for n in (4, 8):
        run = simulate(peters_case(states=n), speed=10.0, t_end=0.02, dt=0.01)
        assert run.labels[4:] == tuple(f"lag_{k}" for k in range(1, n + 1))
        assert np.array_equal(run.y[0, 4:], np.zeros(n))


# --- flutter ----------------------------------------------------------------------------------

# Lee, Price & Wong's section, Peters against exact Theodorsen: the issue states about -1.4%,
# +0.7%, +0.3%, -0.1% at N = 4, 6, 8, 10 (one decimal).
ISSUE_PERCENT = {4: -1.4, 6: 0.7, 8: 0.3, 10: -0.1}


@pytest.mark.parametrize("n", [4, 6, 8, 10])
def test_flutter_is_a_hopf_point_of_the_peters_state_matrix(n):
    result = flutter(peters_case(states=n))
    assert result.status == "flutter"
    assert abs(result.critical_real_part) < 1e-12
    # and det Z of the closed form (this file's own C_N) vanishes there
    z = _closed_section_impedance(peters_case(states=n), result.speed, result.frequency)
    assert abs(np.linalg.det(z)) < 1e-9 * (abs(z[0, 0] * z[1, 1]) + abs(z[0, 1] * z[1, 0]))


def _closed_section_impedance(case, speed, omega):
    st, s = case.structure, 1j * omega
    terms = ThinAirfoilTerms(case.aero.mu, case.aero.a)
    c = _exact_lift_deficiency(case.aero.states, s / speed)
    downwash = terms.downwash_velocity() * s + terms.downwash_displacement(speed)
    return (
        (st.mass_matrix() + terms.mass()) * s**2
        + (st.damping_matrix() + terms.noncirculatory_damping(speed)) * s
        + st.stiffness_matrix()
        - c * np.outer(terms.circulatory_weights(speed), downwash)
    )


def test_lee_price_wong_peters_against_exact_theodorsen():
    settings = FlutterSettings(compare_theodorsen=True)
    results = {n: flutter(peters_case(states=n), settings) for n in (4, 6, 8, 10)}
    exact = flutter(theodorsen_twin(load_case("lee-price-wong-1999"))).speed
    percent = {}
    for n, r in results.items():
        assert r.exact_theodorsen_speed == pytest.approx(exact, rel=1e-13)
        percent[n] = 100.0 * (r.speed / exact - 1.0)
    print({n: f"{r.speed / 5:.6f} ({percent[n]:+.3f}%)" for n, r in results.items()})
    assert abs(percent[8]) < abs(percent[4])  # the issue's requirement
    for n, stated in ISSUE_PERCENT.items():  # and its one-decimal numbers
        assert round(percent[n], 1) == stated


def test_hodges_pierce_section_with_six_states():
    # V_F = U/(b omega_theta) = U_bar sigma with sigma = 2/5. The issue gives V_F ~ 2.1659 for the
    # Peters-based (N = 6) curves of this section; the book itself could not be consulted here.
    # Reference damping curves of this case (AeroBeams.jl, Peters N = 6, p method) are sampled
    # every 0.05 in V_F: their linear interpolation gives 2.1659, a quadratic one 2.1655, so the
    # stated value is not known better than about 5e-4.
    result = flutter(hodges_pierce_hp1(6))
    v_f = result.speed * 0.4
    print(f"HP-1, Peters N = 6: V_F = {v_f:.6f}")
    assert result.status == "flutter" and abs(result.critical_real_part) < 1e-12
    assert abs(v_f / 2.1659 - 1.0) < 5e-4


def test_divergence_is_the_same_for_peters_and_theodorsen():
    case = peters_case("seed-unsteady", states=6)
    assert flutter(case).divergence_speed == pytest.approx(
        flutter(theodorsen_twin(case)).divergence_speed, rel=1e-12
    )


# --- case files, sweeps and the command line ------------------------------------------------------


def run(*args):
    return CliRunner().invoke(main, list(args))


def test_case_file_round_trip_and_overrides():
    case = with_overrides(load_case("seed-unsteady"), ["aero.model=peters", "aero.states=8"])
    assert isinstance(case.aero, PetersAerodynamics) and case.aero.states == 8
    assert case.initial.x1 == 0.0  # the Wagner states' initial values went with that model
    again = case_from_table(tomllib.loads(to_toml(case)))
    assert again.aero == case.aero and again.structure == case.structure
    assert again.harvester == case.harvester and again.initial == case.initial
    default = with_overrides(load_case("seed-unsteady"), ["aero.model=peters"])
    assert default.aero.states == 6
    back = with_overrides(case, ["aero.model=unsteady"])
    assert "states" not in back.to_dict()["aero"]
    shown = run("show", "seed-unsteady", "--set", "aero.model=peters", "--toml")
    assert shown.exit_code == 0 and "states = 6" in shown.output


@pytest.mark.parametrize(
    "assignments,words",
    [
        (["aero.model=peters", "aero.states=11"], ["aero.states = 11", "1 to 10", "N = 12"]),
        (["aero.model=peters", "aero.states=0"], ["aero.states = 0", "1 to 10"]),
        (["aero.model=peters", "aero.states=4.5"], ["aero.states = 4.5", "whole number"]),
        (["aero.model=peters", "aero.states=true"], ["aero.states = True", "whole number"]),
        (["aero.states=6"], ["aero.states = 6", "'peters'", "'unsteady'"]),
        (["aero.model=peters", "aero.wagner_A1=0.2"], ["aero.wagner_A1", "'unsteady'"]),
        (["aero.model=peters", "initial.lag_1=0.1"], ["initial.lag_1"]),
    ],
)
def test_case_file_mistakes_are_one_line_errors(assignments, words):
    with pytest.raises(ParameterError) as error:
        with_overrides(load_case("seed-unsteady"), assignments)
    for word in words:
        assert word in str(error.value)
    args = [item for a in assignments for item in ("--set", a)]
    result = run("flutter", "seed-unsteady", *args)
    assert result.exit_code == 2 and len(result.output.strip().splitlines()) == 1


def test_whole_floats_are_taken_as_the_number_of_states():
    assert PetersAerodynamics(mu=40.0, a=-0.4, states=6.0).states == 6
    assert isinstance(PetersAerodynamics(mu=40.0, a=-0.4, states=6.0).states, int)


def test_a_flutter_sweep_over_the_number_of_states():
    data = sweep(
        peters_case(states=4), {"aero.states": [4, 6, 8]}, "flutter", workers=1, progress=False
    )
    for n in (4, 6, 8):
        expected = flutter(peters_case(states=n)).speed
        assert float(data["flutter_speed"].sel({"aero.states": n})) == pytest.approx(
            expected, rel=1e-13
        )


def test_time_domain_commands_run_for_peters(tmp_path):
    # the integrators consume A(U) from the LinearLoads: simulate, lco and search work unchanged
    args = ("seed-unsteady", "--set", "aero.model=peters", "--set", "aero.states=4")
    out = tmp_path / "run.nc"
    result = run("simulate", *args, "--speed", "2.0", "--t-end", "50", "--out", str(out))
    assert result.exit_code == 0, result.output
    history = xr.load_dataset(out)
    assert {"lag_1", "lag_4", "v"} <= set(history.data_vars)
    data = json.loads(run("flutter", *args, "--json").output)
    assert data["exact_theodorsen_speed"] > 0 and data["case"]["aero"]["states"] == 4


@pytest.mark.slow
def test_limit_cycle_and_search_for_peters():
    args = ("seed-unsteady", "--set", "aero.model=peters", "--set", "aero.states=4")
    hopf = json.loads(run("flutter", *args, "--json").output)["flutter_speed"]
    cycle = json.loads(run("lco", *args, "--speed", f"{1.05 * hopf}", "--json").stdout)
    assert cycle["status"] == "limit-cycle" and abs(cycle["energy_residual"]) < 1e-6
    found = run("search", *args, "--t-end", "300", "--start", f"{0.9 * hopf}", "--json")
    assert found.exit_code == 0, found.output
    assert json.loads(found.stdout)["hopf_speed"] == pytest.approx(hopf, rel=1e-12)
