"""Reproduce the seed paper's study: every figure (2-17), its data, and a report beside the paper.

``reproduce(out)`` computes the data of each figure (saved as NetCDF), draws it (PNG), and writes
``report.md`` and ``report.html`` with the headline numbers of Sec. 4 beside the paper's, each
figure's stated finding and whether these results bear it out, the reading and settings used, and
the investigation of the differences (the alternative readings of ``../shared/docs/model.md``).

Readings and choices the paper leaves open, fixed here and reported:

* the canonical reading (``c = 2b``, every term of Eq. (2));
* "flutter speed" of the linear section: the Hopf speed (eigenvalues); of the nonlinear section: the
  paper's sequential search (Eq. (5)) with :class:`SearchSettings` defaults, the Hopf speed beside it;
* "power at flutter" and the powers against ``U``: the mean of Eq. (4) over the last
  ``window_cycles`` whole cycles of a run of ``t_end`` from the paper's initial conditions, at the
  Hopf speed (linear) or at the searched speed (nonlinear); for the nonlinear section the
  limit-cycle means (:func:`limit_cycle`) are given too;
* time histories (Figs. 4-11): at the Hopf speed of each harvester setting, linear and
  ``delta = 10`` alike.
"""

from __future__ import annotations

import base64
import dataclasses
import json
import os
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from aeroharvest.analysis.bifurcation.case_branch import continue_cycles
from aeroharvest.analysis.cycles.limit_cycle import limit_cycle
from aeroharvest.analysis.linear.dispatch import linear_flutter
from aeroharvest.analysis.time.peaks import peaks
from aeroharvest.analysis.time.power import exact_window, mean_powers
from aeroharvest.analysis.time.search import SearchSettings, nonlinear_flutter_search
from aeroharvest.analysis.time.simulate import simulate
from aeroharvest.casefile import case_from_table, case_to_table
from aeroharvest.model import Case, Harvester, QuasiSteadyAerodynamics, Structure
from aeroharvest.presets import seed_quasi_steady, seed_unsteady
from aeroharvest.validation import ParameterError

#: Sec. 4 headline numbers (model.md Sec. 7), keyed by (quantity, section, harvester).
PAPER = {
    ("U*", "linear", False): 1.6915,
    ("U*", "linear", True): 1.7247,
    ("U*", "nonlinear", False): 1.8112,
    ("U*", "nonlinear", True): 1.8446,
    ("P_h", "linear", False): 1.975e-4,
    ("P_alpha", "linear", False): 3.735e-4,
    ("P_h", "linear", True): 1.586e-4,
    ("P_alpha", "linear", True): 2.937e-4,
    ("P_e", "linear", True): 1.654e-5,
    ("P_h", "nonlinear", False): 1.774e-4,
    ("P_alpha", "nonlinear", False): 3.076e-4,
    ("P_h", "nonlinear", True): 1.671e-4,
    ("P_alpha", "nonlinear", True): 2.838e-4,
    ("P_e", "nonlinear", True): 1.648e-5,
}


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


# --- cases -----------------------------------------------------------------------------------


def _with(
    case: Case,
    *,
    delta: float | None = None,
    harvester: bool | None = None,
    kappa: float | None = None,
    lam: float | None = None,
) -> Case:
    structure = (
        case.structure if delta is None else dataclasses.replace(case.structure, delta=delta)
    )
    h = case.harvester
    if harvester is False:
        h = None
    elif kappa is not None or lam is not None:
        h = Harvester(
            kappa=h.kappa if kappa is None else kappa, lam=h.lam if lam is None else lam, eta=h.eta
        )
    initial = case.initial if h is not None else dataclasses.replace(case.initial, v=0.0)
    return dataclasses.replace(case, structure=structure, harvester=h, initial=initial)


# --- jobs (module level: they run in worker processes) ----------------------------------------


def window_power(case: Case, speed: float, t_end: float, dt: float, cycles: int) -> dict:
    """Means of Eq. (4) over the last ``cycles`` whole cycles (peak to peak of ``h``) of a run."""
    run = simulate(case, speed=speed, t_end=t_end, dt=dt)
    out = {"status": run.status}
    found = peaks(run.t, run["h"], run["h_dot"])
    if not run.success or len(found) < cycles + 1:
        return out | {
            "P_h": np.nan,
            "P_alpha": np.nan,
            "P_e": np.nan,
            "amp_h_dot": np.nan,
            "amp_v": np.nan,
        }
    start, stop = found.times[-cycles - 1], found.times[-1]
    t, y, dy = exact_window(case, speed, run.t, run.y, run.derivative, start, stop)
    out |= {"P_e": np.nan} | mean_powers(case, t, y, dy)
    out["amp_h_dot"] = float(0.5 * np.ptp(run["h_dot"][(run.t >= start) & (run.t <= stop)]))
    out["amp_v"] = (
        float(0.5 * np.ptp(run["v"][(run.t >= start) & (run.t <= stop)]))
        if case.harvester is not None
        else np.nan
    )
    return out


def job_search(table: dict, search: SearchSettings) -> dict:
    """Hopf speed and the paper's searched speed of one case."""
    case = case_from_table(table, table["name"])
    result = nonlinear_flutter_search(case, search)
    return {"hopf": result.hopf_speed, "search": result.speed, "status": result.status}


