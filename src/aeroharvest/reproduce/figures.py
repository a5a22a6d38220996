"""The reproduction's figures: one function per figure, each drawing it, saving its data and
checking the paper's findings on it.

Every figure function takes the :class:`~aeroharvest.reproduce.study.StudyData` and the output
folder, writes its PNG (through :mod:`aeroharvest.plotting`) and its data (NetCDF, with the
settings and the reading in the attributes), and returns the findings it checks: what the paper
says, what these results give, and whether they bear it out. :func:`draw` runs them all in the
paper's order.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from aeroharvest import plotting
from aeroharvest.reproduce.jobs import Row
from aeroharvest.reproduce.study import StudyData
from aeroharvest.storage import write_dataset

#: A finding of the paper checked on a figure: ``figure``, ``paper``, ``ours``, ``verdict``.
Finding = dict[str, str]
#: Where each time history's amplitude difference must stay below, by variable (Figs. 4-11).
HISTORY_LIMITS = {"h_dot": (3e-3, 5e-3, 2.5e-3, 2.5e-3), "v": (1.5, 6.0, 3.0, 2.0)}
#: The figure numbers of the time histories, by variable.
HISTORY_FIGURES = {"h_dot": (4, 5, 6, 7), "v": (8, 9, 10, 11)}


def finding(figure: str, paper: str, ours: str, holds: bool) -> Finding:
    """A finding of ``figure``: the paper's statement, ours, and the verdict."""
    return {
        "figure": figure,
        "paper": paper,
        "ours": ours,
        "verdict": "borne out" if holds else "not borne out",
    }


def column(rows: list[Row], key: str) -> np.ndarray:
    """``key`` of every row as floats (NaN where a row has none)."""
    return np.array(
        [np.nan if r.get(key) is None else r.get(key, np.nan) for r in rows], dtype=float
    )


def save_netcdf(
    out: Path, name: str, variables: Mapping[str, tuple], coords: dict, attrs: Mapping[str, Any]
) -> None:
    """A figure's data as ``out/name.nc`` (attributes that are not text as JSON)."""
    import xarray as xr

    data = xr.Dataset(
        {k: (tuple(v[0]), np.asarray(v[1], float)) for k, v in variables.items()},
        coords=coords,
        attrs={
            k: json.dumps(v, default=float) if not isinstance(v, str) else v
            for k, v in attrs.items()
        },
    )
    write_dataset(data, out / f"{name}.nc")


def _attrs(data: StudyData) -> dict[str, Any]:
    return {"settings": asdict(data.settings), "reading": "canonical (c = 2b)"}


def figure_2(data: StudyData, out: Path) -> list[Finding]:
    """Fig. 2: flutter speed against kappa, both aerodynamic models, search (a) and
    eigenvalues (b)."""
    k2 = data.kappa2
    f2 = {
        m: {"search": column(data.fig02[m], "search"), "hopf": column(data.fig02[m], "hopf")}
        for m in ("qs", "un")
    }
    models = {"qs": "Dimitriadis (quasi-steady)", "un": "Edwards (unsteady)"}
    plotting.plot_panels(
        k2,
        [
            ("nonlinear_flutter_speed", {models[m]: f2[m]["search"] for m in models}),
            ("flutter_speed", {models[m]: f2[m]["hopf"] for m in models}),
        ],
        out / "fig02_flutter_speed_vs_kappa.png",
        xlabel="harvester.kappa",
        title="Fig. 2: flutter speed vs kappa, (a) RK4 search, (b) eigenvalues (linear section)",
    )
    save_netcdf(
        out,
        "fig02_flutter_speed_vs_kappa",
        {
            f"{kind}_{m}": (["kappa"], f2[m][kind])
            for m in ("qs", "un")
            for kind in ("search", "hopf")
        },
        {"kappa": k2},
        _attrs(data),
    )
    gap_qs = np.nanmax(np.abs(f2["qs"]["search"] - f2["qs"]["hopf"]))
    gap_un = np.nanmax(np.abs(f2["un"]["search"] - f2["un"]["hopf"]))
    d_search = f2["un"]["search"][0] - f2["qs"]["search"][0]
    d_hopf = f2["un"]["hopf"][0] - f2["qs"]["hopf"][0]
    return [
        finding(
            "Fig. 2",
            "search and eigenvalue flutter speeds differ by < 2e-3 "
            "(Dimitriadis) and < 3e-3 (Edwards)",
            f"max differences {gap_qs:.2e} and {gap_un:.2e}",
            bool(gap_qs < 2e-3 and gap_un < 3e-3),
        ),
        finding(
            "Fig. 2",
            "at kappa = 2e-6, Edwards minus Dimitriadis is 0.038 (search) and 0.037 (eigenvalues)",
            f"{d_search:.4f} (search) and {d_hopf:.4f} (eigenvalues)",
            bool(abs(d_search - 0.038) < 0.005 and abs(d_hopf - 0.037) < 0.005),
        ),
    ]


