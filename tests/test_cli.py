"""The command line: results, files, and user mistakes as one line on stderr with exit code 2."""

import json
import shutil
import subprocess

import pytest
import xarray as xr
from click.testing import CliRunner

from aeroharvest import flutter, load_case
from aeroharvest.cli import main


def run(*args):
    return CliRunner().invoke(main, list(args))


def test_flutter_json_has_the_speed_frequency_and_case():
    result = run("flutter", "seed-quasi-steady", "--json")
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    expected = flutter("seed-quasi-steady")
    assert data["flutter_speed"] == pytest.approx(expected.speed, rel=1e-14)
    assert data["flutter_frequency"] == pytest.approx(expected.frequency, rel=1e-14)
    assert data["case"]["harvester"]["kappa"] == 5e-6


def test_flutter_overrides_and_no_harvester():
    data = json.loads(run("flutter", "seed-unsteady", "--no-harvester", "--json").output)
    assert "harvester" not in data["case"]
    data = json.loads(
        run("flutter", "seed-quasi-steady", "--set", "harvester.kappa=8e-6", "--json").output
    )
    assert data["case"]["harvester"]["kappa"] == 8e-6


@pytest.mark.parametrize("suffix", [".nc", ".csv"])
def test_simulate_writes_a_file(tmp_path, suffix):
    out = tmp_path / f"run{suffix}"
    result = run(
        "simulate", "seed-quasi-steady", "--speed", "2.1", "--t-end", "10", "--out", str(out)
    )
    assert result.exit_code == 0, result.output
    if suffix == ".nc":
        data = xr.load_dataset(out)
        assert set(load_case("seed-quasi-steady").state_labels) <= set(data.data_vars)
        assert data.attrs["status"] == "completed"
    else:
        assert out.read_text().splitlines()[0] == "t,h,alpha,h_dot,alpha_dot,v"


@pytest.mark.parametrize(
    "args,words",
    [
        (["flutter", "nope"], ["neither a case file nor a preset"]),
        (["flutter", "seed-quasi-steady", "--set", "structure.beta=-2"], ["structure.beta", "> 0"]),
        (["simulate", "seed-quasi-steady", "--speed", "-1"], ["speed", ">= 0"]),
        (["simulate", "seed-quasi-steady", "--speed", "1", "--out", "x.txt"], [".nc or .csv"]),
        (
            ["simulate", "seed-quasi-steady", "--speed", "1", "--t-end", "1", "--dt", "0.3"],
            ["whole number of steps"],
        ),
    ],
)
def test_user_mistakes_are_one_line_errors(args, words):
    result = run(*args)
    assert result.exit_code == 2
    assert "Traceback" not in result.output
    for word in words:
        assert word in result.output


@pytest.mark.skipif(shutil.which("aeroharvest") is None, reason="console script not installed")
def test_installed_command_reports_errors_on_stderr():
    proc = subprocess.run(
        ["aeroharvest", "flutter", "seed-quasi-steady", "--set", "aero.mu=0"],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    assert proc.stderr.startswith("error: aero.mu = 0")
    assert "Traceback" not in proc.stderr


def test_lco_json_keys():
    data = json.loads(run("lco", "seed-quasi-steady", "--speed", "2.1", "--json").stdout)
    assert data["status"] == "limit-cycle"
    assert set(data["amplitude"]) == {"h", "alpha", "h_dot", "alpha_dot", "v"}
    assert set(data["power"]) == {"P_h", "P_alpha", "P_e"}
    assert abs(data["energy_residual"]) < 1e-7 and data["period"] > 0
    bare = json.loads(
        run("lco", "seed-quasi-steady", "--speed", "2.1", "--no-harvester", "--json").stdout
    )
    assert "P_e" not in bare["power"]
    decaying = json.loads(
        run(
            "lco", "seed-quasi-steady", "--speed", "1.5", "--set", "structure.delta=0", "--json"
        ).stdout
    )
    assert decaying["status"] == "decaying" and decaying["period"] is None


def test_search_json_keys():
    result = run("search", "seed-quasi-steady", "--tol", "1e-3", "--t-end", "500", "--json")
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)  # (a kernel compiled on first use says so on stderr)
    assert data["nonlinear_flutter_speed"] > data["hopf_speed"] > 0
    assert data["settings"]["t_end"] == 500 and data["settings"]["signal"] == "h"


