"""Windows and mean powers of a sampled solution against closed forms: a damped, uncoupled section
whose motion is known exactly."""

import numpy as np
from scipy.integrate import quad

from aeroharvest import Case, QuasiSteadyAerodynamics, Structure
from aeroharvest.analysis.time.power import exact_window, mean_powers

MU, BETA, R_ALPHA, GAMMA, ZETA_H, ZETA_ALPHA = 20.0, 2.0, 0.5, 0.7, 0.06, 0.01
CASE = Case(
    structure=Structure(
        beta=BETA, x_alpha=0.0, r_alpha=R_ALPHA, gamma=GAMMA, zeta_h=ZETA_H, zeta_alpha=ZETA_ALPHA
    ),
    aero=QuasiSteadyAerodynamics(mu=MU, a=0.0),
)


def _mode(mass, damping, stiffness, amplitude, t):
    """x = A e^(-s t) cos(w t) of m x'' + c x' + k x = 0, with x', x''."""
    s = damping / (2 * mass)
    w = np.sqrt(stiffness / mass - s * s)
    e, c, n = amplitude * np.exp(-s * t), np.cos(w * t), np.sin(w * t)
    x = e * c
    v = e * (-s * c - w * n)
    a = -(damping * v + stiffness * x) / mass
    return x, v, a


def _exact(t):
    """At U = 0 with x_alpha = 0 and a = 0 the apparent mass is (1/mu) diag(1, 1/8): plunge and
    pitch are two damped oscillators. States (h, alpha, h', alpha') and their rates."""
    t = np.asarray(t, dtype=float)
    h, h_dot, h_ddot = _mode(BETA + 1 / MU, ZETA_H, 1.0, 0.1, t)
    alpha, alpha_dot, alpha_ddot = _mode(
        R_ALPHA**2 + 1 / (8 * MU), ZETA_ALPHA, GAMMA**2 * R_ALPHA**2, 0.05, t
    )
    y = np.stack([h, alpha, h_dot, alpha_dot], axis=-1)
    dy = np.stack([h_dot, alpha_dot, h_ddot, alpha_ddot], axis=-1)
    return y, dy


def _window(dt):
    """The samples every ``dt`` of [0, 50] and the window from 0.3 of a step after t = 3 to 0.6
    of a step after t = 41 (the same places within their steps for every ``dt``)."""
    t = np.arange(0.0, 50.0 + dt / 2, dt)
    y, dy = _exact(t)
    start, stop = 3.0 + 0.3 * dt, 41.0 + 0.6 * dt
    return t, exact_window(CASE, 0.0, t, y, dy, start, stop)


def test_the_section_is_the_closed_form():
    from aeroharvest import AeroelasticSystem

    y, dy = _exact(np.linspace(0.0, 20.0, 7))
    field = AeroelasticSystem(CASE).vector_field(0.0)
    np.testing.assert_allclose(field(y), dy, rtol=1e-13, atol=1e-15)


def test_exact_window_ends_on_the_closed_form_to_fourth_order():
    errors = []
    for dt in (0.2, 0.1, 0.05):
        t, (times, states, rates) = _window(dt)
        start, stop = times[0], times[-1]
        assert (start, stop) == (3.0 + 0.3 * dt, 41.0 + 0.6 * dt)
        inside = (t > start) & (t < stop)
        np.testing.assert_array_equal(times[1:-1], t[inside])
        y, dy = _exact(times)
        np.testing.assert_array_equal(states[1:-1], y[1:-1])  # the samples are kept as they are
        ends = np.abs(states[[0, -1]] - y[[0, -1]]).max()
        slopes = np.abs(rates[[0, -1]] - dy[[0, -1]]).max()
        errors.append(max(ends, slopes))
    errors = np.array(errors)
    assert errors[-1] < 1e-7
    # Hermite interpolation: the error falls 16-fold per halving of the step
    np.testing.assert_allclose(errors[:-1] / errors[1:], 16.0, rtol=0.1)


def test_mean_powers_over_the_window_are_the_closed_form_integrals():
    errors = []
    for dt in (0.2, 0.1, 0.05):
        _, window = _window(dt)
        start, stop = window[0][0], window[0][-1]

        def mean(index, coefficient, start=start, stop=stop):
            value, _ = quad(lambda s: _exact(s)[0][index] ** 2, start, stop, limit=400, epsabs=0)
            return coefficient * value / (stop - start)

        expected = {"P_h": mean(2, ZETA_H), "P_alpha": mean(3, ZETA_ALPHA)}
        got = mean_powers(CASE, *window)
        assert set(got) == {"P_h", "P_alpha"}  # no harvester, no P_e
        errors.append(max(abs(got[k] / expected[k] - 1) for k in expected))
    errors = np.array(errors)
    assert errors[-1] < 1e-8
    assert np.all(errors[:-1] / errors[1:] > 12.0)  # fourth order in the step
