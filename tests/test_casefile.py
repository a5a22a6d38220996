"""Case files, presets and overrides; every bad input names the key, the value and what is allowed."""

import pytest
from hypothesis import given
from hypothesis import strategies as st

from aeroharvest import ParameterError, load_case, to_toml, with_overrides
from aeroharvest.presets import PRESETS

GOOD = """
name = "mine"
[structure]
beta = 2.594
x_alpha = 0.25
r_alpha = 0.5467
gamma = 0.509
zeta_h = 0.0535
zeta_alpha = 0.1102
delta = 10
[aero]
model = "quasi-steady"
mu = 39.98
a = -0.25
[harvester]
kappa = 5e-6
lam = 0.48e9
eta = 3.66e-9
[initial]
h = 0.1
alpha = 0.1
"""


def _write(tmp_path, text):
    path = tmp_path / "case.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_presets_round_trip_through_toml(name, tmp_path):
    case = load_case(name)
    again = load_case(_write(tmp_path, to_toml(case)))
    assert again == case


def test_good_file_loads(tmp_path):
    case = load_case(_write(tmp_path, GOOD))
    assert case.name == "mine" and case.harvester.kappa == 5e-6 and case.structure.delta == 10.0


def test_missing_harvester_section_is_the_2dof_section(tmp_path):
    text = GOOD.split("[harvester]")[0] + "[initial]\nh = 0.1\n"
    case = load_case(_write(tmp_path, text))
    assert case.harvester is None and case.state_labels[-1] == "alpha_dot"


@pytest.mark.parametrize(
    "old,new,words",
    [
        ("beta = 2.594", "betta = 2.594", ["structure.betta", "allowed keys", "beta"]),
        ("beta = 2.594", 'beta = "big"', ["structure.beta", "'big'", "real number"]),
        ("beta = 2.594", "beta = -1.0", ["structure.beta", "-1.0", "> 0"]),
        ("zeta_h = 0.0535", "zeta_h = -0.1", ["structure.zeta_h", ">= 0"]),
        ("lam = 0.48e9", "lam = 0.0", ["harvester.lam", "> 0"]),
        ("eta = 3.66e-9", "", ["harvester.eta", "missing"]),
        (
            'model = "quasi-steady"',
            'model = "wagner"',
            ["aero.model", "'wagner'", "quasi-steady", "unsteady"],
        ),
        ("a = -0.25", "a = 1.5", ["aero.a", "1.5", "<= 1"]),
        ("mu = 39.98", "mu = true", ["aero.mu = true", "a boolean", "a number is required"]),
        ("h = 0.1", "x1 = 0.1", ["initial.x1", "no state 'x1'"]),
        (
            'model = "quasi-steady"',
            'model = "unsteady"\nchord = 0.5',
            ["aero.chord", "quasi-steady"],
        ),
        ("x_alpha = 0.25", "x_alpha = 5.0", ["structure.x_alpha", "mass matrix"]),
        ("[initial]", "[initials]", ["initials", "allowed"]),
    ],
)
def test_bad_case_files_say_what_is_wrong(tmp_path, old, new, words):
    assert old in GOOD
    with pytest.raises(ParameterError) as info:
        load_case(_write(tmp_path, GOOD.replace(old, new, 1)))
    for word in words:
        assert word in str(info.value)


def test_voltage_without_harvester_is_an_error(tmp_path):
    text = GOOD.split("[harvester]")[0] + "[initial]\nv = 1.0\n"
    with pytest.raises(ParameterError, match=r"initial.v = 1.0 .* no state 'v'"):
        load_case(_write(tmp_path, text))


def test_not_toml_and_not_found(tmp_path):
    with pytest.raises(ParameterError, match="not valid TOML"):
        load_case(_write(tmp_path, "[structure\nbeta = 1"))
    with pytest.raises(ParameterError, match="neither a case file nor a preset.*seed-quasi-steady"):
        load_case("no-such-case")


def test_overrides_and_dropping_the_harvester():
    case = load_case("seed-quasi-steady")
    changed = with_overrides(case, ["harvester.kappa=8e-6", "structure.delta=0"])
    assert changed.harvester.kappa == 8e-6 and changed.structure.delta == 0.0
    bare = with_overrides(case, drop_harvester=True)
    assert bare.harvester is None
    switched = with_overrides(load_case("seed-unsteady"), ["aero.model=quasi-steady"])
    assert switched.aero.model_name == "quasi-steady" and switched.initial.x1 == 0.0


@pytest.mark.parametrize(
    "assignment,words",
    [
        ("harvester.kapa=1", ["harvester.kapa", "kappa, lam, eta"]),
        ("kappa=1", ["section.key=value"]),
        ("wing.kappa=1", ["unknown section 'wing'"]),
        ("harvester.kappa=-1", ["harvester.kappa", ">= 0"]),
    ],
)
def test_bad_overrides_say_what_is_wrong(assignment, words):
    with pytest.raises(ParameterError) as info:
        with_overrides(load_case("seed-quasi-steady"), [assignment])
    for word in words:
        assert word in str(info.value)


def test_custom_wagner_coefficients_survive_the_case_file(tmp_path):
    import dataclasses

    from aeroharvest import WagnerApproximation, flutter, load_case

    base = load_case("seed-unsteady")
    custom = dataclasses.replace(
        base,
        aero=dataclasses.replace(
            base.aero, wagner=WagnerApproximation(A1=0.2, b1=0.1, A2=0.3, b2=0.5)
        ),
    )
    again = load_case(_write(tmp_path, to_toml(custom)))
    assert again.aero.wagner == custom.aero.wagner
    assert flutter(again).speed == flutter(custom).speed != flutter(base).speed
    with pytest.raises(ParameterError, match="wagner_A1 applies only"):
        with_overrides(load_case("seed-quasi-steady"), ["aero.wagner_A1=0.2"])


@given(
    st.one_of(
        st.floats(allow_nan=False).map(repr),
        st.integers(min_value=-(10**25), max_value=10**25).map(str),
        st.from_regex(r"[+-]?[0-9_.eE]{1,12}", fullmatch=True),
    )
)
def test_a_value_parses_as_toml_parses_it(raw):
    """The fast path for plain numbers in --set values gives TOML's value and type."""
    import tomllib

    from aeroharvest.casefile import parse_value

    try:
        expected = tomllib.loads(f"value = {raw}")["value"]
    except tomllib.TOMLDecodeError:
        expected = raw  # a bare word
    got = parse_value(raw)
    assert type(got) is type(expected)
    assert got == expected or (got != got and expected != expected)
