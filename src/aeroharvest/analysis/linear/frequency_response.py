"""The exact linear frequency response to a harmonic plunge force or base acceleration: a shaker
test, at any speed.

A force ``f cos(Omega tau)`` on the plunge (dimensionless: ``F / (m omega_h^2 b)``, on the right of
Eq. (1)'s plunge row), or an acceleration ``a cos(Omega tau)`` of the mount (``a / (omega_h^2 b)``;
``h`` is then relative to the mount, :mod:`~aeroharvest.model.forcing`), drives the linearised
section. With every internal state eliminated, the reduced impedance
:meth:`~aeroharvest.model.system.AeroelasticSystem.impedance` ``Z(s)`` on ``(h, alpha)``
(structure, the aerodynamic model's own, exact for Theodorsen's, and the circuit's) gives the
response from the transfer function itself, with no time integration::

    Z(i Omega) [h, alpha]^T = [f, 0]^T                                  (plunge force)
    Z(i Omega) [h, alpha]^T = (-M_s + Z_a(i Omega) / Omega^2) e_h a    (base acceleration)
    v = -kappa i Omega h / (eta i Omega + 1/lambda)

(``M_s`` the structure's mass matrix, ``Z_a`` the air's impedance: the inertia and the air see the
absolute motion ``h - a e_h / Omega^2``, the springs and the circuit the relative one), per unit
``f`` or ``a``: complex amplitudes ``h``, ``alpha``, ``v``, and the mean powers over a cycle,
``P_h = zeta_h Omega^2 |h|^2 / 2``, ``P_alpha = zeta_alpha Omega^2 |alpha|^2 / 2`` and
``P_e = |v|^2 / (2 lambda)`` (Eq. (4) of a harmonic motion), per unit ``f^2`` (``a^2``). The structural
nonlinearities do not enter (they vanish at the linearisation about rest).

The resonance frequencies at short circuit (the section without the circuit, ``R -> 0``) and at
open circuit (``R -> infinity``: the plunge stiffened by ``kappa^2 / eta``) are the frequencies of the
oscillatory modes there, ``|Im s|`` of the eigenvalues at the same speed.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, replace

import numpy as np

from aeroharvest import display
from aeroharvest.model import AeroelasticSystem, Case
from aeroharvest.model.case import check_case
from aeroharvest.results import Outcome
from aeroharvest.status import FrequencyResponseStatus
from aeroharvest.validation import ParameterError, check_choice, check_range

#: What drives the section: the keys of ``[forcing]`` (:mod:`~aeroharvest.model.forcing`).
INPUTS = ("plunge_force", "base_acceleration")

#: An open circuit: ``eta lambda`` this many times the slowest time of the section (``1``).
OPEN_CIRCUIT = 1e12


@dataclass(frozen=True, eq=False)
class FrequencyResponse(Outcome):
    """The response of the linearised section to a harmonic input, per unit input.

    Parameters
    ----------
    case : Case
        The case.
    speed : float
        ``U / (omega_h b)``.
    frequencies : numpy.ndarray
        The forcing frequencies ``Omega / omega_h``, shape ``(k,)``.
    h, alpha : numpy.ndarray
        Complex amplitudes of the plunge (semichords; relative to the mount for a base
        acceleration) and the pitch (rad) per unit input (``f`` or ``a``).
    v : numpy.ndarray or None
        Complex amplitude of the voltage per unit input; None without a harvester.
    short_circuit : tuple of float
        Frequencies ``Omega / omega_h`` of the oscillatory modes with the circuit shorted.
    open_circuit : tuple of float
        The same with the circuit open (the case's own without a harvester).
    input : str, optional
        What drives it: ``"plunge_force"`` (per unit ``f``) or ``"base_acceleration"`` (per unit
        ``a``, ``h`` relative to the mount).
    status : FrequencyResponseStatus, optional
        ``"computed"``, or ``"unstable"`` where the section flutters at the speed (no steady
        response exists; the transfer function is computed all the same).
    message : str, optional
        What was computed, in words.

    See Also
    --------
    frequency_response : Makes one.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> r = ah.frequency_response("seed-quasi-steady", speed=0.0, frequencies=[0.3, 0.6])
    >>> r.h.shape, r.power["P_e"].shape
    ((2,), (2,))
    """

    case: Case
    speed: float
    frequencies: np.ndarray
    h: np.ndarray
    alpha: np.ndarray
    v: np.ndarray | None
    short_circuit: tuple[float, ...]
    open_circuit: tuple[float, ...]
    input: str = "plunge_force"
    status: FrequencyResponseStatus = FrequencyResponseStatus.COMPUTED
    message: str = "the response was computed at every frequency"

    __repr__ = display.text_repr
    _repr_html_ = display.html_repr

    def _summary(self) -> display.Summary:
        rows = [
            ("speed", self.speed, "U/(ω_h b)"),
            ("frequencies", len(self.frequencies), "Ω/ω_h"),
            ("largest |h|", float(np.abs(self.h).max()), "per unit f"),
        ]
        return display.Summary("FrequencyResponse", self.status, self.message, rows)

    @property
    def power(self) -> dict[str, np.ndarray]:
        """The mean powers over a cycle per unit ``f^2``: ``P_h``, ``P_alpha`` and ``P_e``.

        Returns
        -------
        dict of str to numpy.ndarray
            ``P_h = zeta_h Omega^2 |h|^2 / 2``, ``P_alpha``, and ``P_e = |v|^2 / (2 lambda)``
            with a harvester.
        """
        s = self.case.structure
        omega2 = self.frequencies**2
        out = {
            "P_h": s.zeta_h * omega2 * np.abs(self.h) ** 2 / 2,
            "P_alpha": s.zeta_alpha * omega2 * np.abs(self.alpha) ** 2 / 2,
        }
        if self.v is not None and self.case.harvester is not None:
            out["P_e"] = np.abs(self.v) ** 2 / (2 * self.case.harvester.lam)
        return out

    def responses(self) -> dict[str, np.ndarray]:
        """The complex amplitudes by state: ``h``, ``alpha`` and, with a harvester, ``v``.

        Returns
        -------
        dict of str to numpy.ndarray
            Per unit ``f``.
        """
        out = {"h": self.h, "alpha": self.alpha}
        if self.v is not None:
            out["v"] = self.v
        return out

    def to_dict(self) -> dict:
        """Plain-data form.

        Returns
        -------
        dict
            ``speed``, ``frequencies``, each amplitude's ``abs`` and ``phase`` (rad), the powers,
            the resonances, status, message and the case.
        """
        return {
            "speed": self.speed,
            "input": self.input,
            "frequencies": self.frequencies.tolist(),
            "amplitude": {k: np.abs(z).tolist() for k, z in self.responses().items()},
            "phase": {k: np.angle(z).tolist() for k, z in self.responses().items()},
            "power": {k: p.tolist() for k, p in self.power.items()},
            "short_circuit_frequencies": list(self.short_circuit),
            "open_circuit_frequencies": list(self.open_circuit),
            "status": self.status,
            "message": self.message,
            "case": self.case.to_dict(),
        }

    def to_xarray(self):
        """The response as an ``xarray.Dataset`` over ``frequency``.

        Returns
        -------
        xarray.Dataset
            ``amplitude_<state>`` and ``phase_<state>`` (rad) per unit ``f`` and the powers per
            unit ``f^2``; the speed, the resonances and the case in the attributes.
        """
        import xarray as xr

        data = {}
        for label, z in self.responses().items():
            data[f"amplitude_{label}"] = ("frequency", np.abs(z))
            data[f"phase_{label}"] = ("frequency", np.angle(z))
        data |= {name: ("frequency", p) for name, p in self.power.items()}
        return xr.Dataset(
            data,
            coords={"frequency": self.frequencies},
            attrs={
                "analysis": "frequency-response",
                "input": self.input,
                "status": str(self.status),
                "message": self.message,
                "speed": self.speed,
                "short_circuit_frequencies": json.dumps(list(self.short_circuit)),
                "open_circuit_frequencies": json.dumps(list(self.open_circuit)),
                "case": json.dumps(self.case.to_dict()),
            },
        )


def _eigenvalues(case: Case, speed: float) -> np.ndarray:
    from aeroharvest.analysis.linear.dispatch import eigenvalue_sweep

    return eigenvalue_sweep(case, np.array([speed])).eigenvalues[0]


def _modes(case: Case, speed: float) -> tuple[float, ...]:
    """The frequencies of the oscillatory modes at ``speed``, lowest first."""
    from aeroharvest.analysis.linear.eigenvalues import OSCILLATORY

    values = _eigenvalues(case, speed)
    return tuple(sorted(float(w) for w in values.imag if w > OSCILLATORY))


def transfer(
    case: Case, speed: float, omega: np.ndarray, input: str
) -> tuple[np.ndarray, np.ndarray | None]:
    """The complex amplitudes per unit ``input`` at the frequencies ``omega`` (module docstring).

    Parameters
    ----------
    case : Case
        The case.
    speed : float
        ``U / (omega_h b)``.
    omega : numpy.ndarray
        Frequencies ``Omega / omega_h``, each > 0 (not checked here).
    input : str
        One of :data:`INPUTS` (not checked here).

    Returns
    -------
    states : numpy.ndarray
        ``(k, 2)``: ``h`` and ``alpha`` at each frequency.
    v : numpy.ndarray or None
        ``(k,)``, the voltage; None without a harvester.
    """
    system = AeroelasticSystem(case)
    states = np.empty((omega.size, 2), dtype=complex)
    inertia = case.structure.mass_matrix()[:, 0]
    for k, w in enumerate(omega):
        impedance, _ = system.impedance(1j * w, speed)
        drive = np.array([1.0, 0.0], dtype=complex)
        if input == "base_acceleration":  # the inertia and the air see h - e_h / w^2
            drive = -inertia + case.aero.impedance(1j * w, speed)[0][:, 0] / w**2
        states[k] = np.linalg.solve(impedance, drive)
    harvester = case.harvester
    v = None
    if harvester is not None:
        s = 1j * omega
        v = -harvester.kappa * s * states[:, 0] / (harvester.eta * s + 1.0 / harvester.lam)
    return states, v


def growth_rate(case: Case, speed: float) -> float:
    """The largest real part of the section's eigenvalues at ``speed`` (> 0: it flutters, and no
    steady forced response exists).

    Parameters
    ----------
    case : Case
        The case.
    speed : float
        ``U / (omega_h b)``.

    Returns
    -------
    float
        ``max Re s``.
    """
    return float(np.max(_eigenvalues(case, speed).real))


def frequency_response(
    case: Case, speed: float, frequencies, *, input: str = "plunge_force"
) -> FrequencyResponse:
    """The exact linear response to a harmonic plunge force or base acceleration (module docstring).

    Parameters
    ----------
    case : Case
        The case (its nonlinear terms do not enter); :func:`aeroharvest.frequency_response` takes
        a case file or a preset name too.
    speed : float
        ``U / (omega_h b)``, 0 for a wind-off shaker test.
    frequencies : array_like
        Forcing frequencies ``Omega / omega_h``, each > 0.
    input : str, optional
        ``"plunge_force"`` or ``"base_acceleration"`` (:data:`INPUTS`).

    Returns
    -------
    FrequencyResponse
        Complex amplitudes per unit input, the mean powers, and the short- and open-circuit
        resonance frequencies.

    Raises
    ------
    ParameterError
        For a negative speed, a frequency that is not positive and finite, or an unknown input.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> r = ah.frequency_response("seed-quasi-steady", 0.0, [0.5])
    >>> bool(r.success), len(r.short_circuit)
    (True, 2)
    """
    case = check_case(case)
    speed = check_range("speed", speed, at_least=0.0, meaning="U/(omega_h b)")
    input = check_choice("input", input, INPUTS)
    omega = np.atleast_1d(np.asarray(frequencies, dtype=float))
    if omega.ndim != 1 or omega.size == 0:
        raise ParameterError(
            "frequencies: give one or more forcing frequencies", field="frequencies"
        )
    for w in omega:
        check_range("frequencies", float(w), above=0.0, meaning="Omega / omega_h")
    states, v = transfer(case, speed, omega, input)
    harvester = case.harvester
    bare = replace(case, harvester=None, initial=replace(case.initial, v=0.0))
    short = _modes(bare, speed)
    if harvester is None:
        opened = short
    else:
        lam = OPEN_CIRCUIT / harvester.eta
        opened = _modes(replace(case, harvester=replace(harvester, lam=lam)), speed)
    status = FrequencyResponseStatus.COMPUTED
    message = f"the response to a unit {input.replace('_', ' ')} was computed at every frequency"
    growth = growth_rate(case, speed)
    if growth > 0.0:  # a forced response on top of a growing mode is no steady response
        status = FrequencyResponseStatus.UNSTABLE
        message = (
            f"the section is unstable at speed {speed:g} (a mode grows at the rate {growth:.4g}: "
            f"it flutters), so no steady forced response exists; {message}, all the same"
        )
    return FrequencyResponse(
        case=case,
        speed=speed,
        frequencies=omega,
        h=states[:, 0],
        alpha=states[:, 1],
        v=v,
        short_circuit=short,
        open_circuit=opened,
        input=input,
        status=status,
        message=message,
    )
