"""Exact Theodorsen aerodynamics: the thin-airfoil loads with the lift-deficiency function C(k).

Theodorsen (1935, NACA Report 496) gives the loads of a thin airfoil in simple harmonic motion as
the thin-airfoil terms of :mod:`.thin_airfoil` with the circulatory downwash ``Q_c = C(k) Q``,
``Q = h' + U alpha + (1/2 - a) alpha'`` (three-quarter-chord downwash, over ``omega_h b``), and

    C(k) = H1(k) / (H1(k) + i H0(k)),     H_n = H_n^(2), Hankel functions of the second kind,

at the reduced frequency ``k = omega b / U = omega_bar / U_bar`` (chord ``2b``). In the Laplace
variable ``s`` (over ``omega_h``) of this package the reduced variable is ``p = s / U_bar = i k``,
and the generalised function ``C(p) = K1(p) / (K0(p) + K1(p))`` (Edwards 1979) continues ``C`` to
the whole plane cut along the negative real ``s`` axis; on ``Im s >= 0`` it equals the Hankel form
at ``k = -i p`` (through ``K_n(z) = (pi/2) (-i)^(n+1) H_n^(2)(-i z)``), and ``C(conj p) = conj C(p)``
gives the rest. That is what :meth:`TheodorsenAerodynamics.impedance` evaluates, so
``det Z(i omega, U) = 0`` is the exact flutter condition.

There is no finite state-space realisation of ``C(k)``: this model is frequency-domain only. It
has flutter, divergence and V-g-f (p-k) analyses; ``loads(speed)`` refuses, naming the models that
can march in time.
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
from aeroharvest.validation import ParameterError

#: Below this ``|k|``, ``C(k)`` is taken as its limit 1 (the Hankel functions overflow at 0).
_SMALL = 1e-300


def _hankel_pair(k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``H0^(2)(k), H1^(2)(k)``, both scaled by ``exp(i k)`` (the ratios below do not see it)."""
    from scipy.special import hankel2e  # here, not above: a case is built without SciPy

    return hankel2e(0, k), hankel2e(1, k)


def _right_half(k) -> tuple[np.ndarray, np.ndarray]:
    """``k`` mapped into ``Re k >= 0`` by ``k -> -conj(k)``, and where that was done."""
    k = np.asarray(k, dtype=complex)
    mirrored = k.real < 0
    return np.where(mirrored, -np.conj(k), k), mirrored


def theodorsen_function(k):
    """Theodorsen's lift-deficiency function ``C(k) = H1(k) / (H1(k) + i H0(k))``.

    Parameters
    ----------
    k
        Reduced frequency ``omega b / U`` (real, or complex for the analytic continuation);
        scalar or array. ``Re k < 0`` uses ``C(-conj k) = conj C(k)``; ``k = 0`` gives 1.

    Returns
    -------
    complex or ndarray
        ``C(k) = F(k) + i G(k)`` (Theodorsen 1935, NACA Report 496, Eq. (XII) and its table),
        with ``H_n`` the Hankel functions of the second kind (:func:`scipy.special.hankel2`).
    """
    k, mirrored = _right_half(k)
    small = np.abs(k) < _SMALL
    safe = np.where(small, 1.0, k)
    h0, h1 = _hankel_pair(safe)
    value = np.where(small, 1.0 + 0j, h1 / (h1 + 1j * h0))
    value = np.where(mirrored, np.conj(value), value)
    return value[()] if value.ndim == 0 else value


def theodorsen_function_derivative(k):
    """``dC/dk`` of :func:`theodorsen_function`, from ``H0' = -H1`` and ``H1' = H0 - H1/k``.

    ``dC/dk = i (H0^2 + H1^2 - H0 H1 / k) / (H1 + i H0)^2``. It is infinite at ``k = 0``
    (``C = 1 + O(k log k)``), returned there as ``nan``.
    """
    k, mirrored = _right_half(k)
    small = np.abs(k) < _SMALL
    safe = np.where(small, 1.0, k)
    h0, h1 = _hankel_pair(safe)
    value = 1j * (h0 * h0 + h1 * h1 - h0 * h1 / safe) / (h1 + 1j * h0) ** 2
    # Mirrored: C(k) = conj C(k'), k' = -conj k, so dC/dk = -conj(C'(k')).
    value = np.where(mirrored, -np.conj(value), value)
    value = np.where(small, np.nan + 0j, value)
    return value[()] if value.ndim == 0 else value


def generalized_theodorsen_function(p) -> tuple[np.ndarray, np.ndarray]:
    """``C(p)`` of the reduced Laplace variable ``p = s b / U`` and ``dC/dp`` (module docstring).

    ``C(p) = C_T(-i p)`` on ``Im p >= 0`` (Hankel form), ``conj C(conj p)`` below; cut along the
    negative real axis (the limit from above is returned there). ``C(0) = 1`` with slope ``nan``.
    """
    p = np.asarray(p, dtype=complex)
    lower = p.imag < 0
    upper_p = np.where(lower, np.conj(p), p)
    k = -1j * upper_p
    value = np.asarray(theodorsen_function(k), dtype=complex)
    slope = -1j * np.asarray(theodorsen_function_derivative(k), dtype=complex)
    return np.where(lower, np.conj(value), value), np.where(lower, np.conj(slope), slope)