def job_flutter_point(
    table: dict, search: SearchSettings, t_end: float, dt: float, cycles: int
) -> dict:
    """Flutter speed of one case (Hopf if linear, searched if not) and the powers there."""
    case = case_from_table(table, table["name"])
    hopf = linear_flutter(case).speed
    out = {"hopf": hopf, "search": np.nan}
    speed = hopf
    if not case.is_linear:
        found = nonlinear_flutter_search(case, search)
        out["search"] = found.speed if found.speed is not None else np.nan
        speed = found.speed
    if speed is None or not np.isfinite(speed):
        return out
    out |= window_power(case, speed, t_end, dt, cycles)
    if not case.is_linear:
        cycle = limit_cycle(case, speed=speed)
        out |= {f"lco_{k}": v for k, v in cycle.power.items()}
        out["lco_status"] = cycle.status
    return out


def job_power_at_speed(table: dict, speed: float, t_end: float, dt: float, cycles: int) -> dict:
    """Windowed powers at one speed and, for a nonlinear case, the limit-cycle powers."""
    case = case_from_table(table, table["name"])
    out = window_power(case, speed, t_end, dt, cycles)
    if not case.is_linear:
        cycle = limit_cycle(case, speed=speed)
        out |= {f"lco_{k}": cycle.power.get(k, np.nan) for k in ("P_h", "P_alpha", "P_e")}
        out["lco_status"] = cycle.status
    return out


def job_history(table: dict, speed: float, t_end: float, dt: float) -> dict:
    """A time history (every 5th step) for Figs. 4-11."""
    case = case_from_table(table, table["name"])
    run = simulate(case, speed=speed, t_end=t_end, dt=dt, save_every=5)
    return {"t": run.t, "h_dot": run["h_dot"], "v": run["v"], "status": run.status}


def job_alternative(table: dict) -> dict:
    """Linear flutter and divergence speeds of one alternative reading."""
    result = linear_flutter(case_from_table(table, table["name"]))
    return {"flutter": result.speed, "divergence": result.divergence_speed}


def job_criterion(table: dict, speed: float, search: SearchSettings) -> dict:
    """Eq. (5)'s ingredients at one speed: the last peak and the difference of the last two."""
    from aeroharvest.analysis.time.search import peak_objective

    case = case_from_table(table, table["name"])
    e = peak_objective(case, speed, search)
    return {"difference": e.difference, "last_peak": e.last_peak}


def _call(job):
    function, args = job
    return function(*args)


def run_jobs(jobs: list[tuple[Callable, tuple]], workers: int | None, desc: str) -> list[dict]:
    """Run independent jobs on all cores (fork), with a progress bar."""
    from tqdm import tqdm

    tqdm.monitor_interval = 0
    workers = workers or os.cpu_count() or 1
    bar = tqdm(total=len(jobs), desc=desc, unit="job", disable=None, leave=False)
    try:
        if workers == 1 or len(jobs) == 1:
            results = []
            for job in jobs:
                results.append(_call(job))
                bar.update()
            return results
        from aeroharvest.processes import LocalPool

        pool = LocalPool(min(workers, len(jobs)))  # they die with this process; Ctrl-C stops them
        try:
            results = []
            for result in pool.executor.map(_call, jobs, chunksize=1):
                results.append(result)
                bar.update()
        except BaseException:
            pool.stop()
            raise
        pool.close()
        return results
    finally:
        bar.close()


# --- the study ---------------------------------------------------------------------------------


