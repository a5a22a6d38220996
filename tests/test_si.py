"""SI case files: the conversion to Eq. (1)'s groups, its inverse, units as strings, and the
commands that answer an SI case in SI (issue 20)."""

from __future__ import annotations

import copy
import json
import math

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st

import aeroharvest as ah
from aeroharvest.casefile import case_from_any_table, load_case, to_toml, with_overrides
from aeroharvest.cli import main
from aeroharvest.model.quantity import in_unit
from aeroharvest.model.si import SI_SCHEMA

from .reference import REFERENCE

#: Numbers chosen so that every group comes out round by hand: omega_h = sqrt(800 / 2) = 20 rad/s.
HAND = {
    "units": "SI",
    "name": "hand",
    "structure": {
        "b": 0.1,
        "a": -0.5,
        "span": 0.4,
        "m_wing": 2.0,
        "m_plunge": 5.0,
        "S_alpha": 0.05,
        "I_alpha": 0.005,
        "k_h": 800.0,
        "k_alpha": 0.5,
        "c_h": 0.4,
        "c_alpha": 0.002,
    },
    "stiffness": {"plunge": {"cubic": 8e5, "quadratic": 400.0}, "pitch": {"cubic": 1.5}},
    "aero": {"model": "unsteady", "rho": 1.25},
    "harvester": {"theta": 0.004, "C_p": 8e-8, "R": 1e6},
    "initial": {"h": 0.01, "h_dot": 0.2, "alpha": 0.05, "alpha_dot": 2.0, "v": 3.0},
}


def test_groups_by_hand():
    """Every group of the hand-made rig against the value worked out on paper."""
    case = case_from_any_table(copy.deepcopy(HAND))
    s, h, aero = case.structure, case.harvester, case.aero
    assert case.scales.omega_h == 20.0
    expected = {
        "beta": 2.5,  # 5 / 2
        "x_alpha": 0.25,  # 0.05 / (2 * 0.1)
        "r_alpha": 0.5,  # sqrt(0.005 / (2 * 0.01))
        "gamma": 0.5,  # sqrt(0.5 / (0.005 * 400))
        "zeta_h": 0.01,  # 0.4 / (2 * 20)
        "zeta_alpha": 0.005,  # 0.002 / (2 * 0.01 * 20)
        "delta": 10.0,  # 8e5 * 0.01 / 800
    }
    for name, value in expected.items():
        assert getattr(s, name) == pytest.approx(value, rel=1e-15), name
    assert case.stiffness.plunge.quadratic == pytest.approx(0.05, rel=1e-15)  # 400 * 0.1 / 800
    assert case.stiffness.pitch.cubic == pytest.approx(3.0, rel=1e-15)  # 1.5 / 0.5
    assert aero.mu == pytest.approx(400.0 / math.pi, rel=1e-15)  # 2 / (0.4 pi 1.25 0.01)
    assert aero.a == -0.5
    assert h.kappa == pytest.approx(5e-5, rel=1e-15)  # 0.004 / (800 * 0.1)
    assert h.eta == pytest.approx(1e-8, rel=1e-15)  # 8e-8 / (800 * 0.01)
    assert h.lam == pytest.approx(1.6e8, rel=1e-15)  # 1e6 * 800 * 20 * 0.01
    initial = case.initial
    assert (initial.h, initial.alpha, initial.v) == pytest.approx((0.1, 0.05, 3.0), rel=1e-15)
    assert initial.h_dot == pytest.approx(0.1, rel=1e-15)  # 0.2 / (20 * 0.1)
    assert initial.alpha_dot == pytest.approx(0.1, rel=1e-15)  # 2 / 20
    scales = case.scales
    assert scales.speed == pytest.approx(2.0, rel=1e-15)  # 20 * 0.1
    assert scales.power == pytest.approx(160.0, rel=1e-15)  # 2 * 20^3 * 0.01
    assert scales.hertz(1.0) == pytest.approx(20.0 / (2 * math.pi), rel=1e-15)


def test_second_rig_by_hand_with_units_as_strings():
    """A quasi-steady rig with pitch freeplay in degrees, x_alpha given, every value a string
    with its unit: the groups worked out on paper."""
    table = {
        "units": "SI",
        "structure": {
            "b": "20 cm",
            "a": -0.25,
            "m_wing": "4000 g",
            "x_alpha": 0.1,
            "I_alpha": "0.04 kg*m^2",  # r_alpha^2 = 0.04 / (4 * 0.04) = 0.25
            "k_h": "1.6 kN/m",  # omega_h = 20
            "k_alpha": "6.4 N*m",  # gamma^2 = 6.4 / (0.04 * 400) = 0.4
        },
        "stiffness": {"pitch": {"freeplay": "0.5 deg", "preload": "0.25 deg"}},
        "aero": {"model": "quasi-steady", "rho": "1.2 kg/m^3", "chord": 2.0},
        "initial": {"alpha": "2 deg"},
    }
    case = case_from_any_table(table, "second")
    assert case.scales.omega_h == 20.0
    assert case.structure.beta == 1.0  # m_plunge defaults to m_wing
    assert case.structure.r_alpha == pytest.approx(0.5, rel=1e-15)
    assert case.structure.gamma == pytest.approx(math.sqrt(0.4), rel=1e-15)
    assert case.aero.mu == pytest.approx(4.0 / (math.pi * 1.2 * 0.04), rel=1e-15)
    assert case.stiffness.pitch.freeplay == pytest.approx(math.radians(0.5), rel=1e-15)
    assert case.stiffness.pitch.preload == pytest.approx(math.radians(0.25), rel=1e-15)
    assert case.initial.alpha == pytest.approx(math.radians(2.0), rel=1e-15)
    assert case.harvester is None and case.state_labels[-1] == "alpha_dot"


def _ulps(a: float, b: float) -> float:
    return abs(a - b) / math.ulp(max(abs(a), abs(b))) if a != b else 0.0


positive = st.floats(min_value=1e-3, max_value=1e3)


