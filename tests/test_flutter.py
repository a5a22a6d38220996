"""Linear flutter: the defining property, published values, the electrical limits."""

import dataclasses

import numpy as np
import pytest

from aeroharvest import FlutterSettings, Harvester, flutter, linear_flutter
from aeroharvest.analysis.linear.dispatch import eigenvalue_sweep

from .conftest import without_harvester
from .independent.cases import flutter_table
from .independent.model import Section
from .independent.results import stored_preset_flutter
from .reference import REFERENCE


@pytest.mark.parametrize("name", ["seed-quasi-steady", "seed-unsteady", "lee-price-wong-1999"])
def test_critical_real_part_is_zero_at_the_flutter_speed(name):
    result = flutter(name)
    assert result.status == "flutter"
    # Plain eig of the state matrix at the reported speed, not the refinement's own function.
    from aeroharvest import AeroelasticSystem

    values = np.linalg.eigvals(AeroelasticSystem(result.case).state_matrix(result.speed))
    critical = values[np.argmin(np.abs(values - 1j * result.frequency))]
    assert abs(critical.real) < 1e-9
    assert abs(critical.imag - result.frequency) < 1e-9
    # and it is the only crossing: just below, every mode is stable; just above, one is not.
    below = np.linalg.eigvals(
        AeroelasticSystem(result.case).state_matrix(result.speed * (1 - 1e-6))
    )
    above = np.linalg.eigvals(
        AeroelasticSystem(result.case).state_matrix(result.speed * (1 + 1e-6))
    )
    assert below.real.max() < 0 < above.real.max()


def test_lee_price_wong_1999_published_flutter_speed():
    # Lee, Price & Wong (1999), Prog. Aerosp. Sci. 35: U*/(b omega_alpha) = 6.2851 for
    # mu = 100, a = -0.5, x_alpha = 0.25, r_alpha = 0.5, omega_h/omega_alpha = 0.2 (model.md Sec. 4).
    published = REFERENCE["lee-price-wong-1999"]
    result = flutter(published["case"])
    gamma = result.case.structure.gamma
    assert result.speed / gamma == pytest.approx(published["value"], abs=published["abs"])


def test_short_circuit_limit_gives_the_2dof_flutter_speed(seed_qs):
    bare = flutter(without_harvester(seed_qs))
    for lam in (1e-6, 1e-4):
        shorted = flutter(
            dataclasses.replace(
                seed_qs,
                harvester=Harvester(
                    kappa=seed_qs.harvester.kappa, lam=lam, eta=seed_qs.harvester.eta
                ),
            )
        )
        assert shorted.speed == pytest.approx(bare.speed, rel=1e-10)
        assert shorted.frequency == pytest.approx(bare.frequency, rel=1e-10)


@pytest.mark.parametrize("fixture", ["seed_qs", "seed_unsteady"])
def test_open_circuit_limit_is_the_2dof_with_stiffened_plunge(fixture, request):
    # lambda -> infinity adds kappa^2/eta to the plunge stiffness. Rescaling time by
    # s = sqrt(1 + kappa^2/eta) maps that to a 2-DOF section with zeta/s, gamma/s and U/s:
    # so U_open = s * U_flutter(2-DOF with zeta_h/s, zeta_alpha/s, gamma/s).
    case = request.getfixturevalue(fixture)
    h = case.harvester
    scale = np.sqrt(1.0 + h.kappa**2 / h.eta)
    st = case.structure
    rescaled = dataclasses.replace(
        without_harvester(case),
        structure=dataclasses.replace(
            st, zeta_h=st.zeta_h / scale, zeta_alpha=st.zeta_alpha / scale, gamma=st.gamma / scale
        ),
    )
    expected = flutter(rescaled)

    def at(lam):
        return flutter(
            dataclasses.replace(case, harvester=Harvester(kappa=h.kappa, lam=lam, eta=h.eta))
        )

    # At finite lambda the circuit leaves a damping of relative size 1/(eta lambda omega): the
    # flutter speed approaches the open-circuit one as 1/lambda (1.7e-8 relative at 1e15).
    errors = [at(lam).speed - scale * expected.speed for lam in (1e15, 1e17, 1e19)]
    assert abs(errors[0]) < 1e-7 * expected.speed
    assert errors[0] / errors[1] == pytest.approx(100.0, rel=1e-3)
    assert abs(errors[2]) < 1e-11 * expected.speed
    assert at(1e19).frequency == pytest.approx(scale * expected.frequency, rel=1e-11)


