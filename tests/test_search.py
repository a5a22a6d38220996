"""The paper's sequential search (Eq. 5) and its relation to the Hopf speed."""

import dataclasses

import numpy as np
import pytest

from aeroharvest.analysis.time.search import SearchSettings, nonlinear_flutter_search

from .independent.results import stored_preset_flutter


def test_linear_search_converges_to_the_hopf_speed_as_the_tolerance_falls(seed_qs):
    linear = dataclasses.replace(
        seed_qs, structure=dataclasses.replace(seed_qs.structure, delta=0.0)
    )
    gaps = []
    for tolerance in (1e-3, 1e-5, 1e-7):
        result = nonlinear_flutter_search(linear, SearchSettings(tolerance=tolerance, t_end=3000.0))
        assert result.status == "found"
        gaps.append(abs(result.difference))
    assert gaps[0] > gaps[1]
    assert gaps[2] < 2e-5  # the bracket's width, speed_tol = 1e-5, bounds it


def test_search_reports_settings_and_hopf_speed(seed_qs):
    result = nonlinear_flutter_search(seed_qs)
    data = result.to_dict()
    assert data["nonlinear_flutter_speed"] == result.speed
    # the independent implementation's flutter speed of this preset (reference_values.toml)
    expected = stored_preset_flutter("seed-quasi-steady")["speed"]
    assert data["hopf_speed"] == pytest.approx(expected, rel=1e-13)
    assert data["settings"]["tolerance"] == 1e-3 and data["settings"]["signal"] == "h"
    # delta h^3 leaves the Hopf point in place; the criterion fires above it
    assert result.speed > result.hopf_speed


def test_search_that_fires_at_the_start_says_so(seed_qs):
    result = nonlinear_flutter_search(seed_qs, SearchSettings(tolerance=0.5, start_speed=1.0))
    assert result.status == "fired-at-start" and result.speed is None
    assert "start_speed" in result.message


def _last_two_peaks(run, label):
    """The last two maxima of ``label`` in a time history, found here: on SciPy's cubic Hermite
    spline of the samples and their derivatives, where its slope falls through zero."""
    from scipy.interpolate import CubicHermiteSpline

    x, dx = run[label], run.derivative[:, run.labels.index(label)]
    falling = np.nonzero((dx[:-1] > 0) & (dx[1:] <= 0))[0][-2:]
    values = []
    for k in falling:
        piece = CubicHermiteSpline(run.t[k : k + 2], x[k : k + 2], dx[k : k + 2])
        roots = [r for r in piece.derivative().roots() if run.t[k] <= r <= run.t[k + 1]]
        values.append(max(float(piece(r)) for r in roots))
    return values


def _criterion_holds(case, speed, settings):
    """Eq. (5) evaluated from a plain simulate run of ``case`` (not from the search's records)."""
    from aeroharvest import simulate

    run = simulate(case, speed=speed, t_end=settings.t_end, integrator=settings.integrator)
    assert run.status == "completed"
    before, last = _last_two_peaks(run, settings.signal)
    return abs(last - before) <= settings.tolerance * (abs(last) if settings.relative else 1.0)


def test_reported_speed_has_the_defining_property(seed_qs):
    settings = SearchSettings(t_end=500.0)
    result = nonlinear_flutter_search(seed_qs, settings)
    assert result.status == "found"
    # the criterion holds at the reported speed and not speed_tol below it
    assert _criterion_holds(seed_qs, result.speed, settings)
    assert not _criterion_holds(seed_qs, result.speed - settings.speed_tol, settings)
    # nor at any speed of the sequential grid below it
    grid = settings.start_speed + settings.speed_step * np.arange(100)
    below = grid[grid < result.speed - settings.speed_tol]
    assert len(below) > 10
    assert not any(_criterion_holds(seed_qs, u, settings) for u in below)


