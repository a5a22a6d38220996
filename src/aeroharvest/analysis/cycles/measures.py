"""What is measured on a closed cycle: half peak-to-peak amplitudes, the mean powers of Eq. (4), the
mean power of the aerodynamic loads and the energy balance, and the return residual.

:func:`cycle_measures` measures a period stored as samples (``lco``); :func:`moment_measures`
turns the mean moments ``<y y^T>``, ``<f y^T>``, ``<f f^T>`` and the extremes that a compiled run
integrates over one period (the continuation, no history stored) into the same quantities.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from aeroharvest.analysis.time.peaks import peaks, troughs
from aeroharvest.analysis.time.power import aerodynamic_power, mean_powers, restoring_powers
from aeroharvest.model import Case


@dataclass(frozen=True, kw_only=True, eq=False)
class CycleMeasures:
    """What is measured on one closed period ``(t, y, dy)`` of a cycle: the half peak-to-peak
    ``amplitude`` of every state (from the samples and the Hermite peaks and troughs between
    them), the means of Eq. (4) ``power``, the mean ``aerodynamic_power`` and its magnitude
    ``aerodynamic_scale``, each restoring term's mean power, the ``energy_residual`` and the
    ``return_residual`` ``max |y(T) - y(0)|`` over the amplitudes."""

    amplitude: Mapping[str, float]
    power: Mapping[str, float]
    aerodynamic_power: float
    aerodynamic_scale: float
    restoring_power: Mapping[str, float]
    energy_residual: float | None
    return_residual: float


def half_peak_to_peak(
    labels: tuple[str, ...], t: np.ndarray, y: np.ndarray, dy: np.ndarray
) -> dict[str, float]:
    """Half the peak-to-peak of every state over ``(t, y, dy)``: from the samples and the
    Hermite peaks and troughs between them (the amplitude ``lco`` reports)."""
    amplitude = {}
    for i, label in enumerate(labels):
        highs = np.concatenate([y[:, i], peaks(t, y[:, i], dy[:, i]).values])
        lows = np.concatenate([y[:, i], troughs(t, y[:, i], dy[:, i]).values])
        amplitude[label] = float(0.5 * (highs.max() - lows.min()))
    return amplitude


def cycle_measures(
    case: Case, speed: float, t: np.ndarray, y: np.ndarray, dy: np.ndarray
) -> CycleMeasures:
    """The measures of a closed period (see :class:`CycleMeasures`); ``lco`` and the branches of
    the continuation both report these."""
    labels = case.state_labels
    amplitude = half_peak_to_peak(labels, t, y, dy)
    power = mean_powers(case, t, y, dy)
    aero_power, aero_scale = aerodynamic_power(case, speed, t, y, dy)
    restoring = restoring_powers(case, t, y, dy)
    dissipated = sum(power.values()) + sum(restoring.values())
    scale = np.array([max(amplitude[label], 1e-300) for label in labels])
    return CycleMeasures(
        amplitude=MappingProxyType(amplitude),
        power=MappingProxyType(power),
        aerodynamic_power=aero_power,
        aerodynamic_scale=aero_scale,
        restoring_power=MappingProxyType(restoring),
        energy_residual=float((aero_power - dissipated) / aero_scale) if aero_scale else None,
        return_residual=float(np.max(np.abs(y[-1] - y[0]) / scale)),
    )


def moment_measures(labels, power, aero, scale, highs, lows, y0, y_end):
    amplitude = {
        label: float(0.5 * (hi - lo)) for label, hi, lo in zip(labels, highs, lows, strict=True)
    }
    sizes = np.array([max(amplitude[label], 1e-300) for label in labels])
    dissipated = sum(power.values())
    return CycleMeasures(
        amplitude=MappingProxyType(amplitude),
        power=MappingProxyType(power),
        aerodynamic_power=aero,
        aerodynamic_scale=scale,
        restoring_power=MappingProxyType({}),
        energy_residual=float((aero - dissipated) / scale) if scale > 0 else None,
        return_residual=float(np.max(np.abs(y_end - y0) / sizes)),
    )