@settings(max_examples=60, deadline=None)
@given(
    b=positive,
    m=positive,
    ratio=st.floats(min_value=1.0, max_value=10.0),
    k_h=positive,
    k_alpha=positive,
    i_ratio=st.floats(min_value=0.5, max_value=5.0),
    theta=positive,
    c_p=st.floats(min_value=1e-10, max_value=1e-5),
    r=st.floats(min_value=1e2, max_value=1e8),
    k3=st.one_of(
        st.just(0.0),
        st.floats(min_value=1e-3, max_value=1e6),
        st.floats(min_value=-1e6, max_value=-1e-3),
    ),
)
def test_round_trip_to_the_last_bits(b, m, ratio, k_h, k_alpha, i_ratio, theta, c_p, r, k3):
    """SI -> groups -> SI returns every key within a few units in the last place (the operations
    of the two directions, each correctly rounded), and the case read back is the same."""
    table = {
        "units": "SI",
        "name": "rt",
        "structure": {
            "b": b,
            "a": -0.3,
            "m_wing": m,
            "m_plunge": ratio * m,
            "x_alpha": 0.1,
            "I_alpha": i_ratio * m * b**2,
            "k_h": k_h,
            "k_alpha": k_alpha,
            "c_h": 0.1 * k_h**0.5,
            "c_alpha": 0.01,
        },
        "stiffness": {"plunge": {"cubic": k3}} if k3 else {},
        "aero": {"model": "unsteady", "rho": 1.225},
        "harvester": {"theta": theta, "C_p": c_p, "R": r},
        "initial": {"h": 0.01, "h_dot": 0.1, "v": 1.0},
    }
    case = case_from_any_table(copy.deepcopy(table))
    back = ah.si_from_case(case)
    for section in ("structure", "aero", "harvester", "initial"):
        for key, value in table[section].items():
            if isinstance(value, float):
                assert _ulps(back[section][key], value) <= 8, (section, key, value)
    if k3:
        assert _ulps(back["stiffness"]["plunge"]["cubic"], k3) <= 8
    again = case_from_any_table(back)
    for part in ("structure", "aero", "harvester", "initial"):
        for name, value in vars(getattr(case, part)).items():
            if isinstance(value, float):
                assert _ulps(getattr(getattr(again, part), name), value) <= 8, (part, name)


def test_groups_to_si_and_back_of_every_preset():
    """groups -> SI -> groups, for every preset given the paper's dimensional scales."""
    scales = ah.Scales(b=0.76, mass=92.53, omega_h=50.0)
    for name in ah.PRESETS:
        case = ah.load_case(name).with_scales(scales)
        again = case_from_any_table(ah.si_from_case(case))
        cubic = case.structure.delta + case.stiffness.plunge.cubic  # one of them is 0
        assert _ulps(again.structure.delta + again.stiffness.plunge.cubic, cubic) <= 8
        for part in ("structure", "aero", "harvester", "initial", "plunge", "pitch"):
            owner = "stiffness" if part in ("plunge", "pitch") else None
            a, b = (getattr(getattr(c, owner) if owner else c, part) for c in (case, again))
            assert (a is None) == (b is None), (name, part)
            for field, value in vars(a).items() if a is not None else ():
                if isinstance(value, float) and field not in ("delta", "cubic"):
                    assert _ulps(getattr(b, field), value) <= 8, (name, part, field)


def test_the_toml_of_an_si_case_reads_back_as_the_same_case(tmp_path):
    case = case_from_any_table(copy.deepcopy(HAND))
    path = tmp_path / "rig.toml"
    path.write_text(to_toml(case))
    assert path.read_text().startswith('units = "SI"\n')
    again = load_case(path)
    assert again.scales is not None
    for field, value in vars(case.structure).items():
        assert _ulps(getattr(again.structure, field), value) <= 8, field


#: Every numeric SI key, the value of HAND-like numbers in another unit, and the number it is.
UNIT_STRINGS = {
    "structure.b": ("100 mm", 0.1),
    "structure.span": ("40 cm", 0.4),
    "structure.m_wing": ("2000 g", 2.0),
    "structure.m_plunge": ("5000 g", 5.0),
    "structure.S_alpha": ("50 g*m", 0.05),
    "structure.I_alpha": ("50 kg*cm^2", 0.005),
    "structure.k_h": ("0.8 kN/m", 800.0),
    "structure.k_alpha": ("500 mN*m/rad", 0.5),
    "structure.c_h": ("400 mN*s/m", 0.4),
    "structure.c_alpha": ("2 mN*m*s/rad", 0.002),
    "structure.a": ("-0.5", -0.5),
    "stiffness.plunge.cubic": ("0.8 N/cm^3", 8e5),
    "stiffness.plunge.quadratic": ("0.4 kN/m^2", 400.0),
    "stiffness.pitch.cubic": ("1500 mN*m/rad^3", 1.5),
    "stiffness.pitch.quadratic": ("200 mN*m/rad^2", 0.2),
    "stiffness.plunge.quintic": ("1 N/cm^5", 1e10),
    "stiffness.pitch.quintic": ("0.5 N*m", 0.5),
    "stiffness.plunge.freeplay": ("1 mm", 1e-3),
    "stiffness.pitch.freeplay": ("1 deg", math.pi / 180),
    "aero.max_pitch": ("20 deg", math.pi / 9),
    "aero.rho": ("1.25 g/L", 1.25),
    "harvester.theta": ("4 mN/V", 0.004),
    "harvester.C_p": ("80 nF", 8e-8),
    "harvester.R": ("1 Mohm", 1e6),
    "initial.h": ("1 cm", 0.01),
    "initial.h_dot": ("20 cm/s", 0.2),
    "initial.alpha": ("50 mrad", 0.05),
    "initial.alpha_dot": ("2000 mrad/s", 2.0),
    "initial.v": ("3000 mV", 3.0),
    "forcing.frequency": ("0.004 kHz", 4.0),
    "forcing.plunge_force": ("300 mN", 0.3),
    "forcing.base_acceleration": ("50 cm/s^2", 0.5),
}


def _set(table: dict, key: str, value) -> dict:
    section, _, name = key.rpartition(".")
    node = table
    for part in section.split("."):
        node = node.setdefault(part, {})
    node[name] = value
    return table


