"""The paper's nonlinear flutter speed: a sequential search on the peaks (Sec. 3, Eq. (5)).

From the case's initial conditions, simulate to ``t_end`` at increasing speeds until the last two
peaks ``p_{n-1}, p_n`` of the signal are equal, ``f = |D| - E <= 0`` with ``D = p_n - p_{n-1}``,
then bisect the bracket. ``E`` is absolute or relative to the last peak.

What it finds. ``delta h^3`` leaves the linearisation, and so the Hopf (linear flutter) point, where
it is. The criterion fires where, after a finite time and from a finite amplitude, the peaks have
stopped changing by more than ``E``: it depends on ``E``, ``t_end``, the signal and the initial
amplitude, and so does the paper's "nonlinear flutter speed" (carried with the Hopf speed).

One safeguard the paper does not state: for a linear section ``f <= 0`` holds only in a window
around the Hopf speed (decaying peaks below, growing above) that a coarse step can jump over; when
``D`` changes sign between two speeds without ``f <= 0``, the search bisects on the sign of ``D``
to find the window. As ``E -> 0`` and ``t_end -> infinity`` the linear search so converges to the
Hopf speed.
"""

from __future__ import annotations

from collections.abc import Generator, Mapping
from dataclasses import asdict, dataclass, field
from types import MappingProxyType
from typing import ClassVar

import numpy as np

from aeroharvest import display
from aeroharvest.analysis.grouping import grouped, kernel_key
from aeroharvest.analysis.linear.dispatch import linear_flutter
from aeroharvest.analysis.time.peaks import peaks_of
from aeroharvest.analysis.time.simulate import simulate
from aeroharvest.integrators import IntegratorSettings
from aeroharvest.integrators.driver import MAX_TIME, steps_for
from aeroharvest.model import Case
from aeroharvest.model.case import check_case
from aeroharvest.model.forcing import check_unforced
from aeroharvest.processes import Interrupted, stop_at_safe_points
from aeroharvest.results import Outcome, scalar_dataset
from aeroharvest.status import RunStatus, SearchStatus
from aeroharvest.validation import ParameterError, check_range


@dataclass(frozen=True, kw_only=True)
class SearchSettings:
    """Every setting the paper leaves open, with its default.

    Parameters
    ----------
    tolerance : float, optional
        ``E`` of Eq. (5).
    relative : bool, optional
        ``E`` relative to the last peak (default) or absolute.
    t_end : float, optional
        Simulated time of each run (``omega_h t``).
    signal : str, optional
        State whose peaks are compared.
    start_speed, speed_step, max_speed : float
        The sequential search: first speed, increment, last speed.
    speed_tol : float, optional
        Width of the final bisection bracket.
    integrator : IntegratorSettings, optional
        Method and options (:class:`~aeroharvest.integrators.IntegratorSettings`); default RK4
        with ``dt = 0.02`` (the paper's Fig. 2a), whose runs go in lock-step on the batch kernel.

    Raises
    ------
    ParameterError
        If a setting is out of range (an RK4 step must divide ``t_end``).

    Examples
    --------
    >>> import aeroharvest as ah
    >>> settings = ah.SearchSettings(tolerance=1e-2, t_end=200.0, start_speed=1.9, speed_step=0.1)
    >>> settings.relative, settings.signal
    (True, 'h')
    """

    #: The kind of quantity (:data:`aeroharvest.model.scales.KINDS`) of each field with a unit:
    #: for an SI case, ``--setting`` gives it in SI (:func:`aeroharvest.units.settings_in_groups`).
    UNITS: ClassVar[Mapping[str, str]] = MappingProxyType(
        {"t_end": "time"}
        | dict.fromkeys(("start_speed", "speed_step", "max_speed", "speed_tol"), "speed")
    )

    tolerance: float = 1e-3
    relative: bool = True
    t_end: float = 1000.0
    signal: str = "h"
    start_speed: float = 1.0
    speed_step: float = 0.05
    max_speed: float = 10.0
    speed_tol: float = 1e-5
    integrator: IntegratorSettings = field(default_factory=IntegratorSettings)

    def __post_init__(self) -> None:
        check_range("search.t_end", self.t_end, above=0.0, at_most=MAX_TIME)
        for name in ("tolerance", "start_speed", "speed_step"):
            check_range(f"search.{name}", getattr(self, name), above=0.0)
        after = "above search.start_speed"
        check_range("search.max_speed", self.max_speed, above=self.start_speed, meaning=after)
        check_range("search.speed_tol", self.speed_tol, above=0.0)
        if not isinstance(self.relative, bool):
            raise ParameterError(f"search.relative = {self.relative!r} must be true or false")
        if not isinstance(self.signal, str):
            raise ParameterError(f"search.signal = {self.signal!r} must be a state label")
        if not isinstance(self.integrator, IntegratorSettings):
            raise ParameterError(
                f"search.integrator = {self.integrator!r} must be an IntegratorSettings"
            )
        if self.integrator.method == "rk4":
            assert self.integrator.dt is not None  # IntegratorSettings gives RK4 its step
            steps_for(self.t_end, self.integrator.dt)


