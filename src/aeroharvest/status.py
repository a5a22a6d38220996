"""Every status an analysis reports, what it means, its exit code and what to try: one vocabulary.

Each family of analyses has one enumeration (:class:`FlutterStatus`, :class:`RunStatus`,
:class:`CycleStatus`, ...) whose members carry their exit class, their meaning and, where there is
something to try, a hint. The members are strings (``FlutterStatus.STABLE == "stable"``), so JSON,
NetCDF attributes and tests read the same values as before. The command line exits with the code of
the status's class, so a script can tell "the answer was found" from "there is none in the range
asked" from "no answer could be established"::

    0  ANSWER           the answer asked for was found and passed its check
    1  (internal error) an unexpected error inside aeroharvest (a traceback; please report it)
    2  USER_ERROR       a mistake in the input: an option, a case file, a value out of range
    3  NO_ANSWER        it ran, and the answer is that there is none in the range asked
    4  NOT_ESTABLISHED  it ran, but no answer could be established (did not settle or converge,
                        the numerics failed); the message says what to change

A new status is one member of its family's enumeration; a status string that no enumeration
knows counts as ``NOT_ESTABLISHED`` (never as an answer). Interrupted sweeps, and the branches,
marches, boundaries and searches stopped by a signal (status ``"interrupted"``, with what they
computed until then), exit with ``128 + signal`` (130 for Ctrl-C, 143 for SIGTERM), the shell's
convention.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from types import MappingProxyType

ANSWER = 0
INTERNAL_ERROR = 1
USER_ERROR = 2
NO_ANSWER = 3
NOT_ESTABLISHED = 4

#: What each exit code means, in the words of the help text.
CLASSES = MappingProxyType(
    {
        ANSWER: "the answer asked for was found and passed its check",
        NO_ANSWER: "it ran: there is no answer in the range asked",
        NOT_ESTABLISHED: "it ran, but no answer could be established (see the message)",
        USER_ERROR: "a mistake in the input (a one-line message on stderr)",
        INTERNAL_ERROR: "an unexpected error inside aeroharvest (please report it)",
    }
)


#: What an interrupted analysis's result is (the same for every family that can be interrupted).
_STOPPED = "stopped by a signal (Ctrl-C, SIGTERM) before its end: what was computed until then"


class Status(StrEnum):
    """A status: its string value, its exit ``code``, its ``meaning`` and a ``hint`` (what to try).

    The base of every family's enumeration; a member is the string it stands for.

    Parameters
    ----------
    value : str
        The status as results, JSON and NetCDF carry it.
    code : int
        The exit code of its class (:data:`ANSWER`, :data:`NO_ANSWER`, :data:`NOT_ESTABLISHED`).
    meaning : str
        What it means, in words.
    hint : str, optional
        What to change to get an answer, where there is something to change.

    Examples
    --------
    >>> from aeroharvest.status import FlutterStatus
    >>> FlutterStatus.STABLE == "stable", FlutterStatus.STABLE.code
    (True, 3)
    >>> FlutterStatus("stable").hint
    'raise flutter.max_speed to look further'
    """

    code: int
    meaning: str
    hint: str

    def __new__(cls, value: str, code: int, meaning: str, hint: str = ""):
        member = str.__new__(cls, value)
        member._value_ = value
        member.code = code
        member.meaning = meaning
        member.hint = hint
        return member

    def __repr__(self) -> str:
        # shown as the string it stands for, as results print it and scripts compare it
        return repr(self.value)

    @property
    def success(self) -> bool:
        """Whether the status is an answer (exit code 0).

        Returns
        -------
        bool
            True for the members of the ``ANSWER`` class.
        """
        return self.code == ANSWER


class FlutterStatus(Status):
    """Linear flutter (``flutter``)."""

    FLUTTER = "flutter", ANSWER, "a Hopf point was found and checked"
    STABLE = (
        "stable",
        NO_ANSWER,
        "no mode crosses to instability up to max_speed",
        "raise flutter.max_speed to look further",
    )
    UNSTABLE_AT_START = (
        "unstable-at-start",
        NO_ANSWER,
        "a mode is already unstable at the lowest speed scanned",
        "lower flutter.min_speed",
    )


class EigenvalueStatus(Status):
    """Eigenvalues against speed (``eigenvalues``)."""

    COMPUTED = "computed", ANSWER, "the eigenvalues were computed at every speed"


class FrequencyResponseStatus(Status):
    """The linear frequency response to a harmonic plunge force or base acceleration (``frf``)."""

    COMPUTED = "computed", ANSWER, "the response was computed at every frequency"
    UNSTABLE = (
        "unstable",
        NO_ANSWER,
        "the section is unstable at this speed: no steady forced response exists (the transfer "
        "function is computed all the same)",
        "lower the speed below the flutter speed",
    )


class LoadStatus(Status):
    """The load that maximises the harvested power (``load``)."""

    FOUND = "found", ANSWER, "the load of largest power was found inside the grid and checked"
    AT_BOUND = (
        "at-bound",
        NO_ANSWER,
        "the power is largest at an end of the grid of loads",
        "widen the range of loads past that end",
    )
    NO_POWER = (
        "no-power",
        NO_ANSWER,
        "the motion decays at every load: nothing is harvested",
        "raise the speed above the flutter speed, or give a [forcing]",
    )
    NOT_ESTABLISHED = (
        "not-established",
        NOT_ESTABLISHED,
        "the power near the best load could not be established",
        "see the points' statuses; refine the grid, or loosen load.tolerance",
    )


class RunStatus(Status):
    """One run in time (``simulate``, ``response``, and the runs of a search or a march)."""

    COMPLETED = "completed", ANSWER, "the run reached t_end"
    NON_FINITE = "non-finite", NOT_ESTABLISHED, "the state became non-finite"
    OUT_OF_BOUNDS = "out-of-bounds", NOT_ESTABLISHED, "a state passed its bound"
    MAX_STEPS = (
        "max-steps",
        NOT_ESTABLISHED,
        "the step limit was reached before t_end",
        "raise the integrator's max_steps or loosen its tolerance",
    )
    STEP_TOO_SMALL = (
        "step-too-small",
        NOT_ESTABLISHED,
        "the adaptive step fell below its minimum",
        "the problem is stiff or blows up: try another method or a lower speed",
    )
    INTERRUPTED = (
        "interrupted",
        NOT_ESTABLISHED,
        "a signal (SIGINT or SIGTERM) stopped the run; it is kept up to there",
        "run it again",
    )


class CycleStatus(Status):
    """A limit cycle at one speed (``lco``)."""

    LIMIT_CYCLE = "limit-cycle", ANSWER, "a cycle was closed (to shooting_tol)"
    DECAYING = "decaying", NO_ANSWER, "no cycle: the motion decays"
    UNBOUNDED = "unbounded", NO_ANSWER, "no cycle: the motion grows without bound"
    NOT_SETTLED = (
        "not-settled",
        NOT_ESTABLISHED,
        "the motion did not settle in max_time",
        "raise lco.max_time or loosen lco.settle_rtol",
    )
    NOT_CONVERGED = (
        "not-converged",
        NOT_ESTABLISHED,
        "shooting did not close the orbit to shooting_tol",
        "tighten the integrator's rtol or loosen lco.shooting_tol",
    )


class SearchStatus(Status):
    """The paper's nonlinear flutter search (``search``)."""

    FOUND = "found", ANSWER, "the criterion of Eq. (5) held; its speed was bracketed"
    NOT_FOUND = (
        "not-found",
        NO_ANSWER,
        "the criterion never held up to max_speed",
        "raise search.max_speed",
    )
    FIRED_AT_START = (
        "fired-at-start",
        NO_ANSWER,
        "the criterion already held at start_speed",
        "lower search.start_speed or search.tolerance, or raise search.t_end",
    )
    RUNS_FAILED = (
        "runs-failed",
        NOT_ESTABLISHED,
        "no run of the search gave the criterion (every one failed: see the message)",
    )
    INTERRUPTED = (
        "interrupted",
        NOT_ESTABLISHED,
        _STOPPED,
        "run it again",
    )


