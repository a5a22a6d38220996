"""Sweeps stopped, killed, run twice at once, or resumed from damaged files (issue 9, section 2):
nothing finished is lost, nothing is left running, every problem is named."""

import json
import logging
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import psutil
import pytest
import xarray as xr
from click.testing import CliRunner

import aeroharvest.sweeps as sweep_module
from aeroharvest import ParameterError
from aeroharvest.cli import main
from aeroharvest.processes import Interrupted
from aeroharvest.sweeps import sweep

POINTS = 600
KAPPAS = np.linspace(1e-6, 1e-5, POINTS)


def cli_args(store, points=POINTS, workers=2, batch=10):
    return [
        sys.executable, "-m", "aeroharvest", "sweep", "seed-quasi-steady",
        "--vary", f"harvester.kappa=1e-6:1e-5:{points}", "--workers", str(workers),
        "--batch-size", str(batch), "--out", str(store),
    ]  # fmt: skip


def batches(store):
    partial = store.with_name(store.name + ".partial")
    return sorted(partial.glob("batch-*.nc")) if partial.exists() else []


def start_and_wait(args, store, count, timeout=60.0):
    """Start a sweep process; return it once ``count`` batch files exist (or it ended)."""
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None and len(batches(store)) < count:
        time.sleep(0.02)
    return proc


def resume(args):
    """The same sweep command, run again in this process."""
    return CliRunner().invoke(main, args[3:])


