"""Flutter, divergence and V-g-f of frequency-domain aerodynamics (exact Theodorsen).

A frequency-domain model has no state matrix ``A(U)``, only the impedance ``Z(s, U)`` of the
section (structure + exact Theodorsen loads + harvester, :meth:`AeroelasticSystem.impedance`).

Flutter. ``det Z(i omega, U) = 0`` is solved for ``(U, omega)`` by Newton's method with the exact
``C(k)`` and its derivative (:func:`~aeroharvest.model.aerodynamics.theodorsen_function_derivative`),
started from the Jones-Wagner flutter point of the same section (same ``mu``, ``a``, structure and
harvester; with :attr:`FlutterSettings.compare_theodorsen`, from the Peters or Jones-Wagner point
being compared). That it is the *first* crossing is made sure by a p-k scan up the same grid as
the time-domain search (:meth:`FlutterSettings.grid`): the Newton point is accepted only inside the
first grid interval where a p-k growth rate turns non-negative; otherwise Newton restarts from
that interval, with bisection on the p-k growth rate as the last resort.

p-k method (Hassig 1971). At speed ``U`` and for each of the section's two modes, ``C`` is frozen
at ``k = Im p / U`` and the eigenvalues of the structural + harvester + aerodynamic pencil
``(M p^2 + D(k) p + K(k)) q = 0`` (with the circuit's state) are computed; the one nearest the
mode's previous value is taken and ``k`` updated, until ``k`` converges (secant on
``Im p(k)/U - k``). At a flutter point ``p = i omega`` exactly, so the p-k growth rate there is 0:
the check reported in :attr:`LinearFlutter.critical_real_part`. Away from it the p-k growth is the
classical approximation of the damping (exact only at ``Re p = 0``); the V-g-f diagram of
:func:`pk_eigenvalue_sweep` is that.

Divergence. ``C(0) = 1``, so the static stiffness is the quasi-steady one, ``Z0 + U^2 Z2``, and the
closed form of :mod:`aeroharvest.analysis.linear.divergence` applies unchanged.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.optimize import brentq

from aeroharvest.analysis.linear.common import FlutterSettings, LinearFlutter, flutter_point
from aeroharvest.analysis.linear.divergence import divergence_speeds
from aeroharvest.analysis.linear.eigenvalues import (
    OSCILLATORY,
    EigenvalueSweep,
    eigenvalues_of_stack,
)
from aeroharvest.analysis.linear.state_space import state_space_flutter
from aeroharvest.model import AeroelasticSystem, Case
from aeroharvest.model.aerodynamics import TheodorsenAerodynamics, UnsteadyAerodynamics
from aeroharvest.status import FlutterStatus

#: Relative change of ``k`` at which the p-k iteration stops.
PK_TOLERANCE = 1e-14


PK_ITERATIONS = 60


class _Section:
    """Structure + frequency-domain aerodynamics + harvester of one case, for many evaluations."""

    def __init__(self, case: Case):
        # dispatched here for the frequency-domain model alone: exact Theodorsen
        assert isinstance(case.aero, TheodorsenAerodynamics)
        self.case = case
        self.aero = case.aero
        self.system = AeroelasticSystem(case)
        structure = case.structure
        self.structural = (
            structure.mass_matrix(),
            structure.damping_matrix(),
            structure.stiffness_matrix(),
        )
        self.harvester = None if case.harvester is None else case.harvester.loads()
        self.size = 4 + (0 if self.harvester is None else self.harvester.internal_state_count)

    def characteristic(self, s: complex, speed: float) -> tuple[complex, complex, complex, float]:
        """``det Z``, its derivatives in ``s`` and ``U``, and the size of its cancelling terms."""
        mass, damping, stiffness = self.structural
        z, z_s, z_u = self.aero.impedance_derivatives(s, speed)
        z = z + mass * s**2 + damping * s + stiffness
        z_s = z_s + 2.0 * mass * s + damping
        if self.harvester is not None:
            h, h_s = self.harvester.impedance(s)
            z, z_s = z + h, z_s + h_s

        def ddet(dz):
            return dz[0, 0] * z[1, 1] + z[0, 0] * dz[1, 1] - dz[0, 1] * z[1, 0] - z[0, 1] * dz[1, 0]

        det = z[0, 0] * z[1, 1] - z[0, 1] * z[1, 0]
        scale = abs(z[0, 0] * z[1, 1]) + abs(z[0, 1] * z[1, 0])
        return complex(det), complex(ddet(z_s)), complex(ddet(z_u)), float(scale)

    def pk_matrix(self, speed: float, reduced_frequency: float) -> np.ndarray:
        """State matrix of the pencil with ``C`` frozen at ``reduced_frequency`` (complex)."""
        mass, damping, stiffness = self.structural
        frozen = self.aero.frozen_loads(speed, reduced_frequency)
        inverse_mass = np.linalg.inv(mass + frozen.mass)
        matrix = np.zeros((self.size, self.size), dtype=complex)
        matrix[0:2, 2:4] = np.eye(2)
        matrix[2:4, 0:2] = -inverse_mass @ (stiffness + frozen.stiffness)
        matrix[2:4, 2:4] = -inverse_mass @ (damping + frozen.damping)
        if self.harvester is not None:
            h = self.harvester
            matrix[2:4, 4:] = inverse_mass @ h.output
            matrix[4:, 0:2] = h.input_displacement
            matrix[4:, 2:4] = h.input_velocity
            matrix[4:, 4:] = h.dynamics
        return matrix

    def _nearest(self, speed: float, reduced_frequency: float, reference: complex) -> complex:
        values = eigenvalues_of_stack(self.pk_matrix(speed, reduced_frequency)[None])[0]
        return complex(values[np.argmin(np.abs(values - reference))])

    def still_air_modes(self) -> list[complex]:
        """The two section modes at ``U = 0`` (apparent mass only), upper half-plane."""
        values = eigenvalues_of_stack(self.pk_matrix(0.0, 0.0)[None])[0]
        upper = values[values.imag >= 0.0]
        upper = upper[np.argsort(-upper.imag)][:2]
        return sorted((complex(v) for v in upper), key=lambda v: (v.imag, v.real))

    def pk_root(self, speed: float, guess: complex) -> complex:
        """The p-k root of the mode that was at ``guess`` (module docstring)."""
        if speed == 0.0:
            return self._nearest(0.0, 0.0, guess)

        def frequency_of(p: complex) -> float:
            return max(p.imag, 0.0) / speed

        k_old = frequency_of(guess)
        p = self._nearest(speed, k_old, guess)
        g_old = frequency_of(p) - k_old
        k = k_old + g_old
        for _ in range(PK_ITERATIONS):
            p = self._nearest(speed, k, p)
            g = frequency_of(p) - k
            if abs(g) <= PK_TOLERANCE * max(k, 1e-6):
                break
            step = -g * (k - k_old) / (g - g_old) if g != g_old else g
            k_new = k + step
            if not math.isfinite(k_new) or k_new < 0.0:
                k_new = k + g  # plain fixed-point step
            k_old, g_old, k = k, g, k_new
        return p

    def pk_modes(self, speed: float, guesses: list[complex]) -> list[complex]:
        return [self.pk_root(speed, g) for g in guesses]


def _growth(modes: list[complex]) -> tuple[float, int]:
    """Largest real part among the oscillatory modes and which mode has it (-inf, -1: none)."""
    best, which = -np.inf, -1
    for j, p in enumerate(modes):
        if abs(p.imag) > OSCILLATORY and p.real > best:
            best, which = p.real, j
    return best, which


def _pk_scan(section: _Section, grid: np.ndarray):
    """First grid interval where a p-k growth rate turns >= 0: ``(index, modes_lo, modes_hi)``.

    ``index`` is -2 if unstable at the first speed, -1 if no crossing up to the last.
    """
    modes = section.pk_modes(float(grid[0]), section.still_air_modes())
    previous, _ = _growth(modes)
    if previous >= 0.0:
        return -2, modes, modes
    for j in range(1, len(grid)):
        current = section.pk_modes(float(grid[j]), modes)
        growth, _ = _growth(current)
        if growth >= 0.0:
            return j - 1, modes, current
        modes = current
    return -1, modes, modes


def _newton(section: _Section, speed: float, omega: float, rtol: float):
    """Newton's method on ``det Z(i omega, U) = 0`` in ``(U, omega)``; ``(U, omega, converged)``."""
    for _ in range(60):
        value, d_s, d_u, _ = section.characteristic(1j * omega, speed)
        d_w = 1j * d_s
        a, b, c, d = d_u.real, d_w.real, d_u.imag, d_w.imag
        det = a * d - b * c
        if det == 0.0 or not math.isfinite(det):
            return speed, omega, False
        du = (-value.real * d + value.imag * b) / det
        dw = (-value.imag * a + value.real * c) / det
        speed, omega = speed + du, omega + dw
        if not (math.isfinite(speed) and math.isfinite(omega)) or speed <= 0.0:
            return speed, omega, False
        if abs(du) <= rtol * abs(speed) and abs(dw) <= rtol * abs(omega):
            return speed, abs(omega), True
    return speed, abs(omega), False


