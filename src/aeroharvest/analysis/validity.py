"""Where a result leaves the model's validity, said as a warning beside the result.

Every aerodynamic model here is an attached-flow (thin-airfoil) model: its loads are linear in the
pitch and hold only for small angles. A case states its range as ``aero.max_pitch`` (rad, default
10 degrees: :data:`aeroharvest.model.aerodynamics.thin_airfoil.ATTACHED_FLOW_PITCH`); a motion whose
pitch goes beyond it is computed all the same, and its result carries a warning in its message and
its JSON (``warnings``), so that a cycle of 25 degrees is never read as a prediction.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from aeroharvest.model import Case


def pitch_warning(
    case: Case, pitch: float, where: str = "", what: str = "the pitch amplitude"
) -> str | None:
    """The warning for a pitch amplitude (or largest ``|alpha|``) beyond the model's range.

    Parameters
    ----------
    case : Case
        The case (its ``aero.max_pitch``).
    pitch : float
        The pitch amplitude, rad.
    where : str, optional
        Where it is reached, in words (``" at 12 of 40 points"``).
    what : str, optional
        What ``pitch`` is, in words.

    Returns
    -------
    str or None
        The warning, or None within the range.
    """
    limit = case.aero.max_pitch
    if not math.isfinite(pitch) or pitch <= limit:
        return None
    return (
        f"{what} reaches {math.degrees(pitch):.1f} deg{where}, beyond the attached-flow range "
        f"of the {case.aero.model_name} model (aero.max_pitch = {math.degrees(limit):.1f} deg): "
        "its loads are outside their validity there"
    )


def branch_warning(case: Case, values: Iterable[float], pitches: Iterable[float]) -> str | None:
    """The warning for the points of a branch whose pitch amplitude is beyond the model's range.

    Parameters
    ----------
    case : Case
        The case.
    values : iterable of float
        The parameter at each point.
    pitches : iterable of float
        The pitch amplitude at each point, rad.

    Returns
    -------
    str or None
        How many points, from where, and the largest amplitude; None if every point is within.
    """
    pairs = list(zip(values, pitches, strict=True))
    beyond = [(v, a) for v, a in pairs if math.isfinite(a) and a > case.aero.max_pitch]
    if not beyond:
        return None
    first = min(v for v, _ in beyond)
    last = max(v for v, _ in beyond)
    span = f"{first:.6g}" if first == last else f"{first:.6g} to {last:.6g}"
    return pitch_warning(
        case,
        max(a for _, a in beyond),
        f" at {len(beyond)} of {len(pairs)} points (parameter {span})",
    )


def with_warnings(message: str, warnings: Iterable[str]) -> str:
    """``message`` with each warning after it."""
    return "".join([message, *(f"; warning: {w}" for w in warnings)])
