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
from aeroharvest.model.forcing import check_unforced
from aeroharvest.status import BranchStatus, CycleStatus, HopfStatus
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


def _magnitude(axis: ParameterAxis, value: float, hopf_range: tuple[float, float] | None) -> float:
    """The parameter's own magnitude near ``value``, the unit of the start offset: for the speed
    ``max(|U_H|, 1)``; for a case key ``|p_H|``, at least a thousandth of the range searched
    (``harvester.kappa`` about ``5e-6`` moves in steps of its own size, not of 1)."""
    if axis.is_speed:
        return max(abs(value), 1.0)
    width = 0.0 if hopf_range is None else abs(float(hopf_range[1]) - float(hopf_range[0]))
    magnitude = max(abs(value), 1e-3 * width)
    return magnitude if magnitude > 0 else 1.0


def _start_from_hopf(
    hopf_point: HopfPoint, settings: ContinuationSettings, magnitude: float
) -> _Start:
    """The small cycle the Hopf point predicts just beside it, on the side where cycles exist,
    at ``start_offset`` times the parameter's ``magnitude`` from it."""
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
    value0 = hopf_point.value + side * settings.start_offset * magnitude
    amplitude_h = hopf_point.predicted_amplitude(value0)
    period0 = 2 * np.pi / hopf_point.frequency
    times = np.arange(m) * period0 / m
    q = hopf_point.q
    states = amplitude_h * np.real(q[None, :] * np.exp(1j * hopf_point.frequency * times)[:, None])
    scale = np.maximum(np.abs(q), 1e-9 * np.abs(q).max())
    return _Start(states, period0, value0, scale, side, hopf_point)


def _target_status(
    first: _Start, stop: float, status: BranchStatus, message: str, parameter: str
) -> tuple[BranchStatus, str]:
    """The branch's status, ``"unreachable"`` where ``stop`` lies on the side of the Hopf point
    without cycles and the branch ended without turning back to it (a fold can bring it back:
    the branch is continued all the same); a branch that ended on its own accuracy check keeps
    that status (finer shooting may take it there)."""
    hopf_point = first.hopf
    if (
        first.direction is None
        or hopf_point is None
        or hopf_point.value is None
        or np.sign(stop - hopf_point.value) == first.direction
        or status
        in (BranchStatus.REACHED, BranchStatus.REACHED_BIFURCATION, BranchStatus.INACCURATE)
    ):
        return status, message
    where = "above" if stop > hopf_point.value else "below"
    other = "below" if where == "above" else "above"
    return BranchStatus.UNREACHABLE, (
        f"stop = {stop:g} lies {where} the Hopf point {parameter} = {hopf_point.value:.8g}, "
        f"where the {hopf_point.criticality} Hopf point has no cycles: the branch ran {other} "
        f"it and never turned back ({message}); give an end value {other} "
        f"{hopf_point.value:.8g}, or start from a cycle found by lco on the side of stop"
    )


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
    check_unforced(case, "a branch of limit cycles")
    settings = settings or ContinuationSettings()
    if isinstance(start, LimitCycle):
        if parameter != "speed" and speed is None:
            speed = start.speed
        case = start.case
    axis = ParameterAxis(case, parameter, speed, role="continuation")
    if axis.is_speed:
        check_range("stop", stop, above=0.0)
        for v in at:
            check_range("at", v, above=0.0)
    else:  # a value the key cannot take is no end and no user point
        for name, values in (("stop", [stop]), ("at", at)):
            for v in values:
                why = axis.admits(check_range(name, v))
                if why is not None:
                    raise ParameterError(f"{name} = {v!r}: {why}", field=name, value=v)
    if not case.aero.time_domain:
        raise ParameterError(
            f"aero.model = {case.aero.model_name!r} cannot march in time: continue cycles with "
            "'quasi-steady', 'unsteady' or 'peters'"
        )
    linear = linear_flutter(case) if axis.is_speed else None
    if isinstance(start, LimitCycle):
        first = _start_from_cycle(start, axis, settings)
        magnitude = 1.0 if axis.is_speed else axis.unit
    elif start == "hopf":
        if linear is not None and hopf_range is None:
            hopf_point = hopf_of_flutter(case, linear)  # the speed found above
        else:
            hopf_point = hopf(case, parameter, speed=speed, range=hopf_range)
        magnitude = 1.0
        if hopf_point.value is not None:
            magnitude = _magnitude(axis, hopf_point.value, hopf_range)
        first = _start_from_hopf(hopf_point, settings, magnitude)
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
        # the arclength's unit: the parameter's own size (1e-3 of it at least), not 1e-3
        parameter_scale=None if axis.is_speed else max(abs(first.value), 1e-3 * magnitude),
        settings=settings,
        progress=progress,
    )
    status, message = _target_status(first, stop, trace.status, trace.message, parameter)
    return _cycle_branch(
        case,
        trace,
        status,
        message,
        parameter=axis.describe(),
        speed=speed,
        hopf=first.hopf,
        settings=settings,
        linear_flutter_speed=None if linear is None else linear.speed,
        key=parameter,
    )


