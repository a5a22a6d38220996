"""Eigenvalues of the state matrix ``A(U)``, accurate for every load resistance, one speed or many.

Accuracy across the harvester's whole range. With a small load resistance the electrical mode
``-1/(eta lambda)`` is huge (``-2.7e14`` at ``lambda = 1e-6``) and plain ``eig(A)`` loses the section's
modes to rounding (their real parts come out wrong by ``eps ||A||``, about 0.04 there). Two things keep
every digit:

* eigenvalues of a badly scaled ``A`` (an entry above ``BADLY_SCALED``) are computed by
  shift-and-invert, as ``sigma + 1/eig((A - sigma I)^-1)`` with ``sigma = 1``: the fast mode maps
  next to 0 and the section's modes keep full accuracy;
* the flutter point is refined on the reduced characteristic function ``det Z(i omega, U) = 0``
  (:meth:`AeroelasticSystem.characteristic`), where the circuit and the aerodynamic lag enter as
  rational functions of ``s`` that are well scaled for every ``lambda``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from aeroharvest import display
from aeroharvest.model import AeroelasticSystem, Case
from aeroharvest.model.case import check_case
from aeroharvest.results import Outcome
from aeroharvest.status import EigenvalueStatus
from aeroharvest.validation import ParameterError

SHIFT = 1.0


OSCILLATORY = 1e-9  # |Im s| above which a mode counts as oscillatory (dimensionless frequency)


#: Entries above this make plain ``eig`` lose the section's modes (the fast electrical pole).
BADLY_SCALED = 1e6


def eigenvalues_of_stack(matrices: np.ndarray) -> np.ndarray:
    """Eigenvalues of every matrix of a stack; shift-and-invert for the badly scaled ones.

    The choice is made matrix by matrix, so a matrix gets the same eigenvalues alone or in a stack.
    """
    values = np.empty(matrices.shape[:-1], dtype=complex)
    bad = np.abs(matrices).max(axis=(-2, -1)) > BADLY_SCALED
    if (~bad).any():
        values[~bad] = np.linalg.eigvals(matrices[~bad])
    if bad.any():
        n = matrices.shape[-1]
        try:
            mapped = np.linalg.eigvals(np.linalg.inv(matrices[bad] - SHIFT * np.eye(n)))
            with np.errstate(divide="ignore"):
                values[bad] = SHIFT + 1.0 / mapped
        except np.linalg.LinAlgError:
            values[bad] = np.linalg.eigvals(matrices[bad])
    return values


def check_speeds(speeds) -> np.ndarray:
    speeds = np.atleast_1d(np.asarray(speeds, dtype=float))
    bad = ~np.isfinite(speeds) | (speeds < 0)
    if speeds.ndim != 1 or speeds.size == 0:
        raise ParameterError("speeds must be a non-empty 1-D array")
    if bad.any():
        raise ParameterError(
            f"speed = {speeds[bad][0]!r} is out of range: allowed is a finite number >= 0"
        )
    return speeds


def eigenvalues(case: Case, speed: float) -> np.ndarray:
    """Compute the eigenvalues of ``A(U)`` at one speed, sorted by frequency then growth rate.

    Computed by shift-and-invert (module docstring), accurate for every load resistance.

    Parameters
    ----------
    case : Case or str
        The case, a case file or a preset name.
    speed : float
        Dimensionless speed ``U/(omega_h b)``, finite and >= 0.

    Returns
    -------
    numpy.ndarray
        The complex eigenvalues ``s`` (over ``omega_h``) of the state matrix of Eq. (3), one per
        state.

    Raises
    ------
    ParameterError
        If ``speed`` is negative or not finite, or the case is not valid.

    See Also
    --------
    eigenvalue_sweep : The eigenvalues over many speeds, tracked mode by mode.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> s = ah.eigenvalues("seed-quasi-steady", speed=1.0)
    >>> len(s), bool((s.real < 0).all())
    (5, True)
    """
    speed = float(check_speeds([speed])[0])
    values = eigenvalues_of_stack(AeroelasticSystem(check_case(case)).state_matrix(speed)[None])[0]
    return values[np.lexsort((values.real, values.imag))]


@dataclass(frozen=True, eq=False)
class EigenvalueSweep(Outcome):
    """Eigenvalues of ``A(U)`` over speeds, tracked mode by mode (for root loci and V-g-f plots).

    ``eigenvalues[k, j]`` is mode ``j`` at ``speeds[k]``; modes are ordered at the first speed by
    frequency and followed by continuity. ``frequency = Im s`` and ``damping_ratio = -Re s / |s|``.

    Parameters
    ----------
    case : Case
        The case.
    speeds : numpy.ndarray
        The speeds ``U/(omega_h b)``, shape ``(k,)``.
    eigenvalues : numpy.ndarray
        ``eigenvalues[k, j]``, complex, of mode ``j`` at ``speeds[k]``, shape ``(k, n)``.
    method : str, optional
        How the eigenvalues were found: ``"state-matrix"`` (of ``A(U)``) or ``"p-k"``.
    status : EigenvalueStatus, optional
        ``"computed"``.
    message : str, optional
        What was computed, in words.

    See Also
    --------
    eigenvalue_sweep : Makes one.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> modes = ah.eigenvalue_sweep("seed-quasi-steady", [0.5, 1.0, 1.5])
    >>> modes.eigenvalues.shape
    (3, 5)
    >>> modes.to_xarray()["growth_rate"].dims
    ('speed', 'mode')
    """

    case: Case
    speeds: np.ndarray
    eigenvalues: np.ndarray
    #: How the eigenvalues were found: of ``A(U)``, or by the p-k method (frequency-domain models).
    method: str = "state-matrix"
    status: EigenvalueStatus = EigenvalueStatus.COMPUTED
    message: str = "the eigenvalues were computed at every speed"

    __repr__ = display.text_repr
    _repr_html_ = display.html_repr

    def _summary(self) -> display.Summary:
        rows = [
            display.speeds_row(self.speeds),
            ("modes", self.eigenvalues.shape[1], ""),
            ("max_growth_rate", float(np.nanmax(self.growth_rate)), "Re s / ω_h"),
        ]
        return display.Summary(
            "EigenvalueSweep", self.status, f"{self.message} (method: {self.method})", rows
        )

    @property
    def frequency(self) -> np.ndarray:
        """``Im s`` (frequency over ``omega_h``).

        Returns
        -------
        numpy.ndarray
            ``Im s`` of every mode at every speed, shape ``(speeds, modes)``.
        """
        return self.eigenvalues.imag

    @property
    def growth_rate(self) -> np.ndarray:
        """``Re s`` (over ``omega_h``); positive means unstable.

        Returns
        -------
        numpy.ndarray
            ``Re s`` of every mode at every speed, shape ``(speeds, modes)``.
        """
        return self.eigenvalues.real

    @property
    def damping_ratio(self) -> np.ndarray:
        """``-Re s / |s|`` (``g/2`` of the V-g method for a lightly damped mode).

        Returns
        -------
        numpy.ndarray
            ``-Re s / |s|`` of every mode at every speed, shape ``(speeds, modes)``.
        """
        with np.errstate(invalid="ignore", divide="ignore"):
            return -self.eigenvalues.real / np.abs(self.eigenvalues)

    def to_xarray(self):
        """The sweep as an ``xarray.Dataset`` with dimensions ``speed`` and ``mode``.

        Returns
        -------
        xarray.Dataset
            ``growth_rate``, ``frequency`` and ``damping_ratio`` over ``(speed, mode)``; the case (JSON)
            and the method in the attributes.
        """
        import xarray as xr

        return xr.Dataset(
            {
                "growth_rate": (("speed", "mode"), self.growth_rate),
                "frequency": (("speed", "mode"), self.frequency),
                "damping_ratio": (("speed", "mode"), self.damping_ratio),
            },
            coords={"speed": self.speeds, "mode": np.arange(self.eigenvalues.shape[1])},
            attrs={
                "analysis": "eigenvalues",
                "status": str(self.status),
                "message": self.message,
                "case": json.dumps(self.case.to_dict()),
                "method": self.method,
            },
        )

    def to_dict(self) -> dict:
        """Plain-data form.

        Returns
        -------
        dict
            Speeds, growth rates and frequencies (``[speed][mode]``), method, status, message and
            the case.
        """
        return {
            "speed": self.speeds.tolist(),
            "growth_rate": self.growth_rate.tolist(),
            "frequency": self.frequency.tolist(),
            "method": self.method,
            "status": self.status,
            "message": self.message,
            "case": self.case.to_dict(),
        }

    def to_pandas(self):
        """The sweep as a ``pandas.DataFrame`` (through :meth:`to_xarray`).

        Returns
        -------
        pandas.DataFrame
            One row per ``(speed, mode)``.
        """
        return self.to_xarray().to_dataframe()


def track_modes(case: Case, speeds: np.ndarray) -> EigenvalueSweep:
    """The eigenvalues of ``A(U)`` at every speed of ``speeds`` (checked), each mode followed by
    continuity: ordered at the first speed by frequency, then matched between neighbouring speeds
    by least total distance (:func:`scipy.optimize.linear_sum_assignment`)."""
    raw = eigenvalues_of_stack(AeroelasticSystem(case).state_matrices(speeds))
    tracked = np.empty_like(raw)
    first = raw[0]
    tracked[0] = first[np.lexsort((first.real, first.imag))]
    for k in range(1, len(speeds)):
        cost = np.abs(tracked[k - 1][:, None] - raw[k][None, :])
        rows, cols = linear_sum_assignment(cost)
        tracked[k, rows] = raw[k, cols]
    return EigenvalueSweep(case=case, speeds=speeds, eigenvalues=tracked)


def oscillatory_growth(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Largest real part among oscillatory modes, and the eigenvalue that has it, per row."""
    mask = np.abs(values.imag) > OSCILLATORY
    real = np.where(mask, values.real, -np.inf)
    index = np.argmax(real, axis=-1)
    critical = np.take_along_axis(values, index[..., None], axis=-1)[..., 0]
    return np.take_along_axis(real, index[..., None], axis=-1)[..., 0], critical


def polish_eigenvalue(
    system: AeroelasticSystem, s: complex, speed: float, iterations: int = 30
) -> complex:
    """Newton's method on ``det Z(s) = 0`` from ``s``; returns ``s`` unchanged if it wanders off."""
    start = complex(s)
    current = start
    for _ in range(iterations):
        value, slope = system.characteristic(current, speed)
        if slope == 0:
            break
        step = value / slope
        current -= step
        if abs(step) <= 4e-16 * abs(current):
            break
    if not np.isfinite(current) or abs(current - start) > 1e-2 * max(1.0, abs(start)):
        return start
    return current
