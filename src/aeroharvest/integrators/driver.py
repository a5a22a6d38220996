"""One entry point to the integrators: compiled RK4 / RKF45 and SciPy's DOP853 reference."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from aeroharvest.integrators import codegen, kernels
from aeroharvest.integrators.tableaus import TABLEAUS, Tableau
from aeroharvest.validation import ParameterError, check_choice, check_range

METHODS = ("rk4", "rkf45", "dop853")


@dataclass(frozen=True, kw_only=True, eq=False)
class Trajectory:
    """Samples of a solution of ``y' = A y + g y_k^3``: times, states and their derivatives.

    ``derivative`` (``f(y)`` at each sample) makes cubic Hermite interpolation between samples
    fourth-order accurate, which peak finding uses.
    """

    t: np.ndarray
    y: np.ndarray
    derivative: np.ndarray
    status: int
    message: str
    method: str
    steps: int
    rejected_steps: int = 0

    @property
    def success(self) -> bool:
        """Whether the run reached its end time."""
        return self.status == kernels.SUCCESS


def _bound_vector(n: int, bound: float | np.ndarray | None) -> np.ndarray:
    if bound is None:
        return np.full(n, np.inf)
    vector = np.broadcast_to(np.asarray(bound, dtype=float), (n,)).copy()
    return vector


def integrate_fixed_step(
    matrix: np.ndarray,
    cubic: np.ndarray,
    index: int,
    y0: np.ndarray,
    *,
    t_end: float,
    dt: float,
    tableau: Tableau,
    save_every: int = 1,
    bound: np.ndarray | None = None,
    t0: float = 0.0,
) -> Trajectory:
    """Fixed-step integration with any tableau (its propagated weights), compiled."""
    n_steps = int(round((t_end - t0) / dt))
    if n_steps < 1 or abs(n_steps * dt - (t_end - t0)) > 1e-9 * max(1.0, abs(t_end)):
        raise ParameterError(
            f"dt = {dt!r} must divide t_end - t0 = {t_end - t0!r} into a whole number of steps"
        )
    matrix = np.ascontiguousarray(matrix, dtype=float)
    cubic = np.ascontiguousarray(cubic, dtype=float)
    y0 = np.ascontiguousarray(y0, dtype=float)
    bounds = _bound_vector(len(y0), bound)
    run = (y0, float(t0), float(dt), n_steps, int(save_every), bounds)
    generated = codegen.fixed_step_kernel(tableau, len(y0), int(index))
    if generated is not None:
        t, y, f, status, saved = generated(matrix, cubic, *run)
    else:  # the generic kernel: same arguments plus the index and the tableau
        t, y, f, status, saved = kernels.integrate_fixed(
            matrix, cubic, int(index), *run, tableau.matrix, tableau.weights
        )
    steps = int(round((t[saved - 1] - t0) / dt))
    return Trajectory(
        t=t[:saved],
        y=y[:saved],
        derivative=f[:saved],
        status=int(status),
        message=kernels.STATUS_MESSAGES[int(status)],
        method=tableau.name,
        steps=steps,
    )


def integrate(
    matrix: np.ndarray,
    cubic: np.ndarray,
    index: int,
    y0: np.ndarray,
    *,
    t_end: float,
    method: str = "rk4",
    dt: float | None = None,
    rtol: float | None = None,
    atol: float | None = None,
    save_every: int | None = None,
    bound: float | np.ndarray | None = None,
    max_steps: int | None = None,
    max_step: float | None = None,
) -> Trajectory:
    """Integrate ``y' = A y + g y[index]^3`` from ``t = 0`` to ``t_end``.

    Parameters
    ----------
    method
        ``"rk4"`` (fixed step ``dt``), ``"rkf45"`` (Fehlberg 4(5), adaptive, propagates order 4) or
        ``"dop853"`` (SciPy, adaptive, the independent reference).
    dt
        Step of RK4 (required there); for the adaptive methods, the first step (optional).
    rtol, atol
        Tolerances of the adaptive methods (default 1e-8, 1e-10); an error with RK4.
    save_every
        RK4 only: keep every ``save_every``-th step (and the last).
    bound
        Largest allowed ``|y_i|`` (scalar or per state, > 0); past it the run stops with a status.
    max_steps
        RKF45 only: the most steps before the run stops with a status (default 5e7).
    max_step
        Adaptive methods only: the largest step.

    Returns
    -------
    Trajectory
        Samples, derivatives, status and message. An option that does not apply to ``method`` is
        an error, not silently ignored.
    """
    check_choice("method", method, METHODS)
    t_end = check_range("t_end", t_end, above=0.0)
    y0 = np.asarray(y0, dtype=float)
    n = y0.shape[0] if y0.ndim == 1 else -1
    if n < 1 or np.shape(matrix) != (n, n) or np.shape(cubic) != (n,):
        raise ParameterError(
            f"y0, matrix and cubic have shapes {y0.shape}, {np.shape(matrix)}, "
            f"{np.shape(cubic)}: (n,), (n, n) and (n,) are required"
        )
    if isinstance(index, bool) or not isinstance(index, int | np.integer) or not 0 <= index < n:
        raise ParameterError(f"index = {index!r} is out of range: a state index 0..{n - 1}")
    bounds = _bound_vector(len(y0), bound)
    if np.any(~(bounds > 0)):
        raise ParameterError(f"bound = {bound!r} is out of range: allowed is > 0")

    def refuse(name, value, applies):
        if value is not None:
            raise ParameterError(
                f"{name} = {value!r} does not apply to method = {method!r}; it applies to {applies}"
            )

    if method == "rk4":
        refuse("rtol", rtol, "the adaptive methods")
        refuse("atol", atol, "the adaptive methods")
        refuse("max_steps", max_steps, "'rkf45'")
        refuse("max_step", max_step, "the adaptive methods")
        if dt is None:
            raise ParameterError("dt is required with method = 'rk4'")
        check_range("dt", dt, above=0.0)
        every = 1 if save_every is None else save_every
        if isinstance(every, bool) or not isinstance(every, int | np.integer) or every < 1:
            raise ParameterError(f"save_every = {save_every!r}: a whole number >= 1 is required")
        return integrate_fixed_step(
            matrix,
            cubic,
            index,
            y0,
            t_end=t_end,
            dt=dt,
            tableau=TABLEAUS["rk4"],
            save_every=int(every),
            bound=bounds,
        )
    refuse("save_every", save_every, "'rk4'")
    rtol = 1e-8 if rtol is None else check_range("rtol", rtol, above=0.0)
    atol = 1e-10 if atol is None else check_range("atol", atol, above=0.0)
    if dt is not None:
        check_range("dt", dt, above=0.0, meaning="the first step of an adaptive method")
    if max_step is not None:
        check_range("max_step", max_step, above=0.0)
    if method == "rkf45":
        tab = TABLEAUS["rkf45"]
        h0 = dt if dt is not None else min(1e-2, t_end)
        limit = (
            50_000_000
            if max_steps is None
            else int(check_range("max_steps", max_steps, at_least=1))
        )
        matrix = np.ascontiguousarray(matrix, dtype=float)
        cubic = np.ascontiguousarray(cubic, dtype=float)
        largest = float(max_step if max_step is not None else np.inf)
        run = (
            y0.copy(),
            0.0,
            float(t_end),
            float(rtol),
            float(atol),
            float(h0),
            largest,
            limit,
            bounds,
        )
        generated = codegen.adaptive_kernel(tab, len(y0), int(index))
        if generated is not None:
            t, y, f, status, saved, rejected = generated(matrix, cubic, *run)
        else:  # the generic kernel: same arguments plus the index and the tableau
            t, y, f, status, saved, rejected = kernels.integrate_adaptive(
                matrix,
                cubic,
                int(index),
                *run,
                tab.matrix,
                tab.weights,
                tab.error_weights,
                float(tab.error_order),
            )
        return Trajectory(
            t=t[:saved],
            y=y[:saved],
            derivative=f[:saved],
            status=int(status),
            message=kernels.STATUS_MESSAGES[int(status)],
            method="rkf45",
            steps=saved - 1,
            rejected_steps=int(rejected),
        )
    refuse("max_steps", max_steps, "'rkf45'")
    return _integrate_scipy(
        matrix,
        cubic,
        index,
        y0,
        t_end=t_end,
        rtol=rtol,
        atol=atol,
        bounds=bounds,
        first_step=dt,
        max_step=max_step if max_step is not None else np.inf,
    )


def numpy_rhs(matrix: np.ndarray, cubic: np.ndarray, index: int):
    """The right-hand side as a NumPy function ``f(t, y)`` (for SciPy and for checks)."""

    def f(_t: float, y: np.ndarray) -> np.ndarray:
        return matrix @ y + cubic * y[index] ** 3

    return f


def _integrate_scipy(matrix, cubic, index, y0, *, t_end, rtol, atol, bounds, first_step, max_step):
    f = numpy_rhs(np.asarray(matrix, float), np.asarray(cubic, float), index)
    finite = np.isfinite(bounds)

    def out_of_bounds(_t, y):
        if not finite.any():
            return 1.0
        return float(np.min(bounds[finite] - np.abs(y[finite])))

    out_of_bounds.terminal = True
    out_of_bounds.direction = -1  # leaving the bounds, not coming back in
    if np.any(~np.isfinite(y0)) or np.any(np.abs(y0) > bounds):  # as the compiled kernels do
        status = kernels.NON_FINITE if np.any(~np.isfinite(y0)) else kernels.OUT_OF_BOUNDS
        return Trajectory(
            t=np.zeros(1),
            y=y0[None].copy(),
            derivative=f(0.0, y0)[None],
            status=status,
            message=kernels.STATUS_MESSAGES[status],
            method="dop853",
            steps=0,
        )
    sol = solve_ivp(
        f,
        (0.0, t_end),
        y0,
        method="DOP853",
        rtol=rtol,
        atol=atol,
        events=out_of_bounds,
        first_step=first_step,
        max_step=max_step,
    )
    ys = sol.y.T.copy()
    derivative = np.array([f(0.0, row) for row in ys])
    if sol.status == 1:
        status = kernels.OUT_OF_BOUNDS
    elif sol.status < 0 or not np.all(np.isfinite(ys)):
        status = kernels.NON_FINITE
    else:
        status = kernels.SUCCESS
    message = kernels.STATUS_MESSAGES[status]
    if sol.status < 0:
        message = f"{message} (SciPy: {sol.message})"
    return Trajectory(
        t=sol.t.copy(),
        y=ys,
        derivative=derivative,
        status=status,
        message=message,
        method="dop853",
        steps=len(sol.t) - 1,
    )
