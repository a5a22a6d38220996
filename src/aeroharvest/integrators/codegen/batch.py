"""The batch kernels: a fixed-step or an adaptive method on many trajectories at once, lanes last."""

from __future__ import annotations

from aeroharvest.integrators.codegen.control import (
    ERROR_FLOOR,
    POWER,
    cut_factor_lines,
    error_norm_lines,
    pi_controller_of,
)
from aeroharvest.integrators.codegen.rhs import (
    HEADER,
    decorator,
    indented,
    rhs_lines,
    switch_value_lines,
    switches,
)
from aeroharvest.integrators.codegen.steps import (
    check_lines,
    combination,
    crossing_lines,
    end_lines,
    locate_lines,
    moved_lines,
    piece_lines,
    stage_lines,
    stage_names,
    step_lines,
)
from aeroharvest.integrators.tableaus import Tableau
from aeroharvest.integrators.vector_field import VectorField

#: Lanes (trajectories) of a batch kernel's group, a compile-time constant: the innermost loop of
#: the batch kernels runs over exactly this many lanes, so that it vectorises without a remainder.
BATCH_LANES = 16


def lane_scalar_lines(
    field: VectorField, indent: str, names: tuple[str, ...] = ("Y", "F")
) -> list[str]:
    """Lane ``t`` of a group into the scalars the stepping lines use: ``A``, the terms' vectors and
    parameters (from the group's ``A``, ``G``, ``P``), the state ``y`` and its slope ``f``."""
    n = field.size
    lines = []
    for i in range(n):
        lines += [f"{indent}a{i}_{j} = A[{i}, {j}, t]" for j in range(n)]
    for t_, term in enumerate(field.terms):
        lines += [f"{indent}g{t_}_{i} = G[{t_}, {i}, t]" for i in range(n)]
        count = len(term.shape.parameters())
        lines += [f"{indent}p{t_}_{j} = P[{t_}, {j}, t]" for j in range(count)]
    state, slope = names
    lines += [f"{indent}y{i} = {state}[{i}, t]" for i in range(n)]
    if slope:
        lines += [f"{indent}f{i} = {slope}[{i}, t]" for i in range(n)]
    return lines


def group_array_lines(field: VectorField, lanes: int) -> list[str]:
    """A group's copies of its lanes' ``A``, ``g_t``, parameters (zero-padded past ``width``:
    a padded lane stays at the origin) and its work arrays."""
    n = field.size
    terms = max(len(field.terms), 1)
    count = max((len(t.shape.parameters()) for t in field.terms), default=0)
    return [
        f"    A = np.zeros(({n}, {n}, {lanes}))",
        f"    G = np.zeros(({terms}, {n}, {lanes}))",
        f"    P = np.zeros(({terms}, {max(count, 1)}, {lanes}))",
        "    copy_lanes(matrix, offset, width, A)",
        "    copy_lanes(vectors, offset, width, G)",
        "    copy_lanes(parameters, offset, width, P)",
    ]


def lane_tally_lines(n: int, indent: str, reduce: bool) -> list[str]:
    """In a group's lane loop, after the step: count the states that fail ``|y| <= limit``
    (``suspects``; nan and inf fail) and, inside the window (``reduce``), accumulate ``y^2`` and
    ``max |y|`` as :func:`~aeroharvest.integrators.batch_support.reduce_window` does."""
    lines = [
        f"{indent}suspects += {' + '.join(f'(0 if abs(y{j}) <= l{j} else 1)' for j in range(n))}"
    ]
    if reduce:
        for j in range(n):
            lines += [
                f"{indent}squares[{j}, t] += y{j} * y{j}",
                f"{indent}magnitude = abs(y{j})",
                f"{indent}peak[{j}, t] = magnitude if magnitude > peak[{j}, t] else peak[{j}, t]",
            ]
    return lines