def _bisect(section: _Section, low: float, high: float, start: complex) -> tuple[float, float]:
    """Fallback: bisection on the p-k growth rate of the mode that was at ``start`` at ``low``."""

    def root(u: float) -> complex:
        return section.pk_root(u, start)

    speed = brentq(lambda u: root(u).real, low, high, xtol=1e-300, rtol=1e-15, maxiter=200)
    return float(speed), float(abs(root(speed).imag))


def jones_wagner_twin(case: Case) -> Case:
    """``case`` with R.T. Jones' Wagner approximation (same ``mu``, ``a``; lag states at rest)."""
    return dataclasses.replace(
        case,
        aero=UnsteadyAerodynamics(mu=case.aero.mu, a=case.aero.a, max_pitch=case.aero.max_pitch),
        initial=dataclasses.replace(case.initial, x1=0.0, x2=0.0),
    )


def theodorsen_twin(case: Case) -> Case:
    """``case`` with exact Theodorsen aerodynamics (same ``mu``, ``a``, structure, harvester)."""
    return dataclasses.replace(
        case,
        aero=TheodorsenAerodynamics(mu=case.aero.mu, a=case.aero.a, max_pitch=case.aero.max_pitch),
        initial=dataclasses.replace(case.initial, x1=0.0, x2=0.0),
    )


