"""Other ODE solvers on the paper's case, and a C SIMD batch kernel: benchmarks 8 and 9.

Not part of the package; every right-hand side here is written by hand for
``y' = A y + g h^3`` (``A`` and ``g`` the matrix and the one term's vector of
``AeroelasticSystem(seed_quasi_steady()).vector_field(2.1)``, ``h = y[0]``).

8. **One trajectory at equal final-state error** (the problem of benchmark 1: ``t = 0 .. t_end``,
   error against SciPy's DOP853 at ``rtol = 1e-13``): each adaptive peer's ``rtol`` (``atol =
   rtol * 1e-3``) is found by bisection on ``log10 rtol`` so that its error matches RK4's at
   ``dt = 0.02`` (within 10 %), then it runs in interleaved rounds with aeroharvest's best method
   (its compiled ``dop853`` at the rtol matched the same way, ``benchmarks/kernels.py``) and its
   RK4 driver run keeping only the end; the ratios are aeroharvest's DOP853 / peer (the target)
   and peer / RK4 (the issue's table). Peers: numbalsoda's ``dop853`` (a Numba ``cfunc`` right-hand side), CyRK's
   ``nbsolve2_ivp`` with its C++ DOP853, diffrax's ``Dopri8`` and ``Tsit5`` (``jax.jit``, CPU,
   float64), SciPy's ``solve_ivp`` RK45 and DOP853.
9. **Batch**: the 10,000 trajectories of benchmark 2 (RK4, ``dt = 0.02``, windowed ``max |y|`` and
   mean ``y^2``, bound checks every step).

   - a structure-of-arrays RK4 kernel in C, lanes in GCC vector types (4 doubles for AVX2,
     8 for AVX-512; ``N`` a compile-time constant, a block's ``A``, ``g`` and state kept in
     registers for the whole run), built now with ``gcc -O3 -mavx2 -mfma`` and
     ``-O3 -mavx512f -mfma`` where the CPU has them; the same operations in the same order as
     the package (final states within about ``1e-12`` of ``integrate_batch``'s: FMA contraction
     changes the last bits; a third build with ``-ffp-contract=off`` is checked bit for bit);
     ns per trajectory-step on one core beside ``integrate_batch`` on one thread;
   - diffrax over the same batch with ``jax.vmap``: the classical RK4 tableau at ``dt = 0.02``
     (ns per trajectory-step), and ``Tsit5`` with the tolerance matched in 8 (time per
     trajectory).

A peer that cannot be imported or built is skipped with the reason in its row.
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
from collections.abc import Callable
from pathlib import Path

import numba
import numpy as np
from common import (
    ATOL_RATIO,
    BUILD,
    Problem,
    Row,
    build_folder,
    compile_c,
    interleaved,
    log,
    match_tolerance,
    median,
    ratio,
    run_wide,
    verdict,
)
from common import missing as _missing
from scipy.integrate import solve_ivp

from aeroharvest.integrators import FieldStack
from aeroharvest.integrators.batch import integrate_batch


def _parameters(problem) -> np.ndarray:
    return np.concatenate([problem.matrix.ravel(), problem.cubic]).astype(float)


# --------------------------------------------------------------------------------------------
# 8. One trajectory


@dataclasses.dataclass
class Peer:
    """An adaptive solver: ``solve(rtol)`` returns the final state and the number of steps."""

    name: str
    solve: Callable[[float], tuple[np.ndarray, int]]


def numbalsoda_peer(problem) -> Peer:
    from numbalsoda import dop853, lsoda_sig

    n = len(problem.y0)

    @numba.cfunc(lsoda_sig)
    def rhs(t, u, du, p):
        h = u[0]
        cube = h * h * h
        for i in range(n):
            acc = p[n * n + i] * cube
            for j in range(n):
                acc += p[i * n + j] * u[j]
            du[i] = acc

    address, parameters = rhs.address, _parameters(problem)
    t_eval = np.array([0.0, problem.t_end])

    def solve(rtol):
        y, ok = dop853(
            address,
            problem.y0.copy(),
            t_eval,
            data=parameters,
            rtol=rtol,
            atol=rtol * ATOL_RATIO,
            mxstep=10**8,
        )
        assert ok, "numbalsoda dop853 failed"
        return y[-1], -1  # numbalsoda does not report its step count

    return Peer("numbalsoda dop853 (Numba cfunc right-hand side)", solve)


def cyrk_peer(problem) -> Peer:
    from CyRK import nb_diffeq_addr, nbsolve2_ivp

    n = len(problem.y0)

    def rhs(dy, t, y, args):
        h = y[0]
        cube = h * h * h
        for i in range(n):
            acc = args[n * n + i] * cube
            for j in range(n):
                acc += args[i * n + j] * y[j]
            dy[i] = acc

    address, parameters = nb_diffeq_addr(rhs), _parameters(problem)

    @numba.njit
    def run(y0, t_end, args, rtol, atol):
        result = nbsolve2_ivp(
            address,
            (0.0, t_end),
            y0,
            method="DOP853",
            args=args,
            rtol=rtol,
            atol=atol,
            t_eval=np.array([t_end]),
        )
        final = result.y[:, -1].copy()
        steps, ok = result.steps_taken, result.success
        result.free()  # the C++ result is not freed by Numba
        return final, steps, ok

    def solve(rtol):
        y, steps, ok = run(problem.y0.copy(), problem.t_end, parameters, rtol, rtol * ATOL_RATIO)
        assert ok, "CyRK nbsolve2_ivp failed"
        return y, int(steps)

    return Peer("CyRK nbsolve2_ivp DOP853 (C++ core)", solve)


def _jax():
    # one thread, as the other rows of a ratio (XLA reads this when jax is first imported)
    os.environ.setdefault(
        "XLA_FLAGS", "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"
    )
    import jax

    jax.config.update("jax_enable_x64", True)
    jax.config.update("jax_platform_name", "cpu")
    return jax


def diffrax_peer(problem, solver: str) -> Peer:
    jax = _jax()
    import diffrax
    import jax.numpy as jnp

    def field(t, y, args):
        a, g = args
        return a @ y + g * y[0] ** 3

    term, method = diffrax.ODETerm(field), getattr(diffrax, solver)()

    @jax.jit
    def run(y0, a, g, rtol):
        solution = diffrax.diffeqsolve(
            term,
            method,
            0.0,
            problem.t_end,
            None,
            y0,
            args=(a, g),
            stepsize_controller=diffrax.PIDController(rtol=rtol, atol=rtol * ATOL_RATIO),
            saveat=diffrax.SaveAt(t1=True),
            max_steps=10**7,
        )
        return solution.ys[-1], solution.stats["num_steps"]

    y0, a, g = jnp.asarray(problem.y0), jnp.asarray(problem.matrix), jnp.asarray(problem.cubic)

    def solve(rtol):
        y, steps = run(y0, a, g, rtol)
        return np.asarray(y.block_until_ready()), int(steps)

    return Peer(f"diffrax {solver} (jax.jit, CPU)", solve)


def scipy_peer(problem, method: str) -> Peer:
    def f(_t, y):
        return problem.field(y)

    def solve(rtol):
        sol = solve_ivp(
            f, (0.0, problem.t_end), problem.y0, method=method, rtol=rtol, atol=rtol * ATOL_RATIO
        )
        assert sol.success, sol.message
        return sol.y[:, -1], sol.t.size - 1

    return Peer(f"SciPy solve_ivp {method}", solve)


def _bare_kernel(problem: Problem, rtol: float) -> Callable[[], object]:
    """The generated DOP853 kernel that ``integrate`` runs, called directly (no argument checks,
    stiffness test, settings object or Trajectory)."""
    from aeroharvest.integrators import TABLEAUS, codegen
    from aeroharvest.integrators.driver import _arguments
    from aeroharvest.integrators.stop_flag import flag

    kernel = codegen.adaptive_kernel(TABLEAUS["dop853"], problem.field)
    arguments = _arguments(problem.field)
    first = min(1e-2, problem.t_end)

    def run():
        return kernel(
            *arguments,
            problem.y0,
            0.0,
            problem.t_end,
            rtol,
            rtol * ATOL_RATIO,
            first,
            np.inf,
            50_000_000,
            problem.bound,
            flag(),
        )

    return run


def _where_the_time_goes(problem, fast, times, steps, notes) -> None:
    """Time per step of aeroharvest's DOP853 (through ``integrate`` and its kernel alone) beside
    the compiled peers', as ratios of the same rounds (absolute times on a loaded machine are
    not comparable across rounds)."""
    parts = [
        f"aeroharvest dop853: {steps} accepted steps; integrate() / its kernel alone "
        f"{ratio(times['dop853'], times['kernel']):.3f}x (the rest is integrate()'s checks, "
        "stiffness test and result)"
    ]
    for key, (peer, _rtol, _error, peer_steps) in fast.items():
        if key not in COMPILED_PEERS:
            continue
        alone = ratio(times["kernel"], times[key])
        if peer_steps > 0:
            per_step = alone * peer_steps / steps
            parts.append(
                f"{peer.name}: {peer_steps} steps; aeroharvest's kernel alone / it {alone:.3f}x "
                f"in time, {per_step:.3f}x per step"
            )
        else:
            parts.append(
                f"{peer.name}: steps not reported; aeroharvest's kernel alone / it {alone:.3f}x"
            )
    notes.append("Where row 8's time goes (median per-round ratios): " + "; ".join(parts) + ".")


def peer_tolerance(peer: Peer, problem: Problem, target: float) -> tuple[float, float, int]:
    """``common.match_tolerance`` on ``log10 rtol`` in ``[-14, -4]`` (14 halvings at most)."""

    def error_of(rtol):
        y, steps = peer.solve(rtol)
        return problem.error(y), steps

    return match_tolerance(error_of, target, -14.0, -4.0, halvings=14)


#: The peers whose time aeroharvest's best method must match (issue 11: <= 1.0x).
COMPILED_PEERS = ("numbalsoda", "cyrk")


def bench_single_peers(
    problem: Problem, matched, rounds: int, scipy_rounds: int, rows: list[Row], notes: list[str]
) -> dict:
    """Benchmark 8 (``matched`` is ``kernels.matched_settings(problem)``); returns the matched
    tolerances (for the ensemble row)."""
    target, settings = matched
    makers = {
        "numbalsoda": ("numbalsoda", numbalsoda_peer),
        "cyrk": ("CyRK", cyrk_peer),
        "diffrax-dopri8": ("diffrax", lambda p: diffrax_peer(p, "Dopri8")),
        "diffrax-tsit5": ("diffrax", lambda p: diffrax_peer(p, "Tsit5")),
        "scipy-RK45": ("scipy", lambda p: scipy_peer(p, "RK45")),
        "scipy-DOP853": ("scipy", lambda p: scipy_peer(p, "DOP853")),
    }
    found: dict[str, tuple[Peer, float, float, int]] = {}
    for key, (module, make) in makers.items():
        reason = _missing(module) or (_missing("jax") if module == "diffrax" else None)
        if reason:
            rows.append(Row(f"8. one trajectory: {key}", reason, "-", "skipped"))
            continue
        try:
            peer = make(problem)
            if key in settings:  # SciPy's: matched in kernels.matched_settings already
                rtol, error, steps = settings[key]
            else:
                log(f"8. {peer.name}: tolerance for error {target:.2e}")
                rtol, error, steps = peer_tolerance(peer, problem, target)
        except Exception as exc:  # noqa: BLE001 - a peer that fails to run is reported, not fatal
            rows.append(Row(f"8. one trajectory: {key}", f"failed: {exc!r}", "-", "skipped"))
            continue
        found[key] = (peer, rtol, error, steps)
    best_rtol, best_error, best_steps = settings["dop853"]
    fused = problem.adaptive("dop853", best_rtol, fma=True)
    fused_error, fused_steps = problem.error(fused.y[-1]), fused.steps
    ours = {
        "dop853": lambda: problem.adaptive("dop853", best_rtol),
        "dop853-fma": lambda: problem.adaptive("dop853", best_rtol, fma=True),
        "rk4": problem.rk4_end,
        # where the time goes (notes): the generated kernel called without integrate()'s checks
        "kernel": _bare_kernel(problem, best_rtol),
    }
    over_peer: dict[str, list[float]] = {}
    fused_over_peer: dict[str, list[float]] = {}
    over_rk4: dict[str, list[float]] = {}
    fast = {k: v for k, v in found.items() if not k.startswith("scipy")}
    slow = {k: v for k, v in found.items() if k.startswith("scipy")}
    for group, count in ((fast, rounds), (slow, scipy_rounds)):
        if not group:
            continue
        log(f"8. one trajectory: {', '.join(group)} against DOP853 and RK4, {count} rounds")
        fns = dict(ours)
        fns.update({k: (lambda p=p, r=r: p.solve(r)) for k, (p, r, _, _) in group.items()})
        measured = interleaved(fns, count)
        for k in group:
            over_peer[k] = [d / t for d, t in zip(measured["dop853"], measured[k], strict=True)]
            fused_over_peer[k] = [
                d / t for d, t in zip(measured["dop853-fma"], measured[k], strict=True)
            ]
            over_rk4[k] = [t / d for t, d in zip(measured[k], measured["rk4"], strict=True)]
        if group is fast:
            dop_over_rk4 = ratio(measured["dop853"], measured["rk4"])
            fused_over_strict = ratio(measured["dop853-fma"], measured["dop853"])
            rk4_ms = 1e3 * median(measured["rk4"])
            fast_times = measured
    rows.append(
        Row(
            "8. one trajectory at equal final-state error: aeroharvest dop853 (compiled, best "
            "method) / aeroharvest RK4 dt=0.02 end only",
            f"{dop_over_rk4:.3f}x (rtol {best_rtol:.2e}, {best_steps} steps, error "
            f"{best_error:.2e} vs RK4's {target:.2e}; RK4 {rk4_ms:.1f} ms, "
            f"{problem.n_steps} steps)",
            "reference, no target",
            "n/a",
        )
    )
    if fast:
        rows.append(
            Row(
                "8. one trajectory: aeroharvest dop853 with fma=True (multiply-adds fused) / "
                "dop853 strict (the default)",
                f"{fused_over_strict:.3f}x (error {fused_error:.2e} against the strict run's "
                f"{best_error:.2e}; {fused_steps} steps against {best_steps})",
                "reference, no target",
                "n/a",
            )
        )
    for key, (peer, rtol, error, steps) in found.items():
        steps_text = f"{steps} steps, " if steps >= 0 else ""
        mine = median(over_peer[key])
        compiled = key in COMPILED_PEERS
        rows.append(
            Row(
                f"8. one trajectory at equal final-state error: aeroharvest dop853 (strict, the "
                f"default) / {peer.name}",
                f"{mine:.3f}x; {peer.name} / aeroharvest RK4 end-only {median(over_rk4[key]):.2f}x "
                f"(rtol {rtol:.2e}, {steps_text}error {error:.2e} vs RK4's {target:.2e})",
                "<= 1.0x (the strict default; fma=True in the next row)"
                if compiled
                else "reference, no target",
                verdict(mine <= 1.0) if compiled else "n/a",
            )
        )
        if compiled:
            fused_ratio = median(fused_over_peer[key])
            rows.append(
                Row(
                    "8. one trajectory at equal final-state error: aeroharvest dop853 with "
                    f"fma=True (best method) / {peer.name}",
                    f"{fused_ratio:.3f}x (error {fused_error:.2e} vs the peer's {error:.2e})",
                    "<= 1.0x",
                    verdict(fused_ratio <= 1.0),
                )
            )
    if fast:
        _where_the_time_goes(problem, fast, fast_times, best_steps, notes)
    notes.append(
        "Peers (8): atol = rtol * 1e-3; each ratio is the median over rounds of the two times of "
        "one round (the peer, aeroharvest's DOP853 and its RK4 run in turn in every round); "
        "numbalsoda does not report its step count."
    )
    return {key: rtol for key, (_, rtol, _, _) in found.items()}


# --------------------------------------------------------------------------------------------
# 9. Batch: C SIMD kernel and the diffrax ensemble

C_BATCH = r"""/* RK4 for many y' = A_t y + g_t y[K]^3 at once: lanes in vector registers (structure of arrays),
   each block of W lanes advanced through the whole run before the next. The package's operations
   in its order; windowed max |y| and mean y^2, bound checks every step. */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#define N @N@
