"""The kernels with tangents: the flow with the variational equation carried along, every segment of
a multiple-shooting problem, and a cycle's moments and extremes measured over one period.
"""

from __future__ import annotations

from aeroharvest.integrators.codegen.rhs import (
    HEADER,
    decorator,
    indented,
    jacobian_product_lines,
    parameter_names,
    partial_lines,
    rhs_lines,
    side_lines,
    switch_value_lines,
    unpack_lines,
)
from aeroharvest.integrators.codegen.steps import combination, piece_lines, stage_names, step_lines
from aeroharvest.integrators.tableaus import Tableau
from aeroharvest.integrators.vector_field import VectorField


def step_with_tangent_lines(
    tableau: Tableau, field: VectorField, indent: str, step: str, parameter: bool = False
) -> list[str]:
    """A step of size ``step`` from ``y`` to ``z``, and every column of ``V`` carried along by
    the same step applied to the variational equation ``v' = J(y(t)) v`` (stage Jacobians at the
    stage states): the derivative of the discrete step map with respect to ``y``.

    With ``parameter``, also the column ``w`` of the derivative with respect to a parameter ``p``
    of the field, ``w' = J w + (dA/dp) y + sum_t (dg_t/dp) phi_t(y)`` (``dA/dp`` in the scalars
    ``b{i}_{j}``, ``dg_t/dp`` in ``e{t}_{i}``): again exactly the discrete map's derivative.

    A step never crosses a switching surface (it is cut there), so a non-smooth term's slope is
    the same all along it: it is taken at the step's midpoint, not at stage states that may
    overshoot the surface by rounding.
    """
    n = field.size
    count = len(field.terms)
    names = stage_names(tableau)
    tangents = ["u"] + [f"q{i}_" for i in range(1, tableau.stages)]
    rough = None if field.smooth else "sm"
    smooth_only = None if field.smooth else True
    # the stages take the pieces the start lies on, as the located step's own stages do
    # (:func:`locate_lines`), so that ``z`` here is that step's ``z`` bit for bit
    lines = [] if field.smooth else side_lines(field, indent)
    lines += partial_lines(field, "y", "s0", indent, smooth=smooth_only)
    if parameter:
        lines += [f"{indent}xs0_{j} = y{j}" for j in range(n)]
        for t, term in enumerate(field.terms):
            names_p = parameter_names(t, len(term.shape.parameters()))
            states = [f"y{k}" for k in term.indices]
            lines.append(f"{indent}ph0_{t} = {term.shape.value_source_of(states, names_p)}")
    for stage in range(1, tableau.stages):
        row = tableau.matrix[stage, :stage]
        lines += [f"{indent}x{j} = y{j} + {step} * {combination(row, names, j)}" for j in range(n)]
        lines += rhs_lines(field, "x", names[stage], indent, sides=not field.smooth)
        lines += partial_lines(field, "x", f"s{stage}", indent, smooth=smooth_only)
        if parameter:
            lines += [f"{indent}xs{stage}_{j} = x{j}" for j in range(n)]
            lines += [f"{indent}ph{stage}_{t} = phi{t}" for t in range(count)]
    lines += [
        f"{indent}z{j} = y{j} + {step} * {combination(tableau.weights, names, j)}" for j in range(n)
    ]
    if rough is not None:
        lines += [f"{indent}m{j} = 0.5 * (y{j} + z{j})" for j in range(n)]
        lines += partial_lines(field, "m", rough, indent, smooth=False)
    inner = indent + "    "
    lines += [f"{indent}for column in range(V.shape[1]):"]
    lines += [f"{inner}v{j} = V[{j}, column]" for j in range(n)]
    lines += jacobian_product_lines(field, "s0", "v", "u", inner, rough)
    for stage in range(1, tableau.stages):
        row = tableau.matrix[stage, :stage]
        lines += [
            f"{inner}r{j} = v{j} + {step} * {combination(row, tangents, j)}" for j in range(n)
        ]
        lines += jacobian_product_lines(field, f"s{stage}", "r", tangents[stage], inner, rough)
    lines += [
        f"{inner}V[{j}, column] = v{j} + {step} * {combination(tableau.weights, tangents, j)}"
        for j in range(n)
    ]
    if parameter:

        def source_terms(stage: int, dst: str) -> list[str]:
            out = []
            for i in range(n):
                parts = [f"b{i}_{j} * xs{stage}_{j}" for j in range(n)]
                parts += [f"e{t}_{i} * ph{stage}_{t}" for t in range(count)]
                out.append(f"{indent}{dst}{i} = {dst}{i} + {' + '.join(parts)}")
            return out

        lines += [f"{indent}v{j} = w{j}" for j in range(n)]
        lines += indented(jacobian_product_lines(field, "s0", "v", "u", "", rough), indent)
        lines += source_terms(0, "u")
        for stage in range(1, tableau.stages):
            row = tableau.matrix[stage, :stage]
            lines += [
                f"{indent}r{j} = v{j} + {step} * {combination(row, tangents, j)}" for j in range(n)
            ]
            lines += indented(
                jacobian_product_lines(field, f"s{stage}", "r", tangents[stage], "", rough), indent
            )
            lines += source_terms(stage, tangents[stage])
        lines += [
            f"{indent}w{j} = v{j} + {step} * {combination(tableau.weights, tangents, j)}"
            for j in range(n)
        ]
    return lines


