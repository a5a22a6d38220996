"""``--setting KEY=VALUE``: every field of a command's settings from the command line.

A command's own flags (``--max-time``, ``--rtol``) set the fields a user changes most; every other
field of its settings dataclass (and of its integrator, where it has one) is one ``--setting``
away, so that every hint a result gives names something the user can type. The values are TOML
values (``settle_rtol=1e-4``, ``signal="alpha"``); the settings validate them as they do in
Python, and a mistake names the ``--setting`` the user gave.
"""

from __future__ import annotations

import ast
import dataclasses
import importlib
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import click

from aeroharvest.validation import ParameterError

#: The settings of each quantity ``aeroharvest sweep --quantity`` evaluates, by dotted name (the
#: sweep's help lists their keys without importing the analyses; tests/test_quick_start.py checks
#: them against :data:`aeroharvest.sweeps.QUANTITIES`).
SWEEP_SETTINGS = {
    "flutter": "aeroharvest.analysis.linear.common.FlutterSettings",
    "search": "aeroharvest.analysis.time.search.SearchSettings",
    "lco": "aeroharvest.analysis.cycles.common.CycleSettings",
    "response": "aeroharvest.analysis.time.response.ResponseSettings",
}
INTEGRATOR_SETTINGS = "aeroharvest.integrators.settings.IntegratorSettings"
_PACKAGE_ROOT = Path(__file__).resolve().parents[2]


def parse_settings(pairs: Iterable[str]) -> dict[str, Any]:
    """``KEY=VALUE`` pairs as a dict of TOML values (each key once).

    Raises
    ------
    ParameterError
        For a pair without ``=`` or a key given twice.
    """
    from aeroharvest.casefile import parse_value

    out: dict[str, Any] = {}
    for pair in pairs:
        if "=" not in pair:
            raise ParameterError(f"--setting {pair!r}: write key=value, e.g. t_end=500")
        key, raw = pair.split("=", 1)
        key = key.strip()
        if key in out:
            raise ParameterError(f"--setting {key!r} is given twice: give it once")
        out[key] = parse_value(raw.strip())
    return out


def _integrator_options() -> tuple[str, ...]:
    from aeroharvest.integrators.settings import IntegratorSettings

    return IntegratorSettings.option_names()


def _scalar_fields(kind: type) -> tuple[str, ...]:
    """The fields of ``kind`` a value on the command line can set (not nested settings)."""
    return tuple(
        f.name
        for f in dataclasses.fields(kind)
        if f.name != "integrator" and not _is_settings(f.default)
    )


def _is_settings(value: object) -> bool:
    return dataclasses.is_dataclass(value) and not isinstance(value, type)


def setting_keys(kind: type) -> tuple[str, ...]:
    """The keys ``--setting`` takes for settings of ``kind``: its scalar fields, then its
    integrator's options where it has an integrator (``kind`` itself may be the integrator's)."""
    from aeroharvest.integrators.settings import IntegratorSettings

    if kind is IntegratorSettings:
        return _integrator_options()
    names = _scalar_fields(kind)
    if "integrator" in {f.name for f in dataclasses.fields(kind)}:
        names += tuple(n for n in _integrator_options() if n not in names)
    return names


def apply_settings(
    settings: Any,
    pairs: Iterable[str],
    own_flags: Mapping[str, str] | None = None,
    scales: Any = None,
) -> Any:
    """``settings`` with the ``--setting`` pairs applied (validated by the settings themselves).

    Parameters
    ----------
    settings : dataclass instance
        The command's settings as its flags made them.
    pairs : iterable of str
        ``KEY=VALUE`` from ``--setting``.
    own_flags : mapping, optional
        Key to the command's own flag for it (``{"max_time": "--max-time"}``): such a key is
        refused by ``--setting``, so that one value has one place.
    scales : Scales, optional
        An SI case's: the values of fields with a unit are in SI
        (:func:`aeroharvest.units.settings_in_groups`).

    Raises
    ------
    ParameterError
        For an unknown key, a key with its own flag, or a value the settings refuse.
    """
    from aeroharvest.integrators.settings import IntegratorSettings

    given = parse_settings(pairs)
    if not given:
        return settings
    kind = type(settings)
    allowed = setting_keys(kind)
    for key in given:
        flag = (own_flags or {}).get(key)
        if flag is not None:
            raise ParameterError(f"--setting {key!r}: set it with {flag}")
        if key not in allowed:
            raise ParameterError(
                f"--setting {key!r} is not a setting of this command; allowed are "
                f"{', '.join(k for k in allowed if k not in (own_flags or {}))}"
            )
    if scales is not None:
        from aeroharvest.units import settings_in_groups

        given = settings_in_groups(kind, given, scales)
    try:
        if kind is IntegratorSettings:
            return IntegratorSettings.from_options(settings, **given)
        options = {k: given.pop(k) for k in list(given) if k not in _scalar_fields(kind)}
        if options:
            given["integrator"] = IntegratorSettings.from_options(settings.integrator, **options)
        return dataclasses.replace(settings, **given)
    except TypeError as exc:  # a value of a kind the settings cannot compare (a string, a list)
        raise ParameterError(f"--setting: {exc}") from None


