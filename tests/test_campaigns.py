"""Campaigns (issue 9): generated case files and command lines, kills of running sweeps, a Dask worker
killed mid-sweep, determinism across workers and batch sizes.

Every generated input either runs (exit 0, 3 or 4 by its status) or is refused with exit code 2 and
one line on stderr; never a traceback, a hang or a partial output. Each kind of input is run once
on its own against cheap defaults (``test_every_kind_*``, deterministic) and hypothesis combines
them (``test_generated_*``).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import psutil
import pytest
import xarray as xr
from click.testing import CliRunner
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from aeroharvest import load_case, to_toml
from aeroharvest.cli import main
from aeroharvest.sweeps import sweep

#: Longest a single generated command may take before it counts as a hang.
HANG = 60


@contextlib.contextmanager
def no_hang(seconds: int = HANG):
    def expired(_number, _frame):
        raise TimeoutError(f"no answer after {seconds} s")

    previous = signal.signal(signal.SIGALRM, expired)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def note_event(text: str) -> None:
    """Count outcomes in hypothesis's statistics (``--hypothesis-show-statistics``)."""
    from hypothesis.control import currently_in_test_context

    if currently_in_test_context():
        event(text)


def leftovers(folder: Path) -> list[str]:
    """Partial outputs: temporary files, locks, unfinished stores."""
    return sorted(
        str(p.relative_to(folder))
        for p in folder.rglob("*")
        if p.name.endswith((".part", ".lock")) or p.name.endswith(".partial")
    )


def snapshot(folder: Path) -> dict[str, tuple[int, int]]:
    """Every path under ``folder`` with its size and modification time (a file touched changes
    one of them)."""
    out = {}
    for path in folder.rglob("*"):
        info = path.lstat()
        out[str(path.relative_to(folder))] = (info.st_size, info.st_mtime_ns)
    return out


def check_outcome(result, folder: Path, before: dict[str, tuple[int, int]]) -> None:
    """The contract every input is held to."""
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        import traceback

        raise AssertionError("traceback:\n" + "".join(traceback.format_exception(*result.exc_info)))
    assert result.exit_code in (0, 2, 3, 4), (result.exit_code, result.output)
    assert not leftovers(folder), leftovers(folder)
    if result.exit_code == 2:
        lines = result.stderr.splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
        assert result.stdout == "", result.stdout
        now = snapshot(folder)
        assert now.keys() <= before.keys(), f"a refused command wrote {sorted(now - before.keys())}"
        touched = sorted(k for k in now if now[k] != before[k] and not (folder / k).is_dir())
        assert not touched, f"a refused command touched {touched}"
    elif result.exit_code == 4 and not result.stdout:  # a numerical failure, said in one line
        lines = result.stderr.splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: numerical failure"), result.stderr
    else:
        assert result.stdout.strip(), "a command that ran printed nothing"


# --- case files ---------------------------------------------------------------------------------

BASE = json.loads(json.dumps(load_case("seed-quasi-steady").to_dict()))
BASE.pop("reading")


def toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {toml_value(v)}" for k, v in value.items()) + "}"
    if isinstance(value, Raw):
        return value.text
    raise TypeError(value)


class Raw:
    """TOML text written as it is (a datetime, say)."""

    def __init__(self, text: str):
        self.text = text


def toml_document(table: dict) -> str:
    lines = []
    for key, value in table.items():
        if not isinstance(value, dict):
            lines.append(f"{key} = {toml_value(value)}")
    for key, value in table.items():
        if isinstance(value, dict):
            lines.append(f"[{key}]")
            lines += [f"{k} = {toml_value(v)}" for k, v in value.items()]
    return "\n".join(lines) + "\n"


#: Values put in place of a case key: each a kind of input.
VALUE_KINDS = {
    "finite float": st.floats(-1e6, 1e6, allow_nan=False),
    "tiny or huge float": st.sampled_from([1e-300, -1e-300, 1e300, -1e300, 5e-324]),
    "nan": st.just(float("nan")),
    "infinity": st.sampled_from([float("inf"), float("-inf")]),
    "zero": st.sampled_from([0.0, -0.0, 0]),
    "integer": st.integers(-(10**6), 10**6),
    "integer beyond floats": st.just(10**400),
    "boolean": st.booleans(),
    "string": st.text(max_size=8),
    "array": st.lists(st.floats(allow_nan=False), max_size=3),
    "inline table": st.just({"x": 1.0}),
    "datetime": st.just(Raw("1979-05-27T07:32:00Z")),
}

SECTIONS = ("structure", "aero", "harvester", "initial")


