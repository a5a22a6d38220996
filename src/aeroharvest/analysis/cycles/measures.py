"""What is measured on a closed cycle, once for ``lco`` and the branches alike: the half
peak-to-peak amplitudes, the mean powers of Eq. (4), the mean power of the aerodynamic loads and the
energy balance, and the return residual.

One compiled run over the period (:func:`aeroharvest.integrators.codegen.moments_kernel`)
integrates the mean moments ``<y y^T>``, ``<f y^T>``, ``<f f^T>`` (4-point Gauss-Legendre on each
step's cubic Hermite interpolant) and keeps each state's extremes; everything else follows from
them, with no history stored::

    P_h = zeta_h <h'^2>,   P_alpha = zeta_alpha <alpha'^2>,   P_e = <v^2> / lambda      (Eq. (4))

and, with ``F = -M q'' - C q' - K q + W z = P y + Q f`` the aerodynamic loads on ``(h, alpha)``,
``<F . q'>`` (the mean aerodynamic power) and the energy residual::

    (<F . q'> - P_h - P_alpha - P_e) / sqrt(<|F|^2> <|q'|^2>),

the work of the loads that the dissipation does not account for, relative to the largest
``<F . q'>`` the sizes of ``F`` and ``q'`` allow (Cauchy-Schwarz). The nonlinear restoring terms do
no work over a closed cycle (they are conservative), so they do not enter.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from aeroharvest.analysis.time.simulate import state_bounds
from aeroharvest.integrators import VectorField
from aeroharvest.model import AeroelasticSystem, Case


@dataclass(frozen=True, kw_only=True, eq=False)
class CycleMeasures:
    """What is measured on one closed period of a cycle (module docstring): the half
    peak-to-peak ``amplitude`` of every state, the means of Eq. (4) ``power``, the mean
    ``aerodynamic_power`` and the scale it is judged against (``aerodynamic_scale``), the
    ``energy_residual`` and the ``return_residual`` ``max |y(T) - y(0)|`` over the amplitudes, and
    the ``extrema`` ``(min, max)`` of every state (an asymmetric cycle's offset is their mean)."""

    amplitude: Mapping[str, float]
    power: Mapping[str, float]
    aerodynamic_power: float
    aerodynamic_scale: float
    energy_residual: float | None
    return_residual: float
    extrema: Mapping[str, tuple[float, float]] = field(default_factory=dict)


def moment_measures(
    labels: tuple[str, ...],
    power: Mapping[str, float],
    aero: float,
    scale: float,
    highs: np.ndarray,
    lows: np.ndarray,
    y0: np.ndarray,
    y_end: np.ndarray,
) -> CycleMeasures:
    """The measures of a cycle from its powers, its aerodynamic power and scale, the extremes of
    its states and its two ends (the one definition of the amplitude, the energy residual and
    the return residual)."""
    amplitude = {
        label: float(0.5 * (hi - lo)) for label, hi, lo in zip(labels, highs, lows, strict=True)
    }
    sizes = np.array([max(amplitude[label], 1e-300) for label in labels])
    dissipated = sum(power.values())
    return CycleMeasures(
        amplitude=MappingProxyType(amplitude),
        power=MappingProxyType(dict(power)),
        aerodynamic_power=aero,
        aerodynamic_scale=scale,
        energy_residual=float((aero - dissipated) / scale) if scale > 0 else None,
        return_residual=float(np.max(np.abs(y_end - y0) / sizes)),
        extrema=MappingProxyType(
            {
                label: (float(lo), float(hi))
                for label, hi, lo in zip(labels, highs, lows, strict=True)
            }
        ),
    )


class CaseMoments:
    """A case's cycle measures from the moments: where its states are, its aerodynamic load rows
    and the powers of Eq. (4). Every case of a family shares one state layout."""

    def __init__(self, case: Case):
        self.labels = case.state_labels
        index = self.labels.index
        self.positions = [index("h"), index("alpha")]
        self.rates = (index("h_dot"), index("alpha_dot"))
        self.lags = [index(label) for label in case.aero.state_labels]
        self.voltage = index("v") if "v" in self.labels else None

    def load_rows(self, case: Case, speed: float) -> tuple[np.ndarray, np.ndarray]:
        """``P``, ``Q`` with ``F = -M q'' - C q' - K q + W z = P y + Q f`` on ``(h, alpha)``, from
        the aerodynamic loads of ``case`` at ``speed``."""
        loads = case.aero.loads(speed)
        n = len(self.labels)
        rates = list(self.rates)
        p_matrix = np.zeros((2, n))
        q_matrix = np.zeros((2, n))
        p_matrix[:, self.positions] -= loads.stiffness
        p_matrix[:, rates] -= loads.damping
        p_matrix[:, self.lags] += loads.output
        q_matrix[:, rates] -= loads.mass
        return p_matrix, q_matrix

    def measures(
        self,
        case: Case,
        load_rows: tuple[np.ndarray, np.ndarray],
        s_yy: np.ndarray,
        s_fy: np.ndarray,
        s_ff: np.ndarray,
        highs: np.ndarray,
        lows: np.ndarray,
        y0: np.ndarray,
        y_end: np.ndarray,
    ) -> CycleMeasures:
        """Amplitudes, Eq. (4) powers and the energy balance from the cycle's mean moments
        ``<y y^T>``, ``<f y^T>``, ``<f f^T>`` (module docstring)."""
        structure = case.structure
        h_dot, alpha_dot = self.rates
        power = {
            "P_h": float(structure.zeta_h * s_yy[h_dot, h_dot]),
            "P_alpha": float(structure.zeta_alpha * s_yy[alpha_dot, alpha_dot]),
        }
        if case.harvester is not None:
            power["P_e"] = float(s_yy[self.voltage, self.voltage] / case.harvester.lam)
        p_matrix, q_matrix = load_rows
        rates = list(self.rates)
        # with S the selector of (h', alpha'): <F . q'> = tr(P <y y^T> S^T) + tr(Q <f y^T> S^T),
        # <|F|^2> = tr(P <yy> P^T) + 2 tr(P <fy>^T Q^T) + tr(Q <ff> Q^T), <|q'|^2> = tr(S <yy> S^T)
        aero = float(np.sum((p_matrix @ s_yy + q_matrix @ s_fy)[[0, 1], rates]))
        force_square = float(
            np.sum((p_matrix @ s_yy) * p_matrix)
            + 2 * np.sum((p_matrix @ s_fy.T) * q_matrix)
            + np.sum((q_matrix @ s_ff) * q_matrix)
        )
        rate_square = float(s_yy[h_dot, h_dot] + s_yy[alpha_dot, alpha_dot])
        scale = np.sqrt(max(force_square, 0.0) * max(rate_square, 0.0))
        return moment_measures(self.labels, power, aero, scale, highs, lows, y0, y_end)


class FixedCase:
    """A case at one speed as the family of one value that ``lco`` closes its orbit in: the
    shooting engine's view of it (its field, no parameter derivative, its measures), the phase
    ``f(x_0)[phase_index] = 0`` on the state whose peaks define the cycle."""

    def __init__(self, case: Case, speed: float, phase_index: int, displacement_bound: float):
        self.case = case
        self.speed = float(speed)
        self.labels = case.state_labels
        self.phase_index = phase_index
        self.bounds = state_bounds(case, displacement_bound)
        self._field = AeroelasticSystem(case).vector_field(self.speed)
        self._moments = CaseMoments(case)

    def field(self, value: float) -> VectorField:
        """The field (the same at every value: the speed is held)."""
        return self._field

    def derivatives(self, value: float) -> tuple[np.ndarray, np.ndarray, bool]:
        """No parameter moves: zero derivatives, exactly."""
        n = self._field.size
        return np.zeros((n, n)), np.zeros_like(self._field.vectors()), True

    def measure_moments(self, value, period, s_yy, s_fy, s_ff, highs, lows, y0, y_end):
        """The measures of the case's cycle from its moments (:class:`CaseMoments`)."""
        rows = self._moments.load_rows(self.case, self.speed)
        return self._moments.measures(self.case, rows, s_yy, s_fy, s_ff, highs, lows, y0, y_end)