def test_flutter_speed_is_smooth_across_the_load_resistance(seed_qs):
    lams = np.logspace(-6, 15, 43)
    speeds = np.array(
        [
            flutter(
                dataclasses.replace(
                    seed_qs,
                    harvester=Harvester(
                        kappa=seed_qs.harvester.kappa, lam=lam, eta=seed_qs.harvester.eta
                    ),
                )
            ).speed
            for lam in lams
        ]
    )
    assert np.all(np.isfinite(speeds))
    # One hump: rising from the short-circuit value, falling to the open-circuit one, with its
    # peak where the circuit's time constant matches the flutter frequency, eta lambda omega ~ 1.
    peak = int(np.argmax(speeds))
    assert np.all(np.diff(speeds[: peak + 1]) >= -1e-12)
    assert np.all(np.diff(speeds[peak:]) <= 1e-12)
    omega = flutter(seed_qs).frequency
    assert 1 / 3 < lams[peak] * seed_qs.harvester.eta * omega < 3


def test_harvester_raises_the_flutter_speed(seed_qs, seed_unsteady):
    for case in (seed_qs, seed_unsteady):
        assert flutter(case).speed > flutter(without_harvester(case)).speed


def test_the_nonlinear_sections_linearisation_is_the_independent_linear_model(seed_qs):
    # delta h^3 has no linear part: the Jacobian of aeroharvest's nonlinear right-hand side at the
    # origin (central differences, the cubic's share O(eps^2)) is the independent A(U), and its
    # Hopf point is the independent crossing of the linear section's eigenvalues.
    from aeroharvest import AeroelasticSystem, hopf

    independent = Section.from_dict(seed_qs.to_dict())
    stored = stored_preset_flutter("seed-quasi-steady")
    field = AeroelasticSystem(seed_qs).vector_field(stored["speed"])
    scale = np.array([1.0, 1.0, 1.0, 1.0, 1e3])  # v is 1e3 times h on the cycle
    eps = 1e-6 * scale
    jacobian = np.column_stack(
        [(field(e) - field(-e)) / (2 * e[j]) for j, e in enumerate(np.diag(eps))]
    )
    reference = independent.state_matrix(stored["speed"])
    assert np.max(np.abs(jacobian - reference) * scale[None, :]) < 1e-8 * np.abs(reference).max()
    values = np.linalg.eigvals(jacobian)
    critical = values[np.argmin(np.abs(values - 1j * stored["frequency"]))]
    assert abs(critical.real) < 1e-8
    point = hopf(seed_qs)
    assert point.value == pytest.approx(stored["speed"], rel=1e-13)
    assert flutter(seed_qs).speed == pytest.approx(stored["speed"], rel=1e-13)


def test_no_flutter_in_range_is_a_status_not_an_error(seed_qs):
    result = linear_flutter(seed_qs, FlutterSettings(max_speed=1.0))
    assert result.status == "stable" and result.speed is None
    assert "max_speed" in result.message


def test_eigenvalue_sweep_tracks_modes_continuously(seed_qs):
    sweep = eigenvalue_sweep(seed_qs, np.linspace(0.05, 2.4, 200))
    assert sweep.eigenvalues.shape == (200, 5)
    # each row is the whole spectrum, permuted
    raw = np.sort_complex(
        np.linalg.eigvals(
            __import__("aeroharvest").AeroelasticSystem(seed_qs).state_matrix(sweep.speeds[-1])
        )
    )
    np.testing.assert_allclose(np.sort_complex(sweep.eigenvalues[-1]), raw, atol=1e-12)
    # the flutter mode (highest frequency) is followed without jumps; the slower pair meets the
    # real axis near U = 2.06 (a square-root branch point), so no such bound holds for it
    flutter_mode = int(np.argmax(sweep.frequency[0]))
    assert np.abs(np.diff(sweep.eigenvalues[:, flutter_mode])).max() < 1e-2
    assert sweep.growth_rate[0, flutter_mode] < 0 < sweep.growth_rate[-1, flutter_mode]
    data = sweep.to_xarray()
    assert set(data.data_vars) == {"growth_rate", "frequency", "damping_ratio"}


# Linear flutter speeds and frequencies of the independent implementation committed in
# tests/independent/ (model.py, written from model.md and the paper alone): the values are in
# reference_values.toml (the docs' Validation table is generated from it), and
# tests/test_independent.py recomputes each one with the committed code in every run.
INDEPENDENT_FLUTTER = REFERENCE["independent-flutter"]


def _case_id(entry):
    harvester = entry.get("harvester")
    lam = f"-lam{harvester['lam']:g}" if harvester else "-2dof"
    return f"{entry.get('preset', entry['model'])}-mu{entry['mu']:.4g}-a{entry['a']:.3g}{lam}"


