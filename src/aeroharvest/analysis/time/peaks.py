"""Peaks, troughs, zero crossings and periods of a sampled signal, to sub-step accuracy.

Between two samples the signal is the cubic Hermite interpolant of its values and derivatives (the
integrators keep ``f(y)`` at every sample), fourth-order accurate in the step. A peak is where the
interpolant's slope falls through zero; its time and value come from that cubic, not from the
nearest sample.

A run of a method with a continuous extension of its own (DOP853, Tsit5) takes steps far longer
than a cubic bridges at its accuracy: :func:`peaks_of` and :func:`troughs_of` find the extrema of a
run on the run's own interpolant (:meth:`aeroharvest.integrators.Trajectory.interpolate`), and on
the cubic Hermite one, exactly as :func:`peaks` does, for the others.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from aeroharvest.integrators import Trajectory

if TYPE_CHECKING:
    from aeroharvest.analysis.time.simulate import TimeHistory


def hermite(t0, t1, x0, x1, m0, m1, t):
    """Cubic Hermite interpolant on ``[t0, t1]`` evaluated at ``t`` (arrays broadcast)."""
    h = t1 - t0
    s = (t - t0) / h
    s2, s3 = s * s, s * s * s
    return (
        (2 * s3 - 3 * s2 + 1) * x0
        + (s3 - 2 * s2 + s) * h * m0
        + (-2 * s3 + 3 * s2) * x1
        + (s3 - s2) * h * m1
    )


def hermite_slope(t0, t1, x0, x1, m0, m1, t):
    """Derivative in ``t`` of :func:`hermite`."""
    h = t1 - t0
    s = (t - t0) / h
    return (
        (6 * s * s - 6 * s) * x0 / h
        + (3 * s * s - 4 * s + 1) * m0
        + (-6 * s * s + 6 * s) * x1 / h
        + (3 * s * s - 2 * s) * m1
    )


@dataclass(frozen=True, eq=False)
class Extrema:
    """Times and values of the peaks (or troughs) of a signal."""

    times: np.ndarray
    values: np.ndarray

    def __len__(self) -> int:
        return len(self.times)


def _stationary_points(t, x, dx, *, maxima: bool) -> Extrema:
    t, x, dx = (np.asarray(a, dtype=float) for a in (t, x, dx))
    if maxima:
        k = np.nonzero((dx[:-1] > 0.0) & (dx[1:] <= 0.0))[0]
    else:
        k = np.nonzero((dx[:-1] < 0.0) & (dx[1:] >= 0.0))[0]
    if k.size == 0:
        return Extrema(np.empty(0), np.empty(0))
    t0, t1, x0, x1, m0, m1 = t[k], t[k + 1], x[k], x[k + 1], dx[k], dx[k + 1]
    h = t1 - t0
    # slope of the cubic in s = (t - t0)/h, times h: a s^2 + b s + c
    a = 6 * x0 + 3 * h * m0 - 6 * x1 + 3 * h * m1
    b = -6 * x0 - 4 * h * m0 + 6 * x1 - 2 * h * m1
    c = h * m0
    s = np.empty_like(a)
    linear = np.abs(a) <= 1e-14 * (np.abs(b) + np.abs(c))
    with np.errstate(divide="ignore", invalid="ignore"):  # a flat stretch (b = 0): its start
        s[linear] = np.where(b[linear] != 0.0, -c[linear] / b[linear], 0.0)
    q = ~linear
    disc = np.sqrt(np.maximum(b[q] ** 2 - 4 * a[q] * c[q], 0.0))
    # the root where the slope changes sign in the right direction
    r1 = (-b[q] - disc) / (2 * a[q])
    r2 = (-b[q] + disc) / (2 * a[q])
    slope_sign = -1.0 if maxima else 1.0
    d1 = 2 * a[q] * r1 + b[q]
    pick_first = (np.sign(d1) == slope_sign) & (r1 >= -1e-12) & (r1 <= 1 + 1e-12)
    s[q] = np.where(pick_first, r1, r2)
    s = np.clip(s, 0.0, 1.0)
    times = t0 + s * h
    return Extrema(times, hermite(t0, t1, x0, x1, m0, m1, times))


def peaks(t: np.ndarray, x: np.ndarray, dx: np.ndarray) -> Extrema:
    """Local maxima of ``x(t)``, to the accuracy of the cubic Hermite interpolant.

    Parameters
    ----------
    t, x, dx
        Sample times, values and slopes ``dx/dt`` (as a :class:`TimeHistory` carries them).

    Returns
    -------
    Extrema
        Times and values of every maximum, each inside the interval whose slopes change sign.
    """
    return _stationary_points(t, x, dx, maxima=True)


def troughs(t: np.ndarray, x: np.ndarray, dx: np.ndarray) -> Extrema:
    """Local minima of ``x(t)`` with slope ``dx``."""
    return _stationary_points(t, x, dx, maxima=False)


def _state_index(run: Trajectory | TimeHistory, state: int | str) -> int:
    if isinstance(state, str):
        labels = getattr(run, "labels", None)
        if labels is None or state not in labels:
            raise KeyError(f"no state {state!r}; states are {labels}")
        return labels.index(state)
    return int(state)


def _interpolated_extrema(
    run: Trajectory | TimeHistory, state: int | str, *, maxima: bool, after: float | None = None
) -> Extrema:
    trajectory = run if isinstance(run, Trajectory) else run.trajectory  # a TimeHistory's
    index = _state_index(run, state)
    t, x = trajectory.t, trajectory.y[:, index]
    dx = trajectory.derivative[:, index]
    first = 0 if after is None else int(np.searchsorted(t, after, side="left"))
    if trajectory.interpolant != "dense":
        return _stationary_points(t[first:], x[first:], dx[first:], maxima=maxima)
    if maxima:
        k = np.nonzero((dx[:-1] > 0.0) & (dx[1:] <= 0.0))[0]
    else:
        k = np.nonzero((dx[:-1] < 0.0) & (dx[1:] >= 0.0))[0]
    k = k[k >= first]
    if k.size == 0:
        return Extrema(np.empty(0), np.empty(0))
    # y_i(t_k + theta h) = y_k + sum_m q_m theta^(m+1): the slope in theta is h f_k > 0 (a peak)
    # at theta = 0 and h f_{k+1} <= 0 at 1. Newton on the slope, kept in the bracket by bisection.
    q = trajectory.dense_coefficients(k)[:, :, index]
    degree = q.shape[1]
    slope = q * np.arange(1, degree + 1)  # coefficients of theta^0 .. theta^(degree-1)
    curvature = slope[:, 1:] * np.arange(1, degree)
    rising = 1.0 if maxima else -1.0
    lo, hi = np.zeros(k.size), np.ones(k.size)
    m0, m1 = dx[k], dx[k + 1]
    theta = np.clip(m0 / np.where(m0 != m1, m0 - m1, 1.0), 0.0, 1.0)
    for _ in range(60):
        d = np.polynomial.polynomial.polyval(theta, slope.T, tensor=False)
        dd = np.polynomial.polynomial.polyval(theta, curvature.T, tensor=False)
        ahead = rising * d > 0.0
        lo = np.where(ahead, theta, lo)
        hi = np.where(ahead, hi, theta)
        newton = theta - d / np.where(dd != 0.0, dd, np.inf)
        inside = (newton > lo) & (newton < hi)
        new = np.where(inside, newton, 0.5 * (lo + hi))
        done = np.max(np.abs(new - theta)) <= 1e-15
        theta = new
        if done:
            break
    h = t[k + 1] - t[k]
    values = x[k] + theta * np.polynomial.polynomial.polyval(theta, q.T, tensor=False)
    return Extrema(t[k] + theta * h, values)


def peaks_of(
    run: Trajectory | TimeHistory, state: int | str, *, after: float | None = None
) -> Extrema:
    """Local maxima of one state of a run, on the run's own interpolant.

    Parameters
    ----------
    run
        An :class:`~aeroharvest.integrators.Trajectory` or a
        :class:`~aeroharvest.analysis.time.simulate.TimeHistory`.
    state
        The state's index, or its label (a TimeHistory's ``labels``).
    after
        Only the steps that start at or after this time (the samples from it on).

    Returns
    -------
    Extrema
        One maximum in every step where the state's slope falls from > 0 to <= 0 (as
        :func:`peaks`). With a method's continuous extension (DOP853: order 7, Tsit5: order 4) the
        maximum of that polynomial, found by safeguarded Newton iteration on its slope; for the
        others the cubic Hermite one, the same bits as :func:`peaks` on ``(t, y, f(y))``.
    """
    return _interpolated_extrema(run, state, maxima=True, after=after)


def troughs_of(
    run: Trajectory | TimeHistory, state: int | str, *, after: float | None = None
) -> Extrema:
    """Local minima of one state of a run, on the run's own interpolant (see :func:`peaks_of`)."""
    return _interpolated_extrema(run, state, maxima=False, after=after)


