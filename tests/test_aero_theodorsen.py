"""Exact Theodorsen aerodynamics: C(k), the impedance, flutter by Newton on det Z, p-k V-g-f."""

import dataclasses
import json
import math
import tomllib

import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner
from scipy import integrate, special

from aeroharvest import FlutterSettings, flutter, load_case
from aeroharvest.analysis.linear.dispatch import (
    divergence_speed,
    eigenvalue_sweep,
    linear_flutter_batch,
)
from aeroharvest.analysis.linear.frequency_domain import (
    jones_wagner_twin,
    theodorsen_flutter_batch,
    theodorsen_twin,
)
from aeroharvest.casefile import case_from_table, to_toml
from aeroharvest.cli import main
from aeroharvest.model import (
    AeroelasticSystem,
    Harvester,
    PetersAerodynamics,
    QuasiSteadyAerodynamics,
    TheodorsenAerodynamics,
    UnsteadyAerodynamics,
)
from aeroharvest.model.aerodynamics import (
    generalized_theodorsen_function,
    theodorsen_function,
    theodorsen_function_derivative,
)
from aeroharvest.validation import ParameterError

from .conftest import without_harvester

EULER_GAMMA = 0.57721566490153286061


def theodorsen_case(name="lee-price-wong-1999"):
    """A preset with exact Theodorsen aerodynamics (same mu, a, structure and harvester)."""
    return theodorsen_twin(load_case(name))


# --- C(k) -------------------------------------------------------------------------------------

# Four-decimal values of F = Re C and G = Im C quoted by the issue as tabulated (the classical tables
# are Theodorsen 1935, NACA Report 496, and Bisplinghoff, Ashley & Halfman 1955; no copy of them
# could be retrieved here to check more entries). The G(0.5) = -0.1305 does not come out:
# C(0.5) = 0.597936 - 0.150710i by every form below (and G(0.05) = -0.130644), so only F(0.5) is
# checked against it.
TABLE = [(0.1, 0.8319, -0.1723), (0.5, 0.5979, None)]


@pytest.mark.parametrize("k,F,G", TABLE)
def test_theodorsen_function_matches_the_four_decimal_table(k, F, G):
    value = theodorsen_function(k)
    # a four-decimal table is exact to half a unit of its last place
    assert abs(value.real - F) <= 5e-5 + 1e-12
    if G is not None:
        assert abs(value.imag - G) <= 5e-5 + 1e-12


def _bessel_series(x):
    """J0, J1, Y0, Y1 from their ascending series (Abramowitz & Stegun 9.1.10, 9.1.11)."""
    q = x * x / 4.0
    j0 = j1 = y0 = y1 = 0.0
    terms_j0, terms_j1, terms_y0, terms_y1 = [], [], [], []
    harmonic = 0.0  # H_m
    for m in range(60):
        a0 = (-q) ** m / math.factorial(m) ** 2
        a1 = (x / 2.0) * (-q) ** m / (math.factorial(m) * math.factorial(m + 1))
        terms_j0.append(a0)
        terms_j1.append(a1)
        psi_1 = -EULER_GAMMA + harmonic  # psi(m + 1)
        psi_2 = psi_1 + 1.0 / (m + 1)  # psi(m + 2)
        terms_y0.append(psi_1 * a0)
        terms_y1.append((psi_1 + psi_2) * a1)
        harmonic += 1.0 / (m + 1)
    j0, j1 = math.fsum(terms_j0), math.fsum(terms_j1)
    log = math.log(x / 2.0)
    y0 = (2.0 / math.pi) * (log * j0 - math.fsum(terms_y0))
    y1 = -2.0 / (math.pi * x) + (2.0 / math.pi) * log * j1 - math.fsum(terms_y1) / math.pi
    return j0, j1, y0, y1


def _theodorsen_from_real_bessel(j0, j1, y0, y1):
    """F + i G in real Bessel functions (Bisplinghoff, Ashley & Halfman 1955, Eq. 5-311)."""
    denominator = (j1 + y0) ** 2 + (y1 - j0) ** 2
    f = (j1 * (j1 + y0) + y1 * (y1 - j0)) / denominator
    g = -(y1 * y0 + j1 * j0) / denominator
    return complex(f, g)


