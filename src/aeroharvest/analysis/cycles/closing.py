"""Closing an orbit for ``lco``: the runs that settle the motion (the chosen integrator) and the
multiple-shooting corrector that closes the orbit (:mod:`~aeroharvest.analysis.cycles.shooting`,
the continuation's), with the Floquet multipliers of the closed orbit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aeroharvest.analysis.cycles.measures import FixedCase
from aeroharvest.analysis.cycles.shooting import (
    ShootingProblem,
    ShootingSettings,
    floquet_multipliers,
    newton,
)
from aeroharvest.analysis.time.simulate import state_bounds
from aeroharvest.integrators import IntegratorSettings, Trajectory, integrate
from aeroharvest.integrators.driver import flow
from aeroharvest.model import AeroelasticSystem, Case


class Runs:
    """The ODE of a case at one speed, with the integrator settings bound (settling, and the
    stored period)."""

    def __init__(
        self,
        case: Case,
        speed: float,
        integrator: IntegratorSettings,
        displacement_bound: float,
        steps_per_cycle: int,
    ):
        self.field = AeroelasticSystem(case).vector_field(speed)
        self.integrator = integrator
        self.steps_per_cycle = steps_per_cycle
        self.bounds = state_bounds(case, displacement_bound)

    def run(self, y0: np.ndarray, t_end: float, *, exact_end: bool = False) -> Trajectory:
        integrator = self.integrator
        if integrator.method == "rk4":
            assert integrator.dt is not None  # the settings fill it in for RK4
            steps = max(1, int(round(t_end / integrator.dt)))
            dt = t_end / steps if exact_end else integrator.dt
            integrator = integrator.replace(dt=dt)
            t_end = steps * dt
        elif exact_end:  # a cycle: fine enough for the quadrature between steps
            integrator = integrator.replace(max_step=t_end / self.steps_per_cycle)
        return integrate(self.field, y0, t_end=t_end, settings=integrator, bound=self.bounds)


def log_rate(times: np.ndarray, values: np.ndarray) -> float | None:
    """Exponential rate fitted to peak heights, ignoring peaks decayed to integration noise."""
    size = np.abs(values)
    keep = size > 1e-9 * size.max() if size.size else size > 0
    if keep.sum() < 3:
        return None
    slope, _ = np.polyfit(times[keep], np.log(np.abs(values[keep])), 1)
    return float(slope)


@dataclass(frozen=True, eq=False)
class Closure:
    """An orbit as the shooting problem holds it (``x``, scaled), whether Newton closed it to the
    tolerance (then with its Floquet multipliers, the trivial one first), and the residual it
    reached."""

    problem: ShootingProblem
    x: np.ndarray
    converged: bool
    residual: float
    multipliers: np.ndarray | None = None


def orbit(
    family: FixedCase,
    shooting: ShootingSettings,
    y0: np.ndarray,
    period: float,
    scale: np.ndarray,
) -> tuple[ShootingProblem, np.ndarray]:
    """The shooting problem of the cycle through ``y0`` of about ``period``, and its unknowns:
    the segments' starts along the discrete flow from ``y0``."""
    m = shooting.segments
    field_ = family.field(family.speed)
    states = [np.asarray(y0, dtype=float)]
    for _ in range(m - 1):
        states.append(
            flow(
                field_,
                states[-1],
                duration=period / m,
                n_steps=shooting.steps_per_segment,
                tangent=np.zeros((field_.size, 0)),
                tableau=shooting.tableau,
            ).y
        )
    problem = ShootingProblem(family, shooting, scale, period, family.speed)
    return problem, problem.pack(np.array(states), period, family.speed)


def close_orbit(
    family: FixedCase,
    shooting: ShootingSettings,
    y0: np.ndarray,
    period: float,
    scale: np.ndarray,
) -> Closure:
    """Newton's method on the multiple-shooting rows with the speed held, from the orbit through
    ``y0``; the Floquet multipliers of the closed orbit from its monodromy."""
    problem, x = orbit(family, shooting, y0, period, scale)
    norms: list[float] = []
    solution = newton(problem, x, None, fixed_value=True, on_residual=norms.append)
    if solution is None:
        return Closure(problem, x, False, norms[-1] if norms else np.inf)
    multipliers = floquet_multipliers(problem, solution)
    return Closure(problem, solution.x, True, norms[-1], multipliers)


def stability_text(multipliers: np.ndarray | None, smooth: bool) -> str:
    """What the multipliers say of the cycle, in words."""
    if multipliers is None:
        return ""
    others = multipliers[1:]  # the trivial one, nearest +1, first
    text = (
        " (stable: Floquet multipliers inside the unit circle)"
        if np.all(np.abs(others) < 1.0)
        else " (unstable cycle)"
    )
    if not smooth:
        text += (
            "; non-smooth (freeplay): the multipliers are the exact derivative of the discrete "
            "flow with every switch located, and the field is continuous across the switches, "
            "so no saltation term enters"
        )
    return text
