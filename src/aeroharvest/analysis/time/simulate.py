"""Time histories of a case at a given speed, with any of the integrators."""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np

from aeroharvest import display
from aeroharvest.analysis.validity import pitch_warning, with_warnings
from aeroharvest.integrators import IntegratorSettings, Trajectory, integrate, kernels
from aeroharvest.model import AeroelasticSystem, Case
from aeroharvest.results import Outcome
from aeroharvest.status import RunStatus
from aeroharvest.validation import ParameterError, check_range

#: The status of a run by the compiled kernels' status code.
STATUS_NAMES = {
    kernels.SUCCESS: RunStatus.COMPLETED,
    kernels.NON_FINITE: RunStatus.NON_FINITE,
    kernels.OUT_OF_BOUNDS: RunStatus.OUT_OF_BOUNDS,
    kernels.MAX_STEPS: RunStatus.MAX_STEPS,
    kernels.STEP_TOO_SMALL: RunStatus.STEP_TOO_SMALL,
    kernels.STOPPED: RunStatus.INTERRUPTED,
}

#: Default bound on |h| (semichords) and |alpha| (rad): past it the motion is taken as unbounded.
DISPLACEMENT_BOUND = 1e3


def _check_bound(value: float) -> None:
    if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
        raise ParameterError(
            f"displacement_bound = {value!r} is out of range: allowed is > 0 (inf for no bound)"
        )


def state_bounds(case: Case, displacement_bound: float = DISPLACEMENT_BOUND) -> np.ndarray:
    """Per-state bounds: ``displacement_bound`` on ``h`` and ``alpha``, none on the rest."""
    _check_bound(displacement_bound)
    labels = AeroelasticSystem(case).driven_labels  # with a forcing's phase states
    bounds = np.full(len(labels), np.inf)
    bounds[[labels.index("h"), labels.index("alpha")]] = displacement_bound
    return bounds


@dataclass(frozen=True, kw_only=True, eq=False)
class TimeHistory(Outcome):
    """A simulated time history: ``t``, ``y`` (times x states) with ``labels``, and its status.

    ``status`` is ``"completed"`` or why the run stopped early (``"non-finite"``,
    ``"out-of-bounds"``, ``"max-steps"``, ``"step-too-small"``); what was computed is kept.
    ``derivative`` (``f(y)`` at the samples) is computed on first use where the integrator did not
    keep it; :meth:`interpolate` evaluates the method's own interpolant between samples.
    ``trajectory`` is the integrator's result the history was made from.

    Parameters
    ----------
    case : Case
        The case simulated.
    speed : float
        ``U/(omega_h b)``.
    t : numpy.ndarray
        Sample times, ``tau = omega_h t``, shape ``(m,)``.
    y : numpy.ndarray
        States at the samples, shape ``(m, n)``, columns in the order of ``labels``.
    labels : tuple of str
        State labels (``h`` in semichords, ``alpha`` in radians, their rates, lag states, ``v``).
    status : RunStatus
        ``"completed"``, or why the run stopped early.
    message : str
        The status in words.
    method : str
        The integrator's name.
    settings : dict, optional
        The run's settings and step counts.
    trajectory : Trajectory
        The integrator's result.
    warnings : tuple of str, optional
        Where the run leaves the model's validity (a pitch beyond ``aero.max_pitch``).

    See Also
    --------
    aeroharvest.simulate : Makes one.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> run = ah.simulate("seed-quasi-steady", speed=2.1, t_end=50.0)
    >>> run.status, run.y.shape, run.labels
    ('completed', (2501, 5), ('h', 'alpha', 'h_dot', 'alpha_dot', 'v'))
    >>> round(float(run["h"][0]), 3)
    0.1
    """

    case: Case
    speed: float
    t: np.ndarray
    y: np.ndarray
    labels: tuple[str, ...]
    status: RunStatus
    message: str
    method: str
    settings: dict = field(default_factory=dict)
    trajectory: Trajectory = field(repr=False)
    warnings: tuple[str, ...] = ()

    __repr__ = display.text_repr
    _repr_html_ = display.html_repr

    def _summary(self) -> display.Summary:
        rows = [
            ("speed", self.speed, display.SPEED),
            ("method", self.method, ""),
            ("samples", len(self.t), ""),
            ("t_end", float(self.t[-1]) if len(self.t) else None, display.TIME),
            ("states", ", ".join(self.labels), ""),
        ]
        return display.Summary("TimeHistory", self.status, self.message, rows)

    @property
    def derivative(self) -> np.ndarray:
        """``f(y)`` at every sample (read-only).

        Returns
        -------
        numpy.ndarray
            ``f(y)``, the same shape as ``y``.
        """
        slopes = self.trajectory.derivative
        slopes.setflags(write=False)
        return slopes

    def interpolate(self, times: np.ndarray | float) -> np.ndarray:
        """The state at ``times`` (see :meth:`aeroharvest.integrators.Trajectory.interpolate`).

        Parameters
        ----------
        times : numpy.ndarray or float
            Times within the run, ``tau``.

        Returns
        -------
        numpy.ndarray
            The states at ``times``, shape ``(len(times), n)`` (``(n,)`` for one time).
        """
        return self.trajectory.interpolate(times)

    def __getitem__(self, label: str) -> np.ndarray:
        """The history of one state, by label."""
        try:
            return self.y[:, self.labels.index(label)]
        except ValueError:
            raise KeyError(f"no state {label!r}; states are {', '.join(self.labels)}") from None

    def to_dict(self) -> dict:
        """Plain-data form: the run's summary (the history itself is in :meth:`to_xarray`).

        Returns
        -------
        dict
            Status, message, speed, method, samples, end time, final state, settings and case.
        """
        return {
            "status": self.status,
            "message": self.message,
            "speed": self.speed,
            "method": self.method,
            "samples": len(self.t),
            "t_end": float(self.t[-1]) if len(self.t) else None,
            "final_state": dict(zip(self.labels, self.y[-1].tolist(), strict=True)),
            "warnings": list(self.warnings),
            "settings": dict(self.settings),
            "case": self.case.to_dict(),
        }

    def to_xarray(self):
        """The history as an ``xarray.Dataset``: one variable per state over ``time``.

        Returns
        -------
        xarray.Dataset
            The states over ``time``; speed, status, message, method, settings and case in the
            attributes.
        """
        import xarray as xr

        data = {label: ("time", self.y[:, i]) for i, label in enumerate(self.labels)}
        return xr.Dataset(
            data,
            coords={"time": self.t},
            attrs={
                "analysis": "time-history",
                "speed": self.speed,
                "status": self.status,
                "message": self.message,
                "method": self.method,
                "settings": json.dumps(self.settings),
                "case": json.dumps(self.case.to_dict()),
            },
        )

    def to_pandas(self):
        """The history as a ``pandas.DataFrame`` (through :meth:`to_xarray`).

        Returns
        -------
        pandas.DataFrame
            One column per state, indexed by time.
        """
        return self.to_xarray().to_dataframe()


