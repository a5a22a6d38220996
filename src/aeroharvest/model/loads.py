"""Linear loads on the section and the internal states that carry them (the interface of the parts).

Every part that acts on the section (an aerodynamic model, the harvester) is described at a given
speed by a :class:`LinearLoads`: the generalised force it adds on ``q = (h, alpha)`` is

    F = -mass q'' - damping q' - stiffness q + output z,
    z' = input_displacement q + input_velocity q' + dynamics z,

with ``z`` the part's own internal states (aerodynamic lag states, the voltage). Eliminating ``z`` at
a Laplace variable ``s`` gives the part's impedance (:meth:`LinearLoads.impedance`), which is what
the well-scaled flutter refinement works with.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np


def _empty(rows: int, cols: int) -> np.ndarray:
    return np.zeros((rows, cols))


@dataclass(frozen=True, kw_only=True)
class LinearLoads:
    """Linear generalised loads on ``(h, alpha)`` with ``n`` internal states (see module docstring)."""

    mass: np.ndarray = field(default_factory=lambda: _empty(2, 2))
    damping: np.ndarray = field(default_factory=lambda: _empty(2, 2))
    stiffness: np.ndarray = field(default_factory=lambda: _empty(2, 2))
    output: np.ndarray = field(default_factory=lambda: _empty(2, 0))
    input_displacement: np.ndarray = field(default_factory=lambda: _empty(0, 2))
    input_velocity: np.ndarray = field(default_factory=lambda: _empty(0, 2))
    dynamics: np.ndarray = field(default_factory=lambda: _empty(0, 0))

    #: The matrices, in order.
    FIELDS: ClassVar[tuple[str, ...]] = (
        "mass",
        "damping",
        "stiffness",
        "output",
        "input_displacement",
        "input_velocity",
        "dynamics",
    )

    def read_only(self) -> LinearLoads:
        """These loads with every array made read-only (safe to share)."""
        for name in self.FIELDS:
            getattr(self, name).setflags(write=False)
        return self

    @property
    def internal_state_count(self) -> int:
        """Number of internal states ``z``."""
        return self.dynamics.shape[0]

    def impedance(self, s: complex) -> tuple[np.ndarray, np.ndarray]:
        """Impedance ``Z(s)`` (``F = -Z(s) q``) and its derivative ``dZ/ds``, both 2x2 complex."""
        z_value = self.mass * s**2 + self.damping * s + self.stiffness
        z_slope = 2.0 * self.mass * s + self.damping
        n = self.internal_state_count
        if n:
            resolvent = np.linalg.inv(s * np.eye(n) - self.dynamics)
            drive = self.input_displacement + self.input_velocity * s
            transfer = resolvent @ drive
            z_value = z_value - self.output @ transfer
            # d/ds (sI - F)^-1 = -(sI - F)^-2
            z_slope = z_slope - self.output @ (
                -resolvent @ transfer + resolvent @ self.input_velocity
            )
        return z_value.astype(complex), z_slope.astype(complex)


#: The Parameters and Returns of every ``impedance(s, speed)`` (the aerodynamic models, the system).
_IMPEDANCE_SECTIONS = """

Parameters
----------
s : complex
    The Laplace variable (over ``omega_h``).
speed : float
    ``U/(omega_h b)``.

Returns
-------
Z : numpy.ndarray
    2x2 complex on ``(h, alpha)``, ``F = -Z q``.
dZ : numpy.ndarray
    ``dZ/ds``.
"""


def impedance_doc(summary: str):
    """Give an ``impedance(s, speed)`` method its docstring: ``summary`` and the shared sections."""

    def apply(method):
        method.__doc__ = inspect.cleandoc(summary) + _IMPEDANCE_SECTIONS
        return method

    return apply


def speed_expansion(at) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(c0, c1, c2)`` with ``x(U) = c0 + U c1 + U^2 c2``, from ``x = at(U)`` at ``U = 0, 1, -1``.

    Exact for what is quadratic in the speed, as every part's loads and so ``A(U)`` are.

    Parameters
    ----------
    at : callable
        ``at(U)``, an array for one speed.

    Returns
    -------
    tuple of numpy.ndarray
        The three coefficients, each shaped as ``at(U)``.
    """
    zero, plus, minus = at(0.0), at(1.0), at(-1.0)
    return zero, 0.5 * (plus - minus), 0.5 * (plus + minus) - zero
