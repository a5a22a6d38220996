"""What a command will cost, estimated from its inputs before it starts, and its budget.

The rule (the user guide, "Costs known before the run"): every command counts the work its inputs
ask for (integration steps times trajectories, Hopf points, continuation points, eigenvalue
solves) before it starts, prices it at :data:`SECONDS` (one core's seconds per unit, measured and
rounded down), and refuses, in one line with exit code 2, a command whose estimated time exceeds
its budget: :data:`DEFAULT_BUDGET` unless ``--budget`` (or ``AEROHARVEST_BUDGET``) says otherwise.

The count is the most the inputs allow (a search up to ``--max-speed``, ``lco``'s settling up to
``--max-time``, a branch of ``--max-points``), each unit at its least cost (an adaptive run's
steps no longer than the method's stability allows on the case's fastest mode, nor than a typical
step at the tolerance asked for). So an estimate above the budget means at least that much work
when the analysis does not stop early; one below it is said on stderr when it passes
:data:`NOTICE`.

One place per kind of estimate: :func:`step_rate` (the steps per unit of time of a run, at least),
:data:`SECONDS` (the price of each unit), :class:`History` (the memory of a run's history, through
:func:`aeroharvest.resources.check_memory`) and :func:`check_work` (the memory, then the time
against the budget). Each command's estimate is built from them in
:mod:`~aeroharvest.cli.estimates`, and the command calls ``check_work`` on it before any work;
:mod:`~aeroharvest.cli.progress` shows what then runs long.
"""

from __future__ import annotations

import contextlib
import logging
import math
import re
from dataclasses import dataclass
from typing import Any

import click

from aeroharvest.validation import ParameterError

log = logging.getLogger("aeroharvest.cli")

#: The budget of a command, in seconds of estimated computing (wall time: a sweep's work shared
#: by its workers).
DEFAULT_BUDGET = 3600.0
#: An estimate at least this long (seconds) is said on stderr before the command starts.
NOTICE = 30.0
#: A progress line that only counts time is shown for runs estimated at least this long.
PROGRESS_AFTER = 2.0

#: Seconds of one core per unit of work, measured on the development machine (an x86-64 core, the
#: presets' 5 to 7 states) and rounded down, so that estimates stay on the low side.
SECONDS = {
    "rk4 step": 1e-7,  # a fixed step, its state kept (94-189 ns measured)
    "adaptive step": 3e-7,  # an accepted step of RKF45, Tsit5 or DOP853, kept (290-990 ns)
    "SciPy step": 1e-4,  # a step of SciPy's DOP853, the reference (142 us)
    "eigenvalues": 5e-5,  # the eigenvalues of A(U) at one speed (64-107 us)
    "flutter": 1e-3,  # a linear flutter speed: the scan and its refinement (1-2 ms)
    "Hopf point": 3e-3,  # a Hopf point with its first Lyapunov coefficient (3.1-3.5 ms)
    "continuation point": 1.5e-3,
    "settling chunk": 2e-5,  # lco's call of the integrator and peak check per chunk, steps aside  # a branch point of a 5-state case (1.6 ms; ~ states^2)
}
#: Seconds of one core of ``reproduce``, by ``--quick`` (measured: 13 s wall on 2 cores).
REPRODUCE_SECONDS = {True: 5.0, False: 25.0}
#: An adaptive method's typical step at its default tolerance on the presets (measured: RKF45
#: 0.040-0.051, Tsit5 0.048-0.060, DOP853 0.27-0.51), rounded up; it scales as
#: rtol^(1/(order+1)).
TYPICAL_STEP = {"rkf45": 0.06, "tsit5": 0.07, "dop853": 0.6, "scipy-dop853": 0.6}

_META = "aeroharvest.budget"
_UNITS = {"": 1.0, "s": 1.0, "m": 60.0, "min": 60.0, "h": 3600.0, "d": 86400.0}
_DURATION = re.compile(r"\s*([0-9.]+(?:e[+-]?[0-9]+)?)\s*(s|m|min|h|d|)\s*", re.IGNORECASE)


def parse_duration(text: str) -> float:
    """Seconds of ``90s``, ``30min`` (or ``30m``), ``4h``, ``2d`` or plain seconds; ``none`` is no
    budget (infinite)."""
    if text.strip().lower() in ("none", "inf", "infinite"):
        return math.inf
    match = _DURATION.fullmatch(text)
    value = None
    if match:
        with contextlib.suppress(ValueError):
            value = float(match.group(1)) * _UNITS[match.group(2).lower()]
    if value is None or not value > 0 or not math.isfinite(value):
        raise ValueError(f"{text!r}: give a duration > 0, e.g. 90s, 30min, 4h, 2d, or none")
    return value