@dataclass(frozen=True)
class Evaluation:
    """One run of the search: speed, ``f = |D| - E``, ``D``, the last peak, the run's status."""

    speed: float
    objective: float
    difference: float
    last_peak: float
    status: str

    @classmethod
    def failed(cls, speed: float, status: str) -> Evaluation:
        """A run that gave no criterion. One that passed the displacement bound (the motion
        grew past it: softening, divergence, or an escape from the basin of the equilibrium)
        counts as growing, ``D = +inf``, in the bisection on the sign of ``D``; any other
        failure (fewer than two peaks, a numerical failure) leaves the sign unknown, ``D = nan``."""
        growing = np.inf if status == RunStatus.OUT_OF_BOUNDS else np.nan
        return cls(speed, np.inf, growing, np.nan, status)


@dataclass(frozen=True, kw_only=True, eq=False)
class NonlinearFlutter(Outcome):
    """Result of :func:`nonlinear_flutter_search`.

    ``speed`` is the paper's nonlinear flutter speed (first speed where ``f <= 0``, to
    ``speed_tol``), ``hopf_speed`` the linear flutter speed of the same case, ``difference`` their
    difference; ``evaluations`` every run made.

    Parameters
    ----------
    case : Case
        The case.
    speed : float or None
        The paper's nonlinear flutter speed, ``U/(omega_h b)``; None if not found.
    hopf_speed : float or None
        The linear flutter (Hopf) speed of the same case.
    status : SearchStatus
        ``"found"``, ``"not-found"``, ``"fired-at-start"``, ``"runs-failed"`` or
        ``"interrupted"`` (stopped by Ctrl-C between two runs: ``evaluations`` holds the runs made).
    message : str
        What was found, in words.
    settings : SearchSettings
        The settings used.
    evaluations : tuple of Evaluation, optional
        Every run made: speed, ``f = |D| - E``, ``D``, last peak, status.

    See Also
    --------
    nonlinear_flutter_search : Makes one.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> settings = ah.SearchSettings(
    ...     tolerance=1e-2, t_end=200.0, start_speed=1.9, speed_step=0.1, speed_tol=1e-2
    ... )
    >>> found = ah.nonlinear_flutter_search("seed-quasi-steady", settings)
    >>> found.status, round(found.speed, 2), round(found.hopf_speed, 4)
    ('found', 2.04, 2.0167)
    """

    case: Case
    speed: float | None
    hopf_speed: float | None
    status: SearchStatus
    message: str
    settings: SearchSettings
    evaluations: tuple[Evaluation, ...] = field(default_factory=tuple)

    __repr__ = display.text_repr
    _repr_html_ = display.html_repr

    def _summary(self) -> display.Summary:
        rows = [
            ("speed", self.speed, display.SPEED + ", Eq. (5)"),
            ("hopf_speed", self.hopf_speed, display.SPEED),
            ("difference", self.difference, display.SPEED),
            (
                "tolerance",
                self.settings.tolerance,
                "E, relative" if self.settings.relative else "E",
            ),
            ("t_end", self.settings.t_end, display.TIME),
            ("evaluations", len(self.evaluations), "runs"),
        ]
        return display.Summary("NonlinearFlutter", self.status, self.message, rows)

    @property
    def difference(self) -> float | None:
        """``speed - hopf_speed``.

        Returns
        -------
        float or None
            The difference, ``U/(omega_h b)``; None if either speed is missing.
        """
        if self.speed is None or self.hopf_speed is None:
            return None
        return self.speed - self.hopf_speed

    def to_dict(self) -> dict:
        """Plain-data form (the CLI's JSON).

        Returns
        -------
        dict
            Both speeds, their difference, status, message, settings, every evaluation and the case.
        """
        return {
            "nonlinear_flutter_speed": self.speed,
            "hopf_speed": self.hopf_speed,
            "difference": self.difference,
            "status": self.status,
            "message": self.message,
            "settings": asdict(self.settings),
            "evaluations": [asdict(e) for e in self.evaluations],
            "case": self.case.to_dict(),
        }

    def to_xarray(self):
        """The scalar results as an ``xarray.Dataset`` of 0-d variables, settings in attributes.

        Returns
        -------
        xarray.Dataset
            One 0-d variable per scalar result; status, message and settings in the attributes.
        """
        return scalar_dataset(self.to_dict(), self.status, self.message, "search")

    def to_pandas(self):
        """The scalar results as a ``pandas.Series``.

        Returns
        -------
        pandas.Series
            The 0-d variables of :meth:`to_xarray`.
        """
        return self.to_xarray().to_pandas()