@dataclass(frozen=True, kw_only=True)
class TheodorsenAerodynamics:
    """Exact Theodorsen loads, frequency domain only (module docstring); chord ``c = 2b``.

    Parameters
    ----------
    mu : float
        Mass ratio ``m / (pi rho b^2)``.
    a : float
        Elastic-axis position in semichords aft of mid-chord.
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
    >>> aero = ah.TheodorsenAerodynamics(mu=40.0, a=-0.4)
    >>> aero.time_domain
    False
    """

    mu: float
    a: float
    max_pitch: float = ATTACHED_FLOW_PITCH

    model_name = "theodorsen"
    state_labels = ()
    reading = "canonical (c = 2b)"
    #: No finite set of states realises C(k): nothing marches in time with this model.
    time_domain: ClassVar[bool] = False

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "mu", check_mass_ratio(self.mu))
        set_(self, "a", check_elastic_axis(self.a))
        set_(self, "max_pitch", check_max_pitch(self.max_pitch))

    def loads(self, speed: float) -> LinearLoads:
        """Refused: C(k) has no finite-state realisation (raises :class:`ParameterError`).

        Parameters
        ----------
        speed : float
            ``U/(omega_h b)``.

        Returns
        -------
        LinearLoads
            Never: the method always raises.

        Raises
        ------
        ParameterError
            Always: use the frequency-domain analyses.
        """
        from aeroharvest.model.aerodynamics import time_domain_model_names

        quoted = [repr(n) for n in time_domain_model_names()]
        names = ", ".join(quoted[:-1]) + " or " + quoted[-1]
        raise ParameterError(
            "aero.model = 'theodorsen' is frequency-domain only (exact C(k), no states to march "
            "in time): use it for flutter, divergence and eigenvalues (p-k); for time histories, "
            f"limit cycles, searches and responses choose aero.model = {names}"
        )

    def _terms(self) -> ThinAirfoilTerms:
        return ThinAirfoilTerms(self.mu, self.a, 2.0)

    def impedance_derivatives(
        self, s: complex, speed: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``Z(s, U)``, ``dZ/ds`` and ``dZ/dU`` (2x2 complex on ``(h, alpha)``, ``F = -Z q``).

        With ``w = U w1`` the circulatory weights, ``Q(s) = (q_v s + U q_d1) q`` the downwash and
        ``p = s / U``::

            Z = M_a s^2 + U D_1 s - C(p) U w1 (q_v s + U q_d1)^T

        (:mod:`.thin_airfoil` terms, ``C`` from :func:`generalized_theodorsen_function`).

        Parameters
        ----------
        s : complex
            The Laplace variable (over ``omega_h``).
        speed : float
            ``U/(omega_h b)``.

        Returns
        -------
        Z : numpy.ndarray
            ``Z(s, U)``.
        dZ_ds : numpy.ndarray
            ``dZ/ds``.
        dZ_dU : numpy.ndarray
            ``dZ/dU``.
        """
        terms = self._terms()
        s = complex(s)
        speed = float(speed)
        mass = terms.mass()
        d1 = terms.noncirculatory_damping(1.0)
        w1 = terms.circulatory_weights(1.0)
        q_v = terms.downwash_velocity()
        q_d1 = terms.downwash_displacement(1.0)
        if speed == 0.0:
            # p -> infinity, C -> 1/2; every circulatory term carries a factor U.
            value = mass * s**2 + 0j
            return value, 2.0 * mass * s + 0j, d1 * s - 0.5 * np.outer(w1, q_v) * s
        theodorsen, slope = generalized_theodorsen_function(s / speed)
        c, dc = complex(theodorsen), complex(slope)
        downwash = q_v * s + speed * q_d1
        value = mass * s**2 + speed * d1 * s - c * speed * np.outer(w1, downwash)
        d_s = 2.0 * mass * s + speed * d1 - c * speed * np.outer(w1, q_v)
        d_u = d1 * s - c * np.outer(w1, q_v * s + 2.0 * speed * q_d1)
        if s != 0:  # the slope of C is infinite at p = 0, but it is multiplied by 0 in d_u only
            d_s = d_s - dc * np.outer(w1, downwash)
            d_u = d_u + dc * (s / speed) * np.outer(w1, downwash)
        else:
            d_s = d_s + np.nan
        return value, d_s, d_u

    @impedance_doc(
        """Impedance ``Z(s)`` of the loads (``F = -Z q``) and ``dZ/ds`` at speed ``U/(omega_h b)``."""
    )
    def impedance(self, s: complex, speed: float) -> tuple[np.ndarray, np.ndarray]:

        value, slope, _ = self.impedance_derivatives(s, speed)
        return value, slope

    def frozen_loads(self, speed: float, reduced_frequency: float) -> LinearLoads:
        """The loads with ``C`` frozen at a real reduced frequency ``k`` (the p-k method's pencil).

        Complex damping and stiffness, no internal states: ``M_a p^2 + D(k) p + K(k)`` equals
        ``Z(p)`` wherever ``p = i k U`` exactly.

        Parameters
        ----------
        speed : float
            ``U/(omega_h b)``.
        reduced_frequency : float
            ``k``, real.

        Returns
        -------
        LinearLoads
            Complex damping and stiffness, no states.
        """
        terms = self._terms()
        c = complex(theodorsen_function(float(reduced_frequency)))
        weights = terms.circulatory_weights(speed)
        return LinearLoads(
            mass=terms.mass(),
            damping=terms.noncirculatory_damping(speed)
            - c * np.outer(weights, terms.downwash_velocity()),
            stiffness=-c * np.outer(weights, terms.downwash_displacement(speed)),
        )