@pytest.mark.parametrize("k", np.linspace(0.02, 2.0, 23))
def test_theodorsen_function_against_the_ascending_bessel_series(k):
    expected = _theodorsen_from_real_bessel(*_bessel_series(float(k)))
    assert abs(theodorsen_function(k) - expected) < 1e-12


def test_theodorsen_function_against_cephes_real_bessel_functions():
    # scipy.special.j0 ... y1 (Cephes) share no code with hankel2 (AMOS)
    k = np.logspace(-3, 2, 200)
    expected = np.array(
        [
            _theodorsen_from_real_bessel(special.j0(x), special.j1(x), special.y0(x), special.y1(x))
            for x in k
        ]
    )
    assert np.max(np.abs(theodorsen_function(k) - expected)) < 1e-12


def _modified_bessel_by_quadrature(order, x):
    # K_nu(x) = int_0^inf exp(-x cosh t) cosh(nu t) dt, x > 0 (Abramowitz & Stegun 9.6.24); the
    # integrand is below exp(-700) past t = acosh(700/x)
    value, _ = integrate.quad(
        lambda t: math.exp(-x * math.cosh(t)) * math.cosh(order * t),
        0.0,
        math.acosh(700.0 / x),
        epsabs=0.0,
        epsrel=1e-13,
        limit=200,
    )
    return value


@pytest.mark.parametrize("p", [0.01, 0.1, 0.5, 2.0, 10.0])
def test_generalized_function_on_the_positive_real_axis_against_quadrature(p):
    # C(p) = K1(p) / (K0(p) + K1(p)) (Edwards 1979): real for real p > 0
    k0, k1 = (_modified_bessel_by_quadrature(n, p) for n in (0, 1))
    value, _ = generalized_theodorsen_function(p)
    assert abs(value - k1 / (k0 + k1)) < 1e-12
    assert abs(value.imag) < 1e-15


def test_generalized_function_is_the_k0_k1_form_in_the_plane():
    # K0/K1 of scipy (AMOS) at complex p in both half-planes, Re p > 0 and Re p < 0 above the cut
    p = np.array([0.3 + 0.7j, 0.3 - 0.7j, -0.2 + 1.5j, -0.2 - 1.5j, 2.0 + 0.01j, 1e-3 + 5.0j])
    expected = special.kv(1, p) / (special.kv(0, p) + special.kv(1, p))
    value, _ = generalized_theodorsen_function(p)
    assert np.max(np.abs(value - expected)) < 1e-12


def test_limits_and_symmetry():
    assert theodorsen_function(0.0) == 1.0
    assert abs(theodorsen_function(1e-8) - 1.0) < 1e-6  # C = 1 + O(k log k)
    for k in (200.0, 1000.0):  # C ~ 1/2 - i/(8k) + O(1/k^2)
        assert abs(theodorsen_function(k) - (0.5 - 1j / (8 * k))) < 1.0 / k**2
    k = np.array([0.05, 0.3, 1.7])
    assert np.allclose(theodorsen_function(-k), np.conj(theodorsen_function(k)), rtol=0, atol=0)


@pytest.mark.parametrize("k", [0.02, 0.1, 0.5, 1.0 + 0.3j, 3.0 - 0.5j])
def test_derivative_against_differences_in_both_directions(k):
    h = 1e-6 * abs(k)
    real_step = (theodorsen_function(k + h) - theodorsen_function(k - h)) / (2 * h)
    imag_step = (theodorsen_function(k + 1j * h) - theodorsen_function(k - 1j * h)) / (2j * h)
    slope = theodorsen_function_derivative(k)
    assert abs(slope - real_step) < 1e-8 * abs(slope)
    assert abs(slope - imag_step) < 1e-8 * abs(slope)


# --- the model --------------------------------------------------------------------------------


def _closed_form_impedance(mu, a, s, speed, c):
    """Z of Theodorsen's loads written out from ../shared/docs/model.md Sec. 4 with Q_eff = C Q."""
    # -L_h = -(1/mu)(h'' + U alpha' - a alpha'') - (2/mu) U C Q,
    #  M_a = (1/mu)(a h'' - U (1/2 - a) alpha' - (1/8 + a^2) alpha'') + (2/mu)(a + 1/2) U C Q,
    #  Q = h' + U alpha + (1/2 - a) alpha';  F = (-L_h, M_a) = -Z (h, alpha)
    q = np.array([s, speed + (0.5 - a) * s])
    lift = np.array([s**2, speed * s - a * s**2]) / mu + 2.0 / mu * speed * c * q
    moment = (
        np.array([a * s**2, -speed * (0.5 - a) * s - (0.125 + a * a) * s**2]) / mu
        + 2.0 / mu * (a + 0.5) * speed * c * q
    )
    return np.array([lift, -moment])


