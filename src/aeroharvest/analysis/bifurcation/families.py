"""One parameter of a case as a continuous axis: the speed, or any numeric case key.

Bifurcation analyses (Hopf points, branches of cycles, boundaries) move one parameter and need,
at each value, the vector field and the derivative of the linear part. The speed is the fast and
exact path (``A(U)`` is a quadratic polynomial in ``U``); any other numeric key of the case file
(``harvester.kappa``, ``stiffness.pitch.cubic``, ...) is set through
:func:`aeroharvest.model.keys.with_values`, at a fixed speed, and differentiated numerically.

A :class:`CaseFamily` is a case with one parameter free, as the continuation sees it: its fields and
the measures ``lco`` reports; a :class:`FieldFamily` is any one-parameter family of vector fields.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from aeroharvest.analysis.cycles.measures import CaseMoments, moment_measures
from aeroharvest.analysis.time.simulate import state_bounds
from aeroharvest.integrators import VectorField
from aeroharvest.model import AeroelasticSystem, Case
from aeroharvest.model.keys import NON_NUMERIC, SCHEMA, split_key, value_of, with_values
from aeroharvest.model.loads import speed_expansion
from aeroharvest.validation import ParameterError, check_range


@dataclass(frozen=True, eq=False)
class ParameterAxis:
    """``case`` with ``key`` free (``"speed"`` or ``"section.key"``), at ``speed`` if the key is
    not the speed."""

    case: Case
    key: str = "speed"
    speed: float | None = None
    _systems: dict = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        if self.key == "speed":
            if self.speed is not None:
                raise ParameterError(
                    "speed is the parameter here: do not also fix it", field="speed"
                )
            return
        section, name = split_key(self.key)
        if section not in SCHEMA or name not in SCHEMA[section] or self.key in NON_NUMERIC:
            raise ParameterError(
                f"parameter {self.key!r} is not a numeric case key; give speed or a key such as "
                "harvester.kappa, structure.delta or stiffness.pitch.cubic"
            )
        if self.speed is None:
            raise ParameterError(
                f"parameter {self.key!r} needs a fixed speed: only the speed is free by default",
                field="speed",
            )
        object.__setattr__(self, "speed", check_range("speed", self.speed, at_least=0.0))

    @property
    def is_speed(self) -> bool:
        """Whether the free parameter is the speed."""
        return self.key == "speed"

    @functools.cached_property
    def value(self) -> float:
        """The parameter's value in ``case``."""
        if self.is_speed:
            raise ParameterError("the speed has no value in a case: give it")
        return float(value_of(self.case, self.key))

    def case_at(self, value: float) -> Case:
        """The case with the parameter at ``value`` (the case itself for the speed)."""
        if self.is_speed:
            return self.case
        return with_values(self.case, {self.key: float(value)})

    def speed_at(self, value: float) -> float:
        """The speed of the system at ``value``."""
        if self.is_speed:
            return float(value)
        assert self.speed is not None  # a key other than the speed comes with its speed
        return float(self.speed)

    def system(self, value: float) -> AeroelasticSystem:
        """The assembled system at ``value`` (cached for a handful of values)."""
        if self.is_speed:
            key = None
        else:
            key = float(value)
        found = self._systems.get(key)
        if found is None:
            found = AeroelasticSystem(self.case_at(value))
            if len(self._systems) > 64:
                self._systems.clear()
            self._systems[key] = found
        return found

    @functools.cached_property
    def _speed_expansion(self):
        system = self.system(0.0)
        return system.state_matrix_coefficients(), system.terms

    def field(self, value: float) -> VectorField:
        """The vector field at ``value`` (for the speed, from ``A(U) = A0 + U A1 + U^2 A2``)."""
        if self.is_speed:
            (a0, a1, a2), terms = self._speed_expansion
            u = float(value)
            return VectorField(matrix=a0 + u * a1 + u * u * a2, terms=terms)
        return self.system(value).vector_field(self.speed_at(value))

    def state_matrix(self, value: float) -> np.ndarray:
        """``A`` at ``value``."""
        return self.system(value).state_matrix(self.speed_at(value))

    def matrix_derivative(self, value: float) -> np.ndarray:
        """``dA/dp`` at ``value``: exact for the speed, central differences for a case key."""
        if self.is_speed:
            (_, a1, a2), _ = self._speed_expansion
            return a1 + 2.0 * float(value) * a2
        step = 1e-6 * max(1.0, abs(float(value)))
        return (self.state_matrix(value + step) - self.state_matrix(value - step)) / (2 * step)

    def describe(self) -> str:
        """How the result names the parameter."""
        return "speed" if self.is_speed else f"{self.key} (at speed {self.speed:g})"


