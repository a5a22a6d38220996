"""One explicit Runge-Kutta step in generated source, from the tableau's coefficients: its stages, the
step itself with its error estimates, a step cut at the switching surface it crosses (Illinois
regula falsi) and the one loop that cuts a fixed step at every surface it crosses, and the state
checks. The step-size control of the adaptive methods is in
:mod:`~aeroharvest.integrators.codegen.control`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from aeroharvest.integrators.codegen.rhs import (
    indented,
    rhs_lines,
    side_lines,
    switch_value_lines,
    switches,
    unpack_lines,
)
from aeroharvest.integrators.tableaus import Tableau
from aeroharvest.integrators.vector_field import VectorField


def stage_names(tableau: Tableau) -> list[str]:
    return ["f"] + [f"k{i}_" for i in range(1, tableau.stages)]


def combination(coefficients: Sequence[float] | np.ndarray, stages: list[str], j: int) -> str:
    terms = "".join(
        f" + {float(c)!r} * {stage}{j}"
        for c, stage in zip(coefficients, stages, strict=False)
        if c != 0.0
    )
    return f"(0.0{terms})"


def stage_lines(
    tableau: Tableau,
    field: VectorField,
    indent: str,
    step: str,
    count: int | None = None,
    sides: bool = False,
) -> list[str]:
    """Stages 2..s (2..``count``) of an explicit step of size ``step`` from ``y`` (stage 1 is
    ``f = f(y)``); with ``sides``, on the pieces ``side{t}`` (:func:`rhs_lines`)."""
    names = stage_names(tableau)
    lines = []
    for stage in range(1, tableau.stages if count is None else count):
        row = tableau.matrix[stage, :stage]
        lines += [
            f"{indent}x{j} = y{j} + {step} * {combination(row, names, j)}"
            for j in range(field.size)
        ]
        lines += rhs_lines(field, "x", names[stage], indent, sides)
    return lines


def step_lines(
    tableau: Tableau,
    field: VectorField,
    indent: str,
    step: str,
    error: bool,
    sides: bool = False,
) -> list[str]:
    """A whole step of size ``step`` from ``y``: ``z`` (propagated) and, with ``error``, ``e``
    (and ``d``, the secondary estimate, where the method has one); with ``sides``, on the pieces
    ``side{t}`` (:func:`rhs_lines`)."""
    names = stage_names(tableau)
    n = field.size
    # Without an error estimate, an FSAL method's last stage (f at the end) is not needed.
    count = tableau.stages - 1 if tableau.fsal and not error else None
    lines = stage_lines(tableau, field, indent, step, count, sides)
    lines += [
        f"{indent}z{j} = y{j} + {step} * {combination(tableau.weights, names, j)}" for j in range(n)
    ]
    if error:
        if tableau.error_weights is None:
            raise ValueError(f"{tableau.name} has no error estimate")
        lines += [
            f"{indent}e{j} = {step} * {combination(tableau.error_weights, names, j)}"
            for j in range(n)
        ]
        if tableau.secondary_error_weights is not None:
            lines += [
                f"{indent}d{j} = {step} * {combination(tableau.secondary_error_weights, names, j)}"
                for j in range(n)
            ]
    return lines


def crossing_lines(field: VectorField, indent: str, exclude: str = "") -> list[str]:
    """``crossed``: the first switching surface that the step ``y -> z`` crosses, or -1
    (``exclude``: the name of a variable holding a surface not to count)."""
    lines = [f"{indent}crossed = -1"]
    for c, (k, _) in enumerate(switches(field)):
        skip = f"{exclude} != {c} and " if exclude else ""
        lines.append(f"{indent}if crossed < 0 and {skip}((y{k} > s{c}) != (z{k} > s{c})):")
        lines.append(f"{indent}    crossed = {c}")
    return lines


def distance_lines(field: VectorField, indent: str, dst: str) -> list[str]:
    """``dst = z[k] - s`` for the surface ``crossed``."""
    lines = []
    for c, (k, _) in enumerate(switches(field)):
        keyword = "if" if c == 0 else "elif"
        lines += [f"{indent}{keyword} crossed == {c}:", f"{indent}    {dst} = z{k} - s{c}"]
    return lines


def locate_lines(tableau: Tableau, field: VectorField, indent: str, error: bool) -> list[str]:
    """Shorten the step ``hh`` (which crosses surface ``crossed``) to end on the surface.

    Illinois regula falsi on ``tau in (0, hh]`` for ``d(tau) = z_k(tau) - s``: ``lo`` keeps the
    start's side, ``hi`` the other. Ends with ``tau = hi`` (just past the surface, so the next
    step starts on its new side), ``z`` (and ``e``) the step of size ``tau``. Another surface met
    before this one is located in turn.

    The steps of size ``tau`` integrate the smooth pieces of the shapes that the start lies on,
    wherever the stages fall (:func:`side_lines`): the stages of a step that ends on a surface
    straddle it, and the other side's piece there would cost the method its order (a step of
    order ``p`` whose stages have a lower stage order).
    """
    i1, i2, i3 = indent + "    ", indent + "        ", indent + "            "
    lines = [
        f"{indent}for _surface in range(8):",
        *side_lines(field, i1),
        f"{i1}lo = 0.0",
        f"{i1}hi = hh",
        *distance_lines(field, i1, "d_hi"),
    ]
    start = []
    for c, (k, _) in enumerate(switches(field)):
        keyword = "if" if c == 0 else "elif"
        start += [f"{i1}{keyword} crossed == {c}:", f"{i1}    d_lo = y{k} - s{c}"]
    lines += start
    lines += [
        f"{i1}above = d_hi > 0.0",
        f"{i1}side = 0",
        f"{i1}for _iteration in range(100):",
        f"{i2}if hi - lo <= 4e-16 * (abs(t_now) + hi) or d_hi == 0.0:",
        f"{i3}break",
        f"{i2}tau = (lo * d_hi - hi * d_lo) / (d_hi - d_lo)",
        f"{i2}if not (tau > lo and tau < hi):",
        f"{i3}tau = 0.5 * (lo + hi)",
        *step_lines(tableau, field, i2, "tau", False, sides=True),
        *distance_lines(field, i2, "d_tau"),
        f"{i2}if (d_tau > 0.0) == above:",
        f"{i3}hi = tau",
        f"{i3}d_hi = d_tau",
        f"{i3}if side == 1:",
        f"{i3}    d_lo = 0.5 * d_lo",
        f"{i3}side = 1",
        f"{i2}else:",
        f"{i3}lo = tau",
        f"{i3}d_lo = d_tau",
        f"{i3}if side == -1:",
        f"{i3}    d_hi = 0.5 * d_hi",
        f"{i3}side = -1",
        f"{i1}tau = hi",
        *step_lines(tableau, field, i1, "tau", error, sides=True),
        f"{i1}target = crossed",
        *crossing_lines(field, i1, exclude="target"),
        f"{i1}if crossed < 0:",
        f"{i1}    crossed = target",
        f"{i1}    break",
        f"{i1}hh = tau",
    ]
    return lines


def piece_lines(
    tableau: Tableau,
    field: VectorField,
    body: str,
    finish: Callable[[str, str], list[str]],
    start: str = "(step - 1) * dt",
    whole: Callable[[str], list[str]] | None = None,
) -> list[str]:
    """A fixed step ``dt`` of a non-smooth field cut at every switching surface it crosses: the one
    loop of every fixed-step kernel (trajectory, batch, tangents, moments).

    Each piece (the rest of the step, ``hh``) is tried whole; if it crosses a surface it is cut at
    the located switch (``tau``, :func:`locate_lines`). ``finish(indent, h)`` gives the lines that
    take the piece of length ``h`` from ``y`` to ``z`` and leave ``y`` and its slope ``f`` at its
    end (e.g. :func:`end_lines`), from which the next piece starts. ``start``: the time at the
    step's start (:func:`locate_lines`' tolerance is relative to it).

    With ``whole`` (a kernel that takes the slope after the step), a piece that crosses nothing
    ends the step at once with ``whole(indent)`` (``y = z``: :func:`moved_lines`) and only a cut
    piece is finished. Without it, every piece, cut or not, is ended by the one copy of
    ``finish``. Either way each piece performs the same operations in the same order. Why two
    layouts: the fixed-step trajectory and batch kernels have contracted (fma) variants, whose
    bits depend on how the source is laid out (measured: their bits change in the other layout),
    and a tangent step is long, so that a second copy of ``finish`` more than doubles the compile
    time of the shooting kernels (Tsit5 with freeplay: 54 s to 127 s).
    """
    piece = body + "    "
    lines = [
        f"{body}left = dt",
        f"{body}t_now = {start}",
        f"{body}for _piece in range(64):",
        f"{piece}hh = left",
        *step_lines(tableau, field, piece, "hh", False),
        *crossing_lines(field, piece),
    ]
    if whole is not None:
        return [
            *lines,
            f"{piece}if crossed < 0:",
            *whole(piece + "    "),
            f"{piece}    break",
            *locate_lines(tableau, field, piece, False),
            *finish(piece, "tau"),
            f"{piece}left = left - tau",
            f"{piece}t_now = t_now + tau",
            f"{piece}if left <= 0.0:",
            f"{piece}    break",
        ]
    return [
        *lines,
        f"{piece}if crossed >= 0:",
        *locate_lines(tableau, field, piece + "    ", False),
        f"{piece}    hh = tau",
        *finish(piece, "hh"),
        f"{piece}left = left - hh",
        f"{piece}t_now = t_now + hh",
        f"{piece}if crossed < 0 or left <= 0.0:",
        f"{piece}    break",
    ]


def end_lines(field: VectorField, indent: str) -> list[str]:
    """``y = z`` and its slope ``f = f(y)``: a step's state moved to its end."""
    return [*moved_lines(field, indent), *rhs_lines(field, "y", "f", indent)]


