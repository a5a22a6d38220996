"""What every benchmark module shares: the table row, timing in interleaved rounds, ratios, the
paper's problem with its final-state error, and the tolerance search at equal error."""

from __future__ import annotations

import dataclasses
import importlib
import os
import shutil
import statistics
import subprocess
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

BUILD = Path(__file__).resolve().parent / "build"  # C sources, binaries, inputs (git-ignored)
SPEED = 2.1  # seed_quasi_steady above its flutter speed (LCO)
DT = 0.02  # the paper's RK4 step
ATOL_RATIO = 1e-3  # atol = rtol * this in every accuracy-matched adaptive run


@dataclasses.dataclass
class Row:
    benchmark: str
    measured: str
    target: str
    status: str  # "met", "MISSED", "n/a" (no target set) or "skipped"


def verdict(ok: bool) -> str:
    return "met" if ok else "MISSED"


def median(values) -> float:
    return float(statistics.median(values))


def timed(fn: Callable[[], object], clock: Callable[[], float] = time.perf_counter) -> float:
    start = clock()
    fn()
    return clock() - start


def interleaved(
    fns: dict[str, Callable[[], object]],
    rounds: int,
    clock: Callable[[], float] = time.perf_counter,
) -> dict[str, list[float]]:
    """Times of every function (wall by default, ``clock=time.process_time`` for CPU time),
    called in turn once per round after one warm-up call each."""
    for fn in fns.values():
        fn()
    times: dict[str, list[float]] = {name: [] for name in fns}
    for _ in range(rounds):
        for name, fn in fns.items():
            times[name].append(timed(fn, clock))
    return times


def ratio(numerator: list[float], denominator: list[float]) -> float:
    """Median of the per-round ratios."""
    return median([a / b for a, b in zip(numerator, denominator, strict=True)])


def table(rows: list[Row]) -> list[str]:
    """The rows as the lines of a Markdown table."""
    lines = ["| Benchmark | Measured | Target | Status |", "|---|---|---|---|"]
    lines += [f"| {r.benchmark} | {r.measured} | {r.target} | {r.status} |" for r in rows]
    return lines


def log(message: str) -> None:
    print(f"[{time.strftime('%H:%M:%S')}] {message}", flush=True)


def load_average() -> str:
    if not hasattr(os, "getloadavg"):
        return "?"
    return ", ".join(f"{x:.2f}" for x in os.getloadavg())


def missing(module: str) -> str | None:
    """Why ``module`` cannot be used (None if it can)."""
    try:
        importlib.import_module(module)
    except Exception as exc:  # noqa: BLE001 - any failure to import skips the row
        return f"{module} not importable ({type(exc).__name__}: {exc}); pip install '.[benchmarks]'"
    return None


def build_folder() -> str | None:
    """The path of gcc (None without it), with :data:`BUILD` made and git-ignored."""
    gcc = shutil.which("gcc")
    if gcc is not None:
        BUILD.mkdir(exist_ok=True)
        (BUILD / ".gitignore").write_text("*\n")
    return gcc