class HopfStatus(Status):
    """A Hopf point and its type (``hopf``)."""

    FOUND = "found", ANSWER, "a Hopf point was found and classified"
    NOT_FOUND = (
        "not-found",
        NO_ANSWER,
        "no oscillatory mode crosses the imaginary axis in the range",
        "widen the range (or raise flutter.max_speed)",
    )
    UNSTABLE_AT_START = (
        "unstable-at-start",
        NO_ANSWER,
        "a mode is already unstable at the lowest speed scanned",
        "lower flutter.min_speed",
    )


class BranchStatus(Status):
    """A branch of limit cycles (``branch``): why it ended."""

    REACHED = "reached", ANSWER, "the branch reached its end value"
    REACHED_BIFURCATION = (
        "reached-bifurcation",
        ANSWER,
        "the branch ended at its first bifurcation of the type asked for (until)",
    )
    MAX_POINTS = (
        "max-points",
        NOT_ESTABLISHED,
        "the branch has max_points points before its end",
        "raise max_points",
    )
    DIVERGED = "diverged", NO_ANSWER, "the branch passed the static divergence speed"
    RETURNED_TO_EQUILIBRIUM = (
        "returned-to-equilibrium",
        NO_ANSWER,
        "the cycles shrank onto the equilibrium before the end value (a Hopf point, a gap)",
    )
    STEP_TOO_SMALL = (
        "step-too-small",
        NOT_ESTABLISHED,
        "the arclength step fell below its minimum",
        "lower continuation.min_step or continuation.tolerance",
    )
    UNBOUNDED = "unbounded", NO_ANSWER, "the cycles grew past the displacement bound"
    EDGE_OF_RANGE = (
        "edge-of-range",
        NO_ANSWER,
        "the branch reached the edge of the parameter's valid range (harvester.kappa >= 0, "
        "harvester.lam > 0, ...) before its end value",
    )
    UNREACHABLE = (
        "unreachable",
        NO_ANSWER,
        "the end value lies on the side of the Hopf point without cycles, and the branch ended "
        "without turning back to it",
        "give an end value on the side where the cycles branch off, or start from a cycle found "
        "by lco",
    )
    INACCURATE = (
        "inaccurate",
        NOT_ESTABLISHED,
        "the next cycle failed its own accuracy check (its trivial Floquet multiplier left 1)",
        "see the message: finer shooting (continuation.segments) where the integration is the "
        "limit",
    )
    NOT_CONVERGED = (
        "not-converged",
        NOT_ESTABLISHED,
        "the first cycle of the branch did not converge",
        "lower continuation.start_offset, or start from a cycle found by lco",
    )
    INTERRUPTED = (
        "interrupted",
        NOT_ESTABLISHED,
        _STOPPED,
        "run it again",
    )


