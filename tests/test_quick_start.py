"""A quick command line: ``import aeroharvest`` is light, and each command imports what it needs.

The package's namespace imports its public names on first use (PEP 562, :mod:`aeroharvest.api`),
and the command line imports the analyses inside the commands: the help of every command, the
list of presets and a case's TOML come without Numba, SciPy, xarray or Matplotlib, and only a
command that draws a figure imports Matplotlib. Each check runs in a fresh interpreter (this
process has imported everything long ago).
"""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

import aeroharvest
from aeroharvest.cli import settings as cli_settings

HEAVY = ("numba", "xarray", "matplotlib", "scipy")

#: Runs the command line on argv (the command's own exit is caught), then prints which of HEAVY
#: are imported.
PROBE = """
import json, runpy, sys
argv, watched = json.loads(sys.argv[1]), json.loads(sys.argv[2])
sys.argv = ["aeroharvest", *argv]
try:
    runpy.run_module("aeroharvest", run_name="__main__", alter_sys=True)
except SystemExit as stop:
    code = stop.code
else:
    code = 0
heavy = sorted(m for m in watched if m in sys.modules)
print("\\nPROBE " + json.dumps({"code": code, "heavy": heavy}))
"""


def imported_by(*argv: str, cwd: Path | None = None) -> tuple[int | str | None, list[str]]:
    """Exit code of ``aeroharvest ARGV`` in a fresh interpreter, and which of HEAVY it imported."""
    done = subprocess.run(
        [sys.executable, "-c", PROBE, json.dumps(argv), json.dumps(HEAVY)],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=600,
    )
    line = [t for t in done.stdout.splitlines() if t.startswith("PROBE ")]
    assert line, done.stdout + done.stderr
    found = json.loads(line[-1][len("PROBE ") :])
    return found["code"], found["heavy"]


@pytest.mark.parametrize(
    "argv",
    [
        ["--help"],
        ["presets"],
        ["show", "seed-quasi-steady"],
        ["flutter", "--help"],
        ["branch", "--help"],
        ["sweep", "--help"],
        ["lco", "--help"],
        ["search", "--help"],
        ["simulate", "--help"],
        ["march", "--help"],
        ["hopf", "--help"],
    ],
    ids=" ".join,
)
def test_help_presets_and_show_import_no_heavy_module(argv):
    code, heavy = imported_by(*argv)
    assert code in (0, None)
    assert heavy == [], f"aeroharvest {' '.join(argv)} imported {heavy}"


@pytest.mark.parametrize(
    "argv",
    [["flutter", "seed-quasi-steady"], ["lco", "seed-quasi-steady", "--speed", "2.1"]],
    ids=" ".join,
)
def test_an_analysis_without_a_figure_imports_no_matplotlib(argv):
    code, heavy = imported_by(*argv)
    assert code == 0
    assert "matplotlib" not in heavy
    assert "numba" in heavy  # the probe sees what a command imports: the analysis did run


def test_a_simulation_imports_no_matplotlib(tmp_path):
    argv = ("simulate", "seed-quasi-steady", "--speed", "2.1", "--t-end", "5", "--out", "run.nc")
    code, heavy = imported_by(*argv, cwd=tmp_path)
    assert code == 0
    assert (tmp_path / "run.nc").exists()
    assert "matplotlib" not in heavy


