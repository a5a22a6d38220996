"""The assembled model: closed forms, consistency of A(U) with the reduced impedance."""

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aeroharvest import (
    AeroelasticSystem,
    Case,
    DimensionalSection,
    Harvester,
    QuasiSteadyAerodynamics,
    Structure,
    UnsteadyAerodynamics,
    eigenvalues,
)
from aeroharvest.analysis.linear.dispatch import divergence_speed

from .reference import REFERENCE


def _uncoupled(aero, beta=2.0, r_alpha=0.5, gamma=0.7):
    return Case(
        structure=Structure(beta=beta, x_alpha=0.0, r_alpha=r_alpha, gamma=gamma), aero=aero
    )


@pytest.mark.parametrize("model", [QuasiSteadyAerodynamics, UnsteadyAerodynamics])
def test_uncoupled_natural_frequencies_at_zero_speed(model):
    # x_alpha = 0 and a = 0: the apparent mass is diagonal, (1/mu) diag(1, 1/8).
    mu, beta, r_alpha, gamma = 20.0, 2.0, 0.5, 0.7
    case = _uncoupled(model(mu=mu, a=0.0), beta, r_alpha, gamma)
    values = eigenvalues(case, 0.0)
    freqs = np.sort(values.imag[values.imag > 1e-9])
    plunge = np.sqrt(1.0 / (beta + 1.0 / mu))
    pitch = np.sqrt(gamma**2 * r_alpha**2 / (r_alpha**2 + 1.0 / (8.0 * mu)))
    tolerance = REFERENCE["uncoupled-frequencies"]["rel"]
    np.testing.assert_allclose(freqs, np.sort([plunge, pitch]), rtol=tolerance)
    np.testing.assert_allclose(values.real[np.abs(values.imag) > 1e-9], 0.0, atol=tolerance)


def test_damped_plunge_decay_rate_closed_form():
    mu, beta, zeta = 30.0, 1.5, 0.08
    case = Case(
        structure=Structure(beta=beta, x_alpha=0.0, r_alpha=0.5, gamma=0.7, zeta_h=zeta),
        aero=QuasiSteadyAerodynamics(mu=mu, a=0.0),
    )
    m = beta + 1.0 / mu
    expected = complex(-zeta / (2 * m), np.sqrt(1.0 / m - (zeta / (2 * m)) ** 2))
    values = eigenvalues(case, 0.0)
    assert np.min(np.abs(values - expected)) < REFERENCE["damped-plunge"]["abs"]


@pytest.mark.parametrize(
    "model,a", [(QuasiSteadyAerodynamics, -0.25), (UnsteadyAerodynamics, -0.4)]
)
def test_divergence_speed_closed_form(model, a):
    # Static: det(K_s + K_a(U)) = gamma^2 r^2 - 2 (a + 1/2) U^2 / mu for c = 2b.
    structure = Structure(beta=2.594, x_alpha=0.25, r_alpha=0.5467, gamma=0.509)
    mu = 40.0
    case = Case(structure=structure, aero=model(mu=mu, a=a))
    expected = structure.gamma * structure.r_alpha * np.sqrt(mu / (2.0 * (a + 0.5)))
    assert divergence_speed(case) == pytest.approx(
        expected, rel=REFERENCE["divergence-closed-form"]["rel"]
    )


@pytest.mark.parametrize("fixture", ["seed_qs", "seed_unsteady"])
@pytest.mark.parametrize("speed", [0.3, 1.7, 2.6])
def test_eigenvalues_are_roots_of_the_reduced_characteristic(fixture, speed, request):
    case = request.getfixturevalue(fixture)
    system = AeroelasticSystem(case)
    values = np.linalg.eigvals(system.state_matrix(speed))
    # The section's four modes are simple roots of det Z (|det Z / det Z'| is the distance to
    # the root); the internal states' eigenvalues (lag, voltage) are not.
    distance = []
    for s in values:
        value, slope = system.characteristic(s, speed)
        distance.append(abs(value / slope))
    distance = np.sort(distance)
    assert np.all(distance[:4] < 1e-12)


def test_state_matrix_is_exactly_quadratic_in_speed(seed_unsteady):
    system = AeroelasticSystem(seed_unsteady)
    speeds = np.array([0.0, 0.7, 2.3, 11.0])
    stacked = system.state_matrices(speeds)
    for k, u in enumerate(speeds):
        np.testing.assert_allclose(stacked[k], system.state_matrix(u), rtol=1e-12, atol=1e-12)


def test_state_layout_named_once(seed_qs, seed_unsteady):
    assert seed_qs.state_labels == ("h", "alpha", "h_dot", "alpha_dot", "v")
    assert seed_unsteady.state_labels == ("h", "alpha", "h_dot", "alpha_dot", "x1", "x2", "v")


def test_dimensional_list_gives_the_seed_mass_ratio():
    section = DimensionalSection(rho=1.2754, b=0.76, m=92.53, omega_h=50.0, x_f=0.57, c=1.52)
    assert section.mu == pytest.approx(39.98, abs=5e-3)  # model.md Sec. 1
    assert section.a == pytest.approx(-0.25)
    assert section.quasi_steady().chord == pytest.approx(2.0)
    assert section.dimensional_speed(section.dimensionless_speed(20.0)) == pytest.approx(20.0)


def test_literal_chord_reading_is_selectable():
    from aeroharvest.presets import seed_quasi_steady_literal

    case = seed_quasi_steady_literal()
    assert case.aero.chord == 0.5
    assert "literal" in case.aero.reading


