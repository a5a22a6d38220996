"""Ways to find the linear flutter (Hopf) speed of many cases, measured beside the package's.

Not part of the package: prototypes for benchmark 3, each returning the flutter speed per case
(nan where none is found in ``[settings.min_speed, settings.max_speed]``). All of them end, as the
package does, with Newton's method on ``det Z(i omega, U) = 0`` where they find a bracket, so what
differs is only how the first crossing is located:

* :func:`straightforward` -- what a user writes in an afternoon: NumPy ``eigvals`` of ``A(U)`` on a
  120-speed grid for all cases at once, then ``scipy.optimize.brentq`` on the largest oscillatory
  growth rate per case (no Newton: brentq to ``rtol = 1e-14``);
* :func:`eigenvalue_scan` -- the package before the Hurwitz scan: eigenvalues of ``A`` up the
  grid of :meth:`FlutterSettings.grid` in chunks, stopping at each case's first crossing;
* :func:`bialternate` -- the algebraic route: ``2A(U) (.) I`` (the bialternate product, whose
  eigenvalues are the sums ``lambda_i + lambda_j``) is a quadratic matrix polynomial in ``U``, and
  its determinant vanishes at every Hopf point and neutral saddle; all its roots come from one
  companion eigenvalue problem per case (size ``n (n - 1)``), then the real ones in range are
  classified by the eigenvalues of ``A`` there;
* :func:`continuation` -- eigenvalue continuation in ``U``: the oscillatory eigenvalues at the
  lowest speed followed up the grid by Newton's method on ``det Z(s, U)`` (predictor: linear
  extrapolation), until one crosses. Follows the modes that are oscillatory at the start only
  (a mode that turns oscillatory on the way is not seen).

Each is vectorised over the cases as far as NumPy allows.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

from aeroharvest.analysis.linear.common import FlutterSettings
from aeroharvest.analysis.linear.eigenvalues import (
    OSCILLATORY,
    eigenvalues_of_stack,
    oscillatory_growth,
)
from aeroharvest.analysis.linear.state_space import _eigenvalue_path, _newton_hopf
from aeroharvest.model.impedance_stack import ImpedanceStack


def _stack(cases):
    stack = ImpedanceStack.from_cases(cases)
    return stack, stack.state_matrix_coefficients()


def straightforward(cases, settings: FlutterSettings, speeds: int = 120) -> np.ndarray:
    """NumPy ``eigvals`` on a uniform grid of ``speeds`` speeds, then ``brentq`` per case."""
    stack, (a0, a1, a2) = _stack(cases)
    grid = np.linspace(settings.min_speed, settings.max_speed, speeds)

    def growth(values):
        return np.max(np.where(np.abs(values.imag) > OSCILLATORY, values.real, -np.inf), axis=-1)

    u = grid[None, :, None, None]
    rates = growth(np.linalg.eigvals(a0[:, None] + u * a1[:, None] + u**2 * a2[:, None]))
    out = np.full(len(cases), np.nan)
    for i in range(len(cases)):
        if rates[i, 0] >= 0:
            continue
        up = np.nonzero((rates[i, :-1] < 0) & (rates[i, 1:] >= 0))[0]
        if up.size:
            k = up[0]

            def at(x, i=i):
                return growth(np.linalg.eigvals(a0[i] + x * a1[i] + x * x * a2[i]))

            out[i] = brentq(at, grid[k], grid[k + 1], xtol=1e-300, rtol=1e-14)
    return out


def eigenvalue_scan(cases, settings: FlutterSettings) -> np.ndarray:
    """The package's previous method (its eigenvalue path, now the fallback), for all cases."""
    stack, coefficients = _stack(cases)
    index = np.arange(len(cases))
    _, speed, _ = _eigenvalue_path(
        stack, coefficients, settings.grid(), cases, index, np.zeros(len(cases), int), settings.rtol
    )
    return speed


def _bialternate_map(n: int) -> tuple[np.ndarray, list]:
    """Index pairs ``(p, q)``, ``p > q``, and the linear map ``A -> 2A (.) I`` as (row, col, ...)."""
    pairs = [(p, q) for p in range(1, n) for q in range(p)]
    return np.array(pairs), pairs


