"""Loading the generated kernels: the source written to a cache folder (so that Numba caches the machine
code on disk too), imported once per process and remembered by its stem and tableau; the kernel
getters, one per kind.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
import tempfile
import types
from pathlib import Path

from aeroharvest.integrators.codegen.batch import adaptive_batch_source, batch_source
from aeroharvest.integrators.codegen.tangent import (
    moments_source,
    shooting_source,
    variational_source,
)
from aeroharvest.integrators.codegen.trajectory import (
    adaptive_source,
    dense_source,
    derivative_source,
    fixed_step_source,
    step_source,
)
from aeroharvest.integrators.tableaus import Tableau
from aeroharvest.integrators.vector_field import VectorField

GENERATOR_VERSION = 5  # 5: multi-state terms, variational/shooting/moments kernels


_LOADED: dict[str, object] = {}


def _cache_folder() -> Path | None:
    candidates = []
    if os.environ.get("AEROHARVEST_CACHE"):
        candidates.append(Path(os.environ["AEROHARVEST_CACHE"]))
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    candidates += [
        Path(base) / "aeroharvest" / "kernels",
        Path(tempfile.gettempdir()) / f"aeroharvest-{os.getuid()}" / "kernels",
    ]
    for folder in candidates:
        try:
            folder.mkdir(parents=True, exist_ok=True)
            probe = folder / f".write-test-{os.getpid()}"
            probe.write_text("")
            probe.unlink()
            return folder
        except OSError:
            continue
    return None


def _described(field: VectorField) -> str:
    n, terms = field.signature
    return "".join(
        f"_{kind_}{'-'.join(str(i) for i in (k if isinstance(k, tuple) else (k,)))}"
        for k, kind_, _ in terms
    )


def _stem(kind: str, tableau: Tableau, field: VectorField) -> str:
    return f"{kind}_{tableau.name}_n{field.size}{_described(field)}"


def _load(stem: str, make_source, entry: str, tableau: Tableau | None = None):
    """Import ``entry`` from the generated module ``stem`` (compiled once per process).

    ``make_source(cache)`` gives the source; on disk (Numba's cache beside it) where a cache
    folder is writable, else in memory. The kernel is remembered by its stem and ``tableau``
    (the stem names the signature and the kind), so that a later call neither writes nor hashes
    the source again: a few milliseconds for DOP853's, which short runs (shooting) would pay on
    every call.
    """
    remembered = ("kernel", stem, entry, id(tableau))
    hit = _LOADED.get(remembered)
    if hit is not None and hit[0] is tableau:
        return hit[1]
    kernel = _load_source(stem, make_source, entry)
    _LOADED[remembered] = (tableau, kernel)
    return kernel


def _load_source(stem: str, make_source, entry: str):
    source = make_source(True)
    digest = hashlib.sha256(f"{GENERATOR_VERSION}\n{source}".encode()).hexdigest()[:12]
    name = f"{stem}_{digest}"
    key = f"{name}.{entry}"
    if key in _LOADED:
        return _LOADED[key]
    folder = _cache_folder()
    module_name = f"aeroharvest_generated_{name}"
    if folder is None:
        module = types.ModuleType(module_name)
        exec(compile(make_source(False), f"<{module_name}>", "exec"), module.__dict__)  # noqa: S102
    else:
        path = folder / f"{name}.py"
        if not path.exists() or path.read_text() != source:
            handle, temporary = tempfile.mkstemp(dir=folder, suffix=".tmp")
            with os.fdopen(handle, "w") as stream:
                stream.write(source)
            os.replace(temporary, path)
        spec = importlib.util.spec_from_file_location(module_name, path)
        module = importlib.util.module_from_spec(spec)
        # Registered before it runs, so that Numba's on-disk cache finds the module by name.
        sys.modules[spec.name] = module
        spec.loader.exec_module(module)
    _LOADED[key] = getattr(module, entry)
    return _LOADED[key]


def contracted(source: str) -> str:
    """``source`` with LLVM free to fuse each multiply and add into one FMA instruction."""
    if "fastmath=False" not in source:  # the decorators changed: fma would silently do nothing
        raise RuntimeError("generated source without fastmath=False: cannot contract it")
    return source.replace("fastmath=False", 'fastmath={"contract"}')


def _maybe_contracted(kind: str, make_source, fma: bool):
    if not fma:
        return kind, make_source
    return f"{kind}-fma", lambda cache: contracted(make_source(cache))


def fixed_step_kernel(
    tableau: Tableau, field: VectorField, derivatives: bool = True, fma: bool = False
):
    """The compiled fixed-step kernel of ``tableau`` for ``field``'s signature (without
    ``derivatives``: keeping ``t, y`` only, see :func:`fixed_step_source`); with ``fma``, its
    :func:`contracted` variant."""
    kind, make = _maybe_contracted(
        "fixed" if derivatives else "fixed-states",
        lambda cache: fixed_step_source(tableau, field, cache, derivatives),
        fma,
    )
    return _load(_stem(kind, tableau, field), make, "integrate", tableau)


def adaptive_kernel(tableau: Tableau, field: VectorField, fma: bool = False):
    """The compiled adaptive kernel (embedded pair ``tableau``) for ``field``'s signature; with
    ``fma``, its :func:`contracted` variant."""
    kind, make = _maybe_contracted(
        "adaptive", lambda cache: adaptive_source(tableau, field, cache), fma
    )
    return _load(_stem(kind, tableau, field), make, "integrate", tableau)


def step_kernel(tableau: Tableau, field: VectorField):
    """One compiled step of ``tableau`` (see :func:`step_source`)."""
    return _load(
        _stem("step", tableau, field),
        lambda cache: step_source(tableau, field, cache),
        "step",
        tableau,
    )


def dense_kernel(tableau: Tableau, field: VectorField):
    """The compiled dense-output coefficients of ``tableau`` (see :func:`dense_source`)."""
    return _load(
        _stem("dense", tableau, field),
        lambda cache: dense_source(tableau, field, cache),
        "coefficients",
        tableau,
    )


def derivative_kernel(field: VectorField):
    """The compiled ``f(y)`` of many states (see :func:`derivative_source`)."""
    return _load(
        f"derivatives_n{field.size}{_described(field)}",
        lambda cache: derivative_source(field, cache),
        "derivatives",
    )


def adaptive_batch_kernel(tableau: Tableau, field: VectorField, fma: bool = False):
    """The compiled parallel adaptive batch kernel (see :func:`adaptive_batch_source`); with
    ``fma``, its :func:`contracted` variant."""
    kind, make = _maybe_contracted(
        "adaptive-batch", lambda cache: adaptive_batch_source(tableau, field, cache), fma
    )
    return _load(_stem(kind, tableau, field), make, "advance", tableau)


def batch_kernel(tableau: Tableau, field: VectorField, fma: bool = False):
    """The compiled parallel batch kernel (fixed step) for ``field``'s signature; with ``fma``,
    its :func:`contracted` variant."""
    kind, make = _maybe_contracted("batch", lambda cache: batch_source(tableau, field, cache), fma)
    return _load(_stem(kind, tableau, field), make, "advance")


def variational_kernel(tableau: Tableau, field: VectorField):
    """The compiled fixed-step flow with tangents (see :func:`variational_source`)."""
    return _load(
        _stem("variational", tableau, field),
        lambda cache: variational_source(tableau, field, cache),
        "flow",
        tableau,
    )


def shooting_kernel(tableau: Tableau, field: VectorField):
    """The compiled multiple-shooting evaluation (see :func:`shooting_source`)."""
    return _load(
        _stem("shooting", tableau, field),
        lambda cache: shooting_source(tableau, field, cache),
        "shoot",
        tableau,
    )


def moments_kernel(tableau: Tableau, field: VectorField):
    """The compiled cycle measurement (see :func:`moments_source`)."""
    return _load(
        _stem("moments", tableau, field),
        lambda cache: moments_source(tableau, field, cache),
        "measure",
        tableau,
    )
