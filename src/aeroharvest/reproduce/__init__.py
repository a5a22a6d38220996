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

The package, part by part: :mod:`~aeroharvest.reproduce.study` (the computation of every figure's
data), :mod:`~aeroharvest.reproduce.jobs` (its jobs, run on the sweeps' executor),
:mod:`~aeroharvest.reproduce.figures` (one function per figure) and
:mod:`~aeroharvest.reproduce.report` (``report.md`` and ``report.html``).
"""

from __future__ import annotations

import os
from pathlib import Path

from aeroharvest.reproduce.figures import draw
from aeroharvest.reproduce.jobs import (
    job_alternative,
    job_criterion,
    job_flutter_point,
    job_history,
    job_power_at_speed,
    job_search,
    run_jobs,
    window_power,
)
from aeroharvest.reproduce.report import PAPER, headline_rows, write_report
from aeroharvest.reproduce.study import (
    ReproduceSettings,
    StudyData,
    alternative_readings,
    study,
)

__all__ = [
    "PAPER",
    "ReproduceSettings",
    "StudyData",
    "alternative_readings",
    "draw",
    "headline_rows",
    "job_alternative",
    "job_criterion",
    "job_flutter_point",
    "job_history",
    "job_power_at_speed",
    "job_search",
    "reproduce",
    "run_jobs",
    "study",
    "window_power",
    "write_report",
]


def reproduce(out: str | os.PathLike = "paper", settings: ReproduceSettings | None = None) -> Path:
    """Compute, draw and report the paper's study into ``out``; returns the report's path.

    Parameters
    ----------
    out : str or os.PathLike, optional
        The folder of the figures, their data and the report.
    settings : ReproduceSettings, optional
        Grids and settings (``quick=True``: coarse grids).

    Returns
    -------
    pathlib.Path
        ``report.md`` (``report.html`` is beside it).
    """
    settings = settings or ReproduceSettings()
    folder = Path(out)
    data = study(settings)
    findings = draw(data, folder)
    md, _ = write_report(data, findings, folder)
    return md
