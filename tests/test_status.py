"""Exit codes by status class: every status is a member of its family's enumeration, with its exit
class and meaning; every result of every analysis carries one; the CLI exits with its class's code
(JSON still printed), and the help says so."""

import dataclasses
import json
import typing

import numpy as np
import pytest
from click.testing import CliRunner

import aeroharvest as ah
from aeroharvest import status
from aeroharvest.cli import main
from aeroharvest.results import Result

#: Every status the analyses can produce, with the exit code of its class (issues 9 and 16).
EVERY_STATUS = {
    "flutter": 0,
    "stable": 3,
    "unstable-at-start": 3,
    "computed": 0,
    "completed": 0,
    "non-finite": 4,
    "out-of-bounds": 4,
    "max-steps": 4,
    "step-too-small": 4,
    "limit-cycle": 0,
    "decaying": 3,
    "unbounded": 3,
    "not-settled": 4,
    "not-converged": 4,
    "found": 0,
    "not-found": 3,
    "fired-at-start": 3,
    "runs-failed": 4,
    "error": 4,
    # branches of cycles
    "reached": 0,
    "reached-bifurcation": 0,
    "max-points": 4,
    "diverged": 3,
    "returned-to-equilibrium": 3,
    "edge-of-range": 3,
    "unreachable": 3,
    "inaccurate": 4,  # a point failed its own accuracy check (issue 17)
    "unstable": 3,  # a frequency response above the flutter speed
    # boundaries and marches
    "traced": 0,
    "incomplete": 3,
    "swept": 0,
    # a branch, march, boundary or search stopped by a signal (issue 18)
    "interrupted": 4,
    # the load of largest harvested power (issue 20)
    "at-bound": 3,
    "no-power": 3,
    "not-established": 4,
}

#: Every result class, with the enumeration its status belongs to.
RESULTS = {
    ah.LinearFlutter: status.FlutterStatus,
    ah.EigenvalueSweep: status.EigenvalueStatus,
    ah.FrequencyResponse: status.FrequencyResponseStatus,
    ah.TimeHistory: status.RunStatus,
    ah.LimitCycle: status.CycleStatus,
    ah.NonlinearFlutter: status.SearchStatus,
    ah.HopfPoint: status.HopfStatus,
    ah.CycleBranch: status.BranchStatus,
    ah.HopfBoundary: status.BoundaryStatus,
    ah.Hysteresis: status.MarchStatus,
    ah.LoadMatch: status.LoadStatus,
}


def test_the_table_lists_every_status_with_its_class():
    assert {name: status.exit_code(name) for name in EVERY_STATUS} == EVERY_STATUS
    assert set(status.STATUSES) == set(EVERY_STATUS)
    for row in status.STATUSES.values():
        assert row.code in status.CLASSES and row.meaning and row.analyses


def test_every_member_carries_its_class_meaning_and_string():
    for family in status.FAMILIES:
        for member in family:
            assert isinstance(member, str) and member == member.value
            assert member.code in status.CLASSES and member.meaning
            assert status.exit_code(member) == member.code == status.exit_code(member.value)
            assert json.dumps(member) == json.dumps(member.value)  # JSON reads the string
            assert member.success == (member.code == status.ANSWER)


def test_an_unknown_status_is_never_an_answer():
    assert status.exit_code("some-status-added-later") == status.NOT_ESTABLISHED == 4
    assert status.interrupted_exit_code(2) == 130 and status.interrupted_exit_code(15) == 143


def test_every_result_class_declares_its_family_and_follows_the_protocol():
    for cls, family in RESULTS.items():
        hints = typing.get_type_hints(cls)
        assert hints["status"] is family, cls
        names = {f.name for f in dataclasses.fields(cls)}
        assert {"status", "message"} <= names, cls
        for method in ("to_dict", "to_xarray"):
            assert callable(getattr(cls, method, None)), (cls, method)
        assert isinstance(getattr(cls, "success", None), property), cls


@pytest.fixture(scope="module")
def results():
    """One result of every analysis, answers and not."""
    case = ah.load_case("seed-quasi-steady")
    linear = ah.with_overrides(case, ["structure.delta=0"])
    short = ah.SearchSettings(tolerance=1e-2, t_end=200.0, start_speed=1.9, speed_step=0.1)
    return [
        ah.flutter(case),
        ah.flutter(case, ah.FlutterSettings(max_speed=1.5)),
        ah.eigenvalue_sweep(case, [0.5, 1.0]),
        ah.frequency_response(case, 1.0, [0.4, 0.6]),
        ah.simulate(case, speed=2.1, t_end=20.0),
        ah.limit_cycle(case, speed=2.1),
        ah.limit_cycle(linear, speed=1.5),
        ah.nonlinear_flutter_search(case, short),
        ah.hopf(case),
        ah.hopf(case, "harvester.kappa", speed=2.0, range=(1e-6, 1.1e-6)),
        ah.continue_cycles(case, stop=2.05, max_points=5),
        ah.hopf_boundary(case, "harvester.kappa", [2e-6, 8e-6]),
        ah.march(case, [2.05, 2.1], ah.MarchSettings(settle_time=300.0, window=50.0)),
        ah.optimum_load(case, 2.2, [1e7, 1e8, 1e9, 1e10], settings=ah.LoadSettings(tolerance=1e-2)),
        ah.optimum_load(case, 1.0, [1e7, 1e8, 1e9]),
    ]


