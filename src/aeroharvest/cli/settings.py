"""``--setting KEY=VALUE``: every field of a command's settings from the command line.

A command's own flags (``--max-time``, ``--rtol``) set the fields a user changes most; every other
field of its settings dataclass (and of its integrator, where it has one) is one ``--setting``
away, so that every hint a result gives names something the user can type. The values are TOML
values (``settle_rtol=1e-4``, ``signal="alpha"``); the settings validate them as they do in
Python, and a mistake names the ``--setting`` the user gave.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping
from typing import Any

import click

from aeroharvest.validation import ParameterError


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
    settings: Any, pairs: Iterable[str], own_flags: Mapping[str, str] | None = None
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
    try:
        if kind is IntegratorSettings:
            return IntegratorSettings.from_options(settings, **given)
        options = {k: given.pop(k) for k in list(given) if k not in _scalar_fields(kind)}
        if options:
            given["integrator"] = IntegratorSettings.from_options(settings.integrator, **options)
        return dataclasses.replace(settings, **given)
    except TypeError as exc:  # a value of a kind the settings cannot compare (a string, a list)
        raise ParameterError(f"--setting: {exc}") from None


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
    """``--setting`` whose help lists the keys of the command's settings (imported only for the
    help: a command's start stays light)."""

    def __init__(self, *args, settings_path: str, excluded: str, **kwargs):
        super().__init__(*args, **kwargs)
        self.settings_path = settings_path
        self.excluded = set(excluded.split(","))

    def get_help_record(self, ctx):
        import importlib

        module, name = self.settings_path.rsplit(".", 1)
        kind = getattr(importlib.import_module(module), name)
        keys = [k for k in setting_keys(kind) if k not in self.excluded]
        self.help = (
            f"Any other setting, KEY=VALUE (TOML value), repeatable: {', '.join(keys)} "
            f"(as {name}'s fields)."
        )
        return super().get_help_record(ctx)
