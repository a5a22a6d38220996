"""Case files (TOML), presets by name, and overrides of single keys.

Schema (all dimensionless, ``../shared/docs/model.md``)::

    [structure]  beta, x_alpha, r_alpha, gamma, zeta_h = 0, zeta_alpha = 0, delta = 0
    [stiffness.plunge], [stiffness.pitch]
                 quadratic, cubic, quintic, freeplay, preload (all 0 by default; relative to the
                 linear stiffness of the degree of freedom; delta is stiffness.plunge.cubic, so
                 giving both is an error; see aeroharvest.model.nonlinearity)
    [aero]       model = "quasi-steady" | "unsteady" | "peters" | "theodorsen", mu, a,
                 chord = 2 and extra_pitch_damping = true (quasi-steady only: c/b, Eq. (2)'s last term),
                 wagner_A1, wagner_b1, wagner_A2, wagner_b2 (unsteady only; default R.T. Jones'),
                 states = 6 (peters only: inflow states, 1 to 10; a whole number)
                 ("theodorsen" is frequency-domain only: flutter, divergence, eigenvalues)
    [harvester]  kappa, lam, eta                 (section absent: the 2-DOF section)
    [initial]    h, alpha, h_dot, alpha_dot, x1, x2 (unsteady only), v (harvester only); default 0
                 (Peters' inflow states always start at 0, the indicial start)

An unknown section or key, a wrong type or a value out of range is a :class:`ParameterError` that
names the key, the value and what is allowed.
"""

from __future__ import annotations

import os
import re
import stat
import threading
import tomllib
from pathlib import Path

from aeroharvest.model import (
    Case,
    DegreeOfFreedomStiffness,
    Harvester,
    InitialConditions,
    PetersAerodynamics,
    QuasiSteadyAerodynamics,
    StiffnessNonlinearity,
    Structure,
    TheodorsenAerodynamics,
    UnsteadyAerodynamics,
    WagnerApproximation,
)
from aeroharvest.presets import PRESETS, preset
from aeroharvest.validation import ParameterError, check_choice

AERO_MODELS = ("quasi-steady", "unsteady", "peters", "theodorsen")
SCHEMA: dict[str, dict[str, bool]] = {
    # key -> required
    "structure": {
        "beta": True,
        "x_alpha": True,
        "r_alpha": True,
        "gamma": True,
        "zeta_h": False,
        "zeta_alpha": False,
        "delta": False,
    },
    "aero": {
        "model": True,
        "mu": True,
        "a": True,
        "chord": False,
        "extra_pitch_damping": False,
        "wagner_A1": False,
        "wagner_b1": False,
        "wagner_A2": False,
        "wagner_b2": False,
        "states": False,
    },
    "harvester": {"kappa": True, "lam": True, "eta": True},
    "stiffness.plunge": {key: False for key in DegreeOfFreedomStiffness.keys()},
    "stiffness.pitch": {key: False for key in DegreeOfFreedomStiffness.keys()},
    "initial": {name: False for name in InitialConditions.labels()},
}
#: Sections written as sub-tables of one TOML table (``[stiffness.plunge]`` is ``stiffness``'s).
NESTED = {"stiffness": ("plunge", "pitch")}
TOP_LEVEL = ("name",)
QUASI_STEADY_ONLY = ("chord", "extra_pitch_damping")
UNSTEADY_ONLY = ("wagner_A1", "wagner_b1", "wagner_A2", "wagner_b2")
PETERS_ONLY = ("states",)
#: Keys that are not numbers, and so cannot be swept.
NON_NUMERIC = ("aero.model", "aero.extra_pitch_damping")


def _check_keys(section: str, table: object, source: str) -> dict:
    if not isinstance(table, dict):
        raise ParameterError(f"{source}: [{section}] must be a table of keys, not {table!r}")
    allowed = SCHEMA[section]
    for key in table:
        if key not in allowed:
            raise ParameterError(
                f"{source}: unknown key {section}.{key} = {table[key]!r}; "
                f"allowed keys in [{section}] are {', '.join(allowed)}"
            )
    for key, required in allowed.items():
        if required and key not in table:
            raise ParameterError(
                f"{source}: [{section}] is missing the required key {section}.{key}"
            )
    return table


