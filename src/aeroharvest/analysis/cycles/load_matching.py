"""The harvested power against the load resistance, and the load that maximises it.

At one speed, the mean power into the load ``P_e = <v^2> / lambda`` is found at every load
``lambda`` of a grid (spaced geometrically: loads span decades), then the best grid point is
refined by bounded Brent iteration on ``log lambda`` between its neighbours, to ``tolerance``. What
``P_e`` is depends on the case:

* with a ``[forcing]`` and a linear section: the exact steady response to the forcing, from the
  transfer function (:func:`~aeroharvest.analysis.linear.frequency_response.transfer`;
  a plunge force and a base acceleration add as complex amplitudes);
* with a ``[forcing]`` and structural nonlinearities: the settled forced response in time, the
  means over the final window of a run (:func:`~aeroharvest.analysis.time.window.window_summary`),
  a point counting only where the means of the window's halves agree to ``settled``;
* without forcing: the limit cycle at the speed
  (:func:`~aeroharvest.analysis.cycles.limit_cycle.limit_cycle`); a load at which the motion decays
  harvests nothing (``P_e = 0``), one whose cycle is not established counts as a failed point.

The optimum is ``"found"`` only where it lies inside the grid, its neighbours were established and
the refinement converged, and ``P_e`` is lower a ``tolerance`` away (in ``log lambda``) on either
side; at the grid's end it is ``"at-bound"`` (widen the range). ``P_e`` is flat at its maximum, so
the load is known to about the square root of the relative accuracy of ``P_e``: ``tolerance``
should not ask for more.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import ClassVar

import numpy as np

from aeroharvest import display
from aeroharvest.analysis.cycles.common import CycleSettings
from aeroharvest.analysis.cycles.limit_cycle import limit_cycle
from aeroharvest.analysis.linear.frequency_response import growth_rate, transfer
from aeroharvest.analysis.time.simulate import simulate
from aeroharvest.analysis.time.window import window_summary
from aeroharvest.integrators import IntegratorSettings
from aeroharvest.model import Case
from aeroharvest.model.case import check_case
from aeroharvest.results import Outcome
from aeroharvest.status import CycleStatus, FrequencyResponseStatus, LoadStatus
from aeroharvest.validation import ParameterError, check_range

#: What ``P_e`` is, by the kind of case (module docstring).
RESPONSES = ("forced-exact", "forced-settled", "limit-cycle")


@dataclass(frozen=True, kw_only=True)
class LoadSettings:
    """Settings of :func:`optimum_load`.

    Parameters
    ----------
    tolerance : float, optional
        Width of the optimum's final bracket in ``log lambda`` (1e-3: the load to 0.1 %).
    t_end : float, optional
        A forced nonlinear case: the length of each run, ``tau``.
    window : float, optional
        A forced nonlinear case: the final stretch of the run its means are taken over, ``tau``.
    settled : float, optional
        A forced nonlinear case: the largest relative difference of the means of the window's two
        halves for a point to count.
    integrator : IntegratorSettings, optional
        A forced nonlinear case: how each run is integrated (default DOP853, adaptive: a low load
        makes the electrical pole fast, and a fixed step would have to follow it).
    cycle : CycleSettings, optional
        A case without forcing: how each limit cycle is found.

    Raises
    ------
    ParameterError
        If a setting is out of range.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> ah.LoadSettings(tolerance=1e-4).window
    500.0
    """

    #: The kind of quantity (:data:`aeroharvest.model.scales.KINDS`) of each field with a unit:
    #: for an SI case, ``--setting`` gives it in SI (:func:`aeroharvest.units.settings_in_groups`).
    UNITS: ClassVar[Mapping[str, str]] = MappingProxyType({"t_end": "time", "window": "time"})

    tolerance: float = 1e-3
    t_end: float = 2000.0
    window: float = 500.0
    settled: float = 1e-6
    integrator: IntegratorSettings = dataclasses.field(
        default_factory=lambda: IntegratorSettings(method="dop853")
    )
    cycle: CycleSettings = dataclasses.field(default_factory=CycleSettings)

    def __post_init__(self) -> None:
        check_range("load.tolerance", self.tolerance, above=0.0, at_most=1.0)
        check_range("load.t_end", self.t_end, above=0.0)
        check_range(
            "load.window", self.window, above=0.0, at_most=self.t_end, meaning="<= load.t_end"
        )
        check_range("load.settled", self.settled, above=0.0)
        if not isinstance(self.integrator, IntegratorSettings):
            raise ParameterError(
                f"load.integrator = {self.integrator!r} must be IntegratorSettings"
            )
        if not isinstance(self.cycle, CycleSettings):
            raise ParameterError(f"load.cycle = {self.cycle!r} must be CycleSettings")


@dataclass(frozen=True, eq=False)
class LoadMatch(Outcome):
    """The power into the load against the load, and the load that maximises it.

    Parameters
    ----------
    case : Case
        The case (its own ``lambda`` aside).
    speed : float
        ``U / (omega_h b)``.
    response : str
        What ``P_e`` is: ``"forced-exact"``, ``"forced-settled"`` or ``"limit-cycle"``
        (:data:`RESPONSES`).
    loads : numpy.ndarray
        The grid of ``lambda``.
    powers : numpy.ndarray
        ``P_e`` at each load (nan where not established).
    point_status : tuple of str
        Each point's status (``"established"``, or why not).
    optimum_load : float
        The load of largest ``P_e`` (nan unless found).
    optimum_power : float
        ``P_e`` there.
    bracket : tuple of float
        The loads a tolerance away from the optimum on either side, where ``P_e`` was found to be
        lower (its check).
    status : LoadStatus
        ``"found"``, ``"at-bound"``, ``"no-power"``, or ``"not-established"``.
    message : str
        What was found, in words.

    See Also
    --------
    optimum_load : Makes one.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> found = ah.optimum_load("seed-quasi-steady", 2.2, [1e7, 1e8, 1e9, 1e10])
    >>> found.status, found.response, f"{found.optimum_load:.3g}"
    ('found', 'limit-cycle', '3.96e+08')
    >>> bool(found.to_xarray()["P_e"].max() <= found.optimum_power)
    True
    """

    case: Case
    speed: float
    response: str
    loads: np.ndarray
    powers: np.ndarray
    point_status: tuple[str, ...]
    optimum_load: float
    optimum_power: float
    bracket: tuple[float, float]
    status: LoadStatus
    message: str

    __repr__ = display.text_repr
    _repr_html_ = display.html_repr

    def _summary(self) -> display.Summary:
        rows = [
            ("speed", self.speed, display.SPEED),
            ("response", self.response, ""),
            ("loads", len(self.loads), "λ"),
            ("optimum load", self.optimum_load, "λ"),
            ("optimum P_e", self.optimum_power, "m ω_h³ b²"),
        ]
        return display.Summary("LoadMatch", self.status, self.message, rows)

    def to_dict(self) -> dict:
        """Plain-data form.

        Returns
        -------
        dict
            Speed, response, loads, powers, each point's status, the optimum and its bracket,
            status, message and the case.
        """
        return {
            "speed": self.speed,
            "response": self.response,
            "loads": self.loads.tolist(),
            "powers": [None if np.isnan(p) else float(p) for p in self.powers],
            "point_status": list(self.point_status),
            "optimum_load": None if np.isnan(self.optimum_load) else self.optimum_load,
            "optimum_power": None if np.isnan(self.optimum_power) else self.optimum_power,
            "bracket": [None if np.isnan(b) else float(b) for b in self.bracket],
            "status": self.status,
            "message": self.message,
            "case": self.case.to_dict(),
        }

    def to_xarray(self):
        """The power against the load as an ``xarray.Dataset`` over ``lam``.

        Returns
        -------
        xarray.Dataset
            ``P_e`` and ``point_status`` over ``lam``; the optimum, its bracket, the status and
            the case in the attributes.
        """
        import xarray as xr

        return xr.Dataset(
            {"P_e": ("lam", self.powers), "point_status": ("lam", list(self.point_status))},
            coords={"lam": self.loads},
            attrs={
                "analysis": "load-matching",
                "speed": self.speed,
                "response": self.response,
                "optimum_load": self.optimum_load,
                "optimum_power": self.optimum_power,
                "bracket": json.dumps(list(self.bracket)),
                "status": str(self.status),
                "message": self.message,
                "case": json.dumps(self.case.to_dict()),
            },
        )


ESTABLISHED = "established"


def _with_load(case: Case, lam: float) -> Case:
    """``case`` with the load ``lam``."""
    harvester = case.harvester
    assert harvester is not None  # optimum_load refuses a case without one
    return dataclasses.replace(case, harvester=dataclasses.replace(harvester, lam=lam))


def _exact(case: Case, speed: float) -> Callable[[float], tuple[float, str]]:
    """``P_e(lambda)`` of the linear forced response, from the transfer function."""
    forcing = case.forcing
    assert forcing is not None and case.harvester is not None
    inputs = [(k, getattr(forcing, k)) for k in ("plunge_force", "base_acceleration")]

    def power(lam: float) -> tuple[float, str]:
        loaded = _with_load(case, lam)
        if growth_rate(loaded, speed) > 0.0:  # it flutters at this load: no steady response
            return np.nan, f"{FrequencyResponseStatus.UNSTABLE}: the section flutters at this load"
        v = 0.0j
        for kind, amplitude in inputs:
            if amplitude != 0.0:  # the transfer function alone: no resonances asked for
                _, voltage = transfer(loaded, speed, np.array([forcing.frequency]), kind)
                assert voltage is not None
                v += complex(voltage[0]) * amplitude
        return abs(v) ** 2 / (2.0 * lam), ESTABLISHED

    return power


def _settled(case: Case, speed: float, settings: LoadSettings) -> Callable:
    """``P_e(lambda)`` of the forced response in time, over the final window of each run."""

    def power(lam: float) -> tuple[float, str]:
        loaded = _with_load(case, lam)
        run = simulate(loaded, speed=speed, t_end=settings.t_end, integrator=settings.integrator)
        summary = window_summary(run, settings.window)
        if summary is None:
            return np.nan, str(run.status)
        if summary["window_change"] > settings.settled:
            return (
                np.nan,
                f"not settled: the window's halves differ by {summary['window_change']:.2g}",
            )
        return summary["window_means"]["P_e"], ESTABLISHED

    return power


def _cycle(case: Case, speed: float, settings: LoadSettings) -> Callable:
    """``P_e(lambda)`` of the limit cycle at ``speed`` (0 where the motion decays)."""

    def power(lam: float) -> tuple[float, str]:
        loaded = _with_load(case, lam)
        cycle = limit_cycle(loaded, speed=speed, settings=settings.cycle)
        if cycle.status == CycleStatus.DECAYING:
            return 0.0, ESTABLISHED
        if cycle.status != CycleStatus.LIMIT_CYCLE:
            return np.nan, str(cycle.status)
        return cycle.power["P_e"], ESTABLISHED

    return power


def optimum_load(
    case: Case,
    speed: float,
    loads,
    *,
    settings: LoadSettings | None = None,
    progress: Callable[[float, float], None] | None = None,
) -> LoadMatch:
    """The power into the load over ``loads`` and the load that maximises it (module docstring).

    Parameters
    ----------
    case : Case
        A case with a harvester; with a ``[forcing]``, its forced response, else its limit cycle.
    speed : float
        ``U / (omega_h b)``, >= 0.
    loads : array_like
        The grid of ``lambda`` (at least three, positive and increasing; spaced geometrically for
        loads over decades).
    settings : LoadSettings, optional
        The refinement's tolerance and how each point is computed.
    progress : callable, optional
        Called as ``progress(lam, P_e)`` after each load's power (the grid's, then the
        refinement's).

    Returns
    -------
    LoadMatch
        ``P_e`` at every load, each point's status, and the optimum with its status.

    Raises
    ------
    ParameterError
        For a case without a harvester, a negative speed, or a grid that is not at least three
        increasing positive loads.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> case = ah.with_overrides(ah.load_case("seed-quasi-steady"), ["forcing.frequency=0.6",
    ...                          "forcing.plunge_force=1e-3", "structure.delta=0"])
    >>> found = ah.optimum_load(case, 1.0, [1e6, 1e7, 1e8, 1e9, 1e10])
    >>> found.status, found.response
    ('found', 'forced-exact')
    """
    case = check_case(case)
    settings = settings or LoadSettings()
    speed = check_range("speed", speed, at_least=0.0, meaning="U/(omega_h b)")
    if case.harvester is None:
        raise ParameterError(
            f"case {case.name!r} has no harvester: there is no load to match", field="harvester"
        )
    grid = np.asarray(loads, dtype=float)
    if grid.ndim != 1 or grid.size < 3 or not np.all(np.isfinite(grid)) or np.any(grid <= 0):
        raise ParameterError("loads: give at least three positive loads", field="loads")
    if np.any(np.diff(grid) <= 0):
        raise ParameterError("loads must be increasing", field="loads")
    if case.forcing is not None:
        response = "forced-exact" if case.is_linear else "forced-settled"
        power = _exact(case, speed) if case.is_linear else _settled(case, speed, settings)
    else:
        response, power = "limit-cycle", _cycle(case, speed, settings)
    if progress is not None:
        bare = power

        def power(lam: float) -> tuple[float, str]:
            found = bare(lam)
            progress(lam, found[0])
            return found

    points = [power(float(lam)) for lam in grid]
    powers = np.array([p for p, _ in points])
    statuses = tuple(s for _, s in points)
    found = _refined(grid, powers, statuses, power, settings.tolerance)
    return LoadMatch(
        case=case,
        speed=speed,
        response=response,
        loads=grid,
        powers=powers,
        point_status=statuses,
        **found,
    )


def _refined(grid, powers, statuses, power, tolerance: float) -> dict:
    """The optimum: the best grid point, refined between its neighbours by bounded Brent."""
    from scipy.optimize import minimize_scalar

    nothing = {"optimum_load": np.nan, "optimum_power": np.nan, "bracket": (np.nan, np.nan)}
    usable = np.where(np.isnan(powers), -np.inf, powers)
    k = int(np.argmax(usable))
    if not np.isfinite(usable[k]):
        message = "no load gave an established power: " + "; ".join(sorted(set(statuses)))
        return nothing | {"status": LoadStatus.NOT_ESTABLISHED, "message": message}
    if usable[k] <= 0.0 and not np.any(np.isnan(powers)):
        message = "no power at any load: the motion decays at every load of the grid"
        return nothing | {"status": LoadStatus.NO_POWER, "message": message}
    if usable[k] <= 0.0:
        message = "no power at the loads established, and some were not: " + "; ".join(
            sorted({s for s in statuses if s != ESTABLISHED})
        )
        return nothing | {"status": LoadStatus.NOT_ESTABLISHED, "message": message}
    if k in (0, len(grid) - 1):
        end = "lowest" if k == 0 else "highest"
        message = (
            f"P_e = {powers[k]:.6g} is largest at the {end} load, lambda = {grid[k]:.6g}: "
            "the optimum is outside the grid"
        )
        return {
            "optimum_load": np.nan,
            "optimum_power": np.nan,
            "bracket": (float(grid[k]), float(grid[k])),
            "status": LoadStatus.AT_BOUND,
            "message": message,
        }
    if statuses[k - 1] != ESTABLISHED or statuses[k + 1] != ESTABLISHED:
        message = f"a neighbour of the best load, lambda = {grid[k]:.6g}, was not established"
        return nothing | {"status": LoadStatus.NOT_ESTABLISHED, "message": message}
    failures: list[str] = []

    def negative(x: float) -> float:
        value, status = power(float(np.exp(x)))
        if status != ESTABLISHED:
            failures.append(status)
            return np.inf
        return -value

    low, high = np.log(grid[k - 1]), np.log(grid[k + 1])
    result = minimize_scalar(
        negative, bounds=(low, high), method="bounded", options={"xatol": tolerance / 4}
    )
    best = float(np.exp(result.x))
    value = -float(result.fun)
    # the check that defines it: P_e is no larger a tolerance away on either side
    bracket = (best * np.exp(-tolerance), best * np.exp(tolerance))
    sides = [-negative(np.log(side)) for side in bracket]
    if failures or not result.success or value < powers[k]:
        why = "; ".join(sorted(set(failures))) or "the refinement did not improve on the grid"
        message = f"the refinement near lambda = {grid[k]:.6g} failed: {why}"
        return nothing | {"status": LoadStatus.NOT_ESTABLISHED, "message": message}
    if max(sides) > value:
        message = (
            f"P_e at lambda = {best:.8g} is not above its values a tolerance ({tolerance:g} in "
            "log lambda) away: P_e is too flat there, or not accurate enough, to place the "
            "optimum so closely"
        )
        return nothing | {"status": LoadStatus.NOT_ESTABLISHED, "message": message}
    message = (
        f"P_e = {value:.8g} is largest at lambda = {best:.8g}, above its values at "
        f"{bracket[0]:.8g} and {bracket[1]:.8g} (a tolerance {tolerance:g} in log lambda away)"
    )
    failed = [f"{lam:.6g}" for lam, p in zip(grid, powers, strict=True) if np.isnan(p)]
    if failed:  # the largest of those established: say which were not
        message += f"; of the grid, lambda = {', '.join(failed)} were not established"
    return {
        "optimum_load": best,
        "optimum_power": value,
        "bracket": (float(bracket[0]), float(bracket[1])),
        "status": LoadStatus.FOUND,
        "message": message,
    }