@pytest.mark.parametrize("expected", INDEPENDENT_FLUTTER["cases"], ids=_case_id)
def test_flutter_against_an_independent_implementation(expected):
    from aeroharvest import case_from_table, load_case

    table = flutter_table(expected, INDEPENDENT_FLUTTER["structure"])
    cases = [case_from_table(table)]
    if "preset" in expected:  # and the preset itself, by its name
        preset = load_case(expected["preset"])
        cases.append(preset if "harvester" in expected else without_harvester(preset))
    rel = INDEPENDENT_FLUTTER["rel"]
    for case in cases:
        result = flutter(case, FlutterSettings(max_speed=expected.get("scan", 10.0)))
        assert result.status == "flutter"
        assert result.speed == pytest.approx(expected["speed"], rel=rel)
        assert result.frequency == pytest.approx(expected["frequency"], rel=rel)


from hypothesis import HealthCheck, assume, event, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@st.composite
def random_cases(draw):
    from aeroharvest import Case, QuasiSteadyAerodynamics, Structure, UnsteadyAerodynamics

    beta = draw(st.floats(1.0, 5.0))
    r_alpha = draw(st.floats(0.3, 0.8))
    x_alpha = draw(st.floats(0.0, 0.9)) * np.sqrt(beta) * r_alpha
    structure = Structure(
        beta=beta,
        x_alpha=x_alpha,
        r_alpha=r_alpha,
        gamma=draw(st.floats(0.3, 3.0)),
        zeta_h=draw(st.floats(0.0, 0.2)),
        zeta_alpha=draw(st.floats(0.0, 0.2)),
    )
    model = draw(st.sampled_from([QuasiSteadyAerodynamics, UnsteadyAerodynamics]))
    aero = model(mu=draw(st.floats(10.0, 200.0)), a=draw(st.floats(-0.6, 0.2)))
    harvester = None
    if draw(st.booleans()):
        harvester = Harvester(
            kappa=draw(st.floats(0.0, 2e-5)),
            lam=10 ** draw(st.floats(6.0, 12.0)),
            eta=10 ** draw(st.floats(-9.0, -8.0)),
        )
    return Case(structure=structure, aero=aero, harvester=harvester)


@settings(
    max_examples=40, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)
@given(case=random_cases())
def test_flutter_of_random_cases_is_the_first_crossing_found_by_a_dense_scan(case):
    # The scan and the root are the independent implementation's (tests/independent/model.py):
    # its A(U) by plain eig on a dense grid, its det Z(i omega, U) = 0 by Newton.
    result = flutter(case, FlutterSettings(max_speed=60.0))
    independent = Section.from_dict(case.to_dict())

    def growth(u):
        values = np.linalg.eigvals(
            np.array([independent.state_matrix(v) for v in np.atleast_1d(u)])
        )
        oscillatory = np.where(np.abs(values.imag) > 1e-9, values.real, -np.inf)
        return oscillatory.max(axis=-1)

    top = result.speed if result.status == "flutter" else 60.0
    dense = np.linspace(1e-3, top * (1 - 1e-7), 600)
    assume(result.status != "unstable-at-start")
    # no earlier crossing (harvesters here keep eta lambda >= 1e-3, where plain eig is accurate
    # enough for the sign)
    assert np.all(growth(dense) < 1e-9)
    if result.status == "flutter":
        assert abs(result.critical_real_part) < 1e-9
        assert growth(result.speed * (1 + 1e-6))[0] > 0
        speed, frequency = independent.flutter_by_impedance(result.speed, result.frequency)
        assert result.speed == pytest.approx(speed, rel=1e-12)
        assert result.frequency == pytest.approx(frequency, rel=1e-12)