def _check_searchable(case: Case, settings: SearchSettings) -> None:
    check_unforced(case, "the search for the nonlinear flutter speed")
    if settings.signal not in case.state_labels:
        states = ", ".join(case.state_labels)
        raise ParameterError(
            f"search.signal = {settings.signal!r} is not a state: choose one of {states}"
        )


def peak_objective(case: Case, speed: float, settings: SearchSettings) -> Evaluation:
    """Eq. (5) at one speed: simulate, take the last two peaks of the signal."""
    run = simulate(case, speed=speed, t_end=settings.t_end, integrator=settings.integrator)
    if not run.success:
        return Evaluation.failed(speed, run.status)
    found = peaks_of(run, settings.signal)  # on the method's own interpolant
    if len(found) < 2:
        return Evaluation.failed(speed, "fewer than two peaks")
    last, before = found.values[-1], found.values[-2]
    difference = float(last - before)
    allowed = settings.tolerance * (abs(last) if settings.relative else 1.0)
    return Evaluation(speed, abs(difference) - allowed, difference, float(last), run.status)


def nonlinear_flutter_search(
    case: Case, settings: SearchSettings | None = None, progress=None
) -> NonlinearFlutter:
    """The paper's sequential search for the nonlinear flutter speed (Sec. 3, Eq. (5)).

    Parameters
    ----------
    case : Case or str
        A :class:`Case`, a case file or a preset name; its initial conditions start every run.
    settings : SearchSettings, optional
        ``E``, simulated time, signal, start speed and step, integrator (:class:`SearchSettings`).
    progress : callable, optional
        Called with each :class:`Evaluation` as it is made (for a progress bar).

    Returns
    -------
    NonlinearFlutter
        The first speed at which ``|D| - E <= 0`` (to ``speed_tol``), the Hopf speed of the same
        case and their difference, the settings, and every evaluation made.

    Raises
    ------
    ParameterError
        If the signal is not a state of the case, or the case is not valid.

    See Also
    --------
    nonlinear_flutter_search_batch : Many cases in lock-step.
    linear_flutter : The Hopf speed the result carries.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> settings = ah.SearchSettings(
    ...     tolerance=1e-2, t_end=200.0, start_speed=1.9, speed_step=0.1, speed_tol=1e-2
    ... )
    >>> found = ah.nonlinear_flutter_search("seed-quasi-steady", settings)
    >>> found.status, round(found.speed, 2), len(found.evaluations) > 1
    ('found', 2.04, True)
    """
    case = check_case(case)
    settings = settings or SearchSettings()
    _check_searchable(case, settings)
    hopf = linear_flutter(case).speed
    evaluations: list[Evaluation] = []
    steps = search_steps(settings)
    # Ctrl-C (and, from the command line, SIGTERM) stops the search between two runs
    with stop_at_safe_points() as stop:
        try:
            speed = next(steps)
            stop.keeping()  # the runs poll the stop flag: even the first one stops in time
            while not stop.requested:
                try:
                    e = peak_objective(case, speed, settings)
                except Interrupted:  # the signal stopped the run in progress: it is not kept
                    break
                evaluations.append(e)
                stop.keeping()
                if progress is not None:
                    progress(e)
                speed = steps.send(e)
            status = SearchStatus.INTERRUPTED
            tried = sorted(e.speed for e in evaluations)
            where = f" (speeds {tried[0]:.6g} to {tried[-1]:.6g})" if tried else ""
            outcome = (
                None,
                status,
                f"interrupted by {stop.signal_name} after {len(evaluations)} runs{where}, before "
                f"the speed was found; {status.hint}",
            )
        except StopIteration as end:
            outcome = end.value
    return search_result(case, hopf, outcome, settings, evaluations)