def split_key(target: str) -> tuple[str, str]:
    """``"stiffness.pitch.cubic"`` -> ``("stiffness.pitch", "cubic")``; ``"a.b"`` -> ``("a", "b")``."""
    section, _, key = target.strip().rpartition(".")
    return section, key


def section_table(table: dict, section: str, *, create: bool = False) -> dict | None:
    """The sub-table of ``table`` for a (possibly dotted) ``section``, or None if absent."""
    node = table
    for part in section.split("."):
        if part not in node:
            if not create:
                return None
            node[part] = {}
        node = node[part]
    return node


def _stiffness(table: dict, source: str) -> StiffnessNonlinearity:
    nested = table.get("stiffness", {})
    if not isinstance(nested, dict):
        raise ParameterError(f"{source}: [stiffness] must be a table, not {nested!r}")
    for key in nested:
        if key not in NESTED["stiffness"]:
            raise ParameterError(
                f"{source}: unknown section [stiffness.{key}]; allowed are "
                f"{', '.join('[stiffness.' + d + ']' for d in NESTED['stiffness'])}"
            )
    parts = {}
    for dof in NESTED["stiffness"]:
        section = f"stiffness.{dof}"
        values = _check_keys(section, nested.get(dof, {}), source)
        parts[dof] = DegreeOfFreedomStiffness(**values, section=section)
    return StiffnessNonlinearity(**parts)


def case_from_table(table: dict, source: str = "case") -> Case:
    """Build a :class:`Case` from the nested dictionary of a case file.

    Parameters
    ----------
    table : dict
        The nested dictionary of a case file (what :func:`tomllib.loads` gives).
    source : str, optional
        Where the table came from, named in error messages.

    Returns
    -------
    Case
        The validated case.

    Raises
    ------
    ParameterError
        For an unknown table or key, a wrong type or a value out of range.

    See Also
    --------
    case_to_table : The inverse.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> table = ah.case_to_table(ah.load_case("seed-quasi-steady"))
    >>> table["harvester"]["kappa"]
    5e-06
    >>> ah.case_from_table(table).harvester.kappa
    5e-06
    """
    top = {section.split(".")[0] for section in SCHEMA}
    for key in table:
        if key not in top and key not in TOP_LEVEL:
            raise ParameterError(
                f"{source}: unknown section or key {key!r}; allowed are "
                f"{', '.join('[' + s + ']' for s in SCHEMA)} and {', '.join(TOP_LEVEL)}"
            )
    for section in ("structure", "aero"):
        if section not in table:
            raise ParameterError(f"{source}: the required section [{section}] is missing")
    structure = Structure(**_check_keys("structure", table["structure"], source))
    aero_table = dict(_check_keys("aero", table["aero"], source))
    model = check_choice("aero.model", aero_table.pop("model"), AERO_MODELS)
    wagner = {
        k.removeprefix("wagner_"): aero_table.pop(k)
        for k in list(aero_table)
        if k.startswith("wagner_")
    }
    if wagner and model != "unsteady":
        raise ParameterError(
            f"{source}: aero.wagner_{next(iter(wagner))} applies only to aero.model = "
            f"'unsteady' (the {model} model has no Wagner lag)"
        )
    if "states" in aero_table and model != "peters":
        raise ParameterError(
            f"{source}: aero.states = {aero_table['states']!r} applies only to aero.model = "
            f"'peters' (its number of inflow states); the model here is {model!r}"
        )
    if model != "quasi-steady":
        for key in QUASI_STEADY_ONLY:
            if key in aero_table:
                raise ParameterError(
                    f"{source}: aero.{key} = {aero_table[key]!r} applies only to "
                    f"aero.model = 'quasi-steady' (the {model} model is Theodorsen's, c = 2b)"
                )
    if model == "quasi-steady":
        aero = QuasiSteadyAerodynamics(**aero_table)
    elif model == "unsteady":
        aero = UnsteadyAerodynamics(**aero_table, wagner=WagnerApproximation(**wagner))
    elif model == "peters":
        aero = PetersAerodynamics(**aero_table)
    else:
        aero = TheodorsenAerodynamics(**aero_table)
    harvester = None
    if "harvester" in table:
        harvester = Harvester(**_check_keys("harvester", table["harvester"], source))
    stiffness = _stiffness(table, source)
    initial = InitialConditions(**_check_keys("initial", table.get("initial", {}), source))
    name = table.get("name", Path(source).stem if source != "case" else "case")
    if not isinstance(name, str):
        raise ParameterError(f"{source}: name = {name!r} must be a string")
    return Case(
        structure=structure,
        aero=aero,
        harvester=harvester,
        stiffness=stiffness,
        initial=initial,
        name=name,
    )


