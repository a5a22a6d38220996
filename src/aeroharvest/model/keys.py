"""Case keys: a case's parameters by their dotted names, read from and set on frozen cases.

A key is ``section.name`` as case files write it: ``structure.delta``, ``aero.mu``,
``harvester.kappa``, ``stiffness.pitch.cubic``, ``initial.h``. The schema (:data:`SCHEMA`: every
section, its keys, which are required) is derived from the model's dataclasses, so a field added to
a part of the model is a key at once. :func:`with_values` sets keys with
:func:`dataclasses.replace` (each part validates itself on construction, as it always does) and
:func:`value_of` reads one; :func:`case_from_table` and :func:`case_to_table` map a case to the
nested dictionary of a case file and back. Nothing here reads or writes text:
:mod:`aeroharvest.casefile` parses TOML and calls these.

An unknown key, a key of another aerodynamic model, a wrong type or a value out of range is a
:class:`~aeroharvest.validation.ParameterError` that names the key, the value and what is allowed
(also as its ``field``, ``value`` and ``allowed`` attributes).
"""

from __future__ import annotations

import dataclasses
import datetime
import functools
import math
from collections.abc import Mapping
from numbers import Real
from pathlib import Path
from types import MappingProxyType
from typing import Any, TypedDict, TypeVar

from aeroharvest.model.aerodynamics import (
    AERODYNAMIC_MODELS,
    Aerodynamics,
    PetersAerodynamics,
    QuasiSteadyAerodynamics,
    TheodorsenAerodynamics,
    UnsteadyAerodynamics,
    WagnerApproximation,
)
from aeroharvest.model.case import Case, InitialConditions
from aeroharvest.model.forcing import Forcing
from aeroharvest.model.harvester import Harvester
from aeroharvest.model.nonlinearity import DegreeOfFreedomStiffness, StiffnessNonlinearity
from aeroharvest.model.structure import Structure
from aeroharvest.validation import ParameterError, check_choice

#: The aerodynamic models by the name a case file gives them (``aero.model``).
AERO_MODELS = tuple(model.model_name for model in AERODYNAMIC_MODELS)
#: Prefix of the keys of R.T. Jones' Wagner approximation (``aero.wagner_A1`` is ``wagner.A1``).
WAGNER = "wagner_"

#: Values of one section's keys as a caller or a case file gives them: of any type here, each
#: checked by the dataclass that takes it (the parts validate their fields on construction).
SectionValues = dict[str, Any]
#: The optional parts of a case, made from their section's keys.
_Part = TypeVar("_Part", Harvester, Forcing)


class _CaseParts(TypedDict, total=False):
    """The parts of a case that :func:`with_values` replaces, by :class:`Case` field."""

    structure: Structure
    aero: Aerodynamics
    harvester: Harvester | None
    forcing: Forcing | None
    stiffness: StiffnessNonlinearity
    initial: InitialConditions


def _fields(cls) -> dict[str, bool]:
    """The init fields of a dataclass and whether each is required (has no default)."""
    return {
        f.name: f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
        for f in dataclasses.fields(cls)
        if f.init
    }


def _aero_fields() -> dict[str, bool]:
    """``model`` and the union of every model's keys, in the order of the models; a key is
    required where every model requires it."""
    keys: dict[str, bool] = {"model": True}
    for model in AERODYNAMIC_MODELS:
        for name, required in _fields(model).items():
            if name == "wagner":
                for part in _fields(WagnerApproximation):
                    keys.setdefault(WAGNER + part, False)
            else:
                keys[name] = keys.get(name, required) and required
    return keys


def _model_keys(model) -> tuple[str, ...]:
    """The ``aero`` keys of one model (``wagner_*`` for the unsteady one's Wagner terms)."""
    out = []
    for name in _fields(model):
        if name == "wagner":
            out += [WAGNER + part for part in _fields(WagnerApproximation)]
        else:
            out.append(name)
    return tuple(out)