def bialternate_sum(a: np.ndarray) -> np.ndarray:
    """``2A (.) I`` for a stack of ``n x n`` matrices (Govaerts 2000, Sec. 4.4.4): eigenvalues
    ``lambda_i + lambda_j``, ``i < j``."""
    n = a.shape[-1]
    _, pairs = _bialternate_map(n)
    m = len(pairs)
    out = np.zeros(a.shape[:-2] + (m, m))
    for row, (p, q) in enumerate(pairs):
        for col, (r, s) in enumerate(pairs):
            value = 0.0
            if r == q:
                value = -a[..., p, s]
            elif r != p and s == q:
                value = a[..., p, r]
            elif r == p and s == q:
                value = a[..., p, p] + a[..., q, q]
            elif r == p and s != q:
                value = a[..., q, s]
            elif s == p:
                value = -a[..., q, r]
            out[..., row, col] = value
    return out


def bialternate(cases, settings: FlutterSettings, shift: float = -1.0) -> np.ndarray:
    """Every root of ``det(2A(U) (.) I) = 0`` from one eigenvalue problem per case, then the first
    real one in range where ``A`` has an oscillatory eigenvalue on the axis, polished by Newton.

    With ``B(U) = B0 + U B1 + U^2 B2`` and ``U = shift + 1/mu``:
    ``mu^2 B(U) = B(shift) mu^2 + B'(shift) mu + B2``, the companion matrix
    ``[[0, I], [-B(shift)^-1 B2, -B(shift)^-1 B'(shift)]]`` has the eigenvalues ``mu``
    (``B(shift)`` is invertible for a negative shift: no pair of eigenvalues sums to 0 there).
    """
    stack, (a0, a1, a2) = _stack(cases)
    b0, b1, b2 = (bialternate_sum(a) for a in (a0, a1, a2))
    at_shift = b0 + shift * b1 + shift**2 * b2
    slope = b1 + 2 * shift * b2
    m = b0.shape[-1]
    n_cases = len(cases)
    companion = np.zeros((n_cases, 2 * m, 2 * m))
    companion[:, :m, m:] = np.eye(m)
    companion[:, m:, :m] = -np.linalg.solve(at_shift, b2)
    companion[:, m:, m:] = -np.linalg.solve(at_shift, slope)
    mu = np.linalg.eigvals(companion)
    with np.errstate(divide="ignore", invalid="ignore"):
        roots = shift + 1.0 / mu
    real = np.isfinite(roots) & (np.abs(roots.imag) <= 1e-6 * np.abs(roots))
    inside = real & (roots.real >= settings.min_speed) & (roots.real <= settings.max_speed)
    candidates = np.where(inside, roots.real, np.inf)
    candidates.sort(axis=1)
    out = np.full(n_cases, np.nan)
    speed = candidates[:, 0]
    omega = np.full(n_cases, np.nan)
    pending = np.nonzero(np.isfinite(speed))[0]
    column = np.zeros(n_cases, dtype=int)
    # stable at the start, else no flutter is reported (as the package's "unstable-at-start")
    start = oscillatory_growth(
        eigenvalues_of_stack(a0 + settings.min_speed * a1 + settings.min_speed**2 * a2)
    )[0]
    pending = pending[start[pending] < 0]
    while pending.size:
        u = candidates[pending, column[pending]][:, None, None]
        values = eigenvalues_of_stack(a0[pending] + u * a1[pending] + u**2 * a2[pending])
        oscillatory = np.abs(values.imag) > OSCILLATORY
        distance = np.where(oscillatory, np.abs(values.real), np.inf)
        nearest = np.argmin(distance, axis=1)
        rows = np.arange(pending.size)
        hopf = distance[rows, nearest] <= 1e-6 * np.abs(values[rows, nearest])
        speed[pending[hopf]] = candidates[pending[hopf], column[pending[hopf]]]
        omega[pending[hopf]] = np.abs(values[rows, nearest].imag)[hopf]
        column[pending[~hopf]] += 1
        pending = pending[~hopf]
        pending = pending[(column[pending] < candidates.shape[1])]
        pending = pending[np.isfinite(candidates[pending, column[pending]])]
    found = np.nonzero(np.isfinite(omega))[0]
    if found.size:
        refined, _, ok = _newton_hopf(stack.take(found), speed[found], omega[found], settings.rtol)
        out[found[ok]] = refined[ok]
    return out