def test_lock_step_search_equals_one_case_at_a_time(seed_qs):
    from aeroharvest.analysis.time.search import nonlinear_flutter_search_batch

    linear = dataclasses.replace(
        seed_qs, structure=dataclasses.replace(seed_qs.structure, delta=0.0)
    )
    cases = [seed_qs, linear, dataclasses.replace(seed_qs, harvester=None)]
    for settings in (
        SearchSettings(t_end=300.0),
        SearchSettings(t_end=300.0, tolerance=0.5),
        SearchSettings(t_end=300.0, max_speed=1.5),
    ):
        together = nonlinear_flutter_search_batch(cases, settings)
        for case, batch in zip(cases, together, strict=True):
            alone = nonlinear_flutter_search(case, settings)
            assert (batch.speed, batch.status, batch.hopf_speed) == (
                alone.speed,
                alone.status,
                alone.hopf_speed,
            )
            assert batch.evaluations == alone.evaluations
    assert {
        r.status
        for r in nonlinear_flutter_search_batch(cases, SearchSettings(t_end=300.0, max_speed=1.5))
    } == {"not-found"}


@pytest.mark.parametrize("method", ["rkf45", "dop853"])
def test_search_with_an_adaptive_integrator_and_an_absolute_tolerance(seed_qs, method):
    from aeroharvest import IntegratorSettings
    from aeroharvest.analysis.time.search import nonlinear_flutter_search_batch

    integrator = IntegratorSettings(method=method, rtol=1e-10, atol=1e-12)
    settings = SearchSettings(
        relative=False, tolerance=1e-4, t_end=300.0, start_speed=2.0, integrator=integrator
    )
    result = nonlinear_flutter_search(seed_qs, settings)
    assert result.status == "found" and result.settings.integrator.method == method
    # the defining property, with E absolute, from runs of the same integrator
    assert _criterion_holds(seed_qs, result.speed, settings)
    assert not _criterion_holds(seed_qs, result.speed - settings.speed_tol, settings)
    # the lock-step search takes these runs one at a time, to the same result
    (batch,) = nonlinear_flutter_search_batch([seed_qs], settings)
    assert (batch.speed, batch.status) == (result.speed, result.status)


# --- runs that fail -------------------------------------------------------------------------------

SOFTENING = ["structure.delta=-10"]  # above some speed every run passes the displacement bound


def _runs(settings):
    """How many runs the sequential part of a search makes: every grid speed up to max_speed."""
    return 1 + int(np.floor((settings.max_speed - settings.start_speed) / settings.speed_step))


def test_a_search_whose_every_run_fails_says_so_with_a_status_of_its_own(seed_qs):
    from aeroharvest import status, with_overrides
    from aeroharvest.analysis.time.search import nonlinear_flutter_search_batch

    case = with_overrides(seed_qs, SOFTENING)
    settings = SearchSettings(t_end=300.0, start_speed=2.3)
    result = nonlinear_flutter_search(case, settings)
    assert result.status == "runs-failed" and result.speed is None
    assert status.exit_code(result.status) == 4  # no answer could be established
    runs = _runs(settings)
    assert f"{runs} of {runs} runs ended out-of-bounds (speed 2.3 to 10)" in result.message
    assert "search.max_speed" in result.message  # and what to change
    (batch,) = nonlinear_flutter_search_batch([case], settings)
    assert (batch.status, batch.message) == (result.status, result.message)


def test_a_search_whose_runs_partly_fail_counts_them(seed_qs):
    from aeroharvest import simulate, with_overrides

    case = with_overrides(seed_qs, SOFTENING)
    settings = SearchSettings(t_end=300.0, start_speed=1.0, max_speed=3.0, speed_step=0.25)
    result = nonlinear_flutter_search(case, settings)
    # subcritical: from h = alpha = 0.1 the motion escapes from 2.0 on (a run made here, not
    # the search's); the search bisects into 1.75 to 2.0 and counts its escaping runs
    assert simulate(case, speed=2.0, t_end=300.0).status == "out-of-bounds"
    assert simulate(case, speed=1.75, t_end=300.0).status == "completed"
    assert result.status == "found" and 1.75 < result.speed < 2.0
    failed = sorted(e.speed for e in result.evaluations if e.status != "completed")
    assert (
        failed
        and failed[-1] == 2.0
        and all(e.status in ("completed", "out-of-bounds") for e in result.evaluations)
    )
    counted = (
        f"; {len(failed)} of {len(result.evaluations)} runs ended out-of-bounds "
        f"(speed {failed[0]:.6g} to 2)"
    )
    assert counted in result.message
    # found below the Hopf speed with escaping runs above it: the message says what that means
    assert result.speed < result.hopf_speed and "outside the equilibrium's basin" in result.message


