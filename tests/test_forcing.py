"""A harmonic plunge force or base acceleration in the time domain (issue 20, item 3): closed forms
in vacuum, the independent absolute-coordinate response, the exact frequency response, the energy
balance of the window's means, case files in both unit systems, and the command line."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

import aeroharvest as ah
from aeroharvest.cli import main
from aeroharvest.model.forcing import FORCING_LABELS, Forcing
from aeroharvest.validation import ParameterError
from tests.independent.model import Section

BETA, ZETA = 2.5, 0.05
ACCURATE = {"method": "dop853", "rtol": 1e-11, "atol": 1e-14}


def _no_air(forcing: Forcing, harvester: ah.Harvester | None = None) -> ah.Case:
    """A single degree of freedom in vacuum (x_alpha = 0, mu = 1e12: the air 1e-12 of it)."""
    return ah.Case(
        structure=ah.Structure(
            beta=BETA, x_alpha=0.0, r_alpha=0.5, gamma=1.3, zeta_h=ZETA, zeta_alpha=0.02
        ),
        aero=ah.UnsteadyAerodynamics(mu=1e12, a=-0.4),
        harvester=harvester,
        forcing=forcing,
    )


def _seed(name: str, forcing: Forcing) -> ah.Case:
    """A seed preset made linear, at rest, with ``forcing``."""
    case = ah.load_case(name)
    return dataclasses.replace(
        case,
        structure=dataclasses.replace(case.structure, delta=0.0),
        initial=ah.InitialConditions(),
        forcing=forcing,
    )


def _settled(case: ah.Case, speed: float, t_end: float = 2500.0, window: float = 400.0) -> dict:
    run = ah.simulate(case, speed=speed, t_end=t_end, **ACCURATE)
    assert run.status == "completed"
    summary = ah.window_summary(run, window)
    assert summary is not None
    return summary


@pytest.mark.parametrize("kind", ["plunge_force", "base_acceleration"])
def test_a_single_degree_of_freedom_settles_on_its_closed_form(kind):
    """beta h'' + zeta h' + h = f cos(W t), or = -beta a cos(W t) for the mount's acceleration
    (h relative to it): the amplitude f / |1 - beta W^2 + i zeta W| (beta a / ... ), and the
    mean power the forcing puts in is what the damper takes."""
    w, amplitude = 0.55, 2e-3
    summary = _settled(_no_air(Forcing(frequency=w, **{kind: amplitude})), 0.0)
    gain = BETA if kind == "base_acceleration" else 1.0
    closed = gain * amplitude / abs(1.0 - BETA * w**2 + 1j * ZETA * w)
    assert summary["extrema"]["h"]["max"] == pytest.approx(closed, rel=1e-8)
    assert summary["extrema"]["h"]["min"] == pytest.approx(-closed, rel=1e-8)
    assert abs(summary["extrema"]["alpha"]["max"]) < 1e-12
    means = summary["window_means"]
    assert means["P_h"] == pytest.approx(ZETA * (w * closed) ** 2 / 2, rel=1e-8)
    assert means["P_forcing"] == pytest.approx(means["P_h"] + means["P_alpha"], rel=1e-8)
    assert summary["window_change"] < 1e-8


def test_the_window_balances_the_power_put_in_with_a_harvester():
    """In vacuum the forcing's mean power goes to the damper and the load: P_forcing = P_h + P_e,
    each equal to the exact frequency response's."""
    harvester = ah.Harvester(kappa=0.3, lam=2.0, eta=0.5)
    case = _no_air(Forcing(frequency=0.7, plunge_force=1e-3), harvester)
    summary = _settled(case, 0.0)
    means = summary["window_means"]
    assert means["P_forcing"] == pytest.approx(
        means["P_h"] + means["P_alpha"] + means["P_e"], rel=1e-8
    )
    exact = ah.frequency_response(case, 0.0, [0.7]).power
    assert means["P_e"] == pytest.approx(exact["P_e"][0] * 1e-6, rel=1e-8)