#: How a run that gave no criterion is counted in a search's message, by its status.
_FAILED_RUN = {"fewer than two peaks": "had fewer than two peaks"}
#: What to change when every run failed, by the status of the runs.
_WHAT_TO_CHANGE = {
    RunStatus.OUT_OF_BOUNDS: "the motion passes the displacement bound (softening, or past divergence): "
    "lower search.max_speed or search.start_speed",
    RunStatus.NON_FINITE: "the motion blew up: lower search.max_speed or the step",
    "fewer than two peaks": "raise search.t_end",
    RunStatus.MAX_STEPS: RunStatus.MAX_STEPS.hint,
    RunStatus.STEP_TOO_SMALL: "the problem is stiff or blows up: try another method or lower max_speed",
}


def search_result(
    case: Case,
    hopf: float | None,
    outcome: tuple,
    settings: SearchSettings,
    evaluations: list[Evaluation],
) -> NonlinearFlutter:
    """The result of a search, single or lock-step: ``outcome`` is what :func:`search_steps`
    returned. Runs that gave no criterion (a run that did not complete, or had fewer than two
    peaks) are counted in the message, by status; if no run gave it, the status is
    ``"runs-failed"``, not the logic's ``"not-found"``: the criterion was never evaluated."""
    found, status, message = outcome
    failed: dict[str, list[float]] = {}
    for e in evaluations:
        if e.status != RunStatus.COMPLETED:
            failed.setdefault(e.status, []).append(e.speed)
    if failed:
        total = len(evaluations)
        parts: list[str] = []
        for name, speeds in failed.items():
            where = (
                f"{speeds[0]:.6g}"
                if len(speeds) == 1
                else f"{min(speeds):.6g} to {max(speeds):.6g}"
            )
            count = f"{len(speeds)} of {total} runs" if not parts else f"{len(speeds)}"
            parts.append(f"{count} {_FAILED_RUN.get(name, 'ended ' + name)} (speed {where})")
        counted = ", ".join(parts)
        if sum(len(v) for v in failed.values()) == total and status != SearchStatus.INTERRUPTED:
            status = SearchStatus.RUNS_FAILED
            hints = "; ".join(_WHAT_TO_CHANGE[n] for n in failed if n in _WHAT_TO_CHANGE)
            message = f"no run gave the criterion of Eq. (5): {counted}"
            message += f"; {hints}" if hints else ""
        else:
            message = f"{message}; {counted}"
            if (
                found is not None
                and hopf is not None
                and found < hopf
                and RunStatus.OUT_OF_BOUNDS in failed
            ):
                message += (
                    f"; below the Hopf speed {hopf:.8g} the start escapes past the bound: it lies "
                    "outside the equilibrium's basin, bounded by an unstable cycle (subcritical "
                    "or softening: see `aeroharvest hopf` and `aeroharvest march`)"
                )
    return NonlinearFlutter(
        case=case,
        speed=found,
        hopf_speed=hopf,
        status=status,
        message=message,
        settings=settings,
        evaluations=tuple(evaluations),
    )