#define K @K@
#define W @W@
typedef double vd __attribute__((vector_size(8 * W)));
typedef long long vl __attribute__((vector_size(8 * W)));

static inline void rhs(const vd a[N][N], const vd g[N], const vd x[N], vd out[N]) {
    vd cube = x[K] * x[K] * x[K];
    for (int i = 0; i < N; i++) {
        vd acc = g[i] * cube;
        for (int j = 0; j < N; j++) acc += a[i][j] * x[j];
        out[i] = acc;
    }
}

static void block(const double *A, const double *G, const double *Y0, long m, long b, double dt,
                  long n_steps, long window, const double *bound, double *final, double *maxabs,
                  double *meansq, int *ok) {
    vd a[N][N], g[N], y[N], f[N], k2[N], k3[N], k4[N], x[N], top[N], sum[N];
    vl good;
    for (int l = 0; l < W; l++) {
        long t = b * W + l;
        for (int i = 0; i < N; i++) {
            for (int j = 0; j < N; j++) a[i][j][l] = A[(t * N + i) * N + j];
            g[i][l] = G[t * N + i];
            y[i][l] = Y0[t * N + i];
            top[i][l] = 0.0;
            sum[i][l] = 0.0;
        }
        good[l] = -1;
    }
    vd limit[N];
    for (int i = 0; i < N; i++) for (int l = 0; l < W; l++) limit[i][l] = bound[i] * bound[i];
    const vl sign = (vl){0} + 0x7fffffffffffffffLL;
    rhs(a, g, y, f);
    for (long step = 1; step <= n_steps; step++) {
        for (int i = 0; i < N; i++) x[i] = y[i] + dt * (0.5 * f[i]);
        rhs(a, g, x, k2);
        for (int i = 0; i < N; i++) x[i] = y[i] + dt * (0.5 * k2[i]);
        rhs(a, g, x, k3);
        for (int i = 0; i < N; i++) x[i] = y[i] + dt * (1.0 * k3[i]);
        rhs(a, g, x, k4);
        for (int i = 0; i < N; i++) {
            vd acc = (vd){0};
            acc += (1.0 / 6.0) * f[i];
            acc += (1.0 / 3.0) * k2[i];
            acc += (1.0 / 3.0) * k3[i];
            acc += (1.0 / 6.0) * k4[i];
            y[i] = y[i] + dt * acc;
            good &= (y[i] * y[i] <= limit[i]);  /* false for nan and past the bound */
        }
        rhs(a, g, y, f);
        if (step > n_steps - window) {
            for (int i = 0; i < N; i++) {
                vd v = (vd)((vl)y[i] & sign);
                vl bigger = v > top[i];
                top[i] = (vd)(((vl)v & bigger) | ((vl)top[i] & ~bigger));
                sum[i] += y[i] * y[i];
            }
        }
    }
    for (int l = 0; l < W; l++) {
        long t = b * W + l;
        for (int i = 0; i < N; i++) {
            final[t * N + i] = y[i][l];
            maxabs[t * N + i] = top[i][l];
            meansq[t * N + i] = sum[i][l] / (double)window;
        }
        ok[t] = good[l] != 0;
    }
}