def _solve(
    case: Case,
    settings: FlutterSettings,
    start: tuple[float, float] | None,
    divergence: float | None,
) -> LinearFlutter:
    section = _Section(case)
    grid = settings.grid()
    index, low_modes, high_modes = _pk_scan(section, grid)
    if index < 0:
        status, message = (
            (
                FlutterStatus.UNSTABLE_AT_START,
                f"a mode's p-k growth rate is already >= 0 at the lowest speed {grid[0]:g}; "
                f"{FlutterStatus.UNSTABLE_AT_START.hint}",
            )
            if index == -2
            else (
                FlutterStatus.STABLE,
                f"no mode's p-k growth rate crosses zero up to speed {grid[-1]:g}; "
                f"{FlutterStatus.STABLE.hint}",
            )
        )
        return LinearFlutter(
            speed=None,
            frequency=None,
            status=status,
            message=message,
            critical_real_part=None,
            case=case,
            divergence_speed=divergence,
            settings=settings,
        )
    low, high = float(grid[index]), float(grid[index + 1])
    _, mode = _growth(high_modes)
    p_low, p_high = low_modes[mode], high_modes[mode]
    fraction = -p_low.real / (p_high.real - p_low.real)
    guesses = [] if start is None else [start]
    guesses.append(
        (low + fraction * (high - low), p_low.imag + fraction * (p_high.imag - p_low.imag))
    )
    width = high - low
    for guess in guesses:
        speed, omega, ok = _newton(section, guess[0], guess[1], settings.rtol)
        if ok and low - 0.5 * width <= speed <= high + 0.5 * width and omega > OSCILLATORY:
            how = "Newton on det Z(i omega, U) = 0 with the exact C(k)"
            break
    else:
        speed, omega = _bisect(section, low, high, p_low)
        how = "bisection on the p-k growth rate (Newton did not converge in the bracket)"
    check = section.pk_root(speed, 1j * omega)
    value, _, _, scale = section.characteristic(1j * omega, speed)
    message = f"flutter found ({how}); the first crossing, by a p-k scan of the grid"
    if divergence is not None and divergence < speed:
        message += f"; note that static divergence comes first, at {divergence:.10g}"
    return LinearFlutter(
        speed=float(speed),
        frequency=float(omega),
        status=FlutterStatus.FLUTTER,
        message=message,
        critical_real_part=float(check.real),
        characteristic_residual=float(abs(value) / scale) if scale else None,
        case=case,
        divergence_speed=divergence,
        settings=settings,
    )


