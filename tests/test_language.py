"""Messages in the command line's language (issue 18, item 5): every hint a command prints names a
flag or a ``--setting`` the command takes, ``--setting`` reaches every field of a command's
settings, a sweep's summary counts every status, a march's table shows its runs' statuses, and the
browser check fails when it cannot run and is required to."""

import importlib.util
import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner

from aeroharvest import status as statuses
from aeroharvest.cli import main
from aeroharvest.cli.language import SETTINGS, Words, speak
from aeroharvest.cli.settings import setting_keys
from aeroharvest.cli.sweep import status_summary

ROOT = Path(__file__).resolve().parents[1]

#: Each command with ``--setting`` and the click name of its function.
COMMANDS = {
    "flutter": "flutter",
    "hopf": "hopf",
    "simulate": "simulate",
    "search": "search",
    "lco": "lco",
    "march": "march",
    "branch": "branch",
    "sweep": "sweep_command",
}


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def help_of(command: str) -> str:
    result = run(command, "--help")
    assert result.exit_code == 0, result.output
    return " ".join(result.output.split())


def setting_keys_in_help(command: str) -> set[str]:
    text = help_of(command)
    listed = text.split("--setting KEY=VALUE", 1)[1].split(":", 1)[1].split("(as", 1)[0]
    return {k.strip() for k in listed.split(",")}


def every_hint_and_meaning() -> list[str]:
    texts = []
    for family in vars(statuses).values():
        if isinstance(family, type) and issubclass(family, statuses.Status):
            for member in family:
                texts += [member.hint, member.meaning]
    return [t for t in texts if t]


@pytest.mark.parametrize("command", [c for c in COMMANDS if c != "sweep"])
def test_every_settings_field_is_one_setting_or_flag_away(command):
    keys = setting_keys_in_help(command)
    text = help_of(command)
    words = Words.of(COMMANDS[command])
    module, name = {
        "flutter": ("aeroharvest.analysis.linear.common", "FlutterSettings"),
        "hopf": ("aeroharvest.analysis.linear.common", "FlutterSettings"),
        "simulate": ("aeroharvest.integrators.settings", "IntegratorSettings"),
        "search": ("aeroharvest.analysis.time.search", "SearchSettings"),
        "lco": ("aeroharvest.analysis.cycles.common", "CycleSettings"),
        "march": ("aeroharvest.analysis.time.march", "MarchSettings"),
        "branch": ("aeroharvest.analysis.bifurcation.branch", "ContinuationSettings"),
    }[command]
    kind = getattr(importlib.import_module(module), name)
    prefix = SETTINGS[COMMANDS[command]][0]
    elsewhere = {"compare_theodorsen", "min_speed", "max_speed"} if command == "hopf" else set()
    for field in setting_keys(kind):
        if field in keys or field in elsewhere:  # hopf's speed range is --range
            continue
        # not a --setting key: it has a flag of its own, shown in the help
        flag = words.flag_of(field if field in words.flags else f"{prefix}.{field}")
        assert flag and flag.startswith("--") and flag in text, (command, field, flag)


@pytest.mark.parametrize("command", list(COMMANDS))
def test_every_hint_names_what_the_command_takes(command):
    words = Words.of(COMMANDS[command])
    text = help_of(command)
    keys = setting_keys_in_help(command) if "--setting KEY=VALUE" in text else set()
    if command == "sweep":
        keys = set(re.findall(r"\b([a-z_]+)\b", text.split("--setting", 1)[1]))
    for hint in every_hint_and_meaning():
        said = speak(hint, words)
        for prefix in SETTINGS.get(COMMANDS[command], ()):
            assert not re.search(rf"(?<![\w.]){prefix}\.[a-z_]+", said), (command, said)
        for key in re.findall(r"--setting ([a-z_]+)", said):
            assert key in keys, (command, key, said)
        for flag in re.findall(r"(--[a-z][a-z-]+)", said):
            assert flag == "--setting" or flag in text, (command, flag, said)


def test_a_limit_cycle_hint_names_the_flags_in_text_and_json():
    args = ("lco", "seed-quasi-steady", "--speed", "2.02", "--max-time", "500")
    text = run(*args)
    assert text.exit_code == 4, text.output
    assert "raise --max-time or loosen --setting settle_rtol" in text.output
    assert "lco." not in text.output
    document = json.loads(run(*args, "--json").stdout)
    assert document["status"] == "not-settled"
    assert "raise --max-time or loosen --setting settle_rtol" in document["message"]
    # the hint is what the user can type: the same run with the setting loosened settles
    loosened = run(*args, "--setting", "settle_rtol=0.05", "--setting", "shooting=false", "--json")
    assert json.loads(loosened.stdout)["settings"]["settle_rtol"] == 0.05


