#!/usr/bin/env python
"""Golden manifest: every number a set of named computations gives, to prove a refactoring
changes none.

    python tools/golden_manifest.py OUT.json [--only NAME ...] [--list] [--kernels DIR]

Run it before and after a change (module moves, renames of private helpers...) and compare the
two files with ``cmp``: they must be byte-identical. It uses only the public API
(``import aeroharvest as ah``, the names in ``ah.__all__``) and the command line through
``python -m aeroharvest`` in a subprocess, never a private module path, so that it runs unchanged
on both sides of a refactoring that moves modules.

Encoding (so that a change in the last bit shows up and nothing depends on ``repr``):

* every Python/NumPy float as ``float.hex()``; NaN and infinities as ``"nan"``, ``"inf"``,
  ``"-inf"``; a complex number as ``[re.hex(), im.hex()]``; ints and bools as they are;
* a NumPy array of more than 8 elements as ``{"shape", "dtype", "sha256"}``, the SHA-256 of its
  C-contiguous bytes (string/object arrays: of the JSON of their encoded elements); smaller
  arrays element by element (nested lists, as ``tolist()`` shapes them);
* dicts recursively (the file is written with sorted keys); strings as they are;
* a result object: its ``to_dict()`` where it has one, else its dataclass fields, plus
  ``"arrays"``: every NumPy array among its fields and those of the result objects it holds
  (a TimeHistory's ``t`` and ``y``, a LimitCycle's ``cycle_t``/``cycle_y``/
  ``floquet_multipliers``, an EigenvalueSweep's ``eigenvalues``, a branch's point ``states``,
  a Hopf point's eigenvectors...), and ``"xarray"``: its ``to_xarray()`` dataset;
* an xarray dataset: its sizes, every coordinate and data variable (dims, values by the array
  rule, attrs) and its attrs.

Volatile things removed (they change from run to run and carry no number):

* the temporary folder the command-line runs write into (``--out`` files) is replaced by
  ``<tmp>`` in every string (stdout lines such as ``wrote /tmp/xyz/sweep.nc``, messages), and
  the absolute path of this checkout by ``<repo>``;
* the CLI's stderr is not recorded (progress bars, log lines and, on a cold cache, compiler
  warnings), except for a run that exits with code 2 (a user error: its one-line message);
* an xarray dataset's ``encoding`` (it holds the source file's path) is not recorded;
* wall-clock timings are only printed to stderr (progress), never written to the manifest;
  no result of the package carries a date, a process id or a timing (a sweep store's lock file,
  which holds the pid and host name, is removed when the sweep finishes and is not read);
* the kernel cache folder itself: ``kernel_sources`` records file names (relative to it) and
  the SHA-256 of their contents only.
"""

from __future__ import annotations

import argparse
import dataclasses
import fnmatch
import hashlib
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np
import xarray as xr

import aeroharvest as ah

#: Arrays with more elements than this are hashed; smaller ones are written element by element.
SMALL = 8
#: Fields not followed when collecting a result's arrays: the case (encoded through its
#: ``to_dict``), settings objects, and internal descriptions (a trajectory's vector field).
NOT_FOLLOWED = {"case", "settings", "field", "system"}

REPO = str(Path(__file__).resolve().parent.parent)
#: The scratch folder of this run (``--out`` files of the command line), set in main().
SCRATCH: list[str] = []


# --- encoding ----------------------------------------------------------------------------------


def scrub(text: str) -> str:
    """``text`` without the volatile paths (the scratch folder, this checkout)."""
    for folder in SCRATCH:
        text = text.replace(folder, "<tmp>")
    return text.replace(REPO, "<repo>")


def enc_float(x) -> str:
    x = float(x)
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return x.hex()


def enc_array(a) -> object:
    a = np.asarray(a)
    if a.dtype.kind in "OUSM":
        items = [encode(v) for v in a.ravel().tolist()]
        if a.size <= SMALL:
            return encode(a.tolist())
        text = json.dumps(items, sort_keys=True)
        digest = hashlib.sha256(text.encode()).hexdigest()
        return {"shape": list(a.shape), "dtype": str(a.dtype), "sha256": digest}
    if a.size > SMALL:
        digest = hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()
        return {"shape": list(a.shape), "dtype": str(a.dtype), "sha256": digest}
    return encode(a.tolist())