static int compare(const void *p, const void *q) {
    double x = *(const double *)p, y = *(const double *)q;
    return (x > y) - (x < y);
}

static double *load(FILE *fp, long count) {
    double *out = malloc(sizeof(double) * count);
    if (fread(out, sizeof(double), count, fp) != (size_t)count) { fprintf(stderr, "short input\n"); exit(3); }
    return out;
}

int main(int argc, char **argv) {
    if (argc != 3) { fprintf(stderr, "usage: %s input.bin output.bin\n", argv[0]); return 2; }
    FILE *fp = fopen(argv[1], "rb");
    if (!fp) { perror(argv[1]); return 2; }
    double head[6];
    if (fread(head, sizeof(double), 6, fp) != 6) return 3;
    long m = (long)head[0], n = (long)head[1], n_steps = (long)head[2], window = (long)head[3];
    long repeats = (long)head[5];
    double dt = head[4];
    if (n != N || m % W != 0) { fprintf(stderr, "compiled for N = %d, W = %d\n", N, W); return 2; }
    double *A = load(fp, m * N * N), *G = load(fp, m * N), *Y0 = load(fp, m * N), *bound = load(fp, N);
    fclose(fp);
    double *final = malloc(sizeof(double) * m * N), *maxabs = malloc(sizeof(double) * m * N);
    double *meansq = malloc(sizeof(double) * m * N);
    int *ok = malloc(sizeof(int) * m);
    double *ns = malloc(sizeof(double) * (repeats + 1));
    for (long r = 0; r <= repeats; r++) { /* r = 0 is the warm-up */
        struct timespec t0, t1;
        clock_gettime(CLOCK_MONOTONIC, &t0);
        for (long b = 0; b < m / W; b++)
            block(A, G, Y0, m, b, dt, n_steps, window, bound, final, maxabs, meansq, ok);
        clock_gettime(CLOCK_MONOTONIC, &t1);
        ns[r] = ((t1.tv_sec - t0.tv_sec) * 1e9 + (t1.tv_nsec - t0.tv_nsec)) / ((double)m * n_steps);
    }
    qsort(ns + 1, repeats, sizeof(double), compare);
    long completed = 0;
    for (long t = 0; t < m; t++) completed += ok[t];
    printf("ns_per_trajectory_step %.9g\ncompleted %ld\n", ns[1 + repeats / 2], completed);
    FILE *out = fopen(argv[2], "wb");
    fwrite(final, sizeof(double), m * N, out);
    fwrite(maxabs, sizeof(double), m * N, out);
    fwrite(meansq, sizeof(double), m * N, out);
    fclose(out);
    return 0;
}
"""

#: name -> (lanes, gcc flags, CPU flags needed)
C_BATCH_BUILDS = {
    "AVX2": (4, ["-O3", "-mavx2", "-mfma"], ("avx2", "fma")),
    "AVX-512": (8, ["-O3", "-mavx512f", "-mfma"], ("avx512f",)),
    # without FMA contraction: the package's arithmetic exactly, for the bit-for-bit check
    "AVX2, -ffp-contract=off": (4, ["-O3", "-mavx2", "-ffp-contract=off"], ("avx2",)),
}


def _cpu_flags() -> set[str]:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("flags"):
                return set(line.split(":", 1)[1].split())
    except OSError:
        pass
    return set()


def build_c_batch(n: int, index: int) -> tuple[dict[str, Path], list[str]]:
    """Compile the SIMD batch kernel in every variant the CPU and gcc support."""
    gcc = build_folder()
    if gcc is None:
        return {}, ["gcc not found: the C batch kernel is skipped"]
    flags = _cpu_flags()
    built, notes = {}, []
    for name, (lanes, options, needs) in C_BATCH_BUILDS.items():
        missing = [f for f in needs if f not in flags]
        if missing:
            notes.append(f"C batch {name}: skipped, the CPU lacks {', '.join(missing)}")
            continue
        source = BUILD / f"rk4_batch_w{lanes}.c"
        source.write_text(
            C_BATCH.replace("@N@", str(n)).replace("@K@", str(index)).replace("@W@", str(lanes))
        )
        tag = name.lower().replace(", ", "-").replace("=", "-").replace(" ", "")
        executable = BUILD / f"rk4_batch_{tag}"
        failed = compile_c(gcc, options, source, executable)
        if failed:
            notes.append(f"C batch {name}: gcc failed: {failed[:200]}")
            continue
        built[name] = executable
    return built, notes


def write_batch_input(path: Path, matrices, cubics, y0, dt, n_steps, window, bound, repeats):
    m, n = cubics.shape
    y0s = np.broadcast_to(y0, (m, n))
    with open(path, "wb") as fp:
        np.array([m, n, n_steps, window, dt, repeats], dtype=np.float64).tofile(fp)
        for array in (matrices, cubics, y0s, np.asarray(bound, float)):
            np.ascontiguousarray(array, dtype=np.float64).tofile(fp)


def run_c_batch(executable: Path, input_path: Path, m: int, n: int):
    output = input_path.with_suffix(f".{executable.name}.out")
    done = subprocess.run(
        [str(executable), str(input_path), str(output)], capture_output=True, text=True, check=True
    )
    values = dict(line.split() for line in done.stdout.splitlines())
    data = np.fromfile(output, dtype=np.float64).reshape(3, m, n)
    return float(values["ns_per_trajectory_step"]), int(values["completed"]), data


def _rk4_tableau_solver():
    import diffrax
    import jax.numpy as jnp

    class RK4(diffrax.AbstractERK):
        """The classical RK4 tableau (diffrax has none built in)."""

        tableau = diffrax.ButcherTableau(
            c=np.array([0.5, 0.5, 1.0]),
            b_sol=np.array([1 / 6, 1 / 3, 1 / 3, 1 / 6]),
            b_error=np.zeros(4),
            a_lower=(np.array([0.5]), np.array([0.0, 0.5]), np.array([0.0, 0.0, 1.0])),
        )
        interpolation_cls = diffrax.ThirdOrderHermitePolynomialInterpolation.from_k

        def order(self, terms):
            return 4

    del jnp
    return RK4()


def diffrax_ensemble(matrices, cubics, y0, t_end: float, solver: str, dt=None, rtol=None):
    """A jitted, vmapped diffrax solve of the batch; returns a function giving the final states."""
    jax = _jax()
    import diffrax
    import jax.numpy as jnp

    def field(t, y, args):
        a, g = args
        return a @ y + g * y[0] ** 3

    term = diffrax.ODETerm(field)
    if solver == "RK4":
        method, controller, dt0 = _rk4_tableau_solver(), diffrax.ConstantStepSize(), dt
    else:
        method = getattr(diffrax, solver)()
        controller = diffrax.PIDController(rtol=rtol, atol=rtol * ATOL_RATIO)
        dt0 = None

    def one(a, g):
        solution = diffrax.diffeqsolve(
            term,
            method,
            0.0,
            t_end,
            dt0,
            jnp.asarray(y0),
            args=(a, g),
            stepsize_controller=controller,
            saveat=diffrax.SaveAt(t1=True),
            max_steps=10**7,
        )
        return solution.ys[-1], solution.stats["num_steps"]

    run = jax.jit(jax.vmap(one))
    a, g = jnp.asarray(matrices), jnp.asarray(cubics)

    def solve():
        y, steps = run(a, g)
        return np.asarray(y.block_until_ready()), np.asarray(steps)

    return solve


def _hand_written(stack: FieldStack) -> tuple[np.ndarray, np.ndarray]:
    """``A`` and ``g`` of every field of ``stack`` (``y' = A y + g h^3``, as the C kernel has it)."""
    (term,) = stack.template.terms
    assert term.index == 0 and term.shape.kind == "power3"
    return np.asarray(stack.matrices), np.ascontiguousarray(stack.vectors[:, 0, :])


def _run_batch(stack: FieldStack, batch: dict, fma: bool = False):
    numba.set_num_threads(1)
    return integrate_batch(
        stack,
        batch["y0"],
        dt=batch["dt"],
        n_steps=batch["n_steps"],
        window=batch["window"],
        bound=batch["bound"],
        fma=fma,
    )


_WIDE_BATCH = """
import json, sys, time
sys.path.insert(0, {here!r})
import batch, peers
grid = batch.batch_grid({t_end!r})
peers._run_batch(grid["stack"], grid, fma=True)
out = []
for _ in range({rounds}):
    start = time.perf_counter()
    peers._run_batch(grid["stack"], grid, fma=True)
    out.append(1e9 * (time.perf_counter() - start) / (len(grid["speeds"]) * grid["n_steps"]))
print(json.dumps(out))
"""


def _wide_fused_ns(batch: dict, rounds: int) -> list[float] | str:
    """ns per trajectory-step of ``integrate_batch(..., fma=True)`` on the batch grid, compiled
    for 512-bit vectors (a subprocess: Numba reads its CPU features once), or why not."""
    here = os.path.dirname(os.path.abspath(__file__))
    script = _WIDE_BATCH.format(here=here, t_end=batch["t_end"], rounds=rounds)
    try:
        return run_wide(script)
    except (subprocess.SubprocessError, ValueError, IndexError) as error:
        return f"skipped: {error}"


def bench_batch_peers(
    rounds: int, rows: list[Row], notes: list[str], batch: dict, tolerances: dict
) -> None:
    """Benchmark 9. ``batch`` holds the batch grid (``batch.batch_grid``) and its settings."""
    stack, y0, bound = batch["stack"], batch["y0"], batch["bound"]
    matrices, cubics = _hand_written(stack)
    dt, n_steps, window = batch["dt"], batch["n_steps"], batch["window"]
    m, n = cubics.shape
    work = m * n_steps

    def ours():
        return _run_batch(stack, batch)

    def fused():
        return _run_batch(stack, batch, fma=True)

    reference = ours()
    fused_states = fused().final_state
    scale = np.max(np.abs(reference.final_state), axis=0)
    notes.append(
        "integrate_batch with fma=True: final states "
        f"{float(np.max(np.abs(fused_states - reference.final_state) / scale)):.1e} relative "
        "from the strict kernel's"
    )
    executables, build_notes = build_c_batch(n, 0)
    notes.extend(build_notes)
    fns: dict[str, Callable[[], object]] = {"integrate_batch": ours, "fma": fused}
    c_results: dict[str, list[float]] = {}
    if executables:
        input_path = BUILD / "batch_input.bin"
        write_batch_input(input_path, matrices, cubics, y0, dt, n_steps, window, bound, repeats=1)
        for name, executable in executables.items():
            ns, completed, data = run_c_batch(executable, input_path, m, n)
            scale = np.max(np.abs(reference.final_state), axis=0)
            difference = float(np.max(np.abs(data[0] - reference.final_state) / scale))
            exact = bool(np.array_equal(data[0], reference.final_state))
            notes.append(
                f"C batch {name}: {completed} of {m} completed; final states "
                f"{'bit-identical to' if exact else f'{difference:.1e} relative from'} "
                "integrate_batch's"
            )
            if "contract" in name:
                continue  # checked, not timed
            c_results[name] = []

            def run(executable=executable, name=name):
                ns, _, _ = run_c_batch(executable, input_path, m, n)
                c_results[name].append(ns)

            fns[name] = run
    log(f"9. batch peers ({', '.join(fns)}), {m} trajectories x {n_steps} steps, {rounds} rounds")
    times = interleaved(fns, rounds)
    ours_ns = [1e9 * t / work for t in times["integrate_batch"]]
    fused_ns = [1e9 * t / work for t in times["fma"]]
    # the C programs time themselves (no process start-up), once per round as ours
    for name, values in c_results.items():
        values = values[-rounds:]
        limit = 1.0 if name == "AVX2" else 1.5
        rows.append(
            Row(
                f"9. batch RK4, {m} trajectories, one core: integrate_batch (strict, the "
                f"default) / C SIMD kernel ({name}, structure of arrays, gcc contracts to FMA), "
                "per trajectory-step",
                f"{ratio(ours_ns, values):.2f}x ({median(ours_ns):.1f} vs {median(values):.1f} "
                "ns per trajectory-step)",
                f"<= {limit:.1f}x the {name} one (the strict default; fma=True in the next rows)",
                verdict(ratio(ours_ns, values) <= limit),
            )
        )
        rows.append(
            Row(
                f"9. batch RK4, {m} trajectories, one core: integrate_batch with fma=True / C "
                f"SIMD kernel ({name}), per trajectory-step",
                f"{ratio(fused_ns, values):.2f}x ({median(fused_ns):.1f} vs "
                f"{median(values):.1f} ns per trajectory-step)",
                "issue 11 item 2: <= 1.0x the AVX2 one"
                if name == "AVX2"
                else "reference (256-bit vectors; the 512-bit row carries the AVX-512 target)",
                verdict(ratio(fused_ns, values) <= 1.0) if name == "AVX2" else "n/a",
            )
        )
    if "AVX-512" in c_results:
        wide = _wide_fused_ns(batch, rounds)
        if isinstance(wide, str):
            rows.append(Row("9. batch RK4 fma=True, 512-bit vectors", wide, "-", "skipped"))
        else:
            c_ns = c_results["AVX-512"][-rounds:]
            over = median(wide) / median(c_ns)
            rows.append(
                Row(
                    f"9. batch RK4, {m} trajectories, one core: integrate_batch with fma=True and "
                    "512-bit vectors (NUMBA_CPU_FEATURES=-prefer-256-bit, in a subprocess: medians, "
                    "not interleaved) / C SIMD kernel (AVX-512), per trajectory-step",
                    f"{over:.2f}x ({median(wide):.1f} vs {median(c_ns):.1f} ns per "
                    "trajectory-step)",
                    "<= 1.5x the AVX-512 one",
                    verdict(over <= 1.5),
                )
            )
    if not executables:
        rows.append(Row("9. batch: C SIMD kernel", "; ".join(build_notes), "-", "skipped"))
    bench_ensemble(rows, notes, batch, tolerances, rounds=3)
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)