@pytest.mark.parametrize("s", [2.6j, 0.3 + 1.1j, -0.4 + 0.8j, 0.05 - 2.0j, 1.5])
def test_impedance_is_theodorsens_loads(s):
    aero = TheodorsenAerodynamics(mu=40.0, a=-0.4)
    speed = 2.3
    z, _ = aero.impedance(s, speed)
    c, _ = generalized_theodorsen_function(s / speed)
    expected = _closed_form_impedance(40.0, -0.4, s, speed, complex(c))
    assert np.max(np.abs(z - expected)) < 1e-14 * np.max(np.abs(expected))


def test_impedance_slopes_against_differences_and_euler():
    aero = TheodorsenAerodynamics(mu=20.0, a=-0.2)
    s, speed = 0.2 + 1.4j, 3.1
    z, z_s, z_u = aero.impedance_derivatives(s, speed)
    h = 1e-6
    fd_s = (aero.impedance(s + h, speed)[0] - aero.impedance(s - h, speed)[0]) / (2 * h)
    fd_u = (aero.impedance(s, speed + h)[0] - aero.impedance(s, speed - h)[0]) / (2 * h)
    assert np.max(np.abs(z_s - fd_s)) < 1e-8 * np.max(np.abs(z_s))
    assert np.max(np.abs(z_u - fd_u)) < 1e-8 * np.max(np.abs(z_u))
    # the loads are homogeneous of degree 2 in (s, U): s Z_s + U Z_U = 2 Z
    assert np.max(np.abs(s * z_s + speed * z_u - 2 * z)) < 1e-13 * np.max(np.abs(z))


def test_static_impedance_is_the_quasi_steady_one():
    # C(0) = 1: at s = 0 the exact loads are Theodorsen's quasi-steady ones (no Eq. (2) extra term)
    exact = TheodorsenAerodynamics(mu=40.0, a=-0.4).impedance(0.0, 2.0)[0]
    quasi = QuasiSteadyAerodynamics(mu=40.0, a=-0.4, extra_pitch_damping=False).loads(2.0)
    assert np.array_equal(exact.real, quasi.stiffness) and not exact.imag.any()


def test_pk_pencil_is_the_impedance_at_its_own_frequency():
    aero = TheodorsenAerodynamics(mu=100.0, a=-0.5)
    speed, omega = 31.0, 2.6
    frozen = aero.frozen_loads(speed, omega / speed).impedance(1j * omega)[0]
    assert np.max(np.abs(frozen - aero.impedance(1j * omega, speed)[0])) < 1e-14


def test_time_domain_use_is_refused_naming_the_models_that_march():
    with pytest.raises(ParameterError) as error:
        TheodorsenAerodynamics(mu=100.0, a=-0.5).loads(1.0)
    text = str(error.value)
    assert "\n" not in text
    for name in ("'quasi-steady'", "'unsteady'", "'peters'", "frequency-domain only"):
        assert name in text
    assert TheodorsenAerodynamics.time_domain is False


# --- flutter ----------------------------------------------------------------------------------


def _independent_det(case, speed, omega):
    """det Z(i omega, U) of the section written out here (structure + closed form + harvester)."""
    st, s = case.structure, 1j * omega
    c = special.hankel2(1, omega / speed) / (
        special.hankel2(1, omega / speed) + 1j * special.hankel2(0, omega / speed)
    )
    z = (
        np.array([[st.beta, st.x_alpha], [st.x_alpha, st.r_alpha**2]]) * s**2
        + np.diag([st.zeta_h, st.zeta_alpha]) * s
        + np.diag([1.0, st.gamma**2 * st.r_alpha**2])
        + _closed_form_impedance(case.aero.mu, case.aero.a, s, speed, c)
    )
    if case.harvester is not None:  # eta v' + v/lambda + kappa h' = 0 and -kappa v on plunge
        h = case.harvester
        z[0, 0] += h.kappa**2 * h.lam * s / (h.eta * h.lam * s + 1.0)
    terms = abs(z[0, 0] * z[1, 1]) + abs(z[0, 1] * z[1, 0])
    return abs(np.linalg.det(z)) / terms