def case_to_table(case: Case) -> dict:
    """The nested dictionary of a case file for ``case`` (inverse of :func:`case_from_table`).

    Parameters
    ----------
    case : Case
        The case.

    Returns
    -------
    dict
        The nested dictionary, one table per part; :func:`case_from_table` reads it back.

    See Also
    --------
    case_from_table : The inverse.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> sorted(ah.case_to_table(ah.load_case("seed-unsteady")))
    ['aero', 'harvester', 'initial', 'name', 'structure']
    """
    table = case.to_dict()
    table.pop("reading", None)
    return table


def to_toml(case: Case) -> str:
    """A case file's text for ``case``.

    Parameters
    ----------
    case : Case
        The case.

    Returns
    -------
    str
        TOML text that :func:`load_case` reads back as the same case.

    See Also
    --------
    load_case : Reads it back.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> text = ah.to_toml(ah.load_case("seed-quasi-steady"))
    >>> print(text.splitlines()[0])
    name = "seed-quasi-steady"
    """
    table = case_to_table(case)
    lines = [f"name = {_toml_string(table.pop('name'))}"]
    sections = []
    for section, values in table.items():
        if section in NESTED:
            sections += [(f"{section}.{part}", v) for part, v in values.items()]
        else:
            sections.append((section, values))
    for section, values in sections:
        lines.append(f"\n[{section}]")
        for key, value in values.items():
            if isinstance(value, str):
                lines.append(f"{key} = {_toml_string(value)}")
            elif isinstance(value, bool):
                lines.append(f"{key} = {'true' if value else 'false'}")
            else:
                lines.append(f"{key} = {value!r}")
    return "\n".join(lines) + "\n"


def _toml_string(text: str) -> str:
    """``text`` as a TOML basic string (quotes, backslashes and control characters escaped)."""
    escaped = {'"': '\\"', "\\": "\\\\", "\n": "\\n", "\t": "\\t", "\r": "\\r"}
    out = []
    for char in text:
        if char in escaped:
            out.append(escaped[char])
        elif ord(char) < 0x20 or ord(char) == 0x7F:
            out.append(f"\\u{ord(char):04x}")
        else:
            out.append(char)
    return '"' + "".join(out) + '"'


def as_case(case: Case | str | Path) -> Case:
    """``case`` itself, or the case file or preset it names."""
    if isinstance(case, Case):
        return case
    if isinstance(case, str | Path):
        return load_case(case)
    raise ParameterError(f"case = {case!r} must be a Case, a case file or a preset name")


