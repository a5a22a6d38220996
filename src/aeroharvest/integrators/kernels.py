"""Compiled integrators for ``y' = A y + g (y_k)^3``: a linear system with one cubic term.

They know nothing of aeroelasticity: the model hands them ``A``, ``g`` and ``k``. One explicit
Runge-Kutta stepping routine runs any :class:`~aeroharvest.integrators.tableaus.Tableau`; the fixed-step
loop and the adaptive loop (with an embedded error estimate) call it. Every loop runs compiled; a run
that leaves the finite range or a bound stops with a status and keeps what it computed.
"""

from __future__ import annotations

import numba as nb
import numpy as np

SUCCESS = 0
NON_FINITE = 1
OUT_OF_BOUNDS = 2
MAX_STEPS = 3
STEP_TOO_SMALL = 4

STATUS_MESSAGES = {
    SUCCESS: "completed",
    NON_FINITE: "the state became non-finite (the motion blew up); the run stopped there",
    OUT_OF_BOUNDS: "a state passed its bound (the motion grows without limit); the run stopped there",
    MAX_STEPS: "the step limit was reached before t_end; raise max_steps or loosen the tolerance",
    STEP_TOO_SMALL: "the adaptive step fell below its minimum; the problem may be stiff or blowing up",
}

_jit = nb.njit(cache=True, fastmath=False, nogil=True)


@_jit
def rhs(matrix, cubic, index, y, out):
    """``out = A y + g y[k]^3``."""
    n = y.shape[0]
    yk = y[index]
    cube = yk * yk * yk
    for i in range(n):
        acc = cubic[i] * cube
        for j in range(n):
            acc += matrix[i, j] * y[j]
        out[i] = acc


@_jit
def rk_step(matrix, cubic, index, y, f0, dt, tab_a, tab_b, tab_e, stages, out, err):
    """One explicit Runge-Kutta step from ``y`` (with ``f0 = f(y)`` given).

    Writes the propagated state to ``out`` and, when ``tab_e`` has entries, the local error
    estimate ``dt * sum(e_i k_i)`` to ``err``. ``stages`` is work space of shape (s, n).
    """
    s = tab_b.shape[0]
    n = y.shape[0]
    for j in range(n):
        stages[0, j] = f0[j]
    for i in range(1, s):
        for j in range(n):
            acc = 0.0
            for m in range(i):
                acc += tab_a[i, m] * stages[m, j]
            out[j] = y[j] + dt * acc
        rhs(matrix, cubic, index, out, stages[i])
    for j in range(n):
        acc = 0.0
        for m in range(s):
            acc += tab_b[m] * stages[m, j]
        out[j] = y[j] + dt * acc
    if tab_e.shape[0] > 0:
        for j in range(n):
            acc = 0.0
            for m in range(s):
                acc += tab_e[m] * stages[m, j]
            err[j] = dt * acc


@_jit
def _check(y, bound):
    for j in range(y.shape[0]):
        v = y[j]
        if not np.isfinite(v):
            return NON_FINITE
        if abs(v) > bound[j]:
            return OUT_OF_BOUNDS
    return SUCCESS


@_jit
def integrate_fixed(matrix, cubic, index, y0, t0, dt, n_steps, save_every, bound, tab_a, tab_b):
    """Fixed-step integration; saves ``t, y, f(y)`` every ``save_every`` steps, at the start, at
    the last step, and at the step where a run stops early.

    Returns ``(t, y, f, status, saved)``: only the first ``saved`` rows are meaningful.
    """
    n = y0.shape[0]
    n_save = (n_steps + save_every - 1) // save_every + 2
    ts = np.empty(n_save)
    ys = np.empty((n_save, n))
    fs = np.empty((n_save, n))
    stages = np.empty((tab_b.shape[0], n))
    no_error = np.empty(0)
    err = np.empty(n)
    y = y0.copy()
    y_new = np.empty(n)
    f = np.empty(n)
    rhs(matrix, cubic, index, y, f)
    ts[0] = t0
    ys[0] = y
    fs[0] = f
    saved = 1
    status = _check(y, bound)
    for step in range(1, n_steps + 1):
        if status != SUCCESS:
            break
        rk_step(matrix, cubic, index, y, f, dt, tab_a, tab_b, no_error, stages, y_new, err)
        for j in range(n):
            y[j] = y_new[j]
        rhs(matrix, cubic, index, y, f)
        status = _check(y, bound)
        if step % save_every == 0 or step == n_steps or status != SUCCESS:
            ts[saved] = t0 + step * dt
            ys[saved] = y
            fs[saved] = f
            saved += 1
    return ts, ys, fs, status, saved


@_jit
def _grow(array, rows):
    bigger = np.empty((rows,) + array.shape[1:])
    bigger[: array.shape[0]] = array
    return bigger


@_jit
def integrate_adaptive(
    matrix,
    cubic,
    index,
    y0,
    t0,
    t_end,
    rtol,
    atol,
    first_step,
    max_step,
    max_steps,
    bound,
    tab_a,
    tab_b,
    tab_e,
    error_order,
):
    """Adaptive integration with an embedded pair; saves every accepted step.

    Step control as in Hairer, Norsett & Wanner (I, II.4): the error norm is the RMS of
    ``err_i / (atol + rtol max(|y_i|, |y_new_i|))``; the step scales by
    ``0.9 norm^(-1/error_order)`` within [0.2, 5]. Returns ``(t, y, f, status, saved, rejected)``.
    """
    n = y0.shape[0]
    capacity = 1024
    ts = np.empty(capacity)
    ys = np.empty((capacity, n))
    fs = np.empty((capacity, n))
    stages = np.empty((tab_b.shape[0], n))
    err = np.empty(n)
    y = y0.copy()
    y_new = np.empty(n)
    f = np.empty(n)
    rhs(matrix, cubic, index, y, f)
    t = t0
    ts[0] = t
    ys[0] = y
    fs[0] = f
    saved = 1
    rejected = 0
    status = _check(y, bound)
    h = min(first_step, max_step, t_end - t0)
    min_step = 1e-12 * max(1.0, abs(t_end))
    exponent = -1.0 / error_order  # the local error estimate is O(h^error_order)
    steps = 0
    while status == SUCCESS and t < t_end:
        if steps >= max_steps:
            status = MAX_STEPS
            break
        last = t + h >= t_end
        if last:
            h = t_end - t
        rk_step(matrix, cubic, index, y, f, h, tab_a, tab_b, tab_e, stages, y_new, err)
        norm = 0.0
        for j in range(n):
            scale = atol + rtol * max(abs(y[j]), abs(y_new[j]))
            norm += (err[j] / scale) ** 2
        norm = np.sqrt(norm / n)
        if not np.isfinite(norm):
            norm = 1e10
        if norm <= 1.0:
            t = t_end if last else t + h  # land on t_end exactly, not an ulp short of it
            steps += 1
            for j in range(n):
                y[j] = y_new[j]
            rhs(matrix, cubic, index, y, f)
            status = _check(y, bound)
            if saved == ts.shape[0]:
                capacity = 2 * capacity
                ts = _grow(ts, capacity)
                ys = _grow(ys, capacity)
                fs = _grow(fs, capacity)
            ts[saved] = t
            ys[saved] = y
            fs[saved] = f
            saved += 1
            factor = 5.0 if norm == 0.0 else min(5.0, max(0.2, 0.9 * norm**exponent))
        else:
            rejected += 1
            factor = max(0.2, 0.9 * norm**exponent)
        h = min(h * factor, max_step)
        if h < min_step and t < t_end:
            status = STEP_TOO_SMALL
    return ts, ys, fs, status, saved, rejected
