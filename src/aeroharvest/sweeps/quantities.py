"""What a sweep can evaluate at its points: one registered :class:`Quantity` each.

A quantity holds everything a sweep needs to know of it: its settings class, its default batch
size, the variables it writes for a case, how it evaluates one point (an analysis and its row, the
dictionary of scalars of the result) and, where there is one, the vectorised batch that evaluates
many points together, and whether its batches run in this process (a batch kernel that uses every
core itself). A batch that fails is computed again one point at a time, so that a failing point is
recorded with its reason and the others are computed; a point that fails records ``status`` and
``message`` and the sweep goes on.

Quantities: ``"flutter"`` (linear flutter, :func:`linear_flutter_batch`), ``"search"`` (the
paper's search, :func:`nonlinear_flutter_search_batch` with RK4), ``"lco"`` (limit cycles, one
point at a time) and ``"response"`` (windowed responses, :func:`response_batch`). A new quantity
is one more :class:`Quantity` passed to :func:`register`.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from aeroharvest.analysis.cycles import limit_cycle as cycles
from aeroharvest.analysis.linear import common as linear_common
from aeroharvest.analysis.linear import dispatch as linear
from aeroharvest.analysis.time import response, search
from aeroharvest.integrators import IntegratorSettings
from aeroharvest.model import Case
from aeroharvest.status import SweepStatus
from aeroharvest.sweeps.executors import reraise_interruption
from aeroharvest.validation import ParameterError, check_choice

log = logging.getLogger("aeroharvest.sweeps")

#: One point's result: scalars by variable name, with ``status`` and ``message``.
Row = dict[str, Any]


def error_row(exc: BaseException) -> Row:
    """The row of a point whose evaluation raised ``exc``."""
    return {"status": SweepStatus.ERROR, "message": f"{type(exc).__name__}: {exc}"}


def _never(settings: Any) -> bool:
    return False


def _always(settings: Any) -> bool:
    return True


def _no_variables(settings: Any) -> list[str]:
    return []


@dataclass(frozen=True, kw_only=True)
class Quantity:
    """A quantity a sweep evaluates, and everything the sweep needs to know of it.

    Parameters
    ----------
    name : str
        Its name (``quantity=`` of :func:`~aeroharvest.sweeps.sweep`).
    settings_class : type
        The dataclass of its settings (built from the sweep's flat keyword settings).
    batch_size : int
        Points per task by default: enough work to pay for a task's overhead.
    needs_speed : bool
        Whether ``speed`` must be among the varied keys (else it may not be one).
    variables : callable
        ``variables(case)``: the names of the variables it writes for points of ``case``.
    analysis : callable
        ``analysis(case, settings, speed)``: the result at one point.
    row : callable
        ``row(result)``: the scalars of a result, with ``status`` and ``message``.
    batch : callable, optional
        ``batch(cases, speeds, settings)``: the results of many points at once, in order.
    batched : callable, optional
        ``batched(settings)``: whether :attr:`batch` applies with these settings.
    in_process : callable, optional
        ``in_process(settings)``: whether batches run in this process (a kernel that uses every
        core itself) rather than on worker processes.
    optional_variables : callable, optional
        ``optional_variables(settings)``: variables written only with some settings.
    """

    name: str
    settings_class: type
    batch_size: int
    needs_speed: bool
    variables: Callable[[Case], list[str]]
    analysis: Callable[[Case, Any, float | None], Any]
    row: Callable[[Any], Row]
    batch: Callable[[list[Case], list[float | None], Any], Sequence[Any]] | None = None
    batched: Callable[[Any], bool] = _always
    in_process: Callable[[Any], bool] = _never
    optional_variables: Callable[[Any], list[str]] = _no_variables

    def setting_names(self) -> tuple[str, ...]:
        """The settings it accepts: the fields of its settings class, and the integrator's
        options (``method``, ``dt``, ``rtol``...) where it has an integrator."""
        names = tuple(f.name for f in dataclasses.fields(self.settings_class))
        if "integrator" in names:
            names = tuple(n for n in names if n != "integrator") + IntegratorSettings.option_names()
        return names

    def settings(self, settings: Mapping | None) -> Any:
        """Its settings object from flat keyword settings (integrator options, e.g. ``method``
        or ``rtol``, go into its ``integrator``)."""
        kind = self.settings_class
        given = dict(settings or {})
        integrator_keys = IntegratorSettings.option_names()
        allowed = self.setting_names()
        for key in given:
            if key not in allowed:
                raise ParameterError(
                    f"setting {key!r} is not a setting of quantity {self.name!r}; allowed are "
                    f"{', '.join(allowed)}"
                )
        if "integrator" in {f.name for f in dataclasses.fields(kind)}:
            options = {k: given.pop(k) for k in list(given) if k in integrator_keys}
            if options:
                given["integrator"] = IntegratorSettings.from_options(kind().integrator, **options)
        try:
            return kind(**given)
        except TypeError as exc:
            raise ParameterError(f"settings for quantity {self.name!r}: {exc}") from None

    def point(self, case: Case, settings: Any, speed: float | None) -> Row:
        """One point as its row (an exception is the caller's to record)."""
        return self.row(self.analysis(case, settings, speed))

    def evaluate(
        self, cases: Mapping[int, Case], speeds: Mapping[int, float | None], settings: Any
    ) -> dict[int, Row]:
        """The rows of the points ``cases`` (by index), failures recorded as rows.

        The batch, where there is one, first; if it fails, one point at a time (the log says why).
        """
        if self.batch is not None and cases and self.batched(settings):
            try:
                found = self.batch(list(cases.values()), [speeds[f] for f in cases], settings)
                return {flat: self.row(result) for flat, result in zip(cases, found, strict=True)}
            except Exception as exc:  # noqa: BLE001 - one point at a time, to isolate failures
                reraise_interruption(exc)
                log.warning(
                    "%s batch failed (%s: %s); one point at a time",
                    self.name,
                    type(exc).__name__,
                    exc,
                )
        rows: dict[int, Row] = {}
        for flat, case in cases.items():
            try:
                rows[flat] = self.point(case, settings, speeds[flat])
            except Exception as exc:  # a failing point is recorded, not fatal
                reraise_interruption(exc)
                rows[flat] = error_row(exc)
        return rows


#: The quantities by name, in the order they were registered.
REGISTRY: dict[str, Quantity] = {}


def register(quantity: Quantity) -> Quantity:
    """Make ``quantity`` one that sweeps evaluate (by its name); returns it."""
    REGISTRY[quantity.name] = quantity
    return quantity


def quantity_named(name: object) -> Quantity:
    """The registered quantity ``name``.

    Raises
    ------
    ParameterError
        If no quantity has that name (naming those that exist).
    """
    return REGISTRY[check_choice("quantity", name, tuple(REGISTRY))]


def setting_names(quantity: str) -> tuple[str, ...]:
    """The settings a sweep of ``quantity`` accepts: the fields of its settings class, and the
    integrator's options (``method``, ``dt``, ``rtol``...) where it has an integrator."""
    return quantity_named(quantity).setting_names()


def evaluate_point(case: Case, quantity: str, settings: Any, speed: float | None) -> Row:
    """One point of a sweep as a flat dictionary of scalars plus ``status`` and ``message``."""
    return quantity_named(quantity).point(case, settings, speed)


def _powers(case: Case) -> list[str]:
    return ["P_h", "P_alpha"] + (["P_e"] if case.harvester is not None else [])


# --- flutter -------------------------------------------------------------------------------------


def _flutter_row(result: Any) -> Row:
    row = {
        "flutter_speed": result.speed,
        "flutter_frequency": result.frequency,
        "divergence_speed": result.divergence_speed,
        "status": result.status,
        "message": result.message,
    }
    if result.settings.compare_theodorsen:
        row["exact_theodorsen_speed"] = result.exact_theodorsen_speed
    return row


register(
    Quantity(
        name="flutter",
        settings_class=linear_common.FlutterSettings,
        batch_size=512,
        needs_speed=False,
        variables=lambda case: ["flutter_speed", "flutter_frequency", "divergence_speed"],
        analysis=lambda case, settings, speed: linear.linear_flutter(case, settings),
        row=_flutter_row,
        batch=lambda cases, speeds, settings: linear.linear_flutter_batch(cases, settings),
        optional_variables=lambda settings: (
            ["exact_theodorsen_speed"] if settings.compare_theodorsen else []
        ),
    )
)


# --- search --------------------------------------------------------------------------------------


def _search_row(result: Any) -> Row:
    return {
        "nonlinear_flutter_speed": result.speed,
        "hopf_speed": result.hopf_speed,
        "status": result.status,
        "message": result.message,
    }


def _search_on_batch_kernel(settings: Any) -> bool:
    """The search of a batch runs in lock-step on the batch RK4 kernel (every core) with RK4."""
    return bool(settings.integrator.method == "rk4")


register(
    Quantity(
        name="search",
        settings_class=search.SearchSettings,
        batch_size=256,
        needs_speed=False,
        variables=lambda case: ["nonlinear_flutter_speed", "hopf_speed"],
        analysis=lambda case, settings, speed: search.nonlinear_flutter_search(case, settings),
        row=_search_row,
        batch=lambda cases, speeds, settings: search.nonlinear_flutter_search_batch(
            cases, settings
        ),
        batched=_search_on_batch_kernel,
        in_process=_search_on_batch_kernel,
    )
)


# --- lco -----------------------------------------------------------------------------------------


def _cycle_variables(case: Case) -> list[str]:
    names = ["period"] + [f"amplitude_{label}" for label in case.state_labels]
    return names + _powers(case) + ["energy_residual", "return_residual", "growth_rate"]


def _cycle_row(result: Any) -> Row:
    row = {
        "period": result.period,
        "energy_residual": result.energy_residual,
        "return_residual": result.return_residual,
        "growth_rate": result.growth_rate,
        "status": result.status,
        "message": result.message,
    }
    for label in result.case.state_labels:
        row[f"amplitude_{label}"] = result.amplitude.get(label)
    for name in ("P_h", "P_alpha", "P_e"):
        row[name] = result.power.get(name)
    return row


def _cycle(case: Case, settings: Any, speed: float | None) -> Any:
    if speed is None:
        raise ParameterError("quantity 'lco' needs a speed at every point")
    return cycles.limit_cycle(case, speed=speed, settings=settings)


register(
    Quantity(
        name="lco",
        settings_class=cycles.CycleSettings,
        batch_size=8,
        needs_speed=True,
        variables=_cycle_variables,
        analysis=_cycle,
        row=_cycle_row,
    )
)


# --- response ------------------------------------------------------------------------------------


def _response_variables(case: Case) -> list[str]:
    # max |y| over the window, not half the peak-to-peak of a cycle (lco's amplitude_*)
    return [f"max_abs_{label}" for label in case.state_labels] + _powers(case)


def _responses(cases: list[Case], speeds: list[float | None], settings: Any) -> list[Row]:
    if any(speed is None for speed in speeds):
        raise ParameterError("quantity 'response' needs a speed at every point")
    return response.response_batch(cases, [float(s) for s in speeds if s is not None], settings)


def _row_itself(row: Any) -> Row:
    return dict(row)


register(
    Quantity(
        name="response",
        settings_class=response.ResponseSettings,
        batch_size=1024,
        needs_speed=True,
        variables=_response_variables,
        analysis=lambda case, settings, speed: _responses([case], [speed], settings)[0],
        row=_row_itself,
        batch=_responses,
        # the response kernel runs on all cores itself: one process is enough
        in_process=_always,
    )
)

#: The names of the quantities defined here, in order (:func:`quantity_named` reads
#: :data:`REGISTRY` itself, so a quantity registered later is known to sweeps too).
QUANTITIES = tuple(REGISTRY)
#: Points per task by default, by quantity defined here.
DEFAULT_BATCH = {name: quantity.batch_size for name, quantity in REGISTRY.items()}