def _flutter_speed_panel(linear: list[Row], nonlinear: list[Row]) -> list[tuple[str, dict]]:
    return [
        (
            "flutter speed",
            {
                "linear (Hopf)": column(linear, "hopf"),
                "delta = 10 (search)": column(nonlinear, "search"),
                "delta = 10 (Hopf)": column(nonlinear, "hopf"),
            },
        )
    ]


def figure_3(data: StudyData, out: Path) -> list[Finding]:
    """Fig. 3: flutter speed against kappa (a) and lambda (b), linear (Hopf) and delta = 10
    (search)."""
    k3, l3 = data.kappa3, data.lam3
    kl, kn = data.kappa["lin"], data.kappa["nl"]
    ll, ln = data.lam["lin"], data.lam["nl"]
    plotting.plot_panels(
        k3,
        _flutter_speed_panel(kl, kn),
        out / "fig03a_flutter_speed_vs_kappa.png",
        xlabel="harvester.kappa",
        title="Fig. 3a: flutter speed vs kappa (lambda = 0.48e9)",
    )
    plotting.plot_panels(
        l3,
        _flutter_speed_panel(ll, ln),
        out / "fig03b_flutter_speed_vs_lambda.png",
        xlabel="harvester.lam",
        title="Fig. 3b: flutter speed vs lambda (kappa = 8e-6)",
    )
    save_netcdf(
        out,
        "fig03_flutter_speed",
        {
            "hopf_vs_kappa": (["kappa"], column(kl, "hopf")),
            "search_vs_kappa_delta10": (["kappa"], column(kn, "search")),
            "hopf_vs_lambda": (["lam"], column(ll, "hopf")),
            "search_vs_lambda_delta10": (["lam"], column(ln, "search")),
        },
        {"kappa": k3, "lam": l3},
        _attrs(data),
    )
    hk = column(kl, "hopf")
    hl = column(ll, "hopf")
    raised = np.concatenate(
        [column(kn, "search") - column(kl, "hopf"), column(ln, "search") - column(ll, "hopf")]
    )
    return [
        finding(
            "Fig. 3a",
            "flutter speed increases with kappa",
            f"Hopf speed {hk[0]:.4f} -> {hk[-1]:.4f}; searched "
            f"{column(kn, 'search')[0]:.4f} -> {column(kn, 'search')[-1]:.4f}",
            bool(np.all(np.diff(hk) > 0) and np.all(np.diff(column(kn, "search")) > 0)),
        ),
        finding(
            "Fig. 3b",
            "flutter speed has its maximum around lambda = 0.5e9",
            f"largest Hopf speed on the grid at lambda = {l3[np.nanargmax(hl)]:.3g}",
            bool(0.25e9 <= l3[np.nanargmax(hl)] <= 1e9),
        ),
        finding(
            "Fig. 3",
            "the nonlinearity increases the flutter speed",
            f"searched (delta = 10) minus Hopf: {np.nanmin(raised):+.4f} to "
            f"{np.nanmax(raised):+.4f}; the Hopf speed itself does not move "
            f"(delta h^3 leaves the linearisation unchanged)",
            bool(np.all(raised > 0)),
        ),
    ]