def batch_source(tableau: Tableau, field: VectorField, cache: bool = True) -> str:
    """Source of ``advance(matrix, vectors, parameters, dt, n_steps, window, bound, block, signal,
    first, last, state, slope, square_sums, largest, final, max_abs, mean_square, status, steps,
    peak_count, peak_time, peak_value)``: steps ``first`` to ``last`` (of ``1 .. n_steps``) of
    the fixed-step method on many trajectories at once (structure of arrays, lanes last:
    ``matrix (n, n, m)``, ``vectors (T, n, m)``, ``parameters (T, P, m)``), blocks of lanes
    spread over the threads, reductions only. See
    :func:`aeroharvest.integrators.batch.integrate_batch` for the results, which it allocates.

    A run is made in calls of a few steps each, so that a signal is handled between two calls:
    ``state``, ``slope`` (the state and its slope ``f(y)``, ``(n, m)``; ``state`` holds the
    initial states before step 1), ``square_sums`` and ``largest`` (the window's running sums of
    ``y^2`` and largest ``|y|``) carry a run from one call to the next, and the outputs
    (``final`` ... ``peak_value``) are filled as the lanes stop and, by the call that makes step
    ``n_steps``, at the end. Every value is carried as it is, so the calls give, bit for bit,
    what one call of all the steps gives.

    A block runs in groups of :data:`BATCH_LANES` lanes. Each step of a group is one loop over its
    lanes (a compile-time count, so that the compiler vectorises it across lanes) whose body is
    the single-trajectory kernel's step for one lane, in scalars (:func:`stage_lines`,
    :func:`rhs_lines`): the lane's ``A``, state and stages stay in registers or L1, and there is no
    data-dependent branch in it. The same loop counts the states past their bounds and, inside the
    window, accumulates the reductions; the lanes that left their bounds are screened, and the
    peaks of the signal recorded, by separate passes only in the steps that need them. A lane
    whose step crosses a switching surface (flagged in the same loop) is then redone alone, cut at
    the surface as :func:`fixed_step_source`'s kernel does. Each lane so performs that kernel's
    operations, in its order, and a batch reproduces the single-trajectory runs bit for bit.
    """
    n = field.size
    lanes = BATCH_LANES
    body = "                "
    names = stage_names(tableau)

    def lane_loop(reduce: bool) -> list[str]:
        head = [f"            for t in range({lanes}):", *lane_scalar_lines(field, body)]
        if field.smooth:
            return [
                *head,
                *stage_lines(tableau, field, body, "dt"),
                *[
                    f"{body}y{j} = y{j} + dt * {combination(tableau.weights, names, j)}"
                    for j in range(n)
                ],
                *rhs_lines(field, "y", "f", body),
                *[f"{body}Y[{j}, t] = y{j}" for j in range(n)],
                *[f"{body}F[{j}, t] = f{j}" for j in range(n)],
                *lane_tally_lines(n, body, reduce),
            ]
        crossing = " | ".join(
            f"((y{k} > s{c}) != (z{k} > s{c}))" for c, (k, _) in enumerate(switches(field))
        )
        return [
            *head,
            *indented(switch_value_lines(field), body),
            *step_lines(tableau, field, body, "dt", False),
            f"{body}crossed_lane = 1 if ({crossing}) else 0",
            f"{body}crosses[t] = crossed_lane",
            f"{body}crossings += crossed_lane",
            *[f"{body}y{j} = z{j}" for j in range(n)],
            *rhs_lines(field, "y", "f", body),
            *[f"{body}Z[{j}, t] = y{j}" for j in range(n)],
            *[f"{body}FZ[{j}, t] = f{j}" for j in range(n)],
        ]

    if field.smooth:
        advance = [
            "        suspects = 0",
            "        if step >= first_in_window:",
            *lane_loop(True),
            "        else:",
            *lane_loop(False),
        ]
    else:
        # The lanes that cross a surface: redone one by one in scalars, cut at the surface; then
        # the group's new states are tallied (bounds, the window's reductions) as above.
        lane = "                    "
        split = piece_lines(
            tableau,
            field,
            lane,
            lambda indent, _length: end_lines(field, indent),
            whole=lambda indent: moved_lines(field, indent),
        )

        def tally(reduce: bool) -> list[str]:
            return [
                f"            for t in range({lanes}):",
                *[f"{body}y{j} = Z[{j}, t]" for j in range(n)],
                *[f"{body}Y[{j}, t] = y{j}" for j in range(n)],
                *[f"{body}F[{j}, t] = FZ[{j}, t]" for j in range(n)],
                *lane_tally_lines(n, body, reduce),
            ]

        advance = [
            "        crossings = 0",
            *[line[4:] for line in lane_loop(False)],
            "        if crossings > 0:",
            "            for t in range(width):",
            "                if crosses[t]:",
            *lane_scalar_lines(field, lane, ("Y", "F")),
            *indented(switch_value_lines(field), lane),
            *split,
            *[f"{lane}Z[{j}, t] = y{j}" for j in range(n)],
            *rhs_lines(field, "y", "f", lane),
            *[f"{lane}FZ[{j}, t] = f{j}" for j in range(n)],
            "        suspects = 0",
            "        if step >= first_in_window:",
            *tally(True),
            "        else:",
            *tally(False),
        ]
    out = [
        *HEADER,
        "from aeroharvest.integrators.batch_support import (",
        "    copy_lanes,",
        "    finish_block,",
        "    running_lanes,",
        "    screen_block,",
        "    start_block,",
        "    store_block,",
        "    track_peaks,",
        ")",
        "",
        "",
        decorator(cache, "numpy"),
        "def _group(matrix, vectors, parameters, dt, n_steps, window, bound, limit, signal, first,",
        "           last, offset, width, state, slope, square_sums, largest, final, max_abs,",
        "           mean_square, status, steps, peak_count, peak_time, peak_value):",
        *group_array_lines(field, lanes),
        f"    Y = np.zeros(({n}, {lanes}))",
        f"    F = np.zeros(({n}, {lanes}))",
        f"    Z = np.zeros(({n}, {lanes}))",
        f"    FZ = np.zeros(({n}, {lanes}))",
        f"    crosses = np.zeros({lanes}, dtype=np.int64)",
        f"    squares = np.zeros(({n}, {lanes}))",
        f"    peak = np.zeros(({n}, {lanes}))",
        f"    x_old = np.zeros({lanes})",
        f"    m_old = np.zeros({lanes})",
        "    # the group's real lanes, for the helpers",
        "    Yw, Fw = Y[:, :width], F[:, :width]",
        "    squares_w, peak_w = squares[:, :width], peak[:, :width]",
        "    x_old_w, m_old_w = x_old[:width], m_old[:width]",
        *[f"    l{j} = limit[{j}]" for j in range(n)],
        "    first_in_window = n_steps - window + 1",
        "    start_block(state, offset, Yw)",
        "    if first == 1:",
        f"        for t in range({lanes}):",
        *lane_scalar_lines(field, "            ", ("Y", "")),
        *rhs_lines(field, "y", "f", "            "),
        *[f"            F[{j}, t] = f{j}" for j in range(n)],
        "        running = width - screen_block(Yw, Fw, bound, limit, status, steps, final, offset,",
        "                                       0)",
        "    else:  # where the last call left the run",
        "        start_block(slope, offset, Fw)",
        "        start_block(square_sums, offset, squares_w)",
        "        start_block(largest, offset, peak_w)",
        "        running = running_lanes(status, offset, width)",
        "    if signal >= 0:",
        f"        for t in range({lanes}):",
        "            x_old[t] = Y[signal, t]",
        "            m_old[t] = F[signal, t]",
        "    step = first",
        "    while step <= last and running > 0:",
        *advance,
        "        if suspects > 0:",
        "            running -= screen_block(Yw, Fw, bound, limit, status, steps, final, offset,",
        "                                    step)",
        "        if signal >= 0:",
        "            falls = 0",
        f"            for t in range({lanes}):",
        "                falls += 1 if (m_old[t] > 0.0) & (F[signal, t] <= 0.0) else 0",
        "            if falls > 0:",
        "                track_peaks(Yw, Fw, signal, x_old_w, m_old_w, (step - 1) * dt, step * dt,",
        "                            status, offset, peak_count, peak_time, peak_value)",
        "            else:",
        f"                for t in range({lanes}):",
        "                    x_old[t] = Y[signal, t]",
        "                    m_old[t] = F[signal, t]",
        "        step += 1",
        "    if last == n_steps:",
        "        finish_block(Yw, squares_w, peak_w, window, status, offset, final, max_abs,",
        "                     mean_square)",
        "    else:  # for the next call",
        "        store_block(Yw, offset, state)",
        "        store_block(Fw, offset, slope)",
        "        store_block(squares_w, offset, square_sums)",
        "        store_block(peak_w, offset, largest)",
        "",
        "",
        decorator(cache),
        "def _block(matrix, vectors, parameters, dt, n_steps, window, bound, limit, signal, first,",
        "           last, offset, width, state, slope, square_sums, largest, final, max_abs,",
        "           mean_square, status, steps, peak_count, peak_time, peak_value):",
        f"    for start in range(offset, offset + width, {lanes}):",
        "        _group(matrix, vectors, parameters, dt, n_steps, window, bound, limit, signal,",
        f"               first, last, start, min({lanes}, offset + width - start), state, slope,",
        "               square_sums, largest, final, max_abs, mean_square, status, steps,",
        "               peak_count, peak_time, peak_value)",
        "",
        "",
        f"@nb.njit(cache={cache}, parallel=True, fastmath=False)",
        "def advance(matrix, vectors, parameters, dt, n_steps, window, bound, block, signal, first,",
        "            last, state, slope, square_sums, largest, final, max_abs, mean_square, status,",
        "            steps, peak_count, peak_time, peak_value):",
        "    m = state.shape[1]",
        "    limit = np.minimum(bound, 1.7976931348623157e308)  # the largest double",
        "    n_blocks = (m + block - 1) // block",
        "    for b in nb.prange(n_blocks):",
        "        offset = b * block",
        "        _block(matrix, vectors, parameters, dt, n_steps, window, bound, limit, signal, first,",
        "               last, offset, min(block, m - offset), state, slope, square_sums, largest,",
        "               final, max_abs, mean_square, status, steps, peak_count, peak_time,",
        "               peak_value)",
        "",
    ]
    return "\n".join(out)


