"""Costs known before the run (issue 18, item 3): every command estimates its work and memory from
its inputs and refuses what is out of proportion in one line (exit 2) before any work, with the
estimate and the flag that allows it; long runs show progress; a kernel compiled for the first time
says so."""

import os
import subprocess
import sys
import time

import numpy as np
import pytest
from click.testing import CliRunner

import aeroharvest as ah
from aeroharvest.cli import main
from aeroharvest.integrators import IntegratorSettings

#: What each command calls to do its work: none of them may be reached by a refused command.
WORK = [
    ("aeroharvest.analysis.linear.dispatch", "linear_flutter"),
    ("aeroharvest.analysis.linear.dispatch", "eigenvalue_sweep"),
    ("aeroharvest.analysis.time.simulate", "simulate"),
    ("aeroharvest.analysis.time.search", "nonlinear_flutter_search"),
    ("aeroharvest.analysis.time.march", "march"),
    ("aeroharvest.analysis.cycles.limit_cycle", "limit_cycle"),
    ("aeroharvest.analysis.bifurcation.hopf", "hopf"),
    ("aeroharvest.analysis.bifurcation.case_branch", "continue_cycles"),
    ("aeroharvest.analysis.bifurcation.boundary", "hopf_boundary"),
    ("aeroharvest.sweeps", "sweep"),
    ("aeroharvest.reproduce", "reproduce"),
    ("aeroharvest.integrators.codegen.loader", "load_kernel"),
]


class WorkStarted(Exception):
    pass


@pytest.fixture
def no_work(monkeypatch):
    """Every analysis the commands run raises: a refusal must come before any of them."""
    import importlib

    def started(*args, **kwargs):
        raise WorkStarted

    for module, name in WORK:
        monkeypatch.setattr(importlib.import_module(module), name, started)


def run(*args, env=None):
    return CliRunner().invoke(main, [str(a) for a in args], env=env)


def assert_refused(result, *words):
    """Exit 2, one line on stderr starting with ``error:``, nothing on stdout."""
    assert result.exit_code == 2, (result.exit_code, result.output, result.exc_info)
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert result.stdout == ""
    for word in words:
        assert word in lines[0], (word, lines[0])


KAPPA_1 = ["--set", "harvester.kappa=1"]

