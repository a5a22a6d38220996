"""Unsteady aerodynamics: Theodorsen's loads with the Wagner function (Edwards 1979 state space).

The circulatory downwash is lagged by Duhamel's integral with R.T. Jones' approximation
``phi(s) = 1 - A1 exp(-b1 s) - A2 exp(-b2 s)`` in reduced time ``s = U_bar tau``. Its transfer
function ``phi(0) + A1 b1/(p + b1) + A2 b2/(p + b2)`` is realised exactly by two augmented states in
the controllable canonical form of Edwards / Conner et al. (derivatives in ``tau``)::

    x1' = U x2
    x2' = U (Q - b1 b2 x1 - (b1 + b2) x2)
    Q_eff = phi(0) Q + (A1 + A2) b1 b2 x1 + (A1 b1 + A2 b2) x2

so that ``x1`` is the downwash filtered by ``1/(p^2 + (b1+b2) p + b1 b2)`` and ``x2 = dx1/ds``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from aeroharvest.model.aerodynamics.thin_airfoil import (
    ATTACHED_FLOW_PITCH,
    ThinAirfoilTerms,
    check_elastic_axis,
    check_mass_ratio,
    check_max_pitch,
)
from aeroharvest.model.loads import LinearLoads, impedance_doc
from aeroharvest.validation import ParameterError, check_range


@dataclass(frozen=True, kw_only=True)
class WagnerApproximation:
    """Two-exponential approximation ``phi(s) = 1 - A1 e^{-b1 s} - A2 e^{-b2 s}``.

    The default is R.T. Jones' (A1 = 0.165, b1 = 0.0455, A2 = 0.335, b2 = 0.3).

    Parameters
    ----------
    A1, b1, A2, b2 : float, optional
        The coefficients (R.T. Jones': 0.165, 0.0455, 0.335, 0.3).

    Examples
    --------
    >>> import aeroharvest as ah
    >>> ah.WagnerApproximation().A1 + ah.WagnerApproximation().A2
    0.5
    """

    A1: float = 0.165
    b1: float = 0.0455
    A2: float = 0.335
    b2: float = 0.3

    def __post_init__(self) -> None:
        for name in ("A1", "b1", "A2", "b2"):
            check_range(f"aero.wagner.{name}", getattr(self, name), above=0.0)
        if self.A1 + self.A2 >= 1.0:
            raise ParameterError(
                f"aero.wagner: A1 + A2 = {self.A1 + self.A2:g} must be < 1 so that phi(0) > 0"
            )

    def __call__(self, s: np.ndarray | float) -> np.ndarray | float:
        """Evaluate ``phi(s)``."""
        return 1.0 - self.A1 * np.exp(-self.b1 * s) - self.A2 * np.exp(-self.b2 * s)


@dataclass(frozen=True, kw_only=True)
class UnsteadyAerodynamics:
    """Theodorsen/Wagner loads with two augmented states (Edwards 1979), chord ``c = 2b``.

    Parameters
    ----------
    mu : float
        Mass ratio ``m / (pi rho b^2)``.
    a : float
        Elastic-axis position in semichords aft of mid-chord.
    wagner : WagnerApproximation, optional
        The Wagner-function approximation (R.T. Jones' by default).
    max_pitch : float, optional
        The pitch amplitude up to which the model's attached-flow loads are taken as valid, rad
        (default 10 degrees); results beyond it carry a warning.

    Raises
    ------
    ParameterError
        For a non-positive ``mu`` or ``a`` outside -1 to 1.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> ah.UnsteadyAerodynamics(mu=40.0, a=-0.4).state_labels
    ('x1', 'x2')
    """

    mu: float
    a: float
    wagner: WagnerApproximation = field(default_factory=WagnerApproximation)
    max_pitch: float = ATTACHED_FLOW_PITCH

    model_name = "unsteady"
    state_labels = ("x1", "x2")
    reading = "canonical (c = 2b)"
    #: Realised by ``loads(speed)`` (a :class:`LinearLoads`): it marches in time.
    time_domain: ClassVar[bool] = True

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "mu", check_mass_ratio(self.mu))
        set_(self, "a", check_elastic_axis(self.a))
        set_(self, "max_pitch", check_max_pitch(self.max_pitch))

    def loads(self, speed: float) -> LinearLoads:
        """Linear loads and lag-state dynamics at one speed.

        Parameters
        ----------
        speed : float
            ``U/(omega_h b)``.

        Returns
        -------
        LinearLoads
            With the two lag states ``x1``, ``x2``.
        """
        terms = ThinAirfoilTerms(self.mu, self.a, 2.0)
        w = self.wagner
        phi0 = 1.0 - w.A1 - w.A2
        weights = terms.circulatory_weights(speed)
        q_v = terms.downwash_velocity()
        q_d = terms.downwash_displacement(speed)
        damping = terms.noncirculatory_damping(speed) - phi0 * np.outer(weights, q_v)
        stiffness = -phi0 * np.outer(weights, q_d)
        lag_gains = np.array([(w.A1 + w.A2) * w.b1 * w.b2, w.A1 * w.b1 + w.A2 * w.b2])
        dynamics = speed * np.array([[0.0, 1.0], [-w.b1 * w.b2, -(w.b1 + w.b2)]])
        input_velocity = speed * np.vstack([np.zeros(2), q_v])
        input_displacement = speed * np.vstack([np.zeros(2), q_d])
        return LinearLoads(
            mass=terms.mass(),
            damping=damping,
            stiffness=stiffness,
            output=np.outer(weights, lag_gains),
            input_displacement=input_displacement,
            input_velocity=input_velocity,
            dynamics=dynamics,
        )

    @impedance_doc(
        """Impedance ``Z(s)`` (``F = -Z q``) and ``dZ/ds``: :meth:`loads` with its states eliminated."""
    )
    def impedance(self, s: complex, speed: float) -> tuple[np.ndarray, np.ndarray]:

        return self.loads(speed).impedance(s)
