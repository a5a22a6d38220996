"""Exit codes by status class: every status the code can produce is in the table, the CLI exits
with its class's code (JSON still printed), and the help says so."""

import ast
import json
from pathlib import Path

import pytest
from click.testing import CliRunner

import aeroharvest
from aeroharvest import status
from aeroharvest.cli import main

#: Every status the analyses can produce today, with the exit code of its class (issue 9).
EVERY_STATUS = {
    "flutter": 0,
    "stable": 3,
    "unstable-at-start": 3,
    "completed": 0,
    "non-finite": 4,
    "out-of-bounds": 4,
    "max-steps": 4,
    "step-too-small": 4,
    "limit-cycle": 0,
    "decaying": 3,
    "unbounded": 3,
    "not-settled": 4,
    "found": 0,
    "not-found": 3,
    "fired-at-start": 3,
    "runs-failed": 4,
    "error": 4,
    # branches of cycles
    "reached": 0,
    "max-points": 4,
    "diverged": 3,
    "returned-to-equilibrium": 3,
    # the numerics work
    "not-converged": 4,
    "numerically-unstable": 4,
}

SOURCE = Path(aeroharvest.__file__).parent


def _strings_for_status(value: ast.AST, position: int | None) -> list[str]:
    """String constants that ``value`` gives to ``status`` (directly, in a tuple, an if-else)."""
    if isinstance(value, ast.Constant) and isinstance(value.value, str) and position is None:
        return [value.value]
    if isinstance(value, ast.IfExp):
        return _strings_for_status(value.body, position) + _strings_for_status(
            value.orelse, position
        )
    if isinstance(value, ast.Tuple) and position is not None and position < len(value.elts):
        return _strings_for_status(value.elts[position], None)
    return []


def statuses_in_source() -> dict[str, str]:
    """Every literal the package's source sets as a status, with where it stands."""
    found: dict[str, str] = {}
    for path in sorted(SOURCE.rglob("*.py")):
        tree = ast.parse(path.read_text())
        where = str(path.relative_to(SOURCE))
        for node in ast.walk(tree):
            literals: list[str] = []
            if isinstance(node, ast.keyword) and node.arg == "status":
                literals = _strings_for_status(node.value, None)
            elif isinstance(node, ast.Dict):
                for key, value in zip(node.keys, node.values, strict=True):
                    if isinstance(key, ast.Constant) and key.value == "status":
                        literals += _strings_for_status(value, None)
            elif isinstance(node, ast.Assign):
                for target in node.targets:
                    if isinstance(target, ast.Name) and target.id == "status":
                        literals += _strings_for_status(node.value, None)
                    elif isinstance(target, ast.Tuple):
                        names = [getattr(e, "id", None) for e in target.elts]
                        if "status" in names:
                            literals += _strings_for_status(node.value, names.index("status"))
            elif (
                isinstance(node, ast.Return)
                and where.endswith("search.py")
                and isinstance(node.value, ast.Tuple)
                and len(node.value.elts) == 3
            ):  # search_steps returns (speed, status, message)
                literals = _strings_for_status(node.value, 1)
            for literal in literals:
                found.setdefault(literal, where)
    from aeroharvest.analysis.cycles.limit_cycle import STATUSES as CYCLE_STATUSES
    from aeroharvest.analysis.time.simulate import STATUS_NAMES

    for name in list(STATUS_NAMES.values()) + list(CYCLE_STATUSES):
        found.setdefault(name, "status tables")
    return found


def test_the_table_lists_every_status_with_its_class():
    assert {name: status.exit_code(name) for name in EVERY_STATUS} == EVERY_STATUS
    assert set(status.STATUSES) == set(EVERY_STATUS)
    for row in status.STATUSES.values():
        assert row.code in status.CLASSES and row.meaning and row.analyses


def test_every_status_the_code_can_produce_is_in_the_table():
    found = statuses_in_source()
    # the scan finds what it must (it would miss nothing silently)
    assert {"flutter", "stable", "unstable-at-start", "found", "not-found", "error"} <= set(found)
    assert {"limit-cycle", "decaying", "unbounded", "not-settled", "completed"} <= set(found)
    unknown = {name: where for name, where in found.items() if name not in status.STATUSES}
    assert not unknown, f"statuses without an exit code: {unknown}"


def test_an_unknown_status_is_never_an_answer():
    assert status.exit_code("some-status-added-later") == status.NOT_ESTABLISHED == 4
    assert status.interrupted_exit_code(2) == 130 and status.interrupted_exit_code(15) == 143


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