@pytest.mark.parametrize("key", sorted(UNIT_STRINGS))
def test_every_key_takes_a_string_with_its_unit(key):
    text, number = UNIT_STRINGS[key]
    table = copy.deepcopy(HAND)
    if key.startswith("forcing."):  # a forcing needs its frequency
        table["forcing"] = {"frequency": 4.0}
    with_string = case_from_any_table(_set(copy.deepcopy(table), key, text))
    with_number = case_from_any_table(_set(copy.deepcopy(table), key, number))
    expected, got = _leaves(with_number.to_dict()), _leaves(with_string.to_dict())
    assert set(got) == set(expected)
    for name, value in expected.items():
        assert _ulps(got[name], value) <= 4, (key, name)


def _leaves(table: dict, prefix: str = "") -> dict[str, float]:
    """Every number of a nested dictionary, by its dotted key."""
    out = {}
    for key, value in table.items():
        if isinstance(value, dict):
            out |= _leaves(value, f"{prefix}{key}.")
        elif isinstance(value, float):
            out[prefix + key] = value
    return out


def test_every_numeric_si_key_is_in_the_unit_table():
    """The strings above cover the schema (so a new key gets its test)."""
    skipped = {"x_alpha", "preload", "x1", "x2"}  # x_alpha: S_alpha is given; the others: 0
    keys = {
        f"{section}.{key}"
        for section, specs in SI_SCHEMA.items()
        for key in specs
        if key not in skipped
    }
    assert keys - set(UNIT_STRINGS) == set()


@pytest.mark.parametrize(
    ("key", "text", "words"),
    [
        ("structure.k_h", "3 kg", ["structure.k_h", "unit kg ([mass])", "in N/m"]),
        ("structure.b", "2 s", ["structure.b", "[time]", "is in m ([length])"]),
        ("harvester.C_p", "100 nH", ["harvester.C_p", "F"]),
        ("harvester.R", "ten kohm", ["harvester.R", "not a number with a unit"]),
        ("structure.m_wing", "-2 kg", ["structure.m_wing", "> 0"]),
    ],
)
def test_a_wrong_unit_is_one_line_naming_the_key(key, text, words):
    with pytest.raises(ah.ParameterError) as error:
        case_from_any_table(_set(copy.deepcopy(HAND), key, text), "rig.toml")
    message = str(error.value)
    assert "\n" not in message
    for word in words:
        assert word in message, (word, message)


@pytest.mark.parametrize(
    ("change", "words"),
    [
        (("structure.beta", 2.5), ["structure.beta", "allowed keys in [structure]"]),
        (("aero.mu", 40.0), ["aero.mu", "makes mu from m_wing"]),
        (("harvester.kappa", 1e-6), ["harvester.kappa", "theta, C_p, R"]),
        (("structure.x_alpha", 0.2), ["x_alpha", "S_alpha", "both"]),
        (("structure.m_plunge", 1.0), ["m_plunge", "wing included"]),
        (("extra", 1), ["'extra'", "SI case"]),
    ],
)
def test_unknown_keys_and_contradictions_are_refused(change, words):
    key, value = change
    table = copy.deepcopy(HAND)
    if "." in key:
        _set(table, key, value)
    else:
        table[key] = value
    with pytest.raises(ah.ParameterError) as error:
        case_from_any_table(table, "rig.toml")
    for word in words:
        assert word in str(error.value), (word, str(error.value))


def test_a_missing_required_key_is_named_with_its_meaning():
    table = copy.deepcopy(HAND)
    del table["structure"]["k_h"]
    with pytest.raises(ah.ParameterError, match=r"structure\.k_h \(plunge stiffness, N/m\)"):
        case_from_any_table(table)


def test_units_other_than_si_or_dimensionless_are_refused():
    with pytest.raises(ah.ParameterError, match="units = 'imperial'"):
        case_from_any_table({"units": "imperial", "structure": {}, "aero": {}})


def test_in_unit_reads_degrees_and_bare_numbers():
    assert in_unit("initial.alpha", "90 deg", "rad") == pytest.approx(math.pi / 2, rel=1e-15)
    assert in_unit("structure.b", "0.125", "m") == 0.125


def _flutter_si(k_h: float, harvester: dict | None) -> float:
    table = copy.deepcopy(HAND)
    table["structure"]["k_h"] = k_h
    table["stiffness"] = {}
    table.pop("harvester")
    if harvester is not None:
        table["harvester"] = harvester
    table["initial"] = {}
    case = case_from_any_table(table)
    result = ah.flutter(case)
    assert result.status == "flutter"
    return case.scales.dimensional_speed(result.speed)


def test_open_and_short_circuit_are_the_bare_section_with_and_without_the_piezo_stiffness():
    """Open circuit (R huge): the section without harvester, its plunge spring stiffened by
    theta^2 / C_p; short circuit (R tiny): the section without harvester. Compared in m/s, so the
    conversion of theta, C_p and R is checked with the rest (omega_h changes with k_h)."""
    theta, c_p, k_h = 0.4, 8e-5, 800.0  # theta^2 / C_p = 2000 N/m
    stiffened = _flutter_si(k_h + theta**2 / c_p, None)
    bare = _flutter_si(k_h, None)

    def gap(resistance: float, limit: float) -> float:
        speed = _flutter_si(k_h, {"theta": theta, "C_p": c_p, "R": resistance})
        return abs(speed / limit - 1.0)

    # the limits are reached at first order in 1/R and in R (the circuit's leak of charge)
    assert gap(1e16, stiffened) < 1e-12
    assert gap(1e12, stiffened) / gap(1e14, stiffened) == pytest.approx(100.0, rel=1e-3)
    assert gap(1e-12, bare) < 1e-13
    assert gap(1e-3, bare) / gap(1e-6, bare) == pytest.approx(1000.0, rel=1e-3)
    assert abs(stiffened / bare - 1) > 1e-2  # the coupling is strong enough to matter


def test_overrides_of_an_si_case_are_si_keys():
    case = case_from_any_table(copy.deepcopy(HAND))
    doubled = with_overrides(case, ['harvester.R="2 Mohm"', "structure.S_alpha=0.04"])
    assert doubled.harvester.lam == pytest.approx(2 * case.harvester.lam, rel=1e-14)
    assert doubled.structure.x_alpha == pytest.approx(0.2, rel=1e-14)
    with pytest.raises(ah.ParameterError, match="not an SI key"):
        with_overrides(case, ["harvester.kappa=1e-6"])
    dropped = with_overrides(case, drop_harvester=True)
    assert dropped.harvester is None and dropped.scales == case.scales


