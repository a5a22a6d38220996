"""The reproduction's report: ``report.md`` and ``report.html`` beside the paper.

:func:`write_report` writes the report, section by section: the reading and settings used, the
Sec. 4 headline numbers beside the paper's (:data:`PAPER`, :func:`headline_rows`), each figure's
finding and its verdict, the investigation of the differences, the branch of cycles of the Sec. 4
case, and every figure. The HTML is the Markdown rendered by markdown-it-py (CommonMark with
tables), every figure inlined as a ``data:`` URI so that the one file shows everything.
"""

from __future__ import annotations

import base64
from pathlib import Path
from typing import Any

import numpy as np

from aeroharvest.reproduce.figures import Finding
from aeroharvest.reproduce.study import StudyData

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
#: The style sheet of ``report.html``.
STYLE = (
    "body{font-family:sans-serif;max-width:1000px;margin:auto}table{border-collapse:"
    "collapse}td,th{border:1px solid #ccc;padding:3px 6px;font-size:90%}img{max-width:100%}"
)


def headline_rows(data: StudyData) -> list[dict[str, Any]]:
    """The Sec. 4 numbers: the paper's, this tool's, the difference.

    Parameters
    ----------
    data : StudyData
        The study.

    Returns
    -------
    list of dict
        ``quantity``, ``paper``, ``ours`` and ``how`` (what ``ours`` is) of every number of
        :data:`PAPER`.
    """
    rows = []
    for tag, section in (("lin", "linear"), ("nl", "nonlinear")):
        for harvester in (False, True):
            r = data.headline[(tag, harvester)]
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


def _reading_section(data: StudyData) -> list[str]:
    s = data.settings
    return [
        "# aeroharvest: reproduction of the seed paper",
        "",
        "Paper: *Dissipated energy analysis of aeroelastic system with nonlinear stiffness "
        "with application to energy harvesting* (`../shared/seed/000_4bc61cf687d16c27.txt`).",
        "",
        f"Computed in {data.elapsed:.1f} s{' (quick mode: coarse grids)' if s.quick else ''}.",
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
        f"{s.search.integrator.method.upper()} with dt = {s.search.integrator.dt:g}. The Hopf "
        "speed is given beside every searched speed.",
        f"- Powers: means of Eq. (4) over the last {s.window_cycles} whole cycles (peak to "
        f"peak of h) of a run of t = {s.t_end:g} (RK4, dt = {s.dt:g}) from the paper's "
        "initial conditions, at the flutter speed of each configuration; for delta = 10 "
        "the limit-cycle means at the same speed are given too.",
        "- Time histories (Figs. 4-11): at the Hopf speed of the linear section of each "
        "harvester setting, linear and delta = 10.",
        "",
    ]