def load_case(path_or_preset: str | Path) -> Case:
    """A case from a TOML file, or a preset by name.

    Parameters
    ----------
    path_or_preset : str or pathlib.Path
        Path of a case file (schema in the module docstring) or a name of
        :data:`aeroharvest.presets.PRESETS`.

    Returns
    -------
    Case
        The validated case.

    Raises
    ------
    ParameterError
        For a file that is not readable UTF-8 TOML, an unknown key, a wrong type or a value out of range (naming the key, the value and what is allowed).

    See Also
    --------
    to_toml : The text of a case file.
    with_overrides : Change some keys.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> case = ah.load_case("seed-quasi-steady")
    >>> case.name, case.aero.model_name, case.state_labels
    ('seed-quasi-steady', 'quasi-steady', ('h', 'alpha', 'h_dot', 'alpha_dot', 'v'))
    """
    text = str(path_or_preset)
    if text in PRESETS:
        return preset(text)
    path = Path(text)
    table = _parse_toml(_read_case_file(path, text), str(path))
    return case_from_table(table, str(path))


#: A case file is a few hundred bytes; anything beyond this is not one.
MAX_CASE_FILE_BYTES = 1 << 20


def _read_case_file(path: Path, text: str) -> str:
    """The text of a case file; anything that is not a readable, regular UTF-8 file is refused."""
    try:
        # O_NONBLOCK: opening a FIFO must not wait for a writer (it is refused just below)
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except FileNotFoundError:
        raise ParameterError(
            f"case {text!r} is neither a case file nor a preset; presets are "
            f"{', '.join(sorted(PRESETS))}"
        ) from None
    except IsADirectoryError:
        raise ParameterError(f"case {text!r} is a directory, not a case file") from None
    except (OSError, ValueError) as exc:  # permission denied, a name with a NUL byte, ...
        reason = getattr(exc, "strerror", None) or str(exc)
        raise ParameterError(f"case {text!r}: cannot be read ({reason})") from None
    try:
        info = os.fstat(fd)
        if stat.S_ISDIR(info.st_mode):
            raise ParameterError(f"case {text!r} is a directory, not a case file")
        if not stat.S_ISREG(info.st_mode):
            raise ParameterError(
                f"case {text!r} is not a regular file (a FIFO, socket or device): give a TOML "
                "case file"
            )
        if info.st_size > MAX_CASE_FILE_BYTES:
            raise ParameterError(
                f"case {text!r} is {info.st_size} bytes: not a case file (at most "
                f"{MAX_CASE_FILE_BYTES} bytes)"
            )
        with os.fdopen(fd, "rb", closefd=False) as handle:
            data = handle.read(MAX_CASE_FILE_BYTES + 1)
    except OSError as exc:
        raise ParameterError(f"case {text!r}: cannot be read ({exc.strerror or exc})") from None
    finally:
        os.close(fd)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ParameterError(
            f"case {text!r} is not UTF-8 text (byte {data[exc.start]:#04x} at position "
            f"{exc.start}): a case file is TOML, in UTF-8"
        ) from None


def _parse_toml(text: str, source: str) -> dict:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{source}: not valid TOML: {exc}") from None
    except RecursionError:
        raise ParameterError(f"{source}: not a case file (values nested too deeply)") from None
    except ValueError as exc:  # e.g. an integer of more digits than Python converts
        raise ParameterError(f"{source}: not valid TOML: {exc}") from None


# TOML's plain decimal integers and floats (no underscores, no leading zeros, digits on both sides
# of a point): what Python's int() and float() read the same way, without a TOML parse each
_TOML_INTEGER = re.compile(r"[+-]?(?:0|[1-9][0-9]*)")
_TOML_FLOAT = re.compile(r"[+-]?(?:0|[1-9][0-9]*)(?:\.[0-9]+)?(?:[eE][+-]?[0-9]+)?")


def _parse_value(raw: str) -> object:
    if _TOML_INTEGER.fullmatch(raw):
        if len(raw) < 19:  # long ones: TOML's own bounds and errors
            return int(raw)
    elif _TOML_FLOAT.fullmatch(raw):
        return float(raw)
    try:
        table = tomllib.loads(f"value = {raw}")
    except tomllib.TOMLDecodeError:
        return raw  # a bare word, e.g. aero.model=unsteady
    except (RecursionError, ValueError):
        raise ParameterError(f"value {raw[:40]!r}... is not a value of a case key") from None
    if set(table) != {"value"}:  # e.g. "1\nother = 2": one value, not more TOML
        raise ParameterError(f"value {raw[:40]!r} is not a single value")
    return table["value"]


