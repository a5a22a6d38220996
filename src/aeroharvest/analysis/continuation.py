"""Branches of limit cycles: pseudo-arclength continuation with stability and bifurcations.

A cycle of period ``T`` at parameter ``p`` is found by **multiple shooting**: the period is cut into
``m`` segments whose starts ``x_0 .. x_{m-1}`` are unknowns, with

    x_{i+1} - Phi(x_i, T/m; p) = 0   (i = 0 .. m-1, x_m = x_0),
    sum_i f(x_i^ref) . (x_i - x_i^ref) = 0                  (phase, against the last point),
    tau . (X - X^ref) - ds = 0                               (pseudo-arclength),

for ``X = (x_0, .., x_{m-1}, T, p)`` (scaled). ``Phi`` is a fixed number of steps of a Runge-Kutta
tableau on the compiled kernels, and its derivative comes from the same steps applied to the
variational equations (:func:`aeroharvest.integrators.driver.flow`): the exact derivative of the
discrete map, so Newton's method converges quadratically. Multiple shooting, not orthogonal
collocation: the kernels the rest of the package is verified on do the work (one description of
the vector field, freeplay switches located), a handful of states needs no sparse linear algebra,
and splitting the period keeps the problem well conditioned for the moderately unstable cycles of
a subcritical branch. The monodromy matrix is the product of the segments' derivatives; its
eigenvalues are the **Floquet multipliers** (one of them 1, along the orbit), hence stability.

Along the branch: the step size adapts to Newton's iterations; a **fold** of cycles (saddle-node)
is where the parameter's component of the tangent changes sign, a **period doubling** where a real
multiplier crosses -1, a **torus** (Neimark-Sacker) point where a complex pair crosses the unit
circle; each is located by the Illinois method on its test function between the two points that
bracket it, and so are the user's points (``at``, AUTO's user points). Each point carries the
period, the half peak-to-peak amplitudes and the Eq. (4) powers measured as ``lco`` measures them
(:func:`aeroharvest.analysis.limit_cycle.cycle_measures`).

The branch starts at a Hopf point (the predicted small cycle of :mod:`~aeroharvest.analysis.hopf`)
or from a cycle found by :func:`~aeroharvest.analysis.limit_cycle.limit_cycle`.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from types import MappingProxyType

import numpy as np

from aeroharvest import _display
from aeroharvest.analysis import multiple_shooting
from aeroharvest.analysis.hopf import HopfPoint, hopf, hopf_of_flutter
from aeroharvest.analysis.limit_cycle import LimitCycle
from aeroharvest.analysis.parameters import ParameterAxis
from aeroharvest.analysis.simulate import state_bounds
from aeroharvest.integrators import codegen
from aeroharvest.integrators.driver import flow
from aeroharvest.integrators.tableaus import TABLEAUS
from aeroharvest.model import Case
from aeroharvest.model.loads import speed_expansion
from aeroharvest.validation import ParameterError, check_choice, check_range

BIFURCATIONS = ("fold", "period-doubling", "torus")
STATUSES = (
    "reached",
    "max-points",
    "diverged",
    "returned-to-equilibrium",
    "step-too-small",
    "unbounded",
)


@dataclass(frozen=True, kw_only=True)
class ContinuationSettings:
    """Settings of :func:`continue_cycles`.

    Parameters
    ----------
    segments, steps_per_segment, tableau : int, int, str
        Multiple shooting: segments per period and fixed steps of ``tableau`` in each. The
        default, Tsitouras 5(4) with 60 steps (240 per period), gives the seed case's branch to
        the same accuracy as RK4 with 250 (periods, amplitudes and powers within 1e-8 of a
        DOP853 reference with 400 steps, where Newton's tolerance sets the difference) at
        fewer evaluations of the field; with freeplay the order falls at the gap's edges (1e-8
        on Lee, Price & Wong's freeplay section against RK4's 3e-10): raise the steps there.
    step, min_step, max_step : float
        Arclength step (in the scaled unknowns): the first, and its bounds.
    tolerance, max_iterations : float, int
        Newton's method: largest scaled residual, and iterations before a step is halved.
    start_offset : float, optional
        From a Hopf point, the first cycle is at ``p_H + start_offset max(|p_H|, 1)`` on the side
        where cycles exist.
    locate_tolerance : float, optional
        Bifurcations and user points are located to this width of arclength (relative).
    steps_per_cycle : int, optional
        Adaptive steps per period, at least, when a point's amplitudes and powers are measured.
    displacement_bound : float, optional
        A cycle whose ``|h|`` or ``|alpha|`` passes this ends the branch (unbounded).
    parameter_scale : float or None, optional
        The parameter's unit in the arclength (default: its value at the start, at least 1e-3):
        set it where the start is near zero but the branch spans much more.

    Raises
    ------
    ParameterError
        If a setting is out of range.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> settings = ah.ContinuationSettings(segments=4, max_step=0.1)
    >>> branch = ah.continue_cycles("seed-quasi-steady", stop=2.05, settings=settings)
    >>> branch.status
    'reached'
    """

    segments: int = 4
    steps_per_segment: int = 60
    tableau: str = "tsit5"
    step: float = 0.02
    min_step: float = 1e-8
    max_step: float = 0.2
    tolerance: float = 1e-10
    max_iterations: int = 8
    start_offset: float = 1e-3
    locate_tolerance: float = 1e-10
    steps_per_cycle: int = 512
    displacement_bound: float = 1e3
    parameter_scale: float | None = None

    def __post_init__(self) -> None:
        if self.parameter_scale is not None:
            check_range("continuation.parameter_scale", self.parameter_scale, above=0.0)
        for name in ("segments", "steps_per_segment", "max_iterations", "steps_per_cycle"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ParameterError(f"continuation.{name} = {value!r}: a whole number >= 1")
        check_choice("continuation.tableau", self.tableau, tuple(TABLEAUS))
        check_range("continuation.step", self.step, above=0.0)
        check_range("continuation.min_step", self.min_step, above=0.0, below=self.step)
        check_range("continuation.max_step", self.max_step, at_least=self.step)
        check_range("continuation.tolerance", self.tolerance, above=0.0, below=1e-3)
        check_range("continuation.start_offset", self.start_offset, above=0.0, below=0.5)
        check_range("continuation.locate_tolerance", self.locate_tolerance, above=0.0, below=1e-2)
        check_range("continuation.displacement_bound", self.displacement_bound, above=0.0)


@dataclass(frozen=True, kw_only=True, eq=False)
class BranchPoint:
    """One cycle of a branch: parameter ``value``, ``period``, the shooting states ``states``
    (``(segments, n)``, the first the cycle's start), Floquet ``multipliers`` (the trivial one
    first), ``stable``, ``max_multiplier`` (largest non-trivial modulus), the measures of
    ``lco`` (``amplitude``, ``power``, ``energy_residual``, ``return_residual``) and ``label``
    (``""``, ``"user"``, ``"end"`` or a bifurcation's type)."""

    value: float
    period: float
    states: np.ndarray
    multipliers: np.ndarray
    stable: bool
    max_multiplier: float
    amplitude: Mapping[str, float]
    power: Mapping[str, float]
    energy_residual: float | None
    return_residual: float
    label: str = ""

    def to_dict(self, parameter: str) -> dict:
        """Plain-data form; ``speed`` is the parameter's value (the issue's JSON)."""
        return {
            "speed": self.value,
            "parameter": parameter,
            "period": self.period,
            "amplitude": dict(self.amplitude),
            "power": dict(self.power),
            "stable": bool(self.stable),
            "max_multiplier": self.max_multiplier,
            "multipliers": [[float(z.real), float(z.imag)] for z in self.multipliers],
            "energy_residual": self.energy_residual,
            "return_residual": self.return_residual,
            "label": self.label,
        }


@dataclass(frozen=True, kw_only=True, eq=False)
class Bifurcation:
    """A bifurcation of cycles on the branch: ``type`` (``"fold"``, ``"period-doubling"`` or
    ``"torus"``), located where its test function vanishes, with the cycle there."""

    type: str
    point: BranchPoint

    def to_dict(self, parameter: str) -> dict:
        """Plain-data form (the issue's JSON: ``type``, ``speed``, ``amplitude``, ``period``)."""
        return {
            "type": self.type,
            "speed": self.point.value,
            "parameter": parameter,
            "amplitude": dict(self.point.amplitude),
            "period": self.point.period,
            "multipliers": [[float(z.real), float(z.imag)] for z in self.point.multipliers],
        }


@dataclass(frozen=True, kw_only=True, eq=False)
class CycleBranch:
    """A branch of limit cycles (see the module docstring).

    Parameters
    ----------
    case : Case
        The case.
    parameter : str
        ``"speed"`` or the case key continued in.
    speed : float or None
        The fixed speed when the parameter is a case key.
    points : tuple of BranchPoint
        The cycles in arclength order: value, period, amplitudes, powers, multipliers, stability.
    bifurcations : tuple of Bifurcation
        Folds, period doublings and torus points located on the way.
    hopf : HopfPoint or None
        The Hopf point the branch started from.
    status : str
        Why the branch ended (``"reached"`` when it reached ``stop``).
    message : str
        The same in words.
    settings : ContinuationSettings
        The settings used.
    linear_flutter_speed : float or None, optional
        The case's Hopf speed, for the speed parameter.

    See Also
    --------
    continue_cycles : Makes one.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> branch = ah.continue_cycles("seed-quasi-steady", stop=2.1)
    >>> branch.success, round(float(branch.values()[-1]), 6)
    (True, 2.1)
    >>> all(point.stable for point in branch.points)
    True
    """

    case: Case
    parameter: str
    speed: float | None
    points: tuple[BranchPoint, ...]
    bifurcations: tuple[Bifurcation, ...]
    hopf: HopfPoint | None
    status: str
    message: str
    settings: ContinuationSettings
    linear_flutter_speed: float | None = None

    __repr__ = _display.text_repr
    _repr_html_ = _display.html_repr

    def _summary(self) -> _display.Summary:
        values = self.values()
        unit = _display.SPEED if self.parameter == "speed" else ""
        rows = [
            ("parameter", self.parameter, ""),
            ("points", len(self.points), "cycles"),
            ("from", float(values[0]) if len(values) else None, unit),
            ("to", float(values[-1]) if len(values) else None, unit),
            (
                "bifurcations",
                ", ".join(f"{b.type} at {b.point.value:.6g}" for b in self.bifurcations) or None,
                unit,
            ),
            ("linear_flutter_speed", self.linear_flutter_speed, _display.SPEED),
        ]
        return _display.Summary("CycleBranch", self.status, self.message, rows)

    @property
    def success(self) -> bool:
        """Whether the branch reached its end value.

        Returns
        -------
        bool
            True if the status is ``reached``.
        """
        return self.status == "reached"

    def values(self) -> np.ndarray:
        """The parameter along the branch.

        Returns
        -------
        numpy.ndarray
            The parameter's value at every point, in arclength order.
        """
        return np.array([p.value for p in self.points])

    def to_dict(self) -> dict:
        """Plain-data form (the CLI's JSON).

        Returns
        -------
        dict
            Status, message, Hopf point, every point and bifurcation, settings and case.
        """
        return {
            "parameter": self.parameter,
            "speed": self.speed,
            "status": self.status,
            "message": self.message,
            "linear_flutter_speed": self.linear_flutter_speed,
            "hopf": None
            if self.hopf is None
            else {k: v for k, v in self.hopf.to_dict().items() if k not in ("case", "eigenvector")},
            "points": [p.to_dict(self.parameter) for p in self.points],
            "bifurcations": [b.to_dict(self.parameter) for b in self.bifurcations],
            "settings": asdict(self.settings),
            "case": self.case.to_dict(),
        }

    def to_xarray(self):
        """The branch as an ``xarray.Dataset`` over ``point`` (draw it with ``aeroharvest plot``).

        Returns
        -------
        xarray.Dataset
            Value, period, stability, amplitudes, powers and multipliers over ``point``.
        """
        import xarray as xr

        labels = self.case.state_labels
        data = {
            "value": ("point", self.values()),
            "period": ("point", np.array([p.period for p in self.points])),
            "stable": ("point", np.array([int(p.stable) for p in self.points])),
            "max_multiplier": ("point", np.array([p.max_multiplier for p in self.points])),
            "label": ("point", np.array([p.label for p in self.points], dtype=object)),
        }
        for label in labels:
            data[f"amplitude_{label}"] = (
                "point",
                np.array([p.amplitude.get(label, np.nan) for p in self.points]),
            )
        for name in ("P_h", "P_alpha", "P_e"):
            if any(name in p.power for p in self.points):
                data[name] = ("point", np.array([p.power.get(name, np.nan) for p in self.points]))
        multipliers = np.array([p.multipliers for p in self.points]) if self.points else None
        if multipliers is not None:
            data["multiplier_real"] = (("point", "multiplier"), multipliers.real)
            data["multiplier_imag"] = (("point", "multiplier"), multipliers.imag)
        summary = {k: v for k, v in self.to_dict().items() if k not in ("points", "case")}
        return xr.Dataset(
            data,
            coords={"point": np.arange(len(self.points))},
            attrs={
                "analysis": "branch",
                "parameter": self.parameter,
                "result": json.dumps(summary, default=float),
                "case": json.dumps(self.case.to_dict()),
            },
        )


# --- families of vector fields in one parameter -------------------------------------------------


class CaseFamily:
    """A case with one parameter free (a :class:`ParameterAxis`): its fields, and the measures
    ``lco`` reports (amplitudes, Eq. (4) powers, energy balance)."""

    def __init__(self, axis: ParameterAxis, displacement_bound: float):
        self.axis = axis
        self.labels = axis.case.state_labels
        self.phase_index = self.labels.index("h")
        self.bounds = state_bounds(axis.case, displacement_bound)
        index = self.labels.index
        self.positions = [index("h"), index("alpha")]
        self.rates = (index("h_dot"), index("alpha_dot"))
        self.lags = [index(label) for label in axis.case.aero.state_labels]
        self.voltage = index("v") if "v" in self.labels else None
        self._speed_rows: tuple | None = None

    def field(self, value: float):
        return self.axis.field(value)

    def derivatives(self, value: float):
        return _field_derivatives(self.field, value, self.axis.is_speed, self.axis)

    def _load_rows(self, value: float) -> tuple[np.ndarray, np.ndarray]:
        """``P``, ``Q`` with ``F = -M q'' - C q' - K q + W z = P y + Q f`` on ``(h, alpha)``, from
        the aerodynamic loads at ``value``; for the speed, from their expansion in ``U`` (the
        loads are quadratic in it, as ``A(U)`` is), found once."""
        if not self.axis.is_speed:
            return self._load_rows_at(self.axis.case_at(value), self.axis.speed_at(value))
        if self._speed_rows is None:
            case = self.axis.case
            self._speed_rows = tuple(
                speed_expansion(lambda u, k=k: self._load_rows_at(case, u)[k]) for k in (0, 1)
            )
        u = float(value)
        p_rows, q_rows = ((c0 + u * c1 + u * u * c2) for c0, c1, c2 in self._speed_rows)
        return p_rows, q_rows

    def _load_rows_at(self, case: Case, speed: float) -> tuple[np.ndarray, np.ndarray]:
        loads = case.aero.loads(speed)
        n = len(self.labels)
        rates = list(self.rates)
        p_matrix = np.zeros((2, n))
        q_matrix = np.zeros((2, n))
        p_matrix[:, self.positions] -= loads.stiffness
        p_matrix[:, rates] -= loads.damping
        p_matrix[:, self.lags] += loads.output
        q_matrix[:, rates] -= loads.mass
        return p_matrix, q_matrix

    def measure_moments(self, value, period, s_yy, s_fy, s_ff, highs, lows, y0, y_end):
        """Amplitudes, Eq. (4) powers and the energy balance from the cycle's mean moments
        ``<y y^T>``, ``<f y^T>``, ``<f f^T>`` (module :mod:`~aeroharvest.analysis.power`'s
        quantities; the restoring terms do no work over a closed cycle)."""
        case = self.axis.case_at(value)
        structure = case.structure
        h_dot, alpha_dot = self.rates
        power = {
            "P_h": float(structure.zeta_h * s_yy[h_dot, h_dot]),
            "P_alpha": float(structure.zeta_alpha * s_yy[alpha_dot, alpha_dot]),
        }
        if case.harvester is not None:
            power["P_e"] = float(s_yy[self.voltage, self.voltage] / case.harvester.lam)
        p_matrix, q_matrix = self._load_rows(value)
        rates = list(self.rates)
        # with S the selector of (h', alpha'): <F . q'> = tr(P <y y^T> S^T) + tr(Q <f y^T> S^T),
        # <|F|^2> = tr(P <yy> P^T) + 2 tr(P <fy>^T Q^T) + tr(Q <ff> Q^T), <|q'|^2> = tr(S <yy> S^T)
        aero = float(np.sum((p_matrix @ s_yy + q_matrix @ s_fy)[[0, 1], rates]))
        force_square = float(
            np.sum((p_matrix @ s_yy) * p_matrix)
            + 2 * np.sum((p_matrix @ s_fy.T) * q_matrix)
            + np.sum((q_matrix @ s_ff) * q_matrix)
        )
        rate_square = float(s_yy[h_dot, h_dot] + s_yy[alpha_dot, alpha_dot])
        scale = np.sqrt(max(force_square, 0.0) * max(rate_square, 0.0))
        return _moment_measures(self.labels, power, aero, scale, highs, lows, y0, y_end)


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
        return _field_derivatives(self.field, value, False, None)

    def measure_moments(self, value, period, s_yy, s_fy, s_ff, highs, lows, y0, y_end):
        """Amplitudes only (a bare family has no powers)."""
        return _moment_measures(self.labels, {}, float("nan"), 0.0, highs, lows, y0, y_end)


def _field_derivatives(field_of, value: float, is_speed: bool, axis):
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


def _moment_measures(labels, power, aero, scale, highs, lows, y0, y_end):
    from aeroharvest.analysis.limit_cycle import CycleMeasures

    amplitude = {
        label: float(0.5 * (hi - lo)) for label, hi, lo in zip(labels, highs, lows, strict=True)
    }
    sizes = np.array([max(amplitude[label], 1e-300) for label in labels])
    dissipated = sum(power.values())
    return CycleMeasures(
        amplitude=MappingProxyType(amplitude),
        power=MappingProxyType(power),
        aerodynamic_power=aero,
        aerodynamic_scale=scale,
        restoring_power=MappingProxyType({}),
        energy_residual=float((aero - dissipated) / scale) if scale > 0 else None,
        return_residual=float(np.max(np.abs(y_end - y0) / sizes)),
    )


# --- the periodic boundary-value problem ----------------------------------------------------


class _Shooting:
    """The multiple-shooting problem of one branch, in scaled unknowns
    ``X = (x_0/scale, .., x_{m-1}/scale, T/T0, p/p_scale)``."""

    def __init__(self, family, settings: ContinuationSettings, scale, period, value):
        self.family = family
        self.settings = settings
        self.m = settings.segments
        self.n = len(scale)
        self.scale = np.asarray(scale, dtype=float)
        self.period_scale = float(period)
        self.value_scale = (
            settings.parameter_scale
            if settings.parameter_scale is not None
            else max(abs(float(value)), 1e-3)
        )
        self._fields: dict[float, tuple] = {}
        self._direction: tuple[bytes, np.ndarray] | None = None

    # packing
    def pack(self, states: np.ndarray, period: float, value: float) -> np.ndarray:
        return np.concatenate(
            [(states / self.scale).ravel(), [period / self.period_scale, value / self.value_scale]]
        )

    def unpack(self, x: np.ndarray) -> tuple[np.ndarray, float, float]:
        states = x[: self.m * self.n].reshape(self.m, self.n) * self.scale
        return states, float(x[-2] * self.period_scale), float(x[-1] * self.value_scale)

    def _prepared(self, value: float):
        """The field at ``value``, its kernel's arguments and derivatives in the parameter:
        kept for the last few values (Newton with the parameter held asks for one value often)."""
        found = self._fields.get(value)
        if found is None:
            field_ = self.family.field(value)
            d_matrix, d_vectors, exact = self.family.derivatives(value)
            arrays = tuple(
                np.ascontiguousarray(a)
                for a in (field_.matrix, field_.vectors(), field_.parameters(), d_matrix, d_vectors)
            )
            kernel = codegen.shooting_kernel(TABLEAUS[self.settings.tableau], field_)
            found = (field_, arrays, exact, kernel)
            if len(self._fields) >= 8:
                self._fields.pop(next(iter(self._fields)))
            self._fields[value] = found
        return found

    def _shoot(self, value: float, states: np.ndarray, period: float):
        """Every segment at once (one compiled call): ends, ``f`` there, the segments'
        derivatives in the states and in the parameter."""
        field_, arrays, exact, kernel = self._prepared(value)
        ends, f_ends, tangents, d_value, status = kernel(
            *arrays,
            np.ascontiguousarray(states),
            period / (self.m * self.settings.steps_per_segment),
            self.settings.steps_per_segment,
        )
        if status != 0:
            return None
        if not exact:  # the parameter moves a shape (a freeplay gap): differences of the flows
            step = 1e-6 * self.value_scale
            ends_pm = []
            for shifted in (value + step, value - step):
                f_shifted = self.family.field(shifted)
                shifted_kernel = codegen.shooting_kernel(TABLEAUS[self.settings.tableau], f_shifted)
                zero_m = np.zeros((self.n, self.n))
                zero_v = np.zeros_like(f_shifted.vectors())
                ends_pm.append(
                    shifted_kernel(
                        np.ascontiguousarray(f_shifted.matrix),
                        np.ascontiguousarray(f_shifted.vectors()),
                        np.ascontiguousarray(f_shifted.parameters()),
                        zero_m,
                        zero_v,
                        np.ascontiguousarray(states),
                        period / (self.m * self.settings.steps_per_segment),
                        self.settings.steps_per_segment,
                    )[0]
                )
            d_value = (ends_pm[0] - ends_pm[1]) / (2 * step)
        return field_, ends, f_ends, tangents, d_value

    def evaluate(self, x: np.ndarray, reference: np.ndarray | None):
        """Residual rows of the cycle and the phase, their Jacobian ``(mn+1, mn+2)``, and the
        segments' derivatives (for the monodromy). ``reference`` (scaled) fixes the phase; None
        for the first point, which takes the phase ``f(x_0)[phase_index] = 0`` instead."""
        states, period, value = self.unpack(x)
        if period <= 0 or not np.all(np.isfinite(x)):
            return None
        shot = self._shoot(value, states, period)
        if shot is None:
            return None
        field_, ends, f_ends, tangents, d_value = shot
        n = self.n
        if reference is None:
            direction = reference_states = np.zeros((self.m, n))
        else:
            direction = self.phase_direction(reference)
            reference_states = reference[: self.m * n].reshape(self.m, n)
        residual, jac = multiple_shooting.shooting_rows(
            states,
            ends,
            f_ends,
            tangents,
            d_value,
            self.scale,
            self.period_scale / self.m,
            self.value_scale,
            direction,
            reference_states,
        )
        if reference is None:  # the first point: f(x_0)[phase_index] = 0
            k = self.family.phase_index
            jac[-1, :n] = field_.jacobian(states[0])[k] * self.scale
            residual[-1] = field_(states[0])[k]
        return residual, jac, tangents

    def phase_direction(self, reference: np.ndarray) -> np.ndarray:
        """The unit flow direction at ``reference`` (scaled, ``(m, n)``): the phase row of
        the points that take ``reference`` as theirs is orthogonal to it."""
        key = reference.tobytes()
        if self._direction is not None and self._direction[0] == key:
            return self._direction[1]
        states, _, value = self.unpack(reference)
        direction = self._prepared(value)[0](states) / self.scale
        direction = direction / np.linalg.norm(direction)
        self._direction = (key, direction)  # Newton's iterations share their reference
        return direction

    def measure(self, x: np.ndarray):
        """The measures of the cycle at ``x``: one compiled run over the period that integrates
        the moments of the state and keeps each state's extremes (no history stored)."""
        states, period, value = self.unpack(x)
        field_, arrays, _, _ = self._prepared(value)
        steps = self.m * self.settings.steps_per_segment
        kernel = codegen.moments_kernel(TABLEAUS[self.settings.tableau], field_)
        s_yy, s_fy, s_ff, highs, lows, y_end = kernel(
            *arrays[:3],
            np.ascontiguousarray(states[0]),
            period / steps,
            steps,
        )
        return self.family.measure_moments(
            value,
            period,
            s_yy / period,
            s_fy / period,
            s_ff / period,
            highs,
            lows,
            states[0],
            y_end,
        )


def _solve(matrix: np.ndarray, rhs: np.ndarray) -> np.ndarray | None:
    try:
        out = np.linalg.solve(matrix, rhs)
    except np.linalg.LinAlgError:
        return None
    return out if np.all(np.isfinite(out)) else None


def _step(jac, residual, tangent=None, arc_residual: float = 0.0) -> np.ndarray | None:
    """Newton's update (:func:`multiple_shooting.newton_step`): bordered by the arclength row
    ``tangent``, or with the parameter held where there is none; None where it is singular."""
    fixed = tangent is None
    try:
        out = multiple_shooting.newton_step(
            jac, residual, residual[:0] if fixed else tangent, arc_residual, fixed
        )
    except np.linalg.LinAlgError:
        return None
    return out if np.all(np.isfinite(out)) else None


@dataclass(frozen=True, eq=False)
class _Solution:
    x: np.ndarray
    jacobian: np.ndarray  # the (mn+1, mn+2) rows of cycle and phase at x
    runs: np.ndarray  # the segments' derivatives, (m, n, n)
    iterations: int


def _newton(
    problem: _Shooting,
    guess: np.ndarray,
    reference: np.ndarray | None,
    *,
    arclength: tuple[np.ndarray, np.ndarray, float] | None = None,
    fixed_value: bool = False,
) -> _Solution | None:
    """Newton on the cycle and phase rows plus either the arclength row ``(x_ref, tau, ds)`` or
    ``p`` held fixed."""
    x = guess.copy()
    settings = problem.settings
    previous = np.inf
    for iteration in range(1, settings.max_iterations + 1):
        found = problem.evaluate(x, reference)
        if found is None:
            return None
        residual, jac, runs = found
        norm = float(np.max(np.abs(residual)))
        if not fixed_value:
            x_ref, tau, ds = arclength
            arc = float(tau @ (x - x_ref) - ds)
            norm = max(norm, abs(arc))
        if norm < settings.tolerance:
            return _Solution(x=x, jacobian=jac, runs=runs, iterations=iteration - 1)
        if norm > 1e3 * previous and iteration > 2:
            return None
        previous = norm
        delta = _step(jac, residual) if fixed_value else _step(jac, residual, tau, arc)
        if delta is None:
            return None
        if fixed_value:
            x[:-1] += delta
        else:
            x += delta
    found = problem.evaluate(x, reference)
    if found is None:
        return None
    residual, jac, runs = found
    extra = [] if fixed_value else [arclength[1] @ (x - arclength[0]) - arclength[2]]
    if float(np.max(np.abs(np.concatenate([residual, extra])))) < settings.tolerance:
        return _Solution(x=x, jacobian=jac, runs=runs, iterations=settings.max_iterations)
    return None


def _tangent(jac: np.ndarray, previous: np.ndarray | None) -> np.ndarray:
    """The unit null vector of the cycle and phase rows, oriented along ``previous``."""
    if previous is None:
        _, _, vt = np.linalg.svd(jac)
        tau = vt[-1]
    else:
        tau = _solve(
            np.vstack([jac, previous[None, :]]), np.concatenate([np.zeros(len(jac)), [1.0]])
        )
        if tau is None:
            _, _, vt = np.linalg.svd(jac)
            tau = vt[-1]
    tau = tau / np.linalg.norm(tau)
    if previous is not None and tau @ previous < 0:
        tau = -tau
    return tau


def _split_multipliers(values: np.ndarray) -> tuple[complex, np.ndarray]:
    """The trivial multiplier (nearest 1) and the others, largest modulus first."""
    k = int(np.argmin(np.abs(values - 1.0)))
    others = np.delete(values, k)
    return values[k], others[np.argsort(-np.abs(others))]


@dataclass(frozen=True, eq=False)
class _Node:
    """A converged point of the march, with what the detectors need."""

    solution: _Solution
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


# --- the driver -------------------------------------------------------------------------------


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
    problem = _Shooting(family, settings, scale, period0, value0)
    first = _newton(problem, problem.pack(states, period0, value0), None, fixed_value=True)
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

    def node_of(solution: _Solution, previous: np.ndarray | None) -> _Node:
        _, _, value = problem.unpack(solution.x)
        values = np.linalg.eigvals(multiple_shooting.monodromy(solution.runs))
        trivial, others = _split_multipliers(values)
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

    def correct(base: _Node, ds: float) -> _Solution | None:
        guess = base.solution.x + ds * base.tangent
        return _newton(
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
        solution = _newton(problem, guess, base.solution.x, fixed_value=True)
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
    case: Case | str,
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
        :class:`~aeroharvest.analysis.limit_cycle.LimitCycle` found by ``limit_cycle`` (its speed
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
    from aeroharvest.casefile import as_case

    case = as_case(case)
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
        from aeroharvest.analysis.stability import linear_flutter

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
