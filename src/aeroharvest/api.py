"""The package's public names, all imported: what ``import aeroharvest`` gives on first use.

:mod:`aeroharvest` itself is light (its version and the list of its public names,
``aeroharvest.__all__``): the command line imports it before every command, and a command imports
only the modules it needs. The first access to a public name (``aeroharvest.flutter``, ``from
aeroharvest import Case``) imports this module, which imports the analyses, the model, the case
files and the sweeps, and wraps the analyses so that each takes a case, a case file or a preset
name.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Concatenate, ParamSpec, TypeVar

from aeroharvest.analysis.bifurcation import boundary as _boundary
from aeroharvest.analysis.bifurcation import case_branch as _case_branch
from aeroharvest.analysis.bifurcation import hopf as _hopf
from aeroharvest.analysis.bifurcation.boundary import HopfBoundary as HopfBoundary
from aeroharvest.analysis.bifurcation.branch import ContinuationSettings as ContinuationSettings
from aeroharvest.analysis.bifurcation.branch import CycleBranch as CycleBranch
from aeroharvest.analysis.bifurcation.hopf import HopfPoint as HopfPoint
from aeroharvest.analysis.cycles import limit_cycle as _limit_cycle
from aeroharvest.analysis.cycles import load_matching as _load_matching
from aeroharvest.analysis.cycles.common import CycleSettings as CycleSettings
from aeroharvest.analysis.cycles.common import LimitCycle as LimitCycle
from aeroharvest.analysis.cycles.load_matching import LoadMatch as LoadMatch
from aeroharvest.analysis.cycles.load_matching import LoadSettings as LoadSettings
from aeroharvest.analysis.linear import dispatch as _linear
from aeroharvest.analysis.linear import eigenvalues as _eigenvalues
from aeroharvest.analysis.linear import frequency_response as _frequency_response
from aeroharvest.analysis.linear.common import FlutterSettings as FlutterSettings
from aeroharvest.analysis.linear.common import LinearFlutter as LinearFlutter
from aeroharvest.analysis.linear.eigenvalues import EigenvalueSweep as EigenvalueSweep
from aeroharvest.analysis.linear.frequency_response import (
    FrequencyResponse as FrequencyResponse,
)
from aeroharvest.analysis.time import march as _march
from aeroharvest.analysis.time import search as _search
from aeroharvest.analysis.time import simulate as _simulate
from aeroharvest.analysis.time.march import Hysteresis as Hysteresis
from aeroharvest.analysis.time.march import MarchSettings as MarchSettings
from aeroharvest.analysis.time.response import ResponseSettings as ResponseSettings
from aeroharvest.analysis.time.response import response_batch as response_batch
from aeroharvest.analysis.time.search import NonlinearFlutter as NonlinearFlutter
from aeroharvest.analysis.time.search import SearchSettings as SearchSettings
from aeroharvest.analysis.time.search import (
    nonlinear_flutter_search_batch as nonlinear_flutter_search_batch,
)
from aeroharvest.analysis.time.simulate import TimeHistory as TimeHistory
from aeroharvest.analysis.time.window import window_summary as window_summary
from aeroharvest.casefile import as_case
from aeroharvest.casefile import case_from_table as case_from_table
from aeroharvest.casefile import case_to_table as case_to_table
from aeroharvest.casefile import load_case as load_case
from aeroharvest.casefile import to_toml as to_toml
from aeroharvest.casefile import with_overrides as with_overrides
from aeroharvest.integrators import IntegratorSettings as IntegratorSettings
from aeroharvest.model import AeroelasticSystem as AeroelasticSystem
from aeroharvest.model import Case as Case
from aeroharvest.model import DegreeOfFreedomStiffness as DegreeOfFreedomStiffness
from aeroharvest.model import DimensionalSection as DimensionalSection
from aeroharvest.model import Harvester as Harvester
from aeroharvest.model import InitialConditions as InitialConditions
from aeroharvest.model import PetersAerodynamics as PetersAerodynamics
from aeroharvest.model import QuasiSteadyAerodynamics as QuasiSteadyAerodynamics
from aeroharvest.model import Scales as Scales
from aeroharvest.model import StiffnessNonlinearity as StiffnessNonlinearity
from aeroharvest.model import Structure as Structure
from aeroharvest.model import TheodorsenAerodynamics as TheodorsenAerodynamics
from aeroharvest.model import UnsteadyAerodynamics as UnsteadyAerodynamics
from aeroharvest.model import WagnerApproximation as WagnerApproximation
from aeroharvest.model import case_from_si as case_from_si
from aeroharvest.model import si_from_case as si_from_case
from aeroharvest.model import si_parameter as si_parameter
from aeroharvest.presets import PRESETS as PRESETS
from aeroharvest.sweeps import sweep as sweep
from aeroharvest.validation import ParameterError as ParameterError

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
frequency_response = _resolving(_frequency_response.frequency_response)
linear_flutter = _resolving(_linear.linear_flutter)
linear_flutter_batch = _resolving_each(_linear.linear_flutter_batch)
limit_cycle = _resolving(_limit_cycle.limit_cycle)
optimum_load = _resolving(_load_matching.optimum_load)
nonlinear_flutter_search = _resolving(_search.nonlinear_flutter_search)
march = _resolving(_march.march)
hopf = _resolving(_hopf.hopf)
continue_cycles = _resolving(_case_branch.continue_cycles)
switch_branch = _case_branch.switch_branch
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
