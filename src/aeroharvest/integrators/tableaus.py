"""Butcher tableaus. A method is its coefficients; one stepping routine runs them all."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Tableau:
    """An explicit Runge-Kutta method.

    ``weights`` give the propagated solution, of order ``order``; ``error_weights`` (if any) are
    ``weights - embedded_weights`` for the local error estimate of an embedded pair.
    """

    name: str
    nodes: np.ndarray
    matrix: np.ndarray
    weights: np.ndarray
    order: int
    error_weights: np.ndarray | None = None
    error_order: int | None = None

    @property
    def stages(self) -> int:
        """Number of stages."""
        return len(self.nodes)


RK4 = Tableau(
    name="rk4",
    nodes=np.array([0.0, 0.5, 0.5, 1.0]),
    matrix=np.array([[0, 0, 0, 0], [0.5, 0, 0, 0], [0, 0.5, 0, 0], [0, 0, 1.0, 0]], dtype=float),
    weights=np.array([1 / 6, 1 / 3, 1 / 3, 1 / 6]),
    order=4,
)

# Fehlberg (1969) 4(5). The classic Runge-Kutta-Fehlberg method propagates the 4th-order solution
# (no local extrapolation) and uses the 5th-order one only to estimate the error.
_RKF_MATRIX = np.array(
    [
        [0, 0, 0, 0, 0, 0],
        [1 / 4, 0, 0, 0, 0, 0],
        [3 / 32, 9 / 32, 0, 0, 0, 0],
        [1932 / 2197, -7200 / 2197, 7296 / 2197, 0, 0, 0],
        [439 / 216, -8, 3680 / 513, -845 / 4104, 0, 0],
        [-8 / 27, 2, -3544 / 2565, 1859 / 4104, -11 / 40, 0],
    ]
)
_RKF_FOURTH = np.array([25 / 216, 0, 1408 / 2565, 2197 / 4104, -1 / 5, 0])
_RKF_FIFTH = np.array([16 / 135, 0, 6656 / 12825, 28561 / 56430, -9 / 50, 2 / 55])

RKF45 = Tableau(
    name="rkf45",
    nodes=np.array([0, 1 / 4, 3 / 8, 12 / 13, 1, 1 / 2]),
    matrix=_RKF_MATRIX,
    weights=_RKF_FOURTH,
    order=4,
    error_weights=_RKF_FOURTH - _RKF_FIFTH,
    error_order=5,
)

TABLEAUS = {t.name: t for t in (RK4, RKF45)}