def test_lee_price_wong_exact_flutter_and_its_checks():
    case = theodorsen_case()
    result = flutter(case)
    assert result.status == "flutter"
    assert result.characteristic_residual < 1e-13
    assert abs(result.critical_real_part) < 1e-12  # p-k growth at the reported speed
    assert _independent_det(case, result.speed, result.frequency) < 1e-12
    # against the Jones-Wagner 6.2851 (U/(b omega_alpha)) of the same section (gamma = 5)
    jones = flutter(load_case("lee-price-wong-1999"))
    difference = jones.speed / result.speed - 1.0
    print(
        f"LPW exact Theodorsen {result.speed / 5:.6f}, Jones {jones.speed / 5:.6f}, "
        f"Jones - exact {100 * difference:+.3f}%"
    )
    assert 0.0 < difference < 0.01  # Jones' approximation: within a per cent, and above


def test_exact_flutter_is_the_first_crossing_of_the_pk_growth_rates():
    case = theodorsen_case()
    result = flutter(case)
    below = eigenvalue_sweep(case, np.linspace(0.05, 0.999 * result.speed, 60))
    assert below.method == "p-k" and (below.growth_rate < 0).all()
    around = eigenvalue_sweep(case, np.array([0.999, 1.0, 1.001]) * result.speed)
    growth = around.growth_rate.max(axis=1)
    assert growth[0] < 0 < growth[2] and abs(growth[1]) < 1e-12
    crossing = np.argmax(around.growth_rate[1])
    assert abs(around.frequency[1, crossing]) == pytest.approx(result.frequency, rel=1e-12)


def test_pk_roots_are_roots_of_their_frozen_pencil():
    case = theodorsen_case("seed-unsteady")
    sweep = eigenvalue_sweep(case, np.array([0.5, 1.5, 2.2]))
    system = AeroelasticSystem(case)
    st = case.structure
    for u, row in zip(sweep.speeds, sweep.eigenvalues, strict=True):
        for p in row[row.imag > 0]:
            z = case.aero.frozen_loads(u, p.imag / u).impedance(p)[0]
            z = z + st.mass_matrix() * p**2 + st.damping_matrix() * p + st.stiffness_matrix()
            z = z + case.harvester.loads().impedance(p)[0]
            assert abs(np.linalg.det(z)) < 1e-12 * np.abs(z).max() ** 2
    assert system.size == 5  # h, alpha, rates, v: no aerodynamic states


def test_harvester_impedance_enters_the_exact_flutter_point():
    case = theodorsen_case("seed-unsteady")
    result = flutter(case)
    assert result.status == "flutter"
    assert _independent_det(case, result.speed, result.frequency) < 1e-12
    bare = flutter(without_harvester(case))
    assert result.speed > bare.speed  # the harvester raises it, as it does for Jones-Wagner
    h = case.harvester
    shorted = flutter(
        dataclasses.replace(case, harvester=Harvester(kappa=h.kappa, lam=1e-6, eta=h.eta))
    )
    assert shorted.speed == pytest.approx(bare.speed, rel=1e-10)
    uncoupled = flutter(
        dataclasses.replace(case, harvester=Harvester(kappa=0.0, lam=h.lam, eta=h.eta))
    )
    assert uncoupled.speed == pytest.approx(bare.speed, rel=1e-12)


def test_open_circuit_limit_is_the_2dof_with_stiffened_plunge():
    # as in test_flutter: lambda -> infinity adds kappa^2/eta to the plunge stiffness; rescaling time
    # by s = sqrt(1 + kappa^2/eta) leaves C(k) unchanged (k = omega/U is invariant)
    case = theodorsen_case("seed-unsteady")
    h = case.harvester
    scale = math.sqrt(1.0 + h.kappa**2 / h.eta)
    st = case.structure
    rescaled = dataclasses.replace(
        without_harvester(case),
        structure=dataclasses.replace(
            st, zeta_h=st.zeta_h / scale, zeta_alpha=st.zeta_alpha / scale, gamma=st.gamma / scale
        ),
    )
    opened = flutter(
        dataclasses.replace(case, harvester=Harvester(kappa=h.kappa, lam=1e19, eta=h.eta))
    )
    assert opened.speed == pytest.approx(scale * flutter(rescaled).speed, rel=1e-11)


