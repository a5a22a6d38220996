"""Loading the generated kernels: one table of the kinds of kernel (:data:`KINDS`: the source, the
function the module exports, whether a contracted variant exists) and one loader for all of them
(:func:`load_kernel`), which writes the source to a cache folder (so that Numba caches the machine code
on disk too), imports it once per process and remembers it by its stem and its tableau. The named
getters (:func:`fixed_step_kernel`, ...) are that loader for one kind each.
"""

from __future__ import annotations

import hashlib
import importlib.util
import logging
import os
import sys
import tempfile
import types
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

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

GENERATOR_VERSION = 6  # 5: multi-state terms, variational/shooting/moments kernels; 6: stop flag

log = logging.getLogger("aeroharvest.integrators")

#: A compiled kernel (a Numba dispatcher).
Kernel = Callable[..., Any]

#: The kernels loaded in this process: by stem, entry and tableau (:func:`_load`)...
_LOADED: dict[tuple[str, str, int], tuple[Tableau | None, Kernel]] = {}
#: ... and by the digest of their source (:func:`_load_source`).
_COMPILED: dict[str, Kernel] = {}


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
    _, terms = field.signature
    return "".join(
        f"_{kind_}{'-'.join(str(i) for i in (k if isinstance(k, tuple) else (k,)))}"
        for k, kind_, _ in terms
    )


def _states_only_source(tableau: Tableau, field: VectorField, cache: bool = True) -> str:
    return fixed_step_source(tableau, field, cache, derivatives=False)


@dataclass(frozen=True)
class KernelKind:
    """A kind of generated kernel.

    ``source(tableau, field, cache)`` (``source(field, cache)`` for a kind without a ``tableau``)
    writes its module, ``entry`` is the function the module exports, and ``fma`` says whether it
    has a :func:`contracted` variant.
    """

    source: Callable[..., str]
    entry: str
    fma: bool = False
    tableau: bool = True


#: Every kind of kernel, by the name its files' stems start with.
KINDS: dict[str, KernelKind] = {
    "fixed": KernelKind(fixed_step_source, "integrate", fma=True),
    "fixed-states": KernelKind(_states_only_source, "integrate", fma=True),
    "adaptive": KernelKind(adaptive_source, "integrate", fma=True),
    "step": KernelKind(step_source, "step"),
    "dense": KernelKind(dense_source, "coefficients"),
    "derivatives": KernelKind(derivative_source, "derivatives", tableau=False),
    "adaptive-batch": KernelKind(adaptive_batch_source, "advance", fma=True),
    "batch": KernelKind(batch_source, "advance", fma=True),
    "variational": KernelKind(variational_source, "flow"),
    "shooting": KernelKind(shooting_source, "shoot"),
    "moments": KernelKind(moments_source, "measure"),
}


def load_kernel(
    kind: str, field: VectorField, tableau: Tableau | None = None, fma: bool = False
) -> Kernel:
    """The compiled kernel of ``kind`` (a key of :data:`KINDS`) for ``field``'s signature and
    ``tableau`` (``None`` for a kind without one); with ``fma``, its :func:`contracted` variant.

    Its file's stem names the kind (``-fma`` for the variant), the tableau and the signature;
    the kernel is remembered by that stem and by the tableau itself (:func:`_load`).
    """
    spec = KINDS[kind]
    if spec.tableau != (tableau is not None):
        needed = "needs a tableau" if spec.tableau else "takes no tableau"
        raise ValueError(f"the {kind} kernel {needed}")
    if fma and not spec.fma:
        raise ValueError(f"the {kind} kernel has no fma variant")

    def make_source(cache: bool) -> str:
        if tableau is None:
            source = spec.source(field, cache)
        else:
            source = spec.source(tableau, field, cache)
        return contracted(source) if fma else source

    name = f"{kind}-fma" if fma else kind
    method = "" if tableau is None else f"_{tableau.name}"
    stem = f"{name}{method}_n{field.size}{_described(field)}"
    return _load(stem, make_source, spec.entry, tableau)


def _load(
    stem: str, make_source: Callable[[bool], str], entry: str, tableau: Tableau | None
) -> Kernel:
    """Import ``entry`` from the generated module ``stem`` (compiled once per process).

    ``make_source(cache)`` gives the source; on disk (Numba's cache beside it) where a cache
    folder is writable, else in memory. The kernel is remembered by its stem and ``tableau``
    (the stem names the signature, the kind and the tableau's name: two tableaus of one name
    are told apart by the tableau itself), so that a later call neither writes nor hashes the
    source again: a few milliseconds for DOP853's, which short runs (shooting) would pay on
    every call.
    """
    remembered = (stem, entry, id(tableau))
    hit = _LOADED.get(remembered)
    if hit is not None and hit[0] is tableau:
        return hit[1]
    kernel = _load_source(stem, make_source, entry)
    _LOADED[remembered] = (tableau, kernel)
    return kernel