def _cycle_branch(case: Case, trace, status: BranchStatus, message: str, **fields) -> CycleBranch:
    """The branch of a continuation's ``trace``, warned where its pitch leaves the model's
    validity (``fields``: the rest of :class:`CycleBranch`'s)."""
    found = branch_warning(
        case, [p.value for p in trace.points], [p.amplitude["alpha"] for p in trace.points]
    )
    warnings = () if found is None else (found,)
    return CycleBranch(
        case=case,
        points=trace.points,
        bifurcations=trace.bifurcations,
        status=status,
        message=with_warnings(message, warnings),
        warnings=warnings,
        **fields,
    )


def switch_branch(
    branch: CycleBranch,
    label: str,
    *,
    stop: float,
    side: float = 1.0,
    at: Sequence[float] = (),
    max_points: int = 200,
    until: str | None = None,
    progress: Callable[[BranchPoint], None] | None = None,
) -> CycleBranch:
    """The branch of cycles that crosses ``branch`` at its branch point ``label``, up to ``stop``.

    Parameters
    ----------
    branch : CycleBranch
        A branch with a branch point (:func:`continue_cycles`).
    label : str
        The branch point's label (``"BP1"``).
    stop : float
        The new branch ends where its parameter reaches this (or as :func:`continue_cycles`'s).
    side : float, optional
        ``+1`` or ``-1``: which way from the branch point along the crossing branch (in a field
        with ``f(-y) = -f(y)`` the two mirror-image asymmetric cycles).
    at : sequence of float, optional
        Parameter values where points are located exactly.
    max_points : int, optional
        The most points on the new branch.
    until : str, optional
        End it at its first bifurcation of this type.
    progress : callable, optional
        Called with each new point.

    Returns
    -------
    CycleBranch
        The crossing branch (:mod:`~aeroharvest.analysis.bifurcation.switching`), its first point
        a step from the branch point; its settings and parameter ``branch``'s.

    Raises
    ------
    ParameterError
        For a label that is not a branch point of ``branch``, a side other than +1 or -1, or a
        point that is not a simple branch point.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> case = ah.with_overrides(ah.load_case("seed-quasi-steady"), ["structure.delta=-10"])
    >>> branch = ah.continue_cycles(case, stop=1.3, max_points=16)
    >>> other = ah.switch_branch(branch, "BP1", stop=1.7)
    >>> [b.label for b in other.bifurcations], other.points[1].stable
    (['PD1'], True)
    """
    from aeroharvest.analysis.bifurcation.continuation import Continuation, march_from
    from aeroharvest.analysis.bifurcation.switching import switch_start
    from aeroharvest.analysis.cycles.shooting import ShootingProblem

    found = [b for b in branch.bifurcations if b.label == label]
    if not found or found[0].type != "branch-point":
        labels = [b.label for b in branch.bifurcations if b.type == "branch-point"]
        raise ParameterError(
            f"label = {label!r} is not a branch point of this branch; its branch points are "
            f"{', '.join(labels) or 'none'}",
            field="label",
            value=label,
        )
    if side not in (1, -1):
        raise ParameterError(f"side = {side!r}: +1 or -1", field="side", value=side)
    point = found[0].point
    k = next(i for i, p in enumerate(branch.points) if p is point)
    if not 0 < k < len(branch.points) - 1:
        raise ParameterError(f"{label} is an end of the branch: it needs a point on each side")
    settings = branch.settings
    axis = ParameterAxis(branch.case, branch.key, branch.speed, role="continuation")
    family = CaseFamily(axis, settings.displacement_bound)
    size = np.max(np.abs(point.states), axis=0)
    scale = np.maximum(size / max(size[family.phase_index], 1e-300), 1e-9 * size.max())
    unit = None if axis.is_speed else max(abs(point.value), 1e-3)
    problem = ShootingProblem(family, settings, scale, point.period, point.value, unit)
    before, after = branch.points[k - 1], branch.points[k + 1]
    first, tangent = switch_start(problem, point, before, after, ds=settings.step, side=side)
    march = Continuation(
        problem,
        family,
        settings,
        stop=check_range("stop", stop),
        targets=list(dict.fromkeys(check_range("at", v) for v in at)),
        max_points=max_points,
        until=until,
        divergence=None,
        parameter=branch.key,
        progress=progress,
    )
    trace = march_from(march, first, tangent)
    return _cycle_branch(
        branch.case,
        trace,
        trace.status,
        f"from {label} at {point.value:.10g}: {trace.message}",
        parameter=branch.parameter,
        speed=branch.speed,
        hopf=None,
        settings=settings,
        linear_flutter_speed=branch.linear_flutter_speed,
        key=branch.key,
    )
