"""Branch points of cycles (issue 17, item 1): a real multiplier through +1 where the parameter does
not turn, labelled as AUTO labels it, told from a fold, and checked against an independent time
integration that leaves the symmetric cycle for an asymmetric one past the branch point."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

import aeroharvest as ah
from aeroharvest.analysis.bifurcation.events import LABELS, crossed
from aeroharvest.cli import main


def _tests(fold: float, branch: float) -> dict[str, float]:
    return {"fold": fold, "branch-point": branch, "period-doubling": 1.0, "torus": -1.0}


def test_a_multiplier_through_plus_one_is_a_branch_point_only_where_the_parameter_goes_on():
    assert crossed(_tests(1.0, 0.5), _tests(0.9, -0.5)) == ("branch-point",)
    assert crossed(_tests(1.0, 0.5), _tests(-0.9, -0.5)) == ("fold",)  # the fold's multiplier
    assert crossed(_tests(1.0, 0.5), _tests(0.9, 0.4)) == ()
    assert set(LABELS.values()) == {"LP", "BP", "PD", "TR"}


@pytest.fixture(scope="module")
def softening():
    """The seed quasi-steady section with a softening plunge (delta = -10): subcritical, its
    upper branch symmetric (the field is odd) and losing stability to a pitchfork of cycles, which
    AUTO-07p labels BP between 1.626 and 1.678 (issue 17)."""
    case = ah.with_overrides(ah.load_case("seed-quasi-steady"), ["structure.delta=-10"])
    return case, ah.continue_cycles(case, stop=1.3, max_points=20, at=[1.63, 1.645])


def test_the_softening_seed_s_upper_branch_has_a_branch_point_where_auto_puts_it(softening):
    _, branch = softening
    kinds = [(b.label, b.type) for b in branch.bifurcations]
    assert kinds[:2] == [("LP1", "fold"), ("BP1", "branch-point")]
    point = next(b for b in branch.bifurcations if b.type == "branch-point")
    assert point.located and 1.626 < point.point.value < 1.678
    others = point.point.multipliers[1:]
    assert np.min(np.abs(others - 1.0)) < 1e-6  # its defining property: a multiplier at +1
    # not a fold: the branch goes on through it in the parameter
    index = next(i for i, p in enumerate(branch.points) if p is point.point)
    assert branch.points[index - 1].value < point.point.value < branch.points[index + 1].value
    assert branch.points[index - 1].stable and not branch.points[index + 1].stable
    document = branch.to_dict()["bifurcations"][1]
    assert document["label"] == "BP1" and document["located"] is True


def _offset_after(case, point, speed: float) -> tuple[float, float]:
    """The offset ``(max h + min h) / 2`` and the amplitude of h over the final stretch of a run
    from the cycle at ``speed`` pushed off its symmetry (h + 1e-3): an independent time
    integration, no continuation involved (a symmetric cycle has no offset)."""
    start = point.states[0].copy()
    start[0] += 1e-3
    run = ah.simulate(
        case, speed=speed, t_end=4000.0, initial_state=start, method="dop853", rtol=1e-10
    )
    assert run.status == "completed"
    h = ah.window_summary(run, 1000.0)["extrema"]["h"]
    return (h["max"] + h["min"]) / 2, (h["max"] - h["min"]) / 2


def test_past_the_branch_point_a_time_integration_leaves_the_symmetric_cycle(softening):
    """Just below the branch point the pushed symmetric cycle returns to itself (no offset); just
    above it the motion settles on an asymmetric cycle (an offset of 3 % of its amplitude): the
    stable cycles the branch point leads to, which a harvester would sit on (further up, at 1.66,
    they are gone and the motion grows without bound)."""
    case, branch = softening
    users = {round(p.value, 6): p for p in branch.points if p.label == "user"}  # the upper ones
    below_offset, below_amplitude = _offset_after(case, users[1.63], 1.63)
    above_offset, above_amplitude = _offset_after(case, users[1.645], 1.645)
    assert abs(below_offset) < 1e-6 * below_amplitude
    assert abs(above_offset) > 0.01 * above_amplitude


def test_the_branch_command_labels_the_branch_point():
    result = CliRunner().invoke(
        main,
        ["branch", "seed-quasi-steady", "--set", "structure.delta=-10", "--to", "1.3"]
        + ["--max-points", "14"],
    )
    assert "BP1 branch-point at 1.63" in result.stdout, result.output
    document = json.loads(
        CliRunner()
        .invoke(
            main,
            ["branch", "seed-quasi-steady", "--set", "structure.delta=-10", "--to", "1.3"]
            + ["--max-points", "14", "--json"],
        )
        .stdout
    )
    assert [b["label"] for b in document["bifurcations"]][:2] == ["LP1", "BP1"]


def test_a_branch_whose_cycles_outgrow_the_shooting_ends_honestly():
    """The softening seed's upper branch as its period grows towards a loop through the
    non-trivial equilibria: the monodromy's largest multiplier passes 1e13 and its trivial one
    leaves 1. The branch ends "inaccurate" before the false tori and the garbage point of
    amplitude 5e24 that were once reported (issue 17); every kept point passes its own check."""
    case = ah.with_overrides(ah.load_case("seed-quasi-steady"), ["structure.delta=-10"])
    branch = ah.continue_cycles(case, stop=2.3, max_points=120)
    assert branch.status == "inaccurate" and "not kept" in branch.message
    assert all(abs(p.multipliers[0] - 1.0) <= 1e-3 for p in branch.points)
    assert max(p.amplitude["h"] for p in branch.points) < 1.0
    assert [b.type for b in branch.bifurcations] == ["fold", "branch-point"]
    trivial = branch.to_dict()["points"][-1]["trivial_multiplier"]
    assert trivial == [branch.points[-1].multipliers[0].real, branch.points[-1].multipliers[0].imag]


def _offset(point) -> tuple[float, float]:
    low, high = point.extrema["h"]
    return (high + low) / 2, (high - low) / 2


def test_a_switch_at_the_branch_point_follows_the_asymmetric_cycles(softening):
    """From BP1 onto the crossing branch, both ways: mirror-image cycles (offsets opposite, the
    same amplitude and period), stable from the branch point to a period doubling; at 1.645 the
    cycle is the one the independent time integration settles on (its offset and amplitude)."""
    case, branch = softening
    symmetric = next(b for b in branch.bifurcations if b.label == "BP1").point
    assert abs(_offset(symmetric)[0]) < 1e-8 * _offset(symmetric)[1]
    sides = [ah.switch_branch(branch, "BP1", stop=1.66, side=s, at=[1.645]) for s in (1, -1)]
    cycles = [next(p for p in other.points if p.label == "user") for other in sides]
    (offset_a, amplitude_a), (offset_b, amplitude_b) = (_offset(c) for c in cycles)
    assert offset_a == pytest.approx(-offset_b, rel=1e-8)
    assert amplitude_a == pytest.approx(amplitude_b, rel=1e-10)
    assert cycles[0].period == pytest.approx(cycles[1].period, rel=1e-10)
    for other in sides:
        assert other.points[0].value > 1.6378 and all(p.stable for p in other.points[:4])
        doubling = [b for b in other.bifurcations if b.type == "period-doubling"]
        assert [b.label for b in doubling] == ["PD1"] and 1.645 < doubling[0].point.value < 1.66
    users = {round(p.value, 6): p for p in branch.points if p.label == "user"}
    start = users[1.645].states[0].copy()
    start[0] += 1e-3
    run = ah.simulate(case, speed=1.645, t_end=4000.0, initial_state=start, method="dop853")
    settled = ah.window_summary(run, 1000.0)["extrema"]["h"]
    offset, amplitude = (settled["max"] + settled["min"]) / 2, (settled["max"] - settled["min"]) / 2
    assert amplitude == pytest.approx(amplitude_a, rel=1e-6)
    assert abs(offset) == pytest.approx(abs(offset_a), rel=1e-5)


def test_a_switch_names_what_it_cannot_start_from(softening):
    _, branch = softening
    with pytest.raises(ah.ParameterError, match="its branch points are BP1"):
        ah.switch_branch(branch, "LP1", stop=1.7)
    with pytest.raises(ah.ParameterError, match="side = 2"):
        ah.switch_branch(branch, "BP1", stop=1.7, side=2)


def test_the_branch_command_switches_at_a_branch_point():
    runner = CliRunner()
    base = ["branch", "seed-quasi-steady", "--set", "structure.delta=-10", "--to", "1.3"]
    base += ["--max-points", "16"]
    result = runner.invoke(main, [*base, "--switch", "BP1", "--switch-to", "1.66", "--json"])
    assert result.exit_code == 0, result.output
    document = json.loads(result.stdout)
    assert document["message"].startswith("from BP1 at 1.6378")
    assert [b["label"] for b in document["bifurcations"]] == ["PD1"]
    low, high = document["points"][0]["extrema"]["h"]
    assert abs(high + low) > 1e-3  # an asymmetric cycle
    alone = runner.invoke(main, [*base, "--switch", "BP1"])
    assert alone.exit_code == 2 and "--switch-to" in alone.output
