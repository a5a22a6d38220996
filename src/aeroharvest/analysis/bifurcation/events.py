"""The events of a branch of cycles: the bifurcations' test functions and their location.

A **fold** of cycles (saddle-node) is where the parameter's component of the tangent changes sign,
a **branch point** where a real non-trivial Floquet multiplier crosses +1 while the parameter does
not turn (``prod (mu - 1)`` of the non-trivial multipliers changes sign, and the fold's test does
not: at a fold one multiplier passes +1 too; in a field with ``f(-y) = -f(y)`` this is the
pitchfork where a symmetric cycle sheds a pair of mirror-image asymmetric ones), a **period
doubling** where a real multiplier crosses -1 (``prod (mu + 1)`` changes sign), a **torus**
(Neimark-Sacker) point where a complex pair crosses the unit circle (the largest modulus of a
complex pair minus 1). Between two points of the branch whose test values differ in sign
(:func:`crossed`), the event is located by the Illinois variant of regula falsi in the arclength
from the first of them, and says whether it was located to the tolerance; so are the user's
points (``at``: the test is the parameter minus the value asked for). Each bifurcation gets a
label as AUTO gives them (:data:`LABELS`: ``LP1``, ``BP1``, ``PD1``, ``TR1``, numbered by type
along the branch).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol, TypeVar

import numpy as np

#: The bifurcations of cycles detected along a branch, by name.
BIFURCATIONS = ("fold", "branch-point", "period-doubling", "torus")
#: The label of each bifurcation (AUTO's: limit point, branch point, period doubling, torus),
#: numbered along the branch (``LP1``, ``LP2``, ...).
LABELS = {"fold": "LP", "branch-point": "BP", "period-doubling": "PD", "torus": "TR"}


class Located(Protocol):
    """What the test functions read of a point of the branch."""

    @property
    def tangent(self) -> np.ndarray: ...

    @property
    def others(self) -> np.ndarray: ...


Point = TypeVar("Point")


def indicators(node: Located) -> dict[str, float]:
    """The test function of each bifurcation at a point (each changes sign at one).

    Parameters
    ----------
    node : Located
        A converged point: its tangent (the parameter's component last) and its non-trivial
        Floquet multipliers.

    Returns
    -------
    dict of str to float
        One value per name of :data:`BIFURCATIONS`.
    """
    others = node.others
    complex_pairs = others[np.abs(others.imag) > 1e-8 * np.maximum(np.abs(others), 1e-300)]
    torus = float(np.max(np.abs(complex_pairs)) - 1.0) if complex_pairs.size else -1.0
    return {
        "fold": float(node.tangent[-1]),
        "branch-point": float(np.real(np.prod(others - 1.0))) if others.size else 1.0,
        "period-doubling": float(np.real(np.prod(others + 1.0))) if others.size else 1.0,
        "torus": torus,
    }


def crossed(before: dict[str, float], after: dict[str, float]) -> tuple[str, ...]:
    """The bifurcations whose test function changes sign between two points.

    A multiplier through +1 is a branch point only where the parameter does not turn between the
    two points: at a fold one passes +1 too, and it is the fold's.

    Parameters
    ----------
    before, after : dict of str to float
        :func:`indicators` at the two points.

    Returns
    -------
    tuple of str
        Names of :data:`BIFURCATIONS`, in its order.
    """
    kinds = [kind for kind in BIFURCATIONS if before[kind] * after[kind] < 0]
    if "fold" in kinds and "branch-point" in kinds:
        kinds.remove("branch-point")
    return tuple(kinds)


def illinois(
    point_at: Callable[[float], Point | None],
    test: Callable[[Point], float],
    ds_end: float,
    g0: float,
    g1: float,
    tolerance: float,
) -> tuple[Point | None, bool]:
    """The point where ``test`` vanishes between arclength 0 (test ``g0``) and ``ds_end`` (``g1``).

    Illinois regula falsi on ``s``: each iterate is the point corrected at arclength ``s``
    (``point_at(s)``; where it does not converge, the bracket's midpoint is tried instead). The
    iteration stops when the bracket is narrower than ``tolerance`` times ``|ds_end|``, or the
    test is exactly 0.

    Parameters
    ----------
    point_at : callable
        The converged point at arclength ``s``, or None.
    test : callable
        The test function of a point.
    ds_end : float
        The arclength of the bracket's far end.
    g0, g1 : float
        The test at both ends (of opposite signs).
    tolerance : float
        The width of the final bracket, relative to ``|ds_end|``.

    Returns
    -------
    point : object or None
        The last point corrected (None if not one converged).
    located : bool
        Whether the bracket closed to the tolerance (or the test is exactly 0 there).
    """
    lo, hi, f_lo, f_hi = 0.0, ds_end, g0, g1
    side = 0
    best = None
    for _ in range(60):
        if abs(hi - lo) <= tolerance * max(abs(ds_end), 1e-300):
            return best, best is not None
        s = (lo * f_hi - hi * f_lo) / (f_hi - f_lo) if f_hi != f_lo else 0.5 * (lo + hi)
        if not lo < s < hi:
            s = 0.5 * (lo + hi)
        point = point_at(s)
        if point is None:
            s = 0.5 * (lo + hi)
            point = point_at(s)
            if point is None:
                break
        value = test(point)
        best = point
        if value == 0.0:
            return best, True
        if (value > 0) == (f_hi > 0):
            hi, f_hi = s, value
            if side == 1:
                f_lo *= 0.5
            side = 1
        else:
            lo, f_lo = s, value
            if side == -1:
                f_hi *= 0.5
            side = -1
    return best, False


def inaccurate(multipliers: np.ndarray, value: float, settings, parameter: str) -> str:
    """Why a point fails its own accuracy check, or ``""``: the trivial Floquet multiplier of a
    cycle is exactly 1 (the flow along the orbit), so a computed one off 1 by more than
    ``settings.trivial_tolerance`` says the shooting no longer resolves the cycle; such a point
    is not kept.

    Two causes are told apart in the message: the integration over the segments (more segments
    or steps help), and a monodromy so ill-conditioned that its eigenvalues carry errors of about
    ``1e-16`` times its largest multiplier (a long period near a homoclinic loop: more segments
    do not help, a periodic Schur decomposition of the segments' Jacobians would).

    Parameters
    ----------
    multipliers : numpy.ndarray
        The point's Floquet multipliers, the trivial one first.
    value : float
        The parameter's value there.
    settings : ContinuationSettings
        The tolerance, and the segments and steps used.
    parameter : str
        The parameter's name, for the message.

    Returns
    -------
    str
        The reason, or ``""`` for a point that passes.
    """
    trivial = complex(multipliers[0])
    off = abs(trivial - 1.0)
    if off <= settings.trivial_tolerance:
        return ""
    largest = float(np.max(np.abs(multipliers)))
    if largest * 1e-16 * 10 > settings.trivial_tolerance:
        cause = (
            f"its largest multiplier is {largest:.2g}, so the monodromy's eigenvalues are only "
            f"good to about {largest * 1e-16:.1g}: more segments will not help"
        )
    else:
        cause = (
            f"the shooting ({settings.segments} segments of {settings.steps_per_segment} steps) "
            "no longer resolves the cycle: raise continuation.segments or steps_per_segment"
        )
    return (
        f"the trivial Floquet multiplier is {trivial.real:.6g}{trivial.imag:+.2g}j at "
        f"{parameter} = {value:.8g}, off 1 by {off:.2g} > continuation.trivial_tolerance = "
        f"{settings.trivial_tolerance:g}, and the point is not kept; {cause}"
    )


def missing_targets(
    targets: list[float], passed: set[float], located: set[float], values: list[float], name: str
) -> str:
    """The user's values without a point on the branch, in words (``""`` where each has one).

    Parameters
    ----------
    targets : list of float
        The values asked for (``at``).
    passed, located : set of float
        Those the branch passed, and those where it found the cycle.
    values : list of float
        The parameter at every point of the branch.
    name : str
        The parameter's name.

    Returns
    -------
    str
        What is missing, or ``""``.
    """
    low, high = min(values, default=float("nan")), max(values, default=float("nan"))
    unreached = [v for v in targets if v not in passed]
    unlocated = [v for v in targets if v in passed and v not in located]
    words = []
    if unreached:
        words.append(
            f"at = {', '.join(f'{v:g}' for v in unreached)} not reached: the branch spans "
            f"{name} = {low:.8g} to {high:.8g}"
        )
    if unlocated:
        words.append(
            f"at = {', '.join(f'{v:g}' for v in unlocated)} passed but not located (Newton "
            "did not converge there)"
        )
    return "; ".join(words)
