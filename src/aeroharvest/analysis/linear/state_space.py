"""Linear flutter of time-domain models from the state matrix ``A(U)``, for many cases at once.

Many cases: where the first crossing is. ``A(U) = A0 + U A1 + U^2 A2``, so the Hopf condition is
algebraic, and the first crossing in ``[min_speed, max_speed]`` is found without the eigenvalues
of ``A`` at every grid speed: :func:`linear_flutter_batch` follows the sign of the Hurwitz
determinant ``Delta_{n-1}(U)`` of ``det(M) det(sI - A(U))`` up the grid of
:meth:`FlutterSettings.grid` (compiled, :mod:`aeroharvest.analysis.linear.hurwitz`; by Orlando's formula
it is ``prod_{i<j} (lambda_i + lambda_j)`` up to a positive factor, so it changes sign exactly at
Hopf points and neutral saddles). From a Routh-Hurwitz-stable lowest speed up to the first static
divergence no root is real and positive, so there is no neutral saddle and its first change of
sign is the first crossing; the bracket, ``Delta``'s zero in it and the Routh array's frequency
start the same Newton iteration on ``det Z``. The eigenvalue scan (the previous method) takes what
the Hurwitz scan cannot decide: unclear at the lowest speed, past a divergence, Newton not
landing in the bracket, another oscillatory mode unstable at the Hopf point. The reported
critical real part is always from the eigenvalues of ``A`` at the reported speed.

Measured side by side on the 100 x 100 (kappa, lambda) grid of ``seed_quasi_steady`` (benchmarks
3d-3h, times relative to this method, medians of interleaved rounds on a shared 2-core machine;
every method gives the same speeds to ``1e-13``): NumPy ``eigvals`` on 120 speeds then ``brentq``
per case (what a user writes in an afternoon), 27x; the previous eigenvalue scan up this grid,
12x; eigenvalue continuation in ``U`` (Newton on ``det Z(s, U)`` for each oscillatory mode up the
grid), 14x; the bialternate product ``2A(U) (.) I``, singular at every Hopf point and neutral
saddle, all its roots at once from one companion eigenvalue problem of size ``n (n - 1)`` per case
(then classified by the eigenvalues of ``A``), 1.7x (1.9x for the 7-state unsteady model, where
the straightforward approach is 17x). The bialternate product is the runner-up, and has no grid to
miss a narrow instability window, but its cost grows as ``n^6`` against ``n^3`` here, it loses
digits to the electrical pole in ``A``, and it needs the eigenvalues at each real root to tell
Hopf points from neutral saddles. The Hurwitz scan costs about 0.3 us per case and grid speed for
5 states (2 us for 7) against 6-14 us for one eigenvalue decomposition of ``A``, keeps the grid
semantics of the eigenvalue scan and falls back to it.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

from aeroharvest.analysis.grouping import grouped
from aeroharvest.analysis.linear import hurwitz
from aeroharvest.analysis.linear.common import FlutterSettings, LinearFlutter
from aeroharvest.analysis.linear.divergence import divergence_of_stack
from aeroharvest.analysis.linear.eigenvalues import (
    OSCILLATORY,
    eigenvalues_of_stack,
    oscillatory_growth,
    polish_eigenvalue,
)
from aeroharvest.model import AeroelasticSystem, Case
from aeroharvest.model.impedance_stack import ImpedanceStack
from aeroharvest.status import FlutterStatus


def _newton_hopf(
    stack: ImpedanceStack,
    speed: np.ndarray,
    omega: np.ndarray,
    rtol: float,
    iterations: int = 40,
):
    """Solve ``det Z(i omega, U) = 0`` for every case at once by Newton's method in ``(U, omega)``."""
    speed, omega = speed.astype(float).copy(), omega.astype(float).copy()
    converged = np.zeros(len(speed), dtype=bool)
    for _ in range(iterations):
        active = ~converged & np.isfinite(speed) & np.isfinite(omega)
        if not active.any():
            break
        idx = np.nonzero(active)[0]
        value, d_s, d_u = stack.take(idx).characteristic(1j * omega[idx], speed[idx])
        d_w = 1j * d_s
        # [[Re dF/dU, Re dF/dw], [Im dF/dU, Im dF/dw]] [dU, dw] = -[Re F, Im F]
        a, b, c, d = d_u.real, d_w.real, d_u.imag, d_w.imag
        det = a * d - b * c
        with np.errstate(divide="ignore", invalid="ignore"):
            du = (-value.real * d + value.imag * b) / det
            dw = (-value.imag * a + value.real * c) / det
        speed[idx] += du
        omega[idx] += dw
        done = (np.abs(du) <= rtol * np.abs(speed[idx])) & (np.abs(dw) <= rtol * np.abs(omega[idx]))
        converged[idx[done]] = True
    return speed, np.abs(omega), converged