def test_divergence_is_the_closed_form_of_every_model():
    case = theodorsen_case("seed-unsteady")
    mu, a, st = case.aero.mu, case.aero.a, case.structure
    # M_alpha static = (2/mu)(a + 1/2) U^2 alpha against gamma^2 r^2 alpha; plunge does not feed back
    closed = math.sqrt(mu * st.gamma**2 * st.r_alpha**2 / (2.0 * (a + 0.5)))
    assert divergence_speed(case) == pytest.approx(closed, rel=1e-13)
    assert flutter(case).divergence_speed == pytest.approx(closed, rel=1e-13)
    assert divergence_speed(jones_wagner_twin(case)) == pytest.approx(closed, rel=1e-12)


def test_newton_from_the_grid_bracket_gives_the_same_point():
    case = theodorsen_case()
    settings = FlutterSettings()
    (started,) = theodorsen_flutter_batch([case], settings)
    (unstarted,) = theodorsen_flutter_batch([case], settings, starts=[None])
    assert unstarted.speed == pytest.approx(started.speed, rel=1e-13)
    # a start far from the crossing is not taken: the p-k scan decides which crossing is first
    (misled,) = theodorsen_flutter_batch([case], settings, starts=[(5.0, 1.0)])
    assert misled.speed == pytest.approx(started.speed, rel=1e-13)


def test_stable_in_range_is_a_status():
    result = flutter(theodorsen_case(), FlutterSettings(max_speed=20.0))
    assert result.status == "stable" and result.speed is None


def test_batch_of_mixed_models_keeps_order_and_values():
    base = load_case("lee-price-wong-1999")
    cases = [
        base,
        theodorsen_twin(base),
        dataclasses.replace(base, aero=PetersAerodynamics(mu=100.0, a=-0.5, states=6)),
        dataclasses.replace(base, aero=QuasiSteadyAerodynamics(mu=100.0, a=-0.5)),
        theodorsen_case("seed-unsteady"),
    ]
    batch = linear_flutter_batch(cases)
    for case, result in zip(cases, batch, strict=True):
        assert result.case is case
        single = flutter(case)
        assert result.speed == pytest.approx(single.speed, rel=1e-13)


def test_compare_theodorsen_fills_the_exact_speed_for_jones_and_peters_only():
    base = load_case("lee-price-wong-1999")
    exact = flutter(theodorsen_twin(base)).speed
    settings = FlutterSettings(compare_theodorsen=True)
    cases = [
        base,
        dataclasses.replace(base, aero=PetersAerodynamics(mu=100.0, a=-0.5, states=4)),
        dataclasses.replace(base, aero=QuasiSteadyAerodynamics(mu=100.0, a=-0.5)),
        theodorsen_twin(base),
    ]
    results = linear_flutter_batch(cases, settings)
    assert results[0].exact_theodorsen_speed == pytest.approx(exact, rel=1e-13)
    assert results[1].exact_theodorsen_speed == pytest.approx(exact, rel=1e-13)
    assert results[2].exact_theodorsen_speed is None
    assert results[3].exact_theodorsen_speed is None
    assert all(r.settings.compare_theodorsen for r in results)
    assert flutter(base).exact_theodorsen_speed is None  # off by default
    assert results[0].to_dict()["exact_theodorsen_speed"] == results[0].exact_theodorsen_speed
    with pytest.raises(ParameterError, match="compare_theodorsen"):
        FlutterSettings(compare_theodorsen="yes")


# --- case files and the command line ------------------------------------------------------------


def run(*args):
    return CliRunner().invoke(main, list(args))


def test_case_file_round_trip_and_keys():
    case = theodorsen_case("seed-unsteady")
    shown = run("show", "seed-unsteady", "--set", "aero.model=theodorsen", "--toml")
    assert shown.exit_code == 0, shown.output
    assert 'model = "theodorsen"' in shown.output and "x1" not in shown.output
    again = case_from_table(tomllib.loads(to_toml(case)))
    assert again.aero == case.aero and again.harvester == case.harvester
    for key, value in (("states", "6"), ("wagner_A1", "0.2"), ("chord", "2.0")):
        result = run(
            "show",
            "seed-unsteady",
            "--set",
            "aero.model=theodorsen",
            "--set",
            f"aero.{key}={value}",
        )
        assert result.exit_code == 2 and f"aero.{key}" in result.output
        assert len(result.output.strip().splitlines()) == 1


