"""aeroharvest: nonlinear aeroelastic energy harvesting on a pitch-plunge typical section.

Public API::

    case = aeroharvest.load_case("seed-quasi-steady")      # a preset, or a TOML case file
    aeroharvest.flutter(case).speed                        # linear flutter (Hopf) speed, U/(omega_h b)
    run = aeroharvest.simulate(case, speed=2.1, t_end=500, method="rkf45")
    run.to_xarray()
    cycle = aeroharvest.limit_cycle(case, speed=2.1)       # period, amplitudes, Eq. (4) powers
    aeroharvest.nonlinear_flutter_search(case)             # the paper's Eq. (5), beside the Hopf speed
    aeroharvest.sweep(case, {"harvester.kappa": [2e-6, 5e-6, 8e-6]}, "flutter")
    aeroharvest.hopf(case)                                 # Hopf point, l1, super-/subcritical
    aeroharvest.continue_cycles(case, stop=2.4)            # the branch of cycles, folds, stability
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Concatenate, ParamSpec, TypeVar

from aeroharvest._version import __version__ as __version__
from aeroharvest.analysis.bifurcation import boundary as _boundary
from aeroharvest.analysis.bifurcation import case_branch as _case_branch
from aeroharvest.analysis.bifurcation import hopf as _hopf
from aeroharvest.analysis.bifurcation.boundary import HopfBoundary
from aeroharvest.analysis.bifurcation.branch import ContinuationSettings, CycleBranch
from aeroharvest.analysis.bifurcation.hopf import HopfPoint
from aeroharvest.analysis.cycles import limit_cycle as _limit_cycle
from aeroharvest.analysis.cycles.common import CycleSettings, LimitCycle
from aeroharvest.analysis.linear import dispatch as _linear
from aeroharvest.analysis.linear import eigenvalues as _eigenvalues
from aeroharvest.analysis.linear.common import FlutterSettings, LinearFlutter
from aeroharvest.analysis.linear.eigenvalues import EigenvalueSweep
from aeroharvest.analysis.time import march as _march
from aeroharvest.analysis.time import search as _search
from aeroharvest.analysis.time import simulate as _simulate
from aeroharvest.analysis.time.march import Hysteresis, MarchSettings
from aeroharvest.analysis.time.response import ResponseSettings, response_batch
from aeroharvest.analysis.time.search import (
    NonlinearFlutter,
    SearchSettings,
    nonlinear_flutter_search_batch,
)
from aeroharvest.analysis.time.simulate import TimeHistory
from aeroharvest.casefile import (
    as_case,
    case_from_table,
    case_to_table,
    load_case,
    to_toml,
    with_overrides,
)
from aeroharvest.integrators import IntegratorSettings
from aeroharvest.model import (
    AeroelasticSystem,
    Case,
    DegreeOfFreedomStiffness,
    DimensionalSection,
    Harvester,
    InitialConditions,
    PetersAerodynamics,
    QuasiSteadyAerodynamics,
    StiffnessNonlinearity,
    Structure,
    TheodorsenAerodynamics,
    UnsteadyAerodynamics,
    WagnerApproximation,
)
from aeroharvest.presets import PRESETS
from aeroharvest.sweeps import sweep
from aeroharvest.validation import ParameterError

_P = ParamSpec("_P")
_R = TypeVar("_R")
#: What the functions of this namespace take as a case: a case, a case file or a preset name.
CaseLike = Case | str | Path


def _resolving(
    analysis: Callable[Concatenate[Case, _P], _R],
) -> Callable[Concatenate[CaseLike, _P], _R]:
    """``analysis`` with its case given as a :class:`Case`, a case file or a preset name.

    The analyses themselves take cases (they know nothing of files); this namespace is where a
    name becomes a case, once, before the analysis runs.
    """

    @functools.wraps(analysis)
    def resolved(case: CaseLike, /, *args: _P.args, **kwargs: _P.kwargs) -> _R:
        return analysis(as_case(case), *args, **kwargs)

    return resolved


def _resolving_each(
    analysis: Callable[Concatenate[Sequence[Case], _P], _R],
) -> Callable[Concatenate[Sequence[CaseLike], _P], _R]:
    """:func:`_resolving` for an analysis of many cases."""

    @functools.wraps(analysis)
    def resolved(cases: Sequence[CaseLike], /, *args: _P.args, **kwargs: _P.kwargs) -> _R:
        return analysis([as_case(case) for case in cases], *args, **kwargs)

    return resolved


eigenvalues = _resolving(_eigenvalues.eigenvalues)
eigenvalue_sweep = _resolving(_linear.eigenvalue_sweep)
linear_flutter = _resolving(_linear.linear_flutter)
linear_flutter_batch = _resolving_each(_linear.linear_flutter_batch)
limit_cycle = _resolving(_limit_cycle.limit_cycle)
nonlinear_flutter_search = _resolving(_search.nonlinear_flutter_search)
march = _resolving(_march.march)
hopf = _resolving(_hopf.hopf)
continue_cycles = _resolving(_case_branch.continue_cycles)
hopf_boundary = _resolving(_boundary.hopf_boundary)


def flutter(case: CaseLike, settings: FlutterSettings | None = None) -> LinearFlutter:
    """Linear flutter speed and frequency of a case, a case file or a preset.

    ``case`` is a :class:`Case`, a case file or a preset name. See
    :func:`aeroharvest.analysis.linear.dispatch.linear_flutter`.

    The same as :func:`linear_flutter`, which it calls; ``case`` may also be a name.

    Parameters
    ----------
    case : Case or str
        The case, a case file or a preset name.
    settings : FlutterSettings, optional
        Scan range, grid step and tolerance.

    Returns
    -------
    LinearFlutter
        ``speed`` (``U/(omega_h b)``), ``frequency`` (``omega/omega_h``), ``divergence_speed``,
        ``status`` and ``message``.

    Raises
    ------
    ParameterError
        If the case or a setting is not valid.

    See Also
    --------
    linear_flutter : The same, documented in full.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> result = ah.flutter("seed-quasi-steady")
    >>> round(result.speed, 5), round(result.frequency, 5)
    (2.01674, 0.62036)
    """
    return _linear.linear_flutter(as_case(case), settings)


def simulate(case: CaseLike, **options) -> TimeHistory:
    """Time history of a case, a case file or a preset at one speed.

    The same as :func:`aeroharvest.analysis.time.simulate.simulate`, which documents every option.

    Parameters
    ----------
    case : Case or str
        The case, a case file or a preset name.
    **options
        Keyword-only: ``speed`` (``U/(omega_h b)``, required), ``t_end`` (``tau``), ``integrator``
        or its options as keywords (``method="rkf45", rtol=1e-9``), ``save_every``,
        ``displacement_bound``, ``initial_state``.

    Returns
    -------
    TimeHistory
        Times, states with their labels, a status and the settings used.

    Raises
    ------
    ParameterError
        If an option is unknown or out of range, or the case is not valid.

    See Also
    --------
    limit_cycle : The closed cycle the motion settles on.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> run = ah.simulate("seed-quasi-steady", speed=2.1, t_end=100.0, method="rkf45", rtol=1e-9)
    >>> run.status, run.method, float(run.t[-1])
    ('completed', 'rkf45', 100.0)
    """
    return _simulate.simulate(as_case(case), **options)


__all__ = [
    "ContinuationSettings",
    "CycleBranch",
    "DegreeOfFreedomStiffness",
    "HopfBoundary",
    "HopfPoint",
    "Hysteresis",
    "IntegratorSettings",
    "MarchSettings",
    "StiffnessNonlinearity",
    "continue_cycles",
    "hopf",
    "hopf_boundary",
    "march",
    "CycleSettings",
    "LimitCycle",
    "NonlinearFlutter",
    "ResponseSettings",
    "SearchSettings",
    "limit_cycle",
    "linear_flutter_batch",
    "nonlinear_flutter_search",
    "nonlinear_flutter_search_batch",
    "response_batch",
    "sweep",
    "PRESETS",
    "AeroelasticSystem",
    "Case",
    "DimensionalSection",
    "EigenvalueSweep",
    "FlutterSettings",
    "Harvester",
    "InitialConditions",
    "LinearFlutter",
    "ParameterError",
    "PetersAerodynamics",
    "QuasiSteadyAerodynamics",
    "Structure",
    "TheodorsenAerodynamics",
    "TimeHistory",
    "UnsteadyAerodynamics",
    "WagnerApproximation",
    "case_from_table",
    "case_to_table",
    "eigenvalue_sweep",
    "eigenvalues",
    "flutter",
    "linear_flutter",
    "load_case",
    "simulate",
    "to_toml",
    "with_overrides",
]