@pytest.mark.parametrize("name", ["seed-quasi-steady", "seed-unsteady"])
@pytest.mark.parametrize("kind", ["plunge_force", "base_acceleration"])
def test_the_settled_response_in_the_air_is_the_independent_absolute_one(name, kind):
    """Below flutter, the time history settles on the steady response an independent code writes
    in absolute coordinates (inertia and air on the absolute motion, springs and circuit on the
    relative one), and on the exact frequency response (the aerodynamic model's own impedance)."""
    w, speed, amplitude = 0.65, 1.2, 1e-3
    case = _seed(name, Forcing(frequency=w, **{kind: amplitude}))
    summary = _settled(case, speed)
    section = Section.from_dict(case.to_dict())
    independent = section.forced_response(w, speed, **{kind: amplitude})
    exact = ah.frequency_response(case, speed, [w], input=kind)
    for label in ("h", "alpha", "v"):
        assert summary["extrema"][label]["max"] == pytest.approx(abs(independent[label]), rel=1e-8)
        assert abs(exact.responses()[label][0]) * amplitude == pytest.approx(
            abs(independent[label]), rel=1e-10
        )
    lam = case.harvester.lam
    assert summary["window_means"]["P_e"] == pytest.approx(
        abs(independent["v"]) ** 2 / (2 * lam), rel=1e-8
    )


def test_the_phase_states_follow_cos_and_sin_and_restart_where_asked():
    case = _no_air(Forcing(frequency=0.9, plunge_force=1e-3))
    run = ah.simulate(case, speed=0.0, t_end=50.0, **ACCURATE)
    assert run.labels[-2:] == FORCING_LABELS
    np.testing.assert_allclose(run["forcing_cos"], np.cos(0.9 * run.t), atol=1e-9)
    np.testing.assert_allclose(run["forcing_sin"], np.sin(0.9 * run.t), atol=1e-9)
    again = ah.simulate(case, speed=0.0, t_end=10.0, initial_state=run.y[-1], **ACCURATE)
    assert again["forcing_cos"][0] == run["forcing_cos"][-1]
    with pytest.raises(ParameterError, match="forcing's phase then starts at 0"):
        ah.simulate(case, speed=0.0, initial_state=np.zeros(3))


def test_the_batch_response_is_the_frequency_response_over_whole_periods():
    """The batch kernel's means over a window of whole forcing periods (period 10, window 50
    periods) equal the exact ones: the sweeps of a shaker test."""
    w = 2 * math.pi / 10.0
    case = _seed("seed-quasi-steady", Forcing(frequency=w, plunge_force=1e-3))
    rows = ah.response_batch([case], [1.0], ah.ResponseSettings(t_end=2000.0, window=500.0))
    exact = ah.frequency_response(case, 1.0, [w])
    assert rows[0]["status"] == "completed"
    assert rows[0]["P_e"] == pytest.approx(exact.power["P_e"][0] * 1e-6, rel=1e-5)
    # max |h| over the samples: a peak between two misses by at most (W dt / 2)^2 / 2 = 2e-5
    peak = abs(exact.h[0]) * 1e-3
    assert peak * (1 - (w * 0.02 / 2) ** 2 / 2) <= rows[0]["max_abs_h"] <= peak * (1 + 1e-9)
    assert "max_abs_forcing_cos" not in rows[0]


def test_a_march_carries_the_forcing_phase_from_run_to_run():
    w = 0.6
    case = _seed("seed-quasi-steady", Forcing(frequency=w, plunge_force=1e-3))
    settings = ah.MarchSettings(settle_time=1500.0, window=300.0)
    sweep = ah.march(case, [0.8, 1.2], settings)
    exact = ah.frequency_response(case, 1.2, [w])
    assert sweep.up[-1] == pytest.approx(abs(exact.h[0]) * 1e-3, rel=1e-4)


