"""A branch in a parameter of its own scale and inside its valid range; its end value and its
user points said plainly where they cannot be reached (issue 18, item 4)."""

from dataclasses import dataclass

import numpy as np
import pytest
from click.testing import CliRunner

import aeroharvest as ah
from aeroharvest.analysis.bifurcation.branch import ContinuationSettings
from aeroharvest.analysis.bifurcation.continuation import continue_family
from aeroharvest.analysis.bifurcation.families import FieldFamily
from aeroharvest.cli import main

from .test_bifurcation import L1, L2, _bautin_normal_form

QS = "seed-quasi-steady"
KAPPA = {"parameter": "harvester.kappa", "speed": 2.05, "hopf_range": (1e-7, 2e-5)}


def test_a_branch_in_kappa_steps_in_kappa_s_own_size_and_agrees_with_lco():
    """kappa is about 5e-6: the first cycle is start_offset |kappa_H| from the Hopf point (not
    1e-3 from it, at kappa < 0), and the cycle at the end value is the one lco finds there."""
    branch = ah.continue_cycles(QS, stop=4e-6, **KAPPA)
    assert branch.status == "reached", branch.message
    kappa_h = branch.hopf.value
    first = branch.points[0].value
    assert kappa_h - first == pytest.approx(1e-3 * kappa_h, rel=1e-12)
    values = branch.values()
    assert np.all(values > 0) and np.all(np.diff(values) < 0)  # cycles below kappa_H only
    end = branch.points[-1]
    assert end.label == "end" and end.value == 4e-6
    case = ah.with_overrides(ah.load_case(QS), ["harvester.kappa=4e-6"])
    reference = ah.limit_cycle(case, speed=2.05)
    assert end.period == pytest.approx(reference.period, rel=1e-6)
    for label in ("h", "alpha", "v"):
        assert end.amplitude[label] == pytest.approx(reference.amplitude[label], rel=1e-5)


def test_a_branch_reaches_an_end_value_on_the_edge_of_the_range():
    """kappa = 0 is allowed (no coupling): the branch ends on it, with the cycle there."""
    branch = ah.continue_cycles(QS, stop=0.0, **KAPPA)
    assert branch.status == "reached", branch.message
    assert branch.points[-1].value == 0.0 and branch.points[-1].label == "end"
    assert all(p.value >= 0 for p in branch.points)


@dataclass(frozen=True, eq=False)
class _BoundedBelow(FieldFamily):
    """The Bautin normal form whose parameter may not go below ``lowest``."""

    lowest: float = -0.2

    def admits(self, value):
        return None if value >= self.lowest else f"mu = {value:g} is below {self.lowest:g}"


def test_a_branch_ends_at_the_edge_of_the_parameter_s_valid_range_on_its_closed_form():
    """The family refuses mu < -0.2, before the fold at -1/4: the branch ends on the edge with
    the status that says so, its last cycle on the closed form mu = -L1 r^2 - L2 r^4."""
    r, m = 0.1, 4
    t = np.arange(m) * 2 * np.pi / m
    trace = continue_family(
        _BoundedBelow(fields=_bautin_normal_form, labels=("x", "y")),
        np.column_stack([r * np.cos(t), r * np.sin(t)]),
        2 * np.pi,
        -L1 * r**2 - L2 * r**4,
        stop=0.1,
        direction=-1.0,
        settings=ContinuationSettings(steps_per_segment=200, parameter_scale=0.25),
    )
    assert trace.status == "edge-of-range", trace.message
    assert "mu = " in trace.message and "below -0.2" in trace.message
    assert all(p.value >= -0.2 for p in trace.points) and not trace.bifurcations
    last = trace.points[-1]
    assert last.value == pytest.approx(-0.2, abs=1e-8)
    radius = last.amplitude["x"]
    assert abs(last.value + L1 * radius**2 + L2 * radius**4) < 1e-8


def test_an_end_value_on_the_side_without_cycles_is_said_to_be_unreachable():
    """The Hopf point in kappa is supercritical with its cycles below it: an end value above
    cannot be reached from there; the branch runs down to kappa = 0 and says so."""
    branch = ah.continue_cycles(QS, stop=1e-5, **KAPPA)
    assert branch.status == "unreachable"
    assert branch.status.code == 3
    assert "stop = 1e-05 lies above the Hopf point" in branch.message
    assert "edge of the valid range of harvester.kappa" in branch.message
    assert all(p.value >= 0 for p in branch.points)


def test_user_points_are_merged_and_those_out_of_reach_are_named():
    """Repeated values give one point, the end value's is the end point, and the values the
    branch never passed (above its end, below its Hopf point) are named."""
    branch = ah.continue_cycles(QS, stop=2.06, at=[2.05, 2.05, 2.06, 2.3, 1.9])
    labels = [(p.value, p.label) for p in branch.points if p.label]
    assert labels == [(2.05, "user"), (2.06, "end")]
    assert branch.status == "reached"
    assert "at = 2.3, 1.9 not reached: the branch spans speed = 2.01" in branch.message


def test_an_end_value_or_user_point_outside_the_key_s_range_is_an_input_error():
    for stop, at in ((-1e-6, ()), (4e-6, (-2e-6,))):
        with pytest.raises(ah.ParameterError, match="harvester.kappa = -"):
            ah.continue_cycles(QS, stop=stop, at=at, **KAPPA)


def test_cli_branch_in_kappa_runs_and_says_what_was_not_reached():
    result = CliRunner().invoke(
        main,
        [
            "branch",
            QS,
            "--param",
            "harvester.kappa",
            "--speed",
            "2.05",
            "--hopf-range",
            "1e-7:2e-5",
            "--to",
            "4e-6",
            "--at",
            "5e-6,5e-6,9e-6",
        ],
    )
    assert result.exit_code == 0, result.output
    rows = [line for line in result.output.splitlines() if line.endswith(" user")]
    assert len(rows) == 1
    assert "at = 9e-06 not reached" in result.output


def test_a_hopf_point_in_a_key_of_nanoscale_has_its_crossing_rate():
    """harvester.eta is about 4e-9 (A holds 1/eta): a difference step of 1e-6 left its range
    (eta < 0, reported as the user's mistake). sigma = dRe(lambda)/d eta, against differences
    of the critical eigenvalue at +-1e-4 of eta_H."""
    point = ah.hopf(QS, "harvester.eta", speed=2.05, range=(1e-9, 1e-7))
    assert point.status == "found"
    eta = point.value

    def growth(value):
        case = ah.with_overrides(ah.load_case(QS), [f"harvester.eta={value!r}"])
        eigenvalues = np.linalg.eigvals(ah.AeroelasticSystem(case).state_matrix(2.05))
        return eigenvalues[np.argmin(abs(eigenvalues.imag - point.frequency))].real

    rate = (growth(eta * (1 + 1e-4)) - growth(eta * (1 - 1e-4))) / (2e-4 * eta)
    assert abs(growth(eta)) < 1e-9
    assert point.crossing_rate == pytest.approx(rate, rel=1e-6)
