"""The kernels of single trajectories: fixed-step and adaptive integration, one step, dense output and
the derivatives of many states.
"""

from __future__ import annotations

from aeroharvest.integrators.codegen.control import (
    controller_of,
    cut_factor_lines,
    error_norm_lines,
)
from aeroharvest.integrators.codegen.rhs import (
    HEADER,
    decorator,
    indented,
    rhs_lines,
    side_lines,
    switch_value_lines,
    unpack_lines,
)
from aeroharvest.integrators.codegen.steps import (
    check_lines,
    combination,
    crossing_lines,
    end_lines,
    locate_lines,
    moved_lines,
    piece_lines,
    save_lines,
    stage_lines,
    stage_names,
    start_lines,
    step_lines,
)
from aeroharvest.integrators.kernels import POLL_STEPS, STOPPED
from aeroharvest.integrators.tableaus import Tableau
from aeroharvest.integrators.vector_field import VectorField

#: The import of the stop flag's reader, in the kernels that poll it.
STOP_IMPORT = "from aeroharvest.integrators.stop_flag import requested as stop_requested"


def poll_lines(indent: str, counter: str) -> list[str]:
    """Every :data:`~aeroharvest.integrators.kernels.POLL_STEPS` counts of ``counter``: status
    ``STOPPED`` if ``stop`` holds a SIGINT or SIGTERM."""
    return [
        f"{indent}if {counter} % {POLL_STEPS} == 0 and stop_requested(stop):",
        f"{indent}    status = {STOPPED}",
    ]


def fixed_step_source(
    tableau: Tableau, field: VectorField, cache: bool = True, derivatives: bool = True
) -> str:
    """Source of ``integrate(matrix, vectors, parameters, y_start, t0, dt, n_steps, save_every,
    bound, stop) -> (ts, ys, fs, status, saved)``.

    Saves ``t, y, f(y)`` every ``save_every`` steps, at the start, at the last step and where a
    run stops early; only the first ``saved`` rows are meaningful. Without ``derivatives`` only
    ``t, y`` are kept (``fs`` is empty): the slopes are the same bits from
    :func:`derivative_source`'s kernel when they are needed, and a long run writes half the
    memory. Every :data:`~aeroharvest.integrators.kernels.POLL_STEPS` steps the run reads
    ``stop`` (:func:`~aeroharvest.integrators.stop_flag.flag`) and ends, status ``STOPPED``, if a
    SIGINT or SIGTERM came.
    """
    n = field.size
    names = stage_names(tableau)
    body = "        "
    if field.smooth:
        advance = [
            *stage_lines(tableau, field, body, "dt"),
            *[
                f"{body}y{j} = y{j} + dt * {combination(tableau.weights, names, j)}"
                for j in range(n)
            ],
        ]
    else:  # cut the step at every surface it crosses, then finish it to the grid
        advance = piece_lines(
            tableau,
            field,
            body,
            lambda indent, _length: end_lines(field, indent),
            start="t0 + (step - 1) * dt",
            whole=lambda indent: moved_lines(field, indent),
        )
    out = [
        *HEADER,
        STOP_IMPORT,
        "",
        decorator(cache),
        "def integrate(matrix, vectors, parameters, y_start, t0, dt, n_steps, save_every, bound,",
        "              stop):",
        "    n_save = (n_steps + save_every - 1) // save_every + 2",
        "    ts = np.empty(n_save)",
        f"    ys = np.empty((n_save, {n}))",
        f"    fs = np.empty(({'n_save' if derivatives else '0'}, {n}))",
        *start_lines(field),
        *rhs_lines(field, "y", "f", "    "),
        "    step = 0",
        *save_lines(n, "    ", "0", "t0 + step * dt", derivatives),
        "    saved = 1",
        *check_lines(n, "    "),
        "    while step < n_steps and status == 0:",
        f"{body}step += 1",
        *advance,
        *rhs_lines(field, "y", "f", body),
        *check_lines(n, body),
        *poll_lines(body, "step"),
        f"{body}if step % save_every == 0 or step == n_steps or status != 0:",
        *save_lines(n, body + "    ", "saved", "t0 + step * dt", derivatives),
        f"{body}    saved += 1",
        "    return ts, ys, fs, status, saved",
        "",
    ]
    return "\n".join(out)