def _eigenvalue_scan(coefficients, grid: np.ndarray, start=None, chunk: int = 24):
    """First crossing of an oscillatory mode per case on ``grid`` from the eigenvalues of ``A`` at
    every speed, each case from its own ``start`` index (default 0), up in chunks: the reference
    :func:`_scan` hands cases over to.

    Returns the bracket index (-1: none; -2: unstable at the first speed) and the growth rates and
    critical eigenvalues at both ends of the bracket.
    """
    a0, a1, a2 = coefficients
    n = a0.shape[0]
    start = np.zeros(n, dtype=np.int64) if start is None else np.asarray(start, dtype=np.int64)
    bracket = np.full(n, -1)
    low = np.zeros((n, 2))
    ends = np.zeros((n, 2), dtype=complex)
    previous_growth = np.full(n, np.nan)
    previous_critical = np.zeros(n, dtype=complex)
    active = np.nonzero(start < len(grid))[0]
    for offset in range(0, len(grid), chunk):
        active = active[start[active] + offset < len(grid)]
        if active.size == 0:
            break
        index = start[active, None] + offset + np.arange(chunk)[None, :]
        inside = index < len(grid)
        u = grid[np.minimum(index, len(grid) - 1)][:, :, None, None]
        matrices = a0[active, None] + u * a1[active, None] + u**2 * a2[active, None]
        growth, critical = oscillatory_growth(eigenvalues_of_stack(matrices))
        growth[~inside] = np.nan  # past the end: no crossing
        growth = np.concatenate([previous_growth[active, None], growth], axis=1)
        critical = np.concatenate([previous_critical[active, None], critical], axis=1)
        if offset == 0:
            unstable = (growth[:, 1] >= 0.0) & (start[active] == 0)
            bracket[active[unstable]] = -2
        crossing = (growth[:, :-1] < 0.0) & (growth[:, 1:] >= 0.0)
        found = crossing.any(axis=1) & (bracket[active] != -2)
        first = np.argmax(crossing, axis=1)
        for k in np.nonzero(found)[0]:
            j = first[k]
            case_index = active[k]
            bracket[case_index] = start[case_index] + offset + j - 1
            low[case_index] = growth[k, j : j + 2]
            ends[case_index] = critical[k, j : j + 2]
        previous_growth[active] = growth[:, -1]
        previous_critical[active] = critical[:, -1]
        active = active[(bracket[active] == -1)]
    return bracket, low, ends


def _at_speeds(coefficients, index: np.ndarray, speeds: np.ndarray) -> np.ndarray:
    """Eigenvalues of ``A`` of the cases ``index``, each at its own speed."""
    a0, a1, a2 = coefficients
    u = speeds[:, None, None]
    return eigenvalues_of_stack(a0[index] + u * a1[index] + u**2 * a2[index])