def test_a_run_failed_for_a_numerical_reason_does_not_count_as_growth():
    from aeroharvest.analysis.time.search import Evaluation

    assert Evaluation.failed(2.0, "out-of-bounds").difference == np.inf
    for status in ("non-finite", "step-too-small", "max-steps", "fewer than two peaks"):
        assert np.isnan(Evaluation.failed(2.0, status).difference)
    # the logic alone: a bisection on the sign of D that meets such a run stops and the scan
    # goes on (it used to take the run for growth and bisect towards it)
    from aeroharvest.analysis.time.search import search_steps

    steps = search_steps(SearchSettings(start_speed=1.0, max_speed=2.0, speed_step=0.25))
    assert next(steps) == 1.0
    assert steps.send(Evaluation(1.0, 1.0, -2.0, 1.0, "completed")) == 1.25
    assert steps.send(Evaluation(1.25, 1.0, 2.0, 1.0, "completed")) == 1.125
    assert steps.send(Evaluation.failed(1.125, "step-too-small")) == 1.5


def test_runs_with_fewer_than_two_peaks_are_counted_and_alone_are_a_failure(seed_qs):
    from aeroharvest.analysis.time.search import nonlinear_flutter_search_batch

    # the plunge period is about 10: in t_end = 12 a run has one peak
    settings = SearchSettings(t_end=12.0, start_speed=1.0, max_speed=2.0, speed_step=0.25)
    for result in (
        nonlinear_flutter_search(seed_qs, settings),
        *nonlinear_flutter_search_batch([seed_qs], settings),
    ):
        assert result.status == "runs-failed"
        assert "5 of 5 runs had fewer than two peaks (speed 1 to 2)" in result.message
        assert "raise search.t_end" in result.message


def test_the_command_line_exits_4_when_every_run_failed():
    import json

    from click.testing import CliRunner

    from aeroharvest.cli import main

    args = ["search", "seed-quasi-steady", "--set", "structure.delta=-10", "--start", "2.3"]
    result = CliRunner().invoke(main, [*args, "--t-end", "300", "--json"])
    assert result.exit_code == 4, result.output
    data = json.loads(result.stdout)
    assert data["status"] == "runs-failed" and "ended out-of-bounds" in data["message"]


def test_a_dense_output_run_gives_its_peaks_on_its_own_interpolant(seed_qs):
    # DOP853's steps are far longer than a cubic Hermite bridges: Eq. (5)'s D is taken on the
    # method's own 7th-order interpolant (issue 16), checked against a far finer run
    from aeroharvest import simulate
    from aeroharvest.analysis.time.peaks import peaks, peaks_of
    from aeroharvest.analysis.time.search import peak_objective
    from aeroharvest.integrators import IntegratorSettings

    settings = SearchSettings(t_end=200.0, integrator=IntegratorSettings(method="dop853"))
    found = peak_objective(seed_qs, 2.1, settings)
    run = simulate(seed_qs, speed=2.1, t_end=200.0, method="dop853")
    dense = peaks_of(run, "h").values
    assert (found.last_peak, found.difference) == (dense[-1], dense[-1] - dense[-2])
    fine = simulate(
        seed_qs, speed=2.1, t_end=200.0, method="scipy-dop853", rtol=1e-13, atol=1e-15,
        max_step=0.005,
    )  # fmt: skip
    reference = peaks(fine.t, fine["h"], fine.derivative[:, 0]).values
    hermite = peaks(run.t, run["h"], run.derivative[:, 0]).values
    assert np.max(np.abs(dense - reference)) < 1e-10
    assert np.max(np.abs(hermite - reference)) > 1e3 * np.max(np.abs(dense - reference))