def theodorsen_flutter_batch(
    cases: list[Case],
    settings: FlutterSettings,
    starts: list[tuple[float, float] | None] | None = None,
) -> list[LinearFlutter]:
    """Exact-Theodorsen flutter of ``cases`` (module docstring).

    Parameters
    ----------
    cases
        Cases with frequency-domain aerodynamics.
    settings
        Grid (for the p-k scan that makes sure of the first crossing) and Newton tolerance.
    starts
        ``(speed, frequency)`` to start Newton from, per case (None: none); by default the
        Jones-Wagner flutter point of each case's twin (:func:`jones_wagner_twin`), found for all
        cases at once by the vectorised time-domain search.

    Returns
    -------
    list of LinearFlutter
        As :func:`~aeroharvest.analysis.linear.dispatch.linear_flutter`, with ``critical_real_part`` the
        p-k growth rate at the reported speed and ``characteristic_residual`` the relative
        ``|det Z(i omega, U)|`` there.
    """
    cases = list(cases)
    plain = dataclasses.replace(settings, compare_theodorsen=False)
    if starts is None:
        twins = state_space_flutter([jones_wagner_twin(case) for case in cases], plain)
        starts = [flutter_point(r) for r in twins]
    divergence = divergence_speeds(cases, settings)
    return [
        _solve(case, settings, start, None if np.isnan(div) else float(div))
        for case, start, div in zip(cases, starts, divergence, strict=True)
    ]


def _path(speeds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Speeds to march through (from rest) so that each step is small; where the asked ones are.

    Steps are at most 0.05 below 1 and 5% above it: the p-k roots are followed by continuity.
    """
    path = [0.0]
    where = []
    for target in speeds:
        current = path[-1]
        relative = abs(math.log(max(target, 1.0) / max(current, 1.0))) / math.log(1.05)
        absolute = abs(min(target, 1.0) - min(current, 1.0)) / 0.05
        count = max(1, math.ceil(max(relative, absolute)))
        path.extend(np.linspace(current, target, count + 1)[1:].tolist())
        where.append(len(path) - 1)
    return np.array(path), np.array(where)


def pk_eigenvalue_sweep(case: Case, speeds: np.ndarray) -> EigenvalueSweep:
    """V-g-f of a frequency-domain case by the p-k method (module docstring).

    Returns
    -------
    EigenvalueSweep
        ``method = "p-k"``; four columns, the two section modes and their conjugates, ordered at
        the first speed by frequency as for ``A(U)`` and followed by continuity (each p-k root
        starts from the previous speed's). The harvester's real pole is not a p-k root (``k = 0``
        there) and is not included.
    """
    section = _Section(case)
    path, where = _path(np.asarray(speeds, dtype=float))
    modes = section.still_air_modes()
    found = np.empty((len(path), 2 * len(modes)), dtype=complex)
    for j, u in enumerate(path):
        modes = section.pk_modes(float(u), modes)
        found[j] = [value for p in modes for value in (p, p.conjugate())]
    values = found[where]
    order = np.lexsort((values[0].real, values[0].imag))
    return EigenvalueSweep(case=case, speeds=speeds, eigenvalues=values[:, order], method="p-k")
