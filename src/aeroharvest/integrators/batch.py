"""Many trajectories of ``y' = A y + g (y_k)^3`` at once: compiled RK4 with per-trajectory reductions.

Parameter sweeps (a grid of coupling, load resistance and speed) integrate thousands of small
systems that differ only in ``A`` and ``g``. Stepping them one by one pays the per-step overhead of
a 5x5 system thousands of times; here they advance together in a structure-of-arrays layout
(``state[i, trajectory]``) so that the innermost loop runs over trajectories, contiguous in memory
and vectorised by the compiler, and blocks of trajectories are spread over the cores with
``prange``.

Nothing but reductions is kept: the final state, and over the last ``window`` steps the largest
``|y_i|`` and the time mean of ``y_i^2``. The latter gives the mean powers of Eq. (4) without storing
a time history, e.g. ``P_h = zeta_h <h_dot^2>``, ``P_alpha = zeta_alpha <alpha_dot^2>`` (with the
case's scaling) and ``P_e = <v^2> / lambda``.

Optionally the peaks (local maxima) of one state are tracked over the whole run, again without a
history: each step's interval ``[t_j, t_{j+1}]`` is searched exactly as
:func:`aeroharvest.analysis.peaks.peaks` searches it (the slope ``f(y)_signal`` falls from > 0 to
<= 0; time and value from the cubic Hermite interpolant), and the number of peaks and the last two
of them are kept. That is what comparing successive peak amplitudes (the nonlinear flutter search)
needs.

The arithmetic per trajectory is, operation for operation, that of
:func:`aeroharvest.integrators.kernels.integrate_fixed` with the RK4 tableau, so each trajectory of a
batch reproduces the single-trajectory run (bit for bit on the same machine).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np

from aeroharvest.integrators.kernels import NON_FINITE, OUT_OF_BOUNDS, STATUS_MESSAGES, SUCCESS
from aeroharvest.validation import ParameterError, check_range

#: Trajectories per block: a block's work arrays (about ``(n^2 + 8 n) * BLOCK`` doubles) stay in L1.
BLOCK = 64

_helper = nb.njit(cache=True, fastmath=False, nogil=True)

# The largest finite double: ``|v| <= min(bound, _HUGE)`` fails for inf and nan as well.
_HUGE = float(np.finfo(np.float64).max)


@_helper
def _rhs_block(matrix, cubic, index, x, out, cube):
    """``out[:, t] = A_t x[:, t] + g_t x[index, t]^3`` for every trajectory ``t`` of a block.

    Same order of operations as :func:`kernels.rhs` (cubic term first, then ``j = 0..n-1``), with
    the loop over trajectories innermost.
    """
    n, width = x.shape
    for t in range(width):
        yk = x[index, t]
        cube[t] = yk * yk * yk
    for i in range(n):
        for t in range(width):
            out[i, t] = cubic[i, t] * cube[t]
        for j in range(n):
            for t in range(width):
                out[i, t] += matrix[i, j, t] * x[j, t]


@_helper
def _stage_block(y, k, factor, dt, out):
    """``out = y + dt * (factor * k)`` (the RK4 tableau's single non-zero entry per stage row)."""
    n, width = y.shape
    for i in range(n):
        for t in range(width):
            out[i, t] = y[i, t] + dt * (factor * k[i, t])


@_helper
def _check_lane(y, t, bound):
    """Status of trajectory ``t``, exactly as :func:`kernels._check` decides it."""
    for j in range(y.shape[0]):
        v = y[j, t]
        if not np.isfinite(v):
            return NON_FINITE
        if abs(v) > bound[j]:
            return OUT_OF_BOUNDS
    return SUCCESS


@_helper
def _count_suspects(y, limit):
    """How many entries fail ``|v| <= limit[j]`` (vectorisable; nan and inf fail too)."""
    n, width = y.shape
    count = 0
    for j in range(n):
        lj = limit[j]
        for t in range(width):
            count += 0 if abs(y[j, t]) <= lj else 1
    return count


@_helper
def _screen_block(y, f, bound, limit, status, steps, final, offset, step):
    """Stop every trajectory of the block whose state left the finite range or its bound.

    A stopped trajectory keeps the state where it stopped in ``final`` and is zeroed in ``y`` and
    in its slope ``f`` (it then stays at the origin, harmlessly, while the others go on). Returns
    how many stopped.
    """
    if _count_suspects(y, limit) == 0:
        return 0
    stopped = 0
    n, width = y.shape
    for t in range(width):
        if status[offset + t] != SUCCESS:
            continue
        code = _check_lane(y, t, bound)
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
def _hermite_peak(t0, t1, x0, x1, m0, m1):
    """Time and value of the maximum of the cubic Hermite interpolant on ``[t0, t1]``.

    The scalar form of :func:`aeroharvest.analysis.peaks._stationary_points` (``maxima=True``) and
    :func:`~aeroharvest.analysis.peaks.hermite`, expression for expression, so that the results are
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
def _track_peaks(y, f, signal, x_old, m_old, t0, t1, status, offset, counts, times, values):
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
                time, value = _hermite_peak(t0, t1, x_old[t], y[signal, t], m0, m1)
                lane = offset + t
                times[1, lane] = times[0, lane]
                values[1, lane] = values[0, lane]
                times[0, lane] = time
                values[0, lane] = value
                counts[lane] += 1
    for t in range(width):
        x_old[t] = y[signal, t]
        m_old[t] = f[signal, t]


@nb.njit(cache=True, parallel=True, fastmath=False)
def advance_batch(matrices, cubics, index, y0s, dt, n_steps, window, bound, block, signal=-1):
    """RK4 on every trajectory of a batch, in structure-of-arrays layout; keeps reductions only.

    Parameters
    ----------
    matrices : (n, n, m) array
        ``matrices[:, :, t]`` is the state matrix of trajectory ``t``.
    cubics : (n, m) array
        ``cubics[:, t]`` is its cubic vector ``g``.
    index : int
        ``k`` of the cubic term ``g y_k^3`` (shared by all trajectories).
    y0s : (n, m) array
        Initial states.
    dt, n_steps : float, int
        Step and number of steps.
    window : int
        The reductions run over the states after steps ``n_steps - window + 1 .. n_steps``.
    bound : (n,) array
        Largest allowed ``|y_i|``; past it (or on a non-finite state) a trajectory stops.
    block : int
        Trajectories per block (the unit of work spread over the threads).
    signal : int
        State whose peaks are tracked over the whole run; -1 (or any negative) for none.

    Returns
    -------
    final, max_abs, mean_square : (n, m) arrays
        Final state (where it stopped, for a stopped trajectory), ``max |y_i|`` and the mean of
        ``y_i^2`` over the window (nan for a stopped trajectory).
    status : (m,) int64 array
        ``SUCCESS``, ``NON_FINITE`` or ``OUT_OF_BOUNDS`` (codes of :mod:`kernels`).
    steps : (m,) int64 array
        Steps completed.
    peak_count : (m,) int64 array
        Peaks of ``y_signal`` found (up to where a run stopped); zeros without a signal.
    peak_time, peak_value : (2, m) arrays
        Time and value of the last (row 0) and the previous (row 1) peak; nan where fewer.
    """
    n, m = y0s.shape
    final = np.empty((n, m))
    max_abs = np.empty((n, m))
    mean_square = np.empty((n, m))
    status = np.zeros(m, dtype=np.int64)
    steps = np.full(m, n_steps, dtype=np.int64)
    peak_count = np.zeros(m, dtype=np.int64)
    peak_time = np.full((2, m), np.nan)
    peak_value = np.full((2, m), np.nan)
    track = signal >= 0
    limit = np.minimum(bound, _HUGE)
    b1 = 1.0 / 6.0
    b2 = 1.0 / 3.0
    b3 = 1.0 / 3.0
    b4 = 1.0 / 6.0
    first_in_window = n_steps - window + 1
    n_blocks = (m + block - 1) // block
    for b in nb.prange(n_blocks):
        offset = b * block
        width = min(block, m - offset)
        a = np.empty((n, n, width))
        g = np.empty((n, width))
        y = np.empty((n, width))
        k1 = np.empty((n, width))
        k2 = np.empty((n, width))
        k3 = np.empty((n, width))
        k4 = np.empty((n, width))
        x = np.empty((n, width))
        cube = np.empty(width)
        squares = np.zeros((n, width))
        peak = np.zeros((n, width))
        x_old = np.empty(width)
        m_old = np.empty(width)
        for i in range(n):
            for t in range(width):
                g[i, t] = cubics[i, offset + t]
                y[i, t] = y0s[i, offset + t]
            for j in range(n):
                for t in range(width):
                    a[i, j, t] = matrices[i, j, offset + t]
        # k1 = f(y) is evaluated at the end of each step (for the peaks) and is the next step's
        # first stage: the same operations as evaluating it at the start.
        _rhs_block(a, g, index, y, k1, cube)
        running = width - _screen_block(y, k1, bound, limit, status, steps, final, offset, 0)
        if track:
            for t in range(width):
                x_old[t] = y[signal, t]
                m_old[t] = k1[signal, t]
        step = 1
        while step <= n_steps and running > 0:
            _stage_block(y, k1, 0.5, dt, x)
            _rhs_block(a, g, index, x, k2, cube)
            _stage_block(y, k2, 0.5, dt, x)
            _rhs_block(a, g, index, x, k3, cube)
            _stage_block(y, k3, 1.0, dt, x)
            _rhs_block(a, g, index, x, k4, cube)
            for i in range(n):
                for t in range(width):
                    acc = 0.0
                    acc += b1 * k1[i, t]
                    acc += b2 * k2[i, t]
                    acc += b3 * k3[i, t]
                    acc += b4 * k4[i, t]
                    y[i, t] = y[i, t] + dt * acc
            _rhs_block(a, g, index, y, k1, cube)
            if track:
                # times as the single-trajectory kernel saves them: t0 + step * dt with t0 = 0
                t_old = 0.0 + (step - 1) * dt
                t_new = 0.0 + step * dt
                _track_peaks(
                    y,
                    k1,
                    signal,
                    x_old,
                    m_old,
                    t_old,
                    t_new,
                    status,
                    offset,
                    peak_count,
                    peak_time,
                    peak_value,
                )
            running -= _screen_block(y, k1, bound, limit, status, steps, final, offset, step)
            if step >= first_in_window:
                for i in range(n):
                    for t in range(width):
                        v = y[i, t]
                        squares[i, t] += v * v
                        magnitude = abs(v)
                        if magnitude > peak[i, t]:
                            peak[i, t] = magnitude
            step += 1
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
    return final, max_abs, mean_square, status, steps, peak_count, peak_time, peak_value


@dataclass(frozen=True, kw_only=True, eq=False)
class BatchResult:
    """Reductions of a batch of RK4 runs; rows are trajectories, columns states.

    ``final_state`` is the state at the end (or where a run stopped); ``max_abs`` and
    ``mean_square`` are ``max |y_i|`` and the time mean of ``y_i^2`` over the states after the last
    ``window`` steps (nan for a run that stopped). ``status`` holds the codes of
    :mod:`aeroharvest.integrators.kernels` (0 completed, 1 non-finite, 2 past the bound) and
    ``steps`` the steps completed.

    With a ``signal`` state (``integrate_batch(..., signal=i)``), its peaks over the whole run (up
    to where a run stopped), as :func:`aeroharvest.analysis.peaks.peaks` finds them on the full
    history: ``peak_count`` how many, ``last_peak`` / ``last_peak_time`` the value and time of the
    last and ``previous_peak`` / ``previous_peak_time`` of the one before (nan where there are
    fewer). Without a signal these are None.
    """

    final_state: np.ndarray
    max_abs: np.ndarray
    mean_square: np.ndarray
    status: np.ndarray
    steps: np.ndarray
    dt: float
    n_steps: int
    window: int
    signal: int | None = None
    peak_count: np.ndarray | None = None
    last_peak: np.ndarray | None = None
    last_peak_time: np.ndarray | None = None
    previous_peak: np.ndarray | None = None
    previous_peak_time: np.ndarray | None = None

    @property
    def success(self) -> np.ndarray:
        """Which runs completed all their steps."""
        return self.status == SUCCESS

    def messages(self) -> list[str]:
        """What each status means, per trajectory."""
        return [STATUS_MESSAGES[int(code)] for code in self.status]


def _per_trajectory(name: str, array: np.ndarray, m: int, n: int) -> np.ndarray:
    values = np.asarray(array, dtype=float)
    if values.shape == (n,):
        values = np.broadcast_to(values, (m, n))
    if values.shape != (m, n):
        raise ParameterError(
            f"{name} has shape {values.shape}: ({n},) or ({m}, {n}) is needed for {m} trajectories "
            f"of {n} states"
        )
    return np.ascontiguousarray(values.T)


def integrate_batch(
    matrices: np.ndarray,
    cubics: np.ndarray,
    y0s: np.ndarray,
    *,
    dt: float,
    n_steps: int,
    window: int,
    bound: float | np.ndarray | None = None,
    index: int = 0,
    block: int = BLOCK,
    signal: int | None = None,
) -> BatchResult:
    """Integrate ``y' = A_t y + g_t y[index]^3`` for many trajectories ``t`` at once with RK4.

    Runs compiled on all of Numba's threads (set their number with ``numba.set_num_threads``).
    Each trajectory takes ``n_steps`` steps of size ``dt`` from ``t = 0`` and stops early, with a
    status, if its state becomes non-finite or passes ``bound``. No time history is stored.

    Parameters
    ----------
    matrices
        State matrices, shape ``(m, n, n)`` (as :meth:`AeroelasticSystem.state_matrices` stacks
        them), or one ``(n, n)`` matrix for all.
    cubics
        Cubic vectors ``g``, shape ``(m, n)``, or one of shape ``(n,)`` for all.
    y0s
        Initial states, shape ``(m, n)``, or one of shape ``(n,)`` for all.
    dt, n_steps
        Step and number of steps (the runs end at ``t = n_steps * dt``).
    window
        Number of final steps (``1 <= window <= n_steps``) over which ``max |y_i|`` and the mean of
        ``y_i^2`` are taken: the mean is ``sum(y_i(t_s)^2) / window`` over the states after steps
        ``s = n_steps - window + 1, ..., n_steps``. Mean powers follow without a time history, e.g.
        ``P_e = mean_square[:, v] / lam`` and ``P_h = zeta_h * mean_square[:, h_dot]`` in the
        case's scaling.
    bound
        Largest allowed ``|y_i|`` (scalar or per state); None for no bound.
    index
        ``k`` of the cubic term (0: plunge ``h`` in the aeroelastic state layout).
    block
        Trajectories advanced together per work item.
    signal
        State index (``0 <= signal < n``) whose peaks (local maxima) are tracked over the whole
        run, or None for none. Every step interval ``[t_j, t_j + dt]`` where the slope
        ``f(y)_signal`` falls from > 0 to <= 0 holds a peak, with time and value from the cubic
        Hermite interpolant there, exactly as :func:`aeroharvest.analysis.peaks.peaks` finds them
        on the full history ``(t, y[:, signal], f(y)[:, signal])``. A run that stops early keeps
        the peaks found up to (and in) the step where it stopped.

    Returns
    -------
    BatchResult
        Final states and windowed reductions per trajectory, with status codes; with a signal,
        also ``peak_count``, ``last_peak``, ``last_peak_time``, ``previous_peak`` and
        ``previous_peak_time`` (nan where fewer peaks were found).

    Examples
    --------
    >>> system = AeroelasticSystem(case)
    >>> speeds = np.linspace(1.5, 2.5, 1000)
    >>> result = integrate_batch(system.state_matrices(speeds), system.cubic_vector(),
    ...                          system.initial_state(), dt=0.02, n_steps=10_000, window=5_000)

    Growth or decay of the plunge oscillation, from its last two peaks:

    >>> result = integrate_batch(..., signal=system.labels.index("h"))
    >>> growing = result.last_peak > result.previous_peak
    """
    matrices = np.asarray(matrices, dtype=float)
    if matrices.ndim == 2:
        matrices = matrices[None]
    if matrices.ndim != 3 or matrices.shape[1] != matrices.shape[2] or matrices.shape[0] == 0:
        raise ParameterError(
            f"matrices has shape {matrices.shape}: (m, n, n) with m >= 1 or (n, n) is needed"
        )
    m, n = matrices.shape[0], matrices.shape[1]
    y0_values = np.asarray(y0s, dtype=float)
    cubic_values = np.asarray(cubics, dtype=float)
    if m == 1:
        # One matrix given: the batch size comes from the initial states or cubic vectors.
        for values in (y0_values, cubic_values):
            if values.ndim == 2:
                m = values.shape[0]
                break
        matrices = np.broadcast_to(matrices, (m, n, n))
    check_range("dt", dt, above=0.0)
    check_range("n_steps", n_steps, at_least=1)
    check_range("window", window, at_least=1, at_most=n_steps)
    check_range("block", block, at_least=1)
    if not 0 <= int(index) < n:
        raise ParameterError(f"index = {index!r} is out of range: 0 <= index < {n} is needed")
    if signal is not None and (
        isinstance(signal, bool) or not isinstance(signal, int | np.integer) or not 0 <= signal < n
    ):
        raise ParameterError(
            f"signal = {signal!r} is out of range: None or a state index 0 <= signal < {n} is needed"
        )
    bounds = np.full(n, np.inf) if bound is None else np.asarray(bound, dtype=float)
    bounds = np.broadcast_to(bounds, (n,)).copy()
    final, max_abs, mean_square, status, steps, count, times, values = advance_batch(
        np.ascontiguousarray(np.moveaxis(matrices, 0, -1)),
        _per_trajectory("cubics", cubic_values, m, n),
        int(index),
        _per_trajectory("y0s", y0_values, m, n),
        float(dt),
        int(n_steps),
        int(window),
        bounds,
        int(block),
        -1 if signal is None else int(signal),
    )
    peaks = {}
    if signal is not None:
        peaks = {
            "signal": int(signal),
            "peak_count": count,
            "last_peak": values[0].copy(),
            "last_peak_time": times[0].copy(),
            "previous_peak": values[1].copy(),
            "previous_peak_time": times[1].copy(),
        }
    return BatchResult(
        final_state=final.T.copy(),
        max_abs=max_abs.T.copy(),
        mean_square=mean_square.T.copy(),
        status=status,
        steps=steps,
        dt=float(dt),
        n_steps=int(n_steps),
        window=int(window),
        **peaks,
    )