def adaptive_batch_source(tableau: Tableau, field: VectorField, cache: bool = True) -> str:
    """Source of ``advance(matrix, vectors, parameters, y0s, t_end, rtol, atol, first_step,
    max_step, max_steps, bound, block) -> (final, time, status, steps, rejected)``: an embedded
    pair with a :class:`~aeroharvest.integrators.tableaus.StepControl` (Tsit5, DOP853) on many
    trajectories at once, each with its own step size, from ``t = 0`` to ``t_end`` (lanes last as
    in :func:`batch_source`); only the end (or where a run stopped) is kept.

    Each attempt of a group is one loop over its :data:`BATCH_LANES` lanes whose body is
    :func:`adaptive_source`'s step for one lane, written without branches: both the accepted and
    the rejected outcome are computed and one is selected, and a lane that finished or stopped is
    masked (it keeps its state). Statuses (bounds, non-finite, step too small) are flagged in the
    loop and decided by a scalar pass only when some lane is flagged. With switching surfaces the
    loop is split: the step, then the lanes that cross a surface cut there in scalars (as the
    single-trajectory kernel does), then the error norm and the control. Each lane so takes the
    single-trajectory kernel's steps and gets its bits.
    """
    controller = pi_controller_of(tableau)
    n = field.size
    lanes = BATCH_LANES
    body = "            "
    names = stage_names(tableau)
    smooth = field.smooth
    load = [
        *lane_scalar_lines(field, body),
        f"{body}time = TIME[t]",
        f"{body}h = H[t]",
        f"{body}err_old = ERR_OLD[t]",
        f"{body}rejected_last = REJECTED_LAST[t] != 0",
        f"{body}go = (STATUS[t] == 0) & (time < t_end) & (STEPS[t] < max_steps)",
    ]
    secondary = tableau.secondary_error_weights is not None
    estimates = ["e", "d"] if secondary else ["e"]
    if tableau.fsal:
        slope = [f"{body}g{j}_new = {names[-1]}{j}" for j in range(n)]
    else:
        slope = rhs_lines(field, "z", "fz", body)
        slope += [f"{body}g{j}_new = fz{j}" for j in range(n)]
    control = [
        f"{body}accept = norm <= 1.0",
        f"{body}q = {POWER}",
        *controller.accepted_factor_lines(body, "factor_accepted", "q"),
        *cut_factor_lines(body, "factor_accepted"),
        f"{body}factor_rejected = {controller.rejected_factor('q')}",
        f"{body}factor = factor_accepted if accept else factor_rejected",
        f"{body}h_new = min(h * factor, max_step)",
        f"{body}time_new = (t_end if last else time + h) if accept else time",
        f"{body}keep = go & accept",
        *[f"{body}Y[{j}, t] = z{j} if keep else y{j}" for j in range(n)],
        *[f"{body}F[{j}, t] = g{j}_new if keep else f{j}" for j in range(n)],
        f"{body}TIME[t] = time_new if go else time",
        f"{body}H[t] = h_new if go else H[t]",
        f"{body}ERR_OLD[t] = {controller.memory} if keep else err_old",
        f"{body}REJECTED_LAST[t] = (0 if accept else 1) if go else REJECTED_LAST[t]",
        f"{body}STEPS[t] += 1 if keep else 0",
        f"{body}REJECTED[t] += 1 if go & (not accept) else 0",
        f"{body}outside = {' | '.join(f'(not (abs(z{j}) <= l{j}))' for j in range(n))}",
        f"{body}small = (h_new < min_step) & (time_new < t_end)",
        f"{body}flag = (1 if keep & outside else 0) + (2 if go & small else 0)",
        f"{body}FLAG[t] = flag",
        f"{body}flagged += flag",
    ]
    step = [
        f"{body}last = time + h >= t_end",
        f"{body}if last:",
        f"{body}    h = t_end - time",
        *step_lines(tableau, field, body, "h", True),
    ]
    if smooth:
        attempt = [
            "        flagged = 0",
            f"        for t in range({lanes}):",
            *load,
            *step,
            f"{body}cut = False",
            f"{body}proposal = h",
            *error_norm_lines(tableau, n, body),
            *slope,
            *control,
        ]
    else:
        crossing = " | ".join(
            f"((y{k} > s{c}) != (z{k} > s{c}))" for c, (k, _) in enumerate(switches(field))
        )
        store = [f"{body}Z[{j}, t] = z{j}" for j in range(n)]
        store += [f"{body}{x.upper()}[{j}, t] = {x}{j}" for x in estimates for j in range(n)]
        if tableau.fsal:
            store += [f"{body}FZ[{j}, t] = {names[-1]}{j}" for j in range(n)]
        lane = "                    "
        cut = [
            f"{lane}proposal = h",
            *crossing_lines(field, lane),
            f"{lane}hh = h",
            f"{lane}t_now = time",
            *locate_lines(tableau, field, lane, True),
            f"{lane}cut = tau < h",
            f"{lane}h = tau",
            f"{lane}last = last and not cut",
            *[f"{lane}Z[{j}, t] = z{j}" for j in range(n)],
            *[f"{lane}{x.upper()}[{j}, t] = {x}{j}" for x in estimates for j in range(n)],
            # the slope at the end of a located step: f itself, not the start side's piece
            *rhs_lines(field, "z", "fz", lane),
            *[f"{lane}FZ[{j}, t] = fz{j}" for j in range(n)],
            f"{lane}HSTEP[t] = h",
            f"{lane}LAST[t] = 1 if last else 0",
            f"{lane}CUT[t] = 1 if cut else 0",
            f"{lane}PROPOSAL[t] = proposal",
        ]
        if tableau.fsal:
            slope = [f"{body}g{j}_new = FZ[{j}, t]" for j in range(n)]
        else:
            slope = [
                *rhs_lines(field, "z", "fz", body),
                *[f"{body}g{j}_new = FZ[{j}, t] if located else fz{j}" for j in range(n)],
            ]
        attempt = [
            "        crossings = 0",
            f"        for t in range({lanes}):",
            *load,
            *indented(switch_value_lines(field), body),
            *step,
            *store,
            f"{body}HSTEP[t] = h",
            f"{body}LAST[t] = 1 if last else 0",
            f"{body}CUT[t] = 0",
            f"{body}PROPOSAL[t] = h",
            f"{body}crossed_lane = 1 if go & ({crossing}) else 0",
            f"{body}CROSSES[t] = crossed_lane",
            f"{body}crossings += crossed_lane",
            "        if crossings > 0:",
            "            for t in range(width):",
            "                if CROSSES[t]:",
            *lane_scalar_lines(field, lane),
            *indented(switch_value_lines(field), lane),
            f"{lane}time = TIME[t]",
            f"{lane}h = HSTEP[t]",
            f"{lane}last = LAST[t] != 0",
            *[f"{lane}z{j} = Z[{j}, t]" for j in range(n)],
            *cut,
            "        flagged = 0",
            f"        for t in range({lanes}):",
            *load,
            f"{body}h = HSTEP[t]",
            f"{body}last = LAST[t] != 0",
            f"{body}cut = CUT[t] != 0",
            f"{body}located = CROSSES[t] != 0",
            f"{body}proposal = PROPOSAL[t]",
            *[f"{body}z{j} = Z[{j}, t]" for j in range(n)],
            *[f"{body}{x}{j} = {x.upper()}[{j}, t]" for x in estimates for j in range(n)],
            *error_norm_lines(tableau, n, body),
            *slope,
            *control,
        ]
    decide = [
        # a flagged lane: the single-trajectory kernel's check of its new state, then the step
        # too small (which that kernel tests last, so it wins)
        "        if flagged > 0:",
        "            for t in range(width):",
        "                if FLAG[t] != 0:",
        *[f"                    y{j} = Y[{j}, t]" for j in range(n)],
        *[f"                    b{j} = bound[{j}]" for j in range(n)],
        "                    status = 0",
        "                    if FLAG[t] & 1:",
        *check_lines(n, "                        "),
        "                    if FLAG[t] & 2:",
        "                        status = 4",
        "                    STATUS[t] = status",
        f"        for t in range({lanes}):",
        "            if STATUS[t] == 0 and TIME[t] < t_end and STEPS[t] >= max_steps:",
        "                STATUS[t] = 3",
    ]
    group_arrays = [
        *group_array_lines(field, lanes),
        f"    Y = np.zeros(({n}, {lanes}))",
        f"    F = np.zeros(({n}, {lanes}))",
        f"    TIME = np.full({lanes}, t_end)  # padded lanes: already done",
        f"    H = np.zeros({lanes})",
        f"    ERR_OLD = np.full({lanes}, {ERROR_FLOOR})",
        f"    REJECTED_LAST = np.zeros({lanes}, dtype=np.int64)",
        f"    STEPS = np.zeros({lanes}, dtype=np.int64)",
        f"    REJECTED = np.zeros({lanes}, dtype=np.int64)",
        f"    STATUS = np.zeros({lanes}, dtype=np.int64)",
        f"    FLAG = np.zeros({lanes}, dtype=np.int64)",
    ]
    if not smooth:
        group_arrays += [
            *[f"    {x.upper()} = np.zeros(({n}, {lanes}))" for x in ["z", "fz", *estimates]],
            f"    HSTEP = np.zeros({lanes})",
            f"    PROPOSAL = np.zeros({lanes})",
            f"    LAST = np.zeros({lanes}, dtype=np.int64)",
            f"    CUT = np.zeros({lanes}, dtype=np.int64)",
            f"    CROSSES = np.zeros({lanes}, dtype=np.int64)",
        ]
    out = [
        *HEADER,
        "from aeroharvest.integrators.batch_support import copy_lanes, start_block",
        "",
        "",
        decorator(cache, "numpy"),
        "def _group(matrix, vectors, parameters, y0s, t_end, rtol, atol, first_step, max_step,",
        "           max_steps, bound, offset, width, final, time_out, status_out, steps_out,",
        "           rejected_out):",
        *group_arrays,
        "    start_block(y0s, offset, Y[:, :width])",
        *controller.constant_lines(),
        "    min_step = 1e-12 * max(1.0, abs(t_end))",
        *[f"    l{j} = min(bound[{j}], 1.7976931348623157e308)" for j in range(n)],
        "    running = width",
        "    for t in range(width):",
        *lane_scalar_lines(field, "        ", ("Y", "")),
        *rhs_lines(field, "y", "f", "        "),
        *[f"        F[{j}, t] = f{j}" for j in range(n)],
        "        TIME[t] = 0.0",
        "        H[t] = min(first_step, max_step, t_end)",
        *[f"        b{j} = bound[{j}]" for j in range(n)],
        *check_lines(n, "        "),
        "        STATUS[t] = status",
        "        if status != 0:",
        "            running -= 1",
        "    while running > 0:",
        *attempt,
        *decide,
        "        running = 0",
        "        for t in range(width):",
        "            running += 1 if STATUS[t] == 0 and TIME[t] < t_end else 0",
        "    for t in range(width):",
        *[f"        final[{j}, offset + t] = Y[{j}, t]" for j in range(n)],
        "        time_out[offset + t] = TIME[t]",
        "        status_out[offset + t] = STATUS[t]",
        "        steps_out[offset + t] = STEPS[t]",
        "        rejected_out[offset + t] = REJECTED[t]",
        "",
        "",
        f"@nb.njit(cache={cache}, parallel=True, fastmath=False)",
        "def advance(matrix, vectors, parameters, y0s, t_end, rtol, atol, first_step, max_step,",
        "            max_steps, bound, block):",
        "    m = y0s.shape[1]",
        f"    final = np.empty(({n}, m))",
        "    time_out = np.empty(m)",
        "    status_out = np.zeros(m, dtype=np.int64)",
        "    steps_out = np.zeros(m, dtype=np.int64)",
        "    rejected_out = np.zeros(m, dtype=np.int64)",
        "    n_blocks = (m + block - 1) // block",
        "    for b in nb.prange(n_blocks):",
        "        offset = b * block",
        "        width = min(block, m - offset)",
        f"        for start in range(offset, offset + width, {lanes}):",
        "            _group(matrix, vectors, parameters, y0s, t_end, rtol, atol, first_step,",
        f"                   max_step, max_steps, bound, start, min({lanes}, offset + width - start),",
        "                   final, time_out, status_out, steps_out, rejected_out)",
        "    return final, time_out, status_out, steps_out, rejected_out",
        "",
    ]
    return "\n".join(out)
