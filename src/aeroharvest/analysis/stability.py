"""Linear stability: eigenvalues of ``A(U)`` against speed, the flutter (Hopf) and divergence speeds.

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

Many cases: where the first crossing is. ``A(U) = A0 + U A1 + U^2 A2``, so the Hopf condition is
algebraic, and the first crossing in ``[min_speed, max_speed]`` is found without the eigenvalues
of ``A`` at every grid speed: :func:`linear_flutter_batch` follows the sign of the Hurwitz
determinant ``Delta_{n-1}(U)`` of ``det(M) det(sI - A(U))`` up the grid of
:meth:`FlutterSettings.grid` (compiled, :mod:`aeroharvest.analysis.hurwitz`; by Orlando's formula
it is ``prod_{i<j} (lambda_i + lambda_j)`` up to a positive factor, so it changes sign exactly at
Hopf points and neutral saddles). From a Routh-Hurwitz-stable lowest speed up to the first static
divergence no root is real and positive, so there is no neutral saddle and its first change of
sign is the first crossing; the bracket, ``Delta``'s zero in it and the Routh array's frequency
start the same Newton iteration on ``det Z``. The eigenvalue scan (the previous method) takes what
the Hurwitz scan cannot decide: unclear at the lowest speed, past a divergence, Newton not
landing in the bracket, another oscillatory mode unstable at the Hopf point. The reported
critical real part is always from the eigenvalues of ``A`` at the reported speed.

Measured side by side on the 100 x 100 (kappa, lambda) grid of ``seed_quasi_steady`` (benchmarks
3d-3h, times relative to this method, medians of interleaved rounds on a shared 2-core machine;
every method gives the same speeds to ``1e-13``): NumPy ``eigvals`` on 120 speeds then ``brentq``
per case (what a user writes in an afternoon), 27x; the previous eigenvalue scan up this grid,
12x; eigenvalue continuation in ``U`` (Newton on ``det Z(s, U)`` for each oscillatory mode up the
grid), 14x; the bialternate product ``2A(U) (.) I``, singular at every Hopf point and neutral
saddle, all its roots at once from one companion eigenvalue problem of size ``n (n - 1)`` per case
(then classified by the eigenvalues of ``A``), 1.7x (1.9x for the 7-state unsteady model, where
the straightforward approach is 17x). The bialternate product is the runner-up, and has no grid to
miss a narrow instability window, but its cost grows as ``n^6`` against ``n^3`` here, it loses
digits to the electrical pole in ``A``, and it needs the eigenvalues at each real root to tell
Hopf points from neutral saddles. The Hurwitz scan costs about 0.3 us per case and grid speed for
5 states (2 us for 7) against 6-14 us for one eigenvalue decomposition of ``A``, keeps the grid
semantics of the eigenvalue scan and falls back to it.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq, linear_sum_assignment

from aeroharvest import _display
from aeroharvest.analysis import hurwitz
from aeroharvest.model import AeroelasticSystem, Case
from aeroharvest.model.impedance_stack import ImpedanceStack
from aeroharvest.validation import ParameterError, check_range

SHIFT = 1.0
OSCILLATORY = 1e-9  # |Im s| above which a mode counts as oscillatory (dimensionless frequency)


#: Entries above this make plain ``eig`` lose the section's modes (the fast electrical pole).
BADLY_SCALED = 1e6


def _eigenvalues_of_stack(matrices: np.ndarray) -> np.ndarray:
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


def _check_speeds(speeds) -> np.ndarray:
    speeds = np.atleast_1d(np.asarray(speeds, dtype=float))
    bad = ~np.isfinite(speeds) | (speeds < 0)
    if speeds.ndim != 1 or speeds.size == 0:
        raise ParameterError("speeds must be a non-empty 1-D array")
    if bad.any():
        raise ParameterError(
            f"speed = {speeds[bad][0]!r} is out of range: allowed is a finite number >= 0"
        )
    return speeds


def eigenvalues(case: Case | str, speed: float) -> np.ndarray:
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
    from aeroharvest.casefile import as_case

    speed = float(_check_speeds([speed])[0])
    values = _eigenvalues_of_stack(AeroelasticSystem(as_case(case)).state_matrix(speed)[None])[0]
    return values[np.lexsort((values.real, values.imag))]


@dataclass(frozen=True, eq=False)
class EigenvalueSweep:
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

    __repr__ = _display.text_repr
    _repr_html_ = _display.html_repr

    def _summary(self) -> _display.Summary:
        rows = [
            _display.speeds_row(self.speeds),
            ("modes", self.eigenvalues.shape[1], ""),
            ("max_growth_rate", float(np.nanmax(self.growth_rate)), "Re s / ω_h"),
        ]
        return _display.Summary("EigenvalueSweep", None, f"method: {self.method}", rows)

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
                "case": json.dumps(self.case.to_dict()),
                "method": self.method,
            },
        )

    def to_pandas(self):
        """The sweep as a ``pandas.DataFrame`` (through :meth:`to_xarray`).

        Returns
        -------
        pandas.DataFrame
            One row per ``(speed, mode)``.
        """
        return self.to_xarray().to_dataframe()


def eigenvalue_sweep(case: Case | str, speeds: np.ndarray) -> EigenvalueSweep:
    """Compute the eigenvalues of ``A(U)`` at every speed in ``speeds``, tracked by continuity.

    Parameters
    ----------
    case : Case or str
        The case, a case file or a preset name.
    speeds : array_like
        Dimensionless speeds ``U/(omega_h b)``, finite and >= 0.

    Returns
    -------
    EigenvalueSweep
        ``eigenvalues[k, j]`` of mode ``j`` at ``speeds[k]`` (modes matched between neighbouring
        speeds by least total distance), with growth rates, frequencies and damping ratios.
        A frequency-domain model (exact Theodorsen) has no ``A(U)``: its modes come from the p-k
        method (:func:`aeroharvest.analysis.frequency_domain.pk_eigenvalue_sweep`).

    Raises
    ------
    ParameterError
        If a speed is negative or not finite, or ``speeds`` is empty.

    See Also
    --------
    eigenvalues : At one speed.

    Examples
    --------
    >>> import numpy as np
    >>> import aeroharvest as ah
    >>> modes = ah.eigenvalue_sweep("seed-quasi-steady", np.linspace(0.1, 2.5, 25))
    >>> bool((modes.growth_rate[0] < 0).all()), bool((modes.growth_rate[-1] > 0).any())
    (True, True)
    """
    from aeroharvest.casefile import as_case

    case = as_case(case)
    speeds = _check_speeds(speeds)
    if not case.aero.time_domain:
        from aeroharvest.analysis.frequency_domain import pk_eigenvalue_sweep

        return pk_eigenvalue_sweep(case, speeds)
    raw = _eigenvalues_of_stack(AeroelasticSystem(case).state_matrices(speeds))
    tracked = np.empty_like(raw)
    first = raw[0]
    tracked[0] = first[np.lexsort((first.real, first.imag))]
    for k in range(1, len(speeds)):
        cost = np.abs(tracked[k - 1][:, None] - raw[k][None, :])
        rows, cols = linear_sum_assignment(cost)
        tracked[k, rows] = raw[k, cols]
    return EigenvalueSweep(case=case, speeds=speeds, eigenvalues=tracked)


def _oscillatory_growth(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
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


@dataclass(frozen=True, kw_only=True)
class FlutterSettings:
    """Settings of the linear flutter search.

    ``min_speed`` to ``max_speed`` is scanned on a grid (uniform with spacing ``2 step`` up to 1,
    then geometric with ratio ``1 + step``); the first crossing of an oscillatory mode is refined
    to ``rtol``. A mode that is unstable only between two grid speeds is not seen: lower ``step``.

    ``compare_theodorsen`` also solves, for every Jones-Wagner (``unsteady``) and Peters case, the
    same section with exact Theodorsen aerodynamics and reports its flutter speed beside
    (:attr:`LinearFlutter.exact_theodorsen_speed`). Off by default: it costs a p-k scan and a
    Newton solve per case (a fraction of a second), which a large sweep should ask for.

    Parameters
    ----------
    min_speed : float, optional
        Lowest speed scanned, ``U/(omega_h b)`` (> 0).
    max_speed : float, optional
        Highest speed scanned (> ``min_speed``).
    step : float, optional
        Grid step (> 0, at most 0.5): spacing ``2 step`` up to 1, then ratio ``1 + step``.
    rtol : float, optional
        Relative tolerance of the refined speed and frequency (> 0, < 1e-3).
    compare_theodorsen : bool, optional
        Also solve the same section with exact Theodorsen aerodynamics.

    Raises
    ------
    ParameterError
        If a setting is out of range.

    See Also
    --------
    linear_flutter : Takes these settings.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> settings = ah.FlutterSettings(max_speed=3.0, step=0.01)
    >>> round(ah.flutter("seed-quasi-steady", settings).speed, 5)
    2.01674
    """

    min_speed: float = 1e-3
    max_speed: float = 200.0
    step: float = 0.02
    rtol: float = 1e-13
    compare_theodorsen: bool = False

    def __post_init__(self) -> None:
        check_range("flutter.min_speed", self.min_speed, above=0.0)
        check_range("flutter.max_speed", self.max_speed, above=self.min_speed)
        check_range("flutter.step", self.step, above=0.0, at_most=0.5)
        check_range("flutter.rtol", self.rtol, above=0.0, below=1e-3)
        if not isinstance(self.compare_theodorsen, bool):
            raise ParameterError(
                f"flutter.compare_theodorsen = {self.compare_theodorsen!r} must be true or false"
            )

    def grid(self) -> np.ndarray:
        """The speeds scanned.

        Returns
        -------
        numpy.ndarray
            The increasing speeds ``U/(omega_h b)`` from ``min_speed`` to ``max_speed``.
        """
        low = np.arange(self.min_speed, min(1.0, self.max_speed), 2 * self.step)
        start = max(1.0, self.min_speed)
        count = int(np.ceil(np.log(self.max_speed / start) / np.log1p(self.step))) + 1
        high = start * (1.0 + self.step) ** np.arange(max(count, 1))
        grid = np.unique(np.concatenate([low, high[high < self.max_speed], [self.max_speed]]))
        return grid


@dataclass(frozen=True, kw_only=True, eq=False)
class LinearFlutter:
    """Linear flutter (Hopf) and divergence speeds of a case.

    ``speed`` is ``U/(omega_h b)`` where the largest real part of an oscillatory mode of ``A(U)``
    first crosses zero (None if it does not in the scanned range), ``frequency`` is ``omega/omega_h``
    there, ``divergence_speed`` the first speed where a real eigenvalue crosses zero.
    ``critical_real_part`` is ``Re s`` of the critical eigenvalue of ``A`` at ``speed``, recomputed
    from the state matrix as a check (for exact Theodorsen, which has no ``A``: the growth rate of
    the critical mode recomputed by the p-k method at ``speed``).

    ``exact_theodorsen_speed`` is the flutter speed of the same section with exact Theodorsen
    aerodynamics, beside a Jones-Wagner or Peters speed when ``settings.compare_theodorsen``
    (None otherwise, and for the quasi-steady and Theodorsen models themselves).
    ``characteristic_residual`` (exact Theodorsen only) is ``|det Z(i omega, U)|`` at the reported
    point over ``|Z_hh Z_aa| + |Z_ha Z_ah|``, the size of the terms that cancel.

    Parameters
    ----------
    case : Case
        The case analysed.
    speed : float or None
        Flutter (Hopf) speed ``U/(omega_h b)``; None if there is none in the range.
    frequency : float or None
        Flutter frequency ``omega/omega_h``.
    divergence_speed : float or None
        First static divergence speed in the range, ``U/(omega_h b)``.
    status : str
        ``"flutter"``, ``"stable"`` or ``"unstable-at-start"``.
    message : str
        What was found, in words.
    critical_real_part : float or None
        ``Re s`` of the critical eigenvalue at ``speed`` (a check: about 0).
    settings : FlutterSettings, optional
        The settings used.
    exact_theodorsen_speed : float or None, optional
        Flutter speed of the section with exact Theodorsen aerodynamics, when compared.
    characteristic_residual : float or None, optional
        Exact Theodorsen only: relative ``|det Z(i omega, U)|`` at the point.

    See Also
    --------
    linear_flutter : Makes one.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> result = ah.flutter("seed-quasi-steady")
    >>> result.status, round(result.speed, 5), round(result.frequency, 5)
    ('flutter', 2.01674, 0.62036)
    >>> result.to_dict()["flutter_speed"] == result.speed
    True
    """

    case: Case
    speed: float | None
    frequency: float | None
    divergence_speed: float | None
    status: str
    message: str
    critical_real_part: float | None
    settings: FlutterSettings = field(default_factory=FlutterSettings)
    exact_theodorsen_speed: float | None = None
    characteristic_residual: float | None = None

    __repr__ = _display.text_repr
    _repr_html_ = _display.html_repr

    def _summary(self) -> _display.Summary:
        rows = [
            ("speed", self.speed, _display.SPEED),
            ("frequency", self.frequency, _display.FREQUENCY),
            ("divergence_speed", self.divergence_speed, _display.SPEED),
            ("critical_real_part", self.critical_real_part, "Re s / ω_h"),
        ]
        if self.exact_theodorsen_speed is not None:
            rows.append(("exact_theodorsen_speed", self.exact_theodorsen_speed, _display.SPEED))
        return _display.Summary("LinearFlutter", self.status, self.message, rows)

    def to_dict(self) -> dict:
        """Plain-data form (the CLI's JSON).

        Returns
        -------
        dict
            Speeds, frequency, status, message, checks, settings and the case, as plain Python data.
        """
        return {
            "flutter_speed": self.speed,
            "flutter_frequency": self.frequency,
            "divergence_speed": self.divergence_speed,
            "status": self.status,
            "message": self.message,
            "critical_real_part": self.critical_real_part,
            "exact_theodorsen_speed": self.exact_theodorsen_speed,
            "characteristic_residual": self.characteristic_residual,
            "settings": {
                "min_speed": self.settings.min_speed,
                "max_speed": self.settings.max_speed,
                "step": self.settings.step,
                "rtol": self.settings.rtol,
                "compare_theodorsen": self.settings.compare_theodorsen,
            },
            "case": self.case.to_dict(),
        }

    def to_xarray(self):
        """The scalar results as an ``xarray.Dataset`` of 0-d variables, settings in attributes.

        Returns
        -------
        xarray.Dataset
            One 0-d variable per scalar result; status, message, settings and case in the attributes.
        """
        from aeroharvest.analysis.conversion import scalar_dataset

        return scalar_dataset(self.to_dict(), self.status, self.message)

    def to_pandas(self):
        """The scalar results as a ``pandas.Series``.

        Returns
        -------
        pandas.Series
            The 0-d variables of :meth:`to_xarray`.
        """
        return self.to_xarray().to_pandas()


def _newton_hopf(
    stack: ImpedanceStack,
    speed: np.ndarray,
    omega: np.ndarray,
    rtol: float,
    iterations: int = 40,
):
    """Solve ``det Z(i omega, U) = 0`` for every case at once by Newton's method in ``(U, omega)``."""
    speed, omega = speed.astype(float).copy(), omega.astype(float).copy()
    converged = np.zeros(len(speed), dtype=bool)
    for _ in range(iterations):
        active = ~converged & np.isfinite(speed) & np.isfinite(omega)
        if not active.any():
            break
        idx = np.nonzero(active)[0]
        value, d_s, d_u = stack.take(idx).characteristic(1j * omega[idx], speed[idx])
        d_w = 1j * d_s
        # [[Re dF/dU, Re dF/dw], [Im dF/dU, Im dF/dw]] [dU, dw] = -[Re F, Im F]
        a, b, c, d = d_u.real, d_w.real, d_u.imag, d_w.imag
        det = a * d - b * c
        with np.errstate(divide="ignore", invalid="ignore"):
            du = (-value.real * d + value.imag * b) / det
            dw = (-value.imag * a + value.real * c) / det
        speed[idx] += du
        omega[idx] += dw
        done = (np.abs(du) <= rtol * np.abs(speed[idx])) & (np.abs(dw) <= rtol * np.abs(omega[idx]))
        converged[idx[done]] = True
    return speed, np.abs(omega), converged


def _divergence_batch(stack: ImpedanceStack, settings: FlutterSettings) -> np.ndarray:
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


def divergence_speed(case: Case, settings: FlutterSettings | None = None) -> float | None:
    """First speed where ``det Z(0, U)`` (the static stiffness) changes sign, or None.

    The static stiffness is ``Z0 + U^2 Z2`` exactly (the harvester adds nothing at ``s = 0``), so
    ``det Z(0, U)`` is a quadratic in ``U^2``, solved in closed form (for every model: exact
    Theodorsen has ``C(0) = 1``, the Wagner and Peters lags settle to the same static loads).
    """
    if not case.aero.time_domain:
        from aeroharvest.analysis.frequency_domain import divergence_speeds

        value = divergence_speeds([case], settings or FlutterSettings())[0]
        return None if np.isnan(value) else float(value)
    value = _divergence_batch(ImpedanceStack.from_cases([case]), settings or FlutterSettings())[0]
    return None if np.isnan(value) else float(value)


def _eigenvalue_scan(coefficients, grid: np.ndarray, start=None, chunk: int = 24):
    """First crossing of an oscillatory mode per case on ``grid`` from the eigenvalues of ``A`` at
    every speed, each case from its own ``start`` index (default 0), up in chunks: the reference
    :func:`_scan` hands cases over to.

    Returns the bracket index (-1: none; -2: unstable at the first speed) and the growth rates and
    critical eigenvalues at both ends of the bracket.
    """
    a0, a1, a2 = coefficients
    n = a0.shape[0]
    start = np.zeros(n, dtype=np.int64) if start is None else np.asarray(start, dtype=np.int64)
    bracket = np.full(n, -1)
    low = np.zeros((n, 2))
    ends = np.zeros((n, 2), dtype=complex)
    previous_growth = np.full(n, np.nan)
    previous_critical = np.zeros(n, dtype=complex)
    active = np.nonzero(start < len(grid))[0]
    for offset in range(0, len(grid), chunk):
        active = active[start[active] + offset < len(grid)]
        if active.size == 0:
            break
        index = start[active, None] + offset + np.arange(chunk)[None, :]
        inside = index < len(grid)
        u = grid[np.minimum(index, len(grid) - 1)][:, :, None, None]
        matrices = a0[active, None] + u * a1[active, None] + u**2 * a2[active, None]
        growth, critical = _oscillatory_growth(_eigenvalues_of_stack(matrices))
        growth[~inside] = np.nan  # past the end: no crossing
        growth = np.concatenate([previous_growth[active, None], growth], axis=1)
        critical = np.concatenate([previous_critical[active, None], critical], axis=1)
        if offset == 0:
            unstable = (growth[:, 1] >= 0.0) & (start[active] == 0)
            bracket[active[unstable]] = -2
        crossing = (growth[:, :-1] < 0.0) & (growth[:, 1:] >= 0.0)
        found = crossing.any(axis=1) & (bracket[active] != -2)
        first = np.argmax(crossing, axis=1)
        for k in np.nonzero(found)[0]:
            j = first[k]
            case_index = active[k]
            bracket[case_index] = start[case_index] + offset + j - 1
            low[case_index] = growth[k, j : j + 2]
            ends[case_index] = critical[k, j : j + 2]
        previous_growth[active] = growth[:, -1]
        previous_critical[active] = critical[:, -1]
        active = active[(bracket[active] == -1)]
    return bracket, low, ends


def _at_speeds(coefficients, index: np.ndarray, speeds: np.ndarray) -> np.ndarray:
    """Eigenvalues of ``A`` of the cases ``index``, each at its own speed."""
    a0, a1, a2 = coefficients
    u = speeds[:, None, None]
    return _eigenvalues_of_stack(a0[index] + u * a1[index] + u**2 * a2[index])


def _orlando_sign(values: np.ndarray) -> np.ndarray:
    """Sign of ``Delta_{n-1}`` from the eigenvalues (Orlando's formula, ``a_n > 0``), per row."""
    n = values.shape[-1]
    i, j = np.triu_indices(n, 1)
    sums = values[:, i] + values[:, j]
    with np.errstate(invalid="ignore", divide="ignore"):
        phases = np.prod(sums / np.abs(sums), axis=-1)  # unit factors: no overflow
    sign = np.where(phases.real < 0, -1.0, 1.0)
    return sign * (-1.0) ** (n * (n - 1) // 2)


#: Grid intervals per segment of the Hurwitz scan (one interpolation of ``a_k(U)`` each).
SEGMENT = 32


def _scan(stack: ImpedanceStack, coefficients, grid: np.ndarray, segment: int = SEGMENT):
    """First Hopf bracket per case on ``grid`` from the sign of the Hurwitz determinant.

    The lowest speed is checked by the Routh-Hurwitz test; where it does not show every root
    stable, the eigenvalues decide (unstable at the start; or a real root unstable, which leaves
    the case to the eigenvalue scan; or stable after all, and the sign of ``Delta_{n-1}`` to
    follow is theirs). Up to the first static divergence (``a_0`` through 0) no root is real and
    positive, so there is no neutral saddle and the first change of sign of ``Delta_{n-1}`` is
    the first crossing; from a divergence on, the case is left to the eigenvalue scan.

    Returns the bracket index (-1: none; -2: unstable at the first speed), the fraction of the
    bracket where ``Delta`` interpolates to zero and the frequency interpolated there from the
    Routh array (the refinement's starting point) and, for the cases left to
    :func:`_eigenvalue_scan`, the grid index to start it from (-1 for the others).
    """
    n = len(stack)
    bracket = np.full(n, -1)
    fraction = np.full(n, np.nan)
    omega = np.full(n, np.nan)
    handover = np.full(n, -1, dtype=np.int64)
    pencil, leading = stack.pencil_coefficients()
    degree = hurwitz.degree_bound(pencil)
    sign = np.ones(n)
    lower, delta, squared, ended = hurwitz.first_sign_change(
        pencil, leading, grid, sign, degree, segment, test_start=True
    )
    unclear = np.nonzero(ended == hurwitz.NOT_STABLE_AT_START)[0]
    if unclear.size:
        values = _at_speeds(coefficients, unclear, np.full(unclear.size, grid[0]))
        growth, _ = _oscillatory_growth(values)
        bracket[unclear[growth >= 0.0]] = -2
        real_unstable = (growth < 0.0) & (values.real.max(axis=1) >= 0.0)
        handover[unclear[real_unstable]] = 0
        again = unclear[(growth < 0.0) & ~real_unstable]
        if again.size:  # stable after all: scan with the sign the eigenvalues give
            sign[again] = _orlando_sign(values[(growth < 0.0) & ~real_unstable])
            found = hurwitz.first_sign_change(
                pencil[again], leading[again], grid, sign[again], degree, segment, test_start=False
            )
            for whole, part in zip((lower, delta, squared, ended), found, strict=True):
                whole[again] = part
    pending = np.nonzero(ended != hurwitz.NOT_STABLE_AT_START)[0]
    lower, delta, squared, diverged = (
        lower[pending],
        delta[pending],
        squared[pending],
        ended[pending],
    )
    handover[pending[diverged == hurwitz.DIVERGENCE]] = lower[diverged == hurwitz.DIVERGENCE]
    crossing = (lower >= 0) & (diverged == hurwitz.SIGN_CHANGE)
    done = pending[crossing]
    bracket[done] = lower[crossing]
    (d0, d1), (w0, w1) = delta[crossing].T, squared[crossing].T
    with np.errstate(invalid="ignore", divide="ignore"):
        share = d0 / (d0 - d1)
    share = np.where(np.isfinite(share) & (share >= 0) & (share <= 1), share, 0.5)
    fraction[done] = share
    with np.errstate(invalid="ignore"):
        # from the lower end alone where the upper one is past the Routh array's reach
        omega[done] = np.sqrt(np.where(np.isfinite(w1), w0 + share * (w1 - w0), w0))
    late = np.nonzero(handover > 0)[0]
    if late.size:  # the eigenvalue scan from where the Hurwitz scan stopped, if still stable there
        growth, _ = _oscillatory_growth(_at_speeds(coefficients, late, grid[handover[late]]))
        handover[late[growth >= 0.0]] = 0
    return bracket, fraction, omega, handover


def _refine(stack, grid, bracket, fraction, omega, rtol, iterations=40):
    """Newton's method from the brackets' guesses; also whether it ended in (or next to) them."""
    lo, hi = grid[bracket], grid[bracket + 1]
    width = hi - lo
    speed, frequency, ok = _newton_hopf(stack, lo + fraction * width, omega, rtol, iterations)
    ok &= (speed >= lo - 0.5 * width) & (speed <= hi + 0.5 * width) & (frequency > OSCILLATORY)
    return speed, frequency, ok


def _eigenvalue_path(stack, coefficients, grid, cases, index, start, rtol):
    """The eigenvalue scan's bracket (from grid index ``start``), refined by Newton, bisection
    where it fails, for the cases ``index`` the Hurwitz scan leaves to it. Returns brackets,
    speeds and frequencies."""
    bracket, growth, critical = _eigenvalue_scan(tuple(a[index] for a in coefficients), grid, start)
    speed = np.full(index.size, np.nan)
    omega = np.full(index.size, np.nan)
    found = np.nonzero(bracket >= 0)[0]
    if found.size:
        g0, g1 = growth[found, 0], growth[found, 1]
        fraction = -g0 / (g1 - g0)
        w0, w1 = np.abs(critical[found, 0].imag), np.abs(critical[found, 1].imag)
        speed[found], omega[found], ok = _refine(
            stack.take(index[found]),
            grid,
            bracket[found],
            fraction,
            w0 + fraction * (w1 - w0),
            rtol,
        )
        for j in found[~ok]:
            k = bracket[j]
            speed[j], omega[j] = _bisect_hopf(cases[index[j]], grid[k], grid[k + 1])
    return bracket, speed, omega


def _critical_check(coefficients, index, speed, omega):
    """At each reported speed: ``Re`` of the eigenvalue of ``A`` nearest ``i omega``, and the
    largest growth rate of the other oscillatory modes (its conjugate left out)."""
    values = _at_speeds(coefficients, index, speed)
    rows = np.arange(index.size)
    nearest = np.argmin(np.abs(values - 1j * omega[:, None]), axis=1)
    mirror = np.argmin(np.abs(values + 1j * omega[:, None]), axis=1)
    others = values.copy()
    others[rows, nearest] = others[rows, mirror] = np.nan  # growth below ignores nan entries
    growth = np.where(np.abs(others.imag) > OSCILLATORY, others.real, -np.inf)
    return values[rows, nearest].real, growth.max(axis=1)


def linear_flutter_batch(
    cases: Sequence[Case | str], settings: FlutterSettings | None = None
) -> list[LinearFlutter]:
    """:func:`linear_flutter` for many cases at once, vectorised over the cases of each layout.

    The first crossing of each case is bracketed by the sign of the Hurwitz determinant up the
    grid (module docstring), refined by Newton's method on ``det Z(i omega, U) = 0`` for all cases
    together, and checked with the eigenvalues of ``A`` at the speed found. Cases the Hurwitz scan
    cannot decide take the eigenvalue scan up the grid, with bisection on the polished growth
    rate where Newton fails. Exact Theodorsen cases (no ``A(U)``) and
    ``settings.compare_theodorsen`` are handled by
    :func:`aeroharvest.analysis.frequency_domain.flutter_with_frequency_domain`.

    Parameters
    ----------
    cases : list of Case or str
        The cases (cases, case files or preset names), in any mix of models and layouts.
    settings : FlutterSettings, optional
        Scan range, grid step and tolerance, for all cases.

    Returns
    -------
    list of LinearFlutter
        One result per case, in the order of ``cases``.

    Raises
    ------
    ParameterError
        If a case or a setting is not valid.

    See Also
    --------
    linear_flutter : One case.

    Examples
    --------
    >>> import dataclasses
    >>> import aeroharvest as ah
    >>> base = ah.load_case("seed-quasi-steady")
    >>> cases = [
    ...     dataclasses.replace(base, harvester=dataclasses.replace(base.harvester, kappa=k))
    ...     for k in (2e-6, 5e-6, 8e-6)
    ... ]
    >>> [round(r.speed, 4) for r in ah.linear_flutter_batch(cases)]
    [1.9811, 2.0167, 2.0847]
    """
    from aeroharvest.casefile import as_case

    settings = settings or FlutterSettings()
    resolved = [as_case(case) for case in cases]
    if not resolved:
        return []
    if settings.compare_theodorsen or any(not case.aero.time_domain for case in resolved):
        # Exact Theodorsen cases, and the comparison: aeroharvest.analysis.frequency_domain.
        from aeroharvest.analysis.frequency_domain import flutter_with_frequency_domain

        return flutter_with_frequency_domain(resolved, settings)
    layouts: dict[tuple, list[int]] = {}
    for k, case in enumerate(resolved):
        layouts.setdefault(case.state_labels, []).append(k)
    if len(layouts) > 1:  # one stack per state layout
        out: list[LinearFlutter | None] = [None] * len(resolved)
        for group in layouts.values():
            for k, r in zip(
                group, linear_flutter_batch([resolved[k] for k in group], settings), strict=True
            ):
                out[k] = r
        return out
    stack = ImpedanceStack.from_cases(resolved)
    grid = settings.grid()
    coefficients = stack.state_matrix_coefficients()
    bracket, fraction, guess, handover = _scan(stack, coefficients, grid)
    divergence = _divergence_batch(stack, settings)
    speed = np.full(len(resolved), np.nan)
    omega = np.full(len(resolved), np.nan)
    found = np.nonzero(bracket >= 0)[0]
    if found.size:
        # from the scan's guess Newton converges in about 5 steps where it converges at all
        speed[found], omega[found], ok = _refine(
            stack.take(found),
            grid,
            bracket[found],
            fraction[found],
            guess[found],
            settings.rtol,
            iterations=12,
        )
        missed = found[~ok]
        if missed.size:
            # the Routh array's frequency is off where a root sits next to 0 (an open circuit's
            # electrical pole): start again from the critical eigenvalue at the guessed speed
            k = bracket[missed]
            at = grid[k] + fraction[missed] * (grid[k + 1] - grid[k])
            _, critical = _oscillatory_growth(_at_speeds(coefficients, missed, at))
            speed[missed], omega[missed], ok = _refine(
                stack.take(missed),
                grid,
                k,
                fraction[missed],
                np.abs(critical.imag),
                settings.rtol,
            )
            handover[missed[~ok]] = 0
    check = np.full(len(resolved), np.nan)
    flutters = np.nonzero(np.isfinite(speed) & (handover < 0))[0]
    if flutters.size:
        check[flutters], others = _critical_check(
            coefficients, flutters, speed[flutters], omega[flutters]
        )
        # another oscillatory mode already unstable at the Hopf point: the growth turned >= 0
        # before without crossing the axis (a pair born unstable), which the eigenvalue scan sees
        handover[flutters[others >= 0.0]] = 0
    index = np.nonzero(handover >= 0)[0]
    if index.size:
        bracket[index], speed[index], omega[index] = _eigenvalue_path(
            stack, coefficients, grid, resolved, index, handover[index], settings.rtol
        )
        again = index[np.isfinite(speed[index])]
        if again.size:
            check[again], _ = _critical_check(coefficients, again, speed[again], omega[again])
    # Python numbers once for all, not a NumPy scalar per access (the scan costs as little)
    divergence, bracket, speed, omega, check = (
        values.tolist() for values in (divergence, bracket, speed, omega, check)
    )
    results = []
    for i, case in enumerate(resolved):
        div = None if math.isnan(divergence[i]) else divergence[i]
        if bracket[i] < 0:
            status, message = (
                (
                    "unstable-at-start",
                    f"an oscillatory mode is already unstable at the lowest "
                    f"speed {grid[0]:g}; lower flutter.min_speed",
                )
                if bracket[i] == -2
                else (
                    "stable",
                    f"no oscillatory mode crosses to instability up to speed "
                    f"{grid[-1]:g}; raise flutter.max_speed to look further",
                )
            )
            results.append(
                LinearFlutter(
                    case=case,
                    speed=None,
                    frequency=None,
                    divergence_speed=div,
                    status=status,
                    critical_real_part=None,
                    settings=settings,
                    message=message,
                )
            )
            continue
        message = "flutter (Hopf point) found"
        if div is not None and div < speed[i]:
            message += f"; note that static divergence comes first, at {div:.10g}"
        results.append(
            LinearFlutter(
                case=case,
                speed=float(speed[i]),
                frequency=float(omega[i]),
                divergence_speed=div,
                status="flutter",
                critical_real_part=float(check[i]),
                settings=settings,
                message=message,
            )
        )
    return results


def _bisect_hopf(case: Case, low: float, high: float) -> tuple[float, float]:
    """Fallback: bisection on the polished critical growth rate."""
    system = AeroelasticSystem(case)

    def critical(u: float) -> complex:
        _, crit = _oscillatory_growth(_eigenvalues_of_stack(system.state_matrix(u)[None]))
        return polish_eigenvalue(system, complex(crit[0]), u)

    speed = brentq(lambda u: critical(u).real, low, high, xtol=1e-300, rtol=1e-15, maxiter=200)
    return float(speed), float(abs(critical(speed).imag))


def linear_flutter(case: Case | str, settings: FlutterSettings | None = None) -> LinearFlutter:
    """Linear flutter speed and frequency of ``case`` (eigenvalues of ``A(U)``, refined on ``det Z``).

    The flutter (Hopf) speed is the first ``U`` at which the largest real part of an oscillatory
    eigenvalue of the state matrix of Eq. (3) crosses zero; it is refined by Newton's method on the
    reduced characteristic function ``det Z(i omega, U) = 0`` to ``settings.rtol``. The nonlinear
    term ``delta h^3`` has no part in it: it leaves the linearisation, and so the Hopf point,
    unchanged. The same computation as :func:`linear_flutter_batch` for one case.

    Parameters
    ----------
    case : Case or str
        The case (its harvester, aerodynamics and structure; initial conditions play no part).
    settings : FlutterSettings, optional
        Scan range, grid step and refinement tolerance (:class:`FlutterSettings`).

    Returns
    -------
    LinearFlutter
        ``speed`` (``U/(omega_h b)``), ``frequency`` (``omega/omega_h``), ``divergence_speed``,
        ``status`` (``"flutter"``, ``"stable"`` or ``"unstable-at-start"``), ``message``, and the
        check ``critical_real_part`` recomputed from ``A`` at the reported speed.

    Raises
    ------
    ParameterError
        If the case or a setting is not valid.

    See Also
    --------
    linear_flutter_batch : Many cases at once.
    eigenvalue_sweep : The modes over a range of speeds (V-g-f).
    hopf : The same point with its type (super- or subcritical).

    Examples
    --------
    >>> import aeroharvest as ah
    >>> result = ah.linear_flutter(ah.load_case("seed-quasi-steady"))
    >>> round(result.speed, 5), round(result.divergence_speed, 5)
    (2.01674, 2.48835)
    """
    return linear_flutter_batch([case], settings)[0]