def test_every_result_carries_a_member_of_its_family(results):
    for result in results:
        family = RESULTS[type(result)]
        assert isinstance(result.status, family), (type(result).__name__, result.status)
        assert isinstance(result, Result)
        assert result.success == (result.status.code == status.ANSWER)
        assert result.message and result.to_dict()["status"] == result.status
        dataset = result.to_xarray()
        assert dataset.attrs["analysis"], type(result).__name__
        assert dataset.attrs["status"] == str(result.status)
    assert {r.status for r in results} >= {"flutter", "stable", "decaying", "limit-cycle"}
    assert {r.status for r in results} >= {"found", "no-power"}


def test_a_parameter_is_named_value_beside_the_parameter(results):
    point = next(r for r in results if isinstance(r, ah.HopfPoint) and r.parameter != "speed")
    data = point.to_dict()
    assert data["value"] == point.value and data["speed"] == 2.0 and "hopf_speed" not in data
    speed = next(r for r in results if isinstance(r, ah.HopfPoint) and r.parameter == "speed")
    assert speed.to_dict()["value"] == speed.to_dict()["speed"] == speed.value
    branch = next(r for r in results if isinstance(r, ah.CycleBranch)).to_dict()
    assert all(p["value"] == p["speed"] for p in branch["points"])
    boundary = next(r for r in results if isinstance(r, ah.HopfBoundary)).to_dict()
    assert all(
        np.isfinite(p["hopf_value"]) and p["speed"] == p["hopf_value"] for p in boundary["points"]
    )


def run(*args):
    return CliRunner().invoke(main, list(args))


@pytest.mark.parametrize(
    "args,code,expected",
    [
        (["flutter", "seed-quasi-steady", "--json"], 0, "flutter"),
        (["flutter", "seed-quasi-steady", "--max-speed", "1.5", "--json"], 3, "stable"),
        (
            ["lco", "seed-quasi-steady", "--speed", "1.5", "--set", "structure.delta=0", "--json"],
            3,
            "decaying",
        ),
        (
            [
                "search",
                "seed-quasi-steady",
                "--t-end",
                "300",
                "--max-speed",
                "1.5",
                "--json",
            ],
            3,
            "not-found",
        ),
        # t_end = 10 is shorter than two plunge periods: no run gave the criterion
        (
            [
                "search",
                "seed-quasi-steady",
                "--t-end",
                "10",
                "--step",
                "0.5",
                "--max-speed",
                "3",
                "--json",
            ],
            4,
            "runs-failed",
        ),
    ],
)
def test_the_command_line_exits_with_the_class_of_its_status(args, code, expected):
    result = run(*args)
    assert result.exit_code == code, result.output
    assert json.loads(result.stdout)["status"] == expected  # the JSON is printed all the same


def test_a_run_that_fails_numerically_exits_4_with_its_summary_on_stdout():
    # lam = 1e-6: RK4 at dt = 0.02 is unstable on the fast electrical pole (issue 9, section 1):
    # refused before it runs, with the largest stable step
    result = run(
        "simulate", "seed-quasi-steady", "--speed", "2.1", "--t-end", "10", "--set",
        "harvester.lam=1e-6",
    )  # fmt: skip
    assert result.exit_code == 2
    assert "stability region" in result.output and "not physics" in result.output
    # a run that does blow up (strong softening, no bound) ends non-finite: exit 4
    result = run(
        "simulate", "seed-quasi-steady", "--speed", "0.5", "--t-end", "100", "--dt", "0.5",
        "--set", "structure.delta=-1e6",
    )  # fmt: skip
    assert result.exit_code == 4
    assert result.stdout.startswith("status: ")
    completed = run("simulate", "seed-quasi-steady", "--speed", "2.1", "--t-end", "10")
    assert completed.exit_code == 0
    # the summary is on stdout without --out, and says the status once
    lines = completed.stdout.splitlines()
    assert lines[0] == "status: completed" and lines[1].startswith("samples: 501 to t = 10")
    assert lines[2].startswith("final state: h = ")


def test_status_lines_do_not_repeat_themselves():
    result = run("flutter", "seed-quasi-steady")
    assert "status:            flutter (Hopf point) found" in result.stdout
    assert "flutter: flutter" not in result.stdout


def test_the_help_documents_the_exit_codes():
    text = run("--help").stdout
    for name in EVERY_STATUS:
        assert name in text
    for line in ("0  the answer", "3  it ran: there is no answer", "4  it ran, but no answer"):
        assert line in text
    assert "2  a mistake in the input" in text and "130, 143" in text