@pytest.fixture
def rig(tmp_path):
    path = tmp_path / "rig.toml"
    path.write_text(to_toml(case_from_any_table(copy.deepcopy(HAND))))
    twin = tmp_path / "twin.toml"
    result = CliRunner().invoke(main, ["show", str(path), "--dimensionless", "--toml"])
    assert result.exit_code == 0, result.output
    twin.write_text(result.output)
    return path, twin


def _json(args, code: int = 0):
    result = CliRunner().invoke(main, args)
    assert result.exit_code == code, result.output
    return json.loads(result.stdout)


def test_flutter_of_an_si_case_in_m_s_and_hz_equals_its_twin(rig):
    path, twin = rig
    si, plain = _json(["flutter", str(path), "--json"]), _json(["flutter", str(twin), "--json"])
    scales = load_case(path).scales
    assert si["units"] == "SI" and "units" not in plain
    assert si["dimensionless"]["flutter_speed"] == plain["flutter_speed"]
    assert si["flutter_speed"] == pytest.approx(plain["flutter_speed"] * scales.speed, rel=1e-12)
    assert si["flutter_frequency"] == pytest.approx(
        plain["flutter_frequency"] * scales.omega_h / (2 * math.pi), rel=1e-12
    )
    assert si["si_units"]["flutter_speed"] == "m/s" and si["si_units"]["flutter_frequency"] == "Hz"
    text = CliRunner().invoke(main, ["flutter", str(path)]).output
    assert f"{si['flutter_speed']:.12g} m/s" in text and " Hz " in text


def test_eigenvalues_of_an_si_case_take_m_s_and_give_per_second(rig):
    path, twin = rig
    scales = load_case(path).scales
    speeds = [0.5 * scales.speed, 1.5 * scales.speed]
    si = _json(["eigenvalues", str(path), "--speeds", ",".join(map(repr, speeds)), "--json"])
    plain = _json(["eigenvalues", str(twin), "--speeds", "0.5,1.5", "--json"])
    np.testing.assert_allclose(si["speed"], speeds, rtol=1e-15)
    np.testing.assert_allclose(
        np.array(si["growth_rate"]), np.array(plain["growth_rate"]) * scales.omega_h, rtol=1e-12
    )


def test_every_command_that_takes_a_case_speaks_si():
    """No command reads an SI case's speeds as U/(omega_h b): each that takes a CASE is one of
    those that convert (a new command must say how it speaks SI)."""
    from aeroharvest.cli.units import SI_COMMANDS

    taking_a_case = {
        name
        for name, command in main.commands.items()
        if any(getattr(p, "name", None) == "case" for p in command.params)
    }
    assert taking_a_case and taking_a_case <= SI_COMMANDS
    answering_in_json = {
        name
        for name in taking_a_case
        if any(getattr(p, "name", None) == "as_json" for p in main.commands[name].params)
    }
    assert answering_in_json <= set(EVERY_COMMAND)  # each is run against its twin below


def test_show_gives_the_si_keys_the_groups_and_the_scales(rig):
    path, _ = rig
    shown = _json(["show", str(path)])
    assert shown["units"] == "SI"
    assert shown["si"]["structure"]["k_h"] == pytest.approx(800.0, rel=1e-15)
    assert shown["groups"]["structure"]["beta"] == pytest.approx(2.5, rel=1e-15)
    assert shown["scales"]["omega_h"] == 20.0 and shown["scales"]["units"]["power"] == "W"


def test_lco_of_an_si_case_in_s_mm_v_and_w_and_the_power_is_v_rms_squared_over_r(rig, tmp_path):
    """The limit cycle at 8.5 m/s (flutter at 7.91 m/s): its SI answers are its twin's times the
    scales, and the power into the load, in W, equals V_rms^2 / R of the stored cycle in volts
    and seconds (trapezoidal rule: a check independent of the scales' formula)."""
    import xarray as xr
    from scipy.integrate import trapezoid

    path, twin = rig
    scales = load_case(path).scales
    out = tmp_path / "cycle.nc"
    si = _json(["lco", str(path), "--speed", "8.5", "--json", "--out", str(out)])
    plain = _json(["lco", str(twin), "--speed", repr(8.5 / scales.speed), "--json"])
    assert si["status"] == plain["status"] == "limit-cycle"
    assert si["period"] == pytest.approx(plain["period"] / scales.omega_h, rel=1e-12)
    assert si["amplitude"]["h"] == pytest.approx(plain["amplitude"]["h"] * 0.1, rel=1e-12)
    assert si["amplitude"]["v"] == pytest.approx(plain["amplitude"]["v"], rel=1e-12)
    assert si["si_units"]["amplitude"]["h"] == "m" and si["si_units"]["power"] == "W"
    with xr.open_dataset(out) as cycle:
        seconds, volts = cycle["time"].values, cycle["v"].values  # in SI
        assert cycle["time"].attrs["units"] == "s" and cycle["v"].attrs["units"] == "V"
        assert cycle["h"].attrs["units"] == "m" and cycle.attrs["scale_power_units"] == "W"
    v_rms_squared = trapezoid(volts**2, seconds) / (seconds[-1] - seconds[0])
    assert si["power"]["P_e"] == pytest.approx(v_rms_squared / 1e6, rel=1e-5)  # R = 1 Mohm


def test_an_si_case_without_overrides_is_the_case_as_read(rig):
    """Resolving an SI case on the command line does not re-derive its groups (a round trip
    would move them by units in the last place)."""
    path, _ = rig
    case = load_case(path)
    assert with_overrides(case, []) is case
    dropped = with_overrides(case, drop_harvester=True)  # from the table as read: the same bits
    assert dropped.structure == case.structure and dropped.scales == case.scales
    assert dropped.harvester is None and "[harvester]" not in to_toml(dropped)


