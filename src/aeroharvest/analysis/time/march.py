"""Hysteresis by brute force: a time-marching sweep up and then down in speed.

Each speed starts from the previous speed's final state, so the motion follows whichever
attractor it is on: up the sweep a subcritical section stays at rest past the points where large
cycles exist and jumps at the Hopf speed; down it stays on the large cycles until their fold, then
decays. This is the check users trust, independent of the continuation: no shooting, no
Floquet multipliers, just the integrators.

At each speed the run settles for ``settle_time`` and the amplitude is half the peak-to-peak of
``h`` over the last ``window`` (peaks and troughs to sub-step accuracy, as ``lco`` measures it).
A motion that has decayed below ``start_amplitude`` gets a disturbance of that size along the
critical eigenvector before the next speed (the small disturbances a real section always has):
without it an unstable equilibrium reached from rest would take unbounded time to leave.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from types import MappingProxyType
from typing import ClassVar

import numpy as np

from aeroharvest import display
from aeroharvest.analysis.time.peaks import peaks_of, troughs_of
from aeroharvest.analysis.time.simulate import TimeHistory, simulate
from aeroharvest.analysis.time.starts import critical_perturbation, start_state
from aeroharvest.analysis.validity import branch_warning, with_warnings
from aeroharvest.integrators import IntegratorSettings
from aeroharvest.integrators.driver import MAX_TIME
from aeroharvest.model import AeroelasticSystem, Case
from aeroharvest.model.case import check_case
from aeroharvest.processes import Interrupted, stop_at_safe_points
from aeroharvest.results import Outcome
from aeroharvest.status import MarchStatus, RunStatus
from aeroharvest.validation import ParameterError, check_range


@dataclass(frozen=True, kw_only=True)
class MarchSettings:
    """Settings of :func:`march`.

    Parameters
    ----------
    settle_time : float, optional
        Time run at each speed before the amplitude is taken (``tau``).
    window : float, optional
        The amplitude is measured over the last ``window`` of each run.
    integrator : IntegratorSettings, optional
        Method and options (default RK4, ``dt = 0.02``).
    start_amplitude : float, optional
        If the case starts at the equilibrium (no initial conditions), the up sweep starts on the
        critical eigenvector with this amplitude of ``h``.
    displacement_bound : float, optional
        Past it a run is unbounded; the sweep continues from the equilibrium perturbed as above.

    Raises
    ------
    ParameterError
        If a setting is out of range.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> ah.MarchSettings(settle_time=500.0, window=100.0).window
    100.0
    """

    #: The kind of quantity (:data:`aeroharvest.model.scales.KINDS`) of each field with a unit:
    #: for an SI case, ``--setting`` gives it in SI (:func:`aeroharvest.units.settings_in_groups`).
    UNITS: ClassVar[Mapping[str, str]] = MappingProxyType(
        {"settle_time": "time", "window": "time", "start_amplitude": "length"}
    )

    settle_time: float = 2000.0
    window: float = 200.0
    integrator: IntegratorSettings = field(default_factory=IntegratorSettings)
    start_amplitude: float = 1e-3
    displacement_bound: float = 1e3

    def __post_init__(self) -> None:
        check_range("march.settle_time", self.settle_time, above=0.0, at_most=MAX_TIME)
        check_range(
            "march.window",
            self.window,
            above=0.0,
            below=self.settle_time,
            meaning="shorter than march.settle_time",
        )
        check_range("march.start_amplitude", self.start_amplitude, above=0.0)
        check_range("march.displacement_bound", self.displacement_bound, above=0.0)
        if not isinstance(self.integrator, IntegratorSettings):
            raise ParameterError(
                f"march.integrator = {self.integrator!r} must be IntegratorSettings"
            )


@dataclass(frozen=True, kw_only=True, eq=False)
class Hysteresis(Outcome):
    """The sweep of :func:`march`, up and down in speed.

    Parameters
    ----------
    case : Case
        The case.
    speeds : numpy.ndarray
        The speeds ``U/(omega_h b)``, increasing.
    up, down : numpy.ndarray
        The settled half peak-to-peak amplitude of ``h`` (semichords) at each speed, in the
        order of ``speeds`` (nan where a run was unbounded).
    up_status, down_status : tuple of RunStatus
        The runs' statuses (``"interrupted"`` for a run a signal kept from being made).
    settings : MarchSettings
        The settings used.
    message : str
        What was found, in words.
    status : MarchStatus
        ``"swept"`` (every run completed or passed the displacement bound), ``"runs-failed"``, or
        ``"interrupted"`` (stopped by Ctrl-C between two runs: the runs made until then).
    warnings : tuple of str, optional
        Where the settled motions leave the model's validity (a pitch amplitude beyond
        ``aero.max_pitch``).

    See Also
    --------
    march : Makes one.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> sweep = ah.march("seed-quasi-steady", [2.05, 2.1], ah.MarchSettings(settle_time=1000.0))
    >>> [round(float(a), 3) for a in sweep.up]
    [0.076, 0.108]
    """

    case: Case
    speeds: np.ndarray
    up: np.ndarray
    down: np.ndarray
    up_status: tuple[RunStatus | MarchStatus, ...]
    down_status: tuple[RunStatus | MarchStatus, ...]
    settings: MarchSettings
    message: str
    status: MarchStatus = MarchStatus.SWEPT
    warnings: tuple[str, ...] = ()

    __repr__ = display.text_repr
    _repr_html_ = display.html_repr

    def _summary(self) -> display.Summary:
        rows = [
            display.speeds_row(self.speeds),
            ("max_up", float(np.nanmax(self.up, initial=np.nan)), "amplitude of h, semichords"),
            ("max_down", float(np.nanmax(self.down, initial=np.nan)), "amplitude of h, semichords"),
        ]
        return display.Summary("Hysteresis", self.status, self.message, rows)

    def to_dict(self) -> dict:
        """Plain-data form (the CLI's JSON: ``speeds``, ``up``, ``down``).

        Returns
        -------
        dict
            Speeds, the amplitudes and statuses up and down, message, settings and case.
        """

        def clean(values):
            return [None if not np.isfinite(v) else float(v) for v in values]

        return {
            "speeds": [float(u) for u in self.speeds],
            "up": {"amplitude_h": clean(self.up), "status": list(self.up_status)},
            "down": {"amplitude_h": clean(self.down), "status": list(self.down_status)},
            "status": self.status,
            "warnings": list(self.warnings),
            "message": self.message,
            "settings": asdict(self.settings),
            "case": self.case.to_dict(),
        }

    def to_xarray(self):
        """The sweep as an ``xarray.Dataset`` over ``speed`` (``aeroharvest plot`` draws it).

        Returns
        -------
        xarray.Dataset
            ``up``, ``down`` and their statuses over ``speed``.
        """
        import xarray as xr

        return xr.Dataset(
            {
                "up": ("speed", self.up),
                "down": ("speed", self.down),
                "up_status": ("speed", np.array([str(s) for s in self.up_status], dtype=object)),
                "down_status": (
                    "speed",
                    np.array([str(s) for s in self.down_status], dtype=object),
                ),
            },
            coords={"speed": self.speeds},
            attrs={
                "analysis": "march",
                "status": str(self.status),
                "message": self.message,
                "settings": json.dumps(asdict(self.settings), default=float),
                "case": json.dumps(self.case.to_dict()),
            },
        )


def _amplitude(run: TimeHistory, index: int, window: float) -> float:
    """Half the peak-to-peak of a state over the last ``window`` of a run: its samples there and
    the extremes between them, on the method's own interpolant."""
    start = run.t[-1] - window
    x = run.y[run.t >= start, index]
    highs = np.concatenate([x, peaks_of(run, index, after=start).values])
    lows = np.concatenate([x, troughs_of(run, index, after=start).values])
    return float(0.5 * (highs.max() - lows.min()))


@dataclass(frozen=True, eq=False)
class MarchRun:
    """One run of a march, as a resume needs it: the speed's ``index``, the run's ``status``, the
    settled amplitudes of ``h`` (``amplitude``) and ``alpha`` (``pitch``) (nan unless it
    completed) and the ``state`` the next run starts from."""

    index: int
    status: RunStatus
    amplitude: float
    pitch: float
    state: np.ndarray


def _order(size: int) -> list[int]:
    """The speeds' indices in the order of the runs: up, then down."""
    return [*range(size), *range(size - 1, -1, -1)]


def _is_run(r: object, index: int, size: int) -> bool:
    """Whether ``r`` is a well-formed :class:`MarchRun` of the speed ``index`` for ``size``
    states."""
    return (
        isinstance(r, MarchRun)
        and type(r.index) is int
        and r.index == index
        and isinstance(r.status, RunStatus)
        and all(type(x) is float for x in (r.amplitude, r.pitch))
        and isinstance(r.state, np.ndarray)
        and r.state.dtype == np.float64
        and r.state.shape == (size,)
        and bool(np.all(np.isfinite(r.state)))
    )


def _replayed(done: Sequence[MarchRun], speeds: np.ndarray, size: int) -> list[MarchRun]:
    """The runs of a resume, checked to be the first ones of the march, in order."""
    order = _order(len(speeds))
    runs = list(done)
    if len(runs) > len(order) or any(
        not _is_run(r, order[step], size) for step, r in enumerate(runs)
    ):
        raise ParameterError(
            "done must be the first runs of the same march, in order (up, then down)",
            field="done",
        )
    return runs


def _make_runs(order, start: np.ndarray, made: list, run_at, keep, progress):
    """The runs of ``order`` after those in ``made`` (a resume), appended to it, each from the
    state the one before left, until a signal; the
    :class:`~aeroharvest.processes.SafePoints` that says whether one came."""
    # Ctrl-C (and, from the command line, SIGTERM) stops the march between two runs
    with stop_at_safe_points() as stop:
        state = made[-1].state if made else start
        stop.keeping()  # the runs poll the stop flag: even the first one stops in time
        for k in order[len(made) :]:
            if stop.requested:
                break
            try:
                made.append(run_at(k, state))
            except Interrupted:  # the signal stopped the run in progress: it is not kept
                break
            state = made[-1].state
            if keep is not None:
                keep(made[-1])
            stop.keeping()  # a run is made
            if progress is not None:
                progress(len(made), len(order))
    return stop


def _gathered(runs: Sequence[MarchRun], size: int) -> tuple[np.ndarray, list]:
    """The amplitudes and statuses of one direction, by speed; a run not made is nan and
    ``interrupted``."""
    amplitudes = np.full(size, np.nan)
    statuses: list[RunStatus | MarchStatus] = [MarchStatus.INTERRUPTED] * size
    for r in runs:
        amplitudes[r.index] = r.amplitude
        statuses[r.index] = r.status
    return amplitudes, statuses


def march(
    case: Case,
    speeds,
    settings: MarchSettings | None = None,
    progress=None,
    *,
    done: Sequence[MarchRun] = (),
    keep: Callable[[MarchRun], None] | None = None,
) -> Hysteresis:
    """Sweep ``speeds`` up, each run from the last one's final state, then back down.

    Parameters
    ----------
    case : Case or str
        A :class:`Case`, a case file or a preset name; the up sweep starts from its initial
        conditions (or, at the equilibrium, from the critical eigenvector: see
        :class:`MarchSettings`).
    speeds : array_like
        Increasing speeds ``U/(omega_h b)``.
    settings : MarchSettings, optional
        Settling time, window and integrator (:class:`MarchSettings`).
    progress : callable, optional
        Called with ``(done, total)`` after each run.
    done : sequence of MarchRun, optional
        The first runs, already made (those an interrupted march of the same inputs kept): a
        resume, which makes only the rest and gives the same numbers as a march never stopped.
    keep : callable, optional
        Called with each new :class:`MarchRun` as it is made (the command line's journal).

    Returns
    -------
    Hysteresis
        The settled amplitude of ``h`` at every speed, up and down; stopped by Ctrl-C between
        two runs, the runs made until then (status ``"interrupted"``).

    Raises
    ------
    ParameterError
        If ``speeds`` are fewer than two, negative or not increasing.

    See Also
    --------
    continue_cycles : The branch of cycles, stable and unstable.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> sweep = ah.march("seed-quasi-steady", [2.05, 2.1], ah.MarchSettings(settle_time=1000.0))
    >>> sweep.up_status
    ('completed', 'completed')
    """
    case = check_case(case)
    settings = settings or MarchSettings()
    speeds = np.asarray(speeds, dtype=float)
    if speeds.ndim != 1 or speeds.size < 2 or not np.all(np.isfinite(speeds)):
        raise ParameterError("speeds must be at least two finite values")
    if np.any(speeds < 0) or np.any(np.diff(speeds) <= 0):
        raise ParameterError("speeds must be >= 0 and increasing", field="speeds")
    system = AeroelasticSystem(case)
    index = system.index("h")
    alpha = system.index("alpha")
    start, how = start_state(case, float(speeds[0]))
    total = 2 * len(speeds)
    made = _replayed(done, speeds, system.size)

    def run_at(k: int, state: np.ndarray) -> MarchRun:
        run = simulate(
            case,
            speed=float(speeds[k]),
            t_end=settings.settle_time,
            integrator=settings.integrator,
            displacement_bound=settings.displacement_bound,
            initial_state=state,
        )
        amplitude = pitch = np.nan
        if run.success:
            amplitude = _amplitude(run, index, settings.window)
            pitch = _amplitude(run, alpha, settings.window)
            state = run.y[-1].copy()
            if amplitude < settings.start_amplitude:  # at rest: the noise floor
                state = critical_perturbation(case, float(speeds[k]), settings.start_amplitude)
        else:  # unbounded: go on from a small perturbation of the equilibrium
            state = critical_perturbation(case, float(speeds[k]), settings.start_amplitude)
        return MarchRun(index=k, status=run.status, amplitude=amplitude, pitch=pitch, state=state)

    order = _order(len(speeds))
    stop = _make_runs(order, start, made, run_at, keep, progress)
    count = len(made)
    up, up_status = _gathered(made[: len(speeds)], len(speeds))
    down, down_status = _gathered(made[len(speeds) :], len(speeds))
    # (speed, pitch amplitude) of the settled runs, in the order they were made
    pitches = [(float(speeds[r.index]), r.pitch) for r in made if r.status == RunStatus.COMPLETED]
    status = MarchStatus.SWEPT
    message = f"swept up {how}, then down from the last state"
    found = branch_warning(case, [u for u, _ in pitches], [a for _, a in pitches])
    warnings = () if found is None else (found.replace("points (parameter", "runs (speed"),)
    if stop.requested and count < total:
        status = MarchStatus.INTERRUPTED
        message = (
            f"interrupted by {stop.signal_name} after {count} of {total} runs (up {how}, then "
            f"down): the runs not made are nan, status {status.value!r}; {status.hint}"
        )
    answered = (RunStatus.COMPLETED, RunStatus.OUT_OF_BOUNDS)  # past the bound: unbounded
    failed = [
        (float(u), s)
        for statuses in (up_status, down_status)  # both in the order of the speeds
        for u, s in zip(speeds, statuses, strict=True)
        if s not in answered and s != MarchStatus.INTERRUPTED
    ]
    if failed:
        if status == MarchStatus.SWEPT:
            status = MarchStatus.RUNS_FAILED
        where = ", ".join(f"{s} at {u:.6g}" for u, s in failed[:5])
        message += (
            f"; {len(failed)} of {total} runs failed ({where}): {MarchStatus.RUNS_FAILED.hint}"
        )
    return Hysteresis(
        case=case,
        speeds=speeds,
        up=up,
        down=down,
        up_status=tuple(up_status),
        down_status=tuple(down_status),
        settings=settings,
        message=with_warnings(message, warnings),
        status=status,
        warnings=warnings,
    )