def test_the_stability_analyses_are_of_the_free_section_and_the_cycles_refuse_a_forcing():
    case = _seed("seed-quasi-steady", Forcing(frequency=0.6, plunge_force=1e-3))
    free = dataclasses.replace(case, forcing=None)
    assert ah.linear_flutter(case).speed == ah.linear_flutter(free).speed
    for run in (
        lambda: ah.limit_cycle(case, speed=2.2),
        lambda: ah.nonlinear_flutter_search(case),
        lambda: ah.continue_cycles(case, stop=2.3),
    ):
        with pytest.raises(ParameterError, match=r"has a \[forcing\]") as caught:
            run()
        assert caught.value.field == "forcing"


def test_a_case_file_takes_forcing_and_names_its_mistakes(tmp_path):
    table = ah.case_to_table(ah.load_case("seed-quasi-steady"))
    table["forcing"] = {"frequency": 0.6, "base_acceleration": 2e-3}
    case = ah.case_from_table(table)
    assert case.forcing == Forcing(frequency=0.6, base_acceleration=2e-3)
    assert ah.case_from_table(ah.case_to_table(case)) == case
    with pytest.raises(ParameterError, match="missing the required key forcing.frequency"):
        ah.case_from_table(table | {"forcing": {"plunge_force": 1.0}})
    with pytest.raises(ParameterError, match="unknown key forcing.force"):
        ah.case_from_table(table | {"forcing": {"frequency": 1.0, "force": 1.0}})
    with pytest.raises(ParameterError, match="forcing.frequency = -1.0 is out of range"):
        ah.case_from_table(table | {"forcing": {"frequency": -1.0}})
    plain = ah.load_case("seed-quasi-steady")
    made = ah.with_overrides(plain, ["forcing.frequency=0.7", "forcing.plunge_force=1e-3"])
    assert made.forcing == Forcing(frequency=0.7, plunge_force=1e-3)
    with pytest.raises(ParameterError, match="forcing.frequency"):
        ah.with_overrides(plain, ["forcing.plunge_force=1e-3"])


SI_RIG = """units = "SI"
name = "shaker"
[structure]
b = 0.125
a = -0.4
m_wing = 2.4
m_plunge = 3.1
x_alpha = 0.2
I_alpha = 0.0084
k_h = 1800.0
k_alpha = 5.2
c_h = 1.5
c_alpha = 0.005
[aero]
model = "unsteady"
rho = 1.225
[harvester]
theta = 0.02
C_p = "100 nF"
R = "100 kohm"
[forcing]
frequency = "4 Hz"
"""


def test_an_si_forcing_is_in_hz_newtons_and_metres_per_second_squared(tmp_path):
    """Hand-derived: omega_h = sqrt(1800/2.4); frequency 2 pi 4 / omega_h; a force over
    m omega_h^2 b; an acceleration over omega_h^2 b. The round trip gives the SI keys back."""
    path = tmp_path / "rig.toml"
    path.write_text(SI_RIG + 'plunge_force = "0.3 N"\nbase_acceleration = 0.5\n')
    case = ah.load_case(path)
    omega_h = math.sqrt(1800.0 / 2.4)
    assert case.forcing.frequency == pytest.approx(2 * math.pi * 4 / omega_h, rel=1e-15)
    assert case.forcing.plunge_force == pytest.approx(0.3 / (2.4 * omega_h**2 * 0.125), rel=1e-15)
    assert case.forcing.base_acceleration == pytest.approx(0.5 / (omega_h**2 * 0.125), rel=1e-15)
    back = ah.si_from_case(case)["forcing"]
    assert back == pytest.approx({"frequency": 4.0, "plunge_force": 0.3, "base_acceleration": 0.5})
    path.write_text(SI_RIG.replace('"4 Hz"', '"25 rad/s"'))
    with pytest.raises(ParameterError, match="not an angular rate"):
        ah.load_case(path)
    path.write_text(SI_RIG + 'base_acceleration = "3 N"\n')
    with pytest.raises(ParameterError, match="forcing.base_acceleration"):
        ah.load_case(path)