def test_flutter_command_prints_the_exact_speed_beside_jones():
    result = run("flutter", "lee-price-wong-1999")
    assert result.exit_code == 0, result.output
    assert "exact Theodorsen:" in result.output and "differs by" in result.output
    data = json.loads(run("flutter", "lee-price-wong-1999", "--json").output)
    exact = json.loads(
        run("flutter", "lee-price-wong-1999", "--set", "aero.model=theodorsen", "--json").output
    )
    assert data["exact_theodorsen_speed"] == pytest.approx(exact["flutter_speed"], rel=1e-13)
    assert exact["characteristic_residual"] < 1e-13 and exact["exact_theodorsen_speed"] is None


@pytest.mark.parametrize(
    "args",
    [
        ["simulate", "--speed", "1", "--t-end", "1"],
        ["lco", "--speed", "2.0"],
        ["search", "--t-end", "10"],
        ["sweep", "--vary", "speed=1:2:2", "--quantity", "response", "--out", "r.nc"],
        ["sweep", "--vary", "speed=1:2:2", "--quantity", "lco", "--out", "l.nc"],
        ["sweep", "--vary", "harvester.kappa=1e-6,2e-6", "--quantity", "search", "--out", "s.nc"],
    ],
)
def test_time_domain_commands_refuse_theodorsen_in_one_line(args, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    command, *rest = args
    result = run(command, "seed-unsteady", "--set", "aero.model=theodorsen", *rest)
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and "frequency-domain only" in lines[0]
    assert "'quasi-steady', 'unsteady' or 'peters'" in lines[0]
    assert not list(tmp_path.iterdir())  # nothing written


def test_eigenvalues_plot_and_flutter_sweep_work_for_theodorsen(tmp_path):
    out = tmp_path / "modes.nc"
    args = ("--set", "aero.model=theodorsen")
    result = run(
        "eigenvalues", "lee-price-wong-1999", *args, "--speeds", "5:40:8", "--out", str(out)
    )
    assert result.exit_code == 0, result.output
    data = xr.load_dataset(out)
    assert data.sizes == {"speed": 8, "mode": 4} and data.attrs["method"] == "p-k"
    assert run("plot", str(out)).exit_code == 0 and (tmp_path / "modes.png").exists()
    sweep_out = tmp_path / "sweep.nc"
    result = run(
        "sweep",
        "lee-price-wong-1999",
        *args,
        "--vary",
        "structure.x_alpha=0.2,0.25",
        "--out",
        str(sweep_out),
        "--workers",
        "1",
    )
    assert result.exit_code == 0, result.output
    swept = xr.load_dataset(sweep_out)
    single = flutter(theodorsen_case())
    assert float(swept["flutter_speed"].sel({"structure.x_alpha": 0.25})) == pytest.approx(
        single.speed, rel=1e-13
    )


def test_compare_flag_in_a_sweep_stores_the_exact_speed(tmp_path):
    out = tmp_path / "cmp.nc"
    result = run(
        "sweep",
        "lee-price-wong-1999",
        "--vary",
        "structure.x_alpha=0.25",
        "--setting",
        "compare_theodorsen=true",
        "--out",
        str(out),
        "--workers",
        "1",
    )
    assert result.exit_code == 0, result.output
    data = xr.load_dataset(out)
    expected = flutter(theodorsen_case()).speed
    assert float(data["exact_theodorsen_speed"].values[0]) == pytest.approx(expected, rel=1e-13)


def test_unsteady_aero_models_expose_the_common_impedance():
    s, speed = 0.1 + 2.0j, 2.5
    for aero in (
        QuasiSteadyAerodynamics(mu=40.0, a=-0.4),
        UnsteadyAerodynamics(mu=40.0, a=-0.4),
        PetersAerodynamics(mu=40.0, a=-0.4),
    ):
        assert aero.time_domain is True
        z, dz = aero.impedance(s, speed)
        expected, slope = aero.loads(speed).impedance(s)
        assert np.array_equal(z, expected) and np.array_equal(dz, slope)