def mutate_section(draw, table: dict, section: str, mutation: str, kinds: list[str]) -> None:
    """Apply to ``section`` of ``table`` a ``mutation`` of its keys or of the section itself
    (a value's kind is added to ``kinds``); a mutation that needs keys the section lacks is none."""
    keys = list(table.get(section, {})) if isinstance(table.get(section), dict) else []
    if mutation == "value" and keys:
        kind = draw(st.sampled_from(sorted(VALUE_KINDS)))
        kinds.append(f"value: {kind}")
        table[section][draw(st.sampled_from(keys))] = draw(VALUE_KINDS[kind])
    elif mutation == "drop key" and keys:
        del table[section][draw(st.sampled_from(keys))]
    elif mutation == "unknown key" and isinstance(table.get(section), dict):
        table[section]["bogus_key"] = 1.0
    elif mutation == "drop section":
        table.pop(section, None)
    elif mutation == "section not a table":
        table[section] = draw(st.sampled_from([1.0, "text", [1, 2]]))


def mutate_case(draw, table: dict, mutation: str) -> None:
    """Apply to ``table`` a ``mutation`` of what a case means: an unknown section, a model
    switch, a state the case lacks, a name, Wagner coefficients on a quasi-steady model."""
    if mutation == "unknown section":
        table["wing"] = {"span": 1.0}
    elif mutation == "model switch" and isinstance(table.get("aero"), dict):
        table["aero"]["model"] = draw(st.sampled_from(["unsteady", "wagner", ""]))
    elif mutation == "state the case lacks":
        table.setdefault("initial", {})
        if isinstance(table["initial"], dict):
            table["initial"][draw(st.sampled_from(["x1", "x2", "v"]))] = 0.1
        table.pop("harvester", None)
    elif mutation == "name not a string":
        table["name"] = draw(st.sampled_from([1, True, [1]]))
    elif mutation == "name of any text":  # quotes, backslashes, control characters
        table["name"] = draw(st.text(max_size=12))
    elif mutation == "wagner on quasi-steady" and isinstance(table.get("aero"), dict):
        table["aero"]["wagner_A1"] = 0.2


def damage_bytes(draw, text: bytes, damage: str | None) -> bytes:
    """``text`` with a ``damage`` done to its bytes (``None``: none)."""
    if damage == "truncated":
        text = text[: draw(st.integers(0, len(text) - 1))]
    elif damage == "non-UTF-8 bytes":
        at = draw(st.integers(0, len(text)))
        text = (
            text[:at]
            + draw(st.sampled_from([b"\xff", b"\xe9", b"\xc3\x28", b"\x80\x80"]))
            + text[at:]
        )
    elif damage == "deep nesting":
        depth = draw(st.sampled_from([100, 10_000, 100_000]))
        text += b"[initial]\nh = " + b"[" * depth + b"]" * depth + b"\n"
    elif damage == "empty":
        text = b""
    elif damage == "garbage text":
        text = draw(st.text(max_size=40)).encode()
    elif damage == "duplicate key":
        text += b'name = "again"\n'
    elif damage == "byte order mark":
        text = b"\xef\xbb\xbf" + text
    elif damage == "NUL byte":
        text = text.replace(b"\n", b"\n\x00", 1)
    return text


@st.composite
def case_documents(draw):
    """A case file as bytes, and the kinds of mutation in it."""
    table = json.loads(json.dumps(BASE))
    kinds = []
    for _ in range(draw(st.sampled_from([0, 0, 1, 1, 1, 2, 3]))):
        mutation = draw(
            st.sampled_from(
                [
                    "value",
                    "drop key",
                    "unknown key",
                    "drop section",
                    "section not a table",
                    "unknown section",
                    "model switch",
                    "state the case lacks",
                    "name not a string",
                    "name of any text",
                    "wagner on quasi-steady",
                ]
            )
        )
        kinds.append(mutation)
        section = draw(
            st.sampled_from(
                [s for s in SECTIONS if isinstance(table.get(s), dict)] or ["structure"]
            )
        )
        mutate_section(draw, table, section, mutation, kinds)
        mutate_case(draw, table, mutation)
    text = toml_document(table).encode()
    damage = draw(
        st.sampled_from(
            [None] * 6
            + ["truncated", "non-UTF-8 bytes", "deep nesting", "empty", "garbage text",
               "duplicate key", "byte order mark", "NUL byte"]
        )
    )  # fmt: skip
    text = damage_bytes(draw, text, damage)
    if damage:
        kinds.append(damage)
    return text, kinds


CASE_FILE_KINDS = 11 + len(VALUE_KINDS) + 8  # mutations, value kinds, damages (reported)