def declared_fields(kind_of: str) -> tuple[tuple[str, bool], ...]:
    """``(name, default is settings)`` of each field of the dataclass ``kind_of`` (a dotted name),
    in order, read from its module's source: a command's help names the keys of settings whose
    module imports Numba and SciPy, and ``--help`` imports neither.

    Where the source cannot be read (a package installed without it), the class is imported.
    """
    module, name = kind_of.rsplit(".", 1)
    path = _PACKAGE_ROOT.joinpath(*module.split("."))
    path = path / "__init__.py" if path.is_dir() else path.with_suffix(".py")
    classes = []
    if path.is_file():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        classes = [n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == name]
    if not classes:
        kind = getattr(importlib.import_module(module), name)
        return tuple((f.name, _is_settings(f.default)) for f in dataclasses.fields(kind))
    return tuple(
        (node.target.id, _settings_default(node.value))
        for node in classes[0].body
        if isinstance(node, ast.AnnAssign)
        and isinstance(node.target, ast.Name)
        and not ast.unparse(node.annotation).startswith(("ClassVar", "typing.ClassVar", "InitVar"))
    )


def _settings_default(value: ast.expr | None) -> bool:
    """Whether a field's default, as written, is an instance of settings (``= Settings()``)."""
    if not isinstance(value, ast.Call):
        return False
    called = value.func
    name = called.id if isinstance(called, ast.Name) else getattr(called, "attr", "")
    return name.endswith("Settings")


def _declared_integrator_options() -> tuple[str, ...]:
    """:meth:`IntegratorSettings.option_names`, read without importing the integrators."""
    return tuple(n for n, _ in declared_fields(INTEGRATOR_SETTINGS))


def declared_setting_keys(kind_of: str) -> tuple[str, ...]:
    """:func:`setting_keys` of the settings ``kind_of`` (a dotted name), without importing them."""
    if kind_of == INTEGRATOR_SETTINGS:
        return _declared_integrator_options()
    declared = declared_fields(kind_of)
    names = tuple(n for n, settings in declared if n != "integrator" and not settings)
    if "integrator" in {n for n, _ in declared}:
        names += tuple(n for n in _declared_integrator_options() if n not in names)
    return names


def declared_sweep_keys(quantity: str) -> tuple[str, ...]:
    """The settings a sweep of ``quantity`` takes (:func:`aeroharvest.sweeps.setting_names`),
    read without importing the sweeps."""
    names = tuple(n for n, _ in declared_fields(SWEEP_SETTINGS[quantity]))
    if "integrator" in names:
        names = tuple(n for n in names if n != "integrator") + _declared_integrator_options()
    return names


def setting_option(kind_of: str, keys: str = ""):
    """The ``--setting KEY=VALUE`` option of a command whose settings are ``kind_of`` (its help
    lists the keys, read from the settings class when the help is shown)."""

    def decorate(command):
        return click.option(
            "--setting",
            "setting_pairs",
            cls=_SettingHelp,
            settings_path=kind_of,
            excluded=keys,
            multiple=True,
            metavar="KEY=VALUE",
        )(command)

    return decorate


class _SettingHelp(click.Option):
    """``--setting`` whose help lists the keys of the command's settings (read from their source
    when the help is shown: neither a command's start nor its help imports the analyses)."""

    def __init__(self, *args, settings_path: str, excluded: str, **kwargs):
        super().__init__(*args, **kwargs)
        self.settings_path = settings_path
        self.excluded = set(excluded.split(","))

    def get_help_record(self, ctx):
        name = self.settings_path.rsplit(".", 1)[1]
        keys = [k for k in declared_setting_keys(self.settings_path) if k not in self.excluded]
        self.help = (
            f"Any other setting, KEY=VALUE (TOML value), repeatable: {', '.join(keys)} "
            f"(as {name}'s fields; for an SI case, times in s, speeds in m/s and lengths in m)."
        )
        return super().get_help_record(ctx)
