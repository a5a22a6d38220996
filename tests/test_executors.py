"""The one entry point for independent tasks (sweeps' batches, the reproduction's jobs): every
result arrives once with its index, a worker that dies is replaced, and a signal stops the run."""

import logging
import os
import signal
from pathlib import Path

import pytest

from aeroharvest.processes import Interrupted
from aeroharvest.reproduce.jobs import run_jobs
from aeroharvest.sweeps.executors import POOL_RESTARTS, SweepError, run_tasks


def square(x: float) -> float:
    return x * x


def die_once(marker: str, x: float) -> float:
    """``x * x``, but the first call (the marker file absent) kills its own worker process."""
    if not Path(marker).exists():
        Path(marker).write_text("died")
        os.kill(os.getpid(), signal.SIGKILL)
    return x * x


def always_die(x: float) -> float:
    os.kill(os.getpid(), signal.SIGKILL)
    return x


def job_square(x: float) -> dict:
    return {"square": x * x}


@pytest.mark.parametrize("workers", [1, 2])
def test_every_result_arrives_once_with_its_index(workers):
    arrived = {}

    def collect(index, result):
        assert index not in arrived
        arrived[index] = result

    run_tasks(square, [(float(x),) for x in range(7)], workers=workers, arrived=collect)
    assert arrived == {k: float(k * k) for k in range(7)}


def test_a_dead_worker_is_replaced_and_its_tasks_run_again(tmp_path, caplog):
    arrived = {}
    marker = str(tmp_path / "died")
    with caplog.at_level(logging.WARNING, logger="aeroharvest"):
        run_tasks(
            die_once,
            [(marker, float(x)) for x in range(6)],
            workers=2,
            arrived=lambda k, r: arrived.setdefault(k, r),
            unit="jobs",
        )
    assert arrived == {k: float(k * k) for k in range(6)}
    assert any("a worker process died;" in r.getMessage() and "jobs left" in r.getMessage()
               for r in caplog.records)  # fmt: skip


def test_workers_that_keep_dying_end_the_run_with_a_sweep_error():
    with pytest.raises(SweepError, match=f"died {POOL_RESTARTS + 1} times.*4 jobs are not"):
        run_tasks(always_die, [(1.0,)] * 4, workers=2, arrived=lambda k, r: None, unit="jobs")


def test_a_signal_stops_the_reproductions_jobs_and_says_how_many_were_done():
    jobs = [(job_square, (float(x),)) for x in range(5)]
    assert run_jobs(jobs, 1, "test") == [{"square": float(x * x)} for x in range(5)]

    def stop_after_two(x):
        if x == 2.0:
            os.kill(os.getpid(), signal.SIGTERM)
        return {"square": x * x}

    with pytest.raises(Interrupted) as info:
        run_jobs([(stop_after_two, (float(x),)) for x in range(5)], 1, "test")
    assert info.value.signal_number == signal.SIGTERM
    assert info.value.message == (
        "test stopped by SIGTERM: 2 of 5 jobs were computed; nothing is written: run it again"
    )
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL  # the handler is put back
