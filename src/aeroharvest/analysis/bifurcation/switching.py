"""Switching branches at a branch point of cycles: onto the branch that crosses the one continued.

At a simple branch point the Jacobian of the cycle and phase rows (``mn+1`` rows, ``mn+2``
unknowns) has a two-dimensional null space: its smallest singular value is about 0 beside the null
vector every point has. One direction is the tangent of the branch continued, known from the
branch's points on either side of the branch point (their secant, projected onto the null space);
the other, orthogonal to it in the null space, is the tangent of the branch that crosses it (in a
field with ``f(-y) = -f(y)``, one of the mirror-image asymmetric cycles; ``side = -1`` the other).
A first cycle is corrected a step ``ds`` along that direction with the arclength row (the crossing
branch meets that hyperplane near ``ds``; the continued branch, orthogonal to it, far away), and
the march goes on from there (AUTO's ISW = -1, MatCont's BPC -> LC).
"""

from __future__ import annotations

import numpy as np

from aeroharvest.analysis.bifurcation.branch import BranchPoint
from aeroharvest.analysis.cycles.shooting import ShootingProblem, Solution, newton, tangent
from aeroharvest.validation import ParameterError

#: The largest ratio of the two smallest singular values for a simple branch point (a regular
#: point's is of order 1; the seed's located branch point's is 7e-9).
SIMPLE = 1e-4


def switch_start(
    problem: ShootingProblem,
    point: BranchPoint,
    before: BranchPoint,
    after: BranchPoint,
    *,
    ds: float,
    side: float = 1.0,
) -> tuple[Solution, np.ndarray]:
    """The first cycle of the crossing branch and its tangent (module docstring).

    Parameters
    ----------
    problem : ShootingProblem
        The shooting of the branch's family, its segments those of the points.
    point : BranchPoint
        The branch point (located on the branch continued).
    before, after : BranchPoint
        The branch's points on either side of it.
    ds : float
        The first step along the crossing branch (halved up to six times where it fails).
    side : float, optional
        ``+1`` or ``-1``: which way along the crossing branch.

    Returns
    -------
    first : Solution
        The corrected cycle a step along the crossing branch.
    tangent : numpy.ndarray
        The crossing branch's tangent there (oriented away from the branch point).

    Raises
    ------
    ParameterError
        If the point is not a simple branch point (its Jacobian has a one-dimensional null space),
        or no cycle converges on the crossing branch.
    """
    x = problem.pack(point.states, point.period, point.value)
    found = problem.evaluate(x, x)  # the point is its own phase reference
    if found is None:
        raise ParameterError("the branch point's cycle could not be evaluated", field="start")
    _, jac, _ = found
    _, singular, vt = np.linalg.svd(jac)
    ratio = float(singular[-1] / singular[-2])
    if ratio > SIMPLE:
        raise ParameterError(
            f"not a simple branch point: the two smallest singular values of its Jacobian are "
            f"{singular[-1]:.3g} and {singular[-2]:.3g} (a ratio above {SIMPLE:g})",
            field="start",
        )
    null = vt[-2:]  # the implicit null vector and the one of the smallest singular value
    secant = problem.pack(after.states, after.period, after.value) - problem.pack(
        before.states, before.period, before.value
    )
    along = null @ secant  # the continued branch, in the null space's coordinates
    crossing = np.array([-along[1], along[0]]) @ null
    crossing = side * crossing / np.linalg.norm(crossing)
    first = None
    for _ in range(6):  # halve the step until a cycle on the crossing branch converges
        first = newton(problem, x + ds * crossing, x, arclength=(x, crossing, ds))
        if first is not None:
            break
        ds *= 0.5
    if first is None:
        raise ParameterError(
            "no cycle converged on the crossing branch within six halvings of the step",
            field="start",
        )
    return first, tangent(first.jacobian, crossing)
