"""Limit cycles: settle, close the orbit by shooting, and take the mean powers of Eq. (4) over it.

Steps (each reported in the result):

1. *Settle*: integrate in chunks with the chosen method until the peaks of the signal (``h``)
   change by less than ``settle_rtol`` per cycle over ``settle_cycles`` cycles.
2. *Close the orbit*: from the state at the last peak, Newton's method on
   ``y(T; y0) - y0 = 0`` with the phase condition ``signal'(y0) = 0`` (shooting). This removes what
   is left of the transient; its Jacobian gives the Floquet multipliers (stability of the cycle).
3. *Means over the exact period*: one period is integrated from the closed orbit and every mean
   is a 4-point Gauss-Legendre quadrature per step on the cubic Hermite interpolant (error about
   ``(omega h)^4 / 720``, far below the quoted digits).

The energy balance of the cycle is checked: the mean power of the aerodynamic loads on the section,
``<-L_h h' + M_alpha alpha'>``, equals ``P_h + P_alpha + P_e`` (the stored energy returns to itself
over a period). A linear case (no structural nonlinearity) has a limit cycle only exactly at its
Hopf speed:
elsewhere it decays or grows at the rate of its critical eigenvalue, and that is the answer.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field

import numpy as np

from aeroharvest import _display
from aeroharvest.analysis.cycles.measures import cycle_measures
from aeroharvest.analysis.linear.eigenvalues import eigenvalues
from aeroharvest.analysis.time.peaks import interpolate_state, peaks
from aeroharvest.analysis.time.simulate import state_bounds
from aeroharvest.analysis.time.starts import start_state
from aeroharvest.integrators import IntegratorSettings, integrate
from aeroharvest.integrators.kernels import MAX_STEPS, STEP_TOO_SMALL, SUCCESS
from aeroharvest.model import AeroelasticSystem, Case
from aeroharvest.model.case import check_case
from aeroharvest.results import Outcome
from aeroharvest.status import CycleStatus
from aeroharvest.validation import ParameterError, check_range

#: Every status of a limit cycle.
STATUSES = tuple(CycleStatus)


@dataclass(frozen=True, kw_only=True)
class CycleSettings:
    """Settings of :func:`limit_cycle`.

    Parameters
    ----------
    integrator : IntegratorSettings, optional
        Method and options (:class:`~aeroharvest.integrators.IntegratorSettings`); default
        ``"rkf45"`` at ``rtol = 1e-10``, ``atol = 1e-12``.
    signal : str, optional
        State whose peaks decide settling and define the Poincare section.
    settle_rtol, settle_cycles : float, int
        Settled when the last ``settle_cycles`` peak-to-peak changes are below ``settle_rtol``
        relative to the peak.
    shoot_from : float, optional
        Try closing the orbit by shooting once the per-cycle change is below this.
    chunk, max_time : float
        Integration chunk and the longest time to wait for settling.
    decay_floor : float, optional
        A signal amplitude below this, with a stable origin, is taken as decaying.
    shooting, shooting_tol : bool, float
        Close the orbit by Newton's method, to this residual (relative to each state's amplitude).
    steps_per_cycle : int, optional
        Adaptive methods: at least this many steps per period on the closed cycle, so that the
        Hermite quadrature between steps stays far below the quoted digits.
    displacement_bound : float, optional
        Largest ``|h|``, ``|alpha|`` before a run counts as unbounded.

    Raises
    ------
    ParameterError
        If a setting is out of range.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> settings = ah.CycleSettings(settle_rtol=1e-5, max_time=20_000.0)
    >>> ah.limit_cycle("seed-quasi-steady", speed=2.1, settings=settings).status
    'limit-cycle'
    """

    integrator: IntegratorSettings = field(
        default_factory=lambda: IntegratorSettings(method="rkf45")
    )
    signal: str = "h"
    settle_rtol: float = 1e-6
    settle_cycles: int = 5
    shoot_from: float = 1e-3
    chunk: float = 500.0
    max_time: float = 50_000.0
    decay_floor: float = 1e-6
    shooting: bool = True
    shooting_tol: float = 1e-10
    steps_per_cycle: int = 512
    displacement_bound: float = 1e3

    def __post_init__(self) -> None:
        if not isinstance(self.integrator, IntegratorSettings):
            raise ParameterError(
                f"lco.integrator = {self.integrator!r} must be an IntegratorSettings"
            )
        check_range("lco.settle_rtol", self.settle_rtol, above=0.0, below=1.0)
        for name in ("settle_cycles", "steps_per_cycle"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int):
                raise ParameterError(f"lco.{name} = {value!r} must be a whole number")
        check_range("lco.settle_cycles", self.settle_cycles, at_least=2)
        if not isinstance(self.shooting, bool):
            raise ParameterError(f"lco.shooting = {self.shooting!r} must be true or false")
        if isinstance(self.displacement_bound, bool) or not self.displacement_bound > 0:
            raise ParameterError(
                f"lco.displacement_bound = {self.displacement_bound!r} is out "
                "of range: allowed is > 0"
            )
        check_range("lco.shoot_from", self.shoot_from, above=0.0, below=1.0)
        check_range("lco.chunk", self.chunk, above=0.0)
        check_range("lco.max_time", self.max_time, at_least=self.chunk)
        check_range("lco.decay_floor", self.decay_floor, above=0.0)
        check_range("lco.shooting_tol", self.shooting_tol, above=0.0)
        check_range("lco.steps_per_cycle", self.steps_per_cycle, at_least=16)


@dataclass(frozen=True, kw_only=True, eq=False)
class LimitCycle(Outcome):
    """Result of :func:`limit_cycle`.

    ``status`` is one of ``"limit-cycle"``, ``"decaying"``, ``"unbounded"``, ``"not-settled"``.
    For a limit cycle: ``period`` (in ``tau``), ``amplitude`` (half the peak-to-peak of every state
    over a cycle), ``power`` (means over whole periods of ``P_h = zeta_h h'^2``,
    ``P_alpha = zeta_alpha alpha'^2``, ``P_e = v^2/lambda``), ``aerodynamic_power`` (mean power of
    the aerodynamic loads), ``energy_residual`` (``(aero - sum(power)) / aero``),
    ``return_residual`` (``max |y(T) - y(0)|`` over the amplitudes: the Poincare return) and the
    ``floquet_multipliers``; ``restoring_power`` is the mean power of each nonlinear restoring
    term (zero over a cycle: they are conservative), part of the energy balance. ``growth_rate`` is the largest real part of the eigenvalues of
    ``A(U)``; for decaying and unbounded motions ``measured_rate`` is fitted to the peaks.

    Parameters
    ----------
    case : Case
        The case.
    speed : float
        ``U/(omega_h b)``.
    status : CycleStatus
        ``"limit-cycle"``, ``"decaying"``, ``"unbounded"``, ``"not-settled"`` or ``"not-converged"``.
    message : str
        What was found, in words.
    growth_rate : float
        Largest ``Re s`` of the eigenvalues of ``A(U)`` (over ``omega_h``).
    settings : CycleSettings
        The settings used.
    period : float or None, optional
        Period, in ``tau = omega_h t``.
    amplitude : Mapping of str to float, optional
        Half the peak-to-peak of every state over the cycle.
    power : Mapping of str to float, optional
        Means over whole periods of ``P_h``, ``P_alpha`` and (with a harvester) ``P_e``.
    aerodynamic_power : float or None, optional
        Mean power of the aerodynamic loads.
    restoring_power : Mapping of str to float, optional
        Mean power of each nonlinear restoring term (about 0).
    energy_residual : float or None, optional
        ``(aero - sum(power)) / aero``.
    return_residual : float or None, optional
        ``max |y(T) - y(0)|`` over the amplitudes.
    floquet_multipliers : numpy.ndarray or None, optional
        The multipliers of the closed cycle.
    measured_rate : float or None, optional
        Decaying and unbounded motions: the rate fitted to the peaks.
    settled_time : float or None, optional
        When the motion settled, ``tau``.
    cycle_t, cycle_y : numpy.ndarray or None, optional
        One closed period: times and states.

    See Also
    --------
    limit_cycle : Makes one.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> cycle = ah.limit_cycle("seed-quasi-steady", speed=2.1)
    >>> cycle.status, round(cycle.period, 3), round(cycle.amplitude["h"], 4)
    ('limit-cycle', 9.729, 0.1091)
    >>> f"{cycle.power['P_e']:.3e}"
    '1.293e-05'
    """

    case: Case
    speed: float
    status: CycleStatus
    message: str
    growth_rate: float
    settings: CycleSettings
    period: float | None = None
    amplitude: Mapping[str, float] = field(default_factory=dict)
    power: Mapping[str, float] = field(default_factory=dict)
    aerodynamic_power: float | None = None
    restoring_power: Mapping[str, float] = field(default_factory=dict)
    energy_residual: float | None = None
    return_residual: float | None = None
    floquet_multipliers: np.ndarray | None = None
    measured_rate: float | None = None
    settled_time: float | None = None
    cycle_t: np.ndarray | None = None
    cycle_y: np.ndarray | None = None

    __repr__ = _display.text_repr
    _repr_html_ = _display.html_repr

    def _summary(self) -> _display.Summary:
        rows = [
            ("speed", self.speed, _display.SPEED),
            ("period", self.period, _display.TIME),
            ("amplitude", self.amplitude, "half peak-to-peak, per state"),
            ("power", self.power, _display.POWER),
            ("energy_residual", self.energy_residual, "relative"),
            ("growth_rate", self.growth_rate, "Re s / ω_h of A(U)"),
        ]
        return _display.Summary("LimitCycle", self.status, self.message, rows)

    @property
    def labels(self) -> tuple[str, ...]:
        """State labels.

        Returns
        -------
        tuple of str
            The case's state labels, in state order.
        """
        return self.case.state_labels

    def to_dict(self) -> dict:
        """Plain-data form (the CLI's JSON).

        Returns
        -------
        dict
            Status, message, period, amplitudes, powers, residuals, multipliers, settings and case.
        """
        multipliers = None
        if self.floquet_multipliers is not None:
            multipliers = [[float(m.real), float(m.imag)] for m in self.floquet_multipliers]
        return {
            "status": self.status,
            "message": self.message,
            "speed": self.speed,
            "period": self.period,
            "amplitude": dict(self.amplitude),
            "power": dict(self.power),
            "aerodynamic_power": self.aerodynamic_power,
            "restoring_power": dict(self.restoring_power),
            "energy_residual": self.energy_residual,
            "return_residual": self.return_residual,
            "floquet_multipliers": multipliers,
            "growth_rate": self.growth_rate,
            "measured_rate": self.measured_rate,
            "settled_time": self.settled_time,
            "settings": asdict(self.settings),
            "case": self.case.to_dict(),
        }

    def to_xarray(self):
        """The closed cycle as an ``xarray.Dataset`` over ``time`` (empty without a cycle).

        Returns
        -------
        xarray.Dataset
            The states of one period over ``time``; the scalar results (JSON) and the case in the
            attributes.
        """
        import xarray as xr

        data = {}
        coords = {}
        if self.cycle_t is not None:
            coords["time"] = self.cycle_t
            data = {lab: ("time", self.cycle_y[:, i]) for i, lab in enumerate(self.labels)}
        scalars = {k: v for k, v in self.to_dict().items() if k not in ("case", "settings")}
        return xr.Dataset(
            data,
            coords=coords,
            attrs={
                "analysis": "limit-cycle",
                "status": str(self.status),
                "message": self.message,
                "result": json.dumps(scalars),
                "case": json.dumps(self.case.to_dict()),
            },
        )

    def to_pandas(self):
        """The closed cycle as a ``pandas.DataFrame`` (through :meth:`to_xarray`).

        Returns
        -------
        pandas.DataFrame
            One column per state, indexed by time.
        """
        return self.to_xarray().to_dataframe()


class _Problem:
    """The ODE of a case at one speed, with the integrator settings bound."""

    def __init__(self, case: Case, speed: float, settings: CycleSettings):
        self.system = AeroelasticSystem(case)
        self.field = self.system.vector_field(speed)
        self.settings = settings
        self.bounds = state_bounds(case, settings.displacement_bound)

    def rhs(self, y: np.ndarray) -> np.ndarray:
        return self.field(y)

    def run(self, y0: np.ndarray, t_end: float, *, exact_end: bool = False):
        integrator = self.settings.integrator
        if integrator.method == "rk4":
            steps = max(1, int(round(t_end / integrator.dt)))
            dt = t_end / steps if exact_end else integrator.dt
            integrator = integrator.replace(dt=dt)
            t_end = steps * dt
        elif exact_end:  # a cycle: fine enough for the quadrature between steps
            integrator = integrator.replace(max_step=t_end / self.settings.steps_per_cycle)
        return integrate(self.field, y0, t_end=t_end, settings=integrator, bound=self.bounds)


def _log_rate(times: np.ndarray, values: np.ndarray) -> float | None:
    """Exponential rate fitted to peak heights, ignoring peaks decayed to integration noise."""
    size = np.abs(values)
    keep = size > 1e-9 * size.max() if size.size else size > 0
    if keep.sum() < 3:
        return None
    slope, _ = np.polyfit(times[keep], np.log(np.abs(values[keep])), 1)
    return float(slope)


@dataclass(frozen=True, eq=False)
class _Shot:
    """Where Newton's method on the return map ended: the orbit, whether it met the tolerance
    (and then the Floquet multipliers), and the residual it reached."""

    y0: np.ndarray
    period: float
    converged: bool
    residual: float
    multipliers: np.ndarray | None = None


def _shoot(
    problem: _Problem, y0: np.ndarray, period: float, index: int, scale: np.ndarray, tol: float
) -> _Shot | None:
    """Newton on ``(y0, T)``: ``(y(T) - y0)/scale = 0`` and ``f(y0)[index] = 0``, until the
    residual is below ``tol`` (checked after the last update too); the monodromy (by finite
    differences of the flow) at the converged orbit gives the multipliers. None if a run fails."""
    n = len(y0)
    y0, period = y0.copy(), float(period)

    def residual_at(y_start, duration):
        end = problem.run(y_start, duration, exact_end=True)
        if end.status != SUCCESS:
            return None
        f0 = problem.rhs(y_start)
        values = np.concatenate([(end.y[-1] - y_start) / scale, [f0[index] / scale[index]]])
        return end, values

    def monodromy_at(y_start, duration, y_end):
        out = np.empty((n, n))
        for j in range(n):
            step = 1e-6 * scale[j]
            bumped = y_start.copy()
            bumped[j] += step
            run_j = problem.run(bumped, duration, exact_end=True)
            if run_j.status != SUCCESS:
                return None
            out[:, j] = (run_j.y[-1] - y_end) / step
        return out

    norm = np.inf
    for _ in range(12):
        found = residual_at(y0, period)
        if found is None:
            return None
        end, residual = found
        norm = float(np.max(np.abs(residual)))
        monodromy = monodromy_at(y0, period, end.y[-1])
        if monodromy is None:
            return None
        if norm < tol:
            multipliers = np.linalg.eigvals(monodromy)
            return _Shot(y0, period, True, norm, multipliers[np.argsort(-np.abs(multipliers))])
        jac = np.zeros((n + 1, n + 1))
        jac[:n, :n] = (monodromy - np.eye(n)) * (scale[None, :] / scale[:, None])
        jac[:n, n] = end.derivative[-1] / scale
        jac[n, :n] = problem.field.jacobian(y0)[index] * scale / scale[index]
        try:
            delta = np.linalg.solve(jac, -residual)
        except np.linalg.LinAlgError:
            return _Shot(y0, period, False, norm)
        y_new, period_new = y0 + delta[:n] * scale, period + delta[n]
        if not np.all(np.isfinite(y_new)) or period_new <= 0:
            return _Shot(y0, period, False, norm)
        y0, period = y_new, float(period_new)
    found = residual_at(y0, period)  # the last update is checked, not assumed
    if found is None:
        return None
    end, residual = found
    norm = float(np.max(np.abs(residual)))
    if norm < tol:
        monodromy = monodromy_at(y0, period, end.y[-1])
        if monodromy is None:
            return None
        multipliers = np.linalg.eigvals(monodromy)
        return _Shot(y0, period, True, norm, multipliers[np.argsort(-np.abs(multipliers))])
    return _Shot(y0, period, False, norm)


def _cycle_result(
    case, speed, settings, problem, y0, period, growth, multipliers, settled_time, how: str, swing
) -> LimitCycle:
    cycle = problem.run(y0, period, exact_end=True)
    t, y, dy = cycle.t, cycle.y, cycle.derivative
    for array in (t, y, dy):
        array.setflags(write=False)
    measures = cycle_measures(case, speed, t, y, dy)
    base = {"case": case, "speed": speed, "growth_rate": growth, "settings": settings}
    size = measures.amplitude[settings.signal]
    if size < settings.decay_floor or size < 1e-3 * swing:
        # Newton closed onto the equilibrium (an orbit of any period): the motion decays
        return LimitCycle(
            **base,
            status=CycleStatus.DECAYING,
            measured_rate=growth,
            message=(
                f"no limit cycle: the orbit closes only onto the equilibrium (amplitude of "
                f"{settings.signal} {size:.2e}, the motion's {swing:.2e}); the motion decays at "
                f"the linearised rate {growth:.6g}"
            ),
        )
    if multipliers is None and measures.return_residual > 10 * settings.settle_rtol:
        return LimitCycle(
            **base,
            status=CycleStatus.NOT_SETTLED,
            message=(
                f"the peaks settled to {settings.settle_rtol:g} per cycle but the orbit does not "
                f"return to itself (return residual {measures.return_residual:.2e}): turn "
                "shooting on, or tighten settle_rtol"
            ),
        )
    stable = ""
    if multipliers is not None:
        others = multipliers[np.argsort(np.abs(np.abs(multipliers) - 1.0))][1:]
        stable = (
            " (stable: Floquet multipliers inside the unit circle)"
            if np.all(np.abs(others) < 1.0)
            else " (unstable cycle)"
        )
        if not problem.field.smooth:
            stable += (
                "; non-smooth (freeplay): the multipliers are finite differences of the flow "
                "with every switch located, and the field is continuous across the switches, "
                "so no saltation term enters"
            )
    return LimitCycle(
        case=case,
        speed=speed,
        status=CycleStatus.LIMIT_CYCLE,
        growth_rate=growth,
        settings=settings,
        message=f"limit cycle, {how}{stable}",
        period=float(period),
        amplitude=measures.amplitude,
        power=measures.power,
        aerodynamic_power=measures.aerodynamic_power,
        restoring_power=measures.restoring_power,
        energy_residual=measures.energy_residual,
        return_residual=measures.return_residual,
        floquet_multipliers=multipliers,
        settled_time=settled_time,
        cycle_t=t,
        cycle_y=y,
    )


def limit_cycle(case: Case, *, speed: float, settings: CycleSettings | None = None) -> LimitCycle:
    """Find the limit cycle of ``case`` at ``speed`` from its initial conditions.

    Parameters
    ----------
    case : Case or str
        A :class:`Case`, a case file or a preset name.
    speed : float
        ``U/(omega_h b)``, >= 0.
    settings : CycleSettings, optional
        Integrator, settling criterion, shooting and quadrature (:class:`CycleSettings`).

    Returns
    -------
    LimitCycle
        ``status`` ``"limit-cycle"`` with the period, amplitudes, the means of Eq. (4)
        (``P_h = zeta_h h'^2``, ``P_alpha = zeta_alpha alpha'^2``, ``P_e = v^2/lambda``), the
        energy and return residuals and the Floquet multipliers; or ``"decaying"``,
        ``"unbounded"`` (with rates) or ``"not-settled"`` (with why). None of these is an
        exception; see the module docstring for the method.

    Raises
    ------
    ParameterError
        If ``speed`` is negative, the signal is not a state, or the case is not valid.

    See Also
    --------
    continue_cycles : The branch of cycles over a parameter.
    hopf : The Hopf point the cycles branch off from.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> cycle = ah.limit_cycle("seed-quasi-steady", speed=2.1)
    >>> cycle.status, round(cycle.period, 3)
    ('limit-cycle', 9.729)
    >>> abs(cycle.energy_residual) < 1e-8
    True
    >>> ah.limit_cycle("seed-quasi-steady", speed=1.5).status
    'decaying'
    """
    case = check_case(case)
    settings = settings or CycleSettings()
    speed = check_range("speed", speed, at_least=0.0)
    labels = case.state_labels
    if settings.signal not in labels:
        raise ParameterError(
            f"lco.signal = {settings.signal!r} is not a state: choose one of {', '.join(labels)}"
        )
    index = labels.index(settings.signal)
    values = eigenvalues(case, speed)
    if speed == 0.0 and case.aero.state_labels:
        # At rest the lag states have eigenvalue 0 exactly and carry no load: leave them out.
        values = values[np.argsort(np.abs(values))[len(case.aero.state_labels) :]]
    growth = float(values.real.max())
    oscillatory = values[np.abs(values.imag) > 1e-9]
    period_guess = (
        2 * np.pi / abs(oscillatory[np.argmax(oscillatory.real)].imag)
        if len(oscillatory)
        else np.inf
    )
    base = {"case": case, "speed": speed, "growth_rate": growth, "settings": settings}

    if case.is_linear and abs(growth) * period_guess > settings.settle_rtol:
        if growth < 0:
            return LimitCycle(
                **base,
                status=CycleStatus.DECAYING,
                measured_rate=growth,
                message=f"no limit cycle: the linear section decays at rate "
                f"{growth:.6g} (below its flutter speed)",
            )
        return LimitCycle(
            **base,
            status=CycleStatus.UNBOUNDED,
            measured_rate=growth,
            message=f"no limit cycle: the linear section grows without bound at "
            f"rate {growth:.6g} (above its flutter speed)",
        )

    problem = _Problem(case, speed, settings)
    y, start = start_state(case, speed)
    peak_t: list[np.ndarray] = []
    peak_v: list[np.ndarray] = []
    elapsed = 0.0
    last_change = np.inf
    failed_shot: _Shot | None = None
    attempts = 0  # shooting is tried at most three times: a motion that still decays goes on
    while elapsed < settings.max_time:
        run = problem.run(y, settings.chunk)
        found = peaks(run.t, run.y[:, index], run.derivative[:, index])
        peak_t.append(found.times + elapsed)
        peak_v.append(found.values)
        times, heights = np.concatenate(peak_t), np.concatenate(peak_v)
        if run.status in (MAX_STEPS, STEP_TOO_SMALL):
            return LimitCycle(
                **base,
                status=CycleStatus.NOT_SETTLED,
                message=f"the integration stopped at t = {elapsed + run.t[-1]:.6g}: {run.message}",
            )
        if run.status != SUCCESS:
            rate = _log_rate(times[-10:], heights[-10:])
            return LimitCycle(
                **base,
                status=CycleStatus.UNBOUNDED,
                measured_rate=rate,
                message=f"no limit cycle: {run.message} at t = "
                f"{elapsed + run.t[-1]:.6g}; peaks grew at rate "
                f"{rate if rate is not None else float('nan'):.6g}",
            )
        elapsed += run.t[-1]
        y = run.y[-1]
        swing = np.max(np.abs(run.y[:, index]))
        if swing < settings.decay_floor and growth < 0:
            rate = _log_rate(times[-10:], heights[-10:])
            return LimitCycle(
                **base,
                status=CycleStatus.DECAYING,
                measured_rate=rate,
                message=f"no limit cycle: the motion decays (amplitude of "
                f"{settings.signal} below {settings.decay_floor:g} by t = "
                f"{elapsed:.6g}, rate {rate if rate else growth:.6g})",
            )
        if len(heights) < settings.settle_cycles + 1:
            continue
        recent = heights[-(settings.settle_cycles + 1) :]
        last_change = float(np.max(np.abs(np.diff(recent))) / abs(recent[-1]))
        settled = last_change < settings.settle_rtol
        if not (settled or (settings.shooting and last_change < settings.shoot_from)):
            continue
        y_peak = (
            interpolate_state(run.t, run.y, run.derivative, found.times[-1]) if len(found) else y
        )
        period = float(np.mean(np.diff(times[-(settings.settle_cycles + 1) :])))
        if settings.shooting and attempts < 3:
            attempts += 1
            scale = np.max(np.abs(run.y[-int(len(run.t) // 4) :]), axis=0) + 1e-12
            shot = _shoot(problem, y_peak, period, index, scale, settings.shooting_tol)
            if shot is not None and shot.converged:
                how = (
                    f"settled to {last_change:.1e} per cycle by t = {elapsed:.6g} ({start}), "
                    f"orbit closed by shooting to {shot.residual:.1e}"
                )
                return _cycle_result(
                    case,
                    speed,
                    settings,
                    problem,
                    shot.y0,
                    shot.period,
                    growth,
                    shot.multipliers,
                    elapsed,
                    how,
                    swing,
                )
            failed_shot = shot
            continue
        if settled and not settings.shooting:
            how = f"settled to {last_change:.1e} per cycle by t = {elapsed:.6g} ({start})"
            return _cycle_result(
                case, speed, settings, problem, y_peak, period, growth, None, elapsed, how, swing
            )
    if failed_shot is not None and last_change < settings.settle_rtol:
        return LimitCycle(
            **base,
            status=CycleStatus.NOT_CONVERGED,
            message=(
                f"the motion settled to {last_change:.1e} per cycle by t = {elapsed:.6g}, but "
                f"shooting closed its orbit only to {failed_shot.residual:.2e}, not "
                f"lco.shooting_tol = {settings.shooting_tol:g}: tighten the integrator's rtol, "
                "loosen shooting_tol, or set shooting = false to accept the settled orbit"
            ),
        )
    return LimitCycle(
        **base,
        status=CycleStatus.NOT_SETTLED,
        message=f"the peaks of {settings.signal} still change by {last_change:.3g} "
        f"per cycle after t = {elapsed:.6g} (growth rate of the linearised "
        f"system {growth:.3g}); raise lco.max_time or loosen settle_rtol",
    )