#: Every section of a case and its keys, each with whether it is required, as case files know them.
SCHEMA: Mapping[str, Mapping[str, bool]] = MappingProxyType(
    {
        "structure": MappingProxyType(_fields(Structure)),
        "aero": MappingProxyType(_aero_fields()),
        "harvester": MappingProxyType(_fields(Harvester)),
        "stiffness.plunge": MappingProxyType(dict.fromkeys(DegreeOfFreedomStiffness.keys(), False)),
        "stiffness.pitch": MappingProxyType(dict.fromkeys(DegreeOfFreedomStiffness.keys(), False)),
        "initial": MappingProxyType(dict.fromkeys(InitialConditions.labels(), False)),
        "forcing": MappingProxyType(_fields(Forcing)),
    }
)
#: Keys that only one aerodynamic model has, by model name.
MODEL_ONLY: Mapping[str, tuple[str, ...]] = MappingProxyType(
    {
        model.model_name: tuple(
            key
            for key in _model_keys(model)
            if not all(key in _model_keys(other) for other in AERODYNAMIC_MODELS)
        )
        for model in AERODYNAMIC_MODELS
    }
)
#: The ``aero`` keys every model has (a new ``aero.model`` keeps them).
COMMON_AERO = tuple(
    key
    for key in _model_keys(AERODYNAMIC_MODELS[0])
    if all(key in _model_keys(model) for model in AERODYNAMIC_MODELS)
)
QUASI_STEADY_ONLY, UNSTEADY_ONLY = MODEL_ONLY["quasi-steady"], MODEL_ONLY["unsteady"]
PETERS_ONLY = MODEL_ONLY["peters"]
#: Keys that are not numbers, and so cannot be swept or continued.
NON_NUMERIC = ("aero.model", "aero.extra_pitch_damping")
#: Sections written as sub-tables of one table (``[stiffness.plunge]`` is ``stiffness``'s).
NESTED = MappingProxyType({"stiffness": ("plunge", "pitch")})
#: Keys outside every section.
TOP_LEVEL = ("name",)


def split_key(key: str) -> tuple[str, str]:
    """``"stiffness.pitch.cubic"`` -> ``("stiffness.pitch", "cubic")``; ``"a.b"`` -> ``("a", "b")``.

    Parameters
    ----------
    key : str
        A dotted key.

    Returns
    -------
    tuple of str
        The section (possibly dotted) and the key's name in it.
    """
    section, _, name = key.strip().rpartition(".")
    return section, name


@functools.cache
def numeric_keys() -> tuple[str, ...]:
    """Every key whose value is a number (what a sweep or a continuation can vary).

    Returns
    -------
    tuple of str
        ``section.name`` of every numeric key, in schema order.
    """
    return tuple(
        f"{section}.{name}"
        for section, names in SCHEMA.items()
        for name in names
        if f"{section}.{name}" not in NON_NUMERIC
    )


def check_key(key: object, *, numeric: bool = False, role: str = "key") -> tuple[str, str]:
    """``key`` split into its section and name, if it is a key of the schema.

    Parameters
    ----------
    key : str
        A dotted key.
    numeric : bool, optional
        Also require a number-valued key (not ``aero.model``).
    role : str, optional
        What the key is to the caller, named in the message (``"key"``, ``"parameter"``...).

    Returns
    -------
    tuple of str
        The section and the name.

    Raises
    ------
    ParameterError
        If ``key`` is not a key (numeric, if asked), naming what is allowed.
    """
    section, name = split_key(key) if isinstance(key, str) else ("", "")
    if section in SCHEMA and name in SCHEMA[section]:
        if not (numeric and f"{section}.{name}" in NON_NUMERIC):
            return section, name
    allowed = numeric_keys() if numeric else tuple(f"{s}.{n}" for s in SCHEMA for n in SCHEMA[s])
    kind = "a numeric case key" if numeric else "a case key"
    if isinstance(key, str) and section in SCHEMA and name not in SCHEMA[section]:
        message = (
            f"{role} {key!r}: unknown key {section}.{name}; allowed keys in [{section}] are "
            f"{', '.join(SCHEMA[section])}"
        )
    elif isinstance(key, str) and not numeric and section not in SCHEMA:
        message = f"{role} {key!r}: unknown section {section!r}; allowed are {', '.join(SCHEMA)}"
    else:
        message = f"{role} {key!r} is not {kind}; allowed are {', '.join(allowed)}"
    raise ParameterError(message, field=role, value=key, allowed=allowed)