def _json(result) -> dict:
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def test_simulate_gives_window_means_and_extrema_in_si(tmp_path):
    """The JSON's window means are in W and its extrema in m, rad and V: the exact frequency
    response's (per m/s^2) times the acceleration."""
    path = tmp_path / "rig.toml"
    path.write_text(SI_RIG + "base_acceleration = 0.5\n")
    runner = CliRunner()
    args = ["simulate", str(path), "--speed", "5", "--t-end", "40", "--window", "10", "--json"]
    document = _json(runner.invoke(main, args))
    assert document["units"] == "SI"
    assert document["window"] == pytest.approx([30.0, 40.0], rel=1e-12)
    assert document["si_units"]["window_means"]["P_e"] == "W"
    assert document["si_units"]["extrema"]["h"] == {"min": "m", "max": "m"}
    frf = _json(
        runner.invoke(
            main,
            ["frf", str(path), "--speed", "5", "--frequencies", "4", "--json"]
            + ["--input", "base-acceleration"],
        )
    )
    assert frf["si_units"]["amplitude"]["h"] == "m/(m/s^2)"
    assert document["extrema"]["h"]["max"] == pytest.approx(
        frf["amplitude"]["h"][0] * 0.5, rel=1e-6
    )
    assert document["extrema"]["v"]["max"] == pytest.approx(
        frf["amplitude"]["v"][0] * 0.5, rel=1e-6
    )
    assert document["window_means"]["P_e"] == pytest.approx(frf["power"]["P_e"][0] * 0.25, rel=1e-5)
    text = runner.invoke(main, args[:-1])
    assert text.exit_code == 0
    assert "mean powers over t = 30 to 40 s" in text.stdout and "mW" in text.stdout


# --- the load that maximises the harvested power ----------------------------------------------


def _sdof_power(lam: float, w: float, kappa: float, eta: float, f: float = 1.0) -> float:
    """P_e of the single degree of freedom in vacuum with the circuit, in closed form."""
    s = 1j * w
    h = f / (1.0 - BETA * w**2 + ZETA * s + kappa**2 * s * lam / (1 + s * eta * lam))
    v = -kappa * s * h / (s * eta + 1.0 / lam)
    return abs(v) ** 2 / (2 * lam)


def test_the_optimum_load_of_a_weakly_coupled_harvester_is_one_over_eta_omega():
    """kappa -> 0: P_e is proportional to lambda / (1 + (eta W lambda)^2), largest at 1/(eta W)."""
    w, kappa, eta = 0.8, 1e-3, 0.5
    case = _no_air(
        Forcing(frequency=w, plunge_force=1.0), ah.Harvester(kappa=kappa, lam=1, eta=eta)
    )
    found = ah.optimum_load(
        case, 0.0, np.geomspace(0.1, 100, 13), settings=ah.LoadSettings(tolerance=1e-4)
    )
    assert found.status == "found" and found.response == "forced-exact"
    assert found.optimum_load * eta * w == pytest.approx(1.0, abs=2e-4)
    assert found.optimum_power == pytest.approx(_sdof_power(found.optimum_load, w, kappa, eta))


