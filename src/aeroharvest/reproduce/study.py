"""The reproduction's computation: the data of every figure and of the headline table.

:func:`study` lists the jobs of every figure (the grids of :class:`ReproduceSettings`), runs them
all at once on the sweeps' executor (:func:`~aeroharvest.reproduce.jobs.run_jobs`), continues the
branch of cycles of the Sec. 4 case, and returns a :class:`StudyData` that the figures and the
report read (they compute nothing more). :func:`alternative_readings` gives the readings of
``model.md`` that could explain a difference with the paper, as cases.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from aeroharvest.analysis.bifurcation.branch import CycleBranch
from aeroharvest.analysis.bifurcation.case_branch import continue_cycles
from aeroharvest.analysis.bifurcation.hopf import HopfPoint
from aeroharvest.analysis.linear.dispatch import linear_flutter
from aeroharvest.analysis.time.search import SearchSettings
from aeroharvest.model import Case, Harvester, QuasiSteadyAerodynamics, Structure
from aeroharvest.presets import seed_quasi_steady, seed_unsteady
from aeroharvest.reproduce.jobs import (
    Job,
    Row,
    job_alternative,
    job_criterion,
    job_flutter_point,
    job_history,
    job_power_at_speed,
    job_search,
    run_jobs,
)
from aeroharvest.validation import ParameterError


@dataclass(frozen=True, kw_only=True)
class ReproduceSettings:
    """Grids and settings of the reproduction; ``quick`` gives coarse grids (for tests)."""

    quick: bool = False
    search: SearchSettings = field(default_factory=SearchSettings)
    t_end: float = 1000.0
    dt: float = 0.02
    window_cycles: int = 5
    workers: int | None = None

    def __post_init__(self) -> None:
        if self.workers is not None and (
            isinstance(self.workers, bool)
            or not isinstance(self.workers, int)
            or not 1 <= self.workers <= 256
        ):
            raise ParameterError(
                f"workers = {self.workers!r} is out of range: a whole number from 1 to 256 (or "
                "None: all cores)"
            )

    def grid(self, start: float, stop: float, full: int) -> np.ndarray:
        """``full`` points, or 3 in quick mode."""
        return np.linspace(start, stop, 3 if self.quick else full)


#: The time histories of Figs. 4-11: what is varied, its value, and the harvester's setting.
HISTORIES: list[tuple[str, float, dict[str, float]]] = [
    ("kappa", 3e-6, {"kappa": 3e-6, "lam": 0.48e9}),
    ("kappa", 7e-6, {"kappa": 7e-6, "lam": 0.48e9}),
    ("lam", 0.5e9, {"kappa": 8e-6, "lam": 0.5e9}),
    ("lam", 1.5e9, {"kappa": 8e-6, "lam": 1.5e9}),
]
#: The sections of the study: the linear one (``delta = 0``) and the paper's ``delta = 10``.
SECTIONS = ((0.0, "lin"), (10.0, "nl"))


@dataclass(frozen=True, kw_only=True)
class StudyData:
    """The data of every figure and of the headline table, as :func:`study` computed them.

    The rows are the jobs' results (:mod:`aeroharvest.reproduce.jobs`); ``"lin"`` and ``"nl"``
    name the linear and the ``delta = 10`` section, ``True`` and ``False`` the harvester.
    """

    settings: ReproduceSettings
    kappa2: np.ndarray
    kappa3: np.ndarray
    lam3: np.ndarray
    speeds: np.ndarray
    fig02: dict[str, list[Row]]
    kappa: dict[str, list[Row]]
    lam: dict[str, list[Row]]
    headline: dict[tuple[str, bool], Row]
    power: dict[tuple[str, bool], list[Row]]
    histories: list[tuple[str, float, dict[str, float]]]
    history_speeds: list[Any]
    history: list[Row]
    alternatives: list[tuple[str, Row]]
    sensitivity: list[tuple[tuple[float, float], Row]]
    criterion_speeds: np.ndarray
    criterion: dict[str, list[Row]]
    hopf_seed: Any
    hopf_point: HopfPoint | None
    branch: CycleBranch
    searched_seed: Any
    elapsed: float


def variant(
    case: Case,
    *,
    delta: float | None = None,
    harvester: bool | None = None,
    kappa: float | None = None,
    lam: float | None = None,
) -> Case:
    """``case`` with another ``delta``, without its harvester, or with another ``kappa``/``lam``."""
    structure = (
        case.structure if delta is None else dataclasses.replace(case.structure, delta=delta)
    )
    h = case.harvester
    if harvester is False:
        h = None
    elif kappa is not None or lam is not None:
        if h is None:
            raise ParameterError(f"{case.name}: kappa and lam need a case with a harvester")
        h = Harvester(
            kappa=h.kappa if kappa is None else kappa, lam=h.lam if lam is None else lam, eta=h.eta
        )
    initial = case.initial if h is not None else dataclasses.replace(case.initial, v=0.0)
    return dataclasses.replace(case, structure=structure, harvester=h, initial=initial)


def alternative_readings(qs: Case) -> list[tuple[str, Case]]:
    """The readings of model.md that could explain a difference, as cases (2-DOF and 3-DOF)."""
    aero = qs.aero
    if not isinstance(aero, QuasiSteadyAerodynamics):
        raise ParameterError(f"{qs.name}: the alternative readings are of a quasi-steady case")
    st = qs.structure
    options = [
        ("canonical", qs),
        ("literal c = b/2", dataclasses.replace(qs, aero=dataclasses.replace(aero, chord=0.5))),
        (
            "without Eq. (2)'s last term",
            dataclasses.replace(qs, aero=dataclasses.replace(aero, extra_pitch_damping=False)),
        ),
        (
            "mu = 40 (the Edwards set's)",
            dataclasses.replace(qs, aero=QuasiSteadyAerodynamics(mu=40.0, a=aero.a)),
        ),
        (
            "zeta as damping ratios (2 zeta_h, 2 zeta_alpha gamma r_alpha^2)",
            dataclasses.replace(
                qs,
                structure=Structure(
                    beta=st.beta,
                    x_alpha=st.x_alpha,
                    r_alpha=st.r_alpha,
                    gamma=st.gamma,
                    zeta_h=2 * st.zeta_h,
                    zeta_alpha=2 * st.zeta_alpha * st.gamma * st.r_alpha**2,
                    delta=st.delta,
                ),
            ),
        ),
        (
            "unsteady (Edwards) aerodynamics, a = -0.4, mu = 40",
            dataclasses.replace(seed_unsteady(), initial=qs.initial),
        ),
    ]
    out = []
    for name, case in options:
        out.append((f"{name}, no harvester", variant(case, harvester=False, delta=0.0)))
        out.append((f"{name}, harvester", variant(case, delta=0.0)))
    return out


class JobList:
    """Jobs by figure: added under a name, run together, their results picked by name."""

    def __init__(self) -> None:
        self.jobs: list[Job] = []
        self.index: dict[str, list[int]] = {}
        self.results: list[Row] = []

    def add(self, name: str, function: Callable[..., Row], *args: Any) -> None:
        self.index.setdefault(name, []).append(len(self.jobs))
        self.jobs.append((function, args))

    def run(self, workers: int | None) -> float:
        """Run every job; returns the wall time it took, in seconds."""
        started = time.perf_counter()
        self.results = run_jobs(self.jobs, workers, "reproduce")
        return time.perf_counter() - started

    def pick(self, name: str) -> list[Row]:
        return [self.results[i] for i in self.index.get(name, [])]


@dataclass(frozen=True)
class _Grids:
    kappa2: np.ndarray
    kappa3: np.ndarray
    lam3: np.ndarray
    speeds: np.ndarray
    criterion_speeds: np.ndarray
    sensitivity: list[tuple[float, float]]

    @classmethod
    def of(cls, s: ReproduceSettings) -> _Grids:
        return cls(
            kappa2=s.grid(2e-6, 10e-6, 9),
            kappa3=s.grid(2e-6, 8e-6, 7),
            lam3=s.grid(0.1e9, 2e9, 8),
            speeds=s.grid(1.8, 2.3, 11),
            criterion_speeds=s.grid(1.9, 2.2, 61),
            sensitivity=[
                (e, t)
                for e in ((1e-2, 1e-3, 1e-4) if not s.quick else (1e-2, 1e-3))
                for t in ((300.0, 1000.0, 3000.0) if not s.quick else (300.0,))
            ],
        )


def _add_flutter_jobs(jobs: JobList, qs: Case, grids: _Grids, s: ReproduceSettings) -> None:
    """Fig. 2 (both aerodynamic models), Figs. 3 and 14-17, the headline and Figs. 12-13."""
    point = (s.t_end, s.dt, s.window_cycles)
    for base, tag in (
        (variant(qs, delta=0.0), "fig02_qs"),
        (variant(seed_unsteady(), delta=0.0), "fig02_un"),
    ):
        for kappa in grids.kappa2:
            jobs.add(tag, job_search, variant(base, kappa=kappa), s.search)
    for delta, tag in SECTIONS:
        for kappa in grids.kappa3:
            case = variant(qs, delta=delta, kappa=kappa)
            jobs.add(f"kappa_{tag}", job_flutter_point, case, s.search, *point)
        for lam in grids.lam3:
            case = variant(qs, delta=delta, kappa=8e-6, lam=lam)
            jobs.add(f"lam_{tag}", job_flutter_point, case, s.search, *point)
        for harvester in (False, True):
            case = variant(qs, delta=delta, harvester=harvester)
            jobs.add(f"headline_{tag}_{harvester}", job_flutter_point, case, s.search, *point)
            for u in grids.speeds:
                jobs.add(f"power_{tag}_{harvester}", job_power_at_speed, case, float(u), *point)


def _add_history_jobs(jobs: JobList, qs: Case, s: ReproduceSettings) -> list[Any]:
    """Figs. 4-11, each at the Hopf speed of its linear section (returned, one per history)."""
    t_hist = 300.0 if s.quick else s.t_end
    speeds = []
    for _, _, change in HISTORIES:
        kappa, lam = change["kappa"], change["lam"]
        hopf = linear_flutter(variant(qs, delta=0.0, kappa=kappa, lam=lam)).speed
        speeds.append(hopf)
        for delta in (0.0, 10.0):
            case = variant(qs, delta=delta, kappa=kappa, lam=lam)
            jobs.add("history", job_history, case, hopf, t_hist, s.dt)
    return speeds


def _add_investigation_jobs(jobs: JobList, qs: Case, grids: _Grids, s: ReproduceSettings) -> None:
    """The alternative readings, the search's sensitivity to its settings, and Eq. (5)'s
    criterion against the speed."""
    for name, case in alternative_readings(qs):
        jobs.add(f"alt:{name}", job_alternative, case)
    for e, t in grids.sensitivity:
        varied = dataclasses.replace(s.search, tolerance=e, t_end=t)
        jobs.add("sensitivity", job_search, qs, varied)
    for delta, tag in SECTIONS:
        for u in grids.criterion_speeds:
            jobs.add(
                f"criterion_{tag}", job_criterion, variant(qs, delta=delta), float(u), s.search
            )


def study(settings: ReproduceSettings) -> StudyData:
    """Compute the data of every figure and of the headline table (no drawing).

    Parameters
    ----------
    settings : ReproduceSettings
        The grids and settings.

    Returns
    -------
    StudyData
        Every figure's data, the headline numbers, the investigation of the differences and the
        branch of cycles of the Sec. 4 case.
    """
    qs = seed_quasi_steady()
    grids = _Grids.of(settings)
    jobs = JobList()
    _add_flutter_jobs(jobs, qs, grids, settings)
    history_speeds = _add_history_jobs(jobs, qs, settings)
    _add_investigation_jobs(jobs, qs, grids, settings)
    elapsed = jobs.run(settings.workers)

    # Beyond the paper: the branch of cycles of the Sec. 4 case, through its searched speed.
    searched = jobs.pick("headline_nl_True")[0]["search"]
    marks = [u for u in (searched, 2.1) if u is not None and np.isfinite(u)]
    branch = continue_cycles(qs, stop=2.4, at=marks, max_points=80)
    sections = [tag for _, tag in SECTIONS]
    return StudyData(
        settings=settings,
        kappa2=grids.kappa2,
        kappa3=grids.kappa3,
        lam3=grids.lam3,
        speeds=grids.speeds,
        fig02={"qs": jobs.pick("fig02_qs"), "un": jobs.pick("fig02_un")},
        kappa={tag: jobs.pick(f"kappa_{tag}") for tag in sections},
        lam={tag: jobs.pick(f"lam_{tag}") for tag in sections},
        headline={
            (tag, h): jobs.pick(f"headline_{tag}_{h}")[0] for tag in sections for h in (False, True)
        },
        power={(tag, h): jobs.pick(f"power_{tag}_{h}") for tag in sections for h in (False, True)},
        histories=HISTORIES,
        history_speeds=history_speeds,
        history=jobs.pick("history"),
        alternatives=[(name, jobs.pick(f"alt:{name}")[0]) for name, _ in alternative_readings(qs)],
        sensitivity=list(zip(grids.sensitivity, jobs.pick("sensitivity"), strict=True)),
        criterion_speeds=grids.criterion_speeds,
        criterion={tag: jobs.pick(f"criterion_{tag}") for tag in sections},
        hopf_seed=linear_flutter(qs).speed,
        hopf_point=branch.hopf,
        branch=branch,
        searched_seed=searched,
        elapsed=elapsed,
    )