def moved_lines(field: VectorField, indent: str) -> list[str]:
    """``y = z``: the state moved to the step's end (its slope taken later)."""
    return [f"{indent}y{j} = z{j}" for j in range(field.size)]


def check_lines(n: int, indent: str, src: str = "y") -> list[str]:
    """``status``: 0, or 1 (non-finite) / 2 (past its bound) for the first failing state."""
    lines = [f"{indent}status = 0"]
    for i in range(n):
        keyword = "if" if i == 0 else "elif"
        lines += [
            f"{indent}{keyword} not np.isfinite({src}{i}):",
            f"{indent}    status = 1",
            f"{indent}elif abs({src}{i}) > b{i}:",
            f"{indent}    status = 2",
        ]
    return lines


def save_lines(n: int, indent: str, row: str, time: str, slopes: bool = True) -> list[str]:
    lines = [f"{indent}ts[{row}] = {time}"]
    lines += [f"{indent}ys[{row}, {i}] = y{i}" for i in range(n)]
    if slopes:
        lines += [f"{indent}fs[{row}, {i}] = f{i}" for i in range(n)]
    return lines


def start_lines(field: VectorField) -> list[str]:
    n = field.size
    lines = indented(unpack_lines(field), "    ")
    lines += [f"    b{i} = bound[{i}]" for i in range(n)]
    lines += [f"    y{i} = y_start[{i}]" for i in range(n)]
    lines += indented(switch_value_lines(field), "    ")
    return lines
