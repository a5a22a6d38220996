"""Thin-airfoil load terms shared by the quasi-steady and the unsteady models (Theodorsen form).

In the dimensionless scaling of ``../shared/docs/model.md`` (``L_h = L/(m omega_h^2 b)``,
``M_alpha = M/(m omega_h^2 b^2)``, ``mu = m/(pi rho b^2)``), with chord ``c`` and flexural axis
``x_f = b (1 + a)`` measured from the leading edge, every term of the seed's Eq. (2) reads::

    -L_h    = -(1/mu)(h'' - e_a alpha'') - (1/mu) U alpha'                  - (c/b)/mu      U Q_c
     M_alpha = (1/mu)(e_a h'' - (e_a^2 + 1/8) alpha'') - (l/mu) U alpha'   + e (c/b)^2/mu  U Q_c
    Q = h' + U alpha + l alpha'

with ``e_a = x_f/b - c/(2b)`` (distance of the flexural axis aft of mid-chord, ``= a`` for ``c = 2b``),
``l = 3c/(4b) - x_f/b`` (its distance ahead of the three-quarter chord, ``= 1/2 - a``),
``e = x_f/c - 1/4`` and ``Q_c`` the circulatory downwash: ``Q`` itself for the quasi-steady model,
the Wagner-lagged ``Q_eff`` for the unsteady one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from aeroharvest.validation import check_range

#: The pitch amplitude up to which the attached-flow (thin-airfoil) loads of every model are taken
#: as valid, radians (10 degrees): the linear loads lose their validity towards static stall, about
#: 10 to 15 degrees for common sections. A case sets its own with ``aero.max_pitch``.
ATTACHED_FLOW_PITCH = math.radians(10.0)


def check_mass_ratio(mu: object) -> float:
    """``mu = m / (pi rho b^2)``, > 0."""
    return check_range("aero.mu", mu, above=0.0)


def check_max_pitch(value: object) -> float:
    """The attached-flow range of pitch, radians: > 0 and below pi/2."""
    return check_range(
        "aero.max_pitch",
        value,
        above=0.0,
        below=math.pi / 2,
        meaning="the pitch amplitude, rad, up to which the loads are valid",
    )


def check_elastic_axis(a: object) -> float:
    """``a``, semichords aft of mid-chord, with the flexural axis ``x_f = b (1 + a)`` in [0, 2b]."""
    return check_range(
        "aero.a",
        a,
        at_least=-1.0,
        at_most=1.0,
        meaning="flexural axis x_f = b (1 + a) between 0 and 2b",
    )


@dataclass(frozen=True)
class ThinAirfoilTerms:
    """Speed-independent coefficients of the thin-airfoil loads (see module docstring)."""

    mu: float
    a: float
    chord: float = 2.0  # c / b

    @property
    def flexural_axis(self) -> float:
        """``x_f / b``, flexural axis from the leading edge in semichords."""
        return 1.0 + self.a

    @property
    def offset_from_midchord(self) -> float:
        """``e_a = (x_f - c/2)/b``."""
        return self.flexural_axis - self.chord / 2.0

    @property
    def three_quarter_lever(self) -> float:
        """``l = (3c/4 - x_f)/b``."""
        return 0.75 * self.chord - self.flexural_axis

    @property
    def eccentricity(self) -> float:
        """``e = x_f/c - 1/4`` of Eq. (2)."""
        return self.flexural_axis / self.chord - 0.25

    def mass(self) -> np.ndarray:
        """Apparent-mass matrix (``F = -mass q''``)."""
        e_a = self.offset_from_midchord
        return np.array([[1.0, -e_a], [-e_a, e_a**2 + 0.125]]) / self.mu

    def noncirculatory_damping(self, speed: float) -> np.ndarray:
        """Damping from the non-circulatory ``U alpha'`` terms (``F = -damping q'``)."""
        return np.array([[0.0, 1.0], [0.0, self.three_quarter_lever]]) * speed / self.mu

    def circulatory_weights(self, speed: float) -> np.ndarray:
        """Column ``w`` with ``F = w Q_c`` for the circulatory loads."""
        return np.array([-self.chord, self.eccentricity * self.chord**2]) * speed / self.mu

    def downwash_velocity(self) -> np.ndarray:
        """Row ``q_v`` of ``Q = q_v q' + q_d q``."""
        return np.array([1.0, self.three_quarter_lever])

    def downwash_displacement(self, speed: float) -> np.ndarray:
        """Row ``q_d`` of ``Q = q_v q' + q_d q``."""
        return np.array([0.0, speed])
