"""Prototype single-trajectory RK4 kernels, to find what bounds the package's compiled RK4.

Not part of the package. Each variant does the package's arithmetic operation for operation (same
order, no FMA contraction), so all of them return the package's final state bit for bit; they differ
only in how much the compiler knows:

* :func:`rk4_no_saving` -- the package's loop calling :func:`kernels.rk_step`, without the sample
  buffers and the ``step % save_every`` test (isolates the cost of saving);
* :func:`rk4_inlined_step` -- the same with ``rk_step``'s generic tableau loops inlined by hand
  (isolates the cost of the call);
* :func:`rk4_hardcoded` -- RK4's four stages written out (no tableau loops), loops over the runtime
  state size ``n`` kept;
* :func:`make_fixed_size_rk4` -- the same with ``n`` a compile-time constant (the compiler unrolls
  the loops), state and stages still in arrays;
* :func:`make_unrolled_rk4` -- generated source for one fixed ``n``: every loop unrolled, the state,
  the stages and ``A`` held in scalars (registers), as a C compiler does for a fixed-size loop.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from aeroharvest.integrators.kernels import SUCCESS, _check, rhs, rk_step

_jit = nb.njit(cache=False, fastmath=False, nogil=True)


@_jit
def rk4_no_saving(matrix, cubic, index, y0, dt, n_steps, bound, tab_a, tab_b):
    """:func:`kernels.integrate_fixed` without its sample buffers and ``step % save_every`` test."""
    n = y0.shape[0]
    stages = np.empty((tab_b.shape[0], n))
    no_error = np.empty(0)
    err = np.empty(n)
    y = y0.copy()
    y_new = np.empty(n)
    f = np.empty(n)
    rhs(matrix, cubic, index, y, f)
    status = _check(y, bound)
    for _ in range(n_steps):
        if status != SUCCESS:
            break
        rk_step(matrix, cubic, index, y, f, dt, tab_a, tab_b, no_error, stages, y_new, err)
        for j in range(n):
            y[j] = y_new[j]
        rhs(matrix, cubic, index, y, f)
        status = _check(y, bound)
    return y, status


@_jit
def rk4_inlined_step(matrix, cubic, index, y0, dt, n_steps, bound, tab_a, tab_b):
    """:func:`rk4_no_saving` with the generic tableau step of :func:`kernels.rk_step` inlined."""
    n = y0.shape[0]
    s = tab_b.shape[0]
    stages = np.empty((s, n))
    y = y0.copy()
    y_new = np.empty(n)
    f = np.empty(n)
    rhs(matrix, cubic, index, y, f)
    status = _check(y, bound)
    for _ in range(n_steps):
        if status != SUCCESS:
            break
        for j in range(n):
            stages[0, j] = f[j]
        for i in range(1, s):
            for j in range(n):
                acc = 0.0
                for m in range(i):
                    acc += tab_a[i, m] * stages[m, j]
                y_new[j] = y[j] + dt * acc
            rhs(matrix, cubic, index, y_new, stages[i])
        for j in range(n):
            acc = 0.0
            for m in range(s):
                acc += tab_b[m] * stages[m, j]
            y_new[j] = y[j] + dt * acc
        for j in range(n):
            y[j] = y_new[j]
        rhs(matrix, cubic, index, y, f)
        status = _check(y, bound)
    return y, status


@_jit
def rk4_hardcoded(matrix, cubic, index, y0, dt, n_steps, bound):
    """RK4 with its stages written out; the matrix-vector products still loop over runtime ``n``."""
    n = y0.shape[0]
    y = y0.copy()
    x = np.empty(n)
    f = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    rhs(matrix, cubic, index, y, f)
    status = _check(y, bound)
    for _ in range(n_steps):
        if status != SUCCESS:
            break
        for j in range(n):
            x[j] = y[j] + dt * (0.5 * f[j])
        rhs(matrix, cubic, index, x, k2)
        for j in range(n):
            x[j] = y[j] + dt * (0.5 * k2[j])
        rhs(matrix, cubic, index, x, k3)
        for j in range(n):
            x[j] = y[j] + dt * (1.0 * k3[j])
        rhs(matrix, cubic, index, x, k4)
        for j in range(n):
            acc = 0.0
            acc += (1.0 / 6.0) * f[j]
            acc += (1.0 / 3.0) * k2[j]
            acc += (1.0 / 3.0) * k3[j]
            acc += (1.0 / 6.0) * k4[j]
            y[j] = y[j] + dt * acc
        rhs(matrix, cubic, index, y, f)
        status = _check(y, bound)
    return y, status


def make_fixed_size_rk4(n: int):
    """:func:`rk4_hardcoded` with ``n`` a compile-time constant: ``f(matrix, cubic, index, y0, dt,
    n_steps, bound)``. The loops unroll; state and stages stay in (heap) arrays."""

    @_jit
    def rhs_fixed(matrix, cubic, index, y, out):
        yk = y[index]
        cube = yk * yk * yk
        for i in range(n):
            acc = cubic[i] * cube
            for j in range(n):
                acc += matrix[i, j] * y[j]
            out[i] = acc

    @_jit
    def check_fixed(y, bound):
        for j in range(n):
            v = y[j]
            if not np.isfinite(v):
                return 1
            if abs(v) > bound[j]:
                return 2
        return 0

    @_jit
    def rk4_fixed(matrix, cubic, index, y0, dt, n_steps, bound):
        y = y0.copy()
        x = np.empty(n)
        f = np.empty(n)
        k2 = np.empty(n)
        k3 = np.empty(n)
        k4 = np.empty(n)
        rhs_fixed(matrix, cubic, index, y, f)
        status = check_fixed(y, bound)
        for _ in range(n_steps):
            if status != 0:
                break
            for j in range(n):
                x[j] = y[j] + dt * (0.5 * f[j])
            rhs_fixed(matrix, cubic, index, x, k2)
            for j in range(n):
                x[j] = y[j] + dt * (0.5 * k2[j])
            rhs_fixed(matrix, cubic, index, x, k3)
            for j in range(n):
                x[j] = y[j] + dt * (1.0 * k3[j])
            rhs_fixed(matrix, cubic, index, x, k4)
            for j in range(n):
                acc = 0.0
                acc += (1.0 / 6.0) * f[j]
                acc += (1.0 / 3.0) * k2[j]
                acc += (1.0 / 3.0) * k3[j]
                acc += (1.0 / 6.0) * k4[j]
                y[j] = y[j] + dt * acc
            rhs_fixed(matrix, cubic, index, y, f)
            status = check_fixed(y, bound)
        return y, status

    return rk4_fixed


def unrolled_rk4_source(n: int, index: int) -> str:
    """Python source of an RK4 loop for ``n`` states with every loop unrolled into scalars."""

    def a(i: int, j: int) -> str:
        return f"a{i}_{j}"

    def rhs_lines(src: str, dst: str, indent: str) -> list[str]:
        lines = [f"{indent}cube = {src}{index} * {src}{index} * {src}{index}"]
        for i in range(n):
            terms = "".join(f" + {a(i, j)} * {src}{j}" for j in range(n))
            lines.append(f"{indent}{dst}{i} = g{i} * cube{terms}")
        return lines

    lines = ["def rk4_unrolled(matrix, cubic, y_start, dt, n_steps, bound):"]
    for i in range(n):
        lines += [f"    {a(i, j)} = matrix[{i}, {j}]" for j in range(n)]
        lines += [f"    g{i} = cubic[{i}]", f"    b{i} = bound[{i}]", f"    y{i} = y_start[{i}]"]
    lines += rhs_lines("y", "f", "    ")
    lines += ["    status = 0", "    for _ in range(n_steps):"]
    body = "        "
    lines += [f"{body}x{i} = y{i} + dt * (0.5 * f{i})" for i in range(n)]
    lines += rhs_lines("x", "p", body)
    lines += [f"{body}x{i} = y{i} + dt * (0.5 * p{i})" for i in range(n)]
    lines += rhs_lines("x", "q", body)
    lines += [f"{body}x{i} = y{i} + dt * (1.0 * q{i})" for i in range(n)]
    lines += rhs_lines("x", "r", body)
    for i in range(n):
        combination = f"0.0 + (1.0 / 6.0) * f{i} + (1.0 / 3.0) * p{i} + (1.0 / 3.0) * q{i} + (1.0 / 6.0) * r{i}"
        lines.append(f"{body}y{i} = y{i} + dt * ({combination})")
    lines += rhs_lines("y", "f", body)
    for i in range(n):
        lines += [
            f"{body}if not np.isfinite(y{i}):",
            f"{body}    status = 1",
            f"{body}    break",
            f"{body}if abs(y{i}) > b{i}:",
            f"{body}    status = 2",
            f"{body}    break",
        ]
    lines.append(f"    out = np.empty({n})")
    lines += [f"    out[{i}] = y{i}" for i in range(n)]
    lines.append("    return out, status")
    return "\n".join(lines) + "\n"


def make_unrolled_rk4(n: int, index: int = 0):
    """Compile :func:`unrolled_rk4_source` for ``n`` states: ``f(matrix, cubic, y0, dt, n_steps, bound)``."""
    namespace: dict = {"np": np}
    exec(compile(unrolled_rk4_source(n, index), f"<rk4_unrolled_{n}>", "exec"), namespace)
    return nb.njit(fastmath=False, nogil=True)(namespace["rk4_unrolled"])