def _headline_section(data: StudyData) -> list[str]:
    lines = [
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
    h = data.headline
    p_e_lin, p_e_nl = h[("lin", True)].get("P_e", np.nan), h[("nl", True)].get("P_e", np.nan)
    return lines + [
        "",
        f'Paper: "the application of non-linearity decreases electrical power ... in '
        f'0.036%" (its own numbers, 1.648e-5 against 1.654e-5, give 0.36%). Here: '
        f"{p_e_nl / p_e_lin - 1:+.2%}.",
        "",
    ]


def _findings_section(findings: list[Finding]) -> list[str]:
    lines = [
        "## Findings of each figure",
        "",
        "| figure | the paper says | aeroharvest | verdict |",
        "|---|---|---|---|",
    ]
    for f in findings:
        lines.append(f"| {f['figure']} | {f['paper']} | {f['ours']} | {f['verdict']} |")
    return lines + [""]


def _investigation_section(data: StudyData) -> list[str]:
    h = data.headline
    lines = [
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
    for name, r in data.alternatives:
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
    for (e, t), r in data.sensitivity:
        searched = "not found" if r["search"] is None else f"{r['search']:.5f}"
        lines.append(f"| {e:g} | {t:g} | {searched} | {r['hopf']:.5f} |")
    return lines + [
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
    ]


def branch_section(data: StudyData) -> list[str]:
    """The report's section on the branch of cycles and the type of the Hopf point."""
    point, branch = data.hopf_point, data.branch
    title = "## Beyond the paper: the Hopf point's type and the branch of limit cycles"
    if point is None:
        return [title, "", f"No branch of cycles: {branch.status} ({branch.message}).", ""]
    users = [p for p in branch.points if p.label == "user"]
    searched = data.searched_seed
    at_search = min(users, key=lambda p: abs(p.value - searched)) if users and searched else None
    bifurcations = (
        ", ".join(b.type for b in branch.bifurcations) if branch.bifurcations else "no bifurcation"
    )
    largest = max(p.max_multiplier for p in branch.points)
    lines = [
        title,
        "",
        f"The Sec. 4 case (delta = 10, harvester) has its Hopf point at U = {point.value:.6f} "
        f"(frequency {point.frequency:.6f}); the first Lyapunov coefficient (with the critical "
        f"eigenvector scaled to h = 1) is l1 = {point.first_lyapunov_coefficient:.6g}: the point "
        f"is **{point.criticality}**, stable limit cycles grow from it as "
        f"A_h^2 = {point.amplitude_coefficient:.6g} (U - U_H), and no cycle exists below it "
        "(no hysteresis). The branch of cycles continued from the Hopf point "
        f"({len(branch.points)} points to U = {branch.points[-1].value:.4g}, pseudo-arclength "
        "multiple shooting, Floquet multipliers at every point) has "
        f"{bifurcations} and stays stable (largest non-trivial multiplier {largest:.4f}).",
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
    return lines + ["![extra_bifurcation_diagram](extra_bifurcation_diagram.png)", ""]


def markdown_to_html(text: str, folder: Path) -> str:
    """``text`` (Markdown: CommonMark with tables) as one HTML page, its images inlined.

    Parameters
    ----------
    text : str
        The Markdown.
    folder : pathlib.Path
        Where the images it names are (PNG files).

    Returns
    -------
    str
        A whole HTML document; every image a ``data:image/png;base64`` URI.
    """
    from markdown_it import MarkdownIt

    parser = MarkdownIt("commonmark", {"html": False}).enable("table")
    tokens = parser.parse(text)
    for token in tokens:
        for child in token.children or []:
            if child.type == "image":
                source = str(child.attrGet("src"))
                encoded = base64.b64encode((folder / source).read_bytes()).decode()
                child.attrSet("src", f"data:image/png;base64,{encoded}")
    body = parser.renderer.render(tokens, parser.options, {})
    return (
        f"<!doctype html><html><head><meta charset='utf-8'><title>aeroharvest reproduction"
        f"</title><style>{STYLE}</style></head><body>{body}</body></html>"
    )


def write_report(data: StudyData, findings: list[Finding], out: Path) -> tuple[Path, Path]:
    """``report.md`` and ``report.html`` (figures inline).

    Parameters
    ----------
    data : StudyData
        The study.
    findings : list of dict
        The findings of the figures (:func:`~aeroharvest.reproduce.figures.draw`).
    out : pathlib.Path
        The folder of the figures; the report is written there.

    Returns
    -------
    tuple of pathlib.Path
        The Markdown and the HTML report.
    """
    lines = (
        _reading_section(data)
        + _headline_section(data)
        + _findings_section(findings)
        + _investigation_section(data)
        + branch_section(data)
        + ["## Figures", ""]
    )
    for png in sorted(out.glob("fig*.png")):
        lines.append(f"![{png.stem}]({png.name})")
        lines.append("")
    md = out / "report.md"
    md.write_text("\n".join(lines) + "\n")
    html = out / "report.html"
    html.write_text(markdown_to_html("\n".join(lines), out))
    return md, html
