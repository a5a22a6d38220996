"""Sweeps: equal to point-by-point, resumable without recomputation, failures recorded, Dask."""

import json
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import xarray as xr

import aeroharvest.sweeps as sweep_module
from aeroharvest import ParameterError, flutter, with_overrides
from aeroharvest.analysis.cycles.limit_cycle import limit_cycle
from aeroharvest.sweeps import parse_range, sweep

KAPPAS = [2e-6, 5e-6, 8e-6]
LAMS = [1e8, 0.48e9, 2e9]


def test_sweep_equals_points_computed_one_by_one(seed_qs):
    data = sweep(
        seed_qs,
        {"harvester.kappa": KAPPAS, "harvester.lam": LAMS},
        "flutter",
        workers=2,
        batch_size=2,
        progress=False,
    )
    assert data["flutter_speed"].dims == ("harvester.kappa", "harvester.lam")
    for i, kappa in enumerate(KAPPAS):
        for j, lam in enumerate(LAMS):
            case = with_overrides(seed_qs, [f"harvester.kappa={kappa!r}", f"harvester.lam={lam!r}"])
            assert data["flutter_speed"].values[i, j] == flutter(case).speed
    assert json.loads(data.attrs["case"])["harvester"]["kappa"] == 5e-6


def test_lco_sweep_over_speed_matches_limit_cycle(seed_qs):
    data = sweep(seed_qs, {"speed": [1.5, 2.1]}, "lco", workers=1, progress=False)
    assert list(data["status"].values) == ["decaying", "limit-cycle"]
    direct = limit_cycle(seed_qs, speed=2.1)
    assert data["P_e"].values[1] == direct.power["P_e"]
    assert data["amplitude_h"].values[1] == direct.amplitude["h"]
    assert np.isnan(data["P_e"].values[0])


def test_failing_point_is_recorded_and_the_sweep_goes_on(seed_qs):
    # x_alpha = 1 is allowed with beta = 10 but not with beta = 2.594 (x_alpha^2 < beta r_alpha^2):
    # each value is valid somewhere, so only the one bad combination fails, as a recorded point
    vary = {"structure.x_alpha": [0.25, 1.0], "structure.beta": [2.594, 10.0]}
    data = sweep(seed_qs, vary, "flutter", workers=1, progress=False)
    assert data["status"].values.tolist() == [["flutter", "flutter"], ["error", "flutter"]]
    assert "structure.x_alpha" in data["message"].values[1, 0]
    assert np.isnan(data["flutter_speed"].values[1, 0])
    assert np.isfinite(data["flutter_speed"].values[1, 1])


@pytest.mark.parametrize(
    "vary,words",
    [
        ({"harvester.lam": [1e8, -1.0, 1e9]}, ["harvester.lam = -1.0", "> 0", "vary key"]),
        ({"harvester.kappa": [1e-6, float("nan")]}, ["harvester.kappa = nan", "finite"]),
        ({"structure.x_alpha": [0.25, 5.0]}, ["structure.x_alpha = 5.0", "mass matrix"]),
        ({"harvester.kappa": [1e-6, 2e-6, 1e-6]}, ["harvester.kappa", "1e-06", "2 times"]),
        ({"harvester.kappa": []}, ["non-empty"]),
        ({"harvester.kappa": [[1e-6, 2e-6]]}, ["1-D"]),
    ],
)
def test_a_value_no_case_allows_is_refused_before_anything_runs(seed_qs, vary, words):
    with pytest.raises(ParameterError) as info:
        sweep(seed_qs, vary, "flutter", workers=1, progress=False)
    for word in words:
        assert word in str(info.value)


def test_values_of_a_harvester_key_need_a_harvester(seed_qs):
    import dataclasses

    bare = dataclasses.replace(
        seed_qs, harvester=None, initial=dataclasses.replace(seed_qs.initial, v=0.0)
    )
    with pytest.raises(ParameterError, match="has no harvester"):
        sweep(bare, {"harvester.kappa": KAPPAS}, "flutter", progress=False)
    with pytest.raises(ParameterError, match=r"speed = -1.0 .*vary key 'speed'"):
        sweep(seed_qs, {"speed": [1.0, -1.0]}, "lco", progress=False)


