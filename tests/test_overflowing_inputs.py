"""Overflowing values are input errors (exit 2, one line naming the flag), not numerical failures
(issue 18: ``--t-end 1e308`` exited 4)."""

import pytest
from click.testing import CliRunner

import aeroharvest as ah
from aeroharvest.cli import main
from aeroharvest.integrators.driver import MAX_STEPS, steps_for

QS = "seed-quasi-steady"
KAPPA = ["--param", "harvester.kappa"]


@pytest.mark.parametrize(
    ("args", "flag"),
    [
        (["simulate", QS, "--speed", "2", "--t-end", "1e308"], "--t-end"),
        (["simulate", QS, "--speed", "2", "--t-end", "1e308", "--method", "rkf45"], "--t-end"),
        (["search", QS, "--t-end", "1e308"], "--t-end"),
        (["march", QS, "--speeds", "2:2.1:2", "--settle", "1e308"], "--settle"),
        (["march", QS, "--speeds", "2:1e308:2"], "--speeds"),
        (["lco", QS, "--speed", "2.1", "--max-time", "1e308"], "--max-time"),
        (["hopf", QS, "--range", "1:1e308"], "--range"),
        (["hopf", QS, *KAPPA, "--speed", "1e308", "--range", "1e-7:1e-5"], "--speed"),
        (["hopf", QS, *KAPPA, "--speed", "2", "--range", "0:1e308"], "--range"),
        (["branch", QS, "--to", "1e308"], "--to"),
        (["branch", QS, "--to", "2.1", "--at", "1e308"], "--at"),
        (["branch", QS, "--to", "2.1", "--from-lco", "1e308"], "--from-lco"),
        (["branch", QS, *KAPPA, "--speed", "1e308", "--to", "1e-6"], "--speed"),
        (["boundary", QS, "--param", "harvester.kappa=0:1e308", "--points", "3"], "--param"),
        (["boundary", QS, "--param", "structure.delta=0:1e308", "--points", "3"], "--param"),
    ],
)
def test_an_overflowing_value_is_an_input_error_naming_its_flag(args, flag):
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.output
    assert lines[0].startswith(f"error: {flag}") and "numerical failure" not in lines[0]


def test_a_step_count_past_what_a_run_can_count_is_refused_before_it_overflows():
    assert steps_for(MAX_STEPS * 0.5, 0.5) == MAX_STEPS
    for t_end in (1e308, MAX_STEPS * 1.0):
        with pytest.raises(ah.ParameterError, match="allowed is at most") as error:
            steps_for(t_end, 0.02)
        assert error.value.field == "t_end"