def continuation(cases, settings: FlutterSettings) -> np.ndarray:
    """The oscillatory eigenvalues at the lowest speed followed up the grid by Newton's method on
    ``det Z(s, U)`` (all cases and modes at once), until one crosses; then Newton on the Hopf point."""
    stack, (a0, a1, a2) = _stack(cases)
    grid = settings.grid()
    n_cases = len(cases)
    values = eigenvalues_of_stack(a0 + grid[0] * a1 + grid[0] ** 2 * a2)
    upper = np.where(values.imag > OSCILLATORY, values, np.nan)
    order = np.argsort(np.isnan(upper), axis=1, kind="stable")
    tracked = np.take_along_axis(upper, order, axis=1)
    modes = int((~np.isnan(tracked)).sum(axis=1).max())
    tracked = tracked[:, :modes]  # nan where a case has fewer
    case_of = np.repeat(np.arange(n_cases), modes)
    flat = tracked.ravel()
    live = np.nonzero(np.isfinite(flat))[0]
    big = stack.take(case_of[live])
    previous = flat[live].copy()
    current = flat[live].copy()
    speeds_done = grid[0]
    growth_prev = np.full(n_cases, -np.inf)
    np.maximum.at(growth_prev, case_of[live], current.real)
    bracket = np.full(n_cases, -1)
    at_bracket = np.full((n_cases, 2), np.nan)
    w_bracket = np.full(n_cases, np.nan)
    alive = np.ones(live.size, dtype=bool)
    last_u = grid[0]
    for k in range(1, len(grid)):
        u = grid[k]
        todo = np.nonzero(alive)[0]
        if not todo.size:
            break
        ratio = (u - last_u) / max(last_u - speeds_done, 1e-300) if k > 1 else 0.0
        guess = current[todo] + ratio * (current[todo] - previous[todo])
        s = guess.copy()
        sub = big.take(todo)
        for _ in range(8):
            value, slope, _ = sub.characteristic(s, np.full(todo.size, u))
            with np.errstate(divide="ignore", invalid="ignore"):
                step = value / slope
            s = s - step
            if np.all(np.abs(step) <= 1e-12 * np.abs(s)):
                break
        previous[todo], current[todo] = current[todo], s
        speeds_done, last_u = last_u, u
        growth = np.full(n_cases, -np.inf)
        np.maximum.at(growth, case_of[live[todo]], s.real)
        cases_now = np.unique(case_of[live[todo]])
        crossed = cases_now[(growth_prev[cases_now] < 0) & (growth[cases_now] >= 0)]
        if crossed.size:
            bracket[crossed] = k - 1
            at_bracket[crossed, 0] = growth_prev[crossed]
            at_bracket[crossed, 1] = growth[crossed]
            for c in crossed:
                mine = todo[case_of[live[todo]] == c]
                w_bracket[c] = abs(current[mine][np.argmax(current[mine].real)].imag)
            alive[np.isin(case_of[live], crossed)] = False
        growth_prev[cases_now] = growth[cases_now]
    out = np.full(n_cases, np.nan)
    found = np.nonzero(bracket >= 0)[0]
    if found.size:
        g0, g1 = at_bracket[found, 0], at_bracket[found, 1]
        lo, hi = grid[bracket[found]], grid[bracket[found] + 1]
        guess = lo + (-g0 / (g1 - g0)) * (hi - lo)
        refined, _, ok = _newton_hopf(stack.take(found), guess, w_bracket[found], settings.rtol)
        out[found[ok]] = refined[ok]
    return out
