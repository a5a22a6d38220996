"""Sub-step peak finding against closed forms."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aeroharvest.analysis.time.peaks import (
    hermite_quadrature_points,
    peaks,
    periods,
    troughs,
    upward_crossings,
)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(omega=st.floats(0.3, 3.0), phase=st.floats(0, 6.28), amplitude=st.floats(0.01, 100.0))
def test_peaks_of_a_sine_to_fourth_order_of_the_step(omega, phase, amplitude):
    dt = 0.1 / omega
    t = np.arange(0.0, 60.0 / omega, dt)
    x = amplitude * np.sin(omega * t + phase)
    dx = amplitude * omega * np.cos(omega * t + phase)
    found = peaks(t, x, dx)
    assert len(found) >= 8
    # (omega dt)^4 = 1e-4: the Hermite cubic is far better than the nearest sample (~ 5e-3)
    np.testing.assert_allclose(found.values, amplitude, rtol=2e-5)
    exact = (np.pi / 2 - phase) / omega + 2 * np.pi / omega * np.round(
        (found.times - (np.pi / 2 - phase) / omega) * omega / (2 * np.pi)
    )
    np.testing.assert_allclose(found.times, exact, atol=2e-4 / omega)
    np.testing.assert_allclose(periods(found.times), 2 * np.pi / omega, rtol=1e-5)
    np.testing.assert_allclose(troughs(t, x, dx).values, -amplitude, rtol=2e-5)


def test_upward_crossings_of_a_shifted_sine():
    t = np.linspace(0, 40, 401)
    x = 2.0 + np.sin(t)
    dx = np.cos(t)
    crossings = upward_crossings(t, x, dx, level=2.0)
    np.testing.assert_allclose(np.sin(crossings), 0.0, atol=1e-5)
    np.testing.assert_allclose(np.diff(crossings), 2 * np.pi, rtol=1e-6)


def test_hermite_quadrature_of_a_periodic_square():
    errors = []
    for n in (100, 200):
        t = np.linspace(0, 2 * np.pi, n + 1)
        h = t[1]
        y = np.column_stack([np.sin(t), np.cos(t)])
        dy = np.column_stack([np.cos(t), -np.sin(t)])
        weights, states = hermite_quadrature_points(t, y, dy)
        assert weights.sum() == pytest.approx(2 * np.pi, rel=1e-14)
        error = abs(weights @ states[:, 0] ** 2 - np.pi)
        # Hermite interpolation error <= h^4/384 max|x^(4)|; squaring doubles it; over 2 pi
        assert error < 2 * np.pi * 2 * h**4 / 384
        errors.append(error)
    assert errors[0] / errors[1] == pytest.approx(16, rel=0.05)