class BoundaryStatus(Status):
    """The Hopf boundary against a second parameter (``boundary``)."""

    TRACED = "traced", ANSWER, "a Hopf point was found at every value of the second parameter"
    INCOMPLETE = (
        "incomplete",
        NO_ANSWER,
        "at some values of the second parameter there is no Hopf point in the range searched",
        "widen the range of the first parameter",
    )
    NOT_FOUND = (
        "not-found",
        NO_ANSWER,
        "there is no Hopf point at any value of the second parameter",
        "widen the range of the first parameter",
    )
    INTERRUPTED = (
        "interrupted",
        NOT_ESTABLISHED,
        _STOPPED,
        "run it again",
    )


class MarchStatus(Status):
    """Hysteresis by a march up and down in speed (``march``)."""

    SWEPT = (
        "swept",
        ANSWER,
        "every run of the march up and down completed or passed the displacement bound",
    )
    RUNS_FAILED = (
        "runs-failed",
        NOT_ESTABLISHED,
        "a run of the march failed numerically (see its status)",
        "lower the step (march dt) or the highest speed",
    )
    INTERRUPTED = (
        "interrupted",
        NOT_ESTABLISHED,
        _STOPPED,
        "run it again",
    )


class SweepStatus(Status):
    """A point of a sweep whose evaluation failed (``sweep``)."""

    ERROR = "error", NOT_ESTABLISHED, "the point's evaluation raised an error"