def enc_variable(v) -> dict:
    return {"dims": list(v.dims), "values": enc_array(v.values), "attrs": encode(dict(v.attrs))}


def enc_dataset(ds) -> dict:
    """Every coordinate and data variable of ``ds`` and its attrs (not its ``encoding``)."""
    if isinstance(ds, xr.DataArray):
        return {"dataarray": enc_variable(ds), "name": encode(ds.name)}
    return {
        "sizes": {str(k): int(n) for k, n in ds.sizes.items()},
        "coords": {str(k): enc_variable(v) for k, v in ds.coords.items()},
        "data_vars": {str(k): enc_variable(v) for k, v in ds.data_vars.items()},
        "attrs": encode(dict(ds.attrs)),
    }


def is_result(obj) -> bool:
    return dataclasses.is_dataclass(obj) and not isinstance(obj, type)


def collect_arrays(obj, depth: int = 0):
    """The NumPy arrays among ``obj``'s fields and those of the result objects it holds."""
    if depth > 4:
        return None
    if isinstance(obj, np.ndarray):
        return enc_array(obj)
    if isinstance(obj, list | tuple):
        found = [collect_arrays(v, depth + 1) for v in obj]
        return found if any(f is not None for f in found) else None
    if is_result(obj):
        out = {}
        for field in dataclasses.fields(obj):
            if field.name in NOT_FOLLOWED:
                continue
            got = collect_arrays(getattr(obj, field.name), depth + 1)
            if got is not None:
                out[field.name] = got
        return out or None
    return None


def enc_result(obj) -> dict:
    to_dict = getattr(obj, "to_dict", None)
    out: dict = {}
    try:
        base = to_dict() if callable(to_dict) else None
    except TypeError:  # a to_dict that needs arguments (a branch point: the branch's one has it)
        base = None
    if base is None:
        base = {}
        for field in dataclasses.fields(obj):
            value = getattr(obj, field.name)
            if field.name == "field":
                continue  # a trajectory's vector field: an internal description
            if field.name == "case" and hasattr(value, "to_dict"):
                value = value.to_dict()
            elif isinstance(value, np.ndarray):
                continue  # in "arrays" below
            base[field.name] = value
    out["to_dict" if callable(to_dict) else "fields"] = encode(base)
    arrays = collect_arrays(obj)
    if arrays:
        out["arrays"] = arrays
    if callable(getattr(obj, "to_xarray", None)):
        out["xarray"] = enc_dataset(obj.to_xarray())
    out["type"] = type(obj).__name__
    return out