def test_the_optimum_load_of_a_strongly_coupled_harvester_is_the_closed_form_s():
    """kappa^2/eta = 0.5: the optimum moves off 1/(eta W); SciPy maximises the closed form."""
    from scipy.optimize import minimize_scalar

    w, kappa, eta = 0.6, 0.5, 0.5
    case = _no_air(
        Forcing(frequency=w, plunge_force=1.0), ah.Harvester(kappa=kappa, lam=1, eta=eta)
    )
    found = ah.optimum_load(
        case, 0.0, np.geomspace(0.1, 100, 13), settings=ah.LoadSettings(tolerance=1e-4)
    )
    best = minimize_scalar(
        lambda x: -_sdof_power(math.exp(x), w, kappa, eta),
        bounds=(math.log(0.1), math.log(100)),
        method="bounded",
        options={"xatol": 1e-10},
    )
    assert abs(found.optimum_load * eta * w - 1) > 0.05  # not the weak-coupling load
    assert found.optimum_load == pytest.approx(math.exp(best.x), rel=2e-4)
    assert found.optimum_power == pytest.approx(-best.fun, rel=1e-8)
    lows, highs = found.bracket
    assert (
        _sdof_power(lows, w, kappa, eta) < found.optimum_power > _sdof_power(highs, w, kappa, eta)
    )


def test_the_settled_forced_optimum_is_the_exact_one_for_a_section_nearly_linear():
    """delta = 1e-9 takes the time-domain route; its optimum is the transfer function's."""
    forcing = Forcing(frequency=0.6, plunge_force=1e-3)
    exact = ah.optimum_load(_seed("seed-quasi-steady", forcing), 1.0, np.geomspace(1e7, 1e10, 7))
    nearly = _seed("seed-quasi-steady", forcing)
    nearly = dataclasses.replace(
        nearly, structure=dataclasses.replace(nearly.structure, delta=1e-9)
    )
    settled = ah.optimum_load(nearly, 1.0, np.geomspace(1e7, 1e10, 7))
    assert (exact.response, settled.response) == ("forced-exact", "forced-settled")
    assert settled.status == "found"
    assert settled.optimum_load == pytest.approx(exact.optimum_load, rel=2e-3)
    assert settled.optimum_power == pytest.approx(exact.optimum_power, rel=1e-6)
    np.testing.assert_allclose(settled.powers, exact.powers, rtol=1e-6)


def test_the_optimum_load_of_a_limit_cycle_is_a_maximum_of_its_power():
    """Without forcing: the cycle at the speed; the found load's cycle harvests more than the
    cycles a tolerance away, each found anew by limit_cycle."""
    case = ah.load_case("seed-quasi-steady")
    found = ah.optimum_load(
        case, 2.2, np.geomspace(1e7, 1e10, 7), settings=ah.LoadSettings(tolerance=1e-2)
    )
    assert found.status == "found" and found.response == "limit-cycle"
    powers = []
    for lam in (found.bracket[0], found.optimum_load, found.bracket[1]):
        loaded = dataclasses.replace(case, harvester=dataclasses.replace(case.harvester, lam=lam))
        cycle = ah.limit_cycle(loaded, speed=2.2)
        assert cycle.status == "limit-cycle"
        powers.append(cycle.power["P_e"])
    assert powers[1] == pytest.approx(found.optimum_power, rel=1e-9)
    assert powers[0] < powers[1] > powers[2]


def test_the_optimum_load_says_where_there_is_none():
    case = ah.load_case("seed-quasi-steady")
    assert ah.optimum_load(case, 1.0, [1e7, 1e8, 1e9]).status == "no-power"  # below flutter
    at_end = ah.optimum_load(case, 2.2, [1e6, 1e7, 1e8])
    assert at_end.status == "at-bound" and "highest load" in at_end.message
    with pytest.raises(ParameterError, match="no harvester"):
        ah.optimum_load(ah.with_overrides(case, drop_harvester=True), 2.2, [1, 2, 3])
    with pytest.raises(ParameterError, match="at least three"):
        ah.optimum_load(case, 2.2, [1e7, 1e8])


