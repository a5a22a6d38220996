"""What users run from the command line (rows 5, 5b, 6, 2c, 3c, 7): the cold start, the command
line's start-up, the 10,000-point sweeps and ``aeroharvest reproduce``, wall time with start-up."""

from __future__ import annotations

import io
import os
import resource
import shutil
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

from common import Row, log, median, verdict

COLD_START = "import aeroharvest; aeroharvest.simulate('seed-quasi-steady', speed=2.1, t_end=10)"


def bench_cold_start(sizes, rows: list[Row]) -> None:
    log("5. cold start: fresh NUMBA_CACHE_DIR, then warm")
    with tempfile.TemporaryDirectory(prefix="aeroharvest-numba-cache-") as cache:
        # Both caches fresh: Numba's machine code and the generated kernels' source.
        env = {**os.environ, "NUMBA_CACHE_DIR": cache, "AEROHARVEST_CACHE": cache}

        def start() -> float:
            begin = time.perf_counter()
            subprocess.run([sys.executable, "-c", COLD_START], env=env, check=True)
            return time.perf_counter() - begin

        cold = start()
        warm = median([start() for _ in range(sizes.warm_starts)])
    rows.append(
        Row(
            "5. cold start: python -c 'import aeroharvest; aeroharvest.simulate(..., t_end=10)'",
            f"{cold:.1f} s with an empty Numba cache, {warm:.1f} s warm (median of "
            f"{sizes.warm_starts})",
            "none set",
            "n/a",
        )
    )


#: The tree before the command line became quick (issue 19, item 2), which row 5b compares with.
QUICK_START_BEFORE = "67560bf"
#: What row 5b runs, ``aeroharvest ARGS``: commands that import no analysis.
START_COMMANDS = (["--help"], ["presets"], ["show", "seed-quasi-steady"], ["flutter", "--help"])
START_ROUNDS = 5


def _command_cpu(source: Path, args: list[str]) -> float:
    """CPU time (user + system, s) of ``python -m aeroharvest ARGS`` with the package of
    ``source`` (a ``src`` folder) first on the path."""
    env = {**os.environ, "PYTHONPATH": str(source)}
    env.pop("AEROHARVEST_CACHE", None)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(
        [sys.executable, "-m", "aeroharvest", *args],
        env=env,
        cwd=tempfile.gettempdir(),
        capture_output=True,
        check=True,
    )
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def bench_cli_start(rows: list[Row]) -> None:
    """5b. The command line's start-up, CPU time of commands that import no analysis: this tree
    against the tree at :data:`QUICK_START_BEFORE` (from git), in interleaved rounds."""
    log(f"5b. CLI start-up: this tree vs. {QUICK_START_BEFORE}")
    title = f"5b. CLI start-up: CPU time of `aeroharvest --help` etc., this tree vs. {QUICK_START_BEFORE}"
    repository = Path(__file__).resolve().parents[1]
    with tempfile.TemporaryDirectory(prefix="aeroharvest-before-") as folder:
        archive = subprocess.run(
            ["git", "-C", str(repository), "archive", QUICK_START_BEFORE, "src"],
            capture_output=True,
        )
        if archive.returncode != 0:
            reason = archive.stderr.decode(errors="replace").strip().splitlines()[:1]
            rows.append(Row(title, f"no tree at {QUICK_START_BEFORE}: {reason}", "-", "skipped"))
            return
        with tarfile.open(fileobj=io.BytesIO(archive.stdout)) as tar:
            tar.extractall(folder, filter="data")
        trees = {"before": Path(folder) / "src", "now": repository / "src"}
        measured = []
        for args in START_COMMANDS:
            times: dict[str, list[float]] = {name: [] for name in trees}
            for _ in range(START_ROUNDS):
                for name, source in trees.items():
                    times[name].append(_command_cpu(source, args))
            now, before = median(times["now"]), median(times["before"])
            measured.append(
                f"`{' '.join(args)}` {now:.2f} s vs. {before:.2f} s ({before / now:.1f}x)"
            )
    rows.append(
        Row(
            title,
            "; ".join(measured) + f" (CPU, median of {START_ROUNDS} interleaved rounds)",
            "none set",
            "n/a",
        )
    )


def aeroharvest_command() -> str | None:
    beside = Path(sys.executable).with_name("aeroharvest")
    return str(beside) if beside.exists() else shutil.which("aeroharvest")