def test_the_independent_dimensional_model_gives_lee_price_and_wongs_flutter_speed():
    """The SI model of tests/independent/dimensional.py against the published value
    U/(b omega_alpha) = 6.2851 (Lee, Price & Wong 1999: mu = 100, a = -0.5, x_alpha = 0.25,
    r_alpha = 0.5, omega_h / omega_alpha = 0.2), with arbitrary consistent SI values."""
    from .independent.dimensional import flutter

    b, rho, omega_alpha = 0.3, 1.225, 40.0
    m = 100 * math.pi * rho * b**2
    rig = {
        "b": b,
        "a": -0.5,
        "rho": rho,
        "m_wing": m,
        "m_plunge": m,
        "x_alpha": 0.25,
        "I_alpha": m * 0.25 * b**2,
        "k_h": m * (0.2 * omega_alpha) ** 2,
        "k_alpha": m * 0.25 * b**2 * omega_alpha**2,
    }
    speed, _ = flutter(rig, max_speed=10 * b * omega_alpha)
    assert speed / (b * omega_alpha) == pytest.approx(6.2851, abs=5e-5)


RIG = {
    "b": 0.125,
    "a": -0.4,
    "span": 1.0,
    "m_wing": 2.4,
    "m_plunge": 3.1,
    "x_alpha": 0.2,
    "I_alpha": 0.0084,
    "k_h": 1800.0,
    "k_alpha": 5.2,
    "c_h": 1.5,
    "c_alpha": 0.005,
    "rho": 1.225,
    "theta": 0.02,
    "C_p": 100e-9,
    "R": 100e3,
}


def _bristol_rig(configuration: int) -> dict:
    from aeroharvest.presets import BRISTOL_CONFIGURATIONS, BRISTOL_RIG

    structure = BRISTOL_RIG["structure"] | BRISTOL_CONFIGURATIONS[configuration]["structure"]
    return structure | {"rho": BRISTOL_RIG["aero"]["rho"]}


@pytest.mark.parametrize(
    "change",
    [{}, {"span": 0.5}, {"R": 1e3}, "bristol-rig-1", "bristol-rig-2"],
    ids=["rig", "span", "load", "bristol-1", "bristol-2"],
)
def test_flutter_in_m_s_and_hz_equals_the_independent_dimensional_model(change):
    """The SI rig's flutter speed (m/s) and frequency (Hz) from its case file, against the
    dimensional equations solved without the groups (agreement found: 4e-15)."""
    from .independent.dimensional import flutter

    tolerance = REFERENCE["independent-si-flutter"]["rel"]
    if isinstance(change, str):  # a preset: linear flutter, its pitch polynomial aside
        case = ah.load_case(change)
        rig = _bristol_rig(int(change[-1]))
    else:
        rig = RIG | change
        structure_keys = [k for k in rig if k not in ("rho", "theta", "C_p", "R")]
        table = {
            "units": "SI",
            "structure": {k: rig[k] for k in structure_keys},
            "aero": {"model": "unsteady", "rho": rig["rho"]},
            "harvester": {k: rig[k] for k in ("theta", "C_p", "R")},
        }
        case = case_from_any_table(table)
    result = ah.flutter(case)
    speed, frequency = flutter(rig, max_speed=40.0)
    assert case.scales.dimensional_speed(result.speed) == pytest.approx(speed, rel=tolerance)
    assert case.scales.hertz(result.frequency) == pytest.approx(frequency, rel=tolerance)


def test_the_bristol_rigs_flutter_speeds():
    """The published rig in SI against its measured flutter speeds (the validation table)."""
    first, second = REFERENCE["bristol-rig-1"], REFERENCE["bristol-rig-2"]
    one = ah.load_case(first["case"])
    speed = one.scales.dimensional_speed(ah.flutter(one).speed)
    assert speed == pytest.approx(first["value"], rel=first["rel"])
    two = ah.load_case(second["case"])
    difference = two.scales.dimensional_speed(ah.flutter(two).speed) / 26.17 - 1.0
    assert difference == pytest.approx(second["value"], abs=second["abs"])


def _dataset(path):
    import xarray as xr

    with xr.open_dataset(path) as data:
        return data.load()


def test_simulate_of_an_si_case_is_its_twin_in_s_m_rad_and_v(rig, tmp_path):
    """The same adaptive run: every sample of the SI history is the twin's times its scale, and
    the variables say their units; the CSV says them on its second line."""
    path, twin = rig
    scales = load_case(path).scales
    si_out, twin_out, csv = tmp_path / "si.nc", tmp_path / "twin.nc", tmp_path / "si.csv"
    common = ["--method", "rkf45"]
    for args in (
        [str(path), "--speed", "8.5", "--t-end", "2", "--out", str(si_out)],
        [str(path), "--speed", "8.5", "--t-end", "2", "--out", str(csv)],
        [
            str(twin),
            "--speed",
            repr(8.5 / scales.speed),
            "--t-end",
            repr(2 / scales.time),
            "--out",
            str(twin_out),
        ],
    ):
        result = CliRunner().invoke(main, ["simulate", *args, *common])
        assert result.exit_code == 0, result.output
    si, plain = _dataset(si_out), _dataset(twin_out)
    assert si.attrs["units_system"] == "SI" and si.attrs["speed_units"] == "m/s"
    for name, factor, unit in [
        ("time", scales.time, "s"),
        ("h", scales.b, "m"),
        ("alpha", 1.0, "rad"),
        ("h_dot", scales.speed, "m/s"),
        ("alpha_dot", scales.omega_h, "rad/s"),
        ("v", 1.0, "V"),
        ("x1", 1.0, "1"),
    ]:
        np.testing.assert_allclose(si[name].values, plain[name].values * factor, rtol=1e-12)
        assert si[name].attrs["units"] == unit, name
    assert si["time"].values[-1] == pytest.approx(2.0, rel=1e-12)
    lines = csv.read_text().splitlines()
    assert lines[1] == "# units: s,m,rad,m/s,rad/s,1,1,V"
    from aeroharvest.storage import read_dataset

    again = read_dataset(csv)
    assert again.attrs["units_system"] == "SI" and again["h"].attrs["units"] == "m"
    np.testing.assert_allclose(again["h"].values, si["h"].values, rtol=1e-15)


def test_rk4_of_an_si_case_takes_whole_steps_of_the_end_time():
    from aeroharvest.cli.time import _si_run

    scales = ah.Scales(b=0.1, mass=2.0, omega_h=20.0)
    speed, t_end, dt = _si_run(scales, 3.0, 5.0, None, "rk4")
    assert speed == pytest.approx(1.5) and t_end == pytest.approx(100.0)
    assert dt <= 0.02 and t_end / dt == pytest.approx(round(t_end / dt), abs=1e-9)
    with pytest.raises(ah.ParameterError, match=r"--dt 0.003 s must divide --t-end 5 s"):
        _si_run(scales, 3.0, 5.0, 0.003, "rk4")