def descendants(pid):
    try:
        return psutil.Process(pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return []


def still_running(processes, wait=5.0):
    deadline = time.monotonic() + wait
    while True:
        alive = [p for p in processes if p.is_running() and p.status() != psutil.STATUS_ZOMBIE]
        if not alive or time.monotonic() > deadline:
            return alive
        time.sleep(0.05)


@pytest.fixture(scope="module")
def reference():
    from aeroharvest import load_case

    return sweep(
        load_case("seed-quasi-steady"),
        {"harvester.kappa": KAPPAS},
        "flutter",
        workers=1,
        progress=False,
    )


@pytest.mark.parametrize("signal_number", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_stops_a_sweep_at_once_and_keeps_every_finished_batch(
    tmp_path, signal_number, reference
):
    store = tmp_path / "s.nc"
    args = cli_args(store)
    proc = start_and_wait(args, store, 3)
    workers = descendants(proc.pid)
    assert proc.poll() is None and len(workers) == 2, "the sweep ended before it was stopped"
    sent = time.monotonic()
    proc.send_signal(signal_number)
    _, stderr = proc.communicate(timeout=30)
    latency = time.monotonic() - sent
    assert proc.returncode == 128 + signal_number, stderr
    assert latency < 5.0, f"stopped {latency:.2f} s after the signal"
    kept = len(batches(store))
    line = stderr.strip().splitlines()[-1]
    assert line.startswith(f"sweep stopped by {signal.Signals(signal_number).name}: ")
    assert f"{kept * 10} of {POINTS} points were computed" in line and "run the same sweep" in line
    assert "Traceback" not in stderr
    assert not still_running(workers), "a worker outlived the stopped sweep"
    assert not store.with_name("s.nc.lock").exists() and not store.exists()
    resumed = resume(args)
    assert resumed.exit_code == 0, resumed.output
    assert f"resuming {store}: {kept * 10} of {POINTS} points already computed" in resumed.stderr
    xr.testing.assert_identical(xr.load_dataset(store), reference)


def test_the_workers_die_with_a_killed_sweep(tmp_path):
    store = tmp_path / "k.nc"
    proc = start_and_wait(cli_args(store), store, 3)
    workers = descendants(proc.pid)
    assert proc.poll() is None and len(workers) == 2
    proc.kill()
    proc.communicate()
    assert not still_running(workers), "workers outlived their killed parent"
    # the lock the killed run left is taken over, and said so
    result = resume(cli_args(store))
    assert result.exit_code == 0, result.output
    assert f"warning: {store}.lock was left by PID {proc.pid}" in result.stderr
    assert "no longer runs: taking the lock over" in result.stderr


HOLD_LOCK = textwrap.dedent(
    """
    import sys, time
    from aeroharvest.storage import StoreLock
    lock = StoreLock(sys.argv[1], "store").acquire()
    print("locked", flush=True)
    time.sleep(60)
    """
)


def test_a_second_run_on_one_store_is_refused(tmp_path):
    store = tmp_path / "two.nc"
    holder = subprocess.Popen(
        [sys.executable, "-c", HOLD_LOCK, str(store) + ".lock"], stdout=subprocess.PIPE, text=True
    )
    try:
        assert holder.stdout.readline().strip() == "locked"
        result = CliRunner().invoke(
            main,
            [
                "sweep",
                "seed-quasi-steady",
                "--vary",
                "harvester.kappa=1e-6,2e-6",
                "--out",
                str(store),
            ],
        )
        assert result.exit_code == 2
        assert result.stderr == (
            f"error: sweep --out '{store}' is in use by another run (PID {holder.pid} on "
            f"{os.uname().nodename}, lock file {store}.lock): wait for it to finish, or choose "
            "another output\n"
        )
        assert not store.with_name("two.nc.partial").exists()
    finally:
        holder.kill()
        holder.communicate()


def interrupted_store(seed_qs, store, monkeypatch, vary, after=2, batch_size=3):
    """A store as a run stopped after ``after`` batches leaves it."""
    real = sweep_module.run_batch
    calls = []

    def dying(plan, indices):
        if len(calls) == after:
            raise KeyboardInterrupt
        calls.append(list(indices))
        return real(plan, indices)

    monkeypatch.setattr(sweep_module, "run_batch", dying)
    with pytest.raises(Interrupted):
        sweep(
            seed_qs, vary, "flutter", store=store, workers=1, batch_size=batch_size, progress=False
        )
    monkeypatch.setattr(sweep_module, "run_batch", real)
    return calls


def test_damaged_batch_files_and_manifest_are_named_and_recomputed(
    seed_qs, tmp_path, monkeypatch, caplog
):
    vary = {"harvester.kappa": np.linspace(2e-6, 1e-5, 6), "harvester.lam": [1e8, 0.48e9, 2e9]}
    full = sweep(seed_qs, vary, "flutter", workers=1, progress=False)
    store = tmp_path / "d.nc"
    calls = interrupted_store(seed_qs, store, monkeypatch, vary, after=4)
    partial = store.with_name("d.nc.partial")
    files = sorted(partial.glob("batch-*.nc"))
    assert len(files) == 4
    files[0].write_bytes(b"")  # empty
    files[1].write_bytes(files[1].read_bytes()[:200])  # truncated
    (partial / "manifest.json").write_text("{not json")  # garbage
    (partial / ".batch-000000099.nc.x1.part").write_text("half written")  # a killed writer's
    recomputed = []
    real = sweep_module.run_batch

    def counting(plan, indices):
        recomputed.extend(indices)
        return real(plan, indices)

    monkeypatch.setattr(sweep_module, "run_batch", counting)
    with caplog.at_level(logging.WARNING, logger="aeroharvest"):
        resumed = sweep(
            seed_qs, vary, "flutter", store=store, workers=1, batch_size=3, progress=False
        )
    xr.testing.assert_identical(resumed, full)
    messages = [r.getMessage() for r in caplog.records]
    assert any(f"{partial / 'manifest.json'} is unreadable" in m for m in messages), messages
    assert any(f"{files[0]} is damaged (not a NetCDF file)" in m for m in messages), messages
    assert any(f"{files[1]} is damaged" in m for m in messages), messages
    # exactly the points of the two damaged batches and of those never written are computed
    lost = set(calls[0]) | set(calls[1])
    never = set(range(18)) - {i for batch in calls for i in batch}
    assert sorted(recomputed) == sorted(lost | never)


def test_a_different_sweeps_store_is_kept_unless_forced(seed_qs, tmp_path, monkeypatch):
    store = tmp_path / "f.nc"
    interrupted_store(seed_qs, store, monkeypatch, {"harvester.kappa": np.linspace(2e-6, 1e-5, 9)})
    other = {"harvester.kappa": [3e-6, 4e-6]}
    with pytest.raises(ParameterError, match="different, unfinished sweep.*--force"):
        sweep(seed_qs, other, "flutter", store=store, progress=False)
    done = sweep(seed_qs, other, "flutter", store=store, progress=False, force=True)
    assert done.sizes == {"harvester.kappa": 2}
    # a finished file of this sweep may be replaced; of another, only with force
    sweep(seed_qs, other, "flutter", store=store, progress=False)
    with pytest.raises(ParameterError, match="the result of another sweep.*--force"):
        sweep(seed_qs, {"harvester.kappa": [3e-6]}, "flutter", store=store, progress=False)


def test_a_signal_in_process_stops_the_sweep_with_its_count(seed_qs, tmp_path):
    store = tmp_path / "p.nc"
    seen = []

    def progress(done, total):
        seen.append(done)
        if len(seen) == 2:
            os.kill(os.getpid(), signal.SIGTERM)

    with pytest.raises(Interrupted) as info:
        sweep(seed_qs, {"harvester.kappa": KAPPAS[:40]}, "flutter", store=store, workers=1,
              batch_size=5, progress=progress)  # fmt: skip
    assert info.value.signal_number == signal.SIGTERM
    assert info.value.message.startswith("sweep stopped by SIGTERM: 10 of 40 points were computed")
    assert len(batches(store)) == 2 and not store.with_name("p.nc.lock").exists()
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL  # the handler is put back


def test_a_killed_local_worker_is_replaced_and_the_sweep_completes(seed_qs, reference, caplog):
    killed = []
    before = {p.pid for p in descendants(os.getpid())}  # e.g. a resource tracker: not ours

    def progress(done, total):
        if not killed and done >= 100:
            worker = next(p for p in descendants(os.getpid()) if p.pid not in before)
            killed.append(worker.pid)
            worker.kill()

    with caplog.at_level(logging.WARNING, logger="aeroharvest"):
        data = sweep(seed_qs, {"harvester.kappa": KAPPAS}, "flutter", workers=2, batch_size=25,
                     progress=progress)  # fmt: skip
    assert killed
    assert any("a worker process died" in r.getMessage() for r in caplog.records)
    xr.testing.assert_identical(data, reference)
    left = [p for p in descendants(os.getpid()) if p.pid not in before]
    assert not still_running(left), "worker processes left behind"


def test_the_lock_and_manifest_are_json_with_the_pid(seed_qs, tmp_path, monkeypatch):
    store = tmp_path / "j.nc"
    interrupted_store(seed_qs, store, monkeypatch, {"harvester.kappa": np.linspace(2e-6, 1e-5, 9)})
    manifest = json.loads((tmp_path / "j.nc.partial" / "manifest.json").read_text())
    assert set(manifest) == {"fingerprint"}
    from aeroharvest.storage import StoreLock

    with StoreLock(tmp_path / "x.lock", "x") as lock:
        assert json.loads(lock.path.read_text())["pid"] == os.getpid()
    assert not (tmp_path / "x.lock").exists()


def test_ctrl_c_inside_compiled_code_stops_the_sweep_not_one_point(seed_qs, monkeypatch):
    # A signal handled as a compiled function returns comes out as a SystemError caused by the
    # KeyboardInterrupt (seen with the batch kernel): it must stop the sweep, not fail a point.
    import aeroharvest.analysis.linear.dispatch as stability

    def interrupted(cases, settings=None):
        try:
            raise Interrupted(signal.SIGINT)
        except Interrupted as exc:
            raise SystemError("returned a result with an exception set") from exc

    monkeypatch.setattr(stability, "linear_flutter_batch", interrupted)
    monkeypatch.setattr(stability, "linear_flutter", lambda case, s=None: interrupted([case]))
    with pytest.raises(Interrupted, match="sweep stopped by SIGINT: 0 of 3 points"):
        sweep(
            seed_qs, {"harvester.kappa": [1e-6, 2e-6, 3e-6]}, "flutter", workers=1, progress=False
        )


@pytest.mark.parametrize("signal_number", [signal.SIGINT, signal.SIGTERM])
def test_a_single_run_stops_within_a_second_says_so_and_leaves_no_partial_file(
    tmp_path, signal_number
):
    # issue 18: the compiled RK4 loop polls the stop flag; it ended by SIG_DFL with no word
    out = tmp_path / "long.csv"
    args = [sys.executable, "-m", "aeroharvest", "simulate", "seed-quasi-steady", "--speed", "2.1",
            "--t-end", "3000000", "--save-every", "1000", "--out", str(out)]  # fmt: skip
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    time.sleep(4.0)  # inside the compiled RK4 loop by now (it runs for many seconds)
    assert proc.poll() is None, "the run ended before it could be stopped"
    sent = time.monotonic()
    proc.send_signal(signal_number)
    _, stderr = proc.communicate(timeout=30)
    assert time.monotonic() - sent < 2.0
    assert proc.returncode == 128 + signal_number, stderr
    name = signal.Signals(signal_number).name
    assert stderr.strip().splitlines()[-1] == (
        f"stopped by {name} before simulate finished: nothing was written"
    )
    assert "Traceback" not in stderr and "Fatal Python error" not in stderr
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "signal_number", [signal.SIGINT, pytest.param(signal.SIGTERM, marks=pytest.mark.slow)]
)
def test_a_signal_stops_a_long_in_process_batch_at_once_and_cleanly(tmp_path, signal_number):
    # issue 18: a signal during a long response batch (its kernel runs in this process on every
    # core) waited for the batch to end, then the process crashed (segmentation fault, exit 139)
    # and left its lock: the handler's exception was raised as Numba boxed the kernel's results
    store = tmp_path / "r.nc"
    args = [sys.executable, "-X", "faulthandler", "-m", "aeroharvest", "sweep",
            "seed-quasi-steady", "--quantity", "response", "--vary", "harvester.kappa=2e-6:8e-6:4",
            "--vary", "speed=1.8:2.2:4", "--setting", "t_end=600000", "--batch-size", "2",
            "--out", str(store)]  # fmt: skip
    proc = start_and_wait(args, store, 1, timeout=120)  # each batch: several seconds
    assert proc.poll() is None and len(batches(store)) == 1, "the sweep ended before the test"
    time.sleep(1.0)  # inside the second batch
    sent = time.monotonic()
    proc.send_signal(signal_number)
    _, stderr = proc.communicate(timeout=60)
    latency = time.monotonic() - sent
    assert proc.returncode == 128 + signal_number, stderr
    assert "Fatal Python error" not in stderr and "Traceback" not in stderr
    assert latency < 3.0, f"stopped {latency:.2f} s after the signal"
    name = signal.Signals(signal_number).name
    assert f"sweep stopped by {name}: 2 of 16 points were computed" in stderr
    assert len(batches(store)) == 1  # the finished batch is kept
    assert not store.with_name("r.nc.lock").exists() and not store.exists()