def advance_with_tangent_lines(
    tableau: Tableau, field: VectorField, body: str, parameter: bool
) -> list[str]:
    """One fixed step ``dt`` of the state and its tangents (:func:`step_with_tangent_lines`), cut at
    switching surfaces for a non-smooth field (:func:`piece_lines`)."""
    n = field.size
    if field.smooth:
        return [
            *step_with_tangent_lines(tableau, field, body, "dt", parameter=parameter),
            *[f"{body}y{j} = z{j}" for j in range(n)],
        ]

    def finish(indent: str, h: str) -> list[str]:
        return [
            *step_with_tangent_lines(tableau, field, indent, h, parameter=parameter),
            *[f"{indent}y{j} = z{j}" for j in range(n)],
            *rhs_lines(field, "y", "f", indent),
        ]

    return piece_lines(tableau, field, body, finish)


def variational_source(tableau: Tableau, field: VectorField, cache: bool = True) -> str:
    """Source of ``flow(matrix, vectors, parameters, y_start, dt, n_steps, tangent) ->
    (y, f, V, status)``: ``n_steps`` fixed steps of ``tableau`` from ``y_start`` and the tangent
    columns ``tangent`` (``(n, c)``, e.g. the identity for the monodromy) carried along
    (:func:`step_with_tangent_lines`). A step that crosses a switching surface is cut there, tangents
    included (the field is continuous across it, so no saltation term enters). ``status`` is 1
    if the state or a tangent became non-finite, else 0. For shooting and continuation."""
    n = field.size
    body = "        "
    advance = advance_with_tangent_lines(tableau, field, body, parameter=False)
    out = [
        *HEADER,
        "",
        decorator(cache),
        "def flow(matrix, vectors, parameters, y_start, dt, n_steps, tangent):",
        *indented(unpack_lines(field), "    "),
        *[f"    y{i} = y_start[{i}]" for i in range(n)],
        *indented(switch_value_lines(field), "    "),
        "    V = tangent.copy()",
        *rhs_lines(field, "y", "f", "    "),
        "    step = 0",
        "    while step < n_steps:",
        f"{body}step += 1",
        *advance,
        *rhs_lines(field, "y", "f", body),
        f"    y = np.empty({n})",
        f"    f = np.empty({n})",
        *[f"    y[{i}] = y{i}" for i in range(n)],
        *[f"    f[{i}] = f{i}" for i in range(n)],
        "    status = 0 if np.all(np.isfinite(y)) and np.all(np.isfinite(V)) else 1",
        "    return y, f, V, status",
        "",
    ]
    return "\n".join(out)