#: Every command that takes a case, with cheap settings: a generated case file that loads runs in
#: each (the new commands first in the list).
CASE_COMMANDS = {
    "hopf": [],
    "branch": ["--to", "2.1", "--max-points", "15"],
    "boundary": ["--param", "harvester.kappa=2e-6:8e-6", "--points", "3"],
    "march": ["--speeds", "1.9:2.2:3", "--settle", "60", "--window", "20", "--dt", "0.05"],
    "flutter": [],
    "lco": ["--speed", "2.1", "--method", "rk4", "--dt", "0.05", "--max-time", "300"],
    "search": ["--t-end", "10", "--step", "0.5", "--max-speed", "3", "--method", "rk4"],
}


def _statuses(command: str) -> set[str]:
    from aeroharvest.status import FAMILIES

    return {m.value for family, names in FAMILIES.items() if command in names for m in family}


CASE_COMMAND_STATUSES = {command: _statuses(command) for command in CASE_COMMANDS}


def run_case_file(folder: Path, data: bytes, command: str = "flutter") -> None:
    path = folder / "case.toml"
    path.write_bytes(data)
    before = snapshot(folder)
    with no_hang():
        shown = CliRunner().invoke(main, ["show", str(path), "--toml"])
    check_outcome(shown, folder, before)
    note_event(f"show exit {shown.exit_code}")
    if shown.exit_code == 0:
        # what loads, runs; and it is written back as a case file that loads to the same case
        assert load_case(path) == load_case(_write(folder / "again.toml", shown.stdout))
        before = snapshot(folder)
        args = CASE_COMMANDS[command]
        with no_hang():
            result = CliRunner().invoke(main, [command, str(path), *args, "--json"])
        check_outcome(result, folder, before)
        note_event(f"case file, {command} exit {result.exit_code}")
        if result.exit_code in (0, 3, 4) and result.stdout:
            status = json.loads(result.stdout)["status"]
            assert status in CASE_COMMAND_STATUSES[command], (command, status)


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


