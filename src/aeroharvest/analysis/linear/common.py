"""The linear flutter analysis's settings (:class:`FlutterSettings`) and result (:class:`LinearFlutter`),
shared by the state-space and the frequency-domain methods.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import ClassVar

import numpy as np

from aeroharvest import display
from aeroharvest.model import Case
from aeroharvest.results import Outcome, scalar_dataset
from aeroharvest.status import FlutterStatus
from aeroharvest.validation import ParameterError, check_range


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

    #: The kind of quantity (:data:`aeroharvest.model.scales.KINDS`) of each field with a unit:
    #: for an SI case, ``--setting`` gives it in SI (:func:`aeroharvest.units.settings_in_groups`).
    UNITS: ClassVar[Mapping[str, str]] = MappingProxyType(
        {"min_speed": "speed", "max_speed": "speed", "step": "speed"}
    )

    min_speed: float = 1e-3
    max_speed: float = 200.0
    step: float = 0.02
    rtol: float = 1e-13
    compare_theodorsen: bool = False

    def __post_init__(self) -> None:
        check_range("flutter.min_speed", self.min_speed, above=0.0)
        check_range(
            "flutter.max_speed",
            self.max_speed,
            above=self.min_speed,
            meaning="above flutter.min_speed",
        )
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

    def grid_size(self) -> float:
        """How many speeds :meth:`grid` has, at most, counted without making it.

        Returns
        -------
        float
            The count, for a cost estimate (a tiny ``step`` would make a grid too big to hold).
        """
        low = max(0.0, np.ceil((min(1.0, self.max_speed) - self.min_speed) / (2 * self.step)))
        start = max(1.0, self.min_speed)
        high = max(np.ceil(np.log(self.max_speed / start) / np.log1p(self.step)) + 1, 1.0)
        return float(low + high + 1)


@dataclass(frozen=True, kw_only=True, eq=False)
class LinearFlutter(Outcome):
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
    status : FlutterStatus
        ``"flutter"``, ``"stable"`` or ``"unstable-at-start"`` (a string).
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
    status: FlutterStatus
    message: str
    critical_real_part: float | None
    settings: FlutterSettings = field(default_factory=FlutterSettings)
    exact_theodorsen_speed: float | None = None
    characteristic_residual: float | None = None

    __repr__ = display.text_repr
    _repr_html_ = display.html_repr

    def _summary(self) -> display.Summary:
        rows = [
            ("speed", self.speed, display.SPEED),
            ("frequency", self.frequency, display.FREQUENCY),
            ("divergence_speed", self.divergence_speed, display.SPEED),
            ("critical_real_part", self.critical_real_part, "Re s / ω_h"),
        ]
        if self.exact_theodorsen_speed is not None:
            rows.append(("exact_theodorsen_speed", self.exact_theodorsen_speed, display.SPEED))
        return display.Summary("LinearFlutter", self.status, self.message, rows)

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
        return scalar_dataset(self.to_dict(), self.status, self.message, "flutter")

    def to_pandas(self):
        """The scalar results as a ``pandas.Series``.

        Returns
        -------
        pandas.Series
            The 0-d variables of :meth:`to_xarray`.
        """
        return self.to_xarray().to_pandas()


def flutter_point(result: LinearFlutter) -> tuple[float, float] | None:
    """``(speed, frequency)`` of a flutter result, None where it found none: where Newton on
    ``det Z(i omega, U) = 0`` starts for the same section with other aerodynamics."""
    if result.speed is None:
        return None
    assert result.frequency is not None  # a flutter speed is found with its frequency
    return result.speed, result.frequency
