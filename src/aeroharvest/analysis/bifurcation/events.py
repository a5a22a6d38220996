"""The events of a branch of cycles: the bifurcations' test functions and their location.

A **fold** of cycles (saddle-node) is where the parameter's component of the tangent changes sign,
a **period doubling** where a real Floquet multiplier crosses -1 (``prod (mu + 1)`` of the
non-trivial multipliers changes sign), a **torus** (Neimark-Sacker) point where a complex pair
crosses the unit circle (the largest modulus of a complex pair minus 1). Between two points of the
branch whose test values differ in sign, the event is located by the Illinois variant of regula
falsi in the arclength from the first of them; so are the user's points (``at``: the test is the
parameter minus the value asked for).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol, TypeVar

import numpy as np

#: The bifurcations of cycles detected along a branch, by name.
BIFURCATIONS = ("fold", "period-doubling", "torus")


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
        "period-doubling": float(np.real(np.prod(others + 1.0))) if others.size else 1.0,
        "torus": torus,
    }


def illinois(
    point_at: Callable[[float], Point | None],
    test: Callable[[Point], float],
    ds_end: float,
    g0: float,
    g1: float,
    tolerance: float,
) -> Point | None:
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
    object or None
        The last point corrected (None if not one converged).
    """
    lo, hi, f_lo, f_hi = 0.0, ds_end, g0, g1
    side = 0
    best = None
    for _ in range(60):
        if abs(hi - lo) <= tolerance * max(abs(ds_end), 1e-300):
            break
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
            break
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
    return best