def upward_crossings(t, x, dx, level: float = 0.0) -> np.ndarray:
    """Times where ``x`` rises through ``level`` (Newton on the cubic, from the chord's root)."""
    t, x, dx = (np.asarray(a, dtype=float) for a in (t, x, dx))
    y = x - level
    k = np.nonzero((y[:-1] < 0.0) & (y[1:] >= 0.0))[0]
    t0, t1, y0, y1, m0, m1 = t[k], t[k + 1], y[k], y[k + 1], dx[k], dx[k + 1]
    times = t0 - y0 * (t1 - t0) / (y1 - y0)
    for _ in range(8):
        slope = hermite_slope(t0, t1, y0, y1, m0, m1, times)
        step = np.where(
            slope != 0,
            hermite(t0, t1, y0, y1, m0, m1, times) / np.where(slope != 0, slope, 1.0),
            0.0,
        )
        times = np.clip(times - step, t0, t1)
    return times


def periods(times: np.ndarray) -> np.ndarray:
    """Differences of successive event times (peaks or crossings)."""
    return np.diff(np.asarray(times, dtype=float))


def interpolate_state(t, y, dy, when: float) -> np.ndarray:
    """The whole state at time ``when`` by cubic Hermite interpolation between samples."""
    k = int(np.clip(np.searchsorted(t, when) - 1, 0, len(t) - 2))
    return hermite(t[k], t[k + 1], y[k], y[k + 1], dy[k], dy[k + 1], when)


