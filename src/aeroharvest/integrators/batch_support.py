"""What the generated batch kernels share besides their right-hand side: screening, peaks, reductions.

The batch kernels (:func:`aeroharvest.integrators.codegen.batch_source`) advance blocks of
trajectories held as structure-of-arrays ``Y[state, lane]``; these helpers work on such blocks and
know nothing of the vector field. Each reproduces, per lane, what the single-trajectory kernels and
:func:`aeroharvest.analysis.time.peaks.peaks` do, so that a batch gives the same bits.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from aeroharvest.integrators.kernels import NON_FINITE, OUT_OF_BOUNDS, SUCCESS

__all__ = [
    "SUCCESS",
    "copy_lanes",
    "finish_block",
    "hermite_peak",
    "reduce_window",
    "running_lanes",
    "screen_block",
    "start_block",
    "store_block",
    "track_peaks",
]

_helper = nb.njit(cache=True, fastmath=False, nogil=True)


@_helper
def copy_lanes(array, offset, width, out):
    """``out[i, j, t] = array[i, j, offset + t]`` for the ``width`` lanes of a lanes-last array
    (``out``'s lanes past ``width`` are left as they are)."""
    a, b, _ = array.shape
    for i in range(a):
        for j in range(b):
            for t in range(width):
                out[i, j, t] = array[i, j, offset + t]


@_helper
def start_block(y0s, offset, y):
    """The block's states (or slopes, sums) where a call starts: ``y[:, t] = y0s[:, offset + t]``."""
    n, width = y.shape
    for i in range(n):
        for t in range(width):
            y[i, t] = y0s[i, offset + t]


@_helper
def store_block(y, offset, out):
    """The block's states (or sums) kept for the next call: ``out[:, offset + t] = y[:, t]``."""
    n, width = y.shape
    for i in range(n):
        for t in range(width):
            out[i, offset + t] = y[i, t]


@_helper
def running_lanes(status, offset, width):
    """How many of the block's lanes are still running (their status is still ``SUCCESS``)."""
    running = 0
    for t in range(width):
        running += 1 if status[offset + t] == SUCCESS else 0
    return running


@_helper
def check_lane(y, t, bound):
    """Status of trajectory ``t``, exactly as :func:`kernels._check` decides it."""
    for j in range(y.shape[0]):
        v = y[j, t]
        if not np.isfinite(v):
            return NON_FINITE
        if abs(v) > bound[j]:
            return OUT_OF_BOUNDS
    return SUCCESS


@_helper
def count_suspects(y, limit):
    """How many entries fail ``|v| <= limit[j]`` (vectorisable; nan and inf fail too)."""
    n, width = y.shape
    count = 0
    for j in range(n):
        lj = limit[j]
        for t in range(width):
            count += 0 if abs(y[j, t]) <= lj else 1
    return count


@_helper
def screen_block(y, f, bound, limit, status, steps, final, offset, step):
    """Stop every trajectory of the block whose state left the finite range or its bound.

    A stopped trajectory keeps the state where it stopped in ``final`` and is zeroed in ``y`` and
    in its slope ``f`` (it then stays at the origin, harmlessly, while the others go on). Returns
    how many stopped.
    """
    if count_suspects(y, limit) == 0:
        return 0
    stopped = 0
    n, width = y.shape
    for t in range(width):
        if status[offset + t] != SUCCESS:
            continue
        code = check_lane(y, t, bound)
        if code != SUCCESS:
            status[offset + t] = code
            steps[offset + t] = step
            for j in range(n):
                final[j, offset + t] = y[j, t]
                y[j, t] = 0.0
                f[j, t] = 0.0
            stopped += 1
    return stopped


@_helper
def hermite_peak(t0, t1, x0, x1, m0, m1):
    """Time and value of the maximum of the cubic Hermite interpolant on ``[t0, t1]``.

    The scalar form of :func:`aeroharvest.analysis.time.peaks._stationary_points` (``maxima=True``) and
    :func:`~aeroharvest.analysis.time.peaks.hermite`, expression for expression, so that the results are
    the same bits.
    """
    h = t1 - t0
    # slope of the cubic in s = (t - t0)/h, times h: a s^2 + b s + c
    a = 6 * x0 + 3 * h * m0 - 6 * x1 + 3 * h * m1
    b = -6 * x0 - 4 * h * m0 + 6 * x1 - 2 * h * m1
    c = h * m0
    if abs(a) <= 1e-14 * (abs(b) + abs(c)):
        s = -c / b
    else:
        square = b * b - 4 * a * c
        if square < 0.0:  # as np.maximum(square, 0.0): nan stays nan
            square = 0.0
        disc = np.sqrt(square)
        r1 = (-b - disc) / (2 * a)
        r2 = (-b + disc) / (2 * a)
        d1 = 2 * a * r1 + b
        s = r1 if (d1 < 0.0 and r1 >= -1e-12 and r1 <= 1 + 1e-12) else r2
    if s < 0.0:
        s = 0.0
    elif s > 1.0:
        s = 1.0
    time = t0 + s * h
    # hermite(t0, t1, x0, x1, m0, m1, time)
    s = (time - t0) / h
    s2, s3 = s * s, s * s * s
    value = (
        (2 * s3 - 3 * s2 + 1) * x0
        + (s3 - 2 * s2 + s) * h * m0
        + (-2 * s3 + 3 * s2) * x1
        + (s3 - s2) * h * m1
    )
    return time, value


@_helper
def track_peaks(y, f, signal, x_old, m_old, t0, t1, status, offset, counts, times, values):
    """Record the peak of state ``signal`` in ``[t0, t1]`` for every running trajectory.

    ``x_old``, ``m_old`` hold the value and slope at ``t0`` and are moved on to those at ``t1``
    (``y``, ``f``). ``times[0]``, ``values[0]`` are the last peak and ``times[1]``, ``values[1]``
    the one before.
    """
    width = y.shape[1]
    # First only count the sign changes (a loop the compiler vectorises): most steps have none.
    falls = 0
    for t in range(width):
        falls += 1 if (m_old[t] > 0.0) & (f[signal, t] <= 0.0) else 0
    if falls > 0:
        for t in range(width):
            m0 = m_old[t]
            m1 = f[signal, t]
            # A stopped trajectory is zeroed: its slope can fall to 0 once more; that is no peak.
            if m0 > 0.0 and m1 <= 0.0 and status[offset + t] == SUCCESS:
                time, value = hermite_peak(t0, t1, x_old[t], y[signal, t], m0, m1)
                lane = offset + t
                times[1, lane] = times[0, lane]
                values[1, lane] = values[0, lane]
                times[0, lane] = time
                values[0, lane] = value
                counts[lane] += 1
    for t in range(width):
        x_old[t] = y[signal, t]
        m_old[t] = f[signal, t]


@_helper
def reduce_window(y, squares, peak):
    """Accumulate ``y^2`` and ``max |y|`` of every lane (a step inside the reduction window)."""
    n, width = y.shape
    for i in range(n):
        for t in range(width):
            v = y[i, t]
            squares[i, t] += v * v
            magnitude = abs(v)
            if magnitude > peak[i, t]:
                peak[i, t] = magnitude


@_helper
def finish_block(y, squares, peak, window, status, offset, final, max_abs, mean_square):
    """Write a block's final states and reductions (nan reductions for a stopped lane)."""
    n, width = y.shape
    for t in range(width):
        ok = status[offset + t] == SUCCESS
        for i in range(n):
            if ok:
                final[i, offset + t] = y[i, t]
                max_abs[i, offset + t] = peak[i, t]
                mean_square[i, offset + t] = squares[i, t] / window
            else:
                max_abs[i, offset + t] = np.nan
                mean_square[i, offset + t] = np.nan