REFUSED = [
    # the cases, each of which ran for ever
    (
        ["boundary", "seed-quasi-steady", "--param", "harvester.kappa=1e-6:1e-5", "--points",
         "100000000"],
        ["--points 100000000 asks for 1e+08 Hopf points", "d of computing",
         "more than the budget of 1 h", "give fewer --points", "--budget 4d"],
    ),
    (
        ["march", "seed-quasi-steady", "--speeds", "1:3:100000000"],
        ["1e+08 speeds", "2e+08 runs of 100,000 RK4 steps", "the N of LOW:HIGH:N", "--budget"],
    ),
    (
        ["simulate", "seed-quasi-steady", "--speed", "2", "--t-end", "1e9", "--save-every",
         "100000"],
        ["--t-end 1e+09 at --dt 0.02 asks for 5e+10 RK4 steps", "about 1.4 h",
         "shorten --t-end or raise --dt", "--budget 2h"],
    ),
    (
        ["lco", "seed-quasi-steady", *KAPPA_1, "--speed", "2.1", "--budget", "1min"],
        ["--max-time 50000 asks for up to 1.3e+09 RKF45 steps of settling",
         "the case's fastest mode, |lambda| = 1.07e+04, keeps RKF45's step below 3.9e-05",
         "budget of 1 min", "lower --max-time", "--method dop853", "--budget 7min"],
    ),
    # every other command
    (
        ["lco", "seed-quasi-steady", "--speed", "2.1", "--max-time", "1e9"],
        ["--max-time 1e+09 asks for up to 1.7e+10 RKF45 steps of settling", "--budget"],
    ),
    (
        ["lco", "seed-quasi-steady", "--speed", "2.1", "--method", "rk4", "--max-time", "1e9"],
        ["5e+10 RK4 steps", "lower --max-time or raise --dt"],
    ),
    (
        ["search", "seed-quasi-steady", "--max-speed", "100", "--step", "0.001", "--t-end",
         "100000"],
        ["a search from --start 1 to --max-speed 100 by --step 0.001 with --t-end 100000",
         "up to 99,0", "runs of 5e+06 RK4 steps", "raise --step", "--budget"],
    ),
    (
        ["branch", "seed-quasi-steady", "--to", "2.5", "--max-points", "100000000"],
        ["--max-points 100000000 asks for up to 1e+08 continuation points", "--budget"],
    ),
    (
        ["eigenvalues", "seed-quasi-steady", "--speeds", "0:3:200000", "--budget", "5s"],
        ["200,000 eigenvalue solves", "about 10 s", "budget of 5 s", "--budget 10s"],
    ),
    (
        ["flutter", "seed-quasi-steady", "--budget", "0.0001"],
        ["--max-speed 200 asks for a scan of", "lower --max-speed"],
    ),
    (
        ["hopf", "seed-quasi-steady", "--budget", "0.001"],
        ["one Hopf point", "--budget 1s"],
    ),
    (
        ["sweep", "seed-quasi-steady", "--vary", "harvester.kappa=1e-6:1e-5:1000", "--vary",
         "speed=2:2.2:1000", "--quantity", "lco", "--workers", "2", "--out", "lco.nc"],
        ["the sweep asks for 1e+06 points of lco at up to 0.", "on 2 cores", "fewer points",
         "--budget"],
    ),
    (
        ["sweep", "seed-quasi-steady", "--vary", "harvester.kappa=1e-6:1e-5:10", "--vary",
         "speed=2:2.2:10", "--quantity", "response", "--setting", "t_end=1e9", "--workers", "1",
         "--out", "response.nc"],
        ["100 points of response at 1.4 h each", "--setting", "--budget"],
    ),
    (
        ["reproduce", "--quick", "--budget", "0.1"],
        ["reproduce --quick asks for the paper's study on coarse grids", "--budget"],
    ),
    # memory: an adaptive run of a stiff case keeps far more samples than its t_end suggests
    (
        ["simulate", "seed-quasi-steady", *KAPPA_1, "--speed", "2", "--t-end", "1e6", "--method",
         "rkf45"],
        ["--t-end 1e+06 (2.6e+10 samples; the case's fastest mode, |lambda| = 1.07e+04",
         "of memory", "shorten --t-end"],
    ),
    (
        ["march", "seed-quasi-steady", "--speeds", "1:2:3", "--settle", "1e9"],
        ["each run of --settle 1e+09 (5e+10 samples)", "of memory", "shorten --settle"],
    ),
    # the budget itself
    (
        ["simulate", "seed-quasi-steady", "--speed", "2", "--budget", "5 minutes"],
        ["'--budget'", "a duration > 0, e.g. 90s, 30min, 4h, 2d, or none"],
    ),
    (["simulate", "seed-quasi-steady", "--speed", "2", "--budget", "0"],
     ["'--budget': '0': give a duration > 0"]),
    (["simulate", "seed-quasi-steady", "--speed", "2", "--budget", "-3h"],
     ["'--budget': '-3h': give a duration > 0"]),
]  # fmt: skip