#: Trajectories of benchmark 2's batch given to the diffrax ensemble (every 10th: diffrax takes
#: about 20 times as long per trajectory-step).
ENSEMBLE_STRIDE = 10


def bench_ensemble(rows: list[Row], notes: list[str], batch: dict, tolerances: dict, rounds: int):
    """The diffrax ensemble rows of benchmark 9, against integrate_batch on the same subset."""
    reason = _missing("diffrax") or _missing("jax")
    if reason is not None:
        rows.append(Row("9. batch: diffrax ensemble", reason, "-", "skipped"))
        return
    whole = batch["stack"]
    stack = FieldStack(
        matrices=np.ascontiguousarray(whole.matrices[::ENSEMBLE_STRIDE]),
        vectors=np.ascontiguousarray(whole.vectors[::ENSEMBLE_STRIDE]),
        parameters=np.ascontiguousarray(whole.parameters[::ENSEMBLE_STRIDE]),
        template=whole.template,
    )
    matrices, cubics = _hand_written(stack)
    y0, dt, n_steps = batch["y0"], batch["dt"], batch["n_steps"]
    m = len(matrices)
    work = m * n_steps

    def ours():
        return _run_batch(stack, batch)

    fns: dict[str, Callable[[], object]] = {"integrate_batch": ours}
    try:
        fns["RK4"] = diffrax_ensemble(matrices, cubics, y0, n_steps * dt, "RK4", dt=dt)
        if "diffrax-tsit5" in tolerances:
            fns["Tsit5"] = diffrax_ensemble(
                matrices, cubics, y0, n_steps * dt, "Tsit5", rtol=tolerances["diffrax-tsit5"]
            )
    except Exception as exc:  # noqa: BLE001 - reported, not fatal
        rows.append(Row("9. batch: diffrax ensemble", f"failed to build: {exc!r}", "-", "skipped"))
        return
    log(
        f"9. diffrax ensemble ({', '.join(fns)}), {m} trajectories x {n_steps} steps, {rounds} rounds"
    )
    times = interleaved(fns, rounds)
    reference = ours().final_state
    scale = np.max(np.abs(reference), axis=0)
    ours_ns = [1e9 * t / work for t in times["integrate_batch"]]
    flags = os.environ.get("XLA_FLAGS", "")
    y, _ = fns["RK4"]()
    difference = float(np.max(np.abs(y - reference) / scale))
    per_step = [1e9 * t / work for t in times["RK4"]]
    rows.append(
        Row(
            f"9. batch: diffrax RK4 tableau (jax.vmap over {m} of the trajectories, jit, CPU, "
            f"dt = {dt}) / integrate_batch (1 thread, the same {m}), per trajectory-step",
            f"{ratio(per_step, ours_ns):.1f}x ({median(per_step):.0f} vs {median(ours_ns):.1f} "
            f"ns; final states {difference:.0e} relative from ours)",
            "reference, no target",
            "n/a",
        )
    )
    if "Tsit5" in fns:
        y, steps = fns["Tsit5"]()
        difference = float(np.max(np.abs(y - reference) / scale))
        rows.append(
            Row(
                f"9. batch: diffrax Tsit5 (jax.vmap over the same {m}, rtol "
                f"{tolerances['diffrax-tsit5']:.2e} matched in 8) / integrate_batch (1 thread), "
                "time for the batch",
                f"{ratio(times['Tsit5'], times['integrate_batch']):.1f}x "
                f"({median(times['Tsit5']):.2f} vs {median(times['integrate_batch']):.2f} s; "
                f"{int(np.median(steps))} steps per trajectory (median) against {n_steps}; final "
                f"states {difference:.0e} relative from RK4's)",
                "reference, no target",
                "n/a",
            )
        )
    notes.append(f"diffrax ensemble: XLA_FLAGS={flags!r} (one thread, as integrate_batch's).")