def time_history_figure(data: StudyData, out: Path, variable: str, k: int) -> list[Finding]:
    """Figs. 4-11: ``variable`` (``h_dot`` or ``v``) against time for the ``k``-th harvester
    setting, linear (a) and delta = 10 (b), at the Hopf speed of the linear section."""
    import xarray as xr

    kind, value, change = data.histories[k]
    linear, nonlinear = data.history[2 * k], data.history[2 * k + 1]
    fig = HISTORY_FIGURES[variable][k]
    caption = (
        f"kappa = {change['kappa']:g}, lambda = {change['lam']:g}, "
        f"U = {data.history_speeds[k]:.5f} (Hopf speed of the linear section)"
    )
    panels: list[tuple[str, xr.Dataset]] = [
        (
            f"(a) linear, {caption}",
            xr.Dataset({variable: ("time", linear[variable])}, coords={"time": linear["t"]}),
        ),
        (
            "(b) delta = 10",
            xr.Dataset({variable: ("time", nonlinear[variable])}, coords={"time": nonlinear["t"]}),
        ),
    ]
    name = f"fig{fig:02d}_{variable}_{kind}_{value:g}"
    plotting.plot_time_histories(
        panels, variable, out / f"{name}.png", title=f"Fig. {fig}: {variable} against time"
    )
    save_netcdf(
        out,
        name,
        {"linear": (["time"], linear[variable]), "delta10": (["time"], nonlinear[variable])},
        {"time": linear["t"]},
        _attrs(data) | {"speed": data.history_speeds[k]},
    )
    tail = slice(-max(10, len(linear["t"]) // 10), None)
    a_lin = 0.5 * np.ptp(linear[variable][tail])
    a_nl = 0.5 * np.ptp(nonlinear[variable][tail])
    limit = HISTORY_LIMITS[variable][k]
    return [
        finding(
            f"Fig. {fig}",
            f"the delta = 10 section has the bigger amplitude of {variable}, "
            f"by less than {limit:g}",
            f"amplitudes over the last tenth: linear {a_lin:.4g}, delta = 10 {a_nl:.4g} "
            f"(difference {a_nl - a_lin:+.3g})",
            bool(a_nl > a_lin and a_nl - a_lin < limit),
        )
    ]


def power_figure(data: StudyData, out: Path, fig: int, tag: str) -> list[Finding]:
    """Figs. 12 (linear) and 13 (delta = 10): mean powers against U, 2-DOF (a) and 3-DOF (b);
    for delta = 10 the limit-cycle means beside the windowed ones."""
    panels = []
    variables = {}
    for harvester in (False, True):
        rows = data.power[(tag, harvester)]
        series = {
            name: column(rows, name)
            for name in ("P_h", "P_alpha", "P_e")
            if harvester or name != "P_e"
        }
        if tag == "nl":
            series |= {
                f"{n} (limit cycle)": column(rows, f"lco_{n}")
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
        f"{data.settings.window_cycles} cycles of t = {data.settings.t_end:g}"
    )
    plotting.plot_panels(
        data.speeds,
        panels,
        out / f"fig{fig}_power_vs_speed.png",
        xlabel="speed",
        title=title,
        logy=True,
    )
    save_netcdf(out, f"fig{fig}_power_vs_speed", variables, {"speed": data.speeds}, _attrs(data))
    return []


def _at_flutter(data: StudyData, what: str) -> tuple[np.ndarray, list[Row], list[Row], str]:
    """The grid, the linear and delta = 10 rows and the key of the powers at flutter against
    ``what`` (``"kappa"`` or ``"lambda"``)."""
    if what == "kappa":
        return data.kappa3, data.kappa["lin"], data.kappa["nl"], "harvester.kappa"
    return data.lam3, data.lam["lin"], data.lam["nl"], "harvester.lam"


def mechanical_power_figure(data: StudyData, out: Path, fig: int, what: str) -> list[Finding]:
    """Figs. 14 (against kappa) and 16 (against lambda): P_alpha (a) and P_h (b) at flutter."""
    x, rows_lin, rows_nl, key = _at_flutter(data, what)
    plotting.plot_panels(
        x,
        [
            (
                "P_alpha",
                {"linear": column(rows_lin, "P_alpha"), "delta = 10": column(rows_nl, "P_alpha")},
            ),
            ("P_h", {"linear": column(rows_lin, "P_h"), "delta = 10": column(rows_nl, "P_h")}),
        ],
        out / f"fig{fig}_mechanical_power_vs_{what}.png",
        xlabel=key,
        title=f"Fig. {fig}: (a) P_alpha, (b) P_h at flutter vs {what}",
    )
    ph = column(rows_nl, "P_h") - column(rows_lin, "P_h")
    pa = column(rows_nl, "P_alpha") - column(rows_lin, "P_alpha")
    edge = 2.5e-6 if what == "kappa" else 0.15e9
    above = x >= edge
    return [
        finding(
            f"Fig. {fig}b",
            f"P_h is higher with delta = 10 than linear (against {what})",
            f"difference {np.nanmin(ph):+.3g} to {np.nanmax(ph):+.3g}",
            bool(np.all(ph > 0)),
        ),
        finding(
            f"Fig. {fig}a",
            f"P_alpha is lower with delta = 10 from {what} ~ {edge:g}",
            f"difference for {what} >= {edge:g}: "
            f"{np.nanmin(pa[above]):+.3g} to {np.nanmax(pa[above]):+.3g}",
            bool(np.all(pa[above] < 0)),
        ),
    ]


def electrical_power_figure(
    data: StudyData, out: Path, fig: int, mechanical: int, what: str
) -> list[Finding]:
    """Figs. 15 (against kappa) and 17 (against lambda): P_e at flutter, linear (a) and
    delta = 10 (b); the data of this figure and of the mechanical one (``mechanical``) in one
    file."""
    x, rows_lin, rows_nl, key = _at_flutter(data, what)
    plotting.plot_panels(
        x,
        [
            ("P_e", {"linear": column(rows_lin, "P_e")}),
            ("P_e", {"delta = 10": column(rows_nl, "P_e")}),
        ],
        out / f"fig{fig}_electrical_power_vs_{what}.png",
        xlabel=key,
        title=f"Fig. {fig}: P_e at flutter vs {what}, (a) linear, (b) delta = 10",
    )
    save_netcdf(
        out,
        f"fig{mechanical}_fig{fig}_power_vs_{what}",
        {
            f"{n}_{tag}": ([what], column(rows, n))
            for n in ("P_h", "P_alpha", "P_e")
            for tag, rows in (("linear", rows_lin), ("delta10", rows_nl))
        },
        {what: x},
        _attrs(data),
    )
    pe = column(rows_nl, "P_e") / column(rows_lin, "P_e") - 1
    first, last = (0.06, -0.03) if what == "kappa" else (0.128, -0.052)
    return [
        finding(
            f"Fig. {fig}",
            f"delta = 10 changes P_e by {first:+.1%} at the "
            f"lowest {what} and {last:+.1%} at the highest",
            f"{pe[0]:+.2%} at {x[0]:g} and {pe[-1]:+.2%} at {x[-1]:g}",
            bool(np.sign(pe[0]) == np.sign(first) and np.sign(pe[-1]) == np.sign(last)),
        )
    ]


def search_criterion_figure(data: StudyData, out: Path) -> list[Finding]:
    """Beyond the paper: Eq. (5)'s criterion against the speed, why the searched speed is not
    the Hopf speed."""
    ratio = {
        tag: np.abs(column(rows, "difference") / column(rows, "last_peak"))
        for tag, rows in data.criterion.items()
    }
    settings = data.settings.search
    plotting.plot_criterion(
        data.criterion_speeds,
        {"linear (delta = 0)": ratio["lin"], "delta = 10": ratio["nl"]},
        data.hopf_seed,
        settings.tolerance,
        out / "extra_search_criterion.png",
        title=f"Eq. (5) on the Sec. 4 case: |D| / last peak after t = {settings.t_end:g} "
        f"from h = alpha = 0.1",
    )
    save_netcdf(
        out,
        "extra_search_criterion",
        {
            "relative_difference_linear": (["speed"], ratio["lin"]),
            "relative_difference_delta10": (["speed"], ratio["nl"]),
        },
        {"speed": data.criterion_speeds},
        _attrs(data) | {"hopf_speed": data.hopf_seed},
    )
    return []


def bifurcation_figure(data: StudyData, out: Path) -> list[Finding]:
    """Beyond the paper: the bifurcation diagram, the branch of cycles from the Hopf point."""
    branch = data.branch.to_xarray()
    branch.to_netcdf(out / "extra_bifurcation_diagram.nc")
    plotting.plot_branch(
        branch,
        out / "extra_bifurcation_diagram.png",
        searched_speed=data.searched_seed,
        title="Sec. 4 case (delta = 10, harvester): the branch of limit cycles from the Hopf point",
    )
    return []


def draw(data: StudyData, out: Path) -> list[Finding]:
    """Draw every figure and save its data; return the findings checked against the paper.

    Parameters
    ----------
    data : StudyData
        What :func:`~aeroharvest.reproduce.study.study` computed.
    out : pathlib.Path
        The folder of the figures and their data (made if missing).

    Returns
    -------
    list of dict
        The findings, figure by figure: ``figure``, ``paper``, ``ours``, ``verdict``.
    """
    out.mkdir(parents=True, exist_ok=True)
    findings = figure_2(data, out) + figure_3(data, out)
    for variable in ("h_dot", "v"):
        for k in range(len(data.histories)):
            findings += time_history_figure(data, out, variable, k)
    findings += power_figure(data, out, 12, "lin") + power_figure(data, out, 13, "nl")
    for mechanical, electrical, what in ((14, 15, "kappa"), (16, 17, "lambda")):
        findings += mechanical_power_figure(data, out, mechanical, what)
        findings += electrical_power_figure(data, out, electrical, mechanical, what)
    findings += search_criterion_figure(data, out)
    findings += bifurcation_figure(data, out)
    return findings
