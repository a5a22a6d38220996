"""What a time-domain command reports of the end of a run: the mean powers and the extrema over
its final window (a forced response's settled state, or a free cycle's).

The means are Gauss quadratures (four points a step) on the integrating method's own interpolant,
so a window's means carry the method's accuracy, not the sampling's; with a forcing, the window is
a whole number of its periods (the mean of a harmonic over part of a period is not its mean).
"""

from __future__ import annotations

import math

import numpy as np

from aeroharvest.analysis.time.peaks import gauss_points, peaks_of, troughs_of
from aeroharvest.analysis.time.power import forcing_power, quadrature_powers
from aeroharvest.analysis.time.simulate import TimeHistory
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
        window's two halves over the largest mean (small for a settled response). None for a run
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
    whole = _means(run, start, stop)
    halves = [_means(run, start, start + duration / 2), _means(run, start + duration / 2, stop)]
    largest = max(abs(v) for v in whole.values())
    change = max(abs(halves[0][k] - halves[1][k]) for k in whole) / largest if largest else 0.0
    inside = run.t >= start
    extrema = {}
    for i, label in enumerate(run.labels[: len(run.case.state_labels)]):  # the section's states
        highs = peaks_of(run, i, after=start).values
        lows = troughs_of(run, i, after=start).values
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


def _means(run: TimeHistory, first: float, last: float) -> dict[str, float]:
    """The mean powers over ``[first, last]``: Gauss points of every step, on the run's own
    interpolant."""
    inside = run.t[(run.t > first) & (run.t < last)]
    weights, times = gauss_points(np.concatenate([[first], inside, [last]]))
    states = run.interpolate(times)
    out = quadrature_powers(run.case, weights, states)
    if run.case.forcing is not None:
        out["P_forcing"] = forcing_power(run.case, run.speed, weights, states)
    return out