def test_branch_of_an_si_case_in_m_s_with_amplitudes_in_m_and_powers_in_w(tmp_path):
    """A hardening plunge spring alone: a supercritical branch from the Hopf point upwards."""
    table = copy.deepcopy(HAND) | {"stiffness": {"plunge": {"cubic": 8e5}}}
    path, twin = tmp_path / "rig.toml", tmp_path / "twin.toml"
    case = case_from_any_table(table)
    path.write_text(to_toml(case))
    twin.write_text(to_toml(case.with_scales(None)))
    scales = case.scales
    out = tmp_path / "branch.nc"
    si = _json(["branch", str(path), "--to", "8.5", "--at", "8.2", "--json", "--out", str(out)])
    plain = _json(
        ["branch", str(twin), "--to", repr(8.5 / scales.speed), "--at", repr(8.2 / scales.speed)]
        + ["--json"]
    )
    assert si["status"] == plain["status"] == "reached"
    assert len(si["points"]) == len(plain["points"])
    for a, b in zip(si["points"], plain["points"], strict=True):
        assert a["value"] == pytest.approx(b["value"] * scales.speed, rel=1e-9)
        assert a["amplitude"]["h"] == pytest.approx(b["amplitude"]["h"] * scales.b, rel=1e-9)
        assert a["power"]["P_e"] == pytest.approx(b["power"]["P_e"] * scales.power, rel=1e-9)
        assert a["period"] == pytest.approx(b["period"] * scales.time, rel=1e-9)
    assert any(p["value"] == pytest.approx(8.2, rel=1e-12) for p in si["points"])
    assert si["points"][-1]["value"] == pytest.approx(8.5, rel=1e-12)
    assert si["hopf"]["value"] == pytest.approx(si["linear_flutter_speed"], rel=1e-9)
    assert si["si_units"]["points"]["amplitude"]["h"] == "m"
    data = _dataset(out)
    assert data["value"].attrs["units"] == "m/s" and data["P_e"].attrs["units"] == "W"
    assert data.attrs["parameter_units"] == "m/s"
    np.testing.assert_allclose(data["value"].values, [p["value"] for p in si["points"]])
    text = CliRunner().invoke(main, ["branch", str(path), "--to", "8.5"]).output
    assert "speed [m/s]" in text and "A_h [mm]" in text and "P_e [mW]" in text


def test_a_hopf_point_in_the_load_resistance_is_where_the_flutter_speed_is_the_fixed_speed(rig):
    """hopf --param harvester.R at a fixed 7.5 m/s: the rig with that R flutters at 7.5 m/s."""
    path, _ = rig
    found = _json(
        ["hopf", str(path), "--param", "harvester.R", "--speed", "7.5", "--range", "1e4:1e7"]
        + ["--json"]
    )
    assert found["status"] == "found" and found["si_units"]["value"] == "ohm"
    resistance = found["value"]
    assert 1e4 < resistance < 1e7
    check = _json(["flutter", str(path), "--set", f"harvester.R={resistance!r}", "--json"])
    assert check["flutter_speed"] == pytest.approx(7.5, rel=1e-9)


def test_a_key_that_changes_several_groups_cannot_be_a_continuation_parameter(rig):
    path, _ = rig
    result = CliRunner().invoke(
        main, ["hopf", str(path), "--param", "structure.k_h", "--speed", "7"]
    )
    assert result.exit_code == 2 and "cannot be varied alone" in result.output


def test_figures_of_si_datasets_label_their_units(rig, tmp_path):
    from aeroharvest.plotting import axis_label

    path, _ = rig
    out = tmp_path / "si.nc"
    CliRunner().invoke(
        main, ["simulate", str(path), "--speed", "8", "--t-end", "1", "--out", str(out)]
    )
    data = _dataset(out)
    assert axis_label(data, "h") == "$h$ [m]" and axis_label(data, "time") == "$t$ [s]"
    assert axis_label(data, "x1") == "$x_1$"
    result = CliRunner().invoke(main, ["plot", str(out)])
    assert result.exit_code == 0 and (tmp_path / "si.png").stat().st_size > 0


def test_march_of_an_si_case_in_m_s_and_mm(rig, tmp_path):
    """The march in m/s with its settling in s is its twin's; RK4's step divides --settle."""
    path, twin = rig
    scales = load_case(path).scales
    out = tmp_path / "march.nc"
    si = _json(
        ["march", str(path), "--speeds", "7.5:8.5:3", "--settle", "4", "--window", "1"]
        + ["--json", "--out", str(out)]
    )
    from aeroharvest.cli.units import si_times

    settle, dt = si_times(scales, 4.0, None, "rk4", "--settle", 2000.0)
    plain = _json(
        ["march", str(twin), "--speeds", ",".join(repr(u / scales.speed) for u in (7.5, 8.0, 8.5))]
        + ["--settle", repr(settle), "--window", repr(1 / scales.time), "--dt", repr(dt), "--json"]
    )
    np.testing.assert_allclose(si["speeds"], [7.5, 8.0, 8.5], rtol=1e-15)
    for way in ("up", "down"):
        np.testing.assert_allclose(
            si[way]["amplitude_h"],
            np.array(plain[way]["amplitude_h"]) * scales.b,
            rtol=1e-9,
        )
    data = _dataset(out)
    assert data["speed"].attrs["units"] == "m/s" and data["up"].attrs["units"] == "m"


def test_search_of_an_si_case_in_m_s(rig):
    path, twin = rig
    scales = load_case(path).scales
    options = ["--start", "7", "--step", "0.5", "--max-speed", "10", "--t-end", "3"]
    si = _json(["search", str(path), *options, "--method", "rkf45", "--json"], code=3)
    plain = _json(
        ["search", str(twin), "--start", repr(7 / scales.speed), "--step", repr(0.5 / scales.speed)]
        + ["--max-speed", repr(10 / scales.speed), "--t-end", repr(3 / scales.time)]
        + ["--speed-tol", repr(1e-5), "--method", "rkf45", "--json"],
        code=3,
    )
    assert si["status"] == plain["status"] == "not-found"  # 3 s is too short to settle
    assert si["dimensionless"]["evaluations"] == plain["evaluations"]
    assert si["hopf_speed"] == pytest.approx(plain["hopf_speed"] * scales.speed, rel=1e-12)
    assert si["evaluations"][0]["speed"] == pytest.approx(7.0, rel=1e-12)
    assert si["si_units"]["evaluations"]["last_peak"] == "m"