def value_of(case: Case, key: str) -> Any:
    """The value of ``key`` in ``case``.

    Parameters
    ----------
    case : Case
        The case.
    key : str
        A key of the schema (:data:`SCHEMA`).

    Returns
    -------
    float, int, bool or str
        The value (``aero.model``: the model's name).

    Raises
    ------
    ParameterError
        If ``key`` is not a key, or the case has no such part (no harvester; a key of another
        aerodynamic model).
    """
    section, name = check_key(key)
    if section == "aero":
        if name == "model":
            return case.aero.model_name
        if name not in _model_keys(type(case.aero)):
            raise ParameterError(
                f"{key}: the {case.aero.model_name} model has no such key",
                field=key,
                allowed=tuple(f"aero.{k}" for k in _model_keys(type(case.aero))),
            )
        if name.startswith(WAGNER):
            # only the unsteady model has wagner_* keys (checked just above)
            assert isinstance(case.aero, UnsteadyAerodynamics)
            return getattr(case.aero.wagner, name.removeprefix(WAGNER))
        return getattr(case.aero, name)
    part = _part(case, section)
    if part is None:
        raise ParameterError(f"{key}: the case has no {section}", field=key)
    return getattr(part, name)


def _part(case: Case, section: str):
    if section.startswith("stiffness."):
        return getattr(case.stiffness, section.removeprefix("stiffness."))
    return getattr(case, section)


#: The largest magnitude of a case key's value: no physical coefficient of the dimensionless model
#: is anywhere near it, and the model's products of such values overflow.
MAX_KEY_VALUE = 1e100


def _check_size(key: str, value: object, source: str = "") -> None:
    """A number beyond :data:`MAX_KEY_VALUE` is refused (the model's dataclasses check the rest)."""
    try:  # not a number: the key's own check says so
        number = float(value) if isinstance(value, Real) and not isinstance(value, bool) else 0.0
    except OverflowError:  # beyond floats: the key's own check says it is not finite
        return
    if math.isfinite(number) and abs(number) > MAX_KEY_VALUE:
        where = f"{source}: " if source else ""
        raise ParameterError(
            f"{where}{key} = {value!r} is too large: a case key's value is at most "
            f"{MAX_KEY_VALUE:g} in magnitude (no physical value of the dimensionless model is "
            "near it)",
            field=key,
            value=value,
            allowed=f"|value| <= {MAX_KEY_VALUE:g}",
        )


def _grouped(values: Mapping[str, object]) -> dict[str, SectionValues]:
    by_section: dict[str, SectionValues] = {}
    for key, value in values.items():
        section, name = check_key(key)
        _check_size(key, value)
        by_section.setdefault(section, {})[name] = value
    return by_section


def _required(section: str, given: Mapping[str, object], source: str) -> None:
    for name, required in SCHEMA[section].items():
        if required and name not in given:
            raise ParameterError(
                f"{source}: [{section}] is missing the required key {section}.{name}",
                field=f"{section}.{name}",
            )