def adaptive_source(tableau: Tableau, field: VectorField, cache: bool = True) -> str:
    """Source of ``integrate(matrix, vectors, parameters, y_start, t0, t_end, rtol, atol,
    first_step, max_step, max_steps, bound, stop) -> (ts, ys, fs, status, saved, rejected)`` for an
    embedded pair; saves every accepted step, and reads ``stop`` as the fixed-step kernel does.

    Step control as in Hairer, Norsett & Wanner (I, II.4): the error norm of :func:`error_norm_lines`
    (the RMS of ``e_i / (atol + rtol max(|y_i|, |z_i|))``, or DOP853's combined estimate). Without
    a :class:`~aeroharvest.integrators.tableaus.StepControl` (RKF45) the step scales by
    ``0.9 norm^(-1/error_order)`` within [0.2, 5]; with one, by its PI rule. An FSAL method's last
    stage is the next step's first. A step that crosses a switching surface is cut there (module
    docstring); the step after it is the one proposed before the cut.
    """
    n = field.size
    body = "        "
    inner = body + "    "
    norm = error_norm_lines(tableau, n, body)
    cut = []
    if not field.smooth:
        cut = [
            f"{body}proposal = h",
            f"{body}cut = False",
            *crossing_lines(field, body),
            f"{body}if crossed >= 0:",
            f"{inner}hh = h",
            f"{inner}t_now = t",
            *locate_lines(tableau, field, inner, True),
            f"{inner}cut = tau < h",
            f"{inner}h = tau",
            f"{inner}last = last and not cut",
        ]
    controller = controller_of(tableau)
    if tableau.fsal:  # the last stage is f(z) (but on the start's pieces after a cut)
        last_stage = stage_names(tableau)[-1]
        new_slope = [f"{inner}f{j} = {last_stage}{j}" for j in range(n)]
        if not field.smooth:
            new_slope = [
                f"{inner}if crossed >= 0:",
                *rhs_lines(field, "y", "f", inner + "    "),
                f"{inner}else:",
                *indented(new_slope, "    "),
            ]
    else:
        new_slope = rhs_lines(field, "y", "f", inner)
    out = [
        *HEADER,
        STOP_IMPORT,
        "",
        decorator(cache),
        "def _grow(array, rows):",
        "    bigger = np.empty((rows,) + array.shape[1:])",
        "    bigger[: array.shape[0]] = array",
        "    return bigger",
        "",
        "",
        decorator(cache),
        "def integrate(matrix, vectors, parameters, y_start, t0, t_end, rtol, atol, first_step,",
        "              max_step, max_steps, bound, stop):",
        "    capacity = 1024",
        "    ts = np.empty(capacity)",
        f"    ys = np.empty((capacity, {n}))",
        f"    fs = np.empty((capacity, {n}))",
        *start_lines(field),
        *rhs_lines(field, "y", "f", "    "),
        "    t = t0",
        *save_lines(n, "    ", "0", "t"),
        "    saved = 1",
        "    rejected = 0",
        *check_lines(n, "    "),
        "    h = min(first_step, max_step, t_end - t0)",
        "    min_step = 1e-12 * max(1.0, abs(t_end))",
        *controller.setup_lines(),
        "    steps = 0",
        "    tries = 0",
        "    while status == 0 and t < t_end:",
        f"{body}tries += 1",
        *poll_lines(body, "tries"),
        f"{body}if status != 0:",
        f"{body}    break",
        f"{body}if steps >= max_steps:",
        f"{body}    status = 3",
        f"{body}    break",
        f"{body}last = t + h >= t_end",
        f"{body}if last:",
        f"{body}    h = t_end - t",
        *step_lines(tableau, field, body, "h", True),
        *cut,
        *norm,
        f"{body}if norm <= 1.0:",
        f"{inner}t = t_end if last else t + h",
        f"{inner}steps += 1",
        *[f"{inner}y{j} = z{j}" for j in range(n)],
        *new_slope,
        *check_lines(n, inner),
        f"{inner}if saved == ts.shape[0]:",
        f"{inner}    capacity = 2 * capacity",
        f"{inner}    ts = _grow(ts, capacity)",
        f"{inner}    ys = _grow(ys, capacity)",
        f"{inner}    fs = _grow(fs, capacity)",
        *save_lines(n, inner, "saved", "t"),
        f"{inner}saved += 1",
        *controller.accepted_lines(inner),
        *([] if field.smooth else cut_factor_lines(inner)),
        f"{body}else:",
        f"{inner}rejected += 1",
        *controller.rejected_lines(inner),
        f"{body}h = min(h * factor, max_step)",
        f"{body}if h < min_step and t < t_end:",
        f"{body}    status = 4",
        "    return ts, ys, fs, status, saved, rejected",
        "",
    ]
    return "\n".join(out)