def test_hopf_hints_name_its_range_not_the_flutter_scans_fields():
    result = run("hopf", "seed-quasi-steady", "--range", "0.5:1.0")
    assert result.exit_code == 3, result.output
    assert "raise the high end of --range" in result.output and "flutter." not in result.output
    refused = run("hopf", "seed-quasi-steady", "--setting", "max_speed=3")
    assert refused.exit_code == 2 and "set it with --range" in refused.output


def test_setting_reaches_each_commands_settings_and_refuses_in_one_line():
    document = json.loads(run("branch", "seed-quasi-steady", "--to", "2.05", "--setting",
                              "steps_per_segment=80", "--json").stdout)  # fmt: skip
    assert document["settings"]["steps_per_segment"] == 80
    assert document["status"] == "reached", document["message"]
    flutter = json.loads(
        run("flutter", "seed-quasi-steady", "--setting", "step=0.01", "--json").stdout
    )
    assert flutter["settings"]["step"] == 0.01
    for args, expected in [
        (("lco", "--speed", "2.1", "--setting", "max_time=5"), "set it with --max-time"),
        (("lco", "--speed", "2.1", "--setting", "t_end=5"), "'t_end' is not a setting"),
        (("lco", "--speed", "2.1", "--setting", "settle_rtol=2"), "--setting settle_rtol"),
        (("simulate", "--speed", "2.1", "--setting", "rtol=1e-6"), "set it with --rtol"),
        (("search", "--setting", "speed_step=0.1"), "set it with --step"),
        (("march", "--speeds", "2:2.1:2", "--setting", "window=5"), "set it with --window"),
        (("branch", "--to", "2.05", "--setting", "tolerance=-1"), "--setting tolerance"),
        (("branch", "--to", "2.05", "--setting", "tolerance"), "write key=value"),
    ]:
        result = run(args[0], "seed-quasi-steady", *args[1:])
        assert result.exit_code == 2, (args, result.output)
        line = result.output.strip()
        assert line.startswith("error:") and "\n" not in line and expected in line, (args, line)


def test_the_sweep_summary_counts_every_status():
    statuses_ = np.array(["limit-cycle", "not-settled", "not-settled", "limit-cycle"])
    text = status_summary(xr.Dataset({"status": ("speed", statuses_)}))
    assert "2 limit-cycle" in text and "2 not-settled" in text and "2 without an answer" in text
    assert "0 failed" not in text
    assert "without an answer" not in status_summary(
        xr.Dataset({"status": ("speed", np.array(["flutter", "flutter"]))})
    )


def test_a_sweep_of_stable_points_says_they_have_no_answer(tmp_path):
    out = tmp_path / "s.nc"
    result = run("sweep", "seed-quasi-steady", "--vary", "harvester.kappa=2e-6:8e-6:3",
                 "--quantity", "flutter", "--setting", "max_speed=1", "--workers", "1",
                 "--out", out)  # fmt: skip
    assert result.exit_code == 3, result.output  # none has an answer: the class of "stable"
    assert "3 stable; 3 without an answer" in result.output
    assert set(xr.load_dataset(out)["status"].values) == {"stable"}


def test_the_march_table_shows_each_runs_status():
    result = run("march", "seed-quasi-steady", "--speeds", "1.9:2.1:3", "--settle", "300",
                 "--window", "50")  # fmt: skip
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    assert lines[0].split()[-2:] == ["up", "down"]
    rows = [line.split() for line in lines[1:4]]
    assert all(row[-2:] == ["completed", "completed"] for row in rows), lines


def _browser_check(monkeypatch):
    path = ROOT / "docs/browser_check.py"
    if not path.exists():  # the tests run beside an installed wheel, without the docs
        pytest.skip("docs/browser_check.py is not beside these tests")
    spec = importlib.util.spec_from_file_location("browser_check", path)
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, spec.name, module)  # its dataclasses look it up
    spec.loader.exec_module(module)
    return module


def test_the_browser_check_fails_when_required_and_it_cannot_run(monkeypatch, capsys):
    check = _browser_check(monkeypatch)
    monkeypatch.setattr(check, "find_chromium", lambda explicit: None)
    assert check.main(["--site", str(ROOT / "docs")]) == 0  # skipped, and says so
    assert "SKIPPED" in " ".join(capsys.readouterr())
    assert check.main(["--require", "--site", str(ROOT / "docs")]) == 1
    assert "FAILED (--require)" in " ".join(capsys.readouterr())