def _check_model_keys(model: str, given: Mapping[str, object], source: str) -> None:
    """Refuse keys that belong to another aerodynamic model than ``model``."""
    wagner = [k for k in given if k.startswith(WAGNER)]
    if wagner and model != "unsteady":
        raise ParameterError(
            f"{source}: aero.{wagner[0]} applies only to aero.model = 'unsteady' (the {model} "
            "model has no Wagner lag)",
            field=f"aero.{wagner[0]}",
            value=given[wagner[0]],
        )
    if "states" in given and model != "peters":
        raise ParameterError(
            f"{source}: aero.states = {given['states']!r} applies only to aero.model = 'peters' "
            f"(its number of inflow states); the model here is {model!r}",
            field="aero.states",
            value=given["states"],
        )
    if model != "quasi-steady":
        for key in QUASI_STEADY_ONLY:
            if key in given:
                raise ParameterError(
                    f"{source}: aero.{key} = {given[key]!r} applies only to aero.model = "
                    f"'quasi-steady' (the {model} model is Theodorsen's, c = 2b)",
                    field=f"aero.{key}",
                    value=given[key],
                )


def _aerodynamics(model: str, given: Mapping[str, Any]) -> Aerodynamics:
    """The aerodynamic model ``model`` from its ``aero`` keys (``model`` itself left out)."""
    keys = dict(given)
    wagner = {k.removeprefix(WAGNER): keys.pop(k) for k in list(keys) if k.startswith(WAGNER)}
    if model == "quasi-steady":
        return QuasiSteadyAerodynamics(**keys)
    if model == "unsteady":
        return UnsteadyAerodynamics(**keys, wagner=WagnerApproximation(**wagner))
    if model == "peters":
        return PetersAerodynamics(**keys)
    return TheodorsenAerodynamics(**keys)


def _aero_with(aero: Aerodynamics, given: Mapping[str, Any], source: str) -> Aerodynamics:
    """``aero`` with the ``aero`` keys ``given``; a new ``model`` starts from ``mu`` and ``a``."""
    changes = dict(given)
    model = aero.model_name
    if "model" in changes:
        model = check_choice("aero.model", changes.pop("model"), AERO_MODELS)
    _check_model_keys(model, changes, source)
    if model != aero.model_name:  # the keys every model has go with the new one
        common = {key: getattr(aero, key) for key in COMMON_AERO}
        return _aerodynamics(model, {**common, **changes})
    wagner = {k.removeprefix(WAGNER): changes.pop(k) for k in list(changes) if k.startswith(WAGNER)}
    if wagner:
        # _check_model_keys let Wagner keys through for the unsteady model alone
        assert isinstance(aero, UnsteadyAerodynamics)
        changes["wagner"] = dataclasses.replace(aero.wagner, **wagner)
    return dataclasses.replace(aero, **changes) if changes else aero


def with_values(
    case: Case, values: Mapping[str, object] | None = None, *, drop_harvester: bool = False
) -> Case:
    """``case`` with the keys of ``values`` set, every changed part validated anew.

    Parameters
    ----------
    case : Case
        The case to change (unchanged itself: cases are frozen).
    values : mapping of str to object, optional
        ``{"harvester.kappa": 8e-6, "aero.model": "unsteady"}``. A harvester absent from the case
        is created from the ``harvester`` keys given (all of them are then required). A new
        ``aero.model`` keeps ``mu`` and ``a``, drops the old model's own keys and, unless they are
        given, the initial values of its lag states.
    drop_harvester : bool, optional
        Remove the harvester (and the voltage's initial value): the 2-DOF section.

    Returns
    -------
    Case
        The new case.

    Raises
    ------
    ParameterError
        For an unknown key, a key of another aerodynamic model, or a value the model refuses.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> from aeroharvest.model.keys import with_values
    >>> case = ah.load_case("seed-quasi-steady")
    >>> with_values(case, {"harvester.kappa": 8e-6}).harvester.kappa
    8e-06
    >>> with_values(case, {"aero.model": "unsteady"}).state_labels
    ('h', 'alpha', 'h_dot', 'alpha_dot', 'x1', 'x2', 'v')
    """
    if not isinstance(case, Case):
        raise ParameterError(f"case = {case!r} must be a Case", field="case", value=case)
    given = _grouped(values or {})
    source = case.name
    parts: _CaseParts = {}
    if "structure" in given:
        parts["structure"] = dataclasses.replace(case.structure, **given["structure"])
    if "aero" in given:
        parts["aero"] = _aero_with(case.aero, given["aero"], source)
    if drop_harvester:
        parts["harvester"] = None
    elif "harvester" in given:
        parts["harvester"] = _part_with(Harvester, case.harvester, given["harvester"], source)
    if "forcing" in given:
        parts["forcing"] = _part_with(Forcing, case.forcing, given["forcing"], source)
    degrees = {
        section.removeprefix("stiffness."): dataclasses.replace(
            getattr(case.stiffness, section.removeprefix("stiffness.")), **changes
        )
        for section, changes in given.items()
        if section.startswith("stiffness.")
    }
    if degrees:
        parts["stiffness"] = dataclasses.replace(case.stiffness, **degrees)
    initial = dict(given.get("initial", {}))
    new_aero = parts.get("aero", case.aero)
    if new_aero.model_name != case.aero.model_name:
        for lag in ("x1", "x2"):  # the old model's lag states go with it, unless given
            initial.setdefault(lag, 0.0)
    if drop_harvester:
        initial["v"] = 0.0
    if initial:
        parts["initial"] = dataclasses.replace(case.initial, **initial)
    return dataclasses.replace(case, **parts) if parts else case


