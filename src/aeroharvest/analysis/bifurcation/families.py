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
from aeroharvest.model.keys import (
    NON_NUMERIC,
    SCHEMA,
    numeric_keys,
    split_key,
    value_of,
    with_values,
)
from aeroharvest.model.loads import speed_expansion
from aeroharvest.validation import ParameterError, check_range

#: The sections whose keys enter the linearisation at the equilibrium, ``A``: they can move a
#: Hopf point, so they are the parameters of ``hopf`` (and of the boundary's Hopf point).
LINEAR_SECTIONS = ("structure", "aero", "harvester")
#: The sections whose keys change the cycles but not ``A`` (the nonlinear stiffness): a branch
#: of cycles can be continued in them, and the boundary traces ``l1`` against them, but they
#: cannot move a Hopf point.
NONLINEAR_SECTIONS = ("stiffness.plunge", "stiffness.pitch")
#: Numeric keys that are no continuous parameter: the number of Peters' inflow states.
DISCRETE = ("aero.states",)
#: Which keys each analysis takes as its parameter (besides the speed): ``"hopf"`` (a Hopf
#: point's, the linear sections), ``"continuation"`` (a branch's) and ``"boundary"`` (the
#: boundary's second parameter), the nonlinear stiffness too.
ROLES = ("hopf", "continuation", "boundary")


def parameter_keys(role: str = "hopf") -> tuple[str, ...]:
    """The case keys an analysis takes as its parameter (:data:`ROLES`).

    Parameters
    ----------
    role : str, optional
        ``"hopf"``: the keys of the structure, the aerodynamics and the harvester, which enter
        the linearisation; ``"continuation"`` and ``"boundary"``: those and the nonlinear
        stiffness's. Never the initial conditions, the name or a discrete key.

    Returns
    -------
    tuple of str
        The keys, in schema order.
    """
    sections = LINEAR_SECTIONS + (() if role == "hopf" else NONLINEAR_SECTIONS)
    return tuple(
        key for key in numeric_keys() if split_key(key)[0] in sections and key not in DISCRETE
    )


def check_parameter(key: object, role: str = "hopf") -> str:
    """``key`` if it can be the parameter of ``role`` (:func:`parameter_keys`), else a
    :class:`ParameterError` in one line that says why and names the keys allowed."""
    allowed = parameter_keys(role)
    if isinstance(key, str) and key.strip() in allowed:
        return key.strip()
    text = key.strip() if isinstance(key, str) else key
    section, name = split_key(text) if isinstance(text, str) else ("", "")
    if section == "initial":
        why = "an initial condition does not enter the equations, only the start of a run"
    elif section in NONLINEAR_SECTIONS and name in SCHEMA[section]:
        why = (
            "the nonlinear stiffness does not enter the linearisation, so it cannot move a Hopf "
            "point (continue a branch in it from a cycle found by lco, or trace l1 against it "
            "with the boundary)"
        )
    elif text in DISCRETE:
        why = "it is a whole number (of inflow states), not a continuous parameter"
    elif section in SCHEMA and name in SCHEMA[section] and text not in NON_NUMERIC:
        why = "it cannot be a parameter here"
    else:
        why = "it is not a numeric case key"
    kind = "a Hopf parameter" if role == "hopf" else f"a {role} parameter"
    speed = "" if role == "boundary" else "speed, "  # the boundary's first parameter is the speed
    raise ParameterError(
        f"parameter {text!r} cannot be {kind}: {why}; allowed are {speed}{', '.join(allowed)}",
        field="parameter",
        value=key,
        allowed=allowed,
    )


@dataclass(frozen=True, eq=False)
class ParameterAxis:
    """``case`` with ``key`` free (``"speed"`` or ``"section.key"``), at ``speed`` if the key is
    not the speed; ``role`` (:data:`ROLES`) says which keys may be free
    (:func:`parameter_keys`)."""

    case: Case
    key: str = "speed"
    speed: float | None = None
    role: str = "hopf"
    _systems: dict = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        if self.key == "speed":
            if self.speed is not None:
                raise ParameterError(
                    "speed is the parameter here: do not also fix it", field="speed"
                )
            return
        # only a key that can move what the analysis follows (check_parameter says why not)
        object.__setattr__(self, "key", check_parameter(self.key, self.role))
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

    @functools.cached_property
    def unit(self) -> float:
        """The parameter's own magnitude, where a difference step needs one: its value in the
        case, at most 1 (1 for the speed, or where the case has it at 0). A step of ``1e-6``
        in ``harvester.kappa`` (about ``5e-6``) or ``harvester.eta`` (about ``4e-9``) would be
        no difference step at all, and would leave the key's valid range."""
        if self.is_speed:
            return 1.0
        value = abs(float(self.value))
        return min(value, 1.0) if value > 0 else 1.0

    def admits(self, value: float) -> str | None:
        """None where ``value`` is a valid value of the parameter, else why not: the case's own
        validation (``harvester.kappa >= 0``, ``harvester.lam > 0``, ...), the speed ``>= 0``."""
        if not np.isfinite(value):
            return f"{self.key} = {value!r} is not a finite number"
        if self.is_speed:
            return None if value >= 0 else f"speed = {value:.8g} is negative"
        try:
            self.case_at(value)
        except ParameterError as error:
            return str(error)
        return None

    def difference_values(self, value: float) -> tuple[float, float, float]:
        """The two values a difference quotient in the parameter takes at ``value``, and their
        distance: central, ``1e-6 max(|value|, unit)`` either side, or one-sided where a side
        leaves the valid range (at ``harvester.kappa = 0``, say)."""
        step = 1e-6 * max(self.unit, abs(float(value)))
        plus, minus = value + step, value - step
        if self.admits(minus) is not None:
            return plus, value, step
        if self.admits(plus) is not None:
            return value, minus, step
        return plus, minus, 2 * step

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
        plus, minus, width = self.difference_values(float(value))
        return (self.state_matrix(plus) - self.state_matrix(minus)) / width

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

    def admits(self, value: float) -> str | None:
        """None where the parameter may take ``value``, else why not
        (:meth:`ParameterAxis.admits`)."""
        return self.axis.admits(value)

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

    def admits(self, value: float) -> str | None:
        """A bare family takes every finite value."""
        return None if np.isfinite(value) else f"{value!r} is not a finite number"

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
    if axis is None:
        step = 1e-6 * max(1.0, abs(value))
        high, low, width = value + step, value - step, 2 * step
    else:  # a case key: a step of its own size, inside its valid range
        high, low, width = axis.difference_values(value)
    plus, minus = field_of(high), field_of(low)
    exact = np.array_equal(plus.parameters(), minus.parameters())
    return (
        (plus.matrix - minus.matrix) / width,
        (plus.vectors() - minus.vectors()) / width,
        exact,
    )
