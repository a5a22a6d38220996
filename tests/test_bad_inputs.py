"""Inputs that gave tracebacks, hung or were accepted silently (issue 9): each is refused with one
line on stderr naming the flag or key, the value and what is allowed, exit code 2, no output."""

import json
import os
import stat

import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner

from aeroharvest import ParameterError, load_case
from aeroharvest.cli import main

GOOD = """
name = "mine"
[structure]
beta = 2.594
x_alpha = 0.25
r_alpha = 0.5467
gamma = 0.509
[aero]
model = "quasi-steady"
mu = 39.98
a = -0.25
"""


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def assert_one_line_error(result, *words):
    """Exit 2, exactly one line on stderr starting with ``error:``, nothing on stdout."""
    assert result.exit_code == 2, (result.exit_code, result.output, result.exception)
    assert not isinstance(result.exception, Exception) or isinstance(
        result.exception, SystemExit
    ), result.exc_info
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert result.stdout == ""
    for word in words:
        assert word in lines[0], (word, lines[0])


# --- case files ---------------------------------------------------------------------------------


def test_a_case_file_that_is_not_utf8(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes(GOOD.replace('"mine"', '"m\xe9me"').encode("latin-1"))
    with pytest.raises(ParameterError, match=r"not UTF-8 text \(byte 0xe9 at position \d+\)"):
        load_case(path)
    assert_one_line_error(run("show", path), "not UTF-8")


def test_a_directory_as_case(tmp_path):
    assert_one_line_error(run("flutter", tmp_path), "is a directory")


def test_a_fifo_as_case_is_refused_at_once(tmp_path):
    fifo = tmp_path / "case.toml"
    os.mkfifo(fifo)
    # opening a FIFO for reading would wait for a writer forever: it must not even be opened so
    with pytest.raises(ParameterError, match="not a regular file"):
        load_case(fifo)
    assert_one_line_error(run("flutter", fifo), "not a regular file")


def test_a_deeply_nested_value(tmp_path):
    path = tmp_path / "deep.toml"
    path.write_text(GOOD + "[initial]\nh = " + "[" * 100_000 + "]" * 100_000 + "\n")
    assert_one_line_error(run("show", path), "nested too deeply")
    assert_one_line_error(
        run("show", "seed-quasi-steady", "--set", "structure.beta=" + "[" * 100_000),
        "not a value",
    )


def test_a_case_file_that_cannot_be_read(tmp_path, monkeypatch):
    path = tmp_path / "locked.toml"
    path.write_text(GOOD)
    if os.geteuid() != 0:  # root reads anything: the refusal is then simulated
        path.chmod(0)
        assert_one_line_error(run("show", path), "cannot be read", "Permission denied")
        path.chmod(stat.S_IRUSR | stat.S_IWUSR)
    import aeroharvest.casefile as casefile

    def refused(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(casefile.os, "open", refused)
    assert_one_line_error(run("show", path), "cannot be read (Permission denied)")


@pytest.mark.parametrize(
    "text,words",
    [
        (GOOD.replace("beta = 2.594", "beta = 1" + "0" * 5000), ["not valid TOML"]),
        (GOOD.replace("beta = 2.594", "beta = 1" + "0" * 400), ["structure.beta", "not finite"]),
        (GOOD.replace("beta = 2.594", "beta = 1e400"), ["structure.beta", "not finite"]),
        (GOOD.replace("beta = 2.594", "beta = nan"), ["structure.beta", "not finite"]),
        (GOOD + "\x00", ["not valid TOML"]),
        ("", ["required section [structure]"]),
    ],
)
def test_case_file_values_beyond_floats(tmp_path, text, words):
    path = tmp_path / "case.toml"
    path.write_text(text)
    assert_one_line_error(run("show", path), *words)


def test_a_case_name_no_file_system_takes():
    assert_one_line_error(run("show", "a\x00b"), "cannot be read")
    assert_one_line_error(run("show", "x" * 5000), "cannot be read")


def test_a_huge_file_is_not_read(tmp_path):
    path = tmp_path / "big.toml"
    with path.open("wb") as handle:
        handle.truncate(2 << 20)
    assert_one_line_error(run("show", path), "not a case file")


# --- the command line ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    "args,words",
    [
        (["flutter", "seed-quasi-steady", "--no-harvester", "--set", "harvester.kappa=1e-6"],
         ["--no-harvester", "harvester.kappa"]),
        (["flutter", "seed-quasi-steady", "--no-harvester", "--set", "initial.v=1"],
         ["--no-harvester"]),
        (["sweep", "seed-quasi-steady", "--no-harvester", "--vary", "harvester.lam=1e8,1e9",
          "--out", "x.nc"], ["--vary 'harvester.lam'", "--no-harvester"]),
        (["sweep", "seed-quasi-steady", "--vary", "harvester.kappa=-1e-6:1e-6:3", "--out",
          "x.nc"], ["harvester.kappa = -1e-06", ">= 0"]),
        (["sweep", "seed-quasi-steady", "--vary", "harvester.kappa=nan,1e-6", "--out", "x.nc"],
         ["harvester.kappa = nan", "finite"]),
        (["sweep", "seed-quasi-steady", "--vary", "harvester.kappa=1e-6,2e-6,1e-6", "--out",
          "x.nc"], ["1e-06", "2 times"]),
        (["sweep", "seed-quasi-steady", "--vary", "harvester.kappa=1e-6:1e-6:3", "--out",
          "x.nc"], ["3 times"]),
        (["sweep", "seed-quasi-steady", "--vary", "speed=-1,2", "--quantity", "lco", "--out",
          "x.nc"], ["speed = -1.0", ">= 0"]),
        (["sweep", "seed-quasi-steady", "--vary", "harvester.kappa=1e-6:2e-6:1000000000",
          "--out", "x.nc"], ["1,000,000,000 points", "of memory", "fewer points"]),
        (["sweep", "seed-quasi-steady", "--vary", "harvester.kappa=1e-6:2e-6:30000", "--vary",
          "harvester.lam=1e8:1e9:30000", "--out", "x.nc"], ["900,000,000 points"]),
        (["sweep", "seed-quasi-steady", "--vary", "harvester.kappa=1e-6,2e-6", "--setting",
          "bogus=1", "--out", "x.nc"], ["--setting 'bogus'", "min_speed, max_speed, step, rtol"]),
        (["sweep", "seed-quasi-steady", "--vary", "harvester.kappa=1e-6,2e-6", "--setting",
          "max_speed=1", "--setting", "max_speed=2", "--out", "x.nc"], ["given twice"]),
        (["sweep", "seed-quasi-steady", "--vary", "harvester.kappa=1e-6,2e-6", "--quantity",
          "search", "--setting", "t_end=-5", "--out", "x.nc"], ["--setting t_end=-5", "> 0"]),
        (["sweep", "seed-quasi-steady", "--vary", "harvester.kappa=1e-6,2e-6", "--scheduler",
          "nonsense", "--out", "x.nc"], ["--scheduler = 'nonsense'", "tcp://HOST:PORT"]),
        (["simulate", "seed-quasi-steady", "--speed", "2", "--t-end", "1e8"],
         ["--t-end 1e+08", "of memory", "--save-every N (N >= "]),
        (["simulate", "seed-quasi-steady", "--speed", "2", "--t-end", "1e8", "--method",
          "rkf45"], ["of memory", "shorten --t-end"]),
        (["simulate", "seed-quasi-steady", "--speed", "2", "--t-end", "nan"], ["--t-end = nan"]),
        (["simulate", "seed-quasi-steady", "--speed", "2", "--save-every", "0"],
         ["--save-every"]),
        (["lco", "seed-quasi-steady", "--speed", "2.1", "--method", "rk4", "--dt", "1e-9"],
         ["of memory", "raise --dt"]),
        (["search", "seed-quasi-steady", "--t-end", "1e9"], ["each run of --t-end 1e+09", "of memory"]),
        (["search", "seed-quasi-steady", "--max-speed", "1e300"], ["runs, more than 100,000"]),
        (["simulate", "seed-quasi-steady", "--speed", "1e300"], ["--speed = 1e+300", "<= 1e+06"]),
        (["eigenvalues", "seed-quasi-steady", "--speeds", "0:1:1000000000"], ["of memory"]),
        (["search", "seed-quasi-steady", "--start", "3", "--max-speed", "2"],
         ["--max-speed = 2.0", "> 3"]),
        (["search", "seed-quasi-steady", "--speed-tol", "0"], ["--speed-tol = 0.0"]),
        (["search", "seed-quasi-steady", "--signal", "q"], ["--signal = 'q'"]),
        (["flutter", "seed-quasi-steady", "--max-speed", "-1"], ["--max-speed = -1.0"]),
        (["lco", "seed-quasi-steady", "--speed", "2", "--max-time", "1"], ["--max-time = 1.0"]),
        (["reproduce", "--workers", "0"], ["--workers = 0", "from 1 to 256"]),
        (["reproduce", "--workers", "-3"], ["--workers = -3", "from 1 to 256"]),
        (["reproduce", "--workers", "100000"], ["--workers = 100000", "from 1 to 256"]),
        (["sweep", "seed-quasi-steady", "--vary", "harvester.kappa=1e-6,2e-6", "--workers",
          "1000000", "--out", "x.nc"], ["--workers = 1000000", "at most 256"]),
        (["flutter", "seed-quasi-steady", "--set", "harvester.kappa=1e-6", "--set",
          "harvester.kappa=2e-6"], ["--set harvester.kappa is given 2 times"]),
        (["sweep", "seed-quasi-steady", "--vary", "harvester.kappa=1e-6,2e-6", "--set",
          "harvester.kappa=3e-6", "--out", "x.nc"], ["contradict", "varied or set"]),
        (["reproduce", "--out", "/proc/paper"], ["--out '/proc/paper'", "cannot write"]),
        (["simulate", "seed-quasi-steady", "--speed", "1", "--bogus"], ["No such option"]),
        (["simulate", "seed-quasi-steady"], ["Missing option '--speed'"]),
        (["nosuchcommand"], ["No such command"]),
    ],
)  # fmt: skip
def test_refused_with_one_line_naming_the_flag(args, words, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = run(*args)
    assert_one_line_error(result, *words)
    assert list(tmp_path.iterdir()) == []  # nothing written, not even a lock or a partial store


def test_settings_keys_are_listed_in_the_help():
    from aeroharvest.sweeps import QUANTITIES, setting_names

    text = " ".join(run("sweep", "--help").stdout.split())
    for quantity in QUANTITIES:
        assert f"{quantity}: {', '.join(setting_names(quantity))}" in text
    search = " ".join(run("search", "--help").stdout.split())
    for flag, words in (
        ("--start", "First speed"),
        ("--step", "Speed increment"),
        ("--max-speed", "Last speed"),
        ("--speed-tol", "Width of the final bisection bracket"),
    ):
        assert f"{flag} FLOAT {words}" in search


# --- outputs ------------------------------------------------------------------------------------


def simulate_to(out, *extra):
    return run(
        "simulate", "seed-quasi-steady", "--speed", "2.1", "--t-end", "2", "--out", out, *extra
    )


def test_an_unrelated_file_is_not_overwritten_without_force(tmp_path):
    notes = tmp_path / "notes.csv"
    notes.write_text("my precious data\n")
    assert_one_line_error(simulate_to(notes), "not a file aeroharvest wrote", "--force")
    assert notes.read_text() == "my precious data\n"
    assert simulate_to(notes, "--force").exit_code == 0
    assert notes.read_text().startswith("t,h,alpha")
    # a file of the same kind, written before, is replaced without --force
    assert simulate_to(notes).exit_code == 0
    lco_file = tmp_path / "cycle.nc"
    xr.Dataset(attrs={"analysis": "limit-cycle"}).to_netcdf(lco_file)
    assert_one_line_error(simulate_to(lco_file), "a limit-cycle file, not a time-history file")


def test_outputs_that_cannot_be_written_are_refused_before_computing(tmp_path):
    assert_one_line_error(simulate_to(tmp_path), "is a directory")
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert_one_line_error(simulate_to(blocker / "run.nc"), "cannot be written (Not a directory)")
    assert_one_line_error(simulate_to("/proc/run.nc"), "cannot write in '/proc'")
    os.mkfifo(tmp_path / "pipe.nc")
    assert_one_line_error(simulate_to(tmp_path / "pipe.nc"), "not a regular file")
    assert_one_line_error(
        run("sweep", "seed-quasi-steady", "--vary", "harvester.kappa=1e-6,2e-6", "--out",
            "/proc/s.nc"),
        "--out '/proc/s.nc'", "cannot write",
    )  # fmt: skip
    assert_one_line_error(
        run("eigenvalues", "seed-quasi-steady", "--out", "/proc/e.nc"), "cannot write"
    )
    assert_one_line_error(
        run("lco", "seed-quasi-steady", "--speed", "2.1", "--out", "/proc/l.nc"), "cannot write"
    )
    # a missing folder is refused, not made behind the user's back (issue 18)
    assert_one_line_error(
        simulate_to(tmp_path / "new" / "folder" / "run.nc"), "does not exist: create it first"
    )
    assert not (tmp_path / "new").exists()


def test_written_files_have_the_users_permissions(tmp_path):
    old = os.umask(0o022)
    try:
        assert simulate_to(tmp_path / "run.nc").exit_code == 0
        assert simulate_to(tmp_path / "run.csv").exit_code == 0
        store = tmp_path / "s.nc"
        assert run("sweep", "seed-quasi-steady", "--vary", "harvester.kappa=1e-6,2e-6",
                   "--workers", "1", "--out", store).exit_code == 0  # fmt: skip
        os.umask(0o077)
        assert simulate_to(tmp_path / "private.nc").exit_code == 0
    finally:
        os.umask(old)
    for name in ("run.nc", "run.csv", "s.nc"):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == 0o644, name
    assert stat.S_IMODE((tmp_path / "private.nc").stat().st_mode) == 0o600


def test_plot_reads_the_csv_simulate_writes(tmp_path):
    csv = tmp_path / "run.csv"
    assert simulate_to(csv).exit_code == 0
    result = run("plot", csv)
    assert result.exit_code == 0, result.output
    assert (tmp_path / "run.png").read_bytes().startswith(b"\x89PNG")
    bad = tmp_path / "other.csv"
    bad.write_text("a,b\n1,2\n")
    assert_one_line_error(run("plot", bad), "not a time-history CSV")
    assert_one_line_error(run("plot", csv, "--out", csv), "is the file to draw")


# --- the library --------------------------------------------------------------------------------


def test_preset_names_work_in_every_analysis():
    from aeroharvest import (
        eigenvalue_sweep,
        eigenvalues,
        flutter,
        linear_flutter,
        linear_flutter_batch,
    )

    assert linear_flutter("seed-quasi-steady").speed == flutter("seed-quasi-steady").speed
    assert linear_flutter_batch(["seed-unsteady"])[0].status == "flutter"
    np.testing.assert_array_equal(
        eigenvalues("seed-quasi-steady", 1.0), eigenvalues(load_case("seed-quasi-steady"), 1.0)
    )
    modes = eigenvalue_sweep("seed-quasi-steady", [0.5, 1.0]).to_xarray()
    # the case is stored as JSON, like every other dataset
    assert json.loads(modes.attrs["case"])["name"] == "seed-quasi-steady"


def test_an_unknown_setting_names_the_allowed_ones(seed_qs):
    from aeroharvest import sweep

    with pytest.raises(ParameterError, match="'max_sped' is not a setting.*max_speed"):
        sweep(seed_qs, {"harvester.kappa": [1e-6]}, "flutter", settings={"max_sped": 1.0})


def test_reproduce_settings_refuse_zero_workers():
    from aeroharvest.reproduce import ReproduceSettings

    with pytest.raises(ParameterError, match="workers = 0 is out of range"):
        ReproduceSettings(workers=0)


def test_a_case_name_of_any_text_survives_the_case_file(tmp_path):
    import dataclasses

    from aeroharvest import to_toml

    case = dataclasses.replace(load_case("seed-quasi-steady"), name='a "quoted" \\ name\n\x01')
    path = tmp_path / "named.toml"
    path.write_text(to_toml(case))
    assert load_case(path) == case


def test_plot_of_a_limit_cycle_file_without_a_cycle(tmp_path):
    out = tmp_path / "decay.nc"
    result = run("lco", "seed-quasi-steady", "--speed", "1.5", "--set", "structure.delta=0",
                 "--out", out)  # fmt: skip
    assert result.exit_code == 3 and out.exists()
    assert_one_line_error(run("plot", out), "holds no samples to draw", "'decaying'")


def test_no_command_prints_the_help():
    result = run()
    assert result.exit_code == 0 and result.stdout.startswith("Usage: ")
    assert "Exit codes" in result.stdout
