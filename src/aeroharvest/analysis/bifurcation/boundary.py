"""Two-parameter curves: the Hopf (flutter) boundary against a second parameter, with the first
Lyapunov coefficient along it, its generalised Hopf (Bautin) points, and the fold of cycles.

At each value of the second parameter (``harvester.kappa``, ``stiffness.pitch.cubic``, ...) the
Hopf point in the first parameter (the speed by default) is found and classified
(:func:`aeroharvest.analysis.bifurcation.hopf.hopf`). Where ``l1`` changes sign between two values, the
Bautin point is located by Brent's method on ``l1``: there the Hopf point turns from super- to
subcritical and a fold of cycles is born. With ``folds=True`` the fold of cycles is found on the
subcritical side by continuing the branch from the Hopf point to its first fold
(:func:`aeroharvest.analysis.bifurcation.case_branch.continue_cycles`).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from aeroharvest import display
from aeroharvest.analysis.bifurcation.families import check_parameter
from aeroharvest.analysis.bifurcation.hopf import DEGENERATE, HopfPoint, bautin_coefficient, hopf
from aeroharvest.model import AeroelasticSystem, Case
from aeroharvest.model.case import check_case
from aeroharvest.model.keys import with_values
from aeroharvest.processes import stop_at_safe_points
from aeroharvest.results import Outcome
from aeroharvest.status import BoundaryStatus, HopfStatus
from aeroharvest.validation import ParameterError


@dataclass(frozen=True, kw_only=True, eq=False)
class BoundaryPoint:
    """The boundary at one value of the second parameter: the Hopf point there, and the fold
    of cycles (None where there is none or it was not asked for), both in the first parameter."""

    value: float
    hopf: HopfPoint
    fold: float | None = None
    fold_amplitude: float | None = None
    second_lyapunov_coefficient: float | None = None
    bautin_type: str | None = None

    def bautin_dict(self) -> dict:
        """Plain-data form of a Bautin point: :meth:`to_dict` with ``l2`` and its type."""
        return {
            **self.to_dict(),
            "second_lyapunov_coefficient": self.second_lyapunov_coefficient,
            "bautin_type": self.bautin_type,
        }

    def to_dict(self) -> dict:
        """Plain-data form: ``value`` is the second parameter's, ``hopf_value`` and
        ``fold_value`` the first parameter's (the speed, by default), ``speed`` the speed at the
        Hopf point."""
        return {
            "value": self.value,
            "hopf_value": self.hopf.value,
            "speed": self.hopf.speed,
            "status": self.hopf.status,
            "frequency": self.hopf.frequency,
            "first_lyapunov_coefficient": self.hopf.first_lyapunov_coefficient,
            "criticality": self.hopf.criticality,
            "amplitude_coefficient": self.hopf.amplitude_coefficient,
            "fold_value": self.fold,
            "fold_amplitude_h": self.fold_amplitude,
        }


@dataclass(frozen=True, kw_only=True, eq=False)
class HopfBoundary(Outcome):
    """The Hopf boundary of a case in one parameter against a second one.

    Parameters
    ----------
    case : Case
        The case.
    parameter : str
        The second parameter (a case key).
    first : str
        The parameter of the Hopf point (``"speed"`` or a case key).
    points : tuple of BoundaryPoint
        The Hopf point (and fold, if asked for) at each value of ``parameter``.
    bautin : tuple of BoundaryPoint
        The located points where ``l1 = 0``.
    message : str
        What was found, in words.
    status : BoundaryStatus, optional
        ``"traced"`` (a Hopf point at every value), ``"incomplete"``, ``"not-found"``, or
        ``"interrupted"`` (stopped by Ctrl-C between two values: the values done until then).

    See Also
    --------
    hopf_boundary : Makes one.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> boundary = ah.hopf_boundary("seed-quasi-steady", "harvester.kappa", [2e-6, 8e-6])
    >>> [p.hopf.criticality for p in boundary.points]
    ['supercritical', 'supercritical']
    """

    case: Case
    parameter: str
    first: str
    points: tuple[BoundaryPoint, ...]
    bautin: tuple[BoundaryPoint, ...]
    message: str
    status: BoundaryStatus = BoundaryStatus.TRACED

    __repr__ = display.text_repr
    _repr_html_ = display.html_repr

    def _summary(self) -> display.Summary:
        rows = [
            ("parameter", self.parameter, ""),
            ("first", self.first, ""),
            ("points", len(self.points), ""),
            ("bautin", ", ".join(f"{p.value:.6g}" for p in self.bautin) or None, self.parameter),
        ]
        return display.Summary("HopfBoundary", self.status, self.message, rows)

    def to_dict(self) -> dict:
        """Plain-data form (the CLI's JSON).

        Returns
        -------
        dict
            The points, the Bautin points, the message and the case.
        """
        return {
            "parameter": self.parameter,
            "first_parameter": self.first,
            "points": [p.to_dict() for p in self.points],
            "bautin": [p.bautin_dict() for p in self.bautin],
            "status": self.status,
            "message": self.message,
            "case": self.case.to_dict(),
        }

    def to_xarray(self):
        """The boundary as an ``xarray.Dataset`` over the second parameter.

        Returns
        -------
        xarray.Dataset
            The Hopf point (``hopf_value``, in the first parameter), frequency, ``l1``, ``K_h``,
            the fold (``fold_value``) and the criticality over ``parameter``.
        """
        import xarray as xr

        def column(name):
            return np.array(
                [np.nan if p.to_dict()[name] is None else p.to_dict()[name] for p in self.points],
                dtype=float,
            )

        names = (
            "hopf_value",
            "frequency",
            "first_lyapunov_coefficient",
            "amplitude_coefficient",
            "fold_value",
        )
        data = {name: (self.parameter, column(name)) for name in names}
        data["criticality"] = (
            self.parameter,
            np.array([str(p.hopf.criticality) for p in self.points], dtype=object),
        )
        return xr.Dataset(
            data,
            coords={self.parameter: [p.value for p in self.points]},
            attrs={
                "analysis": "boundary",
                "status": str(self.status),
                "parameter": self.parameter,
                "first": self.first,
                "bautin": json.dumps([p.bautin_dict() for p in self.bautin], default=float),
                "message": self.message,
                "case": json.dumps(self.case.to_dict()),
            },
        )


def _fold_of(case: Case, point: HopfPoint, first: str, speed) -> tuple[float | None, float | None]:
    """The first fold of the branch that starts at a subcritical Hopf point."""
    from aeroharvest.analysis.bifurcation.case_branch import continue_cycles

    if point.criticality != "subcritical":
        return None, None
    try:
        branch = continue_cycles(
            case,
            "hopf",
            first,
            speed=speed,
            stop=point.value * 1.5 if point.value else 1.0,
            max_points=80,
            until="fold",
        )
    except ParameterError:
        return None, None
    folds = [b for b in branch.bifurcations if b.type == "fold"]
    if not folds:
        return None, None
    return folds[0].point.value, folds[0].point.amplitude.get("h")


def _trace(values, points: list, point_of, folds: bool, keep, progress):
    """The points of ``values`` after those in ``points``, appended to it, until a signal; the
    :class:`~aeroharvest.processes.SafePoints` that says whether one came."""
    # Ctrl-C (and, from the command line, SIGTERM) stops the boundary between two values
    with stop_at_safe_points() as stop:
        stop.keeping()  # a value takes a second or so; a fold's branch stops at its next point
        for k in range(len(points), len(values)):
            if stop.requested:
                break
            point = point_of(values[k])
            if folds and stop.requested:  # the fold's branch may have stopped short of it
                break
            points.append(point)
            if keep is not None:
                keep(point)
            stop.keeping()
            if progress is not None:
                progress(k + 1, len(values))
    return stop


def _resumed(done: Sequence[BoundaryPoint], values: np.ndarray, parameter: str) -> list:
    """The points of a resume, checked to be those of the first values, in order."""
    points = list(done)
    if len(points) > len(values):
        raise ParameterError(f"done has {len(points)} points, more than the {len(values)} values")
    for k, point in enumerate(points):
        if (
            not isinstance(point, BoundaryPoint)
            or type(point.value) is not float
            or point.value != float(values[k])
            or not isinstance(point.hopf, HopfPoint)
        ):
            raise ParameterError(
                f"done[{k}] is not the point of {parameter} = {values[k]!r}: a resume takes the "
                "points of the first values, in order",
                field="done",
            )
    return points


def hopf_boundary(
    case: Case | str,
    parameter: str,
    values,
    *,
    first: str = "speed",
    speed: float | None = None,
    first_range: tuple[float, float] | None = None,
    folds: bool = False,
    progress: Callable[[int, int], None] | None = None,
    done: Sequence[BoundaryPoint] = (),
    keep: Callable[[BoundaryPoint], None] | None = None,
) -> HopfBoundary:
    """The Hopf boundary of ``case`` in ``first`` over ``values`` of ``parameter``.

    Parameters
    ----------
    case : Case or str
        A :class:`Case`, a case file or a preset name.
    parameter : str
        The second parameter: a numeric case key.
    values : array_like
        Its values (at least two, increasing).
    first : str, optional
        The parameter of the Hopf point (``"speed"``, or a case key at ``speed`` in
        ``first_range``).
    speed : float or None, optional
        The speed, when ``first`` is a case key.
    first_range : tuple[float, float] or None, optional
        ``(low, high)`` searched for the Hopf point, when ``first`` is a case key.
    folds : bool, optional
        Also find the fold of cycles where the Hopf point is subcritical.
    progress : callable, optional
        Called with ``(done, total)``.
    done : sequence of BoundaryPoint, optional
        The points of the first values already computed (those of an interrupted boundary of the
        same inputs): a resume, which computes only the rest; each point's value must be the value
        at its place.
    keep : callable, optional
        Called with each new point as it is made (the command line writes it to its journal).

    Returns
    -------
    HopfBoundary
        The Hopf point (speed, frequency, ``l1``, criticality) at every value, the located
        Bautin points, and the folds if asked for; stopped by Ctrl-C between two values, the
        values done until then (status ``"interrupted"``).

    Raises
    ------
    ParameterError
        If ``values`` are fewer than two or not increasing, the parameters are the same, or there is no Hopf point at a value.

    See Also
    --------
    hopf : At one value.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> boundary = ah.hopf_boundary("seed-quasi-steady", "harvester.kappa", [2e-6, 5e-6, 8e-6])
    >>> [round(p.hopf.value, 4) for p in boundary.points]
    [1.9811, 2.0167, 2.0847]
    """
    case = check_case(case)
    parameter = check_parameter(parameter, "boundary")
    values = np.asarray(values, dtype=float)
    if values.ndim != 1 or values.size < 2 or np.any(np.diff(values) <= 0):
        raise ParameterError(f"{parameter} values must be at least two, increasing")
    if parameter == first:
        raise ParameterError("the second parameter must differ from the first")

    def at(value: float) -> Case:
        return with_values(case, {parameter: float(value)})

    def point_at(value: float) -> HopfPoint:
        return hopf(at(value), first, speed=speed, range=first_range)

    def point_of(value: float) -> BoundaryPoint:
        found = point_at(value)
        fold = fold_amplitude = None
        if folds and found.status == HopfStatus.FOUND:
            fold, fold_amplitude = _fold_of(at(value), found, first, speed)
        return BoundaryPoint(
            value=float(value), hopf=found, fold=fold, fold_amplitude=fold_amplitude
        )

    points = _resumed(done, values, parameter)
    stop = _trace(values, points, point_of, folds, keep, progress)
    if stop.requested and len(points) < len(values):
        return _interrupted(case, parameter, first, points, len(values), stop.signal_name)
    bautin, unlocated, linear = _bautin_points(points, point_at, at)
    count = sum(p.hopf.status == HopfStatus.FOUND for p in points)
    message = (
        f"Hopf points at {count} of {len(points)} values of {parameter}; "
        f"{len(bautin)} generalised Hopf (Bautin) point(s) where l1 changes sign"
    )
    status = BoundaryStatus.TRACED
    if linear:
        message += (
            f"; l1 changes sign at {parameter} = {', '.join(linear)}, where the section is linear "
            "(every nonlinear term vanishes): not a Bautin point"
        )
    if count < len(points) or unlocated:
        status = BoundaryStatus.NOT_FOUND if count == 0 else BoundaryStatus.INCOMPLETE
        missing = [f"{p.value:g}" for p in points if p.hopf.status != HopfStatus.FOUND]
        if missing:
            message += f"; none at {parameter} = {', '.join(missing[:8])}: {status.hint}"
        if unlocated:
            message += (
                f"; l1 changes sign between {', '.join(unlocated)} but the Bautin point could "
                "not be located there (a value between has no Hopf point)"
            )
    return HopfBoundary(
        case=case,
        parameter=parameter,
        first=first,
        points=tuple(points),
        bautin=tuple(bautin),
        message=message,
        status=status,
    )


def _is_linear(case: Case) -> bool:
    """Whether the section has no nonlinear term at all."""
    return not AeroelasticSystem(case).terms


def _interrupted(
    case: Case, parameter: str, first: str, points: list, total: int, signal_name: str
) -> HopfBoundary:
    """The boundary at the values done before a signal stopped it (Bautin points not located)."""
    status = BoundaryStatus.INTERRUPTED
    count = sum(p.hopf.status == HopfStatus.FOUND for p in points)
    return HopfBoundary(
        case=case,
        parameter=parameter,
        first=first,
        points=tuple(points),
        bautin=(),
        message=(
            f"interrupted by {signal_name} after {len(points)} of {total} values of {parameter} "
            f"(Hopf points at {count} of them; Bautin points not located); {status.hint}"
        ),
        status=status,
    )


def _bautin_points(
    points: list[BoundaryPoint],
    point_at: Callable[[float], HopfPoint],
    case_at: Callable[[float], Case],
) -> tuple[list[BoundaryPoint], list[str], list[str]]:
    """The Bautin points: on a value where ``l1`` vanishes, and located by Brent's method where
    it changes sign between two neighbouring values; each classified by ``l2``. Also the
    brackets where a value between had no Hopf point (so none could be located), and the values
    where ``l1`` changes sign only because the section is linear there (a pure cubic through 0:
    no Bautin point)."""
    bautin, unlocated, linear = [], [], []
    for point in points:
        if point.hopf.criticality == "degenerate":  # l1 vanishes on a value of the grid
            if _is_linear(case_at(point.value)):
                linear.append(f"{point.value:g}")
            else:
                bautin.append(_classified_bautin(point.value, point.hopf))
    for a, b in zip(points[:-1], points[1:], strict=True):
        la, lb = a.hopf.first_lyapunov_coefficient, b.hopf.first_lyapunov_coefficient
        if (
            la is None
            or lb is None
            or la * lb >= 0
            or "degenerate"
            in (
                a.hopf.criticality,
                b.hopf.criticality,
            )
        ):
            continue
        if a.value < 0.0 < b.value and _is_linear(case_at(0.0)):
            linear.append("0")  # the coefficient passes through 0: l1 is odd in it
            continue

        def l1(value: float) -> float:
            found = point_at(value).first_lyapunov_coefficient
            if found is None:
                raise _NoHopfPoint(value)
            return found

        try:
            value = brentq(l1, a.value, b.value, xtol=1e-12 * max(1.0, abs(a.value)), rtol=1e-12)
        except _NoHopfPoint:
            unlocated.append(f"{a.value:g} and {b.value:g}")
            continue
        bautin.append(_classified_bautin(float(value), point_at(value)))
    bautin.sort(key=lambda point: point.value)
    return bautin, unlocated, linear


def _classified_bautin(value: float, point: HopfPoint) -> BoundaryPoint:
    """A Bautin point with its second Lyapunov coefficient and the type it gives."""
    l2, size = bautin_coefficient(point)
    if l2 is None:
        kind = None
    elif size == 0.0 or abs(l2) <= DEGENERATE * size:
        kind = "degenerate"  # l2 vanishes too: a point of higher codimension
    else:
        kind = "subcritical-fold" if l2 < 0 else "supercritical-fold"
    return BoundaryPoint(value=value, hopf=point, second_lyapunov_coefficient=l2, bautin_type=kind)


class _NoHopfPoint(Exception):
    """A value inside a Bautin point's bracket has no Hopf point: the point cannot be located."""