def study(settings: ReproduceSettings) -> dict:
    """Compute the data of every figure and of the headline table (no drawing)."""
    s = settings
    search = s.search
    qs, un = seed_quasi_steady(), seed_unsteady()
    linear_qs, linear_un = _with(qs, delta=0.0), _with(un, delta=0.0)
    kappa2 = s.grid(2e-6, 10e-6, 9)
    kappa3 = s.grid(2e-6, 8e-6, 7)
    lam3 = s.grid(0.1e9, 2e9, 8)
    speeds = s.grid(1.8, 2.3, 11)
    histories = [
        ("kappa", 3e-6, {"kappa": 3e-6, "lam": 0.48e9}),
        ("kappa", 7e-6, {"kappa": 7e-6, "lam": 0.48e9}),
        ("lam", 0.5e9, {"kappa": 8e-6, "lam": 0.5e9}),
        ("lam", 1.5e9, {"kappa": 8e-6, "lam": 1.5e9}),
    ]
    t_hist = 300.0 if s.quick else s.t_end
    point = (s.t_end, s.dt, s.window_cycles)

    jobs: list[tuple[Callable, tuple]] = []
    index: dict[str, list[int]] = {}

    def add(name, function, *args):
        index.setdefault(name, []).append(len(jobs))
        jobs.append((function, args))

    for base, tag in ((linear_qs, "fig02_qs"), (linear_un, "fig02_un")):
        for kappa in kappa2:
            add(tag, job_search, case_to_table(_with(base, kappa=kappa)), search)
    for delta, tag in ((0.0, "lin"), (10.0, "nl")):
        for kappa in kappa3:
            add(
                f"kappa_{tag}",
                job_flutter_point,
                case_to_table(_with(qs, delta=delta, kappa=kappa)),
                search,
                *point,
            )
        for lam in lam3:
            add(
                f"lam_{tag}",
                job_flutter_point,
                case_to_table(_with(qs, delta=delta, kappa=8e-6, lam=lam)),
                search,
                *point,
            )
        for harvester in (False, True):
            add(
                f"headline_{tag}_{harvester}",
                job_flutter_point,
                case_to_table(_with(qs, delta=delta, harvester=harvester)),
                search,
                *point,
            )
            for u in speeds:
                add(
                    f"power_{tag}_{harvester}",
                    job_power_at_speed,
                    case_to_table(_with(qs, delta=delta, harvester=harvester)),
                    float(u),
                    *point,
                )
    hist_cases = []
    for _, _, change in histories:
        linear_case = _with(qs, delta=0.0, **change)
        hopf = linear_flutter(linear_case).speed
        hist_cases.append(hopf)
        for delta in (0.0, 10.0):
            add(
                "history",
                job_history,
                case_to_table(_with(qs, delta=delta, **change)),
                hopf,
                t_hist,
                s.dt,
            )
    for name, case in alternative_readings(qs):
        add(f"alt:{name}", job_alternative, case_to_table(case))
    sensitivity = [
        (e, t)
        for e in ((1e-2, 1e-3, 1e-4) if not s.quick else (1e-2, 1e-3))
        for t in ((300.0, 1000.0, 3000.0) if not s.quick else (300.0,))
    ]
    for e, t in sensitivity:
        varied = dataclasses.replace(search, tolerance=e, t_end=t)
        add("sensitivity", job_search, case_to_table(qs), varied)
    criterion_speeds = s.grid(1.9, 2.2, 61)
    for delta, tag in ((0.0, "lin"), (10.0, "nl")):
        for u in criterion_speeds:
            add(
                f"criterion_{tag}",
                job_criterion,
                case_to_table(_with(qs, delta=delta)),
                float(u),
                search,
            )

    started = time.perf_counter()
    results = run_jobs(jobs, s.workers, "reproduce")
    elapsed = time.perf_counter() - started

    def pick(name):
        return [results[i] for i in index.get(name, [])]

    # Beyond the paper: the branch of cycles of the Sec. 4 case, through its searched speed.
    searched = pick("headline_nl_True")[0]["search"]
    marks = [u for u in (searched, 2.1) if u is not None and np.isfinite(u)]
    branch = continue_cycles(qs, stop=2.4, at=marks, max_points=80)
    return {
        "kappa2": kappa2,
        "kappa3": kappa3,
        "lam3": lam3,
        "speeds": speeds,
        "fig02": {"qs": pick("fig02_qs"), "un": pick("fig02_un")},
        "kappa": {"lin": pick("kappa_lin"), "nl": pick("kappa_nl")},
        "lam": {"lin": pick("lam_lin"), "nl": pick("lam_nl")},
        "headline": {
            (tag, h): pick(f"headline_{tag}_{h}")[0] for tag in ("lin", "nl") for h in (False, True)
        },
        "power": {
            (tag, h): pick(f"power_{tag}_{h}") for tag in ("lin", "nl") for h in (False, True)
        },
        "histories": histories,
        "history_speeds": hist_cases,
        "history": pick("history"),
        "alternatives": [(name, pick(f"alt:{name}")[0]) for name, _ in alternative_readings(qs)],
        "sensitivity": list(zip(sensitivity, pick("sensitivity"), strict=True)),
        "criterion_speeds": criterion_speeds,
        "criterion": {tag: pick(f"criterion_{tag}") for tag in ("lin", "nl")},
        "hopf_seed": linear_flutter(qs).speed,
        "hopf_point": branch.hopf,
        "branch": branch,
        "searched_seed": searched,
        "elapsed": elapsed,
        "settings": s,
    }


def alternative_readings(qs: Case) -> list[tuple[str, Case]]:
    """The readings of model.md that could explain a difference, as cases (2-DOF and 3-DOF)."""
    aero = qs.aero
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
        out.append((f"{name}, no harvester", _with(case, harvester=False, delta=0.0)))
        out.append((f"{name}, harvester", _with(case, delta=0.0)))
    return out


# --- drawing and the report --------------------------------------------------------------------


def _column(rows: list[dict], key: str) -> np.ndarray:
    return np.array(
        [np.nan if r.get(key) is None else r.get(key, np.nan) for r in rows], dtype=float
    )


def _save_netcdf(out: Path, name: str, variables: dict, coords: dict, attrs: dict) -> None:
    import xarray as xr

    from aeroharvest.storage import write_dataset

    data = xr.Dataset(
        {k: (tuple(v[0]), np.asarray(v[1], float)) for k, v in variables.items()},
        coords=coords,
        attrs={
            k: json.dumps(v, default=float) if not isinstance(v, str) else v
            for k, v in attrs.items()
        },
    )
    write_dataset(data, out / f"{name}.nc")