def shooting_source(tableau: Tableau, field: VectorField, cache: bool = True) -> str:
    """Source of ``shoot(matrix, vectors, parameters, d_matrix, d_vectors, starts, dt, n_steps)
    -> (ends, f_ends, tangents, d_value, status)``: every segment of a multiple-shooting problem in
    one call. From each row of ``starts`` (``(m, n)``), ``n_steps`` fixed steps of ``tableau``;
    ``tangents[s]`` is the segment map's derivative (the monodromy of the segment), ``d_value[s]``
    its derivative with respect to the parameter whose ``dA/dp`` and ``dg/dp`` are ``d_matrix``
    and ``d_vectors`` (:func:`step_with_tangent_lines`). Steps are cut at switching surfaces as in
    :func:`variational_source`. ``status`` is 1 if anything became non-finite."""
    n = field.size
    body = "            "
    unpack = unpack_lines(field)
    unpack += [f"b{i}_{j} = d_matrix[{i}, {j}]" for i in range(n) for j in range(n)]
    unpack += [f"e{t}_{i} = d_vectors[{t}, {i}]" for t in range(len(field.terms)) for i in range(n)]
    advance = advance_with_tangent_lines(tableau, field, body, parameter=True)
    out = [
        *HEADER,
        "",
        decorator(cache),
        "def shoot(matrix, vectors, parameters, d_matrix, d_vectors, starts, dt, n_steps):",
        "    m = starts.shape[0]",
        f"    ends = np.empty((m, {n}))",
        f"    f_ends = np.empty((m, {n}))",
        f"    tangents = np.empty((m, {n}, {n}))",
        f"    d_value = np.empty((m, {n}))",
        *indented(unpack, "    "),
        *indented(switch_value_lines(field), "    "),
        "    for segment in range(m):",
        *[f"        y{i} = starts[segment, {i}]" for i in range(n)],
        *[f"        w{i} = 0.0" for i in range(n)],
        f"        V = np.eye({n})",
        *rhs_lines(field, "y", "f", "        "),
        "        step = 0",
        "        while step < n_steps:",
        f"{body}step += 1",
        *advance,
        *rhs_lines(field, "y", "f", body),
        *[f"        ends[segment, {i}] = y{i}" for i in range(n)],
        *[f"        f_ends[segment, {i}] = f{i}" for i in range(n)],
        *[f"        d_value[segment, {i}] = w{i}" for i in range(n)],
        "        tangents[segment] = V",
        "    ok = np.all(np.isfinite(ends)) and np.all(np.isfinite(tangents))",
        "    status = 0 if ok and np.all(np.isfinite(d_value)) else 1",
        "    return ends, f_ends, tangents, d_value, status",
        "",
    ]
    return "\n".join(out)


_GAUSS = (
    0.5 - 0.5 * 0.8611363115940526,
    0.5 - 0.5 * 0.3399810435848563,
    0.5 + 0.5 * 0.3399810435848563,
    0.5 + 0.5 * 0.8611363115940526,
)


_GAUSS_WEIGHTS = (
    0.5 * 0.3478548451374538,
    0.5 * 0.6521451548625461,
    0.5 * 0.6521451548625461,
    0.5 * 0.3478548451374538,
)