@settings(
    max_examples=300,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(document=case_documents(), command=st.sampled_from(sorted(CASE_COMMANDS)))
def test_generated_case_files_run_or_are_refused_in_one_line(tmp_path, document, command):
    data, _kinds = document
    folder = tmp_path / "case"
    folder.mkdir(exist_ok=True)
    for child in folder.iterdir():
        child.unlink()
    run_case_file(folder, data, command)


@pytest.mark.parametrize("command", sorted(CASE_COMMANDS))
def test_a_case_file_runs_in_every_command(tmp_path, command):
    run_case_file(tmp_path, toml_document(json.loads(json.dumps(BASE))).encode(), command)


@pytest.mark.parametrize("kind", sorted(VALUE_KINDS))
@pytest.mark.parametrize(
    "key", ["structure.beta", "aero.mu", "harvester.lam", "initial.h", "aero.model"]
)
def test_every_kind_of_value_in_a_case_file(tmp_path, key, kind):
    from hypothesis import find

    section, name = key.split(".")
    value = find(VALUE_KINDS[kind], lambda v: True)
    table = json.loads(json.dumps(BASE))
    table[section][name] = value
    run_case_file(tmp_path, toml_document(table).encode())


# --- command lines ------------------------------------------------------------------------------

PRESET = "seed-quasi-steady"


def case_kinds(folder: Path, make: bool) -> dict[str, str]:
    """The CASE argument: each a kind of input."""
    if make:
        (folder / "good.toml").write_text(to_toml(load_case("seed-unsteady")))
        (folder / "latin1.toml").write_bytes(b'name = "\xe9"\n')
        (folder / "deep.toml").write_text("x = " + "[" * 100_000 + "]" * 100_000)
        (folder / "a-dir").mkdir(exist_ok=True)
        if not (folder / "pipe.toml").exists():
            os.mkfifo(folder / "pipe.toml")
    return {
        "preset": PRESET,
        "unsteady preset": "seed-unsteady",
        "published preset": "lee-price-wong-1999",
        "case file": str(folder / "good.toml"),
        "unknown name": "no-such-case",
        "empty name": "",
        "directory": str(folder / "a-dir"),
        "non-UTF-8 file": str(folder / "latin1.toml"),
        "deeply nested file": str(folder / "deep.toml"),
        "FIFO": str(folder / "pipe.toml"),
        "NUL in name": "a\x00b",
    }


SETS = {
    "none": [],
    "valid": ["--set", "harvester.kappa=8e-6"],
    "model switch": ["--set", "aero.model=unsteady"],
    "unknown section": ["--set", "wing.span=1"],
    "unknown key": ["--set", "harvester.kapa=1"],
    "no dot": ["--set", "kappa=1"],
    "no equals sign": ["--set", "harvester.kappa"],
    "string value": ["--set", "structure.beta=big"],
    "nan value": ["--set", "structure.beta=nan"],
    "negative value": ["--set", "harvester.lam=-1"],
    "huge value": ["--set", "structure.beta=1e400"],
    "array value": ["--set", "structure.beta=[1, 2]"],
    "nested value": ["--set", "structure.beta=" + "[" * 5000],
    "more TOML": ["--set", "structure.beta=1\nother = 2"],
    "empty value": ["--set", "structure.beta="],
    "harvester with --no-harvester": ["--no-harvester", "--set", "harvester.eta=1e-9"],
    # (no stiff valid case, e.g. harvester.lam=1e-6: DOP853 on it takes hours; see the report)
    "no harvester": ["--no-harvester"],
    "given twice": ["--set", "structure.delta=1", "--set", "structure.delta=2"],
}

#: The parameter of a Hopf point or a branch.
PARAMS = {"speed": None, "kappa": "harvester.kappa", "cubic": "structure.beta", "initial condition":
          "initial.h", "unknown": "harvester.kapa", "not numeric": "aero.model", "empty": "",
          "section": "harvester"}  # fmt: skip
#: A search range LOW:HIGH.
RANGES = {"omitted": None, "valid": "1:3", "reversed": "3:1", "nan": "nan:2", "one value": "2",
          "words": "a:b", "negative": "-1:2", "huge": "0:1e308", "empty": ""}  # fmt: skip

BAD_NUMBERS = {"zero": "0", "negative": "-1", "nan": "nan", "infinity": "inf", "huge": "1e308",
               "not a number": "abc", "empty": ""}  # fmt: skip


def numbers(valid: dict[str, str], drop: tuple[str, ...] = ()) -> dict[str, str | None]:
    choices = {f"valid {k}": v for k, v in valid.items()}
    choices.update({k: v for k, v in BAD_NUMBERS.items() if k not in drop})
    return choices


def outputs(folder: Path, suffix: str) -> dict[str, str | None]:
    return {
        "none": None,
        "new file": str(folder / f"out{suffix}"),
        "new folder": str(folder / "sub" / f"out{suffix}"),
        "wrong suffix": str(folder / "out.txt"),
        "directory": str(folder / "a-dir"),
        "unwritable": f"/proc/out{suffix}",
        "unrelated file": str(folder / "unrelated.dat"),
        "the case file": str(folder / "good.toml"),
        "under a file": str(folder / "unrelated.dat" / f"out{suffix}"),
    }


def command_slots(folder: Path, make: bool = True) -> dict[str, list[tuple[str, dict, str]]]:
    """Per command: (option, {kind: value or None for omitted}, baseline kind); with ``make``, the
    files the kinds name are made in ``folder``."""
    cases = case_kinds(folder, make)
    if make:
        (folder / "unrelated.dat").write_text("not ours")
    common = [("CASE", cases, "preset"), ("--set", SETS, "none")]
    return {
        "show": common + [("--toml", {"no": None, "yes": ""}, "no")],
        "flutter": common
        + [
            ("--max-speed", numbers({"default": None, "small": "1.5", "large": "50"}), "valid small"),
            ("--json", {"no": None, "yes": ""}, "yes"),
        ],
        "eigenvalues": common
        + [
            ("--speeds", {"range": "0.1:2:5", "list": "1,2", "nan": "nan,1", "negative": "-1:2:3",
                          "count 0": "1:2:0", "no count": "1:2", "10^9 speeds": "0:1:1000000000",
                          "words": "a:b:c"}, "range"),
            ("--out", outputs(folder, ".nc"), "none"),
            ("--json", {"no": None, "yes": ""}, "yes"),
        ],
        "simulate": common
        + [
            ("--speed", numbers({"0": "0", "flutter": "2.1", "omitted": None}), "valid flutter"),
            ("--t-end", numbers({"short": "2", "10": "10", "10^8": "1e8"}), "valid short"),
            ("--method", {"rk4": "rk4", "rkf45": "rkf45", "dop853": "dop853", "unknown": "euler"}, "rk4"),
            ("--dt", numbers({"default": None, "0.01": "0.01", "not dividing": "0.3"}), "valid default"),
            ("--rtol", numbers({"default": None, "loose": "1e-6"}), "valid default"),
            ("--save-every", numbers({"default": None, "5": "5"}), "valid default"),
            ("--out", outputs(folder, ".csv"), "none"),
        ],
        "lco": common
        + [
            ("--speed", numbers({"decaying": "1.5", "cycle": "2.1"}), "valid decaying"),
            ("--method", {"rk4": "rk4", "rkf45": "rkf45", "unknown": "euler"}, "rk4"),
            ("--dt", numbers({"0.05": "0.05", "default": None}), "valid 0.05"),
            ("--max-time", numbers({"500": "500", "600": "600"}), "valid 500"),
            ("--out", outputs(folder, ".nc"), "none"),
            ("--json", {"no": None, "yes": ""}, "yes"),
        ],
        "search": common
        + [
            ("--tol", numbers({"default": None, "loose": "0.05"}), "valid default"),
            ("--t-end", numbers({"10": "10", "20": "20"}), "valid 10"),
            ("--signal", {"h": "h", "alpha": "alpha", "v": "v", "unknown": "q"}, "h"),
            ("--start", numbers({"1": "1", "2": "2"}), "valid 1"),
            ("--step", numbers({"0.5": "0.5", "1": "1"}), "valid 0.5"),
            ("--max-speed", numbers({"3": "3", "below start": "0.5"}), "valid 3"),
            ("--speed-tol", numbers({"1e-3": "1e-3"}), "valid 1e-3"),
            ("--method", {"rk4": "rk4", "rkf45": "rkf45", "unknown": "euler"}, "rk4"),
            ("--json", {"no": None, "yes": ""}, "yes"),
        ],
        # the commands added with the bifurcation analyses (issue 18: the new ones first)
        "hopf": common
        + [
            ("--param", PARAMS, "speed"),
            ("--speed", numbers({"omitted": None, "2": "2", "zero": "0"}), "valid omitted"),
            ("--range", RANGES, "omitted"),
            ("--json", {"no": None, "yes": ""}, "yes"),
        ],
        "branch": common
        + [
            ("--param", PARAMS, "speed"),
            ("--speed", numbers({"omitted": None, "2": "2"}), "valid omitted"),
            ("--to", numbers({"2.1": "2.1", "below the Hopf point": "1.5", "far": "50"}), "valid 2.1"),
            ("--at", {"none": None, "inside": "2.06", "outside": "5", "duplicate": "2.06,2.06",
                      "nan": "nan", "words": "a,b", "empty": "", "many": ",".join(["2.05"] * 1000)}, "none"),
            ("--max-points", numbers({"15": "15", "default": None}), "valid 15"),
            ("--from-lco", numbers({"none": None, "cycle": "2.1", "decaying": "1.5"}), "valid none"),
            ("--hopf-range", RANGES, "omitted"),
            ("--out", outputs(folder, ".nc"), "none"),
            ("--json", {"no": None, "yes": ""}, "yes"),
        ],
        "boundary": common
        + [
            ("--param", {"kappa": "harvester.kappa=2e-6:8e-6", "reversed": "harvester.kappa=8e-6:2e-6",
                         "cubic": "structure.beta=0:2", "speed": "speed=1:3", "no range": "harvester.kappa",
                         "initial condition": "initial.h=0:1", "unknown": "harvester.kapa=1:2",
                         "not numeric": "aero.model=1:2", "nan": "harvester.kappa=nan:1e-6",
                         "one value": "harvester.kappa=2e-6:2e-6", "empty": ""}, "kappa"),
            ("--points", numbers({"3": "3", "1": "1", "10^8": "100000000"}), "valid 3"),
            ("--folds", {"no": None, "yes": ""}, "no"),
            ("--out", outputs(folder, ".nc"), "none"),
            ("--json", {"no": None, "yes": ""}, "yes"),
        ],
        "march": common
        + [
            ("--speeds", {"range": "1.9:2.2:3", "one": "2:2:1", "reversed": "2.2:1.9:3",
                          "10^8 speeds": "1:3:100000000", "nan": "nan:2:3", "words": "a:b:c",
                          "no count": "1.9:2.2", "count 0": "1.9:2.2:0", "negative": "-1:2:3"}, "range"),
            ("--settle", numbers({"60": "60", "10^9": "1e9"}), "valid 60"),
            ("--window", numbers({"20": "20", "longer than settle": "500"}), "valid 20"),
            ("--dt", numbers({"0.05": "0.05", "default": None}), "valid 0.05"),
            ("--out", outputs(folder, ".nc"), "none"),
            ("--json", {"no": None, "yes": ""}, "yes"),
        ],
        "sweep": common
        + [
            ("--vary", {"range": "harvester.kappa=2e-6:8e-6:3", "list": "harvester.lam=1e8,1e9",
                        "speeds": "speed=1.8,2.2", "duplicate": "harvester.kappa=1e-6,1e-6",
                        "negative": "harvester.kappa=-1e-6:1e-6:3", "nan": "harvester.kappa=nan,1e-6",
                        "10^9 points": "harvester.kappa=1e-6:2e-6:1000000000", "unknown key":
                        "harvester.kapa=1,2", "not numeric": "aero.model=1,2", "no equals": "harvester.kappa",
                        "bad range": "harvester.kappa=1:2", "empty": "harvester.kappa=",
                        "omitted": None}, "range"),
            ("--quantity", {"flutter": "flutter", "response": "response", "search": "search",
                            "lco": "lco", "unknown": "power"}, "flutter"),
            ("--setting", {"none": None, "valid": "max_speed=50", "unknown": "bogus=1",
                           "bad value": "max_speed=-1", "no equals": "max_speed"}, "none"),
            ("--log", {"none": None, "varied": "harvester.kappa", "not varied": "aero.mu"}, "none"),
            ("--out", {k: v for k, v in outputs(folder, ".nc").items() if k != "none"} | {"omitted": None}, "new file"),
            ("--workers", numbers({"1": "1"}), "valid 1"),
            ("--batch-size", numbers({"default": None, "1": "1"}), "valid default"),
            ("--scheduler", {"none": None, "no port": "nonsense", "bad port": "tcp://host:x"}, "none"),
            ("--force", {"no": None, "yes": ""}, "no"),
        ],
        "plot": [
            ("FILE", plot_inputs(folder, make), "time-history CSV"),
            ("--out", {k: v for k, v in outputs(folder, ".png").items() if k != "wrong suffix"}
             | {"unknown format": str(folder / "out.xyz")}, "none"),
            ("--force", {"no": None, "yes": ""}, "no"),
        ],
        "reproduce": [
            ("--workers", {k: v for k, v in BAD_NUMBERS.items() if k not in ("huge",)}, "zero"),
            ("--out", {"none": None, "a file": str(folder / "unrelated.dat")}, "none"),
        ],
        "presets": [],
    }  # fmt: skip


def plot_inputs(folder: Path, make: bool) -> dict[str, str]:
    csv = folder / "history.csv"
    if make and not csv.exists():
        runner = CliRunner()
        runner.invoke(
            main, ["simulate", PRESET, "--speed", "2.1", "--t-end", "2", "--out", str(csv)]
        )
        runner.invoke(
            main, ["eigenvalues", PRESET, "--speeds", "0.5:2:4", "--out", str(folder / "modes.nc")]
        )
        runner.invoke(
            main,
            [
                "sweep",
                PRESET,
                "--vary",
                "harvester.kappa=2e-6:8e-6:3",
                "--vary",
                "harvester.lam=1e8,1e9",
                "--workers",
                "1",
                "--out",
                str(folder / "sweep.nc"),
            ],
        )
        xr.Dataset({"a": ("t", [1.0])}).to_netcdf(folder / "foreign.nc")
        (folder / "garbage.nc").write_bytes(b"\x89HDF\r\n\x1a\nrest is garbage")
        (folder / "empty.csv").write_text("")
    return {
        "time-history CSV": str(csv),
        "modes": str(folder / "modes.nc"),
        "2-D sweep": str(folder / "sweep.nc"),
        "foreign NetCDF": str(folder / "foreign.nc"),
        "garbage NetCDF": str(folder / "garbage.nc"),
        "empty CSV": str(folder / "empty.csv"),
        "missing": str(folder / "missing.nc"),
        "directory": str(folder / "a-dir"),
    }  # fmt: skip


JUNK = {"none": [], "unknown option": ["--bogus"], "extra argument": ["extra"], "help": ["--help"]}


def build(command: str, slots, chosen: dict[str, str], junk: str) -> list[str]:
    args = [command]
    for option, choices, _ in slots:
        value = choices[chosen[option]]
        if option in ("CASE", "FILE"):
            args.append(value)
        elif option == "--set":
            args += value
        elif value is None:
            continue
        elif value == "" and option in ("--json", "--toml", "--force", "--folds"):
            args.append(option)
        else:
            args += [option, value]
    if command == "sweep":  # cheap settings for the costly quantities (random ones come first)
        quantity = chosen.get("--quantity")
        extra = {"lco": ["max_time=500", "method=rk4", "dt=0.05"], "response": ["t_end=20", "window=10"],
                 "search": ["t_end=10", "speed_step=0.5", "max_speed=3"]}.get(quantity, [])  # fmt: skip
        for item in extra:
            if not any(a.startswith(item.split("=")[0] + "=") for a in args):
                args += ["--setting", item]
    return args + JUNK[junk]


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cli")
    return folder, command_slots(folder)


def run_command(folder: Path, args: list[str]) -> None:
    # outputs of the last run (plot's default figure beside its input too: it replaces a figure
    # it drew, as every command replaces its own kind of result)
    for path in list(folder.rglob("out*")) + list(folder.glob("*.png")) + [folder / "sub"]:
        if path.is_file():
            path.unlink()
    unrelated = folder / "unrelated.dat"
    if unrelated.exists() and unrelated.read_bytes() != b"not ours":  # overwritten with --force
        unrelated.write_text("not ours")
    good = folder / "good.toml"
    if good.exists() and not good.read_bytes().startswith(b"name"):
        good.write_text(to_toml(load_case("seed-unsteady")))
    before = snapshot(folder)
    started = time.monotonic()
    with no_hang():
        result = CliRunner().invoke(main, args)
    check_outcome(result, folder, before)
    if "--force" not in args:  # whatever the outcome, only a command's new outputs are written
        now = snapshot(folder)
        touched = sorted(
            k for k in before if k in now and now[k] != before[k] and (folder / k).is_file()
        )
        assert not touched, f"{args[0]} overwrote {touched} without --force"
    note_event(f"{args[0]} exit {result.exit_code}")
    assert time.monotonic() - started < HANG


def every_kind(folder: Path) -> list[tuple[str, str, str]]:
    slots = command_slots(folder, make=False)
    return (
        [
            (command, option, kind)
            for command, rows in slots.items()
            for option, choices, _ in rows
            for kind in choices
        ]
        + [("flutter", "junk", kind) for kind in JUNK]
        + [("presets", "junk", kind) for kind in JUNK]
    )


KINDS = every_kind(Path("/nonexistent"))  # names only: the values are made in the workspace


@pytest.mark.parametrize("command,option,kind", KINDS, ids=[" ".join(k) for k in KINDS])
def test_every_kind_of_command_line_input(workspace, command, option, kind):
    folder, slots = workspace
    chosen = {opt: base for opt, _, base in slots[command]}
    junk = "none"
    if option == "junk":
        junk = kind
    else:
        chosen[option] = kind
    run_command(folder, build(command, slots[command], chosen, junk))


#: The commands added with the bifurcation analyses, fuzzed on their own first (issue 18).
NEW_COMMANDS = ("hopf", "branch", "boundary", "march")


@st.composite
def command_lines(draw, slots, commands=None):
    command = draw(st.sampled_from(sorted(commands or slots)))
    chosen = {  # each option at its cheap default half of the time: more of them run
        option: draw(st.one_of(st.just(base), st.sampled_from(sorted(choices))))
        for option, choices, base in slots[command]
    }
    if command == "reproduce" and chosen.get("--workers") is None:
        chosen["--workers"] = "zero"  # a reproduction that runs takes minutes: always a mistake
    junk = draw(st.sampled_from(sorted(JUNK)))
    return build(command, slots[command], chosen, junk)


def test_the_campaigns_cover_many_kinds_of_input():
    # reported in the pull request: distinct kinds of command-line and case-file input
    assert len(KINDS) >= 150
    assert CASE_FILE_KINDS >= 30


_SLOTS_FOLDER: dict[str, tuple] = {}


def generated_workspace(tmp_path_factory):
    if "w" not in _SLOTS_FOLDER:
        folder = tmp_path_factory.mktemp("generated")
        _SLOTS_FOLDER["w"] = (folder, command_slots(folder))
    return _SLOTS_FOLDER["w"]


@settings(
    max_examples=200,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(data=st.data())
def test_generated_command_lines_of_the_new_commands(tmp_path_factory, data):
    folder, slots = generated_workspace(tmp_path_factory)
    run_command(folder, data.draw(command_lines(slots, NEW_COMMANDS)))


@settings(
    max_examples=300,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(data=st.data())
def test_generated_command_lines_run_or_are_refused_in_one_line(tmp_path_factory, data):
    folder, slots = generated_workspace(tmp_path_factory)
    run_command(folder, data.draw(command_lines(slots)))


# --- kills of running sweeps --------------------------------------------------------------------

KILL_POINTS = 2000
KILL_ARGS = [
    sys.executable, "-m", "aeroharvest", "sweep", "seed-quasi-steady",
    "--vary", f"harvester.kappa=1e-6:1e-5:{KILL_POINTS}", "--quantity", "flutter",
    "--workers", "2", "--batch-size", "10",
]  # fmt: skip


def stored_points(partial: Path) -> list[int]:
    points = []
    for part in sorted(partial.glob("batch-*.nc")):
        with xr.open_dataset(part) as data:
            points += [int(p) for p in data["point"].values]
    return points


@pytest.mark.slow
def test_random_kills_of_a_sweep_lose_and_repeat_nothing(tmp_path):
    store = tmp_path / "kills.nc"
    partial = tmp_path / "kills.nc.partial"
    args = KILL_ARGS + ["--out", str(store)]
    rng = random.Random(20240901)
    kills = []
    stop_latency = []
    while len(kills) < 10:
        on_disk = stored_points(partial) if partial.exists() else []
        assert len(on_disk) == len(set(on_disk)), "a point stored twice"
        earlier = set(partial.glob("batch-*.nc"))
        proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        # killed after 1 to 6 new batches of this run and up to 20 ms more: on a fast machine a
        # batch of flutter points takes milliseconds, so a longer wait would finish the sweep
        # before the tenth kill (a CI run of 2026-12-21 did, with a wait of up to 200 ms)
        wanted = rng.randint(1, 6)
        deadline = time.monotonic() + 120
        while (
            proc.poll() is None
            and time.monotonic() < deadline
            and len(set(partial.glob("batch-*.nc")) - earlier) < wanted
        ):
            time.sleep(0.005)
        time.sleep(rng.uniform(0.0, 0.02))
        if proc.poll() is not None:
            pytest.fail(f"the sweep ended before kill {len(kills) + 1}: {proc.communicate()[1]}")
        workers = psutil.Process(proc.pid).children(recursive=True)
        how = signal.SIGKILL if len(kills) % 2 == 0 else signal.SIGINT
        sent = time.monotonic()
        proc.send_signal(how)
        _, stderr = proc.communicate(timeout=60)
        if how == signal.SIGINT:
            stop_latency.append(time.monotonic() - sent)
            assert proc.returncode == 130 and "Traceback" not in stderr, stderr
        else:
            assert proc.returncode == -signal.SIGKILL
        alive = [w for w in workers if w.is_running() and w.status() != psutil.STATUS_ZOMBIE]
        deadline = time.monotonic() + 5
        while alive and time.monotonic() < deadline:
            time.sleep(0.05)
            alive = [w for w in alive if w.is_running() and w.status() != psutil.STATUS_ZOMBIE]
        assert not alive, f"workers left after {signal.Signals(how).name}"
        if "resuming" in stderr:  # each run computes exactly what the store lacks
            resumed = int(stderr.split("resuming ")[1].split(": ")[1].split(" of ")[0])
            assert resumed == len(on_disk), (resumed, len(on_disk))
        kills.append((signal.Signals(how).name, len(on_disk)))
    before_last = stored_points(partial)
    assert len(before_last) == len(set(before_last)) < KILL_POINTS
    final = subprocess.run(args, capture_output=True, text=True, timeout=300)
    assert final.returncode == 0, final.stderr
    assert f"{len(before_last)} of {KILL_POINTS} points already computed" in final.stderr
    assert f"computing the other {KILL_POINTS - len(before_last)}" in final.stderr
    uninterrupted = sweep(load_case("seed-quasi-steady"),
                          {"harvester.kappa": np.linspace(1e-6, 1e-5, KILL_POINTS)}, "flutter",
                          workers=1, progress=False)  # fmt: skip
    xr.testing.assert_identical(xr.load_dataset(store), uninterrupted)
    assert not partial.exists() and not (tmp_path / "kills.nc.lock").exists()
    assert max(stop_latency) < 5.0, stop_latency
    print(f"kills {kills}; stop after SIGINT {[round(t, 2) for t in stop_latency]} s")


# --- Dask ---------------------------------------------------------------------------------------


@pytest.mark.slow
def test_a_dask_worker_killed_mid_sweep_changes_nothing(seed_qs, tmp_path):
    distributed = pytest.importorskip("distributed")
    vary = {"harvester.kappa": np.linspace(1e-6, 1e-5, 2000)}
    local = sweep(seed_qs, vary, "flutter", workers=1, progress=False)
    killed = []
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        pids = client.run(os.getpid)

        def progress(done, total):
            if not killed and done >= 400:
                victim = sorted(pids.values())[0]
                os.kill(victim, signal.SIGKILL)
                killed.append(victim)

        remote = sweep(seed_qs, vary, "flutter", client=client, batch_size=20,
                       store=tmp_path / "dask.nc", progress=progress)  # fmt: skip
        assert killed, "no worker was killed"
        # the nanny replaced the killed worker; its tasks were run again elsewhere
        assert killed[0] not in client.run(os.getpid).values()
    xr.testing.assert_identical(remote, local)
    xr.testing.assert_identical(xr.load_dataset(tmp_path / "dask.nc"), local)


# --- determinism --------------------------------------------------------------------------------


def test_results_do_not_depend_on_workers_or_batch_sizes(seed_qs):
    vary = {"harvester.kappa": np.linspace(2e-6, 1e-5, 7), "harvester.lam": [1e8, 0.48e9, 2e9]}
    reference = sweep(seed_qs, vary, "flutter", workers=1, batch_size=21, progress=False)
    for workers, batch in ((1, 1), (2, 1), (2, 4), (2, 21)):
        again = sweep(seed_qs, vary, "flutter", workers=workers, batch_size=batch, progress=False)
        xr.testing.assert_identical(again, reference)
    response = {"speed": [1.8, 2.1, 2.3], "harvester.kappa": [3e-6, 7e-6]}
    options = {"t_end": 20.0, "window": 10.0}
    first = sweep(seed_qs, response, "response", settings=options, batch_size=6, progress=False)
    for batch in (1, 4):
        again = sweep(
            seed_qs, response, "response", settings=options, batch_size=batch, progress=False
        )
        xr.testing.assert_identical(again, first)
