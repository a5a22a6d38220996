"""Mean powers of Eq. (4) and the power of the aerodynamic loads, over a stretch of a solution.

    P_h = zeta_h h'^2,   P_alpha = zeta_alpha alpha'^2,   P_e = v^2 / lambda      (Eq. (4))

The means are quadratures on the cubic Hermite interpolant of the samples
(:func:`~aeroharvest.analysis.time.peaks.hermite_quadrature_points`). Over a whole period of a limit cycle
the mean power of the aerodynamic loads on the section, ``<F . q'>`` with ``F = (-L_h, M_alpha)``,
equals ``P_h + P_alpha + P_e`` plus the mean power of every nonlinear restoring term
(:func:`restoring_powers`), which is zero for the conservative springs and freeplay this package
has: the stored (kinetic, elastic, electric) energy returns to itself.
"""

from __future__ import annotations

import numpy as np

from aeroharvest.analysis.time.peaks import hermite_quadrature_points, interpolate_state
from aeroharvest.model import AeroelasticSystem, Case


def exact_window(
    case: Case,
    speed: float,
    t: np.ndarray,
    y: np.ndarray,
    dy: np.ndarray,
    start: float,
    stop: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The samples of ``[start, stop]`` with the end points interpolated exactly onto them.

    Means over whole cycles then start and end at the cycle's own times (peaks found to sub-step
    accuracy), not at the nearest samples.
    """
    field = AeroelasticSystem(case).driven_field(speed)  # with a forcing's phase states
    inside = (t > start) & (t < stop)
    ends = [interpolate_state(t, y, dy, when) for when in (start, stop)]
    ends_dy = [field(e) for e in ends]
    times = np.concatenate([[start], t[inside], [stop]])
    states = np.vstack([ends[0], y[inside], ends[1]])
    rates = np.vstack([ends_dy[0], dy[inside], ends_dy[1]])
    return times, states, rates


def mean_powers(case: Case, t: np.ndarray, y: np.ndarray, dy: np.ndarray) -> dict[str, float]:
    """Time means of ``P_h``, ``P_alpha`` (and ``P_e`` with a harvester) over ``[t[0], t[-1]]``."""
    return quadrature_powers(case, *hermite_quadrature_points(t, y, dy))


def quadrature_powers(case: Case, weights: np.ndarray, states: np.ndarray) -> dict[str, float]:
    """:func:`mean_powers` from the states at quadrature points with their weights."""
    system = AeroelasticSystem(case)
    span = weights.sum()
    structure = case.structure
    out = {
        "P_h": float(structure.zeta_h * weights @ states[:, system.index("h_dot")] ** 2 / span),
        "P_alpha": float(
            structure.zeta_alpha * weights @ states[:, system.index("alpha_dot")] ** 2 / span
        ),
    }
    if case.harvester is not None:
        out["P_e"] = float(weights @ states[:, system.index("v")] ** 2 / case.harvester.lam / span)
    return out


def aerodynamic_power(
    case: Case, speed: float, t: np.ndarray, y: np.ndarray, dy: np.ndarray
) -> tuple[float, float]:
    """Mean power of the aerodynamic loads on the section, and the mean of its magnitude.

    The magnitude (``<|F . q'|>``) is the scale against which an energy residual is judged: with no
    damping and no harvester the net aerodynamic power of a cycle is itself near zero.
    """
    system = AeroelasticSystem(case)
    weights, states = hermite_quadrature_points(t, y, dy)
    span = weights.sum()
    rates = system.vector_field(speed)(states)
    loads = case.aero.loads(speed)
    displacement = [system.index("h"), system.index("alpha")]
    velocity = [system.index("h_dot"), system.index("alpha_dot")]
    lag = [system.index(label) for label in case.aero.state_labels]
    q, q_dot, q_ddot = states[:, displacement], states[:, velocity], rates[:, velocity]
    force = (
        -q_ddot @ loads.mass.T
        - q_dot @ loads.damping.T
        - q @ loads.stiffness.T
        + states[:, lag] @ loads.output.T
    )
    power = np.sum(force * q_dot, axis=1)
    return float(weights @ power / span), float(weights @ np.abs(power) / span)


def restoring_powers(case: Case, t: np.ndarray, y: np.ndarray, dy: np.ndarray) -> dict[str, float]:
    """Mean power ``<c phi(x) x'>`` of each nonlinear restoring term (the power the structure
    spends against it), keyed ``"<state>:<kind>"``; zero over a closed cycle for a conservative
    term, so in the energy balance it is a check."""
    system = AeroelasticSystem(case)
    weights, states = hermite_quadrature_points(t, y, dy)
    span = weights.sum()
    out: dict[str, float] = {}
    for term in system.restoring_terms:
        position = states[:, system.index(term.state)]
        rate = states[:, system.index(f"{term.state}_dot")]
        force = term.coefficient * term.shape.value(position)
        key = f"{term.state}:{term.shape.kind}"
        out[key] = out.get(key, 0.0) + float(weights @ (force * rate) / span)
    return out


def forcing_power(case: Case, speed: float, weights: np.ndarray, states: np.ndarray) -> float:
    """Mean power ``<G . q'>`` of the case's forcing (:mod:`~aeroharvest.model.forcing`) on the
    section: ``G`` the generalised force of its columns, ``q'`` the rates of ``(h, alpha)``; from
    the states (with the forcing's phase) at quadrature points with their weights.

    Over whole periods of a settled response it balances ``P_h + P_alpha + P_e`` less the power of
    the aerodynamic loads of the section's own motion. 0 for a case without forcing.
    """
    system = AeroelasticSystem(case)
    if case.forcing is None:
        return 0.0
    span = weights.sum()
    force = system.mass_matrix() @ system.forcing_columns(speed)[2:4]  # (h, alpha) x (c, s)
    labels = system.driven_labels
    phase = states[:, [labels.index("forcing_cos"), labels.index("forcing_sin")]]
    rates = states[:, [labels.index("h_dot"), labels.index("alpha_dot")]]
    power = np.sum((phase @ force.T) * rates, axis=1)
    return float(weights @ power / span)
