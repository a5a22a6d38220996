"""Branches of limit cycles: pseudo-arclength continuation with stability and bifurcations.

A cycle is found by multiple shooting (:mod:`~aeroharvest.analysis.cycles.shooting`); the branch
adds the pseudo-arclength row ``tau . (X - X^ref) - ds = 0`` to its cycle and phase rows, for
``X = (x_0, .., x_{m-1}, T, p)`` (scaled), and steps along the tangent ``tau``.

Along the branch (:class:`Continuation`, a state and its named steps): the predictor steps along
the tangent, Newton corrects, the step size adapts to Newton's iterations; the bifurcations
(:mod:`~aeroharvest.analysis.bifurcation.events`: folds, branch points, period doublings, tori,
each labelled as AUTO labels it) are detected by
the sign of their test functions between two points and located by the Illinois method, and so are
the user's points (``at``, AUTO's user points). Each point carries the
period, the half peak-to-peak amplitudes and the Eq. (4) powers measured as ``lco`` measures them
(:func:`aeroharvest.analysis.cycles.measures.cycle_measures`).

The branch starts at a Hopf point (the predicted small cycle of :mod:`~aeroharvest.analysis.bifurcation.hopf`)
or from a cycle found by :func:`~aeroharvest.analysis.cycles.limit_cycle.limit_cycle`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from aeroharvest.analysis.bifurcation import events
from aeroharvest.analysis.bifurcation.branch import Bifurcation, BranchPoint, ContinuationSettings
from aeroharvest.analysis.cycles import shooting
from aeroharvest.analysis.cycles.shooting import (
    ShootingProblem,
    Solution,
    newton,
)
from aeroharvest.processes import stop_at_safe_points
from aeroharvest.status import BranchStatus
from aeroharvest.validation import ParameterError, check_choice, check_range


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


@dataclass(frozen=True, eq=False)
class BranchTrace:
    """What a continuation of any family found: the points in arclength order, the bifurcations
    located on the way, and why it ended (``status`` and ``message``)."""

    points: tuple[BranchPoint, ...]
    bifurcations: tuple[Bifurcation, ...]
    status: BranchStatus
    message: str


class Continuation:
    """One branch being continued: the state of the march and its named steps.

    The state is the last accepted point (``node``), the arclength step ``ds``, the points and
    bifurcations found so far, and the status. Each step is a method of its own: :meth:`predict`
    (along the tangent), :meth:`correct` (Newton on the cycle, phase and arclength rows),
    :meth:`adapt` (the step size from Newton's effort), :meth:`detect` (the bifurcations between
    two points, each then located by :meth:`locate`) and :meth:`locate` (Illinois on a test
    function in the arclength); :meth:`step` makes one step of the march and :meth:`run` marches
    to the end.
    """

    def __init__(
        self,
        problem: ShootingProblem,
        family,
        settings: ContinuationSettings,
        *,
        stop: float,
        targets: Sequence[float],
        max_points: int,
        until: str | None,
        divergence: float | None,
        parameter: str,
        progress: Callable[[BranchPoint], None] | None,
    ):
        self.problem = problem
        self.family = family
        self.settings = settings
        self.stop = stop
        self.targets = list(targets)
        self.max_points = max_points
        self.until = until
        self.divergence = divergence
        self.parameter = parameter
        self.progress = progress
        self.points: list[BranchPoint] = []
        self.bifurcations: list[Bifurcation] = []
        self.status = BranchStatus.MAX_POINTS
        self.message = f"the branch has max_points = {max_points} points"
        self.ds = settings.step
        self.node: _Node | None = None
        self.first_size = 0.0
        self.edge: str | None = None  # why the parameter can go no further, once it cannot
        self.on_stop = False  # the last step ended exactly on stop (at the range's edge)
        self.passed: set[float] = set()  # the user's values the branch passed
        self.located: set[float] = set()  # and those where it found the cycle
        self.along: dict[int, float] = {}  # the arclength of the points found in this step

    # --- points --------------------------------------------------------------------------------

    def node_of(self, solution: Solution, previous: np.ndarray | None) -> _Node:
        """A converged solution as a point of the march: its tangent and its multipliers."""
        _, _, value = self.problem.unpack(solution.x)
        return _Node(
            solution=solution,
            tangent=shooting.tangent(solution.jacobian, previous),
            multipliers=shooting.floquet_multipliers(self.problem, solution),
            value=value,
        )

    def point_of(self, node: _Node, label: str = "") -> BranchPoint:
        """The branch's record of a point, with what ``lco`` measures on a cycle."""
        states, period, value = self.problem.unpack(node.solution.x)
        measures = self.problem.measure(node.solution.x)
        others = node.others
        largest = float(np.max(np.abs(others))) if others.size else 0.0
        point = BranchPoint(
            value=value,
            period=period,
            states=states,
            multipliers=node.multipliers,
            stable=bool(largest < 1.0),
            max_multiplier=largest,
            amplitude=measures.amplitude,
            power=measures.power,
            energy_residual=measures.energy_residual,
            return_residual=measures.return_residual,
            label=label,
            extrema=measures.extrema,
        )
        if self.progress is not None:
            self.progress(point)
        return point

    def size_of(self, node: _Node) -> float:
        """The peak-to-peak of the phase state over the shooting points (shrinks to 0 at a Hopf
        point)."""
        states, _, _ = self.problem.unpack(node.solution.x)
        return float(np.ptp(states[:, self.family.phase_index]))

    def start(self, first: Solution, tangent: np.ndarray) -> None:
        """The first point, converged with the parameter held, and the tangent to leave it by."""
        _, _, value = self.problem.unpack(first.x)
        multipliers = shooting.floquet_multipliers(self.problem, first)
        self.node = _Node(solution=first, tangent=tangent, multipliers=multipliers, value=value)
        self.points.append(self.point_of(self.node))
        self.first_size = self.size_of(self.node)

    # --- the named steps -----------------------------------------------------------------------

    def predict(self, base: _Node, ds: float) -> np.ndarray:
        """The predictor: ``ds`` along ``base``'s tangent."""
        return base.solution.x + ds * base.tangent

    def correct(self, base: _Node, ds: float) -> Solution | None:
        """Newton from the predictor, on the cycle and phase rows and the arclength row at ``ds``
        from ``base``; None where it does not converge."""
        x = base.solution.x
        return newton(self.problem, self.predict(base, ds), x, arclength=(x, base.tangent, ds))

    def adapt(self, solution: Solution) -> None:
        """The next step from Newton's effort: a predictor good enough for 3 iterations or fewer
        lengthens it, 6 or more shorten it."""
        if solution.iterations <= 3:
            self.ds = min(self.settings.max_step, 1.5 * self.ds)
        elif solution.iterations >= 6:
            self.ds *= 0.5

    def locate(
        self, base: _Node, ds_end: float, test: Callable[[_Node], float], g0: float, g1: float
    ) -> tuple[_Node | None, bool]:
        """The point between ``base`` and the arclength ``ds_end`` where ``test`` vanishes, and
        whether it was located to the tolerance."""

        def point_at(s: float) -> _Node | None:
            solution = self.correct(base, s)
            return None if solution is None else self.node_of(solution, base.tangent)

        return events.illinois(point_at, test, ds_end, g0, g1, self.settings.locate_tolerance)

    def detect(self, base: _Node, new: _Node, ds: float) -> None:
        """Every bifurcation whose test function changes sign between two points
        (:func:`~aeroharvest.analysis.bifurcation.events.crossed`), located, labelled and added."""
        before, after = events.indicators(base), events.indicators(new)
        for kind in events.crossed(before, after):

            def test(node: _Node, kind: str = kind) -> float:
                return events.indicators(node)[kind]

            found, located = self.locate(base, ds, test, before[kind], after[kind])
            if found is None or events.inaccurate(found.multipliers, 0.0, self.settings, ""):
                found, located = new, False  # not located: the step's end, said to be a guess
            point = self.record(base, found, kind)
            label = f"{events.LABELS[kind]}{1 + sum(b.type == kind for b in self.bifurcations)}"
            self.bifurcations.append(
                Bifurcation(type=kind, point=point, label=label, located=located)
            )

    def record(self, base: _Node, found: _Node, label: str) -> BranchPoint:
        """A point found between ``base`` and the next node, kept with its place along the
        tangent: the points of one step are put in arclength order (:meth:`user_points`)."""
        point = self.point_of(found, label)
        self.along[id(point)] = float(base.tangent @ (found.solution.x - base.solution.x))
        self.points.append(point)
        return point

    # --- points at given values ------------------------------------------------------------------

    def at_value(
        self, base: _Node, end: _Node, target: float, left: _Node | None = None
    ) -> _Node | None:
        """The cycle at parameter ``target`` between two points: Newton with the parameter held
        (its phase against ``base``, as ``end``'s), from the cubic Hermite interpolant in the
        parameter through the nearer of ``base`` and ``left`` (a point located between them
        before, with ``base``'s phase), ``end`` and their tangents (the parameter is monotone
        there: no fold between); the chord if a tangent is parallel to the parameter's axis."""
        problem = self.problem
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
        return self.node_of(solution, base.tangent)

    def crossing_point(
        self, base: _Node, end: _Node, ds_end: float, target: float, left: _Node | None = None
    ) -> _Node | None:
        """The cycle at ``target`` between ``base`` and ``end``: with the parameter held where no
        fold lies between them, else (or where that fails) located in the arclength."""
        if not any(
            b.type == "fold"
            and min(base.value, end.value) <= b.point.value <= max(base.value, end.value)
            for b in self.bifurcations[-1:]
        ):
            found = self.at_value(base, end, target, left)
            if found is not None:
                return found
        return self.locate(
            base, ds_end, lambda x: x.value - target, base.value - target, end.value - target
        )[0]

    def user_points(self, base: _Node, new: _Node, ds: float) -> _Node | None:
        """The points at the values ``at`` passed between two points, then this step's points in
        arclength order; the last located (with ``base``'s phase), or None."""
        crossing = [
            v for v in self.targets if (base.value - v) * (new.value - v) < 0 or new.value == v
        ]
        left, start = None, len(self.points) - len(self.along)
        for v in sorted(crossing, key=lambda v: abs(v - base.value)):
            self.passed.add(v)
            found = self.crossing_point(base, new, ds, v, left)
            if found is not None:
                self.located.add(v)
                self.record(base, found, "user")
                left = found
        self.points[start:] = sorted(self.points[start:], key=lambda p: self.along.pop(id(p)))
        return left

    def missing_targets(self) -> str:
        """The user's values without a point, in words ("" where every one has its points)."""
        values = [p.value for p in self.points]
        return events.missing_targets(
            self.targets, self.passed, self.located, values, self.parameter
        )

    # --- the march -----------------------------------------------------------------------------

    def end(self, status: BranchStatus, message: str) -> bool:
        """End the branch with ``status``; False, for :meth:`step` to return."""
        self.status, self.message = status, message
        return False

    def outside(self, x: np.ndarray) -> str | None:
        """Why the parameter cannot take the value of the unknowns ``x`` (None: it can)."""
        admits = getattr(self.family, "admits", None)
        return None if admits is None else admits(self.problem.unpack(x)[2])

    def to_edge(self, base: _Node, why: str) -> Solution | None:
        """The step from ``base`` to (just inside) the edge of the parameter's valid range, which
        the predictor at ``ds`` passes: the longest step whose predictor stays inside (by
        bisection), corrected; None, and the branch ended at ``base``, where it cannot be. An end
        value between ``base`` and the edge (or on it: ``harvester.kappa = 0``) is reached
        instead, the cycle there found with the parameter held."""
        at_stop = self.towards_stop(base, self.predict(base, self.ds))
        if at_stop is not None:
            return at_stop
        inside, outside = 0.0, self.ds
        while outside - inside > 1e-9 * outside:
            middle = 0.5 * (inside + outside)
            if self.outside(self.predict(base, middle)) is None:
                inside = middle
            else:
                outside = middle
        if inside >= self.settings.min_step:
            # the parameter held on the edge (Newton's iterates cannot stray outside), else the
            # arclength half-way there
            solution = self.held_at(
                base, inside, self.problem.unpack(self.predict(base, inside))[2]
            )
            if solution is None:
                solution = self.correct(base, 0.5 * inside)
                if solution is not None:
                    self.ds = 0.5 * inside
            if solution is not None:
                self.edge = why
                return solution
        self.end_at_edge(base.value, why)
        return None

    def towards_stop(self, base: _Node, predicted: np.ndarray) -> Solution | None:
        """The cycle at ``stop``, where ``stop`` lies between ``base`` and the ``predicted``
        unknowns (Newton with the parameter held, from the predictor there); None otherwise."""
        problem = self.problem
        value = problem.unpack(predicted)[2]
        slope = base.tangent[-1]
        if (base.value - self.stop) * (value - self.stop) >= 0 or slope == 0:
            return None
        s = (self.stop / problem.value_scale - base.solution.x[-1]) / slope
        solution = self.held_at(base, s, self.stop)
        if solution is not None:
            self.on_stop = True
        return solution

    def held_at(self, base: _Node, s: float, value: float) -> Solution | None:
        """The cycle at parameter ``value`` from the predictor ``s`` along ``base``'s tangent
        (Newton with the parameter held); ``ds`` set to ``s``, the arclength to it."""
        guess = self.predict(base, s)
        guess[-1] = value / self.problem.value_scale
        solution = newton(self.problem, guess, base.solution.x, fixed_value=True)
        if solution is not None:
            self.ds = s  # the arclength to it, for the detectors
        return solution

    def end_at_edge(self, value: float, why: str) -> bool:
        """End the branch at the edge of the parameter's valid range."""
        return self.end(
            BranchStatus.EDGE_OF_RANGE,
            f"the branch reached the edge of the valid range of {self.parameter} at "
            f"{self.parameter} = {value:.8g} and can go no further ({why})",
        )

    def advance(self, base: _Node) -> Solution | None:
        """The corrected next point, the step halved until Newton converges, or shortened to end
        at the edge of the parameter's valid range; None (and the branch ended) once it falls
        below its minimum or the parameter can go no further."""
        while True:
            why = self.outside(self.predict(base, self.ds))
            if why is not None:
                return self.to_edge(base, why)
            solution = self.correct(base, self.ds)
            if solution is not None:
                return solution
            self.ds *= 0.5
            if self.ds < self.settings.min_step:
                self.end(
                    BranchStatus.STEP_TOO_SMALL,
                    f"continuation could not converge below the arclength step "
                    f"{self.settings.min_step:g} at {self.parameter} = {base.value:.8g} (a branch "
                    "point or a sharp turn); lower continuation.min_step or continuation.tolerance",
                )
                return None

    def step(self) -> bool:
        """One step of the march; False once the branch has ended (its status says why)."""
        node = self.node
        assert node is not None, "start the continuation first"
        if len(self.points) >= self.max_points:
            return False
        solution = self.advance(node)
        if solution is None:
            return False
        ds = self.ds
        new = self.node_of(solution, node.tangent)
        if self.size_of(new) < 0.05 * self.first_size:
            # back onto the equilibrium (another Hopf point): the "cycle" there is no cycle
            return self.end(
                BranchStatus.RETURNED_TO_EQUILIBRIUM,
                f"the cycles shrank onto the equilibrium near {self.parameter} = "
                f"{new.value:.8g}: a Hopf point (continue from there with start='hopf' to see "
                "its other side) or, with freeplay, cycles shrinking into the gap (a grazing, "
                "not located here)",
            )
        why = events.inaccurate(new.multipliers, new.value, self.settings, self.parameter)
        if why:  # checked before anything between the two points is kept
            return self.end(BranchStatus.INACCURATE, why)
        self.detect(node, new, ds)
        if self.until is not None and any(b.type == self.until for b in self.bifurcations):
            return self.end(
                BranchStatus.REACHED_BIFURCATION,
                f"the branch ended at its first {self.until}, {self.parameter} = "
                f"{self.bifurcations[-1].point.value:.10g}",
            )
        left = self.user_points(node, new, ds)
        if self.on_stop or (
            (node.value - self.stop) * (new.value - self.stop) <= 0 and new.value != node.value
        ):
            found = new if self.on_stop else self.crossing_point(node, new, ds, self.stop, left)
            if found is not None:
                self.points.append(self.point_of(found, "end"))
            return self.end(
                BranchStatus.REACHED, f"the branch reached {self.parameter} = {self.stop:g}"
            )
        return self.accept(new, solution)

    def accept(self, new: _Node, solution: Solution) -> bool:
        """``new`` as the next point of the branch; False if it ends the branch (past the
        displacement bound, past static divergence)."""
        point = self.point_of(new)
        self.points.append(point)
        self.node = new
        bounded = [
            point.amplitude[label] <= bound
            for label, bound in zip(self.family.labels, self.family.bounds, strict=True)
        ]
        if not all(bounded):
            return self.end(BranchStatus.UNBOUNDED, "the cycle grew past the displacement bound")
        if self.divergence is not None and new.value > self.divergence:
            return self.end(
                BranchStatus.DIVERGED,
                f"the branch passed the static divergence speed {self.divergence:.8g}",
            )
        if self.edge is not None:
            return self.end_at_edge(new.value, self.edge)
        self.adapt(solution)
        return True

    def run(self) -> BranchTrace:
        """March until the branch ends, or until a signal (Ctrl-C) stops it between two steps
        (:func:`~aeroharvest.processes.stop_at_safe_points`): then its status is
        ``"interrupted"`` and it holds the points found until then.

        Returns
        -------
        BranchTrace
            The points, the bifurcations, the status and the message.
        """
        with stop_at_safe_points() as stop:
            stop.keeping()  # the first point is found
            going = True
            while going and not stop.requested:
                going = self.step()
        if going and self.node is not None:  # a signal stopped it before its end
            status, at = BranchStatus.INTERRUPTED, f"{self.parameter} = {self.node.value:.8g}"
            self.end(status, f"interrupted by {stop.signal_name} after {len(self.points)} points"
                     f", at {at}: the branch found until then; {status.hint}")  # fmt: skip
        trace = (tuple(self.points), tuple(self.bifurcations), self.status, self.message)
        return BranchTrace(*trace)