@pytest.mark.parametrize(("args", "words"), REFUSED)
def test_refused_in_one_line_before_any_work(args, words, no_work, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    started = time.perf_counter()
    result = run(*args)
    assert_refused(result, *words)
    assert time.perf_counter() - started < 10.0
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_every_command_that_computes_has_a_budget():
    for command in (
        "flutter",
        "eigenvalues",
        "simulate",
        "lco",
        "search",
        "hopf",
        "branch",
        "boundary",
        "march",
        "sweep",
        "reproduce",
    ):
        result = run(command, "--help")
        assert result.exit_code == 0
        assert "--budget DURATION" in result.stdout, command


def test_the_budget_allows_what_it_covers(no_work, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    simulate = ["simulate", "seed-quasi-steady", "--speed", "2", "--t-end", "20000"]
    assert_refused(
        run(*simulate, "--budget", "0.05"), "1e+06 RK4 steps", "about 0.1 s", "--budget 1s"
    )
    assert_refused(run(*simulate, env={"AEROHARVEST_BUDGET": "0.05"}), "budget of 0.05 s")
    for allowed in (["--budget", "1s"], ["--budget", "none"], ["--budget", "2h"]):
        result = run(*simulate, *allowed)
        assert isinstance(result.exception, WorkStarted), result.output  # past the check
    result = run(*simulate, env={"AEROHARVEST_BUDGET": "10min"})
    assert isinstance(result.exception, WorkStarted), result.output


def test_a_long_estimate_is_said_before_the_run(no_work):
    result = run("lco", "seed-quasi-steady", *KAPPA_1, "--speed", "2.1")
    assert isinstance(result.exception, WorkStarted)
    assert result.stderr.splitlines() == [
        "--max-time 50000: up to 1.3e+09 RKF45 steps of settling (the case's fastest mode, "
        "|lambda| = 1.07e+04, keeps RKF45's step below 3.9e-05), about 6.5 min of computing "
        "(estimated)"
    ]
    assert result.stdout == ""


def test_durations():
    from aeroharvest.cli import costs

    assert costs.parse_duration("90s") == 90.0
    assert costs.parse_duration("30min") == costs.parse_duration("30m") == 1800.0
    assert costs.parse_duration("4h") == 14400.0
    assert costs.parse_duration("2d") == 172800.0
    assert costs.parse_duration(" 1.5e3 ") == 1500.0
    assert costs.parse_duration("none") == np.inf
    for bad in ("0", "-1h", "4x", "h", "", "nan", "1e400"):
        with pytest.raises(ValueError, match="a duration > 0"):
            costs.parse_duration(bad)
    assert costs.format_duration(45.0) == "45 s"
    assert costs.format_duration(390.0) == "6.5 min"
    assert costs.format_duration(5000.0) == "1.4 h"
    assert costs.format_duration(3.0 * 86400) == "3 d"
    assert costs.budget_flag(5000.0) == "2h"
    assert costs.budget_flag(3600.0) == "1h"
    assert costs.budget_flag(390.0) == "7min"
    assert costs.budget_flag(9.2) == "10s"


@pytest.mark.parametrize("name", ["seed-quasi-steady", "seed-unsteady", "lee-price-wong-freeplay"])
@pytest.mark.parametrize("method", ["rkf45", "tsit5", "dop853"])
@pytest.mark.parametrize("rtol", [1e-10, 1e-7])
def test_an_adaptive_runs_steps_are_at_least_the_estimate(name, method, rtol):
    from aeroharvest.cli import costs

    case = ah.load_case(name)
    integrator = IntegratorSettings(method=method, rtol=rtol)
    run = ah.simulate(case, speed=1.8, t_end=500.0, integrator=integrator)
    estimate = costs.step_rate(case, 1.8, integrator).steps(500.0)
    assert estimate <= len(run.t) - 1 <= 4 * estimate


@pytest.mark.parametrize(("method", "allowed"), [("rkf45", 0.41), ("tsit5", 0.83)])
def test_a_stiff_mode_sets_the_estimated_step(method, allowed):
    from aeroharvest.cli import costs

    # kappa = 1: the plunge stiffened by kappa^2/eta = 2.7e8 at open circuit, a mode at
    # |lambda| = 1.07e4 four decades above the flutter frequency
    case = ah.with_overrides(ah.load_case("seed-quasi-steady"), ["harvester.kappa=1"])
    integrator = IntegratorSettings(method=method)
    rate = costs.step_rate(case, 2.1, integrator)
    fastest = np.max(np.abs(ah.eigenvalues(case, 2.1)))
    assert rate.per_time == pytest.approx(fastest / allowed, rel=0.01)
    assert "|lambda| = 1.07e+04" in rate.why
    run = ah.simulate(case, speed=2.1, t_end=2.0, integrator=integrator)
    assert len(run.t) - 1 >= rate.steps(2.0)


def test_lco_reports_its_settling_as_it_goes():
    calls = []
    settings = ah.CycleSettings(chunk=50.0)
    cycle = ah.limit_cycle(
        "seed-quasi-steady", speed=2.1, settings=settings, progress=lambda *a: calls.append(a)
    )
    assert cycle.status == "limit-cycle"
    assert [elapsed for elapsed, _ in calls] == [50.0 * k for k in range(1, len(calls) + 1)]
    assert all(total == settings.max_time for _, total in calls)
    assert 50.0 * len(calls) < cycle.settled_time <= 50.0 * (len(calls) + 1)


def _aeroharvest(cache, *args):
    env = dict(os.environ, AEROHARVEST_CACHE=str(cache))
    env.pop("AEROHARVEST_BUDGET", None)
    return subprocess.run(
        [sys.executable, "-m", "aeroharvest", *args], env=env, capture_output=True, text=True
    )


@pytest.mark.slow
def test_a_kernel_compiled_for_the_first_time_says_so_once(tmp_path):
    args = ["simulate", "seed-quasi-steady", "--speed", "2", "--t-end", "1"]
    first = _aeroharvest(tmp_path, *args)
    assert first.returncode == 0, first.stderr
    assert first.stderr.splitlines() == [
        "compiling the fixed-states (RK4) kernel for this kind of case (once; later runs load it "
        "from the cache)"
    ]
    assert "compiling" not in first.stdout
    again = _aeroharvest(tmp_path, *args)
    assert again.returncode == 0, again.stderr
    assert again.stderr == ""
    assert again.stdout == first.stdout