def encode(obj):
    """``obj`` in the manifest's encoding (module docstring)."""
    if obj is None or isinstance(obj, bool):
        return obj
    if isinstance(obj, str):
        return scrub(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, int | np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        return enc_float(obj)
    if isinstance(obj, complex | np.complexfloating):
        return [enc_float(obj.real), enc_float(obj.imag)]
    if isinstance(obj, np.ndarray):
        return enc_array(obj)
    if isinstance(obj, xr.Dataset | xr.DataArray):
        return enc_dataset(obj)
    if isinstance(obj, Mapping):
        return {str(k): encode(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [encode(v) for v in obj]
    if isinstance(obj, Path):
        return scrub(str(obj))
    if is_result(obj) or callable(getattr(obj, "to_dict", None)):
        return enc_result(obj)
    return {"unencodable": type(obj).__name__}


# --- the command line --------------------------------------------------------------------------


def cli(*args: str, files: tuple[str, ...] = ()) -> dict:
    """Run ``python -m aeroharvest ARGS`` in the scratch folder: its exit code, its stdout (parsed
    if it is JSON) and the datasets it wrote (``files``, relative to the scratch folder)."""
    folder = SCRATCH[0]
    for name in files:
        Path(folder, name).unlink(missing_ok=True)
    done = subprocess.run(
        [sys.executable, "-m", "aeroharvest", *args],
        cwd=folder,
        capture_output=True,
        text=True,
        env=os.environ.copy(),
        check=False,
    )
    out: dict = {"args": list(args), "exit_code": done.returncode}
    try:
        out["stdout_json"] = json.loads(done.stdout)
    except ValueError:
        out["stdout"] = done.stdout
    if done.returncode == 2:
        out["stderr"] = done.stderr
    for name in files:
        path = Path(folder, name)
        if not path.exists():
            out[f"file:{name}"] = "missing"
        elif path.suffix == ".nc":
            out[f"file:{name}"] = xr.load_dataset(path)
        else:
            data = path.read_bytes()
            out[f"file:{name}"] = {
                "bytes": len(data),
                "lines": data.count(b"\n"),
                "sha256": hashlib.sha256(data).hexdigest(),
            }
    return out


# --- the computations --------------------------------------------------------------------------

QS = "seed-quasi-steady"
UNSTEADY = "seed-unsteady"
FREEPLAY = "lee-price-wong-freeplay"
PITCH_CUBIC = "lee-price-wong-pitch-cubic"
LPW = "lee-price-wong-1999"
#: Speeds where the Lee, Price & Wong sections have cycles: freeplay at 0.7 times the flutter
#: speed (31.43; tests/test_bifurcation.py), the pitch cubic at 1.05 times (tests' references).
FREEPLAY_SPEED = 22.0
PITCH_CUBIC_SPEED = 33.0
#: The highest speed of each preset's eigenvalue sweep (about 1.4 times its flutter speed).
SWEEP_TOP = {LPW: 45.0, PITCH_CUBIC: 45.0, FREEPLAY: 45.0}
COARSE_SEARCH = {
    "tolerance": 1e-2,
    "t_end": 200.0,
    "start_speed": 1.9,
    "speed_step": 0.1,
    "speed_tol": 1e-2,
}


def case(name: str, *overrides: str, bare: bool = False):
    return ah.with_overrides(ah.load_case(name), list(overrides), drop_harvester=bare)


def unsteady_model(name: str) -> bool:
    return ah.load_case(name).to_dict()["aero"]["model"] != "quasi-steady"


def with_kappa(kappa: float):
    return case(QS, f"harvester.kappa={kappa!r}")


def search_settings(**extra) -> ah.SearchSettings:
    options = dict(COARSE_SEARCH)
    integrator = extra.pop("integrator", None)
    options.update(extra)
    if integrator is not None:
        options["integrator"] = integrator
    return ah.SearchSettings(**options)


#: How a section of :func:`computations` records one: ``add(name, function)``.
Add = Callable[[str, Callable[[], object]], None]

#: The unsteady preset and its variants of aerodynamic model (label: case-key overrides).
VARIANTS = {
    UNSTEADY: (),
    f"{UNSTEADY}[theodorsen]": ("aero.model=theodorsen",),
    f"{UNSTEADY}[peters]": ("aero.model=peters",),
}


def variant(label: str):
    """The case a label names: a preset, or ``preset[variant]`` of :data:`VARIANTS`."""
    base = label.split("[")[0]
    return case(base, *VARIANTS.get(label, ()))


def add_api_and_cases(add: Add, presets: list[str]) -> None:
    """The public API's names, the presets' docstrings, and every preset (and unsteady variant) as a
    dict, a table, TOML and back."""
    add("api:all", lambda: sorted(ah.__all__))
    add("api:presets", lambda: {n: (f.__doc__ or "") for n, f in ah.PRESETS.items()})
    for name in presets:
        add(f"case:{name}:to_dict", lambda n=name: ah.load_case(n).to_dict())
        add(f"case:{name}:table", lambda n=name: ah.case_to_table(ah.load_case(n)))
        add(f"case:{name}:toml", lambda n=name: ah.to_toml(ah.load_case(n)))
        add(
            f"case:{name}:from_table",
            lambda n=name: ah.case_from_table(ah.case_to_table(ah.load_case(n))).to_dict(),
        )
    for label in VARIANTS:
        if "[" in label:
            add(f"case:{label}:toml", lambda v=label: ah.to_toml(variant(v)))


def add_linear(add: Add, presets: list[str]) -> None:
    """Linear flutter (with Theodorsen's comparison where the model is unsteady), eigenvalue sweeps
    and eigenvalues of every preset and variant; the batched linear flutter."""
    for name in presets:
        add(f"flutter:{name}", lambda n=name: ah.flutter(n))
        if unsteady_model(name):
            add(
                f"flutter:{name}:compare_theodorsen",
                lambda n=name: ah.flutter(n, ah.FlutterSettings(compare_theodorsen=True)),
            )
        top = SWEEP_TOP.get(name, 3.0)
        add(
            f"eigenvalue_sweep:{name}",
            lambda n=name, t=top: ah.eigenvalue_sweep(n, np.linspace(0.05, t, 30)),
        )
        add(f"eigenvalues:{name}", lambda n=name, t=top: ah.eigenvalues(n, speed=0.5 * t))
    for label in VARIANTS:
        if "[" not in label:
            continue
        add(f"flutter:{label}", lambda v=label: ah.flutter(variant(v)))
        add(
            f"flutter:{label}:compare_theodorsen",
            lambda v=label: ah.flutter(variant(v), ah.FlutterSettings(compare_theodorsen=True)),
        )
        add(
            f"eigenvalue_sweep:{label}",
            lambda v=label: ah.eigenvalue_sweep(variant(v), np.linspace(0.05, 3.0, 30)),
        )
    add(
        "linear_flutter_batch:kappa",
        lambda: ah.linear_flutter_batch([with_kappa(k) for k in (2e-6, 5e-6, 8e-6, 1.2e-5)]),
    )
    add(
        "linear_flutter_batch:mixed:compare_theodorsen",
        lambda: ah.linear_flutter_batch(
            [variant(UNSTEADY), variant(f"{UNSTEADY}[peters]"), LPW, case(QS, bare=True)],
            ah.FlutterSettings(compare_theodorsen=True),
        ),
    )


def add_time_histories(add: Add) -> None:
    """Time histories by every method (with FMA, with ``save_every``, of a Peters variant)."""
    for method in ("rk4", "rkf45", "tsit5", "dop853", "scipy-dop853"):
        add(
            f"simulate:{QS}:{method}",
            lambda m=method: ah.simulate(QS, speed=2.1, t_end=100.0, method=m),
        )
    for method in ("rk4", "rkf45", "tsit5", "dop853"):
        add(
            f"simulate:{FREEPLAY}:{method}",
            lambda m=method: ah.simulate(FREEPLAY, speed=FREEPLAY_SPEED, t_end=100.0, method=m),
        )
    add(
        f"simulate:{QS}:dop853:fma",
        lambda: ah.simulate(QS, speed=2.1, t_end=100.0, method="dop853", fma=True),
    )
    add(
        f"simulate:{QS}:rk4:fma:save_every",
        lambda: ah.simulate(QS, speed=2.1, t_end=100.0, method="rk4", fma=True, save_every=5),
    )
    add(
        f"simulate:{UNSTEADY}[peters]:rkf45",
        lambda: ah.simulate(variant(f"{UNSTEADY}[peters]"), speed=2.4, t_end=100.0, method="rkf45"),
    )


def add_limit_cycles(add: Add) -> None:
    """Limit cycles of the quasi-steady, unsteady, pitch-cubic and freeplay presets."""
    add(f"limit_cycle:{QS}:2.1", lambda: ah.limit_cycle(ah.load_case(QS), speed=2.1))
    add(f"limit_cycle:{QS}:1.5", lambda: ah.limit_cycle(ah.load_case(QS), speed=1.5))
    add(
        f"limit_cycle:{QS}:2.1:dop853",
        lambda: ah.limit_cycle(
            ah.load_case(QS),
            speed=2.1,
            settings=ah.CycleSettings(integrator=ah.IntegratorSettings(method="dop853")),
        ),
    )
    add(f"limit_cycle:{UNSTEADY}:2.4", lambda: ah.limit_cycle(ah.load_case(UNSTEADY), speed=2.4))
    add(
        f"limit_cycle:{PITCH_CUBIC}:{PITCH_CUBIC_SPEED}",
        lambda: ah.limit_cycle(ah.load_case(PITCH_CUBIC), speed=PITCH_CUBIC_SPEED),
    )
    add(
        f"limit_cycle:{FREEPLAY}:{FREEPLAY_SPEED}",
        lambda: ah.limit_cycle(ah.load_case(FREEPLAY), speed=FREEPLAY_SPEED),
    )


def add_searches(add: Add) -> None:
    """The paper's nonlinear flutter search, alone and batched."""
    add(f"search:{QS}", lambda: ah.nonlinear_flutter_search(ah.load_case(QS), search_settings()))
    add(
        f"search:{QS}:dop853",
        lambda: ah.nonlinear_flutter_search(
            ah.load_case(QS),
            search_settings(integrator=ah.IntegratorSettings(method="dop853", rtol=1e-9)),
        ),
    )
    add(
        "search_batch:qs+bare",
        lambda: ah.nonlinear_flutter_search_batch(
            [ah.load_case(QS), case(QS, bare=True)], search_settings()
        ),
    )
    add(
        "search_batch:qs+unsteady",
        lambda: ah.nonlinear_flutter_search_batch(
            [ah.load_case(QS), ah.load_case(UNSTEADY)], search_settings(start_speed=2.0)
        ),
    )


def add_hopf_points(add: Add) -> None:
    """Hopf points in speed and in a case key (found and not found)."""
    for name in (QS, UNSTEADY, f"{UNSTEADY}[peters]", LPW, PITCH_CUBIC, FREEPLAY):
        add(f"hopf:{name}:speed", lambda n=name: ah.hopf(variant(n)))
    add(
        f"hopf:{QS}:harvester.kappa",
        lambda: ah.hopf(QS, "harvester.kappa", speed=2.05, range=(2e-6, 1e-5)),
    )
    add(
        f"hopf:{QS}:harvester.kappa:not-found",
        lambda: ah.hopf(QS, "harvester.kappa", speed=2.03, range=(6e-6, 1e-5)),
    )
    add(
        f"hopf:{QS}:structure.beta",
        lambda: ah.hopf(QS, "structure.beta", speed=2.05, range=(1.5, 4.0)),
    )
    add(f"hopf:{QS}[delta=-10]:speed", lambda: ah.hopf(case(QS, "structure.delta=-10")))


def add_branches(add: Add) -> None:
    """Branches of cycles: in speed, in a key, until a fold, from a limit cycle, with settings."""
    add(f"branch:{QS}:stop=2.1", lambda: ah.continue_cycles(QS, stop=2.1))
    add(f"branch:{QS}:at", lambda: ah.continue_cycles(QS, stop=2.1, at=[2.03, 2.05]))
    add(
        f"branch:{QS}:structure.beta",
        lambda: ah.continue_cycles(
            QS,
            parameter="structure.beta",
            speed=2.05,
            hopf_range=(1.5, 4.0),
            stop=2.7,
            at=[2.6],
        ),
    )
    add(
        f"branch:{QS}[delta=-10]:until=fold",
        lambda: ah.continue_cycles(case(QS, "structure.delta=-10"), stop=2.1, until="fold"),
    )
    add(
        f"branch:{QS}:from_lco",
        lambda: ah.continue_cycles(
            QS, ah.limit_cycle(ah.load_case(QS), speed=2.1), stop=2.2, at=[2.15]
        ),
    )
    add(
        f"branch:{FREEPLAY}:from_lco",
        lambda: ah.continue_cycles(
            FREEPLAY,
            ah.limit_cycle(ah.load_case(FREEPLAY), speed=FREEPLAY_SPEED),
            stop=FREEPLAY_SPEED + 0.5,
            max_points=6,
        ),
    )
    add(
        f"branch:{QS}:settings",
        lambda: ah.continue_cycles(
            QS, stop=2.05, settings=ah.ContinuationSettings(segments=4, max_step=0.1)
        ),
    )


def add_boundaries(add: Add) -> None:
    """Hopf boundaries over a case key (with folds)."""
    add(
        f"boundary:{QS}:harvester.kappa",
        lambda: ah.hopf_boundary(QS, "harvester.kappa", [2e-6, 5e-6, 8e-6]),
    )
    add(
        f"boundary:{LPW}[quintic=10]:stiffness.pitch.cubic:folds",
        lambda: ah.hopf_boundary(
            case(LPW, "stiffness.pitch.quintic=10"),
            "stiffness.pitch.cubic",
            [-1.0, 1.0],
            folds=True,
        ),
    )


def add_marches(add: Add) -> None:
    """Brute-force hysteresis marches in speed."""
    add(
        f"march:{QS}",
        lambda: ah.march(QS, [2.05, 2.1], ah.MarchSettings(settle_time=400.0, window=50.0)),
    )
    add(
        f"march:{QS}[delta=-10]",
        lambda: ah.march(
            case(QS, "structure.delta=-10"),
            [1.9, 1.95, 2.0],
            ah.MarchSettings(settle_time=200.0, window=40.0, displacement_bound=5.0),
        ),
    )


def add_responses(add: Add) -> None:
    """Batched responses, without and with FMA."""

    def responses(fma: bool):
        cases = [ah.load_case(QS), ah.load_case(QS), ah.load_case(UNSTEADY), case(QS, bare=True)]
        settings = ah.ResponseSettings(t_end=200.0, window=40.0, fma=fma)
        return ah.response_batch(cases, [1.5, 2.1, 2.4, 2.1], settings)

    add("response_batch", lambda: responses(False))
    add("response_batch:fma", lambda: responses(True))


def add_sweeps(add: Add) -> None:
    """A 2x2 sweep of each quantity in this process, and a stored sweep."""
    sweeps = {
        "flutter": ({"harvester.kappa": [2e-6, 8e-6], "harvester.lam": [1e8, 2e9]}, {}),
        "search": (
            {"harvester.kappa": [3e-6, 7e-6], "harvester.lam": [0.48e9, 1.5e9]},
            COARSE_SEARCH,
        ),
        "lco": ({"harvester.kappa": [2e-6, 8e-6], "speed": [1.5, 2.1]}, {}),
        "response": (
            {"harvester.kappa": [3e-6, 7e-6], "speed": [1.8, 2.1]},
            {"t_end": 100.0, "window": 40.0},
        ),
    }
    for quantity, (vary, settings) in sweeps.items():
        add(
            f"sweep:{quantity}",
            lambda q=quantity, v=vary, s=settings: ah.sweep(
                ah.load_case(QS), v, q, settings=s, workers=1, progress=False
            ),
        )

    def stored_sweep():
        store = Path(SCRATCH[0], "api_sweep.nc")
        data = ah.sweep(
            ah.load_case(QS),
            {"harvester.kappa": [2e-6, 5e-6, 8e-6]},
            "flutter",
            settings={"compare_theodorsen": True},
            store=store,
            workers=1,
            batch_size=2,
            progress=False,
            force=True,
        )
        return {"returned": data, "stored": xr.load_dataset(store)}

    add("sweep:flutter:store", stored_sweep)


def add_command_lines(add: Add, presets: list[str]) -> None:
    """Every CLI command through ``python -m aeroharvest`` (JSON, text, files, errors)."""
    add("cli:presets", lambda: cli("presets"))
    add("cli:show:toml", lambda: cli("show", QS, "--toml"))
    add("cli:show:set", lambda: cli("show", QS, "--set", "harvester.kappa=8e-6"))
    add("cli:show:no-harvester", lambda: cli("show", QS, "--no-harvester", "--toml"))
    for name in presets:
        add(f"cli:flutter:{name}", lambda n=name: cli("flutter", n, "--json"))
    add(
        "cli:flutter:peters",
        lambda: cli("flutter", UNSTEADY, "--set", "aero.model=peters", "--json"),
    )
    add(
        "cli:flutter:theodorsen",
        lambda: cli("flutter", UNSTEADY, "--set", "aero.model=theodorsen", "--json"),
    )
    add("cli:flutter:text", lambda: cli("flutter", UNSTEADY))
    add(
        "cli:eigenvalues",
        lambda: cli(
            "eigenvalues",
            QS,
            "--speeds",
            "0.05:3:30",
            "--json",
            "--out",
            "eig.nc",
            files=("eig.nc",),
        ),
    )
    add("cli:eigenvalues:text", lambda: cli("eigenvalues", LPW, "--speeds", "1,10,30"))
    add(
        "cli:simulate:nc",
        lambda: cli(
            "simulate",
            QS,
            "--speed",
            "2.1",
            "--t-end",
            "100",
            "--method",
            "rkf45",
            "--out",
            "sim.nc",
            files=("sim.nc",),
        ),
    )
    add(
        "cli:simulate:csv",
        lambda: cli(
            "simulate",
            FREEPLAY,
            "--speed",
            str(FREEPLAY_SPEED),
            "--t-end",
            "50",
            "--method",
            "rk4",
            "--save-every",
            "5",
            "--out",
            "sim.csv",
            files=("sim.csv",),
        ),
    )
    add(
        "cli:simulate:fma",
        lambda: cli(
            "simulate", QS, "--speed", "2.1", "--t-end", "100", "--method", "dop853", "--fma"
        ),
    )
    add(
        "cli:lco",
        lambda: cli("lco", QS, "--speed", "2.1", "--json", "--out", "lco.nc", files=("lco.nc",)),
    )
    add("cli:lco:text", lambda: cli("lco", PITCH_CUBIC, "--speed", str(PITCH_CUBIC_SPEED)))
    add(
        "cli:search",
        lambda: cli(
            "search",
            QS,
            "--tol",
            "1e-2",
            "--t-end",
            "200",
            "--start",
            "1.9",
            "--step",
            "0.1",
            "--speed-tol",
            "1e-2",
            "--json",
        ),
    )
    add("cli:hopf", lambda: cli("hopf", QS, "--json"))
    add(
        "cli:hopf:kappa",
        lambda: cli(
            "hopf",
            QS,
            "--param",
            "harvester.kappa",
            "--speed",
            "2.05",
            "--range",
            "2e-6:1e-5",
            "--json",
        ),
    )
    add("cli:hopf:text", lambda: cli("hopf", PITCH_CUBIC))
    add(
        "cli:branch",
        lambda: cli(
            "branch",
            QS,
            "--to",
            "2.1",
            "--at",
            "2.05",
            "--out",
            "branch.nc",
            "--json",
            files=("branch.nc",),
        ),
    )
    add("cli:branch:text", lambda: cli("branch", QS, "--to", "2.05", "--max-points", "4"))
    add(
        "cli:boundary",
        lambda: cli(
            "boundary",
            QS,
            "--param",
            "harvester.kappa=2e-6:8e-6",
            "--points",
            "3",
            "--json",
            "--out",
            "boundary.nc",
            files=("boundary.nc",),
        ),
    )
    add(
        "cli:march",
        lambda: cli(
            "march",
            QS,
            "--speeds",
            "2.05:2.1:2",
            "--settle",
            "400",
            "--window",
            "50",
            "--json",
            "--out",
            "march.nc",
            files=("march.nc",),
        ),
    )
    add(
        "cli:sweep:flutter",
        lambda: cli(
            "sweep",
            QS,
            "--vary",
            "harvester.kappa=2e-6:8e-6:2",
            "--vary",
            "harvester.lam=1e8,2e9",
            "--quantity",
            "flutter",
            "--workers",
            "1",
            "--out",
            "sweep_flutter.nc",
            files=("sweep_flutter.nc",),
        ),
    )
    add(
        "cli:sweep:response",
        lambda: cli(
            "sweep",
            QS,
            "--vary",
            "harvester.kappa=3e-6,7e-6",
            "--vary",
            "speed=1.8,2.1",
            "--quantity",
            "response",
            "--setting",
            "t_end=100",
            "--setting",
            "window=40",
            "--workers",
            "1",
            "--out",
            "sweep_response.nc",
            files=("sweep_response.nc",),
        ),
    )
    add(
        "cli:sweep:lco:log",
        lambda: cli(
            "sweep",
            QS,
            "--vary",
            "harvester.kappa=2e-6:8e-6:2",
            "--log",
            "harvester.kappa",
            "--vary",
            "speed=1.5,2.1",
            "--quantity",
            "lco",
            "--workers",
            "1",
            "--out",
            "sweep_lco.nc",
            files=("sweep_lco.nc",),
        ),
    )
    add("cli:error:unknown-key", lambda: cli("flutter", QS, "--set", "harvester.kapa=1"))
    add("cli:error:missing-speed", lambda: cli("hopf", QS, "--param", "harvester.kappa"))


def computations() -> list[tuple[str, Callable[[], object]]]:
    """Every named computation, in the order they run."""
    items: list[tuple[str, Callable[[], object]]] = []

    def add(name: str, function: Callable[[], object]) -> None:
        items.append((name, function))

    presets = list(ah.PRESETS)
    add_api_and_cases(add, presets)
    add_linear(add, presets)
    add_time_histories(add)
    add_limit_cycles(add)
    add_searches(add)
    add_hopf_points(add)
    add_branches(add)
    add_boundaries(add)
    add_marches(add)
    add_responses(add)
    add_sweeps(add)
    add_command_lines(add, presets)
    return items


# --- running -----------------------------------------------------------------------------------


def kernel_sources(folder: Path) -> dict[str, str]:
    """``{file name: sha256}`` of every generated ``*.py`` file under ``folder``."""
    return {
        path.relative_to(folder).as_posix(): hashlib.sha256(path.read_bytes()).hexdigest()
        for path in sorted(folder.rglob("*.py"))
    }


def run(selected: list[tuple[str, Callable[[], object]]]) -> dict:
    manifest = {}
    total = time.perf_counter()
    for name, function in selected:
        started = time.perf_counter()
        try:
            value = encode(function())
        except Exception as exc:  # recorded, so that the manifests still compare
            value = {"error": scrub(f"{type(exc).__name__}: {exc}")}
        manifest[name] = value
        flag = "  ERROR" if isinstance(value, dict) and "error" in value else ""
        print(f"{name}: {time.perf_counter() - started:.2f} s{flag}", file=sys.stderr, flush=True)
    print(f"total: {time.perf_counter() - total:.1f} s", file=sys.stderr, flush=True)
    return manifest


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("out", nargs="?", type=Path, help="The manifest to write (JSON).")
    parser.add_argument(
        "--only",
        nargs="+",
        metavar="NAME",
        default=None,
        help="Run only these computations (names, or fnmatch patterns such as 'cli:*').",
    )
    parser.add_argument("--list", action="store_true", help="List the computations' names.")
    parser.add_argument(
        "--kernels",
        type=Path,
        default=None,
        metavar="DIR",
        help="After the run, record the sha256 of every generated *.py in DIR (the kernel "
        "cache: set AEROHARVEST_CACHE=DIR too).",
    )
    options = parser.parse_args(argv)
    items = computations()
    if options.only:
        patterns = options.only
        items = [(n, f) for n, f in items if any(fnmatch.fnmatchcase(n, p) for p in patterns)]
        if not items:
            parser.error(f"--only {' '.join(patterns)}: no computation has that name")
    if options.list:
        for name, _ in items:
            print(name)
        return 0
    if options.out is None:
        parser.error("OUT.json is needed (or --list)")
    if options.kernels is not None:
        cache = os.environ.get("AEROHARVEST_CACHE")
        if cache is None or Path(cache).resolve() != options.kernels.resolve():
            print(
                f"warning: --kernels {options.kernels} but AEROHARVEST_CACHE={cache}",
                file=sys.stderr,
            )
    with tempfile.TemporaryDirectory(prefix="golden-manifest-") as folder:
        SCRATCH[:] = [folder, os.path.realpath(folder)]
        manifest = run(items)
    if options.kernels is not None:
        manifest["kernel_sources"] = kernel_sources(options.kernels)
    options.out.write_text(json.dumps(manifest, sort_keys=True, indent=1) + "\n")
    errors = [n for n, v in manifest.items() if isinstance(v, dict) and "error" in v]
    print(f"wrote {options.out}: {len(manifest)} entries, {len(errors)} errors", file=sys.stderr)
    for name in errors:
        print(f"  {name}: {manifest[name]['error']}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
