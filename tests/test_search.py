"""The paper's sequential search (Eq. 5) and its relation to the Hopf speed."""

import dataclasses

import pytest

from aeroharvest.analysis.search import SearchSettings, nonlinear_flutter_search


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
    assert data["hopf_speed"] == pytest.approx(2.01674479074024, rel=1e-12)
    assert data["settings"]["tolerance"] == 1e-3 and data["settings"]["signal"] == "h"
    # delta h^3 leaves the Hopf point in place; the criterion fires above it
    assert result.speed > result.hopf_speed


def test_search_that_fires_at_the_start_says_so(seed_qs):
    result = nonlinear_flutter_search(seed_qs, SearchSettings(tolerance=0.5, start_speed=1.0))
    assert result.status == "fired-at-start" and result.speed is None
    assert "start_speed" in result.message


def test_reported_speed_has_the_defining_property(seed_qs):
    settings = SearchSettings(t_end=500.0)
    result = nonlinear_flutter_search(seed_qs, settings)
    at = [e for e in result.evaluations if e.speed == result.speed]
    assert at and at[0].objective <= 0.0
    below = [e for e in result.evaluations if e.speed < result.speed]
    nearest = max(below, key=lambda e: e.speed)
    assert nearest.objective > 0.0 and result.speed - nearest.speed <= settings.speed_tol
    # and every speed tried below the bracket failed the criterion
    assert all(e.objective > 0 for e in below)


def test_lock_step_search_equals_one_case_at_a_time(seed_qs):
    from aeroharvest.analysis.search import nonlinear_flutter_search_batch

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