def run_wide(script: str):
    """The JSON that ``script`` (Python) prints last, run in a subprocess whose Numba compiles for
    512-bit vectors (``NUMBA_CPU_FEATURES=-prefer-256-bit``; Numba reads its CPU features once per
    process) on one thread. Raises ``SubprocessError``, ``ValueError`` or ``IndexError`` if it
    cannot."""
    import json
    import sys

    env = dict(os.environ, NUMBA_CPU_FEATURES="-prefer-256-bit", NUMBA_NUM_THREADS="1")
    done = subprocess.run(
        [sys.executable, "-c", script],
        env=env,
        capture_output=True,
        text=True,
        check=True,
        timeout=1800,
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def compile_c(gcc: str, flags: list[str], source: Path, executable: Path) -> str | None:
    """``gcc flags -o executable source -lm``; returns gcc's complaint if it fails."""
    done = subprocess.run(
        [gcc, *flags, "-o", str(executable), str(source), "-lm"],
        capture_output=True,
        text=True,
    )
    return None if done.returncode == 0 else done.stderr.strip()[:300]


# --- the paper's case: one trajectory, its reference and its error ------------------------------


@dataclasses.dataclass(frozen=True)
class Problem:
    """``seed_quasi_steady`` at ``U = 2.1`` over ``0 .. t_end``, with SciPy's DOP853 at rtol 1e-13
    as the reference."""

    field: object  # aeroharvest.integrators.VectorField
    y0: np.ndarray
    bound: np.ndarray
    t_end: float
    reference: np.ndarray  # final state of the reference run
    scale: np.ndarray  # max |y_i(t)| over the reference run

    @property
    def matrix(self) -> np.ndarray:
        return np.asarray(self.field.matrix)

    @property
    def cubic(self) -> np.ndarray:
        """``g`` of the one term ``g h^3`` (what the peers' hand-written right-hand sides use)."""
        (term,) = self.field.terms
        assert term.index == 0 and term.shape.kind == "power3"
        return np.asarray(term.vector)

    @property
    def n_steps(self) -> int:
        return int(round(self.t_end / DT))

    def error(self, y: np.ndarray) -> float:
        """Final-state error: ``max_i |y_i - ref_i| / max_t |ref_i(t)|``."""
        return float(np.max(np.abs(np.asarray(y) - self.reference) / self.scale))

    def rk4_end(self):
        """The RK4 driver run at ``dt = 0.02`` keeping only the end (the issue's 1.0x)."""
        from aeroharvest.integrators import integrate

        return integrate(
            self.field,
            self.y0,
            t_end=self.t_end,
            dt=DT,
            bound=self.bound,
            save_every=self.n_steps,
        )

    def adaptive(self, method: str, rtol: float, fma: bool = False):
        """A compiled adaptive run (``atol = rtol * ATOL_RATIO``; ``fma``: the contracted kernel)."""
        from aeroharvest.integrators import integrate

        return integrate(
            self.field,
            self.y0,
            t_end=self.t_end,
            method=method,
            rtol=rtol,
            atol=rtol * ATOL_RATIO,
            bound=self.bound,
            fma=fma,
        )


def paper_problem(t_end: float) -> Problem:
    from aeroharvest import AeroelasticSystem, presets
    from aeroharvest.analysis.time.simulate import state_bounds
    from aeroharvest.integrators import integrate

    case = presets.seed_quasi_steady()
    system = AeroelasticSystem(case)
    field, y0 = system.vector_field(SPEED), system.initial_state()
    reference = integrate(field, y0, t_end=t_end, method="scipy-dop853", rtol=1e-13, atol=1e-15)
    assert reference.success, reference.message
    return Problem(
        field=field,
        y0=y0,
        bound=state_bounds(case),
        t_end=t_end,
        reference=reference.y[-1],
        scale=np.max(np.abs(reference.y), axis=0),
    )


def match_tolerance(
    error_of: Callable[[float], tuple[float, int]],
    target: float,
    low: float = -13.0,
    high: float = -3.0,
    halvings: int = 30,
) -> tuple[float, float, int]:
    """Bisection on ``log10 rtol`` for ``error_of(rtol)[0] == target`` (within 10 %).

    ``error_of`` returns the final-state error and the step count. Returns the rtol that came
    closest, its error and its steps.
    """
    tried = []
    for _ in range(halvings):
        exponent = 0.5 * (low + high)
        error, steps = error_of(10.0**exponent)
        tried.append((10.0**exponent, error, steps))
        if abs(np.log10(error / target)) < np.log10(1.1) or high - low < 0.005:
            break
        if error > target:
            high = exponent
        else:
            low = exponent
    return min(tried, key=lambda item: abs(np.log10(item[1] / target)))
