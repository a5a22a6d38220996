"""The forced-free response of many cases at once: run each from its initial conditions, keep
only windowed means of Eq. (4) and amplitudes (the batch RK4 kernel, no time history stored).

This is the brute-force counterpart of :mod:`~aeroharvest.analysis.cycles.limit_cycle` for large grids
(power maps over ``kappa``, ``lambda``, ``U``): the means are over the last ``window`` of the run,
not over an exact period, so they carry an error of about one part in the number of cycles in the
window, and a run that has not settled by ``t_end`` is reported as it is.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import ClassVar

import numpy as np

from aeroharvest.analysis.grouping import grouped, kernel_keys
from aeroharvest.analysis.time.simulate import STATUS_NAMES, state_bounds
from aeroharvest.integrators import FieldStack, VectorField
from aeroharvest.integrators.batch import integrate_batch
from aeroharvest.model import AeroelasticSystem, Case
from aeroharvest.model.case import distinct
from aeroharvest.model.forcing import drive
from aeroharvest.model.impedance_stack import state_matrices
from aeroharvest.validation import ParameterError, check_bool, check_range


@dataclass(frozen=True, kw_only=True)
class ResponseSettings:
    """Settings of :func:`response_batch`.

    Parameters
    ----------
    t_end : float, optional
        Length of each run, ``tau``.
    dt : float, optional
        RK4 step (must divide ``t_end`` and ``window``).
    window : float, optional
        Final stretch of the run over which the means and amplitudes are taken, ``tau``.
    displacement_bound : float, optional
        Largest ``|h|``, ``|alpha|`` before a run stops as unbounded.
    fma : bool, optional
        Let the batch kernel fuse multiplies and adds (faster, different last bits: see
        :class:`~aeroharvest.integrators.settings.IntegratorSettings`).

    Raises
    ------
    ParameterError
        If a setting is out of range or ``dt`` does not divide ``t_end`` and ``window``.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> ah.ResponseSettings(t_end=400.0, window=100.0).dt
    0.02
    """

    #: The kind of quantity (:data:`aeroharvest.model.scales.KINDS`) of each field with a unit:
    #: for an SI case, ``--setting`` gives it in SI (:func:`aeroharvest.units.settings_in_groups`).
    UNITS: ClassVar[Mapping[str, str]] = MappingProxyType(
        {"t_end": "time", "dt": "time", "window": "time"}
    )

    t_end: float = 1000.0
    dt: float = 0.02
    window: float = 200.0
    displacement_bound: float = 1e3
    fma: bool = False

    def __post_init__(self) -> None:
        check_bool("response.fma", self.fma)
        check_range("response.t_end", self.t_end, above=0.0)
        check_range("response.dt", self.dt, above=0.0)
        check_range(
            "response.window",
            self.window,
            above=0.0,
            at_most=self.t_end,
            meaning="no longer than response.t_end",
        )
        for name in ("t_end", "window"):
            steps = getattr(self, name) / self.dt
            if abs(steps - round(steps)) > 1e-9 * steps:
                raise ParameterError(
                    f"response.{name} = {getattr(self, name)!r} must be a whole "
                    f"number of steps dt = {self.dt!r}"
                )


def response_batch(
    cases: list[Case], speeds: list[float], settings: ResponseSettings | None = None
) -> list[dict]:
    """Windowed mean powers and amplitudes of every ``(case, speed)``, all advanced together.

    Cases that share a kernel (state layout and vector-field signature) run in one batch. Each
    row has ``P_h``, ``P_alpha`` (and ``P_e`` with a harvester), ``max_abs_<state>``
    (``max |y|`` over the window: not the half peak-to-peak that ``amplitude_<state>`` is in
    limit cycles), ``status`` and ``message``.

    Parameters
    ----------
    cases : list of Case
        The cases.
    speeds : list of float
        One speed ``U/(omega_h b)`` per case, >= 0.
    settings : ResponseSettings, optional
        Run length, step and window.

    Returns
    -------
    list of dict
        One row per case, in order: ``P_h``, ``P_alpha`` (and ``P_e``), ``max_abs_<state>``,
        ``status`` and ``message``.

    Raises
    ------
    ParameterError
        If ``cases`` and ``speeds`` differ in length or a speed is negative.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> case = ah.load_case("seed-quasi-steady")
    >>> rows = ah.response_batch([case, case], [1.5, 2.1], ah.ResponseSettings(t_end=400.0))
    >>> [row["status"] for row in rows], sorted(rows[1])[:3]
    (['completed', 'completed'], ['P_alpha', 'P_e', 'P_h'])
    """
    settings = settings or ResponseSettings()
    if len(cases) != len(speeds):
        raise ParameterError("response_batch needs one speed per case")
    plain = all(isinstance(v, int | float) and not isinstance(v, bool) for v in speeds)
    try:  # plain Python or NumPy numbers: checked at once; anything else one by one
        values = np.array(speeds, dtype=float) if plain else None
    except OverflowError:
        values = None
    if values is None:
        bad = list(range(len(speeds)))
    else:
        bad = np.flatnonzero(~(np.isfinite(values) & (values >= 0.0))).tolist()
    for k in sorted(bad):
        check_range("speed", speeds[k], at_least=0.0)  # the first bad one's message
    pairs = list(zip(cases, speeds, strict=True))
    systems: dict[Case, AeroelasticSystem] = {}
    key = kernel_keys(systems)  # once per distinct case, not once per (case, speed)
    return grouped(pairs, lambda pair: key(pair[0]), lambda group: _batch(group, settings, systems))


def _batch(
    pairs: list[tuple[Case, float]], settings: ResponseSettings, built: dict | None = None
) -> list[dict]:
    cases = [case for case, _ in pairs]
    speeds = [speed for _, speed in pairs]
    # A sweep repeats each case at many speeds: what does not depend on the speed is built once
    # per distinct case (cases are frozen, so hashable; each is hashed once).
    uniques, positions = distinct(cases)
    which = np.array(positions)
    built = built or {}
    systems = []
    for case in uniques:
        system = built.get(case)  # the one its kernel key was built from, if any
        systems.append(AeroelasticSystem(case) if system is None else system)
    labels = systems[0].driven_labels  # one layout per group: all have a forcing or none
    templates = [VectorField(matrix=np.eye(len(labels)), terms=s.driven_terms) for s in systems]
    matrices = state_matrices(cases, speeds)  # AeroelasticSystem.state_matrix's bits, stacked
    if cases[0].forcing is not None:  # the phase states and the forcing's columns
        matrices = np.array(
            [
                drive(a, systems[k].forcing_columns(u), uniques[k].forcing)
                for a, k, u in zip(matrices, which.tolist(), speeds, strict=True)
            ]
        )
    stack = FieldStack(
        matrices=matrices,
        vectors=np.array([t.vectors() for t in templates])[which],
        parameters=np.array([t.parameters() for t in templates])[which],
        template=templates[0],
    )
    y0s = np.array([s.driven_state() for s in systems])[which]
    n_steps = int(round(settings.t_end / settings.dt))
    window = int(round(settings.window / settings.dt))
    result = integrate_batch(
        stack,
        y0s,
        dt=settings.dt,
        n_steps=n_steps,
        window=window,
        bound=state_bounds(cases[0], settings.displacement_bound),
        fma=settings.fma,
    )
    h_dot, alpha_dot = labels.index("h_dot"), labels.index("alpha_dot")

    # column by column over the distinct cases' parameters (the same IEEE products and quotients
    # as row by row), then one dict per row
    def per_run(values) -> np.ndarray:
        return np.array(values)[which]

    mean_square = result.mean_square
    columns = {
        "status": [STATUS_NAMES[code] for code in result.status.tolist()],
        "message": result.messages(),
        "P_h": (per_run([c.structure.zeta_h for c in uniques]) * mean_square[:, h_dot]).tolist(),
        "P_alpha": (
            per_run([c.structure.zeta_alpha for c in uniques]) * mean_square[:, alpha_dot]
        ).tolist(),
    }
    if "v" in labels:  # one layout per group: all have a harvester or none
        lam = per_run([c.harvester.lam for c in uniques])
        columns["P_e"] = (mean_square[:, labels.index("v")] / lam).tolist()
    for j, label in enumerate(labels[: len(cases[0].state_labels)]):  # the section's states
        columns[f"max_abs_{label}"] = result.max_abs[:, j].tolist()
    names = list(columns)
    rows = [dict(zip(names, values, strict=True)) for values in zip(*columns.values(), strict=True)]
    return rows