def search_steps(settings: SearchSettings) -> Generator[float, Evaluation, tuple]:
    """The search's logic alone: yields each speed to evaluate, is sent its :class:`Evaluation`,
    and returns ``(speed, status, message)``. Whoever runs the simulations (one case at a time,
    or many cases in lock-step on the batch kernel) drives it, so the logic exists once."""
    first = yield settings.start_speed
    if first.objective <= 0:
        return (
            None,
            SearchStatus.FIRED_AT_START,
            f"the criterion already holds at the start speed {settings.start_speed:g}; "
            f"{SearchStatus.FIRED_AT_START.hint}",
        )
    low = first
    high = None
    count = int(np.floor((settings.max_speed - settings.start_speed) / settings.speed_step))
    for k in range(1, count + 1):
        e = yield settings.start_speed + k * settings.speed_step
        if e.objective <= 0:
            high = e
            break
        if low.difference < 0 < e.difference:
            # Jumped over the window of a growing/decaying motion: bisect on the sign of D.
            # The window's width scales with E, so this bisection goes on below speed_tol.
            lo, hi = low, e
            while hi.speed - lo.speed > 1e-13 * hi.speed:
                mid = yield 0.5 * (lo.speed + hi.speed)
                if mid.objective <= 0:
                    high = mid
                    break
                if np.isnan(mid.difference):
                    break  # a run that failed for another reason: the sign of D is unknown
                if mid.difference < 0:
                    lo = mid
                else:
                    hi = mid
            low = lo
            if high is None:
                high = hi if hi.objective <= 0 else None
            if high is not None:
                break
        low = e
    if high is None:
        return (
            None,
            SearchStatus.NOT_FOUND,
            f"the criterion never held up to search.max_speed = {settings.max_speed:g}",
        )
    while high.speed - low.speed > settings.speed_tol:
        middle = 0.5 * (low.speed + high.speed)
        if not low.speed < middle < high.speed:  # a speed_tol below the speeds' resolution
            break
        mid = yield middle
        if mid.objective <= 0:
            high = mid
        else:
            low = mid
    return (
        high.speed,
        SearchStatus.FOUND,
        f"|D| <= E first at {high.speed:.8g} (bracket width {high.speed - low.speed:.1e})",
    )


def _evaluate_many(
    cases: list[Case], speeds: list[float], settings: SearchSettings
) -> list[Evaluation]:
    """Eq. (5) for many ``(case, speed)`` at once: on the batch RK4 kernel (one call per kernel
    signature), which tracks the last two peaks of the signal in place of a time history; other
    integrators one run at a time."""
    if settings.integrator.method != "rk4":
        return [peak_objective(c, u, settings) for c, u in zip(cases, speeds, strict=True)]
    pairs = list(zip(cases, speeds, strict=True))
    return grouped(
        pairs, lambda pair: kernel_key(pair[0]), lambda group: _evaluate_batch(group, settings)
    )