def test_the_load_command_answers_an_si_rig_in_ohm_and_milliwatts(tmp_path):
    """R = lambda V_r^2 / (k_h omega_h b^2); the JSON's powers in W are the dimensionless ones
    times m omega_h^3 b^2."""
    path = tmp_path / "rig.toml"
    path.write_text(SI_RIG + "base_acceleration = 0.5\n")
    runner = CliRunner()
    args = ["load", str(path), "--speed", "5", "--loads", "1e3:1e7:9"]
    document = _json(runner.invoke(main, args + ["--json"]))
    case = ah.load_case(path)
    omega_h, b = case.scales.omega_h, 0.125
    lam = document["dimensionless"]["optimum_load"]
    assert document["optimum_load"] == pytest.approx(lam / (1800.0 * omega_h * b**2), rel=1e-12)
    assert document["si_units"]["optimum_load"] == "ohm"
    power = document["dimensionless"]["optimum_power"] * 2.4 * omega_h**3 * b**2
    assert document["optimum_power"] == pytest.approx(power, rel=1e-12)
    assert document["loads"][0] == pytest.approx(1e3, rel=1e-12)
    text = runner.invoke(main, args)
    assert text.exit_code == 0 and "R [ohm]" in text.stdout and "mW" in text.stdout
    short = runner.invoke(main, ["load", str(path), "--speed", "5", "--loads", "1e3:1e4:3"])
    assert short.exit_code == 3 and "at-bound" in short.stdout


def test_settings_of_an_si_case_are_in_seconds_and_metres_per_second(tmp_path):
    """sweep --setting t_end, window and dt in s give the twin's run with them over 1/omega_h;
    lco --setting chunk in s likewise (review M7)."""
    path = tmp_path / "rig.toml"
    path.write_text(SI_RIG + "plunge_force = 0.3\n")
    case = ah.load_case(path)
    time = case.scales.time
    twin = tmp_path / "twin.toml"
    twin.write_text(ah.to_toml(case.with_scales(None)))
    runner = CliRunner()
    hertz = [w * case.scales.omega_h / (2 * math.pi) for w in (0.9, 1.0)]
    common = ["--quantity", "response"]
    si = runner.invoke(
        main,
        ["sweep", str(path), *common, "--vary", f"speed={case.scales.speed!r}"]
        + ["--vary", f"forcing.frequency={hertz[0]!r},{hertz[1]!r}"]
        + [f"--setting=t_end={400 * time!r}", f"--setting=window={100 * time!r}"]
        + [f"--setting=dt={0.02 * time!r}", "--out", str(tmp_path / "si.nc")],
    )
    assert si.exit_code == 0, si.output
    plain = runner.invoke(
        main,
        ["sweep", str(twin), *common, "--vary", "speed=1.0", "--vary", "forcing.frequency=0.9,1"]
        + ["--setting", "t_end=400"]
        + ["--setting", "window=100", "--out", str(tmp_path / "twin.nc")],
    )
    assert plain.exit_code == 0, plain.output
    import xarray as xr

    with xr.open_dataset(tmp_path / "si.nc") as a, xr.open_dataset(tmp_path / "twin.nc") as b:
        np.testing.assert_allclose(
            a["P_e"].values.ravel(), b["P_e"].values.ravel() * case.scales.power, rtol=1e-9
        )
    from aeroharvest.units import settings_in_groups

    given = settings_in_groups(
        ah.CycleSettings, {"chunk": 2.0, "max_step": 0.1, "signal": "h"}, case.scales
    )
    assert given == {"chunk": 2.0 / time, "max_step": 0.1 / time, "signal": "h"}
    flutter = settings_in_groups(ah.FlutterSettings, {"step": 0.5}, case.scales)
    assert flutter["step"] == pytest.approx(0.5 / case.scales.speed, rel=1e-15)