def moments_source(tableau: Tableau, field: VectorField, cache: bool = True) -> str:
    """Source of ``measure(matrix, vectors, parameters, y_start, dt, n_steps) -> (s_yy, s_fy,
    s_ff, highs, lows, y_end)``: over ``n_steps`` fixed steps, the integrals of ``y y^T``,
    ``f(y) y^T`` and ``f(y) f(y)^T`` (4-point Gauss-Legendre on each step's cubic Hermite
    interpolant, ``f`` evaluated at the nodes: as
    :func:`aeroharvest.analysis.time.peaks.hermite_quadrature_points`), and each state's largest and
    smallest value (samples, and the Hermite peaks and troughs between them). What a cycle's
    amplitudes, mean powers and energy balance need, without storing it."""
    n = field.size
    body = "        "

    def quadrature(indent: str, h: str) -> list[str]:
        lines = []
        for node, weight in zip(_GAUSS, _GAUSS_WEIGHTS, strict=True):
            h00 = 2 * node**3 - 3 * node**2 + 1
            h10 = node**3 - 2 * node**2 + node
            h01 = -2 * node**3 + 3 * node**2
            h11 = node**3 - node**2
            lines += [
                f"{indent}x{j} = {h00!r} * y{j} + {h10!r} * {h} * f{j} + {h01!r} * z{j} "
                f"+ {h11!r} * {h} * fz{j}"
                for j in range(n)
            ]
            lines += rhs_lines(field, "x", "k", indent)
            lines.append(f"{indent}weight = {weight!r} * {h}")
            for i in range(n):
                for j in range(n):
                    lines.append(f"{indent}s_yy[{i}, {j}] += weight * x{i} * x{j}")
                    lines.append(f"{indent}s_fy[{i}, {j}] += weight * k{i} * x{j}")
                    lines.append(f"{indent}s_ff[{i}, {j}] += weight * k{i} * k{j}")
        return lines

    def extrema(indent: str, h: str) -> list[str]:
        lines = []
        for j in range(n):
            lines += [
                f"{indent}if z{j} > highs[{j}]:",
                f"{indent}    highs[{j}] = z{j}",
                f"{indent}if z{j} < lows[{j}]:",
                f"{indent}    lows[{j}] = z{j}",
                f"{indent}if f{j} > 0.0 and fz{j} <= 0.0:",
                f"{indent}    _, value = hermite_peak(0.0, {h}, y{j}, z{j}, f{j}, fz{j})",
                f"{indent}    highs[{j}] = max(highs[{j}], value)",
                f"{indent}if f{j} < 0.0 and fz{j} >= 0.0:",
                f"{indent}    _, value = hermite_peak(0.0, {h}, -y{j}, -z{j}, -f{j}, -fz{j})",
                f"{indent}    lows[{j}] = min(lows[{j}], -value)",
            ]
        return lines

    def one_piece(indent: str, h: str) -> list[str]:
        return [
            *rhs_lines(field, "z", "fz", indent),
            *quadrature(indent, h),
            *extrema(indent, h),
            *[f"{indent}y{j} = z{j}" for j in range(n)],
            *[f"{indent}f{j} = fz{j}" for j in range(n)],
        ]

    if field.smooth:
        advance = [*step_lines(tableau, field, body, "dt", False), *one_piece(body, "dt")]
    else:
        advance = piece_lines(tableau, field, body, one_piece)
    out = [
        *HEADER,
        "from aeroharvest.integrators.batch_support import hermite_peak",
        "",
        "",
        decorator(cache),
        "def measure(matrix, vectors, parameters, y_start, dt, n_steps):",
        *indented(unpack_lines(field), "    "),
        *indented(switch_value_lines(field), "    "),
        *[f"    y{i} = y_start[{i}]" for i in range(n)],
        *rhs_lines(field, "y", "f", "    "),
        f"    s_yy = np.zeros(({n}, {n}))",
        f"    s_fy = np.zeros(({n}, {n}))",
        f"    s_ff = np.zeros(({n}, {n}))",
        "    highs = y_start.copy()",
        "    lows = y_start.copy()",
        "    step = 0",
        "    while step < n_steps:",
        f"{body}step += 1",
        *advance,
        f"    y_end = np.empty({n})",
        *[f"    y_end[{i}] = y{i}" for i in range(n)],
        "    return s_yy, s_fy, s_ff, highs, lows, y_end",
        "",
    ]
    return "\n".join(out)
