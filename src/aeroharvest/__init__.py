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

import importlib
from typing import TYPE_CHECKING, Any

from aeroharvest._version import __version__ as __version__

if TYPE_CHECKING:  # type checkers see the names themselves; Python imports them on first use
    from aeroharvest.api import *

#: The public names, the one list of them: :mod:`aeroharvest.api` defines them (it re-exports each
#: with ``import X as X``), and tests/test_quick_start.py checks that the two agree.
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
    "switch_branch",
    "hopf",
    "hopf_boundary",
    "march",
    "CycleSettings",
    "LimitCycle",
    "LoadMatch",
    "LoadSettings",
    "NonlinearFlutter",
    "ResponseSettings",
    "SearchSettings",
    "limit_cycle",
    "optimum_load",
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
    "FrequencyResponse",
    "FlutterSettings",
    "Harvester",
    "InitialConditions",
    "LinearFlutter",
    "ParameterError",
    "PetersAerodynamics",
    "QuasiSteadyAerodynamics",
    "Scales",
    "Structure",
    "TheodorsenAerodynamics",
    "TimeHistory",
    "UnsteadyAerodynamics",
    "WagnerApproximation",
    "case_from_si",
    "case_from_table",
    "case_to_table",
    "eigenvalue_sweep",
    "frequency_response",
    "eigenvalues",
    "flutter",
    "linear_flutter",
    "load_case",
    "si_from_case",
    "si_parameter",
    "simulate",
    "to_toml",
    "window_summary",
    "with_overrides",
]


def __getattr__(name: str) -> Any:
    """A public name, imported with the rest of :mod:`aeroharvest.api` on first use (PEP 562).

    ``import aeroharvest`` imports none of the analyses (nor NumPy, SciPy, Numba): the command
    line starts without them, and each command imports what it needs. The names the namespace
    held before it was lazy are found too: a submodule (``aeroharvest.casefile``) is imported, and
    the other names of :mod:`aeroharvest.api` (``CaseLike``) are its own.
    """
    if name.startswith("__"):
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    if name not in __all__ and name.isidentifier():
        try:
            return importlib.import_module(f"{__name__}.{name}")
        except ModuleNotFoundError as error:
            if error.name != f"{__name__}.{name}":
                raise
    from aeroharvest import api

    if name in __all__:  # once: the next access finds the names here, as any module's
        globals().update((public, getattr(api, public)) for public in __all__)
    try:
        return getattr(api, name)
    except AttributeError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