def test_eigenvalues_command_writes_modes_and_plot_reads_them(tmp_path):
    out = tmp_path / "eig.nc"
    result = run("eigenvalues", "seed-quasi-steady", "--speeds", "0.1:2.5:25", "--out", str(out))
    assert result.exit_code == 0, result.output
    data = xr.load_dataset(out)
    assert data.sizes == {"speed": 25, "mode": 5}
    # the flutter mode crosses zero damping between the grid speeds around the Hopf speed
    crossing = (data["growth_rate"].max("mode") > 0).values
    hopf = flutter("seed-quasi-steady").speed
    assert not crossing[data["speed"].values < hopf].any()
    assert crossing[data["speed"].values > hopf].all()
    plotted = run("plot", str(out))
    assert plotted.exit_code == 0 and (tmp_path / "eig.png").exists()


def test_plot_of_a_file_it_cannot_draw_is_a_clear_error(tmp_path):
    path = tmp_path / "x.nc"
    xr.Dataset({"a": ("t", [1.0, 2.0])}).to_netcdf(path)
    result = run("plot", str(path))
    assert result.exit_code == 2 and "cannot plot" in result.output


@pytest.mark.parametrize(
    "args,words",
    [
        (["eigenvalues", "seed-quasi-steady", "--speeds", "nan,1"], ["speed", "finite"]),
        (
            [
                "sweep",
                "seed-quasi-steady",
                "--vary",
                "harvester.kappa=1e-6:2e-6:3",
                "--batch-size",
                "0",
                "--out",
                "x.nc",
            ],
            ["--batch-size", ">= 1"],
        ),
        (
            [
                "sweep",
                "seed-quasi-steady",
                "--vary",
                "harvester.kappa=1e-6:2e-6:3",
                "--workers",
                "-1",
                "--out",
                "x.nc",
            ],
            ["--workers", ">= 1"],
        ),
        (
            [
                "sweep",
                "seed-quasi-steady",
                "--vary",
                "aero.extra_pitch_damping=0,1",
                "--out",
                "x.nc",
            ],
            ["not a numeric case key"],
        ),
        (
            ["simulate", "seed-quasi-steady", "--speed", "1", "--method", "rkf45", "--dt", "-1"],
            ["--dt", "> 0"],
        ),
        (
            ["simulate", "seed-quasi-steady", "--speed", "1", "--method", "rkf45", "--dt", "0.1"],
            ["dt", "does not apply", "rkf45"],
        ),
        (
            ["lco", "seed-quasi-steady", "--speed", "2.1", "--method", "rk4", "--rtol", "1e-6"],
            ["--rtol"],
        ),
    ],
)
def test_more_user_mistakes_are_one_line_errors(args, words, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = run(*args)
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output
    for word in words:
        assert word in result.output


def test_sweep_command_line_mistakes(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    twice = run(
        "sweep",
        "seed-quasi-steady",
        "--vary",
        "harvester.kappa=1e-6,2e-6",
        "--vary",
        "harvester.kappa=3e-6",
        "--out",
        "x.nc",
    )
    assert twice.exit_code == 2 and "given twice" in twice.output
    log_zero = run(
        "sweep",
        "seed-quasi-steady",
        "--vary",
        "harvester.kappa=0:1e-5:3",
        "--log",
        "harvester.kappa",
        "--out",
        "x.nc",
    )
    assert log_zero.exit_code == 2 and "> 0" in log_zero.output
    contradiction = run(
        "sweep",
        "seed-quasi-steady",
        "--no-harvester",
        "--vary",
        "harvester.kappa=1e-6,2e-6",
        "--out",
        "f.nc",
    )
    assert contradiction.exit_code == 2 and "--no-harvester" in contradiction.stderr
    assert not (tmp_path / "f.nc").exists()
    nothing = run(
        "sweep",
        "seed-quasi-steady",
        "--vary",
        "harvester.kappa=1e-6,2e-6",
        "--setting",
        "max_speed=0.01",
        "--out",
        "f.nc",
    )
    assert nothing.exit_code == 3, nothing.output  # every point "stable": no answer anywhere
    plotted = run("plot", "f.nc")
    assert plotted.exit_code == 2 and "no point of this sweep" in plotted.output
