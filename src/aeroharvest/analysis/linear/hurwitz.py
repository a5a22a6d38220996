"""Hopf crossings of many cases by the sign of the Hurwitz determinant, compiled (Numba).

For a real polynomial ``p(s) = a_n s^n + ... + a_0`` with roots ``lambda_i``, Orlando's formula gives
the Hurwitz determinant of order ``n - 1`` as

    Delta_{n-1} = (-1)^{n(n-1)/2} a_n^{n-1} prod_{i<j} (lambda_i + lambda_j),

so ``Delta_{n-1}`` vanishes exactly where two roots sum to zero: a complex pair on the imaginary axis
(a Hopf point, ``lambda + conj(lambda) = 2 Re lambda``) or two real roots ``r, -r`` (a neutral
saddle, which needs a positive real root). Every other event leaves its sign alone (the factors of
two pairs, ``(lambda + mu)(conj(lambda) + conj(mu))``, are squared moduli; a real root through 0 or
a collision on the real axis keeps every factor's sign). A real root through 0 is where
``a_0 = p(0)`` changes sign (static divergence).

The polynomial is ``p = det B(s, U) = det(M) det(sI - A(U))``, with ``B`` the bordered pencil of
:meth:`ImpedanceStack.pencil_coefficients`,

    B(s, U) = [[s I - D(U), -(E_d(U) + E_v(U) s)], [-O(U), M s^2 + C(U) s + K(U)]]

(internal states first: eliminated, they leave ``det(sI - D) det Z(s, U)``). Its coefficients:

* at one speed, ``det B`` by LU with partial pivoting at the ``n + 1`` roots of unity ``s_j`` (half
  of them, by conjugate symmetry; the two real ones in real arithmetic), and ``a_k`` by the inverse
  discrete Fourier transform, exact for degree ``n``. The leading coefficient is set to ``det M``,
  its exact value. The errors are those of a backward perturbation of ``p`` of relative size ``eps``
  on the unit circle, where the section's roots lie (``|s|`` about 0.1 to 10): they move those roots
  by about ``1e-16`` relative and leave a huge electrical root (``-1/(eta lambda) = -2.7e14`` at
  ``lambda = 1e-6``) or a tiny one (``-2.7e-7`` at ``1e15``) on its side of the axis. Against
  40-digit arithmetic ``Delta_{n-1}`` came out within ``1e-9`` relative from ``U = 1e-3`` to 200
  for both aerodynamic models and ``lambda`` from ``1e-6`` to ``1e15`` (away from its roots); a
  circle of radius ``U`` instead lost up to ``1e-2``;
* along the scan, every ``a_k(U)`` is a polynomial in ``U`` of degree at most :func:`degree_bound`
  (4 for the quasi-steady model, 5 for the unsteady one; 2 and 4 in fact), so on a segment of grid
  speeds it is computed at ``degree + 1`` Chebyshev points and interpolated (barycentric formula,
  well conditioned on the short segment) to the grid speeds.

``Delta_{n-1}`` itself is the product of the first column of the Routh array, ``O(n^2)`` operations,
with elimination with pivoting where a Routh pivot is not clearly positive. About 0.3 us per case
and speed on one core of this project's machines, against about 6 us for the eigenvalues of ``A``.
The scan's caller (:func:`aeroharvest.analysis.linear.state_space._scan`) decides what each change of sign
means.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from scipy.optimize import linear_sum_assignment

_jit = nb.njit(cache=True, fastmath=False, nogil=True)


@_jit
def _complex_determinant(a, k):
    """Determinant of the ``k x k`` complex work array ``a`` by LU with partial pivoting (in place)."""
    det = 1.0 + 0.0j
    for col in range(k):
        pivot = col
        best = abs(a[col, col].real) + abs(a[col, col].imag)  # a pivot's size, without sqrt
        for row in range(col + 1, k):
            size = abs(a[row, col].real) + abs(a[row, col].imag)
            if size > best:
                best, pivot = size, row
        if best == 0.0:
            return 0.0 + 0.0j
        if pivot != col:
            for j in range(k):
                a[col, j], a[pivot, j] = a[pivot, j], a[col, j]
            det = -det
        p = a[col, col]
        det *= p
        inverse = 1.0 / p  # one complex division per column
        for row in range(col + 1, k):
            factor = a[row, col] * inverse
            for j in range(col + 1, k):
                a[row, j] -= factor * a[col, j]
    return det


@_jit
def _real_determinant(a, k):
    """Determinant of the ``k x k`` real work array ``a`` by LU with partial pivoting (in place)."""
    det = 1.0
    for col in range(k):
        pivot = col
        best = abs(a[col, col])
        for row in range(col + 1, k):
            size = abs(a[row, col])
            if size > best:
                best, pivot = size, row
        if best == 0.0:
            return 0.0
        if pivot != col:
            for j in range(k):
                a[col, j], a[pivot, j] = a[pivot, j], a[col, j]
            det = -det
        p = a[col, col]
        det *= p
        for row in range(col + 1, k):
            factor = a[row, col] / p
            for j in range(col + 1, k):
                a[row, j] -= factor * a[col, j]
    return det


@_jit
def _coefficients_at(pencil, leading, speed, roots, at_speed, work, real_work, coefficients):
    """``a_0 .. a_n`` of ``det B(s, speed)`` for one case (``pencil[a, b]``: ``s^a U^b``)."""
    k = pencil.shape[-1]
    n = k + 2  # degree of det B in s: 2 per section row, 1 per internal state
    points = n + 1
    for a in range(3):
        for i in range(k):
            for j in range(k):
                at_speed[a, i, j] = pencil[a, 0, i, j] + speed * (
                    pencil[a, 1, i, j] + speed * pencil[a, 2, i, j]
                )
    for m in range(n + 1):
        coefficients[m] = 0.0
    for p in range(points // 2 + 1):
        if p == 0 or 2 * p == points:  # s = 1 or -1: real arithmetic, its own mirror
            x = 1.0 if p == 0 else -1.0
            for i in range(k):
                for j in range(k):
                    real_work[i, j] = (at_speed[2, i, j] * x + at_speed[1, i, j]) * x + at_speed[
                        0, i, j
                    ]
            value = _real_determinant(real_work, k)
            for m in range(n + 1):
                coefficients[m] += value * roots[p, m].real
            continue
        s = roots[p, 1]
        for i in range(k):
            for j in range(k):
                work[i, j] = (at_speed[2, i, j] * s + at_speed[1, i, j]) * s + at_speed[0, i, j]
        value = _complex_determinant(work, k)
        # with its conjugate at s_{points - p} (real coefficients): twice the real part of
        # value * conj(root), the term of the inverse transform
        for m in range(n + 1):
            root = roots[p, m]
            coefficients[m] += 2.0 * (value.real * root.real + value.imag * root.imag)
    for m in range(n + 1):
        coefficients[m] /= points
    coefficients[n] = leading


@_jit
def _fill_hurwitz(coefficients, size, hurwitz):
    """The leading ``size x size`` block of the Hurwitz matrix of ``a_n s^n + ... + a_0``."""
    n = coefficients.shape[0] - 1
    for i in range(size):
        for j in range(size):
            index = 2 * j - i + 1  # into the coefficients from the highest power down
            hurwitz[i, j] = coefficients[n - index] if 0 <= index <= n else 0.0


@_jit
def _frequency_squared(coefficients, routh):
    """``omega^2`` of the pair nearest the imaginary axis, from the Routh array of the last call
    of :func:`_hurwitz_determinant`: ``r_1 / r_0`` from the ``s^2`` row, ``r_0 s^2 + r_1`` (where
    ``Delta_{n-1} = 0`` its roots are the pair ``+-i omega``), or from the ``s^3`` row,
    ``s (r_0 s^2 + r_1)`` (the same where a root sits next to 0 as well, an open circuit's
    electrical pole: then the ``s^2`` row vanishes too), whichever leaves ``|p(i omega)|`` smaller
    relative to its terms. Nan if neither is positive."""
    n = coefficients.shape[0] - 1
    best, best_residual = np.nan, np.inf
    for row in (n - 2, n - 3):
        if row < 0:
            continue
        w = routh[row, 1] / routh[row, 0]
        if not (w > 0.0 and np.isfinite(w)):
            continue
        real, imag, size, power = 0.0, 0.0, 0.0, 1.0
        for k in range(n + 1):  # p(i omega) with (i omega)^k = i^k omega^k
            term = coefficients[k] * power
            size += abs(term)
            if k % 4 == 0:
                real += term
            elif k % 4 == 1:
                imag += term
            elif k % 4 == 2:
                real -= term
            else:
                imag -= term
            power *= np.sqrt(w)
        residual = np.hypot(real, imag) / size
        if residual < best_residual:
            best, best_residual = w, residual
    return best


@_jit
def _hurwitz_by_elimination(coefficients, hurwitz):
    """``Delta_{n-1}`` by LU with partial pivoting of the Hurwitz matrix: valid for any roots."""
    size = coefficients.shape[0] - 2
    _fill_hurwitz(coefficients, size, hurwitz)
    return _real_determinant(hurwitz, size)


@_jit
def _hurwitz_determinant(coefficients, routh, hurwitz):
    """``Delta_{n-1}``, the Hurwitz determinant of order ``n - 1``: the product of the first column
    of the Routh array (``Delta_k / Delta_{k-1}`` in row ``k``), O(n^2) operations.

    Where the roots are stable, or only the crossing pair is not, ``Delta_1 .. Delta_{n-2}`` are
    positive and the array is well behaved. If a division would be by an entry not clearly
    positive (below ``1e-6`` of its row), the determinant is taken by elimination with pivoting
    instead, and rows ``n - 3`` and ``n - 2`` of ``routh`` are set to nan; otherwise they hold
    the ``s^3`` and ``s^2`` rows that :func:`_frequency_squared` reads.
    """
    n = coefficients.shape[0] - 1
    width = n // 2 + 1
    for j in range(width):
        routh[0, j] = coefficients[n - 2 * j] if n - 2 * j >= 0 else 0.0
        routh[1, j] = coefficients[n - 1 - 2 * j] if n - 1 - 2 * j >= 0 else 0.0
    product = routh[1, 0]
    for i in range(2, n):
        pivot = routh[i - 1, 0]
        largest = 0.0
        for j in range(width):
            largest = max(largest, abs(routh[i - 1, j]))
        if not pivot > 1e-6 * largest:
            routh[n - 2, 0] = routh[n - 2, 1] = routh[n - 3, 0] = routh[n - 3, 1] = np.nan
            return _hurwitz_by_elimination(coefficients, hurwitz)
        for j in range(width - 1):
            routh[i, j] = routh[i - 2, j + 1] - routh[i - 2, 0] * routh[i - 1, j + 1] / pivot
        routh[i, width - 1] = 0.0
        product *= routh[i, 0]
    return product


@_jit
def _hurwitz_stable(coefficients, hurwitz):
    """Whether every leading minor of the Hurwitz matrix is positive (all roots in ``Re s < 0``):
    elimination without pivoting, whose pivots are ``Delta_k / Delta_{k-1}`` (the Routh array)."""
    size = coefficients.shape[0] - 1
    if not coefficients[size] > 0.0:
        return False
    _fill_hurwitz(coefficients, size, hurwitz)
    for col in range(size):
        p = hurwitz[col, col]
        if not (p > 0.0 and np.isfinite(p)):
            return False
        for row in range(col + 1, size):
            factor = hurwitz[row, col] / p
            for j in range(col + 1, size):
                hurwitz[row, j] -= factor * hurwitz[col, j]
    return True


def hurwitz_determinants(pencil: np.ndarray, leading: np.ndarray, speeds: np.ndarray) -> np.ndarray:
    """``Delta_{n-1}`` at every speed for every case, shape ``(cases, speeds)``, by elimination
    (valid for any roots; the scan uses the Routh array): for checks."""
    roots = unit_roots(pencil.shape[-1] + 2)
    return _hurwitz_determinants(pencil, leading, np.asarray(speeds, dtype=float), roots)


@nb.njit(cache=True, fastmath=False, nogil=True)
def _hurwitz_determinants(pencil, leading, speeds, roots):
    cases, k = pencil.shape[0], pencil.shape[-1]
    n = k + 2
    out = np.empty((cases, speeds.shape[0]))
    at_speed = np.empty((3, k, k))
    work = np.empty((k, k), dtype=np.complex128)
    real_work = np.empty((k, k))
    coefficients = np.empty(n + 1)
    hurwitz = np.empty((n, n))
    for c in range(cases):
        for g in range(speeds.shape[0]):
            _coefficients_at(
                pencil[c], leading[c], speeds[g], roots, at_speed, work, real_work, coefficients
            )
            out[c, g] = _hurwitz_by_elimination(coefficients, hurwitz)
    return out


@_jit
def _interpolate_coefficients(speed, node, barycentric, at_nodes, share, coefficients):
    """``coefficients`` at ``speed`` from their values ``at_nodes`` at a segment's Chebyshev
    points ``node`` (the barycentric formula of the second kind, weights ``barycentric``; a
    node's own values where ``speed`` is one). ``share``: work space, one per node."""
    nodes = node.shape[0]
    exact = -1
    total = 0.0
    for i in range(nodes):
        if speed == node[i]:
            exact = i
        else:
            share[i] = barycentric[i] / (speed - node[i])
            total += share[i]
    for m in range(coefficients.shape[0]):
        if exact >= 0:
            coefficients[m] = at_nodes[exact, m]
        else:
            acc = 0.0
            for i in range(nodes):
                acc += share[i] * at_nodes[i, m]
            coefficients[m] = acc / total


#: What ended a case's scan (:func:`first_sign_change`).
SIGN_CHANGE, DIVERGENCE, NOT_STABLE_AT_START = 0, 1, 2


def first_sign_change(
    pencil: np.ndarray,
    leading: np.ndarray,
    grid: np.ndarray,
    sign: np.ndarray,
    degree: int,
    segment: int,
    test_start: bool,
):
    """Per case, the first ``g`` with ``Delta(grid[g + 1])`` not of the sign ``sign[c]`` (+1 or
    -1; a zero or a non-finite value counts as a change), or with ``a_0 = det B(0) <= 0`` at
    ``grid[g + 1]`` (a real root through 0: static divergence); -1 if neither happens.

    With ``test_start``, a case whose roots the Routh-Hurwitz test does not show all stable at
    ``grid[0]`` is not scanned (its sign is then the caller's to find). ``Delta`` is evaluated on
    segments of ``segment`` grid intervals: the coefficients ``a_k(U)`` are polynomials in ``U`` of
    degree at most ``degree``, computed at the ``degree + 1`` Chebyshev points of a segment and
    interpolated (barycentric formula) to its grid speeds.

    Returns ``g`` (the lower end of the bracket ``[grid[g], grid[g + 1]]``; 0 if ``a_0 <= 0``
    at the start already), ``Delta`` at both ends of it and ``omega^2`` there
    (:func:`_frequency_squared`; nan where there is none), and what ended the scan
    (:data:`SIGN_CHANGE`, :data:`DIVERGENCE` or :data:`NOT_STABLE_AT_START`).
    """
    roots = unit_roots(pencil.shape[-1] + 2)
    grid = np.asarray(grid, dtype=float)
    sign = np.asarray(sign, dtype=float)
    return _first_sign_change(pencil, leading, grid, sign, degree, segment, test_start, roots)


@nb.njit(cache=True, fastmath=False, nogil=True)
def _first_sign_change(pencil, leading, grid, sign, degree, segment, test_start, roots):
    cases, k = pencil.shape[0], pencil.shape[-1]
    n = k + 2
    count = grid.shape[0]
    nodes = degree + 1
    lower = np.full(cases, -1, dtype=np.int64)
    delta = np.full((cases, 2), np.nan)
    frequency = np.full((cases, 2), np.nan)  # omega^2
    ended = np.full(cases, SIGN_CHANGE, dtype=np.int64)
    at_speed = np.empty((3, k, k))
    work = np.empty((k, k), dtype=np.complex128)
    real_work = np.empty((k, k))
    coefficients = np.empty(n + 1)
    hurwitz = np.empty((n, n))
    routh = np.empty((n, n // 2 + 1))
    at_nodes = np.empty((nodes, n + 1))
    node = np.empty(nodes)
    barycentric = np.empty(nodes)
    share = np.empty(nodes)
    for i in range(nodes):
        barycentric[i] = (-1.0) ** i * np.sin((2 * i + 1) * np.pi / (2 * nodes))
    for c in range(cases):
        if test_start:
            _coefficients_at(
                pencil[c], leading[c], grid[0], roots, at_speed, work, real_work, coefficients
            )
            if not _hurwitz_stable(coefficients, hurwitz):
                ended[c] = NOT_STABLE_AT_START
                continue
        positive = sign[c] > 0
        previous = previous_frequency = np.nan
        g = 0
        found = False
        while g < count - 1 and not found:
            end = min(g + segment, count - 1)
            middle, half = 0.5 * (grid[g] + grid[end]), 0.5 * (grid[end] - grid[g])
            for i in range(nodes):
                node[i] = middle + half * np.cos((2 * i + 1) * np.pi / (2 * nodes))
                _coefficients_at(
                    pencil[c], leading[c], node[i], roots, at_speed, work, real_work, at_nodes[i]
                )
            for h in range(g, end + 1):
                if h == g and h != 0:
                    continue  # the segment's first speed ended the previous one
                _interpolate_coefficients(grid[h], node, barycentric, at_nodes, share, coefficients)
                coefficients[n] = leading[c]
                if not coefficients[0] > 0.0:  # also for nan
                    lower[c] = max(h - 1, 0)
                    ended[c] = DIVERGENCE
                    found = True
                    break
                value = _hurwitz_determinant(coefficients, routh, hurwitz)
                squared = _frequency_squared(coefficients, routh)
                # signs compared, not multiplied (|Delta| reaches 1e90 with a fast electrical pole)
                if h > 0 and not (
                    np.isfinite(value) and value != 0.0 and (value > 0.0) == positive
                ):
                    lower[c] = h - 1
                    delta[c, 0], delta[c, 1] = previous, value
                    frequency[c, 0], frequency[c, 1] = previous_frequency, squared
                    found = True
                    break
                previous, previous_frequency = value, squared
            g = end
    return lower, delta, frequency, ended


def unit_roots(n: int) -> np.ndarray:
    """``e^{2 pi i p m / (n + 1)}`` for ``p = 0 .. (n + 1) // 2`` and ``m = 0 .. n``: the points
    of the transform (column 1) and its twiddle factors."""
    points = n + 1
    p, m = np.meshgrid(np.arange(points // 2 + 1), np.arange(n + 1), indexing="ij")
    return np.exp(2j * np.pi * ((p * m) % points) / points)


def degree_bound(pencil: np.ndarray) -> int:
    """An upper bound on the degree in ``U`` of every coefficient ``a_k(U)`` of ``det B``.

    The largest sum of entry degrees over the permutations of ``det B``'s expansion (a maximum
    weight assignment), the degree of entry ``(i, j)`` being its highest power of ``U`` in any case.
    """
    nonzero = (pencil != 0).any(axis=(0, 1))  # (U power, i, j)
    present = nonzero.any(axis=0)
    highest = nonzero.shape[0] - 1 - np.argmax(nonzero[::-1], axis=0)
    k = pencil.shape[-1]
    weights = np.where(present, highest, -(2 * k + 1) * (nonzero.shape[0] + 1))
    rows, cols = linear_sum_assignment(weights, maximize=True)
    return max(int(weights[rows, cols].sum()), 0)