def test_boundary_of_an_si_case_along_the_load_resistance(rig, tmp_path):
    """The Hopf speed against R: each value is where the rig with that R flutters, in m/s."""
    path, _ = rig
    out = tmp_path / "boundary.nc"
    si = _json(
        ["boundary", str(path), "--param", "harvester.R=1e3:1e4", "--points", "3", "--json"]
        + ["--out", str(out)]
    )
    assert si["status"] == "traced"
    for point in si["points"]:
        check = _json(["flutter", str(path), "--set", f"harvester.R={point['value']!r}", "--json"])
        assert point["hopf_value"] == pytest.approx(check["flutter_speed"], rel=1e-9)
    data = _dataset(out)
    np.testing.assert_allclose(data["harvester.R"].values, [1e3, 5.5e3, 1e4], rtol=1e-14)
    assert data["hopf_value"].attrs["units"] == "m/s" and data.attrs["parameter"] == "harvester.R"
    result = CliRunner().invoke(main, ["plot", str(out)])
    assert result.exit_code == 0, result.output


def test_a_sweep_of_an_si_case_along_r_is_the_flutter_speed_at_each_r(rig, tmp_path):
    """--vary harvester.R in ohm: each point is `flutter --set harvester.R=...` in m/s; run
    again, the file is the same (it is written in SI once, from the dimensionless sweep)."""
    path, _ = rig
    out = tmp_path / "sweep.nc"
    args = ["sweep", str(path), "--vary", "harvester.R=1e3:1e5:3", "--log", "harvester.R"]
    args += ["--quantity", "flutter", "--out", str(out), "--workers", "1"]
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 0, result.output
    data = _dataset(out)
    assert data.attrs["varied"] == '["harvester.R"]'
    assert data["harvester.R"].attrs["units"] == "ohm"
    np.testing.assert_allclose(data["harvester.R"].values, [1e3, 1e4, 1e5], rtol=1e-14)
    assert data["flutter_speed"].attrs["units"] == "m/s"
    assert data["flutter_frequency"].attrs["units"] == "Hz"
    for r, speed in zip(data["harvester.R"].values, data["flutter_speed"].values, strict=True):
        check = _json(["flutter", str(path), "--set", f"harvester.R={float(r)!r}", "--json"])
        assert speed == pytest.approx(check["flutter_speed"], rel=1e-9)
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 0, result.output
    again = _dataset(out)
    np.testing.assert_array_equal(again["flutter_speed"].values, data["flutter_speed"].values)
    assert CliRunner().invoke(main, ["plot", str(out)]).exit_code == 0


def test_a_sweep_of_an_si_case_in_speed_is_in_m_s(rig, tmp_path):
    path, twin = rig
    scales = load_case(path).scales
    out, plain_out = tmp_path / "si.nc", tmp_path / "twin.nc"
    common = ["--quantity", "lco", "--workers", "1"]
    speeds = ",".join(repr(u / scales.speed) for u in (8.2, 8.6))
    for args in (
        ["sweep", str(path), "--vary", "speed=8.2,8.6", "--out", str(out), *common],
        ["sweep", str(twin), "--vary", f"speed={speeds}", "--out", str(plain_out), *common],
    ):
        result = CliRunner().invoke(main, args)
        assert result.exit_code == 0, result.output
    si, plain = _dataset(out), _dataset(plain_out)
    np.testing.assert_allclose(si["speed"].values, [8.2, 8.6], rtol=1e-15)
    np.testing.assert_allclose(si["P_e"].values, plain["P_e"].values * scales.power, rtol=1e-12)
    np.testing.assert_allclose(
        si["amplitude_h"].values, plain["amplitude_h"].values * scales.b, rtol=1e-12
    )
    assert si["period"].attrs["units"] == "s" and si["P_e"].attrs["units"] == "W"


def test_the_toml_of_an_si_case_keeps_its_values_as_written_and_set_changes_one_key(tmp_path):
    """An SI case file's own numbers and units come back from to_toml (the exact round trip a
    case file promises); --set changes the key it names and leaves the others as written."""
    table = copy.deepcopy(HAND)
    table["harvester"]["C_p"] = "80 nF"
    table["structure"]["k_h"] = "0.8 kN/m"
    path = tmp_path / "rig.toml"
    path.write_text(to_toml(case_from_any_table(table)))
    text = path.read_text()
    assert 'C_p = "80 nF"' in text and 'k_h = "0.8 kN/m"' in text
    case = load_case(path)
    assert load_case(path) == case  # and the same case again, bit for bit
    changed = with_overrides(case, ['harvester.R="2 Mohm"'])
    assert 'C_p = "80 nF"' in to_toml(changed) and 'R = "2 Mohm"' in to_toml(changed)
    assert changed.structure == case.structure  # not re-derived
    assert changed.harvester.eta == case.harvester.eta


@pytest.mark.parametrize(
    ("key", "text", "words"),
    [
        ("structure.a", "20 deg", ["structure.a", "pure number"]),
        ("structure.a", "-1.5", ["structure.a", "-1"]),
        ("initial.alpha_dot", "10 Hz", ["initial.alpha_dot", "2 pi f rad/s"]),
        ("structure.I_alpha", 0.0001, ["S_alpha^2", "m_plunge I_alpha"]),
    ],
)
def test_units_that_would_be_misread_and_groups_are_said_in_si(key, text, words):
    """An angle for a pure number, a frequency for an angular rate, an a off the chord, and a
    mass matrix that is not positive definite: refused with the SI keys (review of issue 20)."""
    with pytest.raises(ah.ParameterError) as error:
        case_from_any_table(_set(copy.deepcopy(HAND), key, text), "rig.toml")
    for word in words:
        assert word in str(error.value), (word, str(error.value))