def _evaluate_batch(pairs: list[tuple[Case, float]], settings: SearchSettings) -> list[Evaluation]:
    from aeroharvest.analysis.time.simulate import STATUS_NAMES, state_bounds
    from aeroharvest.integrators.batch import integrate_batch
    from aeroharvest.model import AeroelasticSystem

    systems = [AeroelasticSystem(c) for c, _ in pairs]
    dt = settings.integrator.dt
    assert dt is not None  # the batch runs RK4, whose step IntegratorSettings gives
    result = integrate_batch(
        [s.vector_field(u) for s, (_, u) in zip(systems, pairs, strict=True)],
        np.array([s.initial_state() for s in systems]),
        dt=dt,
        n_steps=steps_for(settings.t_end, dt),
        window=1,
        bound=state_bounds(pairs[0][0]),
        signal=systems[0].index(settings.signal),
        fma=settings.integrator.fma,
    )
    # a run with a signal tracks its peaks
    assert result.peak_count is not None and result.last_peak is not None
    assert result.previous_peak is not None
    out = []
    for k, (_, speed) in enumerate(pairs):
        status = STATUS_NAMES[int(result.status[k])]
        if status != RunStatus.COMPLETED:
            out.append(Evaluation.failed(speed, status))
        elif result.peak_count[k] < 2:
            out.append(Evaluation.failed(speed, "fewer than two peaks"))
        else:
            last, before = float(result.last_peak[k]), float(result.previous_peak[k])
            allowed = settings.tolerance * (abs(last) if settings.relative else 1.0)
            out.append(Evaluation(speed, abs(last - before) - allowed, last - before, last, status))
    return out


def nonlinear_flutter_search_batch(
    cases: list[Case], settings: SearchSettings | None = None, progress=None
) -> list[NonlinearFlutter]:
    """Run :func:`nonlinear_flutter_search` for many cases in lock-step.

    ``progress``, if given, is called with ``(cases finished, cases)`` after each round.

    At each round, every case still searching runs its next speed, all on the batch kernel together.

    Parameters
    ----------
    cases : list of Case
        The cases.
    settings : SearchSettings, optional
        The same settings for every case.
    progress : callable, optional
        Called with ``(cases finished, cases)`` after each round.

    Returns
    -------
    list of NonlinearFlutter
        One result per case, in the order of ``cases``; the same as one search at a time.

    Raises
    ------
    ParameterError
        If the signal is not a state of a case.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> settings = ah.SearchSettings(
    ...     tolerance=1e-2, t_end=200.0, start_speed=1.9, speed_step=0.1, speed_tol=1e-2
    ... )
    >>> case = ah.load_case("seed-quasi-steady")
    >>> bare = ah.with_overrides(case, drop_harvester=True)
    >>> [r.status for r in ah.nonlinear_flutter_search_batch([case, bare], settings)]
    ['found', 'found']
    """
    from aeroharvest.analysis.linear.dispatch import linear_flutter_batch

    settings = settings or SearchSettings()
    cases = list(cases)
    for case in cases:
        _check_searchable(case, settings)
    hopf = [r.speed for r in linear_flutter_batch(cases)]
    searches = [search_steps(settings) for _ in cases]
    pending = {i: next(s) for i, s in enumerate(searches)}
    evaluations: dict[int, list[Evaluation]] = {i: [] for i in range(len(cases))}
    outcome: dict[int, tuple] = {}
    while pending:
        order = list(pending)
        found = _evaluate_many([cases[i] for i in order], [pending[i] for i in order], settings)
        for i, e in zip(order, found, strict=True):
            evaluations[i].append(e)
            try:
                pending[i] = searches[i].send(e)
            except StopIteration as stop:
                outcome[i] = stop.value
                del pending[i]
        if progress is not None:
            progress(len(outcome), len(cases))
    return [
        search_result(c, hopf[i], outcome[i], settings, evaluations[i]) for i, c in enumerate(cases)
    ]
