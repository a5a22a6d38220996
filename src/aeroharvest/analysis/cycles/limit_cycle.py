"""Limit cycles: settle, close the orbit by multiple shooting, and measure it.

Steps (each reported in the result):

1. *Settle*: integrate in chunks with the chosen method until the peaks of the signal (``h``)
   change by less than ``settle_rtol`` per cycle over ``settle_cycles`` cycles (the peaks on the
   method's own interpolant: DOP853's and Tsit5's continuous extensions, the cubic Hermite one
   for the others).
2. *Close the orbit*: from the state at the last peak, the multiple-shooting corrector of the
   continuation (:mod:`~aeroharvest.analysis.cycles.shooting`: ``segments`` segments of fixed
   steps of ``tableau``, ``steps_per_cycle`` steps a period), with the phase condition
   ``signal'(y0) = 0``. This removes what is left of the transient; the product of the segments'
   exact derivatives is the monodromy matrix, whose eigenvalues are the Floquet multipliers (the
   trivial one, along the orbit, is the one nearest +1).
3. *Measure*: the amplitudes, the means of Eq. (4) and the energy balance of the closed period, by
   the same compiled run as a branch's points (:mod:`~aeroharvest.analysis.cycles.measures`); one
   period is also integrated with the chosen method and kept (``cycle_t``, ``cycle_y``), and the
   mean power of each nonlinear restoring term over it reported as a check (zero for a closed
   cycle: the terms are conservative).

The energy balance of the cycle is checked: the mean power of the aerodynamic loads on the section,
``<-L_h h' + M_alpha alpha'>``, equals ``P_h + P_alpha + P_e`` (the stored energy returns to itself
over a period). A linear case (no structural nonlinearity) has a limit cycle only exactly at its
Hopf speed: elsewhere it decays or grows at the rate of its critical eigenvalue, and that is the
answer.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from aeroharvest.analysis.cycles.closing import (
    Closure,
    Runs,
    close_orbit,
    log_rate,
    orbit,
    stability_text,
)
from aeroharvest.analysis.cycles.common import CycleSettings, LimitCycle
from aeroharvest.analysis.cycles.measures import FixedCase
from aeroharvest.analysis.linear.eigenvalues import eigenvalues
from aeroharvest.analysis.time.peaks import interpolate_state, peaks_of
from aeroharvest.analysis.time.power import restoring_powers
from aeroharvest.analysis.time.starts import start_state
from aeroharvest.analysis.validity import pitch_warning, with_warnings
from aeroharvest.integrators import Trajectory
from aeroharvest.integrators.kernels import MAX_STEPS, STEP_TOO_SMALL, SUCCESS
from aeroharvest.model import Case
from aeroharvest.model.case import check_case
from aeroharvest.model.forcing import check_unforced
from aeroharvest.status import CycleStatus
from aeroharvest.validation import ParameterError, check_range


def _cycle_result(
    runs: Runs,
    closure: Closure,
    base: dict,
    settled_time: float,
    how: str,
    swing: float,
) -> LimitCycle:
    """The result of a closed (or settled) orbit: its measures, and one period kept."""
    settings: CycleSettings = base["settings"]
    case: Case = base["case"]
    states, period, _ = closure.problem.unpack(closure.x)
    measures = closure.problem.measure(closure.x)
    size = measures.amplitude[settings.signal]
    if size < settings.decay_floor or size < 1e-3 * swing:
        # Newton closed onto the equilibrium (an orbit of any period)
        growth = base["growth_rate"]
        if growth >= 0:  # an unstable equilibrium: the motion does not decay onto it
            return LimitCycle(
                **base,
                status=CycleStatus.NOT_CONVERGED,
                measured_rate=growth,
                message=(
                    f"shooting closed the orbit only onto the equilibrium (amplitude of "
                    f"{settings.signal} {size:.2e}, the motion's {swing:.2e}), which is unstable "
                    f"here (linearised growth rate {growth:.6g} >= 0): no cycle could be "
                    "established; raise lco.max_time or lco.shoot_from, or set lco.shooting = false"
                ),
            )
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
    if closure.multipliers is None and measures.return_residual > 10 * settings.settle_rtol:
        return LimitCycle(
            **base,
            status=CycleStatus.NOT_SETTLED,
            message=(
                f"the peaks settled to {settings.settle_rtol:g} per cycle but the orbit does not "
                f"return to itself (return residual {measures.return_residual:.2e}): turn "
                "shooting on, or tighten settle_rtol"
            ),
        )
    found = pitch_warning(case, measures.amplitude["alpha"])
    warnings = () if found is None else (found,)
    cycle = runs.run(states[0], period, exact_end=True)
    t, y, dy = cycle.t, cycle.y, cycle.derivative
    for array in (t, y, dy):
        array.setflags(write=False)
    return LimitCycle(
        **base,
        status=CycleStatus.LIMIT_CYCLE,
        message=with_warnings(
            f"limit cycle, {how}{stability_text(closure.multipliers, runs.field.smooth)}", warnings
        ),
        warnings=warnings,
        period=float(period),
        amplitude=measures.amplitude,
        power=measures.power,
        aerodynamic_power=measures.aerodynamic_power,
        restoring_power=restoring_powers(case, t, y, dy),
        energy_residual=measures.energy_residual,
        return_residual=measures.return_residual,
        floquet_multipliers=closure.multipliers,
        settled_time=settled_time,
        cycle_t=t,
        cycle_y=y,
    )


def _linearised(case: Case, speed: float) -> tuple[float, float]:
    """The largest growth rate of ``A(U)`` and the period of its critical oscillatory mode."""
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
    return growth, period_guess


def _linear_answer(base: dict, growth: float) -> LimitCycle:
    """A linear section away from its Hopf speed: no cycle, the rate of its critical mode."""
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


class _Settling:
    """The settling march of ``lco``: its state (the time run, the peaks so far, the last
    change per cycle, the shooting attempts) and its steps (:meth:`chunk`, :meth:`close`)."""

    def __init__(
        self, base: dict, index: int, progress: Callable[[float, float], None] | None = None
    ):
        case, speed, settings = base["case"], base["speed"], base["settings"]
        self.base = base
        self.progress = progress
        self.settings: CycleSettings = settings
        self.index = index
        self.runs = Runs(
            case, speed, settings.integrator, settings.displacement_bound, settings.steps_per_cycle
        )
        self.family = FixedCase(case, speed, index, settings.displacement_bound)
        self.y, self.start = start_state(case, speed)
        self.peak_t: list[np.ndarray] = []
        self.peak_v: list[np.ndarray] = []
        self.elapsed = 0.0
        self.last_change = np.inf
        self.failed: Closure | None = None
        self.attempts = 0  # shooting is tried at most three times: a motion that decays goes on

    def peaks(self) -> tuple[np.ndarray, np.ndarray]:
        return np.concatenate(self.peak_t), np.concatenate(self.peak_v)

    def decay_rate(self, times: np.ndarray, heights: np.ndarray) -> tuple[float, str]:
        """The rate of the decay observed, negative, and how it was found: the fit of the last
        ten peaks; where these tiny peaks do not fall (round-off, a beat of two modes), the fit of
        every peak since the start; failing both, the linearised rate (negative here)."""
        for peaks, how in ((10, "fitted"), (len(heights), "fitted (every peak)")):
            rate = log_rate(times[-peaks:], heights[-peaks:])
            if rate is not None and rate < 0:
                return float(rate), how
        return float(self.base["growth_rate"]), "linearised"

    def chunk(self) -> LimitCycle | None:
        """One chunk of the march: the result if it ends the search (a failed run, a decay, a
        closed orbit), else None."""
        settings, index = self.settings, self.index
        run = self.runs.run(self.y, settings.chunk)
        found = peaks_of(run, index)
        self.peak_t.append(found.times + self.elapsed)
        self.peak_v.append(found.values)
        times, heights = self.peaks()
        if run.status in (MAX_STEPS, STEP_TOO_SMALL):
            return LimitCycle(
                **self.base,
                status=CycleStatus.NOT_SETTLED,
                message=f"the integration stopped at t = {self.elapsed + run.t[-1]:.6g}: "
                f"{run.message}",
            )
        if run.status != SUCCESS:
            rate = log_rate(times[-10:], heights[-10:])
            return LimitCycle(
                **self.base,
                status=CycleStatus.UNBOUNDED,
                measured_rate=rate,
                message=f"no limit cycle: {run.message} at t = "
                f"{self.elapsed + run.t[-1]:.6g}; peaks grew at rate "
                f"{rate if rate is not None else float('nan'):.6g}",
            )
        self.elapsed += run.t[-1]
        self.y = run.y[-1]
        swing = float(np.max(np.abs(run.y[:, index])))
        if swing < settings.decay_floor and self.base["growth_rate"] < 0:
            rate, how = self.decay_rate(times, heights)
            return LimitCycle(
                **self.base,
                status=CycleStatus.DECAYING,
                measured_rate=rate,
                message=f"no limit cycle: the motion decays (amplitude of "
                f"{settings.signal} below {settings.decay_floor:g} by t = "
                f"{self.elapsed:.6g}, {how} rate {rate:.6g})",
            )
        if len(heights) < settings.settle_cycles + 1:
            return None
        recent = heights[-(settings.settle_cycles + 1) :]
        self.last_change = float(np.max(np.abs(np.diff(recent))) / abs(recent[-1]))
        return self.close(run, found.times, times, swing)

    def close(self, run: Trajectory, found: np.ndarray, times: np.ndarray, swing: float):
        """Close the orbit by shooting once the motion has nearly settled (or accept the settled
        orbit, without shooting); None to march on."""
        settings = self.settings
        settled = self.last_change < settings.settle_rtol
        if not (settled or (settings.shooting and self.last_change < settings.shoot_from)):
            return None
        y_peak = self.y
        if len(found):
            y_peak = (
                run.interpolate(found[-1])
                if run.interpolant == "dense"
                else interpolate_state(run.t, run.y, run.derivative, found[-1])
            )
        period = float(np.mean(np.diff(times[-(settings.settle_cycles + 1) :])))
        settled_how = (
            f"settled to {self.last_change:.1e} per cycle by t = {self.elapsed:.6g} ({self.start})"
        )
        if settings.shooting and self.attempts < 3:
            self.attempts += 1
            scale = np.max(np.abs(run.y[-int(len(run.t) // 4) :]), axis=0) + 1e-12
            closure = close_orbit(self.family, settings.shooting_settings(), y_peak, period, scale)
            if closure.converged:
                how = f"{settled_how}, orbit closed by shooting to {closure.residual:.1e}"
                return _cycle_result(self.runs, closure, self.base, self.elapsed, how, swing)
            self.failed = closure
            return None
        if settled and not settings.shooting:
            problem, x = orbit(
                self.family, settings.shooting_settings(), y_peak, period, np.ones(len(y_peak))
            )
            closure = Closure(problem, x, False, np.nan)
            return _cycle_result(self.runs, closure, self.base, self.elapsed, settled_how, swing)
        return None

    def run(self) -> LimitCycle:
        """March until the search ends, or ``max_time``."""
        settings = self.settings
        while self.elapsed < settings.max_time:
            found = self.chunk()
            if found is not None:
                return found
            if self.progress is not None:
                self.progress(float(self.elapsed), settings.max_time)
        if self.failed is not None and self.last_change < settings.settle_rtol:
            return LimitCycle(
                **self.base,
                status=CycleStatus.NOT_CONVERGED,
                message=(
                    f"the motion settled to {self.last_change:.1e} per cycle by t = "
                    f"{self.elapsed:.6g}, but shooting closed its orbit only to "
                    f"{self.failed.residual:.2e}, not lco.shooting_tol = "
                    f"{settings.shooting_tol:g}: raise lco.steps_per_cycle, loosen "
                    "lco.shooting_tol, or set lco.shooting = false to accept the settled orbit"
                ),
            )
        return LimitCycle(
            **self.base,
            status=CycleStatus.NOT_SETTLED,
            message=f"the peaks of {settings.signal} still change by {self.last_change:.3g} "
            f"per cycle after t = {self.elapsed:.6g} (growth rate of the linearised "
            f"system {self.base['growth_rate']:.3g}); raise lco.max_time or loosen lco.settle_rtol",
        )


def limit_cycle(
    case: Case,
    *,
    speed: float,
    settings: CycleSettings | None = None,
    progress: Callable[[float, float], None] | None = None,
) -> LimitCycle:
    """Find the limit cycle of ``case`` at ``speed`` from its initial conditions.

    Parameters
    ----------
    case : Case or str
        A :class:`Case`, a case file or a preset name.
    speed : float
        ``U/(omega_h b)``, >= 0.
    settings : CycleSettings, optional
        Integrator, settling criterion, shooting and measures (:class:`CycleSettings`).
    progress : callable, optional
        Called as ``progress(elapsed, max_time)`` after each chunk of the settling that does not
        end it.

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
    check_unforced(case, "a limit cycle")
    settings = settings or CycleSettings()
    speed = check_range("speed", speed, at_least=0.0)
    labels = case.state_labels
    if settings.signal not in labels:
        raise ParameterError(
            f"lco.signal = {settings.signal!r} is not a state: choose one of {', '.join(labels)}"
        )
    growth, period_guess = _linearised(case, speed)
    base = {"case": case, "speed": speed, "growth_rate": growth, "settings": settings}
    if case.is_linear and abs(growth) * period_guess > settings.settle_rtol:
        return _linear_answer(base, growth)
    return _Settling(base, labels.index(settings.signal), progress).run()
