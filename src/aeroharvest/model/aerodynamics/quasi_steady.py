"""Quasi-steady aerodynamics of Dimitriadis (2017), the seed's Eq. (2), with every term as written.

Besides the thin-airfoil terms (:mod:`.thin_airfoil`, with ``Q_c = Q``), Eq. (2) has a last moment
term ``-(1/16) rho U c^3 pi alpha_dot``, i.e. ``-(c/b)^3/(16 mu) U alpha'`` dimensionless.

Readings of the chord: the canonical one is ``c = 2b`` (``chord = 2``); the paper's parameter list
prints ``c = b/2`` (``chord = 0.5``), which puts the flexural axis behind the trailing edge. Both are
selectable (``../shared/docs/model.md`` Sec. 3).
"""

from __future__ import annotations

from dataclasses import dataclass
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

CANONICAL_CHORD = 2.0
LITERAL_CHORD = 0.5


@dataclass(frozen=True, kw_only=True)
class QuasiSteadyAerodynamics:
    """Dimitriadis' quasi-steady loads, Eq. (2) of the seed paper.

    Parameters
    ----------
    mu : float
        Mass ratio ``m / (pi rho b^2)``.
    a : float
        Elastic-axis position in semichords aft of mid-chord (``x_f = b (1 + a)``).
    chord : float, optional
        ``c / b``: 2 in the canonical reading, 0.5 in the paper's literal ``c = b/2``.
    extra_pitch_damping : bool, optional
        Keep the last term of Eq. (2), ``-(1/16) rho U c^3 pi alpha_dot`` (canonical: yes). It is
        absent from Theodorsen's quasi-steady limit; off, the loads are Theodorsen's with C = 1.
    max_pitch : float, optional
        The pitch amplitude up to which the model's attached-flow loads are taken as valid, rad
        (default 10 degrees); results beyond it carry a warning.

    Raises
    ------
    ParameterError
        For a non-positive ``mu`` or ``chord``, or ``a`` outside -1 to 1.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> aero = ah.QuasiSteadyAerodynamics(mu=39.98, a=-0.25)
    >>> aero.reading, aero.state_labels
    ('canonical (c = 2b)', ())
    """

    mu: float
    a: float
    chord: float = CANONICAL_CHORD
    extra_pitch_damping: bool = True
    max_pitch: float = ATTACHED_FLOW_PITCH

    model_name = "quasi-steady"
    state_labels = ()
    #: Realised by ``loads(speed)`` (a :class:`LinearLoads`): it marches in time.
    time_domain: ClassVar[bool] = True

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "mu", check_mass_ratio(self.mu))
        set_(self, "a", check_elastic_axis(self.a))
        set_(self, "max_pitch", check_max_pitch(self.max_pitch))
        set_(self, "chord", check_range("aero.chord", self.chord, above=0.0, meaning="c / b"))
        if not isinstance(self.extra_pitch_damping, bool):
            raise ParameterError(
                f"aero.extra_pitch_damping = {self.extra_pitch_damping!r} must be true or false"
            )

    @property
    def reading(self) -> str:
        """Which reading of the paper's chord this model uses.

        Returns
        -------
        str
            ``canonical`` or the name of the other reading.
        """
        if self.chord == CANONICAL_CHORD:
            text = "canonical (c = 2b)"
        elif self.chord == LITERAL_CHORD:
            text = "literal (c = b/2)"
        else:
            text = f"custom (c = {self.chord:g} b)"
        return text if self.extra_pitch_damping else text + " without Eq. (2)'s last term"

    def loads(self, speed: float) -> LinearLoads:
        """Linear loads at one speed.

        Parameters
        ----------
        speed : float
            ``U/(omega_h b)``.

        Returns
        -------
        LinearLoads
            Aerodynamic mass, damping and stiffness (no states).
        """
        terms = ThinAirfoilTerms(self.mu, self.a, self.chord)
        weights = terms.circulatory_weights(speed)
        damping = terms.noncirculatory_damping(speed)
        damping = damping - np.outer(weights, terms.downwash_velocity())
        if self.extra_pitch_damping:
            damping[1, 1] += self.chord**3 / (16.0 * self.mu) * speed
        stiffness = -np.outer(weights, terms.downwash_displacement(speed))
        return LinearLoads(mass=terms.mass(), damping=damping, stiffness=stiffness)

    @impedance_doc(
        """Impedance ``Z(s)`` (``F = -Z q``) and ``dZ/ds``: :meth:`loads` with its states eliminated."""
    )
    def impedance(self, s: complex, speed: float) -> tuple[np.ndarray, np.ndarray]:

        return self.loads(speed).impedance(s)