@settings(max_examples=25, deadline=None, derandomize=True)
@given(lam=st.floats(1e-3, 1e12), eta=st.floats(1e-10, 1e-6), speed=st.floats(0.1, 3.0))
def test_zero_coupling_reproduces_the_section_without_harvester(lam, eta, speed):
    from aeroharvest.presets import seed_quasi_steady

    base = seed_quasi_steady()
    coupled = dataclasses.replace(base, harvester=Harvester(kappa=0.0, lam=lam, eta=eta))
    bare = dataclasses.replace(base, harvester=None)
    system_c, system_b = AeroelasticSystem(coupled), AeroelasticSystem(bare)
    for s in (0.3j, 0.1 + 0.6j):
        np.testing.assert_allclose(
            system_c.impedance(s, speed)[0], system_b.impedance(s, speed)[0], rtol=1e-14, atol=1e-15
        )


@pytest.mark.parametrize("lam", [1e-6, 0.48e9, 1e15])
def test_generic_impedance_of_the_circuit_is_its_closed_form(lam):
    # Eliminating v from eta v' + v/lam + kappa h' = 0 adds kappa^2 lam s / (eta lam s + 1) to
    # the plunge stiffness (the module docstring of model/harvester.py).
    h = Harvester(kappa=5e-6, lam=lam, eta=3.66e-9)
    for s in (0.6j, 0.05 + 0.3j, 2.0):
        value, slope = h.loads().impedance(s)
        closed = h.kappa**2 * h.lam * s / (h.eta * h.lam * s + 1.0)
        closed_slope = h.kappa**2 * h.lam / (h.eta * h.lam * s + 1.0) ** 2
        np.testing.assert_allclose(value, [[closed, 0], [0, 0]], rtol=1e-12, atol=1e-300)
        np.testing.assert_allclose(slope, [[closed_slope, 0], [0, 0]], rtol=1e-9, atol=1e-300)


def test_stacked_harvester_loads_are_the_per_harvester_loads_bit_for_bit():
    harvesters = [
        Harvester(kappa=k, lam=lam, eta=eta)
        for k, lam, eta in [(5e-6, 0.48e9, 3.66e-9), (0.0, 1e-6, 1e-8), (2e-5, 1e15, 1e-9)]
    ]
    stacked = Harvester.stacked_loads(harvesters)
    for k, harvester in enumerate(harvesters):
        single = harvester.loads()
        for name in single.FIELDS:
            np.testing.assert_array_equal(getattr(stacked, name)[k], getattr(single, name))


@pytest.mark.parametrize("fixture", ["seed_qs", "seed_unsteady"])
@pytest.mark.parametrize("lam", [1e-6, 0.48e9, 1e15, None])
def test_pencil_determinant_is_det_m_times_the_characteristic_polynomial(fixture, lam, request):
    # det B(s, U) = det(M) det(sI - A(U)), through the Hurwitz kernel's coefficients and, for the
    # Hurwitz determinant, Orlando's formula (-1)^(n(n-1)/2) a_n^(n-1) prod_{i<j} (l_i + l_j).
    from aeroharvest.analysis.linear import hurwitz
    from aeroharvest.analysis.linear.eigenvalues import eigenvalues_of_stack
    from aeroharvest.model.impedance_stack import ImpedanceStack

    case = request.getfixturevalue(fixture)
    if lam is None:
        case = dataclasses.replace(case, harvester=None)
    else:
        case = dataclasses.replace(case, harvester=dataclasses.replace(case.harvester, lam=lam))
    pencil, leading = ImpedanceStack.from_cases([case]).pencil_coefficients()
    speeds = np.geomspace(1e-3, 200.0, 120)
    delta = hurwitz.hurwitz_determinants(pencil, leading, speeds)[0]
    values = eigenvalues_of_stack(AeroelasticSystem(case).state_matrices(speeds))
    n = values.shape[1]
    i, j = np.triu_indices(n, 1)
    orlando = (
        (-1) ** (n * (n - 1) // 2)
        * leading[0] ** (n - 1)
        * np.prod(values[:, i] + values[:, j], axis=1)
    )
    np.testing.assert_array_equal(np.sign(delta), np.sign(orlando.real))
    # away from its roots the value agrees too (near them both sides lose digits to cancellation)
    clear = np.abs(orlando.real) > 1e-3 * np.abs(orlando).max()
    np.testing.assert_allclose(delta[clear], orlando.real[clear], rtol=1e-6)
    assert hurwitz.degree_bound(pencil) >= 2


@pytest.mark.parametrize("fixture", ["seed_qs", "seed_unsteady"])
@pytest.mark.parametrize("harvester", [True, False])
def test_stacked_state_matrices_are_each_systems_bit_for_bit(fixture, harvester, request):
    from aeroharvest.model.impedance_stack import state_matrices

    base = request.getfixturevalue(fixture)
    cases, speeds = [], []
    for kappa, lam in [(2e-6, 1e-6), (8e-6, 0.48e9), (1e-5, 1e15)]:
        h = dataclasses.replace(base.harvester, kappa=kappa, lam=lam) if harvester else None
        for speed in (0.0, 1.3, 2.1, 2.1, 40.0):  # a repeated pair too
            cases.append(dataclasses.replace(base, harvester=h))
            speeds.append(speed)
    expected = [AeroelasticSystem(c).state_matrix(u) for c, u in zip(cases, speeds, strict=True)]
    np.testing.assert_array_equal(state_matrices(cases, speeds), np.array(expected))