def simulate(
    case: Case,
    *,
    speed: float,
    t_end: float = 200.0,
    integrator: IntegratorSettings | None = None,
    save_every: int | None = None,
    displacement_bound: float = DISPLACEMENT_BOUND,
    initial_state: np.ndarray | None = None,
    **integrator_options,
) -> TimeHistory:
    """Integrate ``case`` at dimensionless speed ``U/(omega_h b)`` from its initial conditions.

    Solves ``y' = A(U) y + sum_t g_t phi_t(y)`` (Eq. (3) of the seed paper with the structural
    nonlinearities of the case, the paper's cubic plunge stiffness among them) in dimensionless
    time ``tau = omega_h t``; a case's ``forcing`` adds its phase states and columns
    (:mod:`~aeroharvest.model.forcing`).

    Parameters
    ----------
    case : Case
        The case.
    speed : float
        ``U / (omega_h b)``, >= 0.
    t_end : float, optional
        End time, in ``tau``.
    integrator : IntegratorSettings, optional
        Method and options (:class:`~aeroharvest.integrators.IntegratorSettings`; default RK4 with
        ``dt = 0.02``), or give them as keywords: ``method="rkf45", rtol=1e-9``.
    save_every : int, optional
        RK4 only: keep every ``save_every``-th step (and the last).
    displacement_bound : float, optional
        Largest ``|h|``, ``|alpha|`` before the run stops as unbounded (> 0).
    initial_state : numpy.ndarray, optional
        Start here instead of the case's initial conditions (state order of ``case.state_labels``;
        for a case with ``forcing``, its phase ``forcing_cos, forcing_sin`` may follow, default
        ``1, 0``).
    **integrator_options
        The options of :class:`~aeroharvest.integrators.IntegratorSettings`, as keywords.

    Returns
    -------
    TimeHistory
        Samples with their derivatives, the labels, a status and the settings used. A run that
        blows up keeps what it computed.

    Raises
    ------
    ParameterError
        If an option is out of range, given twice, or ``initial_state`` has the wrong shape.
    """
    speed = check_range("speed", speed, at_least=0.0)
    _check_bound(displacement_bound)
    if integrator is not None and integrator_options:
        raise ParameterError("give the integrator as integrator=... or as keywords, not both")
    settings = integrator or IntegratorSettings.from_options(**integrator_options)
    system = AeroelasticSystem(case)
    y0 = system.driven_state(initial_state)
    labels = system.driven_labels
    if y0.shape != (len(labels),):
        more = f" (or {system.size}: the forcing's phase then starts at 0)" if case.forcing else ""
        raise ParameterError(
            f"initial_state has shape {y0.shape}: {len(labels)} values are needed "
            f"({', '.join(labels)}){more}"
        )
    run = integrate(
        system.driven_field(speed),
        y0,
        t_end=t_end,
        settings=settings,
        save_every=save_every,
        bound=state_bounds(case, displacement_bound),
    )
    record = {
        "t_end": t_end,
        "displacement_bound": displacement_bound,
        "steps": run.steps,
        "rejected_steps": run.rejected_steps,
        **settings.to_dict(),
    }
    if save_every is not None:
        record["save_every"] = save_every
    for name in ("t", "y"):
        getattr(run, name).setflags(write=False)
    found = None
    if run.status == kernels.SUCCESS:  # a run that failed says so: its pitch is not a result
        largest = float(np.max(np.abs(run.y[:, system.index("alpha")])))
        found = pitch_warning(case, largest, " in the run", what="|alpha|")
    warnings = () if found is None else (found,)
    return TimeHistory(
        case=case,
        speed=speed,
        t=run.t,
        y=run.y,
        labels=labels,
        status=STATUS_NAMES[run.status],
        message=with_warnings(run.message, warnings),
        warnings=warnings,
        method=settings.method,
        settings=record,
        trajectory=run,
    )