#: Units of the durations said, largest first, and the least they say (2 d, not 1.1 d).
_SAID = (("d", 86400.0, 2 * 86400.0), ("h", 3600.0, 3600.0), ("min", 60.0, 60.0))


def format_duration(seconds: float) -> str:
    """``45 s``, ``6.5 min``, ``2.8 h``, ``4 d``-style (two significant figures)."""
    for unit, size, least in _SAID:
        if seconds >= least:
            return f"{seconds / size:.2g} {unit}"
    return f"{seconds:.2g} s"


def budget_flag(seconds: float) -> str:
    """A ``--budget`` value just above ``seconds`` (``2h``, ``40min``, ``3d``)."""
    for unit, size, least in _SAID:
        if seconds >= least:
            return f"{math.ceil(seconds / size - 1e-9)}{unit}"
    return f"{math.ceil(seconds)}s"


def _remember_budget(ctx: click.Context, param: click.Parameter, value: str | None) -> None:
    try:
        ctx.meta[_META] = DEFAULT_BUDGET if value is None else parse_duration(value)
    except ValueError as exc:
        from click.core import ParameterSource

        if param.name and ctx.get_parameter_source(param.name) == ParameterSource.ENVIRONMENT:
            # not typed: the environment variable is what to change
            raise click.UsageError(f"the environment's AEROHARVEST_BUDGET = {exc}") from None
        raise click.BadParameter(str(exc)) from None


def budget_option(command):
    """``--budget DURATION``: the most estimated computing time the command may start with."""
    return click.option(
        "--budget",
        metavar="DURATION",
        default=None,
        envvar="AEROHARVEST_BUDGET",
        expose_value=False,
        callback=_remember_budget,
        help=f"Refuse to start if the estimated computing time exceeds this (default "
        f"{format_duration(DEFAULT_BUDGET)}; e.g. 90s, 30min, 4h, 2d, none; env "
        "AEROHARVEST_BUDGET).",
    )(command)


def current_budget() -> float:
    """The budget of the running command (``--budget``), in seconds."""
    ctx = click.get_current_context(silent=True)
    while ctx is not None:
        if _META in ctx.meta:
            return float(ctx.meta[_META])
        ctx = ctx.parent
    return DEFAULT_BUDGET


@dataclass(frozen=True)
class History:
    """The memory of a run's history: ``samples`` of ``states`` for ``what``; ``helps`` says
    which input makes it smaller, ``why`` what makes the samples many (a stiff mode)."""

    what: str
    samples: float
    states: int
    helps: str
    why: str = ""


#: An estimate beyond which no ``--budget`` is offered (a century of one core).
NO_BUDGET_ALLOWS = 100 * 365.25 * 86400.0


@dataclass(frozen=True)
class Work:
    """A command's computing, estimated before it starts.

    ``seconds`` of one core for ``counted`` (``"5e+10 RK4 steps"``; ``"up to ..."`` where the
    analysis may stop early), which ``inputs`` ask for (``"--t-end 1e+09 at --dt 0.02"``);
    ``helps`` says which input makes it smaller; ``cores`` share it; ``histories`` are the runs'
    histories held in memory at once.
    """

    seconds: float
    counted: str
    inputs: str
    helps: str
    cores: int = 1
    histories: tuple[History, ...] = ()

    @property
    def wall(self) -> float:
        """Seconds it takes, shared by its cores."""
        return self.seconds / max(1, self.cores)


def check_work(work: Work | None) -> None:
    """Refuse ``work`` that cannot fit in memory, or whose time exceeds the budget
    (``ParameterError``: one line, exit 2), with the estimate, what makes it smaller and the
    ``--budget`` that allows it; say a long estimate on stderr. None: nothing to check."""
    from aeroharvest.resources import check_memory, time_history_bytes

    if work is None:
        return
    for history in work.histories:
        check_memory(
            time_history_bytes(history.samples, history.states),
            f"{history.what} ({count(history.samples)} samples"
            + (f"; {history.why})" if history.why else ")"),
            history.helps,
        )
    budget = current_budget()
    wall = work.wall
    cores = f" on {work.cores} cores" if work.cores > 1 else ""
    about = f"about {format_duration(wall)} of computing{cores}"
    if math.isinf(wall) or wall > NO_BUDGET_ALLOWS:
        raise ParameterError(
            f"{work.inputs} asks for {work.counted}, "
            + ("without end" if math.isinf(wall) else f"{about}, more than a century")
            + f": {work.helps}"
        )
    if not wall <= budget:
        raise ParameterError(
            f"{work.inputs} asks for {work.counted}, {about}, more than the budget of "
            f"{format_duration(budget)}: {work.helps}, or allow it with --budget {budget_flag(wall)}"
        )
    if wall >= NOTICE:
        log.info("%s: %s, %s (estimated)", work.inputs, work.counted, about)