_GAUSS_NODES, _GAUSS_WEIGHTS = np.polynomial.legendre.leggauss(4)


def gauss_points(t) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre weights and times, 4 per interval of ``t``: ``sum(weights * g(times))``
    integrates ``g`` over ``[t[0], t[-1]]`` (exactly for polynomials of degree 7 on each interval).
    """
    t = np.asarray(t, float)
    h = np.diff(t)
    times = t[:-1, None] + h[:, None] * (0.5 * (_GAUSS_NODES + 1.0))[None, :]
    weights = 0.5 * h[:, None] * _GAUSS_WEIGHTS[None, :]
    return weights.reshape(-1), times.reshape(-1)


def hermite_quadrature_points(t, y, dy):
    """Gauss-Legendre points (4 per interval) on the Hermite interpolant of every state.

    Returns ``(weights, states)``: ``sum(weights * g(states))`` integrates ``g(y(t))`` over
    ``[t[0], t[-1]]``, exactly for polynomial ``g`` of the interpolant up to degree 7 in time.
    """
    t = np.asarray(t, float)
    h = np.diff(t)
    s = 0.5 * (_GAUSS_NODES + 1.0)
    times = t[:-1, None] + h[:, None] * s[None, :]
    states = hermite(
        t[:-1, None, None],
        t[1:, None, None],
        y[:-1, None, :],
        y[1:, None, :],
        dy[:-1, None, :],
        dy[1:, None, :],
        times[:, :, None],
    )
    weights = 0.5 * h[:, None] * _GAUSS_WEIGHTS[None, :]
    return weights.reshape(-1), states.reshape(-1, y.shape[1])