def test_bad_sweep_arguments_say_what_is_wrong(seed_qs):
    with pytest.raises(ParameterError, match="speed.*'lco' and 'response' only"):
        sweep(seed_qs, {"speed": [1.0]}, "flutter")
    with pytest.raises(ParameterError, match="not a numeric case key"):
        sweep(seed_qs, {"harvester.kapa": [1.0]}, "flutter")
    with pytest.raises(ParameterError, match="needs 'speed'"):
        sweep(seed_qs, {"harvester.kappa": [1e-6]}, "lco")
    with pytest.raises(ParameterError, match="quantity"):
        sweep(seed_qs, {"harvester.kappa": [1e-6]}, "power")
    with pytest.raises(ParameterError, match="start:stop:count"):
        parse_range("1:2")


def test_resume_computes_only_the_missing_points(seed_qs, tmp_path, monkeypatch):
    store = tmp_path / "s.nc"
    vary = {"harvester.kappa": np.linspace(2e-6, 1e-5, 6), "harvester.lam": LAMS}
    full = sweep(seed_qs, vary, "flutter", workers=1, progress=False)
    # A first run that dies after two batches: the store keeps them.
    calls = []
    real = sweep_module.run_batch

    def dying(plan, indices):
        if len(calls) == 2:
            raise KeyboardInterrupt
        calls.append(list(indices))
        return real(plan, indices)

    monkeypatch.setattr(sweep_module, "run_batch", dying)
    with pytest.raises(KeyboardInterrupt):
        sweep(seed_qs, vary, "flutter", store=store, workers=1, batch_size=3, progress=False)
    assert not store.exists()
    done = {i for batch in calls for i in batch}
    assert len(done) == 6
    # The rerun computes exactly the rest.
    second = []

    def counting(plan, indices):
        second.append(list(indices))
        return real(plan, indices)

    monkeypatch.setattr(sweep_module, "run_batch", counting)
    resumed = sweep(seed_qs, vary, "flutter", store=store, workers=1, batch_size=3, progress=False)
    recomputed = {i for batch in second for i in batch}
    assert recomputed.isdisjoint(done) and len(recomputed) + len(done) == 18
    xr.testing.assert_identical(resumed, full)
    assert store.exists() and not store.with_name("s.nc.partial").exists()
    xr.testing.assert_identical(xr.load_dataset(store), full)


