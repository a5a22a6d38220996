"""Periodic orbits by multiple shooting: the problem in scaled unknowns, Newton's method, the Floquet
multipliers.

A cycle of period ``T`` at parameter ``p`` is found by **multiple shooting**: the period is cut into
``m`` segments whose starts ``x_0 .. x_{m-1}`` are unknowns, with

    x_{i+1} - Phi(x_i, T/m; p) = 0   (i = 0 .. m-1, x_m = x_0),
    sum_i f(x_i^ref) . (x_i - x_i^ref) = 0                  (phase, against the last point),
    tau . (X - X^ref) - ds = 0                               (pseudo-arclength),

for ``X = (x_0, .., x_{m-1}, T, p)`` (scaled). ``Phi`` is a fixed number of steps of a Runge-Kutta
tableau on the compiled kernels, and its derivative comes from the same steps applied to the
variational equations (:func:`aeroharvest.integrators.driver.flow`): the exact derivative of the
discrete map, so Newton's method converges quadratically. Multiple shooting, not orthogonal
collocation: the kernels the rest of the package is verified on do the work (one description of
the vector field, freeplay switches located), a handful of states needs no sparse linear algebra,
and splitting the period keeps the problem well conditioned for the moderately unstable cycles of
a subcritical branch. The monodromy matrix is the product of the segments' derivatives; its
eigenvalues are the **Floquet multipliers** (one of them 1, along the orbit), hence stability.

The residual and Jacobian rows of a shooting call (:func:`shooting_rows`), Newton's bordered update
(:func:`newton_step`) and the monodromy are compiled, so that a Newton iteration spends its time in
the shooting kernels rather than in the interpreter.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numba as nb
import numpy as np

from aeroharvest.integrators import codegen
from aeroharvest.integrators.tableaus import TABLEAUS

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


class ShootingOptions(Protocol):
    """What the shooting problem reads of its settings (:class:`ShootingSettings`, and the
    continuation's settings, have it)."""

    # read-only members, so that frozen dataclasses follow the protocol
    @property
    def segments(self) -> int: ...
    @property
    def steps_per_segment(self) -> int: ...
    @property
    def tableau(self) -> str: ...
    @property
    def tolerance(self) -> float: ...
    @property
    def max_iterations(self) -> int: ...
    @property
    def parameter_scale(self) -> float | None: ...


@dataclass(frozen=True, kw_only=True)
class ShootingSettings:
    """The shooting of one cycle: ``segments`` per period, ``steps_per_segment`` fixed steps of
    ``tableau`` in each, Newton's ``tolerance`` (largest scaled residual) and ``max_iterations``;
    ``parameter_scale`` is the parameter's unit in the unknowns (None: its value)."""

    segments: int = 4
    steps_per_segment: int = 60
    tableau: str = "tsit5"
    tolerance: float = 1e-10
    max_iterations: int = 8
    parameter_scale: float | None = None


class ShootingProblem:
    """The multiple-shooting problem of one branch, in scaled unknowns
    ``X = (x_0/scale, .., x_{m-1}/scale, T/T0, p/p_scale)``."""

    def __init__(
        self, family, settings: ShootingOptions, scale, period, value, parameter_scale=None
    ):
        self.family = family
        self.settings = settings
        self.m = settings.segments
        self.n = len(scale)
        self.scale = np.asarray(scale, dtype=float)
        self.period_scale = float(period)
        # the settings' unit first, then the caller's (the parameter's own magnitude), then the
        # value itself, at least 1e-3
        if settings.parameter_scale is not None:
            self.value_scale = float(settings.parameter_scale)
        elif parameter_scale is not None:
            self.value_scale = float(parameter_scale)
        else:
            self.value_scale = max(abs(float(value)), 1e-3)
        self._fields: dict[float, tuple] = {}
        self._direction: tuple[bytes, np.ndarray] | None = None

    # packing
    def pack(self, states: np.ndarray, period: float, value: float) -> np.ndarray:
        return np.concatenate(
            [(states / self.scale).ravel(), [period / self.period_scale, value / self.value_scale]]
        )

    def unpack(self, x: np.ndarray) -> tuple[np.ndarray, float, float]:
        states = x[: self.m * self.n].reshape(self.m, self.n) * self.scale
        return states, float(x[-2] * self.period_scale), float(x[-1] * self.value_scale)

    def _prepared(self, value: float):
        """The field at ``value``, its kernel's arguments and derivatives in the parameter:
        kept for the last few values (Newton with the parameter held asks for one value often)."""
        found = self._fields.get(value)
        if found is None:
            field_ = self.family.field(value)
            d_matrix, d_vectors, exact = self.family.derivatives(value)
            arrays = tuple(
                np.ascontiguousarray(a)
                for a in (field_.matrix, field_.vectors(), field_.parameters(), d_matrix, d_vectors)
            )
            kernel = codegen.shooting_kernel(TABLEAUS[self.settings.tableau], field_)
            found = (field_, arrays, exact, kernel)
            if len(self._fields) >= 8:
                self._fields.pop(next(iter(self._fields)))
            self._fields[value] = found
        return found

    def _shoot(self, value: float, states: np.ndarray, period: float):
        """Every segment at once (one compiled call): ends, ``f`` there, the segments'
        derivatives in the states and in the parameter."""
        field_, arrays, exact, kernel = self._prepared(value)
        ends, f_ends, tangents, d_value, status = kernel(
            *arrays,
            np.ascontiguousarray(states),
            period / (self.m * self.settings.steps_per_segment),
            self.settings.steps_per_segment,
        )
        if status != 0:
            return None
        if not exact:  # the parameter moves a shape (a freeplay gap): differences of the flows
            step = 1e-6 * self.value_scale
            ends_pm = []
            for shifted in (value + step, value - step):
                f_shifted = self.family.field(shifted)
                shifted_kernel = codegen.shooting_kernel(TABLEAUS[self.settings.tableau], f_shifted)
                zero_m = np.zeros((self.n, self.n))
                zero_v = np.zeros_like(f_shifted.vectors())
                ends_pm.append(
                    shifted_kernel(
                        np.ascontiguousarray(f_shifted.matrix),
                        np.ascontiguousarray(f_shifted.vectors()),
                        np.ascontiguousarray(f_shifted.parameters()),
                        zero_m,
                        zero_v,
                        np.ascontiguousarray(states),
                        period / (self.m * self.settings.steps_per_segment),
                        self.settings.steps_per_segment,
                    )[0]
                )
            d_value = (ends_pm[0] - ends_pm[1]) / (2 * step)
        return field_, ends, f_ends, tangents, d_value

    def evaluate(self, x: np.ndarray, reference: np.ndarray | None):
        """Residual rows of the cycle and the phase, their Jacobian ``(mn+1, mn+2)``, and the
        segments' derivatives (for the monodromy). ``reference`` (scaled) fixes the phase; None
        for the first point, which takes the phase ``f(x_0)[phase_index] = 0`` instead."""
        states, period, value = self.unpack(x)
        if period <= 0 or not np.all(np.isfinite(x)):
            return None
        admits = getattr(self.family, "admits", None)
        if admits is not None and admits(value) is not None:
            return None  # Newton strayed outside the parameter's valid range: no point there
        shot = self._shoot(value, states, period)
        if shot is None:
            return None
        field_, ends, f_ends, tangents, d_value = shot
        n = self.n
        if reference is None:
            direction = reference_states = np.zeros((self.m, n))
        else:
            direction = self.phase_direction(reference)
            reference_states = reference[: self.m * n].reshape(self.m, n)
        residual, jac = shooting_rows(
            states,
            ends,
            f_ends,
            tangents,
            d_value,
            self.scale,
            self.period_scale / self.m,
            self.value_scale,
            direction,
            reference_states,
        )
        if reference is None:  # the first point: f(x_0)[phase_index] = 0
            k = self.family.phase_index
            jac[-1, :n] = field_.jacobian(states[0])[k] * self.scale
            residual[-1] = field_(states[0])[k]
        return residual, jac, tangents

    def phase_direction(self, reference: np.ndarray) -> np.ndarray:
        """The unit flow direction at ``reference`` (scaled, ``(m, n)``): the phase row of
        the points that take ``reference`` as theirs is orthogonal to it."""
        key = reference.tobytes()
        if self._direction is not None and self._direction[0] == key:
            return self._direction[1]
        states, _, value = self.unpack(reference)
        direction = self._prepared(value)[0](states) / self.scale
        direction = direction / np.linalg.norm(direction)
        self._direction = (key, direction)  # Newton's iterations share their reference
        return direction

    def measure(self, x: np.ndarray):
        """The measures of the cycle at ``x``: one compiled run over the period that integrates
        the moments of the state and keeps each state's extremes (no history stored)."""
        states, period, value = self.unpack(x)
        field_, arrays, _, _ = self._prepared(value)
        steps = self.m * self.settings.steps_per_segment
        kernel = codegen.moments_kernel(TABLEAUS[self.settings.tableau], field_)
        s_yy, s_fy, s_ff, highs, lows, y_end = kernel(
            *arrays[:3],
            np.ascontiguousarray(states[0]),
            period / steps,
            steps,
        )
        return self.family.measure_moments(
            value,
            period,
            s_yy / period,
            s_fy / period,
            s_ff / period,
            highs,
            lows,
            states[0],
            y_end,
        )


def solve_or_none(matrix: np.ndarray, rhs: np.ndarray) -> np.ndarray | None:
    try:
        out = np.linalg.solve(matrix, rhs)
    except np.linalg.LinAlgError:
        return None
    return out if np.all(np.isfinite(out)) else None


def _step(jac, residual, tangent=None, arc_residual: float = 0.0) -> np.ndarray | None:
    """Newton's update (:func:`newton_step`): bordered by the arclength row
    ``tangent``, or with the parameter held where there is none; None where it is singular."""
    fixed = tangent is None
    try:
        out = newton_step(jac, residual, residual[:0] if fixed else tangent, arc_residual, fixed)
    except np.linalg.LinAlgError:
        return None
    return out if np.all(np.isfinite(out)) else None


@dataclass(frozen=True, eq=False)
class Solution:
    """Where Newton's method converged: the scaled unknowns ``x``, the cycle and phase rows'
    Jacobian there, the segments' derivatives (the monodromy's factors) and the iterations."""

    x: np.ndarray
    jacobian: np.ndarray  # the (mn+1, mn+2) rows of cycle and phase at x
    runs: np.ndarray  # the segments' derivatives, (m, n, n)
    iterations: int


def newton(
    problem: ShootingProblem,
    guess: np.ndarray,
    reference: np.ndarray | None,
    *,
    arclength: tuple[np.ndarray, np.ndarray, float] | None = None,
    fixed_value: bool = False,
    on_residual: Callable[[float], None] | None = None,
) -> Solution | None:
    """Newton on the cycle and phase rows plus either the arclength row ``(x_ref, tau, ds)`` or
    ``p`` held fixed; None where it does not converge to the settings' tolerance (each
    iteration's residual goes to ``on_residual``, to say how close it came)."""
    x = guess.copy()
    settings = problem.settings
    previous = np.inf
    for iteration in range(1, settings.max_iterations + 1):
        found = problem.evaluate(x, reference)
        if found is None:
            return None
        residual, jac, runs = found
        norm = float(np.max(np.abs(residual)))
        if not fixed_value:
            assert arclength is not None  # the arclength row is given wherever the value is free
            x_ref, tau, ds = arclength
            arc = float(tau @ (x - x_ref) - ds)
            norm = max(norm, abs(arc))
        if on_residual is not None:
            on_residual(norm)
        if norm < settings.tolerance:
            return Solution(x=x, jacobian=jac, runs=runs, iterations=iteration - 1)
        if norm > 1e3 * previous and iteration > 2:
            return None
        previous = norm
        delta = _step(jac, residual) if fixed_value else _step(jac, residual, tau, arc)
        if delta is None:
            return None
        if fixed_value:
            x[:-1] += delta
        else:
            x += delta
    found = problem.evaluate(x, reference)
    if found is None:
        return None
    residual, jac, runs = found
    extra = []
    if not fixed_value:
        assert arclength is not None
        extra.append(arclength[1] @ (x - arclength[0]) - arclength[2])
    norm = float(np.max(np.abs(np.concatenate([residual, extra]))))
    if on_residual is not None:
        on_residual(norm)
    if norm < settings.tolerance:
        return Solution(x=x, jacobian=jac, runs=runs, iterations=settings.max_iterations)
    return None


def tangent(jac: np.ndarray, previous: np.ndarray | None) -> np.ndarray:
    """The unit null vector of the cycle and phase rows, oriented along ``previous``.

    Parameters
    ----------
    jac : numpy.ndarray
        The ``(mn+1, mn+2)`` rows' Jacobian at a point of a branch.
    previous : numpy.ndarray or None
        The previous point's tangent (the new one is the solution bordered by it, on its side),
        or None for the first point.

    Returns
    -------
    numpy.ndarray
        ``(mn+2,)``, of unit length.
    """
    tau = None
    if previous is not None:
        tau = solve_or_none(
            np.vstack([jac, previous[None, :]]), np.concatenate([np.zeros(len(jac)), [1.0]])
        )
    if tau is None:  # the first point, or a singular bordered system: the SVD's null vector
        tau = np.linalg.svd(jac)[2][-1]
    tau = tau / np.linalg.norm(tau)
    return -tau if previous is not None and tau @ previous < 0 else tau


def split_multipliers(
    values: np.ndarray, vectors: np.ndarray | None = None, flow: np.ndarray | None = None
) -> tuple[complex, np.ndarray]:
    """The trivial multiplier and the others, largest modulus first.

    The trivial one is the eigenvalue whose eigenvector lies along the flow ``f(x_0)`` (``M f =
    f`` exactly), where the eigenvectors and the flow are given: near a fold or a branch point
    another multiplier is as near 1, and the nearest would be either. Without them, the nearest 1.
    """
    if vectors is not None and flow is not None and np.linalg.norm(flow) > 0:
        alignment = np.abs(flow @ vectors) / np.maximum(np.linalg.norm(vectors, axis=0), 1e-300)
        k = int(np.argmax(alignment))
    else:
        k = int(np.argmin(np.abs(values - 1.0)))
    others = np.delete(values, k)
    return values[k], others[np.argsort(-np.abs(others))]


def floquet_multipliers(problem: ShootingProblem, solution: Solution) -> np.ndarray:
    """The Floquet multipliers of a converged cycle, the trivial one (along the flow) first.

    Parameters
    ----------
    problem : ShootingProblem
        Its shooting.
    solution : Solution
        The converged cycle.

    Returns
    -------
    numpy.ndarray
        The ``n`` multipliers: the trivial one, then the others, largest modulus first.
    """
    states, _, value = problem.unpack(solution.x)
    values, vectors = np.linalg.eig(monodromy(solution.runs))
    flow = problem.family.field(value)(states[0])
    trivial, others = split_multipliers(values, vectors, flow)
    return np.concatenate([[trivial], others])