def _orlando_sign(values: np.ndarray) -> np.ndarray:
    """Sign of ``Delta_{n-1}`` from the eigenvalues (Orlando's formula, ``a_n > 0``), per row."""
    n = values.shape[-1]
    i, j = np.triu_indices(n, 1)
    sums = values[:, i] + values[:, j]
    with np.errstate(invalid="ignore", divide="ignore"):
        phases = np.prod(sums / np.abs(sums), axis=-1)  # unit factors: no overflow
    sign = np.where(phases.real < 0, -1.0, 1.0)
    return sign * (-1.0) ** (n * (n - 1) // 2)


#: Grid intervals per segment of the Hurwitz scan (one interpolation of ``a_k(U)`` each).
SEGMENT = 32


def _scan(stack: ImpedanceStack, coefficients, grid: np.ndarray, segment: int = SEGMENT):
    """First Hopf bracket per case on ``grid`` from the sign of the Hurwitz determinant.

    The lowest speed is checked by the Routh-Hurwitz test; where it does not show every root
    stable, the eigenvalues decide (unstable at the start; or a real root unstable, which leaves
    the case to the eigenvalue scan; or stable after all, and the sign of ``Delta_{n-1}`` to
    follow is theirs). Up to the first static divergence (``a_0`` through 0) no root is real and
    positive, so there is no neutral saddle and the first change of sign of ``Delta_{n-1}`` is
    the first crossing; from a divergence on, the case is left to the eigenvalue scan.

    Returns the bracket index (-1: none; -2: unstable at the first speed), the fraction of the
    bracket where ``Delta`` interpolates to zero and the frequency interpolated there from the
    Routh array (the refinement's starting point) and, for the cases left to
    :func:`_eigenvalue_scan`, the grid index to start it from (-1 for the others).
    """
    n = len(stack)
    bracket = np.full(n, -1)
    fraction = np.full(n, np.nan)
    omega = np.full(n, np.nan)
    handover = np.full(n, -1, dtype=np.int64)
    pencil, leading = stack.pencil_coefficients()
    degree = hurwitz.degree_bound(pencil)
    sign = np.ones(n)
    lower, delta, squared, ended = hurwitz.first_sign_change(
        pencil, leading, grid, sign, degree, segment, test_start=True
    )
    unclear = np.nonzero(ended == hurwitz.NOT_STABLE_AT_START)[0]
    if unclear.size:
        values = _at_speeds(coefficients, unclear, np.full(unclear.size, grid[0]))
        growth, _ = oscillatory_growth(values)
        bracket[unclear[growth >= 0.0]] = -2
        real_unstable = (growth < 0.0) & (values.real.max(axis=1) >= 0.0)
        handover[unclear[real_unstable]] = 0
        again = unclear[(growth < 0.0) & ~real_unstable]
        if again.size:  # stable after all: scan with the sign the eigenvalues give
            sign[again] = _orlando_sign(values[(growth < 0.0) & ~real_unstable])
            found = hurwitz.first_sign_change(
                pencil[again], leading[again], grid, sign[again], degree, segment, test_start=False
            )
            for whole, part in zip((lower, delta, squared, ended), found, strict=True):
                whole[again] = part
    pending = np.nonzero(ended != hurwitz.NOT_STABLE_AT_START)[0]
    lower, delta, squared, diverged = (
        lower[pending],
        delta[pending],
        squared[pending],
        ended[pending],
    )
    handover[pending[diverged == hurwitz.DIVERGENCE]] = lower[diverged == hurwitz.DIVERGENCE]
    crossing = (lower >= 0) & (diverged == hurwitz.SIGN_CHANGE)
    done = pending[crossing]
    bracket[done] = lower[crossing]
    (d0, d1), (w0, w1) = delta[crossing].T, squared[crossing].T
    with np.errstate(invalid="ignore", divide="ignore"):
        share = d0 / (d0 - d1)
    share = np.where(np.isfinite(share) & (share >= 0) & (share <= 1), share, 0.5)
    fraction[done] = share
    with np.errstate(invalid="ignore"):
        # from the lower end alone where the upper one is past the Routh array's reach
        omega[done] = np.sqrt(np.where(np.isfinite(w1), w0 + share * (w1 - w0), w0))
    late = np.nonzero(handover > 0)[0]
    if late.size:  # the eigenvalue scan from where the Hurwitz scan stopped, if still stable there
        growth, _ = oscillatory_growth(_at_speeds(coefficients, late, grid[handover[late]]))
        handover[late[growth >= 0.0]] = 0
    return bracket, fraction, omega, handover


def _refine(stack, grid, bracket, fraction, omega, rtol, iterations=40):
    """Newton's method from the brackets' guesses; also whether it ended in (or next to) them."""
    lo, hi = grid[bracket], grid[bracket + 1]
    width = hi - lo
    speed, frequency, ok = _newton_hopf(stack, lo + fraction * width, omega, rtol, iterations)
    ok &= (speed >= lo - 0.5 * width) & (speed <= hi + 0.5 * width) & (frequency > OSCILLATORY)
    return speed, frequency, ok


def _eigenvalue_path(stack, coefficients, grid, cases, index, start, rtol):
    """The eigenvalue scan's bracket (from grid index ``start``), refined by Newton, bisection
    where it fails, for the cases ``index`` the Hurwitz scan leaves to it. Returns brackets,
    speeds and frequencies."""
    bracket, growth, critical = _eigenvalue_scan(tuple(a[index] for a in coefficients), grid, start)
    speed = np.full(index.size, np.nan)
    omega = np.full(index.size, np.nan)
    found = np.nonzero(bracket >= 0)[0]
    if found.size:
        g0, g1 = growth[found, 0], growth[found, 1]
        fraction = -g0 / (g1 - g0)
        w0, w1 = np.abs(critical[found, 0].imag), np.abs(critical[found, 1].imag)
        speed[found], omega[found], ok = _refine(
            stack.take(index[found]),
            grid,
            bracket[found],
            fraction,
            w0 + fraction * (w1 - w0),
            rtol,
        )
        for j in found[~ok]:
            k = bracket[j]
            speed[j], omega[j] = _bisect_hopf(cases[index[j]], grid[k], grid[k + 1])
    return bracket, speed, omega


def _critical_check(coefficients, index, speed, omega):
    """At each reported speed: ``Re`` of the eigenvalue of ``A`` nearest ``i omega``, and the
    largest growth rate of the other oscillatory modes (its conjugate left out)."""
    values = _at_speeds(coefficients, index, speed)
    rows = np.arange(index.size)
    nearest = np.argmin(np.abs(values - 1j * omega[:, None]), axis=1)
    mirror = np.argmin(np.abs(values + 1j * omega[:, None]), axis=1)
    others = values.copy()
    others[rows, nearest] = others[rows, mirror] = np.nan  # growth below ignores nan entries
    growth = np.where(np.abs(others.imag) > OSCILLATORY, others.real, -np.inf)
    return values[rows, nearest].real, growth.max(axis=1)


def state_space_flutter(cases: list[Case], settings: FlutterSettings) -> list[LinearFlutter]:
    """Linear flutter of time-domain cases, vectorised over the cases of each state layout.

    The first crossing of each case is bracketed by the sign of the Hurwitz determinant up the
    grid (module docstring), refined by Newton's method on ``det Z(i omega, U) = 0`` for all cases
    together, and checked with the eigenvalues of ``A`` at the speed found. Cases the Hurwitz scan
    cannot decide take the eigenvalue scan up the grid, with bisection on the polished growth
    rate where Newton fails.
    """
    if len({case.state_labels for case in cases}) > 1:  # one stack per state layout
        return grouped(
            cases,
            lambda case: case.state_labels,
            lambda group: state_space_flutter(group, settings),
        )
    stack = ImpedanceStack.from_cases(cases)
    grid = settings.grid()
    coefficients = stack.state_matrix_coefficients()
    bracket, fraction, guess, handover = _scan(stack, coefficients, grid)
    divergence = divergence_of_stack(stack, settings)
    speed = np.full(len(cases), np.nan)
    omega = np.full(len(cases), np.nan)
    found = np.nonzero(bracket >= 0)[0]
    if found.size:
        # from the scan's guess Newton converges in about 5 steps where it converges at all
        speed[found], omega[found], ok = _refine(
            stack.take(found),
            grid,
            bracket[found],
            fraction[found],
            guess[found],
            settings.rtol,
            iterations=12,
        )
        missed = found[~ok]
        if missed.size:
            # the Routh array's frequency is off where a root sits next to 0 (an open circuit's
            # electrical pole): start again from the critical eigenvalue at the guessed speed
            k = bracket[missed]
            at = grid[k] + fraction[missed] * (grid[k + 1] - grid[k])
            _, critical = oscillatory_growth(_at_speeds(coefficients, missed, at))
            speed[missed], omega[missed], ok = _refine(
                stack.take(missed),
                grid,
                k,
                fraction[missed],
                np.abs(critical.imag),
                settings.rtol,
            )
            handover[missed[~ok]] = 0
    check = np.full(len(cases), np.nan)
    flutters = np.nonzero(np.isfinite(speed) & (handover < 0))[0]
    if flutters.size:
        check[flutters], others = _critical_check(
            coefficients, flutters, speed[flutters], omega[flutters]
        )
        # another oscillatory mode already unstable at the Hopf point: the growth turned >= 0
        # before without crossing the axis (a pair born unstable), which the eigenvalue scan sees
        handover[flutters[others >= 0.0]] = 0
    index = np.nonzero(handover >= 0)[0]
    if index.size:
        bracket[index], speed[index], omega[index] = _eigenvalue_path(
            stack, coefficients, grid, cases, index, handover[index], settings.rtol
        )
        again = index[np.isfinite(speed[index])]
        if again.size:
            check[again], _ = _critical_check(coefficients, again, speed[again], omega[again])
    # Python numbers once for all, not a NumPy scalar per access (the scan costs as little)
    divergence, bracket, speed, omega, check = (
        values.tolist() for values in (divergence, bracket, speed, omega, check)
    )
    results = []
    for i, case in enumerate(cases):
        div = None if math.isnan(divergence[i]) else divergence[i]
        if bracket[i] < 0:
            status, message = (
                (
                    FlutterStatus.UNSTABLE_AT_START,
                    f"an oscillatory mode is already unstable at the lowest "
                    f"speed {grid[0]:g}; {FlutterStatus.UNSTABLE_AT_START.hint}",
                )
                if bracket[i] == -2
                else (
                    FlutterStatus.STABLE,
                    f"no oscillatory mode crosses to instability up to speed "
                    f"{grid[-1]:g}; {FlutterStatus.STABLE.hint}",
                )
            )
            results.append(
                LinearFlutter(
                    case=case,
                    speed=None,
                    frequency=None,
                    divergence_speed=div,
                    status=status,
                    critical_real_part=None,
                    settings=settings,
                    message=message,
                )
            )
            continue
        message = "flutter (Hopf point) found"
        if div is not None and div < speed[i]:
            message += f"; note that static divergence comes first, at {div:.10g}"
        results.append(
            LinearFlutter(
                case=case,
                speed=float(speed[i]),
                frequency=float(omega[i]),
                divergence_speed=div,
                status=FlutterStatus.FLUTTER,
                critical_real_part=float(check[i]),
                settings=settings,
                message=message,
            )
        )
    return results


def _bisect_hopf(case: Case, low: float, high: float) -> tuple[float, float]:
    """Fallback: bisection on the polished critical growth rate."""
    system = AeroelasticSystem(case)

    def critical(u: float) -> complex:
        _, crit = oscillatory_growth(eigenvalues_of_stack(system.state_matrix(u)[None]))
        return polish_eigenvalue(system, complex(crit[0]), u)

    speed = brentq(lambda u: critical(u).real, low, high, xtol=1e-300, rtol=1e-15, maxiter=200)
    return float(speed), float(abs(critical(speed).imag))
