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
    [forcing]    frequency, plunge_force = 0, base_acceleration = 0 (section absent: unforced;
                 a shaker test in the time-domain commands, aeroharvest.model.forcing)

A case file whose top says ``units = "SI"`` describes the rig in SI units instead (schema
:data:`aeroharvest.model.si.SI_SCHEMA`: masses in kg, springs in N/m, a load in ohm, ...; a value
may be a string with its unit, ``"12.5 cm"``); it is read into the same dimensionless case, which
keeps the reference quantities (:class:`~aeroharvest.model.scales.Scales`) that bring its answers
back in SI, and its overrides are SI keys.

This module reads and writes the text; the schema, and reading and setting keys on a case, are
:mod:`aeroharvest.model.keys`'s. An unknown section or key, a wrong type or a value out of range is
a :class:`ParameterError` that names the key, the value and what is allowed.
"""

from __future__ import annotations

import os
import re
import stat
import tomllib
from pathlib import Path

from aeroharvest.model import Case
from aeroharvest.model.keys import (
    AERO_MODELS,
    NESTED,
    NON_NUMERIC,
    PETERS_ONLY,
    QUASI_STEADY_ONLY,
    SCHEMA,
    TOP_LEVEL,
    UNSTEADY_ONLY,
    case_from_table,
    case_to_table,
    split_key,
    with_values,
)
from aeroharvest.model.si import (
    PASSED_AERO,
    SI_SCHEMA,
    UNIT_SYSTEMS,
    case_from_si,
    si_from_case,
)
from aeroharvest.presets import PRESETS, preset
from aeroharvest.validation import ParameterError

__all__ = [
    "AERO_MODELS",
    "NESTED",
    "NON_NUMERIC",
    "PETERS_ONLY",
    "QUASI_STEADY_ONLY",
    "SCHEMA",
    "TOP_LEVEL",
    "UNSTEADY_ONLY",
    "as_case",
    "case_from_any_table",
    "case_from_table",
    "case_to_table",
    "load_case",
    "parse_value",
    "section_table",
    "si_table",
    "split_key",
    "to_toml",
    "with_overrides",
]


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
    table = case_to_table(case) if case.scales is None else si_table(case)
    lines = [f"units = {_toml_string(table.pop('units'))}"] if "units" in table else []
    lines.append(f"name = {_toml_string(table.pop('name'))}")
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


def si_table(case: Case) -> dict:
    """The SI table of an SI case: as it was read while the case is the one read from it.

    Parameters
    ----------
    case : Case
        A case with scales.

    Returns
    -------
    dict
        The SI case file's table: its numbers and units as written while ``case`` is the one read
        from it, made anew from the groups otherwise (:func:`~aeroharvest.model.si.si_from_case`).
    """
    import json

    source = case.scales.source if case.scales is not None else ""
    if source:
        table = json.loads(source)
        try:
            if case_from_si(table, case.name) == case:
                return table
        except ParameterError:
            pass
    return si_from_case(case)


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
    table.setdefault("name", path.stem)
    return case_from_any_table(table, str(path))


def case_from_any_table(table: dict, source: str = "case") -> Case:
    """A case from a case file's table, dimensionless or SI (``units = "SI"``).

    Parameters
    ----------
    table : dict
        The nested dictionary of a case file.
    source : str, optional
        Where the table came from, named in error messages.

    Returns
    -------
    Case
        The validated case; an SI one has its ``scales``.

    Raises
    ------
    ParameterError
        For ``units`` other than ``"SI"`` or ``"dimensionless"``, or what :func:`case_from_table`
        or :func:`~aeroharvest.model.si.case_from_si` refuses.
    """
    units = table.get("units", "dimensionless")
    if units not in UNIT_SYSTEMS:
        raise ParameterError(
            f"{source}: units = {units!r} is not a system of units; allowed are "
            f"{', '.join(repr(u) for u in UNIT_SYSTEMS)}",
            field="units",
            value=units,
            allowed=UNIT_SYSTEMS,
        )
    if units == "SI":
        return case_from_si(table, source)
    return case_from_table({k: v for k, v in table.items() if k != "units"}, source)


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
        return data.decode("utf-8-sig")  # a byte-order mark some editors write is not TOML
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


def parse_value(raw: str) -> object:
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
    if case.scales is not None:
        return _si_overrides(case, assignments, drop_harvester)
    values: dict[str, object] = {}
    for assignment in assignments:
        if "=" not in assignment or "." not in assignment.split("=", 1)[0]:
            raise ParameterError(
                f"assignment {assignment!r}: write section.key=value, e.g. harvester.kappa=8e-6",
                field="assignment",
                value=assignment,
                allowed="section.key=value",
            )
        target, raw = assignment.split("=", 1)
        section, key = split_key(target)
        if section not in SCHEMA:
            raise ParameterError(
                f"assignment {assignment!r}: unknown section {section!r}; allowed are "
                f"{', '.join(SCHEMA)}",
                field="assignment",
                value=assignment,
                allowed=tuple(SCHEMA),
            )
        if key not in SCHEMA[section]:
            raise ParameterError(
                f"assignment {assignment!r}: unknown key {section}.{key}; allowed keys in "
                f"[{section}] are {', '.join(SCHEMA[section])}",
                field="assignment",
                value=assignment,
                allowed=tuple(SCHEMA[section]),
            )
        values[f"{section}.{key}"] = parse_value(raw.strip())
    return with_values(case, values, drop_harvester=drop_harvester)


def _si_overrides(case: Case, assignments, drop_harvester: bool) -> Case:
    """:func:`with_overrides` of an SI case: the keys are its SI keys (``harvester.R=2e5``), set
    on the SI table the case was read from (a case changed since: on its SI keys made anew from
    the groups, within a few units in the last place), and the groups made from it."""
    if not assignments and not drop_harvester:  # the case as read
        return case
    table = si_table(case)  # the keys as read: those not set are not re-derived
    if drop_harvester:
        table.pop("harvester", None)
        table.get("initial", {}).pop("v", None)
    for assignment in assignments:
        target, equals, raw = assignment.partition("=")
        section, key = split_key(target.strip()) if "." in target else ("", target.strip())
        passed = PASSED_AERO if section == "aero" else ()
        if not equals or (key not in SI_SCHEMA.get(section, {}) and key not in passed):
            keys = (*SI_SCHEMA[section], *passed) if section in SI_SCHEMA else ()
            allowed = (
                f"the keys of [{section}] are {', '.join(keys)}"
                if keys
                else f"the sections are {', '.join(f'[{s}]' for s in SI_SCHEMA)}"
            )
            raise ParameterError(
                f"assignment {assignment!r} is not an SI key of this SI case: write "
                f'section.key=value (e.g. harvester.R=2e5 or harvester.R="200 kohm"); {allowed}',
                field="assignment",
                value=assignment,
                allowed=keys or tuple(SI_SCHEMA),
            )
        node = section_table(table, section, create=True)
        assert node is not None
        if section == "structure" and key in ("x_alpha", "S_alpha"):  # one of them
            node.pop("S_alpha" if key == "x_alpha" else "x_alpha", None)
        node[key] = parse_value(raw.strip())
    return case_from_si(table, case.name)
