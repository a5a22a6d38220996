"""What a time-domain command reports of the end of a run: the mean powers and the extrema over
its final window (a forced response's settled state, or a free cycle's).

The means are Gauss quadratures (four points a step) on the integrating method's own interpolant,
so a window's means carry the method's accuracy, not the sampling's; with a forcing, the window is
a whole number of its periods (the mean of a harmonic over part of a period is not its mean). For
the methods without a continuous extension of their own (RK4, RKF45) the interpolant is the cubic
Hermite one, its slopes ``f(y)`` at the window's samples evaluated by NumPy: a run's summary
compiles no kernel beyond the run's own.
"""

from __future__ import annotations

import math

import numpy as np

from aeroharvest.analysis.time.peaks import (
    gauss_points,
    hermite_quadrature_points,
    peaks,
    peaks_of,
    troughs,
    troughs_of,
)
from aeroharvest.analysis.time.power import exact_window, forcing_power, quadrature_powers
from aeroharvest.analysis.time.simulate import TimeHistory
from aeroharvest.model import AeroelasticSystem
from aeroharvest.status import RunStatus
from aeroharvest.validation import check_range


def window_summary(run: TimeHistory, duration: float) -> dict | None:
    """Mean powers and extrema over the final ``duration`` of a completed run.

    Parameters
    ----------
    run : TimeHistory
        A simulated history (:func:`~aeroharvest.simulate`).
    duration : float
        The window, ``tau``: ``0 < duration <=`` the run's length. With a forcing, a window of a
        period or more is shortened to a whole number of its periods.

    Returns
    -------
    dict or None
        ``window``: ``[start, stop]``; ``window_means``: ``P_h``, ``P_alpha`` (and ``P_e``, the
        power into the load) of Eq. (4), with a forcing ``P_forcing`` (the mean power the forcing
        puts in); ``extrema``: ``min`` and ``max`` of every state of the section over the window,
        on the run's interpolant; ``window_change``: the largest difference of a mean between the
        window's two halves (with a forcing, its last two stretches of as many whole periods)
        over the largest mean (small for a settled response). None for a run
        that did not complete (its window is not a result).

    Raises
    ------
    ParameterError
        For a window that is not positive or is longer than the run.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> run = ah.simulate("seed-quasi-steady", speed=2.2, t_end=400.0)
    >>> summary = ah.window_summary(run, 100.0)
    >>> summary["window"], sorted(summary["window_means"])
    ([300.0, 400.0], ['P_alpha', 'P_e', 'P_h'])
    """
    stop = float(run.t[-1])
    duration = check_range(
        "window", duration, above=0.0, at_most=stop - float(run.t[0]), meaning="a time"
    )
    if run.status != RunStatus.COMPLETED:
        return None
    forcing = run.case.forcing
    if forcing is not None and duration >= forcing.period:
        duration = forcing.period * math.floor(duration / forcing.period * (1 + 1e-12))
    start = stop - duration
    window = _Window(run, start)
    whole = window.means(start, stop)
    half = duration / 2
    if forcing is not None and duration >= 2 * forcing.period:  # whole periods in each half too
        half = forcing.period * math.floor(duration / forcing.period / 2 + 1e-9)
    halves = [window.means(stop - 2 * half, stop - half), window.means(stop - half, stop)]
    largest = max(abs(v) for v in whole.values())
    change = max(abs(halves[0][k] - halves[1][k]) for k in whole) / largest if largest else 0.0
    inside = run.t >= start
    extrema = {}
    for i, label in enumerate(run.labels[: len(run.case.state_labels)]):  # the section's states
        highs, lows = window.extrema(i)
        extrema[label] = {
            "min": float(min(run.y[inside, i].min(), lows.min(initial=np.inf))),
            "max": float(max(run.y[inside, i].max(), highs.max(initial=-np.inf))),
        }
    return {
        "window": [start, stop],
        "window_means": whole,
        "extrema": extrema,
        "window_change": change,
    }


class _Window:
    """The end of a run from ``start`` on, on the run's interpolant (module docstring)."""

    def __init__(self, run: TimeHistory, start: float) -> None:
        self.run, self.start = run, start
        self.dense = run.trajectory.interpolant == "dense"
        if not self.dense:  # the samples from the one before start, with NumPy slopes
            first = max(int(np.searchsorted(run.t, start, side="right")) - 1, 0)
            self.t, self.y = run.t[first:], run.y[first:]
            field = AeroelasticSystem(run.case).driven_field(run.speed)
            self.dy = field(self.y)

    def means(self, first: float, last: float) -> dict[str, float]:
        """The mean powers over ``[first, last]``: Gauss points of every step."""
        run = self.run
        if self.dense:
            inside = run.t[(run.t > first) & (run.t < last)]
            weights, times = gauss_points(np.concatenate([[first], inside, [last]]))
            states = run.interpolate(times)
        else:
            t, y, dy = exact_window(run.case, run.speed, self.t, self.y, self.dy, first, last)
            weights, states = hermite_quadrature_points(t, y, dy)
        out = quadrature_powers(run.case, weights, states)
        if run.case.forcing is not None:
            out["P_forcing"] = forcing_power(run.case, run.speed, weights, states)
        return out

    def extrema(self, index: int) -> tuple[np.ndarray, np.ndarray]:
        """The values of the local maxima and minima of one state from ``start`` on."""
        if self.dense:
            run = self.run
            highs = peaks_of(run, index, after=self.start).values
            return highs, troughs_of(run, index, after=self.start).values
        x, dx = self.y[:, index], self.dy[:, index]
        high, low = peaks(self.t, x, dx), troughs(self.t, x, dx)
        return high.values[high.times >= self.start], low.values[low.times >= self.start]
