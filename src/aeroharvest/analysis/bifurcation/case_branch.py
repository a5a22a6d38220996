"""The branch of cycles of a case (:func:`continue_cycles`): where it starts, at a Hopf point (the
small cycle its first Lyapunov coefficient predicts) or on a cycle found by ``lco``, and its
continuation (:mod:`~aeroharvest.analysis.bifurcation.continuation`) in the speed or a case key.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from aeroharvest.analysis.bifurcation.branch import BranchPoint, ContinuationSettings, CycleBranch
from aeroharvest.analysis.bifurcation.continuation import continue_family
from aeroharvest.analysis.bifurcation.families import CaseFamily, ParameterAxis
from aeroharvest.analysis.bifurcation.hopf import HopfPoint, hopf, hopf_of_flutter
from aeroharvest.analysis.cycles.common import LimitCycle
from aeroharvest.analysis.linear.dispatch import linear_flutter
from aeroharvest.analysis.validity import branch_warning, with_warnings
from aeroharvest.integrators.driver import flow
from aeroharvest.model import Case
from aeroharvest.model.case import check_case
from aeroharvest.status import CycleStatus, HopfStatus
from aeroharvest.validation import ParameterError, check_range


@dataclass(frozen=True, eq=False)
class _Start:
    """The first cycle's guess: the shooting states, period, value, scale and direction."""

    states: np.ndarray
    period: float
    value: float
    scale: np.ndarray
    direction: float | None
    hopf: HopfPoint | None = None


def _start_from_cycle(
    start: LimitCycle, axis: ParameterAxis, settings: ContinuationSettings
) -> _Start:
    """The shooting states along a cycle found by ``lco``."""
    if start.status != CycleStatus.LIMIT_CYCLE:
        raise ParameterError(
            f"start: the limit cycle's status is {start.status!r}: a closed cycle is needed"
        )
    # a closed cycle has its period and its states over that period
    assert start.period is not None and start.cycle_y is not None
    case = axis.case
    n, m = len(case.state_labels), settings.segments
    value0 = start.speed if axis.is_speed else axis.value
    period0 = float(start.period)
    field0 = axis.field(value0)
    y = start.cycle_y[0]
    states = [y]
    for _ in range(m - 1):
        y = flow(
            field0,
            y,
            duration=period0 / m,
            n_steps=settings.steps_per_segment,
            tangent=np.zeros((n, 0)),
            tableau=settings.tableau,
        ).y
        states.append(y)
    amplitude = np.array([max(start.amplitude[label], 0.0) for label in case.state_labels])
    scale = np.maximum(amplitude / max(start.amplitude["h"], 1e-300), 1e-9 * amplitude.max())
    return _Start(np.array(states), period0, value0, scale, None)


def _start_from_hopf(hopf_point: HopfPoint, settings: ContinuationSettings) -> _Start:
    """The small cycle the Hopf point predicts just beside it, on the side where cycles exist."""
    if hopf_point.status != HopfStatus.FOUND:
        raise ParameterError(f"start = 'hopf': no Hopf point: {hopf_point.message}")
    if hopf_point.amplitude_coefficient is None:
        raise ParameterError(
            f"start = 'hopf': the Hopf point is {hopf_point.criticality} ("
            f"{hopf_point.message}); start from a cycle found by lco instead"
        )
    # a point found has its value, its frequency and its critical eigenvector
    assert hopf_point.value is not None and hopf_point.frequency is not None
    assert hopf_point.q is not None
    m = settings.segments
    side = np.sign(hopf_point.amplitude_coefficient)
    value0 = hopf_point.value + side * settings.start_offset * max(abs(hopf_point.value), 1.0)
    amplitude_h = hopf_point.predicted_amplitude(value0)
    period0 = 2 * np.pi / hopf_point.frequency
    times = np.arange(m) * period0 / m
    q = hopf_point.q
    states = amplitude_h * np.real(q[None, :] * np.exp(1j * hopf_point.frequency * times)[:, None])
    scale = np.maximum(np.abs(q), 1e-9 * np.abs(q).max())
    return _Start(states, period0, value0, scale, side, hopf_point)