def step_source(tableau: Tableau, field: VectorField, cache: bool = True) -> str:
    """Source of ``step(matrix, vectors, parameters, y_start, h) -> (z, e)``: one step of size
    ``h`` (``e``, the embedded pair's local error estimate; zeros without one). For checks of a
    method's order; the integrators never call it."""
    n = field.size
    error = tableau.error_weights is not None
    out = [
        *HEADER,
        "",
        decorator(cache),
        "def step(matrix, vectors, parameters, y_start, h):",
        *indented(unpack_lines(field), "    "),
        *[f"    y{i} = y_start[{i}]" for i in range(n)],
        *rhs_lines(field, "y", "f", "    "),
        *step_lines(tableau, field, "    ", "h", error),
        f"    z = np.empty({n})",
        f"    e = np.zeros({n})",
        *[f"    z[{i}] = z{i}" for i in range(n)],
        *([f"    e[{i}] = e{i}" for i in range(n)] if error else []),
        "    return z, e",
        "",
    ]
    return "\n".join(out)


def dense_source(tableau: Tableau, field: VectorField, cache: bool = True) -> str:
    """Source of ``coefficients(matrix, vectors, parameters, ts, ys, rows) -> q`` for a method
    with a continuous extension: for each accepted step ``k = rows[r]`` of a run (``ts``, ``ys``
    as the adaptive kernel saved them), ``q[r, m] = h sum_i W[i, m] k_i`` so that
    ``y(t_k + theta h) = y_k + sum_m q[r, m] theta^(m + 1)``, ``h = t_{k+1} - t_k``.

    The step's stages are recomputed from ``y_k`` by the same generated lines that took the step
    (so the interpolant is the step's own), then the extra stages of the dense output. With
    switching surfaces the stages take the smooth pieces that ``y_k`` lies on (:func:`side_lines`):
    a step never crosses a surface, it ends on one, and its interpolant is that of the start side's
    smooth motion, as the located step itself is.
    """
    if tableau.dense_weights is None:
        raise ValueError(f"{tableau.name} has no dense output")
    n = field.size
    s = tableau.stages
    dense = tableau.dense_matrix
    # the extra stages' rows of A, over all the stages before them
    rows = [] if dense is None else [dense[e, : s + e] for e in range(dense.shape[0])]
    extra = len(rows)
    names = stage_names(tableau) + [f"k{i}_" for i in range(s, s + extra)]
    body = "        "
    pieces = not field.smooth
    lines = [f"{body}y{j} = ys[k, {j}]" for j in range(n)]
    if pieces:
        lines += side_lines(field, body)
    lines += rhs_lines(field, "y", "f", body)
    lines += stage_lines(tableau, field, body, "h", sides=pieces)
    for e, row in enumerate(rows):
        lines += [f"{body}x{j} = y{j} + h * {combination(row, names, j)}" for j in range(n)]
        lines += rhs_lines(field, "x", names[s + e], body, pieces)
    degree = tableau.dense_weights.shape[1]
    for m in range(degree):
        lines += [
            f"{body}q[r, {m}, {j}] = h * {combination(tableau.dense_weights[:, m], names, j)}"
            for j in range(n)
        ]
    out = [
        *HEADER,
        "",
        decorator(cache),
        "def coefficients(matrix, vectors, parameters, ts, ys, rows):",
        *indented(unpack_lines(field), "    "),
        *indented(switch_value_lines(field), "    "),
        f"    q = np.empty((rows.shape[0], {degree}, {n}))",
        "    for r in range(rows.shape[0]):",
        "        k = rows[r]",
        "        h = ts[k + 1] - ts[k]",
        *lines,
        "    return q",
        "",
    ]
    return "\n".join(out)


def derivative_source(field: VectorField, cache: bool = True) -> str:
    """Source of ``derivatives(matrix, vectors, parameters, ys) -> fs``: ``f(y)`` of every row,
    by :func:`rhs_lines` (the same bits as the kernels that stepped to ``ys``)."""
    n = field.size
    out = [
        *HEADER,
        "",
        decorator(cache),
        "def derivatives(matrix, vectors, parameters, ys):",
        *indented(unpack_lines(field), "    "),
        f"    fs = np.empty((ys.shape[0], {n}))",
        "    for r in range(ys.shape[0]):",
        *[f"        y{j} = ys[r, {j}]" for j in range(n)],
        *rhs_lines(field, "y", "f", "        "),
        *[f"        fs[r, {j}] = f{j}" for j in range(n)],
        "    return fs",
        "",
    ]
    return "\n".join(out)
