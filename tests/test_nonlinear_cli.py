"""A user's case file with a pitch cubic and a freeplay gap, through every command."""

import json

import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner

from aeroharvest import load_case
from aeroharvest.cli import main

CASE = """
name = "pitch-cubic-freeplay"

[structure]
beta = 1.0
x_alpha = 0.25
r_alpha = 0.5
gamma = 5.0

[aero]
model = "unsteady"
mu = 100.0
a = -0.5

[stiffness.pitch]
cubic = 3.0
freeplay = 0.004

[harvester]
kappa = 0.02
lam = 1.0
eta = 0.5

[initial]
alpha = 0.05
"""


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


@pytest.fixture
def case_file(tmp_path):
    path = tmp_path / "section.toml"
    path.write_text(CASE)
    return path


def test_flutter_for_every_aerodynamic_model(case_file):
    speeds = {}
    for model in ("unsteady", "peters", "theodorsen"):
        result = run("flutter", case_file, "--set", f"aero.model={model}", "--json")
        assert result.exit_code == 0, result.output
        speeds[model] = json.loads(result.output)["flutter_speed"]
    # the three models agree to their known differences (well under 2 %)
    assert speeds["unsteady"] == pytest.approx(speeds["theodorsen"], rel=0.02)
    assert speeds["peters"] == pytest.approx(speeds["theodorsen"], rel=0.02)


def test_time_history_limit_cycle_and_sweep(case_file, tmp_path):
    hopf = json.loads(run("flutter", case_file, "--json").output)["flutter_speed"]
    out = tmp_path / "run.nc"
    result = run("simulate", case_file, "--speed", 0.9 * hopf, "--t-end", 50, "--out", out)
    assert result.exit_code == 0, result.output
    assert set(xr.load_dataset(out).data_vars) >= {"h", "alpha", "v"}
    # a freeplay cycle below the linear flutter speed, with its powers
    result = run("lco", case_file, "--speed", 0.9 * hopf, "--json")
    assert result.exit_code == 0, result.output
    cycle = json.loads(result.stdout)  # (a kernel compiled on first use says so on stderr)
    assert cycle["status"] == "limit-cycle", cycle["message"]
    assert cycle["power"]["P_e"] > 0 and abs(cycle["energy_residual"]) < 1e-7
    assert "non-smooth" in cycle["message"]
    sweep = tmp_path / "gap.nc"
    result = run(
        "sweep",
        case_file,
        "--vary",
        "stiffness.pitch.freeplay=0.002:0.004:2",
        "--vary",
        f"speed={0.9 * hopf}",
        "--quantity",
        "lco",
        "--workers",
        1,
        "--out",
        sweep,
    )
    assert result.exit_code == 0, result.output
    data = xr.load_dataset(sweep)
    assert list(data["status"].values.ravel()) == ["limit-cycle"] * 2
    assert np.all(np.diff(data["amplitude_alpha"].values.ravel()) > 0)


def test_show_round_trips_the_stiffness(case_file, tmp_path):
    text = run("show", case_file, "--toml").output
    assert "[stiffness.pitch]" in text
    again = tmp_path / "again.toml"
    again.write_text(text)
    assert load_case(again) == load_case(case_file)


@pytest.mark.parametrize(
    "assignment,words",
    [
        ("stiffness.pitch.cubik=1", ["stiffness.pitch.cubik", "allowed keys"]),
        ("stiffness.pitch.freeplay=-0.1", ["stiffness.pitch.freeplay", ">= 0"]),
        ("stiffness.roll.cubic=1", ["unknown section", "stiffness.roll"]),
        ("stiffness.plunge.preload=0.1", ["preload", "freeplay > 0"]),
    ],
)
def test_stiffness_mistakes_are_one_line_errors(case_file, assignment, words):
    result = run("flutter", case_file, "--set", assignment)
    assert result.exit_code == 2
    assert "Traceback" not in result.output and len(result.output.strip().splitlines()) == 1
    for word in words:
        assert word in result.output
