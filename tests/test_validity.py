"""Results beyond the model's validity say so (issue 18, item 6): a pitch amplitude past the
attached-flow range ``aero.max_pitch`` (10 degrees by default) is a warning in the message and the
JSON of every analysis that moves in time; within the range, nothing is said."""

import json
import math

import pytest
from click.testing import CliRunner

import aeroharvest as ah
from aeroharvest.cli import main

# Lee, Price & Wong's pitch-cubic section at 1.2 times its flutter speed: cycles of about 24 degrees
PITCH_CUBIC = "lee-price-wong-pitch-cubic"
LARGE = 37.7


def test_a_cycle_beyond_the_attached_flow_range_carries_a_warning():
    cycle = ah.limit_cycle(PITCH_CUBIC, speed=LARGE)
    assert cycle.status == "limit-cycle"  # computed all the same
    (warning,) = cycle.warnings
    degrees = math.degrees(cycle.amplitude["alpha"])
    assert (
        degrees > 20 and f"{degrees:.1f} deg" in warning and "aero.max_pitch = 10.0 deg" in warning
    )
    assert cycle.message.endswith(f"; warning: {warning}")
    assert cycle.to_dict()["warnings"] == [warning]


def test_a_cycle_within_the_range_says_nothing():
    cycle = ah.limit_cycle("seed-quasi-steady", speed=2.1)
    assert math.degrees(cycle.amplitude["alpha"]) < 10
    assert cycle.warnings == () and "warning" not in cycle.message
    assert cycle.to_dict()["warnings"] == []


def test_the_range_is_the_case_s_own():
    case = ah.with_overrides(ah.load_case("seed-quasi-steady"), ["aero.max_pitch=0.05"])
    cycle = ah.limit_cycle(case, speed=2.1)  # a pitch amplitude of 0.081 rad
    (warning,) = cycle.warnings
    assert "aero.max_pitch = 2.9 deg" in warning
    # a wider range for a section known to stay attached further
    wide = ah.with_overrides(ah.load_case(PITCH_CUBIC), ["aero.max_pitch=0.5"])
    assert ah.limit_cycle(wide, speed=LARGE).warnings == ()


def test_a_branch_a_march_and_a_run_say_where_they_leave_the_range():
    case = ah.load_case(PITCH_CUBIC)
    branch = ah.continue_cycles(case, stop=LARGE)
    (warning,) = branch.warnings
    beyond = [p for p in branch.points if p.amplitude["alpha"] > case.aero.max_pitch]
    assert 0 < len(beyond) < len(branch.points)
    assert f"at {len(beyond)} of {len(branch.points)} points" in warning
    assert branch.to_dict()["warnings"] == [warning] and "warning:" in branch.message
    run = ah.simulate(case, speed=LARGE, t_end=100.0, dt=0.005)
    assert run.success and len(run.warnings) == 1 and "|alpha| reaches" in run.warnings[0]
    settings = ah.MarchSettings(
        settle_time=300.0, window=50.0, integrator=ah.IntegratorSettings(dt=0.005)
    )
    swept = ah.march(case, [33.0, LARGE], settings)
    assert len(swept.warnings) == 1 and "runs (speed" in swept.warnings[0]
    within = ah.march("seed-quasi-steady", [2.05, 2.1], ah.MarchSettings(settle_time=300.0))
    assert within.warnings == ()


@pytest.mark.parametrize("value", [0.0, -0.1, 1.6, "big"])
def test_max_pitch_is_checked_like_every_key(value):
    with pytest.raises(ah.ParameterError, match="aero.max_pitch"):
        ah.QuasiSteadyAerodynamics(mu=40.0, a=-0.25, max_pitch=value)


def test_max_pitch_survives_the_case_file_and_a_change_of_model(tmp_path):
    case = ah.with_overrides(ah.load_case("seed-quasi-steady"), ["aero.max_pitch=0.3"])
    path = tmp_path / "case.toml"
    path.write_text(ah.to_toml(case))
    assert ah.load_case(path).aero.max_pitch == 0.3
    assert ah.with_overrides(case, ["aero.model=unsteady"]).aero.max_pitch == 0.3
    # the default is not written out: the case files of the presets are as they were
    assert "max_pitch" not in ah.to_toml(ah.load_case("seed-quasi-steady"))


def test_the_command_line_shows_the_warning_in_text_and_json():
    runner = CliRunner()
    result = runner.invoke(main, ["lco", PITCH_CUBIC, "--speed", str(LARGE), "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert len(data["warnings"]) == 1 and "attached-flow range" in data["warnings"][0]
    text = runner.invoke(main, ["lco", PITCH_CUBIC, "--speed", str(LARGE)])
    assert "warning: the pitch amplitude reaches" in text.output