_TABLES: dict[int, tuple[Case, dict]] = {}
_TABLES_LOCK = threading.Lock()  # sweeps' Dask workers may be threads of one process


def _table_of(case: Case) -> dict:
    """A copy of :func:`case_to_table` of ``case``; the table itself is remembered for the last few
    case objects (a sweep applies its assignments to one base case at every point)."""
    with _TABLES_LOCK:
        found = _TABLES.get(id(case))
    if found is None or found[0] is not case:
        found = (case, case_to_table(case))  # the case kept: its id is not reused while here
        with _TABLES_LOCK:
            if len(_TABLES) >= 8:
                _TABLES.pop(next(iter(_TABLES)))
            _TABLES[id(case)] = found
    return _copied(found[1])


def _copied(table):
    """A copy of a case table's nested dicts and lists (the leaves, numbers and strings, shared)."""
    if isinstance(table, dict):
        return {key: _copied(value) for key, value in table.items()}
    if isinstance(table, list):
        return [_copied(value) for value in table]
    return table


def with_overrides(
    case: Case, assignments: list[str] | tuple[str, ...] = (), *, drop_harvester: bool = False
) -> Case:
    """``case`` with ``section.key=value`` assignments applied (values in TOML syntax).

    Parameters
    ----------
    case : Case
        The case to change.
    assignments : sequence of str, optional
        E.g. ``["harvester.kappa=8e-6", "aero.model=unsteady"]``; a section absent from the case
        (``[harvester]``) is created from the keys given.
    drop_harvester : bool, optional
        Remove the harvester (and the voltage's initial value): the 2-DOF section.

    Returns
    -------
    Case
        A new, validated case; ``case`` is unchanged.

    Raises
    ------
    ParameterError
        For an assignment that is not ``section.key=value``, an unknown key, or a value the case's validation refuses.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> case = ah.load_case("seed-quasi-steady")
    >>> ah.with_overrides(case, ["harvester.kappa=8e-6", "structure.delta=0"]).harvester.kappa
    8e-06
    >>> ah.with_overrides(case, drop_harvester=True).state_labels
    ('h', 'alpha', 'h_dot', 'alpha_dot')
    """
    table = _table_of(case)
    explicit: set[str] = set()
    for assignment in assignments:
        if "=" not in assignment or "." not in assignment.split("=", 1)[0]:
            raise ParameterError(
                f"--set {assignment!r}: write section.key=value, e.g. harvester.kappa=8e-6"
            )
        target, raw = assignment.split("=", 1)
        section, key = split_key(target)
        if section not in SCHEMA:
            raise ParameterError(
                f"--set {assignment!r}: unknown section {section!r}; allowed are {', '.join(SCHEMA)}"
            )
        if key not in SCHEMA[section]:
            raise ParameterError(
                f"--set {assignment!r}: unknown key {section}.{key}; allowed keys in [{section}] "
                f"are {', '.join(SCHEMA[section])}"
            )
        section_table(table, section, create=True)[key] = _parse_value(raw.strip())
        explicit.add(target.strip())
    if "aero.model" in explicit and table["aero"]["model"] != case.aero.model_name:
        # Keys that belong to the old model only go with it, unless set explicitly.
        for key in QUASI_STEADY_ONLY + UNSTEADY_ONLY + PETERS_ONLY:
            if f"aero.{key}" not in explicit:
                table["aero"].pop(key, None)
        for lag in ("x1", "x2"):
            if f"initial.{lag}" not in explicit:
                table.get("initial", {}).pop(lag, None)
    if drop_harvester:
        table.pop("harvester", None)
        table.get("initial", {}).pop("v", None)
    return case_from_table(table, case.name)
