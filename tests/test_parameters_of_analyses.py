"""Which case keys each analysis takes as its parameter: only those that can move what it follows
(issue 18: ``--param initial.h`` was accepted as a Hopf parameter)."""

import pytest
from click.testing import CliRunner

import aeroharvest as ah
from aeroharvest.analysis.bifurcation.families import (
    ParameterAxis,
    check_parameter,
    parameter_keys,
)
from aeroharvest.cli import main
from aeroharvest.model.keys import numeric_keys

QS = "seed-quasi-steady"


def test_the_keys_of_each_analysis():
    hopf = set(parameter_keys("hopf"))
    branch = set(parameter_keys("continuation"))
    assert hopf == {
        k
        for k in numeric_keys()
        if k.split(".")[0] in ("structure", "aero", "harvester") and k != "aero.states"
    }
    assert branch - hopf == {k for k in numeric_keys() if k.startswith("stiffness.")}
    assert set(parameter_keys("boundary")) == branch
    assert not any(k.startswith("initial.") for k in branch)


@pytest.mark.parametrize(
    ("key", "words"),
    [
        ("initial.h", "an initial condition does not enter the equations"),
        ("initial.v", "an initial condition"),
        ("stiffness.pitch.cubic", "does not enter the linearisation"),
        ("aero.states", "whole number"),
        ("name", "not a numeric case key"),
    ],
)
def test_a_key_that_cannot_move_a_hopf_point_is_refused_naming_the_allowed_ones(key, words):
    with pytest.raises(ah.ParameterError, match=words) as error:
        ah.hopf(QS, key, speed=2.05, range=(0.0, 1.0))
    assert "allowed are speed, structure.beta" in str(error.value)
    assert "harvester.kappa" in str(error.value) and "initial.h," not in str(error.value)


def test_a_branch_and_a_boundary_take_the_nonlinear_stiffness_but_no_initial_condition():
    case = ah.load_case("lee-price-wong-pitch-cubic")
    axis = ParameterAxis(case, "stiffness.pitch.cubic", 30.0, role="continuation")
    assert axis.value == case.stiffness.pitch.cubic
    assert check_parameter("stiffness.pitch.quintic", "boundary") == "stiffness.pitch.quintic"
    with pytest.raises(ah.ParameterError, match="cannot be a continuation parameter"):
        ah.continue_cycles(QS, parameter="initial.alpha", speed=2.05, stop=0.2)
    with pytest.raises(ah.ParameterError, match="cannot be a boundary parameter") as error:
        ah.hopf_boundary(QS, "initial.h", [0.0, 0.1])
    assert "allowed are structure.beta" in str(error.value)


@pytest.mark.parametrize(
    "args",
    [
        ["hopf", QS, "--param", "initial.h", "--speed", "2", "--range", "0:1"],
        ["branch", QS, "--param", "initial.h", "--speed", "2", "--to", "1"],
        ["boundary", QS, "--param", "initial.h=0:1", "--points", "3"],
    ],
)
def test_cli_refuses_an_initial_condition_as_a_parameter_in_one_line(args):
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output and len(result.output.strip().splitlines()) == 1
    assert "initial condition" in result.output and "harvester.kappa" in result.output