# A small process that runs a command and reports its wall time and the peak resident size of the
# largest process of its tree. Measured from here, ru_maxrss of a child would count this
# benchmark's own resident size at the fork (Linux records the old image's high-water mark at
# exec), which the peers and the 10,000-case flutter rows make large.
MEASURED = (
    "import resource, subprocess, sys, time\n"
    "begin = time.perf_counter()\n"
    "code = subprocess.run(sys.argv[1:], capture_output=True).returncode\n"
    "elapsed = time.perf_counter() - begin\n"
    "print(code, elapsed, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)\n"
)


def run_measured(command: list[str]) -> tuple[int, float, float]:
    """Exit code, wall time (s) and peak resident size (MiB) of ``command`` and its children."""
    done = subprocess.run(
        [sys.executable, "-c", MEASURED, *command], capture_output=True, text=True, check=True
    )
    code, elapsed, peak = done.stdout.split()
    return int(code), float(elapsed), int(peak) / 1024


def bench_sweeps(rows: list[Row]) -> None:
    """What a user runs: 10,000-point sweeps from the command line, wall time with start-up."""
    command = aeroharvest_command()
    if command is None:
        rows.append(Row("3c/2c. CLI sweeps", "aeroharvest command not found", "-", "skipped"))
        return
    jobs = [
        (
            "3c. `aeroharvest sweep --quantity flutter`, 100 kappa x 100 lam, all cores (wall)",
            [
                "--vary",
                "harvester.kappa=2e-6:10e-6:100",
                "--vary",
                "harvester.lam=1e8:2e9:100",
                "--log",
                "harvester.lam",
                "--quantity",
                "flutter",
            ],
            5.0,
        ),
        (
            "2c. `aeroharvest sweep --quantity response`, 20 x 20 x 25 = 10,000 runs of 10,000 RK4 "
            "steps (wall)",
            [
                "--vary",
                "harvester.kappa=2e-6:10e-6:20",
                "--vary",
                "harvester.lam=1e8:2e9:20",
                "--vary",
                "speed=1.5:2.5:25",
                "--quantity",
                "response",
                "--setting",
                "t_end=200",
                "--setting",
                "window=100",
            ],
            None,
        ),
    ]
    memory: list[float] = []
    for name, args, limit in jobs:
        log(name)
        with tempfile.TemporaryDirectory(prefix="aeroharvest-sweep-") as out:
            code, elapsed, peak = run_measured(
                [command, "sweep", "seed-quasi-steady", *args, "--out", str(Path(out) / "s.nc")]
            )
        ok = code == 0
        measured = f"{elapsed:.1f} s" + ("" if ok else f" (failed: exit {code})")
        memory.append(peak)
        if limit is None:
            rows.append(Row(name, measured, "completes (no time target set)", verdict(ok)))
        else:
            rows.append(
                Row(
                    name,
                    measured,
                    f"a few seconds (<= {limit:g} s)",
                    verdict(ok and elapsed <= limit),
                )
            )
    rows.append(
        Row(
            "7. memory: peak resident size of the largest process of the 10,000-point sweeps",
            f"{max(memory):.0f} MiB",
            "< 1024 MiB",
            verdict(max(memory) < 1024),
        )
    )


def bench_reproduce(sizes, rows: list[Row]) -> None:
    name = "6. `aeroharvest reproduce` (full grids) wall time on all cores"
    command = aeroharvest_command()
    available = command is not None and (
        subprocess.run([command, "reproduce", "--help"], capture_output=True).returncode == 0
    )
    if not available:
        rows.append(Row(name, "not available yet", "< 60 s", "n/a"))
        return
    if not sizes.run_reproduce:
        rows.append(Row(name, "skipped with --quick", "< 60 s", "skipped"))
        return
    log("6. aeroharvest reproduce")
    with tempfile.TemporaryDirectory(prefix="aeroharvest-reproduce-") as out:
        begin = time.perf_counter()
        done = subprocess.run([command, "reproduce", "--out", out], capture_output=True, text=True)
        elapsed = time.perf_counter() - begin
    ok = done.returncode == 0
    measured = f"{elapsed:.0f} s" + ("" if ok else f" (failed: exit {done.returncode})")
    rows.append(Row(name, measured, "< 60 s", verdict(ok and elapsed < 60)))