def _load_source(stem: str, make_source: Callable[[bool], str], entry: str) -> Kernel:
    source = make_source(True)
    digest = hashlib.sha256(f"{GENERATOR_VERSION}\n{source}".encode()).hexdigest()[:12]
    name = f"{stem}_{digest}"
    key = f"{name}.{entry}"
    if key in _COMPILED:
        return _COMPILED[key]
    folder = _cache_folder()
    module_name = f"aeroharvest_generated_{name}"
    if folder is None:
        module = types.ModuleType(module_name)
        exec(compile(make_source(False), f"<{module_name}>", "exec"), module.__dict__)  # noqa: S102
    else:
        module = _import_file(module_name, folder / f"{name}.py", source)
    kernel = getattr(module, entry)
    if folder is None:
        log.info(
            "compiling the %s kernel for this kind of case (no writable cache folder: every "
            "process compiles it again)",
            _kind_of(stem),
        )
    elif on_disk(kernel) is False:
        log.info(
            "compiling the %s kernel for this kind of case (once; later runs load it from the "
            "cache)",
            _kind_of(stem),
        )
    _COMPILED[key] = kernel
    return kernel


def _kind_of(stem: str) -> str:
    """The kind and method a stem names, in words: ``adaptive (RKF45)``, ``derivatives``."""
    kind, _, method = stem.split("_n", 1)[0].partition("_")
    return f"{kind} ({method.upper()})" if method else kind


def on_disk(kernel: Kernel) -> bool | None:
    """Whether Numba's disk cache holds ``kernel`` compiled for this machine, so that its first
    call loads it rather than compiles it; None where that cannot be told (no disk cache).

    Numba's own test: its cache index (the ``.nbi`` file beside the source, valid for the source
    file's stamp) has an entry for the function's bytecode on this machine's target (the
    ``magic_tuple`` of CPU name and features), for some signature: a generated kernel is always
    called with the same argument types.
    """
    try:
        cache = kernel._cache  # type: ignore[attr-defined]  # a Dispatcher's FunctionCache
        _, machine, code = cache._index_key(None, kernel.targetctx.codegen())  # type: ignore[attr-defined]
        index = cache._cache_file._load_index()
    except Exception:  # not a cached dispatcher (NUMBA_DISABLE_JIT, another Numba): cannot tell
        return None
    return any(key[1:] == (machine, code) for key in index)


def _import_file(module_name: str, path: Path, source: str) -> types.ModuleType:
    """The module ``source`` written (atomically) to ``path`` and imported as ``module_name``."""
    if not path.exists() or path.read_text() != source:
        handle, temporary = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
        with os.fdopen(handle, "w") as stream:
            stream.write(source)
        os.replace(temporary, path)
    spec = importlib.util.spec_from_file_location(module_name, path)
    if spec is None or spec.loader is None:
        raise ImportError(f"cannot import the generated kernel {path}")
    module = importlib.util.module_from_spec(spec)
    # Registered before it runs, so that Numba's on-disk cache finds the module by name.
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def contracted(source: str) -> str:
    """``source`` with LLVM free to fuse each multiply and add into one FMA instruction."""
    if "fastmath=False" not in source:  # the decorators changed: fma would silently do nothing
        raise RuntimeError("generated source without fastmath=False: cannot contract it")
    return source.replace("fastmath=False", 'fastmath={"contract"}')


def fixed_step_kernel(
    tableau: Tableau, field: VectorField, derivatives: bool = True, fma: bool = False
) -> Kernel:
    """The compiled fixed-step kernel of ``tableau`` for ``field``'s signature (without
    ``derivatives``: keeping ``t, y`` only, see :func:`fixed_step_source`); with ``fma``, its
    :func:`contracted` variant."""
    return load_kernel("fixed" if derivatives else "fixed-states", field, tableau, fma)


def adaptive_kernel(tableau: Tableau, field: VectorField, fma: bool = False) -> Kernel:
    """The compiled adaptive kernel (embedded pair ``tableau``) for ``field``'s signature; with
    ``fma``, its :func:`contracted` variant."""
    return load_kernel("adaptive", field, tableau, fma)


def step_kernel(tableau: Tableau, field: VectorField) -> Kernel:
    """One compiled step of ``tableau`` (see :func:`step_source`)."""
    return load_kernel("step", field, tableau)


def dense_kernel(tableau: Tableau, field: VectorField) -> Kernel:
    """The compiled dense-output coefficients of ``tableau`` (see :func:`dense_source`)."""
    return load_kernel("dense", field, tableau)


def derivative_kernel(field: VectorField) -> Kernel:
    """The compiled ``f(y)`` of many states (see :func:`derivative_source`)."""
    return load_kernel("derivatives", field)


def adaptive_batch_kernel(tableau: Tableau, field: VectorField, fma: bool = False) -> Kernel:
    """The compiled parallel adaptive batch kernel (see :func:`adaptive_batch_source`); with
    ``fma``, its :func:`contracted` variant."""
    return load_kernel("adaptive-batch", field, tableau, fma)


def batch_kernel(tableau: Tableau, field: VectorField, fma: bool = False) -> Kernel:
    """The compiled parallel batch kernel (fixed step) for ``field``'s signature; with ``fma``,
    its :func:`contracted` variant."""
    return load_kernel("batch", field, tableau, fma)


def variational_kernel(tableau: Tableau, field: VectorField) -> Kernel:
    """The compiled fixed-step flow with tangents (see :func:`variational_source`)."""
    return load_kernel("variational", field, tableau)


def shooting_kernel(tableau: Tableau, field: VectorField) -> Kernel:
    """The compiled multiple-shooting evaluation (see :func:`shooting_source`)."""
    return load_kernel("shooting", field, tableau)


def moments_kernel(tableau: Tableau, field: VectorField) -> Kernel:
    """The compiled cycle measurement (see :func:`moments_source`)."""
    return load_kernel("moments", field, tableau)
