"""A branch of limit cycles: its settings (:class:`ContinuationSettings`), its points, its bifurcations
and the result (:class:`CycleBranch`).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from types import MappingProxyType
from typing import ClassVar

import numpy as np

from aeroharvest import display
from aeroharvest.analysis.bifurcation.hopf import HopfPoint
from aeroharvest.integrators.tableaus import TABLEAUS
from aeroharvest.model import Case
from aeroharvest.results import Outcome
from aeroharvest.status import BranchStatus
from aeroharvest.validation import check_choice, check_range, check_whole

#: Every status of a branch: why it ended.
STATUSES = tuple(BranchStatus)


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
        From a Hopf point, the first cycle is at ``p_H + start_offset M`` on the side where
        cycles exist, ``M`` the parameter's own magnitude: ``max(|U_H|, 1)`` for the speed,
        ``|p_H|`` (at least a thousandth of the range searched) for a case key.
    locate_tolerance : float, optional
        Bifurcations and user points are located to this width of arclength (relative).
    steps_per_cycle : int, optional
        Adaptive steps per period, at least, when a point's amplitudes and powers are measured.
    displacement_bound : float, optional
        A cycle whose ``|h|`` or ``|alpha|`` passes this ends the branch (unbounded).
    trivial_tolerance : float, optional
        A cycle whose trivial Floquet multiplier (the one along the flow) is off 1 by more than
        this fails its own check: the branch ends there (status ``"inaccurate"``), the cycle not
        kept. The other multipliers, and so the stability and the bifurcations' tests, are then
        no more accurate than this (a well-resolved cycle's is off by about 1e-9): 1e-3 keeps a
        point whose stability is known to three digits.
    parameter_scale : float or None, optional
        The parameter's unit in the arclength (default: its value at the start, at least 1e-3
        for the speed and a thousandth of ``M`` for a case key, so that ``harvester.kappa``
        about ``5e-6`` steps in its own units): set it where the start is near zero but the
        branch spans much more. The branch never steps outside the key's valid range: it ends
        there with the status ``"edge-of-range"``.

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

    #: No field has a unit (its steps are in the continuation's own scaled coordinates).
    UNITS: ClassVar[Mapping[str, str]] = MappingProxyType({})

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
    trivial_tolerance: float = 1e-3
    parameter_scale: float | None = None

    def __post_init__(self) -> None:
        if self.parameter_scale is not None:
            check_range("continuation.parameter_scale", self.parameter_scale, above=0.0)
        for name in ("segments", "steps_per_segment", "max_iterations", "steps_per_cycle"):
            check_whole(f"continuation.{name}", getattr(self, name))
        check_choice("continuation.tableau", self.tableau, tuple(TABLEAUS))
        check_range("continuation.step", self.step, above=0.0)
        check_range(
            "continuation.min_step",
            self.min_step,
            above=0.0,
            below=self.step,
            meaning="below continuation.step",
        )
        check_range(
            "continuation.max_step",
            self.max_step,
            at_least=self.step,
            meaning="at least continuation.step",
        )
        check_range("continuation.tolerance", self.tolerance, above=0.0, below=1e-3)
        check_range("continuation.start_offset", self.start_offset, above=0.0, below=0.5)
        check_range("continuation.locate_tolerance", self.locate_tolerance, above=0.0, below=1e-2)
        check_range("continuation.displacement_bound", self.displacement_bound, above=0.0)
        check_range("continuation.trivial_tolerance", self.trivial_tolerance, above=0.0, below=1.0)


@dataclass(frozen=True, kw_only=True, eq=False)
class BranchPoint:
    """One cycle of a branch: parameter ``value``, ``period``, the shooting states ``states``
    (``(segments, n)``, the first the cycle's start), Floquet ``multipliers`` (the trivial one
    first), ``stable``, ``max_multiplier`` (largest non-trivial modulus), the measures of
    ``lco`` (``amplitude``, ``power``, ``energy_residual``, ``return_residual``) and ``label``
    (``""``, ``"user"``, ``"end"`` or a bifurcation's type), and the ``extrema`` ``(min, max)`` of
    every state over the cycle (a symmetric cycle's are opposite; an asymmetric one's offset is
    their mean)."""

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
    extrema: Mapping[str, tuple[float, float]] = field(default_factory=dict)

    def to_dict(self, parameter: str, speed: float | None = None) -> dict:
        """Plain-data form: ``value`` is the parameter's, ``speed`` the speed of the cycle (the
        value itself for the speed, else the fixed ``speed``)."""
        return {
            "value": self.value,
            "parameter": parameter,
            "speed": self.value if parameter == "speed" else speed,
            "period": self.period,
            "amplitude": dict(self.amplitude),
            "power": dict(self.power),
            "stable": bool(self.stable),
            "max_multiplier": self.max_multiplier,
            "multipliers": [[float(z.real), float(z.imag)] for z in self.multipliers],
            "trivial_multiplier": [
                float(self.multipliers[0].real),
                float(self.multipliers[0].imag),
            ],
            "energy_residual": self.energy_residual,
            "return_residual": self.return_residual,
            "label": self.label,
            "extrema": {k: list(v) for k, v in self.extrema.items()},
        }


@dataclass(frozen=True, kw_only=True, eq=False)
class Bifurcation:
    """A bifurcation of cycles on the branch: ``type`` (``"fold"``, ``"branch-point"``,
    ``"period-doubling"`` or ``"torus"``), located where its test function vanishes, with the
    cycle there; ``label`` as AUTO's (``LP1``, ``BP1``, ``PD1``, ``TR1``) and ``located``, whether
    the location closed to the tolerance (else the point is the best found: a guess)."""

    type: str
    point: BranchPoint
    label: str = ""
    located: bool = True

    def to_dict(self, parameter: str, speed: float | None = None) -> dict:
        """Plain-data form: ``type``, ``label``, ``located``, ``value`` (the parameter's),
        ``speed``, ``amplitude``, ``period`` and the multipliers."""
        return {
            "type": self.type,
            "label": self.label,
            "located": self.located,
            "value": self.point.value,
            "parameter": parameter,
            "speed": self.point.value if parameter == "speed" else speed,
            "amplitude": dict(self.point.amplitude),
            "period": self.point.period,
            "multipliers": [[float(z.real), float(z.imag)] for z in self.point.multipliers],
        }


@dataclass(frozen=True, kw_only=True, eq=False)
class CycleBranch(Outcome):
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
    status : BranchStatus
        Why the branch ended (``"reached"`` when it reached ``stop``, ``"reached-bifurcation"``
        at its first bifurcation of the type ``until`` asked for).
    message : str
        The same in words.
    settings : ContinuationSettings
        The settings used.
    linear_flutter_speed : float or None, optional
        The case's Hopf speed, for the speed parameter.
    warnings : tuple of str, optional
        Where the branch leaves the model's validity (points whose pitch amplitude is beyond
        ``aero.max_pitch``).
    key : str, optional
        The parameter's key (``"speed"`` or the case key), as :func:`switch_branch` needs it.

    See Also
    --------
    continue_cycles : Makes one.
    switch_branch : Another branch from a branch point of this one.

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
    status: BranchStatus
    message: str
    settings: ContinuationSettings
    linear_flutter_speed: float | None = None
    warnings: tuple[str, ...] = ()
    key: str = "speed"

    __repr__ = display.text_repr
    _repr_html_ = display.html_repr

    def _summary(self) -> display.Summary:
        values = self.values()
        unit = display.SPEED if self.parameter == "speed" else ""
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
            ("linear_flutter_speed", self.linear_flutter_speed, display.SPEED),
        ]
        return display.Summary("CycleBranch", self.status, self.message, rows)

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
            "warnings": list(self.warnings),
            "hopf": None
            if self.hopf is None
            else {k: v for k, v in self.hopf.to_dict().items() if k not in ("case", "eigenvector")},
            "points": [p.to_dict(self.parameter, self.speed) for p in self.points],
            "bifurcations": [b.to_dict(self.parameter, self.speed) for b in self.bifurcations],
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
        data: dict[str, tuple[str | tuple[str, ...], np.ndarray]] = {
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
                "status": str(self.status),
                "message": self.message,
                "parameter": self.parameter,
                "result": json.dumps(summary, default=float),
                "case": json.dumps(self.case.to_dict()),
            },
        )