def draw(data: dict, out: Path) -> list[dict]:
    """Draw every figure and save its data; return the findings checked against the paper."""
    from aeroharvest import plotting

    out.mkdir(parents=True, exist_ok=True)
    findings: list[dict] = []
    k2, k3, l3, speeds = data["kappa2"], data["kappa3"], data["lam3"], data["speeds"]
    attrs = {"settings": asdict(data["settings"]), "reading": "canonical (c = 2b)"}

    # Fig. 2: flutter speed against kappa, both aerodynamic models, search (a) and eigenvalues (b)
    f2 = {
        m: {
            "search": _column(data["fig02"][m], "search"),
            "hopf": _column(data["fig02"][m], "hopf"),
        }
        for m in ("qs", "un")
    }
    plotting.plot_panels(
        k2,
        [
            (
                "nonlinear_flutter_speed",
                {
                    "Dimitriadis (quasi-steady)": f2["qs"]["search"],
                    "Edwards (unsteady)": f2["un"]["search"],
                },
            ),
            (
                "flutter_speed",
                {
                    "Dimitriadis (quasi-steady)": f2["qs"]["hopf"],
                    "Edwards (unsteady)": f2["un"]["hopf"],
                },
            ),
        ],
        out / "fig02_flutter_speed_vs_kappa.png",
        xlabel="harvester.kappa",
        title="Fig. 2: flutter speed vs kappa, (a) RK4 search, (b) eigenvalues (linear section)",
    )
    _save_netcdf(
        out,
        "fig02_flutter_speed_vs_kappa",
        {
            f"{kind}_{m}": (["kappa"], f2[m][kind])
            for m in ("qs", "un")
            for kind in ("search", "hopf")
        },
        {"kappa": k2},
        attrs,
    )
    gap_qs = np.nanmax(np.abs(f2["qs"]["search"] - f2["qs"]["hopf"]))
    gap_un = np.nanmax(np.abs(f2["un"]["search"] - f2["un"]["hopf"]))
    findings.append(
        _finding(
            "Fig. 2",
            "search and eigenvalue flutter speeds differ by < 2e-3 "
            "(Dimitriadis) and < 3e-3 (Edwards)",
            f"max differences {gap_qs:.2e} and {gap_un:.2e}",
            bool(gap_qs < 2e-3 and gap_un < 3e-3),
        )
    )
    d_search = f2["un"]["search"][0] - f2["qs"]["search"][0]
    d_hopf = f2["un"]["hopf"][0] - f2["qs"]["hopf"][0]
    findings.append(
        _finding(
            "Fig. 2",
            "at kappa = 2e-6, Edwards minus Dimitriadis is 0.038 (search) and 0.037 (eigenvalues)",
            f"{d_search:.4f} (search) and {d_hopf:.4f} (eigenvalues)",
            bool(abs(d_search - 0.038) < 0.005 and abs(d_hopf - 0.037) < 0.005),
        )
    )

    # Fig. 3: flutter speed against kappa and lambda, linear (Hopf) and delta = 10 (search)
    kl, kn = data["kappa"]["lin"], data["kappa"]["nl"]
    ll, ln = data["lam"]["lin"], data["lam"]["nl"]
    plotting.plot_panels(
        k3,
        [
            (
                "flutter speed",
                {
                    "linear (Hopf)": _column(kl, "hopf"),
                    "delta = 10 (search)": _column(kn, "search"),
                    "delta = 10 (Hopf)": _column(kn, "hopf"),
                },
            )
        ],
        out / "fig03a_flutter_speed_vs_kappa.png",
        xlabel="harvester.kappa",
        title="Fig. 3a: flutter speed vs kappa (lambda = 0.48e9)",
    )
    plotting.plot_panels(
        l3,
        [
            (
                "flutter speed",
                {
                    "linear (Hopf)": _column(ll, "hopf"),
                    "delta = 10 (search)": _column(ln, "search"),
                    "delta = 10 (Hopf)": _column(ln, "hopf"),
                },
            )
        ],
        out / "fig03b_flutter_speed_vs_lambda.png",
        xlabel="harvester.lam",
        title="Fig. 3b: flutter speed vs lambda (kappa = 8e-6)",
    )
    _save_netcdf(
        out,
        "fig03_flutter_speed",
        {
            "hopf_vs_kappa": (["kappa"], _column(kl, "hopf")),
            "search_vs_kappa_delta10": (["kappa"], _column(kn, "search")),
            "hopf_vs_lambda": (["lam"], _column(ll, "hopf")),
            "search_vs_lambda_delta10": (["lam"], _column(ln, "search")),
        },
        {"kappa": k3, "lam": l3},
        attrs,
    )
    hk = _column(kl, "hopf")
    findings.append(
        _finding(
            "Fig. 3a",
            "flutter speed increases with kappa",
            f"Hopf speed {hk[0]:.4f} -> {hk[-1]:.4f}; searched "
            f"{_column(kn, 'search')[0]:.4f} -> {_column(kn, 'search')[-1]:.4f}",
            bool(np.all(np.diff(hk) > 0) and np.all(np.diff(_column(kn, "search")) > 0)),
        )
    )
    hl = _column(ll, "hopf")
    findings.append(
        _finding(
            "Fig. 3b",
            "flutter speed has its maximum around lambda = 0.5e9",
            f"largest Hopf speed on the grid at lambda = {l3[np.nanargmax(hl)]:.3g}",
            bool(0.25e9 <= l3[np.nanargmax(hl)] <= 1e9),
        )
    )
    raised = np.concatenate(
        [_column(kn, "search") - _column(kl, "hopf"), _column(ln, "search") - _column(ll, "hopf")]
    )
    findings.append(
        _finding(
            "Fig. 3",
            "the nonlinearity increases the flutter speed",
            f"searched (delta = 10) minus Hopf: {np.nanmin(raised):+.4f} to "
            f"{np.nanmax(raised):+.4f}; the Hopf speed itself does not move "
            f"(delta h^3 leaves the linearisation unchanged)",
            bool(np.all(raised > 0)),
        )
    )

    # Figs. 4-11: time histories
    limits = {"h_dot": (3e-3, 5e-3, 2.5e-3, 2.5e-3), "v": (1.5, 6.0, 3.0, 2.0)}
    numbers = {"h_dot": (4, 5, 6, 7), "v": (8, 9, 10, 11)}
    for variable in ("h_dot", "v"):
        for k, (kind, value, change) in enumerate(data["histories"]):
            linear, nonlinear = data["history"][2 * k], data["history"][2 * k + 1]
            fig = numbers[variable][k]
            caption = (
                f"kappa = {change['kappa']:g}, lambda = {change['lam']:g}, "
                f"U = {data['history_speeds'][k]:.5f} (Hopf speed of the linear section)"
            )
            import xarray as xr

            panels = [
                (
                    f"(a) linear, {caption}",
                    xr.Dataset(
                        {variable: ("time", linear[variable])}, coords={"time": linear["t"]}
                    ),
                ),
                (
                    "(b) delta = 10",
                    xr.Dataset(
                        {variable: ("time", nonlinear[variable])}, coords={"time": nonlinear["t"]}
                    ),
                ),
            ]
            name = f"fig{fig:02d}_{variable}_{kind}_{value:g}"
            plotting.plot_time_histories(
                panels, variable, out / f"{name}.png", title=f"Fig. {fig}: {variable} against time"
            )
            _save_netcdf(
                out,
                name,
                {
                    "linear": (["time"], linear[variable]),
                    "delta10": (["time"], nonlinear[variable]),
                },
                {"time": linear["t"]},
                attrs | {"speed": data["history_speeds"][k]},
            )
            tail = slice(-max(10, len(linear["t"]) // 10), None)
            a_lin = 0.5 * np.ptp(linear[variable][tail])
            a_nl = 0.5 * np.ptp(nonlinear[variable][tail])
            findings.append(
                _finding(
                    f"Fig. {fig}",
                    f"the delta = 10 section has the bigger amplitude of {variable}, "
                    f"by less than {limits[variable][k]:g}",
                    f"amplitudes over the last tenth: linear {a_lin:.4g}, delta = 10 {a_nl:.4g} "
                    f"(difference {a_nl - a_lin:+.3g})",
                    bool(a_nl > a_lin and a_nl - a_lin < limits[variable][k]),
                )
            )

    # Figs. 12-13: mean powers against U
    for fig, tag in ((12, "lin"), (13, "nl")):
        panels = []
        variables = {}
        for harvester in (False, True):
            rows = data["power"][(tag, harvester)]
            series = {
                name: _column(rows, name)
                for name in ("P_h", "P_alpha", "P_e")
                if harvester or name != "P_e"
            }
            if tag == "nl":
                series |= {
                    f"{n} (limit cycle)": _column(rows, f"lco_{n}")
                    for n in ("P_h", "P_alpha", "P_e")
                    if harvester or n != "P_e"
                }
            panels.append((f"mean power, {'3-DOF' if harvester else '2-DOF'}", series))
            for name, values in series.items():
                variables[
                    f"{name.split()[0]}{'_lco' if 'limit' in name else ''}_"
                    f"{'3dof' if harvester else '2dof'}"
                ] = (["speed"], values)
        title = (
            f"Fig. {fig}: mean powers vs U, (a) 2-DOF, (b) 3-DOF, "
            f"{'linear' if tag == 'lin' else 'delta = 10'}; window: last "
            f"{data['settings'].window_cycles} cycles of t = {data['settings'].t_end:g}"
        )
        plotting.plot_panels(
            speeds,
            panels,
            out / f"fig{fig}_power_vs_speed.png",
            xlabel="speed",
            title=title,
            logy=True,
        )
        _save_netcdf(out, f"fig{fig}_power_vs_speed", variables, {"speed": speeds}, attrs)

    # Figs. 14-17: powers at flutter against kappa and lambda
    for fig_m, fig_e, x, rows_lin, rows_nl, key in (
        (14, 15, k3, kl, kn, "harvester.kappa"),
        (16, 17, l3, ll, ln, "harvester.lam"),
    ):
        what = "kappa" if key.endswith("kappa") else "lambda"
        plotting.plot_panels(
            x,
            [
                (
                    "P_alpha",
                    {
                        "linear": _column(rows_lin, "P_alpha"),
                        "delta = 10": _column(rows_nl, "P_alpha"),
                    },
                ),
                (
                    "P_h",
                    {"linear": _column(rows_lin, "P_h"), "delta = 10": _column(rows_nl, "P_h")},
                ),
            ],
            out / f"fig{fig_m}_mechanical_power_vs_{what}.png",
            xlabel=key,
            title=f"Fig. {fig_m}: (a) P_alpha, (b) P_h at flutter vs {what}",
        )
        plotting.plot_panels(
            x,
            [
                ("P_e", {"linear": _column(rows_lin, "P_e")}),
                ("P_e", {"delta = 10": _column(rows_nl, "P_e")}),
            ],
            out / f"fig{fig_e}_electrical_power_vs_{what}.png",
            xlabel=key,
            title=f"Fig. {fig_e}: P_e at flutter vs {what}, (a) linear, (b) delta = 10",
        )
        coords = {what: x}
        _save_netcdf(
            out,
            f"fig{fig_m}_fig{fig_e}_power_vs_{what}",
            {
                f"{n}_{tag}": ([what], _column(rows, n))
                for n in ("P_h", "P_alpha", "P_e")
                for tag, rows in (("linear", rows_lin), ("delta10", rows_nl))
            },
            coords,
            attrs,
        )
        ph = _column(rows_nl, "P_h") - _column(rows_lin, "P_h")
        pa = _column(rows_nl, "P_alpha") - _column(rows_lin, "P_alpha")
        pe = _column(rows_nl, "P_e") / _column(rows_lin, "P_e") - 1
        findings.append(
            _finding(
                f"Fig. {fig_m}b",
                f"P_h is higher with delta = 10 than linear (against {what})",
                f"difference {np.nanmin(ph):+.3g} to {np.nanmax(ph):+.3g}",
                bool(np.all(ph > 0)),
            )
        )
        edge = 2.5e-6 if what == "kappa" else 0.15e9
        above = x >= edge
        findings.append(
            _finding(
                f"Fig. {fig_m}a",
                f"P_alpha is lower with delta = 10 from {what} ~ {edge:g}",
                f"difference for {what} >= {edge:g}: "
                f"{np.nanmin(pa[above]):+.3g} to {np.nanmax(pa[above]):+.3g}",
                bool(np.all(pa[above] < 0)),
            )
        )
        first, last = (0.06, -0.03) if what == "kappa" else (0.128, -0.052)
        findings.append(
            _finding(
                f"Fig. {fig_e}",
                f"delta = 10 changes P_e by {first:+.1%} at the "
                f"lowest {what} and {last:+.1%} at the highest",
                f"{pe[0]:+.2%} at {x[0]:g} and {pe[-1]:+.2%} at {x[-1]:g}",
                bool(np.sign(pe[0]) == np.sign(first) and np.sign(pe[-1]) == np.sign(last)),
            )
        )
    # Beyond the paper: why the searched speed is not the Hopf speed.
    ratio = {
        tag: np.abs(_column(rows, "difference") / _column(rows, "last_peak"))
        for tag, rows in data["criterion"].items()
    }
    settings = data["settings"].search
    plotting.plot_criterion(
        data["criterion_speeds"],
        {"linear (delta = 0)": ratio["lin"], "delta = 10": ratio["nl"]},
        data["hopf_seed"],
        settings.tolerance,
        out / "extra_search_criterion.png",
        title=f"Eq. (5) on the Sec. 4 case: |D| / last peak after t = {settings.t_end:g} "
        f"from h = alpha = 0.1",
    )
    _save_netcdf(
        out,
        "extra_search_criterion",
        {
            "relative_difference_linear": (["speed"], ratio["lin"]),
            "relative_difference_delta10": (["speed"], ratio["nl"]),
        },
        {"speed": data["criterion_speeds"]},
        attrs | {"hopf_speed": data["hopf_seed"]},
    )
    # Beyond the paper: the bifurcation diagram (the branch of cycles from the Hopf point).
    branch = data["branch"].to_xarray()
    branch.to_netcdf(out / "extra_bifurcation_diagram.nc")
    plotting.plot_branch(
        branch,
        out / "extra_bifurcation_diagram.png",
        searched_speed=data["searched_seed"],
        title="Sec. 4 case (delta = 10, harvester): the branch of limit cycles from the Hopf point",
    )
    return findings


def _finding(figure: str, paper: str, ours: str, holds: bool) -> dict:
    return {
        "figure": figure,
        "paper": paper,
        "ours": ours,
        "verdict": "borne out" if holds else "not borne out",
    }


def headline_rows(data: dict) -> list[dict]:
    """The Sec. 4 numbers: the paper's, this tool's, the difference."""
    rows = []
    for tag, section in (("lin", "linear"), ("nl", "nonlinear")):
        for harvester in (False, True):
            r = data["headline"][(tag, harvester)]
            what = f"{section}, {'with' if harvester else 'without'} harvester"
            ours = r["hopf"] if tag == "lin" else r["search"]
            note = "Hopf speed" if tag == "lin" else f"search (Hopf {r['hopf']:.4f})"
            rows.append(
                {
                    "quantity": f"U* ({what})",
                    "paper": PAPER[("U*", section, harvester)],
                    "ours": ours,
                    "how": note,
                }
            )
            for name in ("P_h", "P_alpha", "P_e"):
                if (name, section, harvester) in PAPER:
                    how = "window mean at U*"
                    if tag == "nl" and r.get(f"lco_{name}") is not None:
                        how += f" (limit cycle {r[f'lco_{name}']:.4g})"
                    rows.append(
                        {
                            "quantity": f"{name} at flutter ({what})",
                            "paper": PAPER[(name, section, harvester)],
                            "ours": r.get(name, np.nan),
                            "how": how,
                        }
                    )
    return rows


def write_report(data: dict, findings: list[dict], out: Path) -> tuple[Path, Path]:
    """``report.md`` and ``report.html`` (figures inline)."""
    s: ReproduceSettings = data["settings"]
    lines = [
        "# aeroharvest: reproduction of the seed paper",
        "",
        "Paper: *Dissipated energy analysis of aeroelastic system with nonlinear stiffness "
        "with application to energy harvesting* (`../shared/seed/000_4bc61cf687d16c27.txt`).",
        "",
        f"Computed in {data['elapsed']:.1f} s{' (quick mode: coarse grids)' if s.quick else ''}.",
        "",
        "## Reading and settings",
        "",
        "- Canonical reading of `../shared/docs/model.md`: `c = 2b`, `x_f = b - x_alpha b` "
        "(`a = -0.25`), every term of Eq. (2), loads scaled by `m omega_h^2 b` (lift) and "
        "`m omega_h^2 b^2` (moment), `mu = 39.98` from the dimensional list.",
        "- Linear flutter speed: the Hopf speed (eigenvalues of `A(U)`, refined to 1e-13).",
        f"- Nonlinear flutter speed: the paper's search, Eq. (5): E = {s.search.tolerance:g} "
        f"({'relative to the last peak' if s.search.relative else 'absolute'}), simulated time "
        f"{s.search.t_end:g}, signal `{s.search.signal}`, start {s.search.start_speed:g}, "
        f"step {s.search.speed_step:g}, bisection to {s.search.speed_tol:g}, "
        f"{s.search.integrator.method.upper()} with dt = {s.search.integrator.dt:g}. The Hopf speed is given "
        "beside every searched speed.",
        f"- Powers: means of Eq. (4) over the last {s.window_cycles} whole cycles (peak to "
        f"peak of h) of a run of t = {s.t_end:g} (RK4, dt = {s.dt:g}) from the paper's "
        "initial conditions, at the flutter speed of each configuration; for delta = 10 "
        "the limit-cycle means at the same speed are given too.",
        "- Time histories (Figs. 4-11): at the Hopf speed of the linear section of each "
        "harvester setting, linear and delta = 10.",
        "",
        "## Sec. 4 headline numbers",
        "",
        "| quantity | paper | aeroharvest | difference | relative | how |",
        "|---|---|---|---|---|---|",
    ]
    for row in headline_rows(data):
        ours = row["ours"]
        diff = ours - row["paper"] if ours is not None and np.isfinite(ours) else np.nan
        lines.append(
            f"| {row['quantity']} | {row['paper']:.5g} | {ours:.5g} | {diff:+.4g} | "
            f"{diff / row['paper']:+.1%} | {row['how']} |"
        )
    h = data["headline"]
    p_e_lin, p_e_nl = h[("lin", True)].get("P_e", np.nan), h[("nl", True)].get("P_e", np.nan)
    lines += [
        "",
        f'Paper: "the application of non-linearity decreases electrical power ... in '
        f'0.036%" (its own numbers, 1.648e-5 against 1.654e-5, give 0.36%). Here: '
        f"{p_e_nl / p_e_lin - 1:+.2%}.",
        "",
        "## Findings of each figure",
        "",
        "| figure | the paper says | aeroharvest | verdict |",
        "|---|---|---|---|",
    ]
    for f in findings:
        lines.append(f"| {f['figure']} | {f['paper']} | {f['ours']} | {f['verdict']} |")
    lines += [
        "",
        "## Investigation of the differences",
        "",
        "The flutter speeds differ from the paper's by far more than any numerical error "
        "(the Hopf speeds here agree with an independent implementation to 1e-15 and the "
        "Lee, Price & Wong (1999) check to its published digits). Linear flutter speeds "
        "under the readings `../shared/docs/model.md` leaves open:",
        "",
        "| reading | flutter speed | divergence speed |",
        "|---|---|---|",
    ]
    for name, r in data["alternatives"]:
        flutter = "none below 200" if r["flutter"] is None else f"{r['flutter']:.5f}"
        divergence = "none" if r["divergence"] is None else f"{r['divergence']:.5f}"
        lines.append(f"| {name} | {flutter} | {divergence} |")
    lines += [
        "",
        "The paper's linear values are 1.6915 (no harvester) and 1.7247 (harvester). "
        "No single reading above gives them; the harvester's relative effect "
        f"({h[('lin', True)]['hopf'] / h[('lin', False)]['hopf'] - 1:+.2%} here, +1.96% in "
        "the paper) is close, which points at a difference in the aeroelastic section "
        "(damping or aerodynamic terms) rather than in the harvester.",
        "",
        "The paper's nonlinear flutter speed belongs to its detection criterion, not to the "
        "system: `delta h^3` leaves the Hopf point where it is. Searched speed (3-DOF, "
        "delta = 10) against the settings the paper leaves open:",
        "",
        "| E (relative) | simulated time | searched speed | Hopf speed |",
        "|---|---|---|---|",
    ]
    for (e, t), r in data["sensitivity"]:
        searched = "not found" if r["search"] is None else f"{r['search']:.5f}"
        lines.append(f"| {e:g} | {t:g} | {searched} | {r['hopf']:.5f} |")
    lines += [
        "",
        "Why (figure below): for the linear section `|D|/peak` after a finite time dips to zero only "
        "at the Hopf speed, so the criterion holds in a window of width proportional to E around "
        "it. With `delta = 10` the motion near the Hopf speed creeps slowly towards a small limit "
        "cycle (the cycle's own attraction rate vanishes at a Hopf point), so `|D|/peak` is still "
        "large after `t_end` and falls below E only some way above the Hopf speed; a looser E or "
        'a longer run moves the crossing, which is the paper\'s "nonlinear flutter speed".',
        "",
        "![extra_search_criterion](extra_search_criterion.png)",
        "",
        *_branch_section(data),
        "## Figures",
        "",
    ]
    pngs = sorted(out.glob("fig*.png"))
    for png in pngs:
        lines.append(f"![{png.stem}]({png.name})")
        lines.append("")
    md = out / "report.md"
    md.write_text("\n".join(lines) + "\n")
    html = out / "report.html"
    html.write_text(_markdown_to_html("\n".join(lines), out))
    return md, html


def _branch_section(data: dict) -> list[str]:
    """The report's section on the branch of cycles and the type of the Hopf point."""
    point, branch = data["hopf_point"], data["branch"]
    users = [p for p in branch.points if p.label == "user"]
    searched = data["searched_seed"]
    at_search = min(users, key=lambda p: abs(p.value - searched)) if users and searched else None
    lines = [
        "## Beyond the paper: the Hopf point's type and the branch of limit cycles",
        "",
        f"The Sec. 4 case (delta = 10, harvester) has its Hopf point at U = {point.value:.6f} "
        f"(frequency {point.frequency:.6f}); the first Lyapunov coefficient (with the critical "
        f"eigenvector scaled to h = 1) is l1 = {point.first_lyapunov_coefficient:.6g}: the point "
        f"is **{point.criticality}**, stable limit cycles grow from it as "
        f"A_h^2 = {point.amplitude_coefficient:.6g} (U - U_H), and no cycle exists below it "
        "(no hysteresis). The branch of cycles continued from the Hopf point "
        f"({len(branch.points)} points to U = {branch.points[-1].value:.4g}, pseudo-arclength "
        "multiple shooting, Floquet multipliers at every point) has "
        f"{'no bifurcation' if not branch.bifurcations else ', '.join(b.type for b in branch.bifurcations)}"
        f" and stays stable (largest non-trivial multiplier {max(p.max_multiplier for p in branch.points):.4f}).",
        "",
    ]
    if at_search is not None:
        lines += [
            f"The paper's searched speed ({searched:.5f} with the settings above) sits on this "
            f"stable branch: the cycle there has A_h = {at_search.amplitude['h']:.5g}, "
            f"P_h = {at_search.power['P_h']:.4g}, P_alpha = {at_search.power['P_alpha']:.4g}, "
            f"P_e = {at_search.power['P_e']:.4g} (period {at_search.period:.5f}). The search's "
            "speed is where a slowly growing oscillation first passes its finite-time test on "
            "this branch, not a property of the section.",
            "",
        ]
    lines += ["![extra_bifurcation_diagram](extra_bifurcation_diagram.png)", ""]
    return lines


def _markdown_to_html(text: str, folder: Path) -> str:
    import html as escape

    body = []
    table_open = False
    for line in text.splitlines():
        if line.startswith("|"):
            cells = [c.strip() for c in line.strip("|").split("|")]
            if set("".join(cells)) <= set("-"):
                continue
            if not table_open:
                body.append("<table>")
                table_open = True
                body.append(
                    "<tr>" + "".join(f"<th>{escape.escape(c)}</th>" for c in cells) + "</tr>"
                )
                continue
            body.append("<tr>" + "".join(f"<td>{escape.escape(c)}</td>" for c in cells) + "</tr>")
            continue
        if table_open:
            body.append("</table>")
            table_open = False
        if line.startswith("!["):
            name = line[line.index("(") + 1 : -1]
            encoded = base64.b64encode((folder / name).read_bytes()).decode()
            body.append(
                f'<p><img alt="{name}" src="data:image/png;base64,{encoded}" '
                'style="max-width:100%"></p>'
            )
        elif line.startswith("#"):
            level = len(line) - len(line.lstrip("#"))
            body.append(f"<h{level}>{escape.escape(line.lstrip('# '))}</h{level}>")
        elif line.startswith("- "):
            body.append(f"<li>{escape.escape(line[2:])}</li>")
        elif line.strip():
            body.append(f"<p>{escape.escape(line)}</p>")
    if table_open:
        body.append("</table>")
    style = (
        "body{font-family:sans-serif;max-width:1000px;margin:auto}table{border-collapse:"
        "collapse}td,th{border:1px solid #ccc;padding:3px 6px;font-size:90%}"
    )
    return (
        f"<!doctype html><html><head><meta charset='utf-8'><title>aeroharvest reproduction"
        f"</title><style>{style}</style></head><body>{''.join(body)}</body></html>"
    )


def reproduce(out: str | os.PathLike = "paper", settings: ReproduceSettings | None = None) -> Path:
    """Compute, draw and report the paper's study into ``out``; returns the report's path."""
    settings = settings or ReproduceSettings()
    out = Path(out)
    data = study(settings)
    findings = draw(data, out)
    md, _ = write_report(data, findings, out)
    return md