def test_the_si_window_means_are_the_si_history_s_own_means(tmp_path):
    """Independent of the scales: from the SI history on file (t in s, h_dot in m/s, v in V),
    c_h <h_dot^2>, <v^2>/R and <F cos(2 pi f t) h_dot> by the trapezoidal rule over the window are
    the JSON's P_h, P_e and P_forcing in W (review T2)."""
    path = tmp_path / "rig.toml"
    path.write_text(SI_RIG + 'plunge_force = "0.3 N"\n')
    out = tmp_path / "run.nc"
    args = ["simulate", str(path), "--speed", "0", "--t-end", "20", "--window", "5", "--json"]
    document = _json(CliRunner().invoke(main, args + ["--dt", "1e-4", "--out", str(out)]))
    import xarray as xr

    with xr.open_dataset(out) as run:
        t, h_dot, v = (run[k].values for k in ("time", "h_dot", "v"))
        assert run["h_dot"].attrs["units"] == "m/s" and run["time"].attrs["units"] == "s"
    inside = t >= document["window"][0] - 1e-12
    t, h_dot, v = t[inside], h_dot[inside], v[inside]
    span = t[-1] - t[0]
    means = document["window_means"]
    assert np.trapezoid(1.5 * h_dot**2, t) / span == pytest.approx(means["P_h"], rel=1e-6)
    assert np.trapezoid(v**2 / 1e5, t) / span == pytest.approx(means["P_e"], rel=1e-6)
    force = 0.3 * np.cos(2 * np.pi * 4.0 * t)
    assert np.trapezoid(force * h_dot, t) / span == pytest.approx(means["P_forcing"], rel=1e-6)


def test_above_flutter_there_is_no_steady_forced_response_to_match():
    """Above the flutter speed a mode grows under any forcing: the frequency response says
    "unstable" (exit 3), and the load matching counts no such load (review H1)."""
    case = _seed("seed-quasi-steady", Forcing(frequency=0.6, plunge_force=1e-3))
    response = ah.frequency_response(case, 2.2, [0.6])
    assert response.status == "unstable" and "flutters" in response.message
    assert ah.frequency_response(case, 1.0, [0.6]).status == "computed"
    matched = ah.optimum_load(case, 2.2, [1e7, 1e8, 1e9])
    assert matched.status == "not-established"
    assert all(s.startswith("unstable") for s in matched.point_status)
    assert matched.to_dict()["bracket"] == [None, None]  # no NaN in the JSON
    result = CliRunner().invoke(
        main, ["frf", "seed-quasi-steady", "--speed", "2.2"] + ["--frequencies", "0.6"]
    )
    assert result.exit_code == 3 and "unstable" in result.stdout


def test_a_settled_asymmetric_response_over_an_odd_number_of_periods_is_called_settled():
    """With a quadratic spring the response has even harmonics; over 47 whole periods the two
    halves compared are 23 whole periods each, so a settled response changes by nothing but the
    integration's error (review M4)."""
    case = _no_air(Forcing(frequency=0.6, plunge_force=2e-2))
    case = dataclasses.replace(
        case, stiffness=ah.StiffnessNonlinearity(plunge=ah.DegreeOfFreedomStiffness(quadratic=0.5))
    )
    run = ah.simulate(case, speed=0.0, t_end=3000.0, **ACCURATE)
    summary = ah.window_summary(run, 47 * case.forcing.period * (1 + 1e-9))
    assert summary["window"][1] - summary["window"][0] == pytest.approx(47 * case.forcing.period)
    extrema = summary["extrema"]["h"]
    assert abs(extrema["max"] + extrema["min"]) > 1e-4  # the even harmonics' offset
    assert summary["window_change"] < 1e-8


def test_the_load_command_prices_its_work_and_takes_settings():
    runner = CliRunner()
    args = ["load", "seed-quasi-steady", "--speed", "2.2", "--loads", "1e7:1e10:40"]
    refused = runner.invoke(main, [*args, "--budget", "1s"])
    assert (
        refused.exit_code == 2 and "limit cycles" in refused.output and "--budget" in refused.output
    )
    own = runner.invoke(main, [*args, "--setting", "tolerance=1e-2"])
    assert own.exit_code == 2 and "set it with --tol" in own.output
    assert "cycle," not in runner.invoke(main, ["load", "--help"]).output