class CaseFamily:
    """A case with one parameter free (a :class:`ParameterAxis`): its fields, and the measures
    ``lco`` reports (amplitudes, Eq. (4) powers, energy balance: :class:`CaseMoments`)."""

    def __init__(self, axis: ParameterAxis, displacement_bound: float):
        self.axis = axis
        self.labels = axis.case.state_labels
        self.phase_index = self.labels.index("h")
        self.bounds = state_bounds(axis.case, displacement_bound)
        self.moments = CaseMoments(axis.case)
        self._speed_rows: tuple | None = None

    def field(self, value: float):
        return self.axis.field(value)

    def derivatives(self, value: float):
        return field_derivatives(self.field, value, self.axis.is_speed, self.axis)

    def load_rows(self, value: float) -> tuple[np.ndarray, np.ndarray]:
        """The aerodynamic load rows (:meth:`CaseMoments.load_rows`) at ``value``; for the
        speed, from their expansion in ``U`` (the loads are quadratic in it, as ``A(U)`` is),
        found once."""
        if not self.axis.is_speed:
            return self.moments.load_rows(self.axis.case_at(value), self.axis.speed_at(value))
        if self._speed_rows is None:
            case = self.axis.case
            self._speed_rows = tuple(
                speed_expansion(lambda u, k=k: self.moments.load_rows(case, u)[k]) for k in (0, 1)
            )
        u = float(value)
        p_rows, q_rows = ((c0 + u * c1 + u * u * c2) for c0, c1, c2 in self._speed_rows)
        return p_rows, q_rows

    def measure_moments(self, value, period, s_yy, s_fy, s_ff, highs, lows, y0, y_end):
        """The measures of the cycle at ``value`` from its mean moments."""
        case = self.axis.case_at(value)
        rows = self.load_rows(value)
        return self.moments.measures(case, rows, s_yy, s_fy, s_ff, highs, lows, y0, y_end)


@dataclass(frozen=True, eq=False)
class FieldFamily:
    """Any one-parameter family of vector fields (a normal form, say): ``fields(value)`` gives the
    field; points carry the amplitudes of the states named ``labels`` and no powers. The first
    cycle's phase is ``f(x_0)[phase_index] = 0``."""

    fields: Callable[[float], object]
    labels: tuple[str, ...]
    phase_index: int = 0

    @property
    def bounds(self) -> np.ndarray:
        return np.full(len(self.labels), np.inf)

    def field(self, value: float):
        return self.fields(value)

    def derivatives(self, value: float):
        return field_derivatives(self.field, value, False, None)

    def measure_moments(self, value, period, s_yy, s_fy, s_ff, highs, lows, y0, y_end):
        """Amplitudes only (a bare family has no powers)."""
        return moment_measures(self.labels, {}, float("nan"), 0.0, highs, lows, y0, y_end)


def field_derivatives(field_of, value: float, is_speed: bool, axis):
    """``dA/dp``, ``dg/dp`` of a family's field, and whether they give the parameter derivative
    exactly (False when the parameter moves a shape's parameters, e.g. a freeplay gap)."""
    if is_speed:
        return (
            axis.matrix_derivative(value),
            np.zeros((len(axis.system(value).terms), len(axis.case.state_labels))),
            True,
        )
    step = 1e-6 * max(1.0, abs(value))
    plus, minus = field_of(value + step), field_of(value - step)
    exact = np.array_equal(plus.parameters(), minus.parameters())
    return (
        (plus.matrix - minus.matrix) / (2 * step),
        (plus.vectors() - minus.vectors()) / (2 * step),
        exact,
    )