# An independent reference for the batch: every eigenvalue from QZ on a well-scaled pencil, on a
# dense grid, and the first up-crossing of the largest oscillatory growth rate refined by brentq.
# Neither the Hurwitz scan nor det Z nor shift-and-invert is involved. The pencil is (S T A T^-1, S):
# T measures the voltage in units of 1/sqrt(eta) (the coupling entries kappa/eta and kappa become
# both about kappa/sqrt(eta)), S divides the voltage row by 1/(eta lambda) where that is above 1
# (the fast pole). Plain QZ on A loses up to 4e-10 of the flutter speed at kappa^2/eta ~ 0.3.
def _reference_flutter(case, min_speed, max_speed):
    import scipy.linalg
    from scipy.optimize import brentq

    from aeroharvest import AeroelasticSystem

    system = AeroelasticSystem(case)
    a0, a1, a2 = system.state_matrix_coefficients()
    unit = np.ones(system.size)  # T = diag(1 / unit)
    scale = np.ones(system.size)
    if case.harvester is not None:
        v = system.index("v")
        unit[v] = 1.0 / np.sqrt(case.harvester.eta)
        scale[v] = min(1.0, case.harvester.eta * case.harvester.lam)
    a0, a1, a2 = (a / unit[:, None] * unit[None, :] for a in (a0, a1, a2))

    def growth(u):
        values = scipy.linalg.eigvals(scale[:, None] * (a0 + u * a1 + u * u * a2), np.diag(scale))
        values = values[np.isfinite(values)]
        return np.max(np.where(np.abs(values.imag) > 1e-9, values.real, -np.inf))

    low = np.linspace(min_speed, 1.0, 60) if min_speed < 1.0 else []
    speeds = np.unique(np.concatenate([low, np.geomspace(max(1.0, min_speed), max_speed, 400)]))
    rates = np.array([growth(u) for u in speeds])
    if rates[0] >= 0:
        return "unstable-at-start", None
    up = np.nonzero((rates[:-1] < 0) & (rates[1:] >= 0))[0]
    if up.size == 0:
        return "stable", None
    k = up[0]
    return "flutter", brentq(growth, speeds[k], speeds[k + 1], xtol=1e-300, rtol=1e-15)


@st.composite
def harvester_cases(draw):
    from aeroharvest import Case, QuasiSteadyAerodynamics, Structure, UnsteadyAerodynamics

    beta = draw(st.floats(1.0, 5.0))
    r_alpha = draw(st.floats(0.3, 0.8))
    structure = Structure(
        beta=beta,
        x_alpha=draw(st.floats(0.0, 0.9)) * np.sqrt(beta) * r_alpha,
        r_alpha=r_alpha,
        gamma=draw(st.floats(0.3, 3.0)),
        zeta_h=draw(st.floats(0.0, 0.2)),
        zeta_alpha=draw(st.floats(0.0, 0.2)),
    )
    model = draw(st.sampled_from([QuasiSteadyAerodynamics, UnsteadyAerodynamics]))
    aero = model(mu=draw(st.floats(10.0, 200.0)), a=draw(st.floats(-0.6, 0.2)))
    # the electrical extremes on their own, and everything between
    lam = draw(st.one_of(st.sampled_from([1e-6, 1e15]), st.floats(-6.0, 15.0).map(lambda x: 10**x)))
    harvester = Harvester(
        kappa=draw(st.floats(0.0, 2e-5)), lam=lam, eta=10 ** draw(st.floats(-9.0, -8.0))
    )
    return Case(structure=structure, aero=aero, harvester=harvester)


@settings(
    max_examples=60, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)
@given(
    cases=st.lists(harvester_cases(), min_size=1, max_size=4),
    min_speed=st.sampled_from([1e-3, 3.0]),
)
def test_flutter_batch_of_random_cases_matches_an_independent_scan_and_brentq(cases, min_speed):
    from aeroharvest.analysis.linear.dispatch import linear_flutter_batch

    max_speed = 40.0
    results = linear_flutter_batch(cases, FlutterSettings(min_speed=min_speed, max_speed=max_speed))
    for case, result in zip(cases, results, strict=True):
        status, speed = _reference_flutter(case, min_speed, max_speed)
        lam = case.harvester.lam
        extreme = "lam=1e-6" if lam == 1e-6 else "lam=1e15" if lam == 1e15 else "lam between"
        event(f"{type(case.aero).__name__}, {extreme}: {status}")
        assert result.status == status, (case, result.message)
        if status == "flutter":
            assert result.speed == pytest.approx(speed, rel=1e-10)
            assert abs(result.critical_real_part) < 1e-11


@pytest.mark.parametrize("preset", ["seed-quasi-steady", "seed-unsteady"])
def test_when_newton_fails_bisection_finds_the_same_hopf_point(preset, monkeypatch):
    # Newton on det Z reporting failure for every case sends the bracket to the fallback, brentq
    # on the polished growth rate: the same point, against the independent implementation.
    from aeroharvest.analysis.linear import state_space as stability

    calls = []
    real = stability._bisect_hopf

    def counted(*args):
        calls.append(args)
        return real(*args)

    def failing(stack, speed, omega, rtol, iterations=40):
        return speed, omega, np.zeros(len(speed), dtype=bool)

    monkeypatch.setattr(stability, "_newton_hopf", failing)
    monkeypatch.setattr(stability, "_bisect_hopf", counted)
    result = flutter(preset)
    assert len(calls) == 1 and result.status == "flutter"
    expected = stored_preset_flutter(preset)
    assert result.speed == pytest.approx(expected["speed"], rel=1e-13)
    assert result.frequency == pytest.approx(expected["frequency"], rel=1e-13)
    assert abs(result.critical_real_part) < 1e-12
