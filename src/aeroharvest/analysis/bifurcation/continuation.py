"""Branches of limit cycles: pseudo-arclength continuation with stability and bifurcations.

A cycle is found by multiple shooting (:mod:`~aeroharvest.analysis.cycles.shooting`); the branch
adds the pseudo-arclength row ``tau . (X - X^ref) - ds = 0`` to its cycle and phase rows, for
``X = (x_0, .., x_{m-1}, T, p)`` (scaled), and steps along the tangent ``tau``.

Along the branch: the step size adapts to Newton's iterations; a **fold** of cycles (saddle-node)
is where the parameter's component of the tangent changes sign, a **period doubling** where a real
multiplier crosses -1, a **torus** (Neimark-Sacker) point where a complex pair crosses the unit
circle; each is located by the Illinois method on its test function between the two points that
bracket it, and so are the user's points (``at``, AUTO's user points). Each point carries the
period, the half peak-to-peak amplitudes and the Eq. (4) powers measured as ``lco`` measures them
(:func:`aeroharvest.analysis.cycles.measures.cycle_measures`).

The branch starts at a Hopf point (the predicted small cycle of :mod:`~aeroharvest.analysis.bifurcation.hopf`)
or from a cycle found by :func:`~aeroharvest.analysis.cycles.limit_cycle.limit_cycle`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from aeroharvest.analysis.bifurcation.branch import (
    BIFURCATIONS,
    Bifurcation,
    BranchPoint,
    ContinuationSettings,
    CycleBranch,
)
from aeroharvest.analysis.bifurcation.families import CaseFamily, ParameterAxis
from aeroharvest.analysis.bifurcation.hopf import hopf, hopf_of_flutter
from aeroharvest.analysis.cycles import shooting
from aeroharvest.analysis.cycles.limit_cycle import LimitCycle
from aeroharvest.analysis.cycles.shooting import (
    ShootingProblem,
    Solution,
    newton,
    split_multipliers,
)
from aeroharvest.integrators.driver import flow
from aeroharvest.model import Case
from aeroharvest.model.case import check_case
from aeroharvest.validation import ParameterError, check_choice, check_range


def _tangent(jac: np.ndarray, previous: np.ndarray | None) -> np.ndarray:
    """The unit null vector of the cycle and phase rows, oriented along ``previous``."""
    if previous is None:
        _, _, vt = np.linalg.svd(jac)
        tau = vt[-1]
    else:
        tau = shooting.solve_or_none(
            np.vstack([jac, previous[None, :]]), np.concatenate([np.zeros(len(jac)), [1.0]])
        )
        if tau is None:
            _, _, vt = np.linalg.svd(jac)
            tau = vt[-1]
    tau = tau / np.linalg.norm(tau)
    if previous is not None and tau @ previous < 0:
        tau = -tau
    return tau


@dataclass(frozen=True, eq=False)
class _Node:
    """A converged point of the march, with what the detectors need."""

    solution: Solution
    tangent: np.ndarray
    multipliers: np.ndarray  # trivial first
    value: float

    @property
    def others(self) -> np.ndarray:
        return self.multipliers[1:]


def _tests(node: _Node) -> dict[str, float]:
    """The test functions of the bifurcations at a node (each changes sign at one)."""
    others = node.others
    complex_pairs = others[np.abs(others.imag) > 1e-8 * np.maximum(np.abs(others), 1e-300)]
    torus = float(np.max(np.abs(complex_pairs)) - 1.0) if complex_pairs.size else -1.0
    return {
        "fold": float(node.tangent[-1]),
        "period-doubling": float(np.real(np.prod(others + 1.0))) if others.size else 1.0,
        "torus": torus,
    }


def continue_family(
    family,
    states: np.ndarray,
    period: float,
    value: float,
    *,
    stop: float,
    scale: np.ndarray | None = None,
    direction: float | None = None,
    at: Sequence[float] = (),
    max_points: int = 200,
    until: str | None = None,
    divergence: float | None = None,
    parameter: str = "p",
    settings: ContinuationSettings | None = None,
    progress: Callable[[BranchPoint], None] | None = None,
) -> tuple[list[BranchPoint], list[Bifurcation], str, str]:
    """The continuation itself, for any family (:class:`CaseFamily`, :class:`FieldFamily`):
    from a guess of the cycle at ``value`` (``states``, the ``(segments, n)`` starts of the
    segments, and ``period``), on towards ``stop``. ``direction`` (the sign of the first step in
    the parameter) defaults to towards ``stop``; ``scale`` (per state) to the guess's size.
    Returns the points, the bifurcations, the status and the message (see
    :func:`continue_cycles`)."""
    settings = settings or ContinuationSettings()
    stop = check_range("stop", stop)
    if isinstance(max_points, bool) or not isinstance(max_points, int) or max_points < 2:
        raise ParameterError(f"max_points = {max_points!r}: a whole number >= 2")
    targets = [check_range("at", v) for v in at]
    if until is not None:
        check_choice("until", until, BIFURCATIONS)
    states = np.asarray(states, dtype=float)
    if states.shape != (settings.segments, len(family.labels)):
        raise ParameterError(
            f"states has shape {states.shape}: ({settings.segments}, {len(family.labels)}) is needed"
        )
    if scale is None:
        size = np.max(np.abs(states), axis=0)
        scale = np.maximum(size / max(size[family.phase_index], 1e-300), 1e-9 * size.max())
    period0, value0 = float(period), float(value)
    direction_hint = direction
    problem = ShootingProblem(family, settings, scale, period0, value0)
    first = newton(problem, problem.pack(states, period0, value0), None, fixed_value=True)
    if first is None:
        raise ParameterError(
            "the first cycle did not converge: lower continuation.start_offset, or start from "
            "a cycle found by lco"
        )
    tau = _tangent(first.jacobian, None)
    if direction_hint is not None:
        if np.sign(tau[-1]) != direction_hint:
            tau = -tau
    elif np.sign(tau[-1]) != np.sign(stop - value0) and tau[-1] != 0:
        tau = -tau

    points: list[BranchPoint] = []
    bifurcations: list[Bifurcation] = []

    def node_of(solution: Solution, previous: np.ndarray | None) -> _Node:
        _, _, value = problem.unpack(solution.x)
        values = np.linalg.eigvals(shooting.monodromy(solution.runs))
        trivial, others = split_multipliers(values)
        return _Node(
            solution=solution,
            tangent=_tangent(solution.jacobian, previous),
            multipliers=np.concatenate([[trivial], others]),
            value=value,
        )

    def point_of(node: _Node, label: str = "") -> BranchPoint:
        states_, period, value = problem.unpack(node.solution.x)
        measures = problem.measure(node.solution.x)
        others = node.others
        largest = float(np.max(np.abs(others))) if others.size else 0.0
        point = BranchPoint(
            value=value,
            period=period,
            states=states_,
            multipliers=node.multipliers,
            stable=bool(largest < 1.0),
            max_multiplier=largest,
            amplitude=measures.amplitude,
            power=measures.power,
            energy_residual=measures.energy_residual,
            return_residual=measures.return_residual,
            label=label,
        )
        if progress is not None:
            progress(point)
        return point

    def correct(base: _Node, ds: float) -> Solution | None:
        guess = base.solution.x + ds * base.tangent
        return newton(
            problem, guess, base.solution.x, arclength=(base.solution.x, base.tangent, ds)
        )

    def at_value(base: _Node, end: _Node, target: float, left: _Node | None = None) -> _Node | None:
        """The cycle at parameter ``target`` between two points: Newton with the parameter held
        (its phase against ``base``, as ``end``'s), from the cubic Hermite interpolant in the
        parameter through the nearer of ``base`` and ``left`` (a point located between them
        before, with ``base``'s phase), ``end`` and their tangents (the parameter is monotone
        there: no fold between); the chord if a tangent is parallel to the parameter's axis."""
        if left is None or (left.value - base.value) * (target - left.value) < 0:
            left = base  # no point between base and target yet
        x0, x1 = left.solution.x, end.solution.x
        width = x1[-1] - x0[-1]
        t = (target / problem.value_scale - x0[-1]) / width
        guess = x0 + t * (x1 - x0)
        if abs(left.tangent[-1]) > 1e-12 and abs(end.tangent[-1]) > 1e-12:
            m0, m1 = left.tangent / left.tangent[-1], end.tangent / end.tangent[-1]
            if left is base:
                # base's tangent keeps the phase of base's own reference; the points between
                # keep base's: take out its shift along the flow at base
                direction = problem.phase_direction(x0).ravel()
                size = direction.size
                m0 = m0.copy()
                m0[:size] -= (direction @ m0[:size]) * direction
            guess = (
                (1 + 2 * t) * (1 - t) ** 2 * x0
                + t * (1 - t) ** 2 * width * m0
                + t * t * (3 - 2 * t) * x1
                - t * t * (1 - t) * width * m1
            )
        guess[-1] = target / problem.value_scale
        solution = newton(problem, guess, base.solution.x, fixed_value=True)
        if solution is None:
            return None
        return node_of(solution, base.tangent)

    def crossing_point(
        base: _Node, end: _Node, ds_end: float, target: float, left: _Node | None = None
    ) -> _Node | None:
        if not any(
            b.type == "fold"
            and min(base.value, end.value) <= b.point.value <= max(base.value, end.value)
            for b in bifurcations[-1:]
        ):
            found = at_value(base, end, target, left)
            if found is not None:
                return found
        return locate(
            base, ds_end, lambda x: x.value - target, base.value - target, end.value - target
        )

    def locate(base: _Node, ds_end: float, g: Callable[[_Node], float], g0: float, g1: float):
        """Illinois on ``s in (0, ds_end)`` for ``g(node(s)) = 0``."""
        lo, hi, f_lo, f_hi = 0.0, ds_end, g0, g1
        side = 0
        best = None
        for _ in range(60):
            if abs(hi - lo) <= settings.locate_tolerance * max(abs(ds_end), 1e-300):
                break
            s = (lo * f_hi - hi * f_lo) / (f_hi - f_lo) if f_hi != f_lo else 0.5 * (lo + hi)
            if not lo < s < hi:
                s = 0.5 * (lo + hi)
            solution = correct(base, s)
            if solution is None:
                s = 0.5 * (lo + hi)
                solution = correct(base, s)
                if solution is None:
                    break
            node = node_of(solution, base.tangent)
            value = g(node)
            best = node
            if value == 0.0:
                break
            if (value > 0) == (f_hi > 0):
                hi, f_hi = s, value
                if side == 1:
                    f_lo *= 0.5
                side = 1
            else:
                lo, f_lo = s, value
                if side == -1:
                    f_hi *= 0.5
                side = -1
        return best

    node = node_of(first, None)
    node = _Node(
        solution=node.solution, tangent=tau, multipliers=node.multipliers, value=node.value
    )
    points.append(point_of(node))
    ds = settings.step
    status, message = "max-points", f"the branch has max_points = {max_points} points"

    def size_of(node: _Node) -> float:
        states_, _, _ = problem.unpack(node.solution.x)
        return float(np.ptp(states_[:, family.phase_index]))

    first_size = size_of(node)
    while len(points) < max_points:
        solution = correct(node, ds)
        if solution is None:
            ds *= 0.5
            if ds < settings.min_step:
                status = "step-too-small"
                message = (
                    f"continuation could not converge below the arclength step "
                    f"{settings.min_step:g} at {parameter} = {node.value:.8g} (a branch point "
                    "or a sharp turn); lower continuation.min_step or tolerance"
                )
                break
            continue
        new = node_of(solution, node.tangent)
        if size_of(new) < 0.05 * first_size:
            # back onto the equilibrium (another Hopf point): the "cycle" there is no cycle
            status = "returned-to-equilibrium"
            message = (
                f"the cycles shrank onto the equilibrium near {parameter} = {new.value:.8g}: a "
                "Hopf point (continue from there with start='hopf' to see its other side) or, "
                "with freeplay, cycles shrinking into the gap (a grazing, not located here)"
            )
            break
        # bifurcations between node and new
        before, after = _tests(node), _tests(new)
        for kind in BIFURCATIONS:
            if before[kind] * after[kind] < 0:
                found = locate(
                    node, ds, lambda x, kind=kind: _tests(x)[kind], before[kind], after[kind]
                )
                if found is not None:
                    point = point_of(found, kind)
                    bifurcations.append(Bifurcation(type=kind, point=point))
                    points.append(point)
        if until is not None and any(b.type == until for b in bifurcations):
            status = "reached"
            message = f"the branch ended at its first {until}, {parameter} = {bifurcations[-1].point.value:.10g}"
            break
        # user points and the end value
        crossing = [v for v in targets if (node.value - v) * (new.value - v) < 0 or new.value == v]
        left = None  # the last point located between node and new, with node's phase
        for v in sorted(crossing, key=lambda v: abs(v - node.value)):
            found = crossing_point(node, new, ds, v, left)
            if found is not None:
                points.append(point_of(found, "user"))
                left = found
        if (node.value - stop) * (new.value - stop) <= 0 and new.value != node.value:
            found = crossing_point(node, new, ds, stop, left)
            if found is not None:
                points.append(point_of(found, "end"))
            status, message = "reached", f"the branch reached {parameter} = {stop:g}"
            break
        point = point_of(new)
        points.append(point)
        node = new
        bounded = [
            point.amplitude[label] <= bound
            for label, bound in zip(family.labels, family.bounds, strict=True)
        ]
        if not all(bounded):
            status, message = "unbounded", "the cycle grew past the displacement bound"
            break
        if divergence is not None and new.value > divergence:
            status = "diverged"
            message = f"the branch passed the static divergence speed {divergence:.8g}"
            break
        # step control on Newton's effort: a predictor good enough for 3 iterations or fewer
        if solution.iterations <= 3:
            ds = min(settings.max_step, 1.5 * ds)
        elif solution.iterations >= 6:
            ds *= 0.5
    return points, bifurcations, status, message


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
    n = len(case.state_labels)
    m = settings.segments
    hopf_point = None
    flutter_speed = None
    divergence = None
    if axis.is_speed:
        from aeroharvest.analysis.linear.dispatch import linear_flutter

        linear = linear_flutter(case)
        flutter_speed, divergence = linear.speed, linear.divergence_speed

    # --- the first cycle
    if isinstance(start, LimitCycle):
        if start.status != "limit-cycle":
            raise ParameterError(
                f"start: the limit cycle's status is {start.status!r}: a closed cycle is needed"
            )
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
        states = np.array(states)
        amplitude = np.array([max(start.amplitude[label], 0.0) for label in case.state_labels])
        scale = np.maximum(amplitude / max(start.amplitude["h"], 1e-300), 1e-9 * amplitude.max())
        direction_hint = None
    elif start == "hopf":
        if axis.is_speed and hopf_range is None:
            hopf_point = hopf_of_flutter(case, linear)  # the speed found above
        else:
            hopf_point = hopf(case, parameter, speed=speed, range=hopf_range)
        if hopf_point.status != "found":
            raise ParameterError(f"start = 'hopf': no Hopf point: {hopf_point.message}")
        if hopf_point.amplitude_coefficient is None:
            raise ParameterError(
                f"start = 'hopf': the Hopf point is {hopf_point.criticality} ("
                f"{hopf_point.message}); start from a cycle found by lco instead"
            )
        side = np.sign(hopf_point.amplitude_coefficient)
        value0 = hopf_point.value + side * settings.start_offset * max(abs(hopf_point.value), 1.0)
        amplitude_h = hopf_point.predicted_amplitude(value0)
        period0 = 2 * np.pi / hopf_point.frequency
        times = np.arange(m) * period0 / m
        q = hopf_point.q
        states = amplitude_h * np.real(
            q[None, :] * np.exp(1j * hopf_point.frequency * times)[:, None]
        )
        scale = np.maximum(np.abs(q), 1e-9 * np.abs(q).max())
        direction_hint = side
    else:
        raise ParameterError(f"start = {start!r}: 'hopf' or a LimitCycle")

    points, bifurcations, status, message = continue_family(
        CaseFamily(axis, settings.displacement_bound),
        states,
        period0,
        value0,
        stop=stop,
        scale=scale,
        direction=direction_hint,
        at=at,
        max_points=max_points,
        until=until,
        divergence=divergence,
        parameter=parameter,
        settings=settings,
        progress=progress,
    )
    return CycleBranch(
        case=case,
        parameter=axis.describe(),
        speed=speed,
        points=tuple(points),
        bifurcations=tuple(bifurcations),
        hopf=hopf_point,
        status=status,
        message=message,
        settings=settings,
        linear_flutter_speed=flutter_speed,
    )
