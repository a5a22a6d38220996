"""The limit-cycle analysis's settings (:class:`CycleSettings`) and result (:class:`LimitCycle`)."""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from types import MappingProxyType
from typing import ClassVar

import numpy as np

from aeroharvest import display
from aeroharvest.analysis.cycles.shooting import ShootingSettings
from aeroharvest.integrators import IntegratorSettings
from aeroharvest.integrators.driver import MAX_TIME
from aeroharvest.integrators.tableaus import TABLEAUS
from aeroharvest.model import Case
from aeroharvest.results import Outcome
from aeroharvest.status import CycleStatus
from aeroharvest.validation import ParameterError, check_choice, check_range

#: Every status of a limit cycle.
STATUSES = tuple(CycleStatus)


#: Newton's iterations at most when the orbit is closed.
SHOOTING_ITERATIONS = 12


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
        Close the orbit by multiple shooting (Newton's method), to this residual (relative to
        each state's amplitude).
    segments : int, optional
        Shooting segments per period.
    tableau : str, optional
        The Runge-Kutta method of the shooting and of the cycle's measures (fixed steps; a name of
        :data:`aeroharvest.integrators.TABLEAUS`).
    steps_per_cycle : int, optional
        Steps per period of the shooting and of the measures (Tsitouras 5(4) with 512 closes the
        seed case's cycle to about ``1e-10``), and at least as many adaptive steps on the period
        kept in ``cycle_t``, ``cycle_y``.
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

    #: The kind of quantity (:data:`aeroharvest.model.scales.KINDS`) of each field with a unit:
    #: for an SI case, ``--setting`` gives it in SI (:func:`aeroharvest.units.settings_in_groups`).
    UNITS: ClassVar[Mapping[str, str]] = MappingProxyType({"chunk": "time", "max_time": "time"})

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
    segments: int = 4
    tableau: str = "tsit5"
    steps_per_cycle: int = 512
    displacement_bound: float = 1e3

    def __post_init__(self) -> None:
        if not isinstance(self.integrator, IntegratorSettings):
            raise ParameterError(
                f"lco.integrator = {self.integrator!r} must be an IntegratorSettings"
            )
        check_range("lco.settle_rtol", self.settle_rtol, above=0.0, below=1.0)
        for name in ("settle_cycles", "steps_per_cycle", "segments"):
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
        check_range(
            "lco.max_time",
            self.max_time,
            at_least=self.chunk,
            at_most=MAX_TIME,
            meaning="no shorter than lco.chunk",
        )
        check_range("lco.decay_floor", self.decay_floor, above=0.0)
        check_range("lco.shooting_tol", self.shooting_tol, above=0.0)
        check_range("lco.steps_per_cycle", self.steps_per_cycle, at_least=16)
        check_range(
            "lco.segments",
            self.segments,
            at_least=1,
            at_most=self.steps_per_cycle,
            meaning="at most lco.steps_per_cycle",
        )
        check_choice("lco.tableau", self.tableau, tuple(TABLEAUS))

    def shooting_settings(self) -> ShootingSettings:
        """The multiple shooting that closes the orbits, from these settings.

        Returns
        -------
        ShootingSettings
            ``steps_per_cycle`` steps of ``tableau`` a period over ``segments`` segments, Newton
            to ``shooting_tol`` in at most :data:`SHOOTING_ITERATIONS` iterations.
        """
        return ShootingSettings(
            segments=self.segments,
            steps_per_segment=-(-self.steps_per_cycle // self.segments),
            tableau=self.tableau,
            tolerance=self.shooting_tol,
            max_iterations=SHOOTING_ITERATIONS,
        )


@dataclass(frozen=True, kw_only=True, eq=False)
class LimitCycle(Outcome):
    """Result of :func:`limit_cycle`.

    ``status`` is one of ``"limit-cycle"``, ``"decaying"``, ``"unbounded"``, ``"not-settled"``,
    ``"not-converged"``.
    For a limit cycle: ``period`` (in ``tau``), ``amplitude`` (half the peak-to-peak of every state
    over a cycle), ``power`` (means over whole periods of ``P_h = zeta_h h'^2``,
    ``P_alpha = zeta_alpha alpha'^2``, ``P_e = v^2/lambda``), ``aerodynamic_power`` (mean power of
    the aerodynamic loads), ``energy_residual`` (:mod:`~aeroharvest.analysis.cycles.measures`),
    ``return_residual`` (``max |y(T) - y(0)|`` over the amplitudes: the Poincare return) and the
    ``floquet_multipliers`` (the trivial one, nearest +1, first); ``restoring_power`` is the mean
    power of each nonlinear restoring term over the period kept (zero over a cycle: they are
    conservative), a check. ``growth_rate`` is the largest real part of the eigenvalues of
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
        The work of the aerodynamic loads not dissipated, relative
        (:mod:`~aeroharvest.analysis.cycles.measures`).
    return_residual : float or None, optional
        ``max |y(T) - y(0)|`` over the amplitudes.
    floquet_multipliers : numpy.ndarray or None, optional
        The multipliers of the closed cycle: the trivial one (nearest +1) first, then the others
        by decreasing modulus.
    measured_rate : float or None, optional
        Decaying and unbounded motions: the rate fitted to the peaks.
    settled_time : float or None, optional
        When the motion settled, ``tau``.
    cycle_t, cycle_y : numpy.ndarray or None, optional
        One closed period: times and states.
    warnings : tuple of str, optional
        Where the cycle leaves the model's validity (a pitch amplitude beyond
        ``aero.max_pitch``).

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
    warnings: tuple[str, ...] = ()

    __repr__ = display.text_repr
    _repr_html_ = display.html_repr

    def _summary(self) -> display.Summary:
        rows = [
            ("speed", self.speed, display.SPEED),
            ("period", self.period, display.TIME),
            ("amplitude", self.amplitude, "half peak-to-peak, per state"),
            ("power", self.power, display.POWER),
            ("energy_residual", self.energy_residual, "relative"),
            ("growth_rate", self.growth_rate, "Re s / ω_h of A(U)"),
        ]
        return display.Summary("LimitCycle", self.status, self.message, rows)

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
            "warnings": list(self.warnings),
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
            assert self.cycle_y is not None  # a closed period keeps its times and its states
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