def _checked_start(family, settings: ContinuationSettings, states, max_points, at, until):
    """The start's shape, ``max_points``, the values ``at`` and ``until``, checked."""
    if isinstance(max_points, bool) or not isinstance(max_points, int) or max_points < 2:
        raise ParameterError(f"max_points = {max_points!r}: a whole number >= 2")
    # one point per value: repeated values merged
    targets = list(dict.fromkeys(check_range("at", v) for v in at))
    if until is not None:
        check_choice("until", until, events.BIFURCATIONS)
    states = np.asarray(states, dtype=float)
    if states.shape != (settings.segments, len(family.labels)):
        raise ParameterError(
            f"states has shape {states.shape}: ({settings.segments}, {len(family.labels)}) is needed"
        )
    return states, targets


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
    parameter_scale: float | None = None,
    settings: ContinuationSettings | None = None,
    progress: Callable[[BranchPoint], None] | None = None,
) -> BranchTrace:
    """The continuation itself, for any family (:class:`CaseFamily`, :class:`FieldFamily`):
    from a guess of the cycle at ``value`` (``states``, the ``(segments, n)`` starts of the
    segments, and ``period``), on towards ``stop``. ``direction`` (the sign of the first step in
    the parameter) defaults to towards ``stop``; ``scale`` (per state) to the guess's size;
    ``parameter_scale`` (the parameter's unit in the arclength, where the settings give none)
    to ``max(|value|, 1e-3)``. The family's ``admits(value)`` (None, or why not), where it has
    one, keeps the branch inside the parameter's valid range.
    Returns the points, the bifurcations, the status and the message (see
    :func:`continue_cycles`); a first cycle that does not converge is the status
    ``"not-converged"``, with no points."""
    settings = settings or ContinuationSettings()
    stop = check_range("stop", stop)
    states, targets = _checked_start(family, settings, states, max_points, at, until)
    targets = [v for v in targets if v != stop]  # the branch's end point is the point there
    if scale is None:
        size = np.max(np.abs(states), axis=0)
        scale = np.maximum(size / max(size[family.phase_index], 1e-300), 1e-9 * size.max())
    period0, value0 = float(period), float(value)
    problem = ShootingProblem(family, settings, scale, period0, value0, parameter_scale)
    first = newton(problem, problem.pack(states, period0, value0), None, fixed_value=True)
    if first is None:
        status = BranchStatus.NOT_CONVERGED
        return BranchTrace(
            points=(),
            bifurcations=(),
            status=status,
            message=f"the first cycle did not converge at {parameter} = {value0:.8g}: {status.hint}",
        )
    tau = shooting.tangent(first.jacobian, None)
    if direction is not None:
        if np.sign(tau[-1]) != direction:
            tau = -tau
    elif np.sign(tau[-1]) != np.sign(stop - value0) and tau[-1] != 0:
        tau = -tau
    march = Continuation(
        problem,
        family,
        settings,
        stop=stop,
        targets=targets,
        max_points=max_points,
        until=until,
        divergence=divergence,
        parameter=parameter,
        progress=progress,
    )
    return march_from(march, first, tau)


def march_from(march: Continuation, first: Solution, tangent: np.ndarray) -> BranchTrace:
    """Run ``march`` from the converged cycle ``first`` along ``tangent`` to its end, the user's
    values it missed said in its message (:func:`continue_family`, and a switch of branches)."""
    march.start(first, tangent)
    trace = march.run()
    missing = march.missing_targets()
    if missing:
        trace = dataclasses.replace(trace, message=f"{trace.message}; {missing}")
    return trace
