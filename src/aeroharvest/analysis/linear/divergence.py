"""Static divergence: the first speed where ``det Z(0, U)``, the static stiffness, changes sign.

The static stiffness is ``Z0 + U^2 Z2`` exactly (the harvester adds nothing at ``s = 0``), so
``det Z(0, U)`` is a quadratic in ``U^2``, solved in closed form for every case of a stack at once
(for every model: exact Theodorsen has ``C(0) = 1``, the Wagner and Peters lags settle to the same
static loads).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from aeroharvest.analysis.linear.common import FlutterSettings
from aeroharvest.model import AeroelasticSystem, Case


class StiffnessStack(Protocol):
    """What :func:`divergence_of_stack` reads of a stack of cases: how many, and ``Z(0, U)`` of
    each at its own speed (an :class:`~aeroharvest.model.impedance_stack.ImpedanceStack`, or
    :class:`StaticStiffness` for the frequency-domain cases)."""

    def __len__(self) -> int: ...

    def static_stiffness(self, speed: np.ndarray) -> np.ndarray: ...


def divergence_of_stack(stack: StiffnessStack, settings: FlutterSettings) -> np.ndarray:
    """First divergence speed per case (NaN if none): roots of ``det(Z0 + U^2 Z2) = 0``."""
    n = len(stack)
    z1 = stack.static_stiffness(np.ones(n))
    z2 = stack.static_stiffness(np.full(n, 2.0))
    quadratic = (z2 - z1) / 3.0
    constant = z1 - quadratic
    a = np.linalg.det(quadratic)
    b = (
        constant[:, 0, 0] * quadratic[:, 1, 1]
        + quadratic[:, 0, 0] * constant[:, 1, 1]
        - constant[:, 0, 1] * quadratic[:, 1, 0]
        - quadratic[:, 0, 1] * constant[:, 1, 0]
    )
    c = np.linalg.det(constant)
    # Roots in w = U^2 of a w^2 + b w + c, for all cases at once, in the cancellation-free form
    # q = -(b + sign(b) sqrt(b^2 - 4ac)) / 2, w = q / a and c / q (w = -c / b when a = 0).
    with np.errstate(divide="ignore", invalid="ignore"):
        root = np.sqrt((b * b - 4.0 * a * c).astype(complex))
        q = -0.5 * (b + np.where(b >= 0, 1.0, -1.0) * root)
        quadratic = np.abs(a) > 1e-300
        first = np.where(quadratic, q / a, -c / b)
        second = np.where(quadratic, c / q, np.nan)
    roots = np.stack([first, second], axis=1)
    real = np.isfinite(roots) & (np.abs(roots.imag) <= 1e-12 * np.abs(roots)) & (roots.real > 0)
    speeds = np.sqrt(np.where(real, roots.real, np.inf))
    speeds[(speeds < settings.min_speed) | (speeds > settings.max_speed)] = np.inf
    out = speeds.min(axis=1)
    out[~np.isfinite(out)] = np.nan
    return out


class StaticStiffness:
    """``Z(0, U)`` of frequency-domain cases, shaped as :func:`divergence_of_stack` reads a stack."""

    def __init__(self, cases: list[Case]):
        self.systems = [AeroelasticSystem(case) for case in cases]

    def __len__(self) -> int:
        return len(self.systems)

    def static_stiffness(self, speed: np.ndarray) -> np.ndarray:
        return np.array(
            [
                system.impedance(0.0, float(u))[0].real
                for system, u in zip(self.systems, speed, strict=True)
            ]
        )


def divergence_speeds(cases: list[Case], settings: FlutterSettings) -> np.ndarray:
    """First divergence speed of each frequency-domain case (NaN if none), closed form."""
    return divergence_of_stack(StaticStiffness(list(cases)), settings)