def continue_cycles(
    case: Case,
    start: str | LimitCycle = "hopf",
    parameter: str = "speed",
    *,
    stop: float,
    speed: float | None = None,
    at: Sequence[float] = (),
    max_points: int = 200,
    hopf_range: tuple[float, float] | None = None,
    until: str | None = None,
    settings: ContinuationSettings | None = None,
    progress: Callable[[BranchPoint], None] | None = None,
) -> CycleBranch:
    """Continue a branch of limit cycles of ``case`` in ``parameter`` up to ``stop``.

    Parameters
    ----------
    case : Case or str
        A :class:`Case`, a case file or a preset name.
    start : str or LimitCycle, optional
        ``"hopf"`` (the predicted small cycle at the first Hopf point) or a
        :class:`~aeroharvest.analysis.cycles.limit_cycle.LimitCycle` found by ``limit_cycle`` (its speed
        and the case's value of ``parameter`` are where the branch starts).
    parameter : str, optional
        ``"speed"`` or a numeric case key at a fixed ``speed``.
    stop : float
        The branch ends when the parameter reaches this value (after any folds on the way), or
        at ``max_points``, at static divergence, when the cycle grows past the displacement bound
        or shrinks back onto the equilibrium, or when the step falls below its minimum.
    speed : float, optional
        The fixed speed ``U/(omega_h b)``, when ``parameter`` is a case key.
    at : sequence of float, optional
        Parameter values where points are located exactly, every time the branch passes them.
    max_points : int, optional
        The most points on the branch (at least 2).
    hopf_range : tuple of float, optional
        For a case key, the range searched for the Hopf point.
    until : str, optional
        End the branch at its first bifurcation of this type (``"fold"``, ...), if it comes
        before ``stop``.
    settings : ContinuationSettings, optional
        Shooting, steps, tolerances (:class:`ContinuationSettings`).
    progress : callable, optional
        Called with each new point.

    Returns
    -------
    CycleBranch
        The points (period, amplitudes, Eq. (4) powers, Floquet multipliers, stability), the
        bifurcations located on the way, and the status.

    Raises
    ------
    ParameterError
        If the start, the parameter or a setting is not valid, or there is no Hopf point to start from.

    See Also
    --------
    hopf : The Hopf point a branch starts from.
    limit_cycle : One cycle at one speed.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> branch = ah.continue_cycles("seed-quasi-steady", stop=2.1, at=[2.05])
    >>> branch.status, [b.type for b in branch.bifurcations]
    ('reached', [])
    """
    case = check_case(case)
    settings = settings or ContinuationSettings()
    if isinstance(start, LimitCycle):
        if parameter != "speed" and speed is None:
            speed = start.speed
        case = start.case
    axis = ParameterAxis(case, parameter, speed)
    if axis.is_speed:
        check_range("stop", stop, above=0.0)
        for v in at:
            check_range("at", v, above=0.0)
    if not case.aero.time_domain:
        raise ParameterError(
            f"aero.model = {case.aero.model_name!r} cannot march in time: continue cycles with "
            "'quasi-steady', 'unsteady' or 'peters'"
        )
    linear = linear_flutter(case) if axis.is_speed else None
    if isinstance(start, LimitCycle):
        first = _start_from_cycle(start, axis, settings)
    elif start == "hopf":
        if linear is not None and hopf_range is None:
            hopf_point = hopf_of_flutter(case, linear)  # the speed found above
        else:
            hopf_point = hopf(case, parameter, speed=speed, range=hopf_range)
        first = _start_from_hopf(hopf_point, settings)
    else:
        raise ParameterError(f"start = {start!r}: 'hopf' or a LimitCycle")
    trace = continue_family(
        CaseFamily(axis, settings.displacement_bound),
        first.states,
        first.period,
        first.value,
        stop=stop,
        scale=first.scale,
        direction=first.direction,
        at=at,
        max_points=max_points,
        until=until,
        divergence=None if linear is None else linear.divergence_speed,
        parameter=parameter,
        settings=settings,
        progress=progress,
    )
    found = branch_warning(
        case, [p.value for p in trace.points], [p.amplitude["alpha"] for p in trace.points]
    )
    warnings = () if found is None else (found,)
    return CycleBranch(
        case=case,
        parameter=axis.describe(),
        speed=speed,
        points=trace.points,
        bifurcations=trace.bifurcations,
        hopf=first.hopf,
        status=trace.status,
        message=with_warnings(trace.message, warnings),
        settings=settings,
        linear_flutter_speed=None if linear is None else linear.speed,
        warnings=warnings,
    )