#: Every family's enumeration, with the analyses (command names) that report its members.
FAMILIES: MappingProxyType[type[Status], tuple[str, ...]] = MappingProxyType(
    {
        FlutterStatus: ("flutter",),
        EigenvalueStatus: ("eigenvalues",),
        FrequencyResponseStatus: ("frf",),
        LoadStatus: ("load",),
        RunStatus: ("simulate", "response"),
        CycleStatus: ("lco",),
        SearchStatus: ("search",),
        HopfStatus: ("hopf",),
        BranchStatus: ("branch",),
        BoundaryStatus: ("boundary",),
        MarchStatus: ("march",),
        SweepStatus: ("sweep",),
    }
)


@dataclass(frozen=True)
class StatusRow:
    """One status string: the analyses that report it, its exit code and what it means."""

    name: str
    analyses: tuple[str, ...]
    code: int
    meaning: str


def _table() -> MappingProxyType:
    rows: dict[str, StatusRow] = {}
    for family, analyses in FAMILIES.items():
        for member in family:
            seen = rows.get(member.value)
            if seen is None:
                rows[member.value] = StatusRow(member.value, analyses, member.code, member.meaning)
                continue
            if seen.code != member.code:  # one string, one class: a script reads the string
                raise AssertionError(f"status {member.value!r} has two exit classes")
            rows[member.value] = StatusRow(
                seen.name, seen.analyses + analyses, seen.code, seen.meaning
            )
    return MappingProxyType(rows)


#: Every status string, with the analyses that report it, its exit code and its meaning.
STATUSES = _table()

# The members by their old module-level names (each the string it always was).
FLUTTER = FlutterStatus.FLUTTER
STABLE = FlutterStatus.STABLE
UNSTABLE_AT_START = FlutterStatus.UNSTABLE_AT_START
COMPLETED = RunStatus.COMPLETED
NON_FINITE = RunStatus.NON_FINITE
OUT_OF_BOUNDS = RunStatus.OUT_OF_BOUNDS
MAX_STEPS = RunStatus.MAX_STEPS
STEP_TOO_SMALL = RunStatus.STEP_TOO_SMALL
LIMIT_CYCLE = CycleStatus.LIMIT_CYCLE
DECAYING = CycleStatus.DECAYING
UNBOUNDED = CycleStatus.UNBOUNDED
NOT_SETTLED = CycleStatus.NOT_SETTLED
NOT_CONVERGED = CycleStatus.NOT_CONVERGED
FOUND = SearchStatus.FOUND
NOT_FOUND = SearchStatus.NOT_FOUND
FIRED_AT_START = SearchStatus.FIRED_AT_START
RUNS_FAILED = SearchStatus.RUNS_FAILED
REACHED = BranchStatus.REACHED
MAX_POINTS = BranchStatus.MAX_POINTS
DIVERGED = BranchStatus.DIVERGED
RETURNED_TO_EQUILIBRIUM = BranchStatus.RETURNED_TO_EQUILIBRIUM
ERROR = SweepStatus.ERROR


def exit_code(status: str) -> int:
    """The exit code of ``status``.

    Parameters
    ----------
    status : str
        A member of a family's enumeration, or its string.

    Returns
    -------
    int
        Its class's code; a string no enumeration knows is :data:`NOT_ESTABLISHED`, never 0.
    """
    if isinstance(status, Status):
        return status.code
    row = STATUSES.get(status)
    return NOT_ESTABLISHED if row is None else row.code


def interrupted_exit_code(signal_number: int) -> int:
    """``128 + signal``: 130 after Ctrl-C (SIGINT), 143 after SIGTERM."""
    return 128 + int(signal_number)


def describe(width: int = 96) -> str:
    """The exit codes and the statuses of each, as plain text (the CLI's help epilog)."""
    import textwrap

    lines = []
    for code, meaning in CLASSES.items():
        lines.append(f"{code}  {meaning}")
        names = [s.name for s in STATUSES.values() if s.code == code]
        if names:
            lines += textwrap.wrap(
                ", ".join(names),
                width,
                initial_indent="     ",
                subsequent_indent="     ",
                break_on_hyphens=False,
            )
    lines += [
        "130, 143  stopped by Ctrl-C or SIGTERM: a sweep keeps its finished points (rerun it);",
        "          a branch, march, boundary or search prints and writes what it computed",
        "141       the reader of the output went away (a closed pipe)",
        "74        the output could not be written (a full disk, a closed stdout)",
    ]
    return "\n".join(lines)
