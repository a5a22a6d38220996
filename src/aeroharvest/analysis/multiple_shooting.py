"""The multiple-shooting system of a cycle and its Newton step, compiled.

Given what one shooting call returns for ``m`` segments of an ``n``-state field (each segment's
end ``Phi(x_i)``, ``f`` there, ``dPhi/dx_i`` and ``dPhi/dp``), :func:`shooting_rows` assembles
the residual and the Jacobian of the cycle and phase rows in the scaled unknowns
``X = (x_0/s, .., x_{m-1}/s, T/T0, p/p0)`` (see :mod:`aeroharvest.analysis.continuation`);
:func:`newton_step` borders it with the pseudo-arclength row, or holds ``p``, and solves. These
run once per Newton iteration: compiled, so a continuation spends its time in the shooting
kernels rather than in the interpreter.
"""

from __future__ import annotations

import numba as nb
import numpy as np

_jit = nb.njit(cache=True, fastmath=False, nogil=True)


@_jit
def shooting_rows(
    states,
    ends,
    f_ends,
    tangents,
    d_value,
    scale,
    period_factor,
    value_factor,
    direction,
    reference,
):
    """Residual ``(mn+1,)`` and Jacobian ``(mn+1, mn+2)`` of the cycle and phase rows.

    Row block ``i`` is ``(x_{i+1} - Phi(x_i))/s``; the last row is the phase
    ``sum direction . (x/s - reference)``.

    Parameters
    ----------
    states, ends, f_ends : numpy.ndarray
        ``(m, n)``: the segments' starts ``x_i``, their ends ``Phi(x_i)`` and ``f`` at the ends.
    tangents : numpy.ndarray
        ``(m, n, n)``: ``dPhi/dx_i``.
    d_value : numpy.ndarray
        ``(m, n)``: ``dPhi/dp``.
    scale : numpy.ndarray
        ``(n,)``: the states' scale ``s``.
    period_factor, value_factor : float
        ``T0/m`` and ``p0``: the chain rule of the scaled period and parameter.
    direction, reference : numpy.ndarray
        ``(m, n)``: the phase row's direction and its reference point (scaled).

    Returns
    -------
    residual, jacobian : numpy.ndarray
        ``(mn+1,)`` and ``(mn+1, mn+2)``, in the scaled unknowns.
    """
    m, n = states.shape
    size = m * n
    residual = np.empty(size + 1)
    jac = np.zeros((size + 1, size + 2))
    for i in range(m):
        k = (i + 1) % m
        for r in range(n):
            row = i * n + r
            residual[row] = (states[k, r] - ends[i, r]) / scale[r]
            for c in range(n):
                jac[row, i * n + c] = -(tangents[i, r, c] * (scale[c] / scale[r]))
            jac[row, k * n + r] += 1.0
            jac[row, size] = -(f_ends[i, r] * period_factor / scale[r])
            jac[row, size + 1] = -(d_value[i, r] * value_factor / scale[r])
    phase = 0.0
    for i in range(m):
        for c in range(n):
            jac[size, i * n + c] = direction[i, c]
            phase += direction[i, c] * (states[i, c] / scale[c] - reference[i, c])
    residual[size] = phase
    return residual, jac


@_jit
def newton_step(jac, residual, tangent, arc_residual, fixed_value):
    """Newton's update of the unknowns.

    Parameters
    ----------
    jac, residual : numpy.ndarray
        What :func:`shooting_rows` returns.
    tangent : numpy.ndarray
        ``(mn+2,)``: the pseudo-arclength row, ``tangent . dX = -arc_residual`` (unused when
        ``fixed_value``).
    arc_residual : float
        The pseudo-arclength row's residual.
    fixed_value : bool
        Hold the parameter: drop its column instead of bordering.

    Returns
    -------
    numpy.ndarray
        ``dX``: ``(mn+2,)``, or ``(mn+1,)`` with the parameter held.

    Raises
    ------
    numpy.linalg.LinAlgError
        Where the system is singular.
    """
    rows = jac.shape[0]
    if fixed_value:
        system = np.ascontiguousarray(jac[:, :-1])
        rhs = -residual
    else:
        system = np.empty((rows + 1, rows + 1))
        system[:rows] = jac
        system[rows] = tangent
        rhs = np.empty(rows + 1)
        rhs[:rows] = -residual
        rhs[rows] = -arc_residual
    return np.linalg.solve(system, rhs)


@_jit
def monodromy(tangents):
    """The monodromy matrix.

    Parameters
    ----------
    tangents : numpy.ndarray
        ``(m, n, n)``: the segments' derivatives ``dPhi_i``.

    Returns
    -------
    numpy.ndarray
        ``(n, n)``: ``dPhi_{m-1} .. dPhi_0``.
    """
    m, n, _ = tangents.shape
    product = np.eye(n)
    for i in range(m):
        product = tangents[i] @ product
    return product
