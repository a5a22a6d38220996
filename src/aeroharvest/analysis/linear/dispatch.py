"""The entry points of the linear analyses: each chooses the state-space method (time-domain models,
:mod:`~aeroharvest.analysis.linear.state_space`) or the frequency-domain one (exact Theodorsen,
:mod:`~aeroharvest.analysis.linear.frequency_domain`) for every case it is given.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from aeroharvest.analysis.linear.common import FlutterSettings, LinearFlutter, flutter_point
from aeroharvest.analysis.linear.divergence import divergence_of_stack, divergence_speeds
from aeroharvest.analysis.linear.eigenvalues import EigenvalueSweep, check_speeds, track_modes
from aeroharvest.analysis.linear.frequency_domain import (
    pk_eigenvalue_sweep,
    theodorsen_flutter_batch,
    theodorsen_twin,
)
from aeroharvest.analysis.linear.state_space import state_space_flutter
from aeroharvest.model import Case
from aeroharvest.model.aerodynamics import PetersAerodynamics, UnsteadyAerodynamics
from aeroharvest.model.case import check_case
from aeroharvest.model.impedance_stack import ImpedanceStack


def linear_flutter_batch(
    cases: Sequence[Case], settings: FlutterSettings | None = None
) -> list[LinearFlutter]:
    """:func:`linear_flutter` for many cases at once, vectorised over the cases of each layout.

    The first crossing of each case is bracketed by the sign of the Hurwitz determinant up the
    grid (module docstring), refined by Newton's method on ``det Z(i omega, U) = 0`` for all cases
    together, and checked with the eigenvalues of ``A`` at the speed found. Cases the Hurwitz scan
    cannot decide take the eigenvalue scan up the grid, with bisection on the polished growth
    rate where Newton fails. Exact Theodorsen cases (no ``A(U)``) and
    ``settings.compare_theodorsen`` are handled by
    :func:`aeroharvest.analysis.linear.dispatch.flutter_with_frequency_domain`.

    Parameters
    ----------
    cases : list of Case or str
        The cases (cases, case files or preset names), in any mix of models and layouts.
    settings : FlutterSettings, optional
        Scan range, grid step and tolerance, for all cases.

    Returns
    -------
    list of LinearFlutter
        One result per case, in the order of ``cases``.

    Raises
    ------
    ParameterError
        If a case or a setting is not valid.

    See Also
    --------
    linear_flutter : One case.

    Examples
    --------
    >>> import dataclasses
    >>> import aeroharvest as ah
    >>> base = ah.load_case("seed-quasi-steady")
    >>> cases = [
    ...     dataclasses.replace(base, harvester=dataclasses.replace(base.harvester, kappa=k))
    ...     for k in (2e-6, 5e-6, 8e-6)
    ... ]
    >>> [round(r.speed, 4) for r in ah.linear_flutter_batch(cases)]
    [1.9811, 2.0167, 2.0847]
    """
    settings = settings or FlutterSettings()
    resolved = [check_case(case) for case in cases]
    if not resolved:
        return []
    if settings.compare_theodorsen or any(not case.aero.time_domain for case in resolved):
        # Exact Theodorsen cases, and the comparison: aeroharvest.analysis.linear.frequency_domain.
        return flutter_with_frequency_domain(resolved, settings)
    return state_space_flutter(resolved, settings)


def linear_flutter(case: Case, settings: FlutterSettings | None = None) -> LinearFlutter:
    """Linear flutter speed and frequency of ``case`` (eigenvalues of ``A(U)``, refined on ``det Z``).

    The flutter (Hopf) speed is the first ``U`` at which the largest real part of an oscillatory
    eigenvalue of the state matrix of Eq. (3) crosses zero; it is refined by Newton's method on the
    reduced characteristic function ``det Z(i omega, U) = 0`` to ``settings.rtol``. The nonlinear
    term ``delta h^3`` has no part in it: it leaves the linearisation, and so the Hopf point,
    unchanged. The same computation as :func:`linear_flutter_batch` for one case.

    Parameters
    ----------
    case : Case or str
        The case (its harvester, aerodynamics and structure; initial conditions play no part).
    settings : FlutterSettings, optional
        Scan range, grid step and refinement tolerance (:class:`FlutterSettings`).

    Returns
    -------
    LinearFlutter
        ``speed`` (``U/(omega_h b)``), ``frequency`` (``omega/omega_h``), ``divergence_speed``,
        ``status`` (``"flutter"``, ``"stable"`` or ``"unstable-at-start"``), ``message``, and the
        check ``critical_real_part`` recomputed from ``A`` at the reported speed.

    Raises
    ------
    ParameterError
        If the case or a setting is not valid.

    See Also
    --------
    linear_flutter_batch : Many cases at once.
    eigenvalue_sweep : The modes over a range of speeds (V-g-f).
    hopf : The same point with its type (super- or subcritical).

    Examples
    --------
    >>> import aeroharvest as ah
    >>> result = ah.linear_flutter(ah.load_case("seed-quasi-steady"))
    >>> round(result.speed, 5), round(result.divergence_speed, 5)
    (2.01674, 2.48835)
    """
    return linear_flutter_batch([case], settings)[0]


def flutter_with_frequency_domain(
    cases: list[Case], settings: FlutterSettings
) -> list[LinearFlutter]:
    """:func:`~aeroharvest.analysis.linear.dispatch.linear_flutter_batch` for a mix of time- and
    frequency-domain cases, and the exact-Theodorsen speed beside each Jones-Wagner and Peters
    speed when ``settings.compare_theodorsen``.

    Time-domain cases go through the vectorised search (without the comparison); the Theodorsen
    twin of each compared case starts Newton from that case's own flutter point.
    """
    cases = list(cases)
    plain = dataclasses.replace(settings, compare_theodorsen=False)
    results: dict[int, LinearFlutter] = {}  # by position in cases: each is timed or framed
    timed = [i for i, case in enumerate(cases) if case.aero.time_domain]
    framed = [i for i, case in enumerate(cases) if not case.aero.time_domain]
    if timed:
        found = state_space_flutter([cases[i] for i in timed], plain)
        for i, result in zip(timed, found, strict=True):
            results[i] = dataclasses.replace(result, settings=settings)
    if framed:
        found = theodorsen_flutter_batch([cases[i] for i in framed], settings)
        for i, result in zip(framed, found, strict=True):
            results[i] = result
    if settings.compare_theodorsen:
        compared = [
            i for i in timed if isinstance(cases[i].aero, UnsteadyAerodynamics | PetersAerodynamics)
        ]
        if compared:
            starts = [flutter_point(results[i]) for i in compared]
            exact = theodorsen_flutter_batch(
                [theodorsen_twin(cases[i]) for i in compared], plain, starts
            )
            for i, result in zip(compared, exact, strict=True):
                results[i] = dataclasses.replace(results[i], exact_theodorsen_speed=result.speed)
    return [results[i] for i in range(len(cases))]


def eigenvalue_sweep(case: Case, speeds: np.ndarray) -> EigenvalueSweep:
    """Compute the eigenvalues of ``A(U)`` at every speed in ``speeds``, tracked by continuity.

    Parameters
    ----------
    case : Case or str
        The case, a case file or a preset name.
    speeds : array_like
        Dimensionless speeds ``U/(omega_h b)``, finite and >= 0.

    Returns
    -------
    EigenvalueSweep
        ``eigenvalues[k, j]`` of mode ``j`` at ``speeds[k]`` (modes matched between neighbouring
        speeds by least total distance), with growth rates, frequencies and damping ratios.
        A frequency-domain model (exact Theodorsen) has no ``A(U)``: its modes come from the p-k
        method (:func:`aeroharvest.analysis.linear.frequency_domain.pk_eigenvalue_sweep`).

    Raises
    ------
    ParameterError
        If a speed is negative or not finite, or ``speeds`` is empty.

    See Also
    --------
    eigenvalues : At one speed.

    Examples
    --------
    >>> import numpy as np
    >>> import aeroharvest as ah
    >>> modes = ah.eigenvalue_sweep("seed-quasi-steady", np.linspace(0.1, 2.5, 25))
    >>> bool((modes.growth_rate[0] < 0).all()), bool((modes.growth_rate[-1] > 0).any())
    (True, True)
    """
    case = check_case(case)
    speeds = check_speeds(speeds)
    if not case.aero.time_domain:
        return pk_eigenvalue_sweep(case, speeds)
    return track_modes(case, speeds)


def divergence_speed(case: Case, settings: FlutterSettings | None = None) -> float | None:
    """First speed where ``det Z(0, U)`` (the static stiffness) changes sign, or None.

    The static stiffness is ``Z0 + U^2 Z2`` exactly (the harvester adds nothing at ``s = 0``), so
    ``det Z(0, U)`` is a quadratic in ``U^2``, solved in closed form (for every model: exact
    Theodorsen has ``C(0) = 1``, the Wagner and Peters lags settle to the same static loads).
    """
    if not case.aero.time_domain:
        value = divergence_speeds([case], settings or FlutterSettings())[0]
        return None if np.isnan(value) else float(value)
    value = divergence_of_stack(ImpedanceStack.from_cases([case]), settings or FlutterSettings())[0]
    return None if np.isnan(value) else float(value)