def _part_with(cls: type[_Part], part: _Part | None, values: SectionValues, source: str) -> _Part:
    """An optional part with ``values``: made (its required keys given) or replaced."""
    if part is None:
        _required(cls.__name__.lower(), values, source)  # the section is the part's name
        return cls(**values)
    return dataclasses.replace(part, **values)


def _optional(cls: type[_Part], table: dict, source: str) -> _Part | None:
    """An optional part (harvester, forcing) of a case file's table, None where it has none."""
    section = cls.__name__.lower()
    return cls(**_check_keys(section, table[section], source)) if section in table else None


def _check_toml_type(key: str, value: object, source: str) -> None:
    """A TOML boolean or date where a number is needed, said as the file writes it (``true``,
    ``1979-05-27``), not as Python shows it (``True``, ``datetime.date(1979, 5, 27)``)."""
    if key not in numeric_keys():
        return
    if isinstance(value, bool):
        kind, text = "a boolean", "true" if value else "false"
    elif isinstance(value, datetime.date | datetime.time):
        kind, text = "a date or time", value.isoformat()
    else:
        return
    raise ParameterError(
        f"{source}: {key} = {text} is {kind}: a number is required", field=key, value=value
    )


def _check_keys(section: str, table: object, source: str) -> dict:
    if not isinstance(table, dict):
        raise ParameterError(f"{source}: [{section}] must be a table of keys, not {table!r}")
    allowed = SCHEMA[section]
    for key in table:
        _check_size(f"{section}.{key}", table[key], source)
        _check_toml_type(f"{section}.{key}", table[key], source)
        if key not in allowed:
            raise ParameterError(
                f"{source}: unknown key {section}.{key} = {table[key]!r}; "
                f"allowed keys in [{section}] are {', '.join(allowed)}",
                field=f"{section}.{key}",
                value=table[key],
                allowed=tuple(allowed),
            )
    _required(section, table, source)
    return table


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
    for section in ("structure", "aero", "harvester", "initial", "forcing"):
        if section in table and not isinstance(table[section], dict):  # before what is missing
            raise ParameterError(
                f"{source}: [{section}] must be a table of keys, not {section} = {table[section]!r}"
            )
    for section in ("structure", "aero"):
        if section not in table:
            raise ParameterError(f"{source}: the required section [{section}] is missing")
    structure = Structure(**_check_keys("structure", table["structure"], source))
    aero_table = dict(_check_keys("aero", table["aero"], source))
    model = check_choice("aero.model", aero_table.pop("model"), AERO_MODELS)
    _check_model_keys(model, aero_table, source)
    aero = _aerodynamics(model, aero_table)
    harvester = _optional(Harvester, table, source)
    forcing = _optional(Forcing, table, source)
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
        forcing=forcing,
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
    table.pop("scales", None)
    return table