def test_si_options_are_checked_in_their_units(rig):
    path, _ = rig
    for args, words in [
        (["simulate", "--speed", "-3"], ["--speed = -3.0", "(m/s)"]),
        (["flutter", "--max-speed", "-5"], ["--max-speed = -5.0", "(m/s)"]),
        (["simulate", "--speed", "8", "--dt", "0.0007"], ["--dt 0.0007 s must divide --t-end"]),
        (["hopf", "--param", "harvester.R", "--speed", "7", "--range=-1:1e5"], ["(ohm)"]),
        (["hopf", "--param", "structure.m_plunge", "--speed", "7", "--range", "1:3"], [">= 2"]),
        (["lco", "--speed", "8", "--max-time", "0.5"], ["--max-time 0.5 s is"]),
    ]:
        result = CliRunner().invoke(main, [args[0], str(path), *args[1:]])
        assert result.exit_code == 2, (args, result.output)
        for word in words:
            assert word in result.output, (args, word, result.output)


def test_search_with_an_absolute_tolerance_takes_it_in_the_signals_unit(rig):
    """--absolute --tol 1e-4 on an SI case is 0.1 mm of h: the twin's E is 1e-4 / b."""
    path, twin = rig
    scales = load_case(path).scales
    options = ["--start", "7", "--step", "0.5", "--max-speed", "8", "--t-end", "3", "--absolute"]
    si = _json(["search", str(path), *options, "--tol", "1e-4", "--method", "rkf45", "--json"], 3)
    plain = _json(
        ["search", str(twin), "--start", repr(7 / scales.speed), "--step", repr(0.5 / scales.speed)]
        + ["--max-speed", repr(8 / scales.speed), "--t-end", repr(3 / scales.time), "--absolute"]
        + ["--tol", repr(1e-4 / scales.b), "--method", "rkf45", "--json"],
        3,
    )
    assert si["dimensionless"]["evaluations"] == plain["evaluations"]


def test_an_si_case_read_without_units_writes_them(tmp_path):
    table = copy.deepcopy(HAND)
    del table["units"]
    path = tmp_path / "rig.toml"
    path.write_text(to_toml(ah.case_from_si(table)))
    assert path.read_text().startswith('units = "SI"') and load_case(path).scales is not None


def test_a_wrong_si_key_in_set_lists_the_keys_of_its_section():
    case = case_from_any_table(copy.deepcopy(HAND))
    with pytest.raises(ah.ParameterError) as error:
        with_overrides(case, ["structure.kh=3"])
    assert "the keys of [structure] are b, a, span, m_wing" in str(error.value)
    with pytest.raises(ah.ParameterError, match=r"the sections are \[structure\]"):
        with_overrides(case, ["wing.b=3"])


#: Every command with a JSON answer, with its arguments for the SI rig and for its twin (speeds
#: x 2 m/s, times x 0.05 s, frequencies x 20/(2 pi) Hz, loads / 160 ohm: the rig's scales).
HZ = 20.0 / (2.0 * math.pi)
EVERY_COMMAND = {
    "flutter": ([], []),
    "eigenvalues": (["--speeds", "2,6"], ["--speeds", "1,3"]),
    "frf": (
        ["--speed", "4", "--frequencies", f"{0.5 * HZ!r},{HZ!r}"],
        ["--speed", "2", "--frequencies", "0.5,1"],
    ),
    "simulate": (
        ["--speed", "4", "--t-end", "2", "--window", "0.5"],
        ["--speed", "2", "--t-end", "40", "--window", "10"],
    ),
    "lco": (["--speed", "8.4"], ["--speed", "4.2"]),
    "search": (
        [
            "--start",
            "7",
            "--step",
            "0.2",
            "--max-speed",
            "9",
            "--t-end",
            "10",
            "--speed-tol",
            "2e-3",
        ],
        ["--start", "3.5", "--step", "0.1", "--max-speed", "4.5", "--t-end", "200"]
        + ["--speed-tol", "1e-3"],
    ),
    "hopf": ([], []),
    "branch": (["--to", "8.4", "--max-points", "6"], ["--to", "4.2", "--max-points", "6"]),
    "march": (
        ["--speeds", "7.6:8.4:3", "--settle", "15", "--window", "2.5"],
        ["--speeds", "3.8:4.2:3", "--settle", "300", "--window", "50"],
    ),
    "boundary": (
        ["--param", "harvester.R=5e5:2e6", "--points", "3"],
        ["--param", "harvester.lam=8e7:3.2e8", "--points", "3"],
    ),
    "load": (
        ["--speed", "8.4", "--loads", "6.25e4:6.25e7:4"],
        ["--speed", "4.2", "--loads", "1e7:1e10:4"],
    ),
}


def _numbers(document, path: str = "") -> dict[str, float]:
    """Every number of a JSON document by its path, but the case, settings and messages."""
    out: dict[str, float] = {}
    items = document.items() if isinstance(document, dict) else enumerate(document)
    for key, value in items:
        if key in ("case", "settings", "message", "message_units", "warnings"):
            continue
        where = f"{path}/{key}"
        if isinstance(value, dict | list):
            out |= _numbers(value, where)
        elif isinstance(value, int | float) and not isinstance(value, bool):
            out[where] = float(value)
    return out


@pytest.mark.parametrize("command", sorted(EVERY_COMMAND))
def test_every_command_s_answer_for_an_si_rig_is_its_twin_s(command, rig):
    """The issue's test: a command run on an SI case with its arguments in SI carries, under
    ``dimensionless``, the answer of its dimensionless twin run with the same arguments in the
    groups (to 1e-12: the arguments pass through m/s and s)."""
    path, twin = rig
    si_args, twin_args = EVERY_COMMAND[command]
    runner = CliRunner()
    si = runner.invoke(main, [command, str(path), *si_args, "--json"])
    plain = runner.invoke(main, [command, str(twin), *twin_args, "--json"])
    assert si.exit_code == plain.exit_code, (si.output, plain.output)
    si_document, twin_document = json.loads(si.stdout), json.loads(plain.stdout)
    assert si_document["units"] == "SI" and "units" not in twin_document
    expected, got = _numbers(twin_document), _numbers(si_document["dimensionless"])
    assert set(got) == set(expected)
    assert expected, "the command's answer has numbers to compare"
    for where, value in expected.items():
        assert got[where] == pytest.approx(value, rel=1e-12, abs=1e-300), where
    assert si_document.get("status") == twin_document.get("status")