def count(value: float) -> str:
    """A count in words: ``150,000`` below a million, ``5e+10`` above."""
    return f"{value:,.0f}" if value < 1e6 else f"{value:.2g}"


# --- runs in time -----------------------------------------------------------------------------


@dataclass(frozen=True)
class Rate:
    """Steps per unit of time ``tau`` of a run, at least (``per_time``), of ``method``; ``why``
    says what keeps the step small when it is the case's fastest mode (else empty)."""

    per_time: float
    method: str
    why: str = ""

    @property
    def unit(self) -> str:
        """What a step is, in words (``RK4 steps``)."""
        return f"{self.method.upper()} steps"

    @property
    def noted(self) -> str:
        """`` (why)`` where the case's fastest mode sets the step."""
        return f" ({self.why})" if self.why else ""

    @property
    def stiff(self) -> str:
        """What else helps where the case's fastest mode sets the step."""
        if not self.why:
            return ""
        return (
            ", or make the case less stiff (its fastest mode is far faster than the section's: "
            "e.g. a small load resistance, --set harvester.lam=..., or a strong coupling, "
            "harvester.kappa)"
        )

    def steps(self, duration: float) -> float:
        """The steps to cover ``duration``."""
        return duration * self.per_time

    def seconds(self, steps: float) -> float:
        """One core's seconds for ``steps``."""
        if self.method == "rk4":
            return steps * SECONDS["rk4 step"]
        return steps * SECONDS["SciPy step" if self.method.startswith("scipy") else "adaptive step"]


def _eigenvalues(case: Any, speed: float):
    """The eigenvalues of ``A(speed)``, or None where they cannot be told (a model without a
    state matrix, a speed that overflows): the run itself says why, in its own words."""
    import warnings

    import numpy as np

    from aeroharvest.analysis.linear.eigenvalues import eigenvalues

    try:
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            values = np.asarray(eigenvalues(case, speed))
    except Exception:  # an estimate never fails a command
        return None
    return values[np.isfinite(values)]


def _smallest_stable_step(case: Any, speed: float, method: str, typical: float):
    """The largest step the method's stability allows on the case's fastest mode at ``speed``,
    and that mode; None where the typical step is the smaller."""
    import numpy as np

    from aeroharvest.integrators.step_stability import largest_stable_step
    from aeroharvest.integrators.tableaus import TABLEAUS

    values = _eigenvalues(case, speed)
    if values is None:
        return None
    # below about 0.3/|lambda| every method's stability region holds: only faster modes matter
    values = values[np.abs(values) * typical > 0.25]
    tableau = TABLEAUS[method.removeprefix("scipy-")]
    best = None
    for value in values:
        # a growing or undamped mode limits the step as its decaying mirror image does
        mirrored = complex(-max(abs(value.real), 1e-9 * abs(value)), value.imag)
        step = largest_stable_step(tableau, mirrored)
        if step < typical and (best is None or step < best[0]):
            best = (step, value)
    return best


def step_rate(case: Any, speed: float, integrator: Any) -> Rate:
    """The steps per unit of time of a run of ``case`` at ``speed`` with ``integrator``, at least.

    RK4 takes ``1/dt``. An adaptive method takes at least ``1/h``, ``h`` the smaller of its
    typical step (:data:`TYPICAL_STEP`, scaled to the tolerance, and ``max_step``) and the largest
    step its stability function allows on the fastest mode of ``A(U)``: a stiff mode (a strong
    piezoelectric coupling, a fast electrical pole) keeps an explicit method's step below that
    however smooth the motion, and the step-size control follows it (measured on the seed case
    with ``kappa = 1``: RKF45 0.38/|lambda| against 0.41 allowed, Tsit5 0.81 against 0.83).
    """
    from aeroharvest.integrators.settings import DEFAULT_RTOL
    from aeroharvest.integrators.tableaus import TABLEAUS

    method = integrator.method
    if method == "rk4":
        return Rate(1.0 / integrator.dt, method)
    order = TABLEAUS[method.removeprefix("scipy-")].order
    typical = TYPICAL_STEP[method] * (integrator.rtol / DEFAULT_RTOL) ** (1.0 / (order + 1))
    if integrator.max_step is not None:
        typical = min(typical, integrator.max_step)
    fastest = _smallest_stable_step(case, speed, method, typical)
    if fastest is None:
        return Rate(1.0 / typical, method)
    step, value = fastest
    why = (
        f"the case's fastest mode, |lambda| = {abs(value):.3g}, keeps {method.upper()}'s step "
        f"below {step:.2g}"
    )
    return Rate(1.0 / step, method, why)