def test_a_killed_sweep_process_resumes_to_the_same_result(seed_qs, tmp_path):
    store = tmp_path / "k.nc"
    args = [
        sys.executable,
        "-m",
        "aeroharvest",
        "sweep",
        "seed-quasi-steady",
        "--vary",
        "harvester.kappa=2e-6:1e-5:40",
        "--quantity",
        "flutter",
        "--workers",
        "1",
        "--batch-size",
        "1",
        "--out",
        str(store),
    ]
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    partial = store.with_name("k.nc.partial")
    deadline = time.time() + 60
    while time.time() < deadline and len(list(partial.glob("batch-*.nc"))) < 3:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    if store.exists():
        pytest.skip("the sweep finished before it could be killed")
    written = len(list(partial.glob("batch-*.nc")))
    assert 3 <= written < 40
    result = subprocess.run(args, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    uninterrupted = sweep(
        seed_qs,
        {"harvester.kappa": np.linspace(2e-6, 1e-5, 40)},
        "flutter",
        workers=1,
        progress=False,
    )
    xr.testing.assert_identical(xr.load_dataset(store), uninterrupted)


def test_a_store_of_another_sweep_is_not_mixed_in(seed_qs, tmp_path, monkeypatch):
    store = tmp_path / "m.nc"
    partial = store.with_name("m.nc.partial")
    partial.mkdir()
    (partial / "manifest.json").write_text(json.dumps({"fingerprint": "something else"}))
    with pytest.raises(ParameterError, match="different, unfinished sweep"):
        sweep(seed_qs, {"harvester.kappa": KAPPAS}, "flutter", store=store, progress=False)


@pytest.mark.slow
def test_dask_backend_gives_the_same_dataset(seed_qs, tmp_path):
    distributed = pytest.importorskip("distributed")
    vary = {"harvester.kappa": KAPPAS, "harvester.lam": LAMS}
    local = sweep(seed_qs, vary, "flutter", workers=1, progress=False)
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        assert len(client.scheduler_info()["workers"]) == 2
        remote = sweep(seed_qs, vary, "flutter", client=client, batch_size=2, progress=False)
        # and from the command line, through the scheduler's address
        from click.testing import CliRunner

        from aeroharvest.cli import main

        out = tmp_path / "dask.nc"
        result = CliRunner().invoke(
            main,
            [
                "sweep",
                "seed-quasi-steady",
                "--vary",
                "harvester.kappa=2e-06,5e-06,8e-06",
                "--vary",
                "harvester.lam=1e8,0.48e9,2e9",
                "--scheduler",
                cluster.scheduler_address,
                "--batch-size",
                "2",
                "--out",
                str(out),
            ],
        )
        assert result.exit_code == 0, result.output
    xr.testing.assert_identical(remote, local)
    from_cli = xr.load_dataset(out)
    np.testing.assert_array_equal(from_cli["flutter_speed"].values, local["flutter_speed"].values)


def test_response_sweep_uses_the_batch_kernel_and_matches_single_runs(seed_qs):
    from aeroharvest import simulate

    vary = {"harvester.kappa": [3e-6, 7e-6], "speed": [1.8, 2.1, 2.3]}
    settings = {"t_end": 100.0, "dt": 0.02, "window": 40.0}
    data = sweep(seed_qs, vary, "response", settings=settings, progress=False)
    assert data["P_e"].dims == ("harvester.kappa", "speed")
    assert set(data["status"].values.ravel()) == {"completed"}
    case = with_overrides(seed_qs, ["harvester.kappa=7e-06"])
    run = simulate(case, speed=2.1, t_end=100.0, dt=0.02)
    window = run.y[-2000:]  # the states after the last 2000 steps
    expected_pe = np.mean(window[:, run.labels.index("v")] ** 2) / case.harvester.lam
    expected_h = np.max(np.abs(window[:, 0]))
    assert data["P_e"].values[1, 1] == pytest.approx(expected_pe, rel=1e-12)
    # max |h| over the window, named for what it is (not lco's half peak-to-peak amplitude_h)
    assert "amplitude_h" not in data
    assert data["max_abs_h"].values[1, 1] == pytest.approx(expected_h, rel=1e-12)
    with pytest.raises(ParameterError, match="whole number of steps"):
        sweep(seed_qs, vary, "response", settings={"window": 40.01}, progress=False)


def test_search_sweep_runs_in_lock_step_and_equals_single_searches(seed_qs):
    from aeroharvest.analysis.time.search import SearchSettings, nonlinear_flutter_search

    vary = {"harvester.kappa": [3e-6, 7e-6], "harvester.lam": [0.48e9, 1.5e9]}
    data = sweep(seed_qs, vary, "search", settings={"t_end": 300.0}, progress=False)
    for i, kappa in enumerate(vary["harvester.kappa"]):
        for j, lam in enumerate(vary["harvester.lam"]):
            case = with_overrides(seed_qs, [f"harvester.kappa={kappa!r}", f"harvester.lam={lam!r}"])
            single = nonlinear_flutter_search(case, SearchSettings(t_end=300.0))
            assert data["nonlinear_flutter_speed"].values[i, j] == single.speed
            assert data["hopf_speed"].values[i, j] == single.hopf_speed
            assert data["status"].values[i, j] == single.status


def test_a_failing_point_of_a_response_sweep_is_recorded(seed_qs):
    data = sweep(
        seed_qs,
        {"structure.x_alpha": [0.25, 1.0], "structure.beta": [2.594, 10.0], "speed": [1.0, 2.0]},
        "response",
        settings={"t_end": 20.0, "window": 10.0},
        progress=False,
    )
    status = data["status"].values
    assert (status[1, 0] == "error").all() and "structure.x_alpha" in data["message"].values[
        1, 0, 0
    ]
    assert (status[0] == "completed").all() and (status[1, 1] == "completed").all()


FALLBACKS = [
    (
        "flutter",
        "aeroharvest.analysis.linear.dispatch.linear_flutter_batch",
        {},
        {"harvester.kappa": KAPPAS},
    ),
    (
        "search",
        "aeroharvest.analysis.time.search.nonlinear_flutter_search_batch",
        {"t_end": 100.0},
        {"harvester.kappa": [3e-6, 7e-6]},
    ),
    (
        "response",
        "aeroharvest.analysis.time.response.response_batch",
        {"t_end": 20.0, "window": 10.0},
        {"harvester.kappa": [3e-6, 7e-6], "speed": [1.8, 2.1]},
    ),
]


@pytest.mark.parametrize("quantity,target,settings,vary", FALLBACKS, ids=[f[0] for f in FALLBACKS])
def test_a_failing_batch_is_computed_one_point_at_a_time_and_the_log_says_why(
    seed_qs, monkeypatch, caplog, quantity, target, settings, vary
):
    import importlib
    import logging

    options = dict(settings=settings, workers=1, batch_size=8, progress=False)
    expected = sweep(seed_qs, vary, quantity, **options)
    module_name, name = target.rsplit(".", 1)
    module = importlib.import_module(module_name)
    real = getattr(module, name)
    sizes = []

    def failing_batches(cases, *args, **kwargs):
        sizes.append(len(cases))
        if len(cases) > 1:
            raise RuntimeError("the batch kernel broke")
        return real(cases, *args, **kwargs)

    monkeypatch.setattr(module, name, failing_batches)
    with caplog.at_level(logging.WARNING, logger="aeroharvest.sweeps"):
        got = sweep(seed_qs, vary, quantity, **options)
    assert max(sizes) > 1  # the batch was tried
    messages = [r.getMessage() for r in caplog.records if r.name == "aeroharvest.sweeps"]
    assert any(
        f"{quantity} batch failed (RuntimeError: the batch kernel broke); one point at a time" in m
        for m in messages
    ), messages
    xr.testing.assert_identical(got, expected)


def test_a_point_that_fails_alone_too_is_recorded_with_the_reason(seed_qs, monkeypatch):
    import aeroharvest.analysis.time.response as response

    def broken(cases, *args, **kwargs):
        raise RuntimeError("the batch kernel broke")

    monkeypatch.setattr(response, "response_batch", broken)
    vary = {"harvester.kappa": [3e-6, 7e-6], "speed": [1.8]}
    settings = {"t_end": 20.0, "window": 10.0}
    data = sweep(
        seed_qs, vary, "response", settings=settings, workers=1, batch_size=8, progress=False
    )
    assert (data["status"].values == "error").all()
    assert all("RuntimeError: the batch kernel broke" in m for m in data["message"].values.ravel())


def test_response_batch_builds_each_case_signature_once(monkeypatch):
    """A sweep repeats each case at many speeds: its kernel key (which builds the case's system)
    is computed once per distinct case, not once per (case, speed)."""
    import dataclasses

    from aeroharvest import ResponseSettings, presets, response_batch
    from aeroharvest.analysis import grouping
    from aeroharvest.analysis.time import response as response_module

    calls = []
    original = grouping.kernel_key

    def counting(case, systems=None):
        calls.append(case)
        return original(case, systems)

    monkeypatch.setattr(grouping, "kernel_key", counting)
    case = presets.seed_quasi_steady()
    other = dataclasses.replace(case, harvester=dataclasses.replace(case.harvester, kappa=3e-6))
    settings = ResponseSettings(t_end=1.0, dt=0.02, window=0.5)
    built = []
    original_system = response_module.AeroelasticSystem

    def counting_systems(case):
        built.append(case)
        return original_system(case)

    monkeypatch.setattr(response_module, "AeroelasticSystem", counting_systems)
    rows = response_batch([case] * 20 + [other] * 20, [1.5] * 40, settings)
    assert len(rows) == 40
    assert len(calls) == 2
    assert not built  # the batch reuses the systems its grouping built for the keys