def test_import_aeroharvest_is_light():
    code = (
        "import sys, aeroharvest; print(aeroharvest.__version__); "
        "print(sorted(m for m in ('numpy',) + " + repr(HEAVY) + " if m in sys.modules)); "
        "aeroharvest.flutter; print('numba' in sys.modules)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout.split("\n")
    assert out[0] == aeroharvest.__version__
    assert out[1] == "[]"
    assert out[2] == "True"  # the first public name imports the whole namespace


def test_every_public_name_resolves_to_the_object_of_the_api():
    from aeroharvest import api

    assert len(aeroharvest.__all__) == len(set(aeroharvest.__all__))
    for name in aeroharvest.__all__:
        assert getattr(aeroharvest, name) is getattr(api, name), name
    assert set(aeroharvest.__all__) <= set(dir(aeroharvest))
    assert aeroharvest.flutter.__doc__ == api.flutter.__doc__
    assert aeroharvest.CaseLike is api.CaseLike  # a name the namespace held before, not public
    assert aeroharvest.casefile.load_case is aeroharvest.load_case  # a submodule, imported
    with pytest.raises(AttributeError, match="no attribute 'no_such_name'"):
        aeroharvest.no_such_name  # noqa: B018


def test_star_import_gives_every_public_name():
    namespace: dict[str, object] = {}
    exec("from aeroharvest import *", namespace)
    assert set(aeroharvest.__all__) <= set(namespace)
    assert namespace["Case"] is aeroharvest.Case
    out = subprocess.run(
        [sys.executable, "-c", "from aeroharvest import *; print(flutter('seed-quasi-steady'))"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert "2.0167" in out


def test_all_is_what_the_api_re_exports():
    # aeroharvest.api marks each public name with `import NAME as NAME` (or defines it): a name
    # re-exported there but missing from __all__ (or the reverse) fails here
    tree = ast.parse(Path(aeroharvest.__file__).with_name("api.py").read_text())
    exported = {
        alias.asname
        for node in tree.body
        if isinstance(node, ast.ImportFrom)
        for alias in node.names
        if alias.asname == alias.name
    }
    defined = {
        target.id
        for node in tree.body
        if isinstance(node, ast.Assign)
        for target in node.targets
        if isinstance(target, ast.Name) and not target.id.startswith("_")
    } | {n.name for n in tree.body if isinstance(n, ast.FunctionDef) and not n.name.startswith("_")}
    assert exported | (defined - {"CaseLike"}) == set(aeroharvest.__all__)


def test_public_functions_still_pickle():
    import pickle

    for name in ("flutter", "simulate", "load_case", "Case"):
        obj = getattr(aeroharvest, name)
        assert pickle.loads(pickle.dumps(obj)) is obj


SETTINGS_OF_COMMANDS = [
    "aeroharvest.analysis.linear.common.FlutterSettings",
    "aeroharvest.analysis.time.search.SearchSettings",
    "aeroharvest.analysis.time.march.MarchSettings",
    "aeroharvest.analysis.time.response.ResponseSettings",
    "aeroharvest.analysis.cycles.common.CycleSettings",
    "aeroharvest.analysis.cycles.load_matching.LoadSettings",
    "aeroharvest.analysis.bifurcation.branch.ContinuationSettings",
    "aeroharvest.integrators.settings.IntegratorSettings",
]


@pytest.mark.parametrize("kind_of", SETTINGS_OF_COMMANDS)
def test_keys_read_from_the_source_are_the_fields_of_the_settings(kind_of):
    import importlib

    module, name = kind_of.rsplit(".", 1)
    kind = getattr(importlib.import_module(module), name)
    assert cli_settings.declared_setting_keys(kind_of) == cli_settings.setting_keys(kind)


def test_every_setting_option_of_the_commands_names_settings_read_here():
    from aeroharvest.cli import main

    paths = {
        param.settings_path
        for command in main.commands.values()
        for param in command.params
        if isinstance(param, cli_settings._SettingHelp)
    }
    assert paths and paths <= set(SETTINGS_OF_COMMANDS)


def test_the_sweeps_settings_named_here_are_those_of_its_quantities():
    from aeroharvest.sweeps import QUANTITIES, quantity_named, setting_names

    assert tuple(cli_settings.SWEEP_SETTINGS) == QUANTITIES
    for quantity in QUANTITIES:
        kind = quantity_named(quantity).settings_class
        assert cli_settings.SWEEP_SETTINGS[quantity] == f"{kind.__module__}.{kind.__qualname__}"
        assert cli_settings.declared_sweep_keys(quantity) == setting_names(quantity)
