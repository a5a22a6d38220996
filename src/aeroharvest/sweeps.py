"""Parameter sweeps over the Cartesian product of varied keys, locally or on Dask, resumable.

``sweep(case, vary={"harvester.kappa": [...], "speed": [...]}, quantity="lco")`` evaluates every
point and returns an ``xarray.Dataset`` with one dimension per varied key. Keys are case keys
(``section.key``, as in case files) or ``speed`` (for ``quantity="lco"``).

Nothing is lost: with ``store=PATH``, each finished batch of points is written at once, atomically,
as a small NetCDF file under ``PATH.partial/``; a sweep run again with the same arguments reads
those and computes only the missing points; the finished Dataset is written to ``PATH`` atomically
and the partial store removed. A point that fails records its status and message; the sweep goes on.

Safe to stop and to share: SIGINT or SIGTERM stops a sweep within about a second (local workers are
killed, queued batches dropped; every finished batch stays on disk) and raises
:class:`Interrupted`; the workers die with the main process even when it is killed outright. A
store is locked (``PATH.lock``, with the PID) so that a second run on it is refused; a damaged
batch file or manifest is named, set aside and its points computed again. The sweep's size, its
values (each checked by the case's own validation) and its output are checked before any work.
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import hashlib
import itertools
import json
import logging
import math
import os
import shutil
import signal
from collections.abc import Callable, Iterable, Mapping
from concurrent.futures import as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from aeroharvest.casefile import (
    NON_NUMERIC,
    SCHEMA,
    case_from_table,
    case_to_table,
    section_table,
    split_key,
    with_overrides,
)
from aeroharvest.model import Case
from aeroharvest.processes import Interrupted, LocalPool, signals_ignored, stop_on_signals
from aeroharvest.validation import ParameterError, check_choice, check_range

log = logging.getLogger(__name__)

#: The most local worker processes a sweep starts (each one is forked at once).
MAX_WORKERS = 256
#: How often the local worker pool is rebuilt after a worker died, before the sweep gives up.
POOL_RESTARTS = 2

QUANTITIES = ("flutter", "search", "lco", "response")
#: Points per task by default: enough work to pay for a task's overhead.
DEFAULT_BATCH = {"flutter": 512, "search": 256, "lco": 8, "response": 1024}


def _quantity_variables(case: Case, quantity: str) -> list[str]:
    if quantity == "flutter":
        return ["flutter_speed", "flutter_frequency", "divergence_speed"]
    if quantity == "search":
        return ["nonlinear_flutter_speed", "hopf_speed"]
    if quantity == "response":
        # max |y| over the window, not half the peak-to-peak of a cycle (lco's amplitude_*)
        names = [f"max_abs_{label}" for label in case.state_labels] + ["P_h", "P_alpha"]
        return names + (["P_e"] if case.harvester is not None else [])
    names = ["period"] + [f"amplitude_{label}" for label in case.state_labels]
    names += ["P_h", "P_alpha"] + (["P_e"] if case.harvester is not None else [])
    return names + ["energy_residual", "return_residual", "growth_rate"]


def _settings_class(quantity: str) -> type:
    from aeroharvest.analysis.cycles.limit_cycle import CycleSettings
    from aeroharvest.analysis.linear.common import FlutterSettings
    from aeroharvest.analysis.time.response import ResponseSettings
    from aeroharvest.analysis.time.search import SearchSettings

    check_choice("quantity", quantity, QUANTITIES)
    return {
        "flutter": FlutterSettings,
        "search": SearchSettings,
        "lco": CycleSettings,
        "response": ResponseSettings,
    }[quantity]


def setting_names(quantity: str) -> tuple[str, ...]:
    """The settings a sweep of ``quantity`` accepts: the fields of its settings class, and the
    integrator's options (``method``, ``dt``, ``rtol``...) where it has an integrator."""
    from aeroharvest.integrators import IntegratorSettings

    names = tuple(f.name for f in dataclasses.fields(_settings_class(quantity)))
    if "integrator" in names:
        names = tuple(n for n in names if n != "integrator") + IntegratorSettings.option_names()
    return names


def _settings_object(quantity: str, settings: Mapping | None):
    """The quantity's settings object from flat keyword settings (integrator options, e.g.
    ``method`` or ``rtol``, go into its ``integrator``)."""
    from aeroharvest.integrators import IntegratorSettings

    kind = _settings_class(quantity)
    settings = dict(settings or {})
    integrator_keys = IntegratorSettings.option_names()
    allowed = setting_names(quantity)
    for key in settings:
        if key not in allowed:
            raise ParameterError(
                f"setting {key!r} is not a setting of quantity {quantity!r}; allowed are "
                f"{', '.join(allowed)}"
            )
    if "integrator" in kind.__dataclass_fields__:
        options = {k: settings.pop(k) for k in list(settings) if k in integrator_keys}
        if options:
            settings["integrator"] = IntegratorSettings.from_options(kind().integrator, **options)
    try:
        return kind(**settings)
    except TypeError as exc:
        raise ParameterError(f"settings for quantity {quantity!r}: {exc}") from None


def evaluate_point(case: Case, quantity: str, settings, speed: float | None) -> dict:
    """One point of a sweep as a flat dictionary of scalars plus ``status`` and ``message``."""
    from aeroharvest.analysis.cycles.limit_cycle import limit_cycle
    from aeroharvest.analysis.linear.dispatch import linear_flutter
    from aeroharvest.analysis.time.search import nonlinear_flutter_search

    if quantity == "flutter":
        return _flutter_row(linear_flutter(case, settings))
    if quantity == "search":
        r = nonlinear_flutter_search(case, settings)
        return {
            "nonlinear_flutter_speed": r.speed,
            "hopf_speed": r.hopf_speed,
            "status": r.status,
            "message": r.message,
        }
    r = limit_cycle(case, speed=speed, settings=settings)
    out = {
        "period": r.period,
        "energy_residual": r.energy_residual,
        "return_residual": r.return_residual,
        "growth_rate": r.growth_rate,
        "status": r.status,
        "message": r.message,
    }
    for label in case.state_labels:
        out[f"amplitude_{label}"] = r.amplitude.get(label)
    for name in ("P_h", "P_alpha", "P_e"):
        out[name] = r.power.get(name)
    return out


@dataclass(frozen=True)
class SweepPlan:
    """Everything that defines a sweep (and so its identity for resuming)."""

    case_table: dict
    keys: tuple[str, ...]
    values: tuple[tuple[float, ...], ...]
    quantity: str
    settings: dict

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(v) for v in self.values)

    @property
    def size(self) -> int:
        return int(np.prod(self.shape)) if self.shape else 1

    def fingerprint(self) -> str:
        text = json.dumps(asdict(self), sort_keys=True, default=float)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def point(self, flat: int) -> dict[str, float]:
        index = np.unravel_index(flat, self.shape)
        return {k: self.values[d][i] for d, (k, i) in enumerate(zip(self.keys, index, strict=True))}


def _flutter_row(r) -> dict:
    row = {
        "flutter_speed": r.speed,
        "flutter_frequency": r.frequency,
        "divergence_speed": r.divergence_speed,
        "status": r.status,
        "message": r.message,
    }
    if r.settings.compare_theodorsen:
        row["exact_theodorsen_speed"] = r.exact_theodorsen_speed
    return row


def interruption_of(exc: BaseException) -> KeyboardInterrupt | None:
    """The Ctrl-C (or SIGTERM) that ``exc`` is or hides, if any.

    A signal handled while a compiled (Numba) function returns comes out as a ``SystemError``
    caused by the handler's ``KeyboardInterrupt``: it must stop the sweep, not become a failed
    point.
    """
    seen: BaseException | None = exc
    while seen is not None:
        if isinstance(seen, KeyboardInterrupt):
            return seen
        seen = seen.__cause__ or seen.__context__
    return None


def _reraise_interruption(exc: BaseException) -> None:
    interruption = interruption_of(exc)
    if interruption is not None:
        raise interruption


def run_batch(plan: SweepPlan, indices: list[int]) -> list[tuple[int, dict]]:
    """Evaluate the points ``indices`` of ``plan``; failures become a status, not an exception.

    Linear flutter points go through the vectorised :func:`linear_flutter_batch` together.
    Module level so that worker processes (local or Dask) can import it.
    """
    from aeroharvest.analysis.linear.dispatch import linear_flutter_batch
    from aeroharvest.casefile import case_from_table

    base = case_from_table(plan.case_table, plan.case_table.get("name", "case"))
    settings = _settings_object(plan.quantity, plan.settings)
    rows: dict[int, dict] = {}
    cases: dict[int, Case] = {}
    for flat in indices:
        point = plan.point(flat)
        try:
            assignments = [f"{k}={v!r}" for k, v in point.items() if k != "speed"]
            cases[flat] = with_overrides(base, assignments) if assignments else base
        except Exception as exc:  # a failing point is recorded, not fatal
            _reraise_interruption(exc)
            rows[flat] = {"status": "error", "message": f"{type(exc).__name__}: {exc}"}
    if plan.quantity == "response" and cases:
        from aeroharvest.analysis.time.response import response_batch

        speeds = {f: plan.point(f)["speed"] for f in cases}
        try:
            found = response_batch(list(cases.values()), list(speeds.values()), settings)
        except Exception as exc:  # noqa: BLE001 - one point at a time, to isolate the failing ones
            _reraise_interruption(exc)
            log.warning(
                "response batch failed (%s: %s); one point at a time", type(exc).__name__, exc
            )
            found = []
            for flat, case in cases.items():
                try:
                    found.append(response_batch([case], [speeds[flat]], settings)[0])
                except Exception as exc:  # a failing point is recorded, not fatal
                    _reraise_interruption(exc)
                    found.append({"status": "error", "message": f"{type(exc).__name__}: {exc}"})
        for flat, row in zip(cases, found, strict=True):
            rows[flat] = row
        cases = {}
    if plan.quantity == "search" and cases and settings.integrator.method == "rk4":
        from aeroharvest.analysis.time.search import nonlinear_flutter_search_batch

        try:
            for flat, r in zip(
                cases, nonlinear_flutter_search_batch(list(cases.values()), settings), strict=True
            ):
                rows[flat] = {
                    "nonlinear_flutter_speed": r.speed,
                    "hopf_speed": r.hopf_speed,
                    "status": r.status,
                    "message": r.message,
                }
            cases = {}
        except Exception as exc:  # noqa: BLE001 - one point at a time, to isolate failures
            _reraise_interruption(exc)
            log.warning(
                "search batch failed (%s: %s); one point at a time", type(exc).__name__, exc
            )
    if plan.quantity == "flutter" and cases:
        try:
            for flat, result in zip(
                cases, linear_flutter_batch(list(cases.values()), settings), strict=True
            ):
                rows[flat] = _flutter_row(result)
            cases = {}
        except Exception as exc:  # noqa: BLE001 - one point at a time, to isolate failures
            _reraise_interruption(exc)
            log.warning(
                "flutter batch failed (%s: %s); one point at a time", type(exc).__name__, exc
            )
    for flat, case in cases.items():
        try:
            rows[flat] = evaluate_point(
                case, plan.quantity, settings, plan.point(flat).get("speed")
            )
        except Exception as exc:  # a failing point is recorded, not fatal
            _reraise_interruption(exc)
            rows[flat] = {"status": "error", "message": f"{type(exc).__name__}: {exc}"}
    return [(flat, rows[flat]) for flat in indices]


class _Store:
    """Batches written as they arrive, as NetCDF files under ``PATH.partial/``, locked.

    Use as a context manager: the lock ``PATH.lock`` is held inside. Damaged files are named (a
    warning), removed, and their points computed again.
    """

    def __init__(self, path: Path | None, plan: SweepPlan, *, force: bool = False):
        self.path = path
        self.plan = plan
        self.force = force
        self.fingerprint = plan.fingerprint()
        self.directory = None if path is None else path.with_name(path.name + ".partial")
        self.lock = None

    def __enter__(self) -> _Store:
        if self.path is None:
            return self
        from aeroharvest.storage import StoreLock

        self.lock = StoreLock(
            self.path.with_name(self.path.name + ".lock"),
            f"sweep store {str(self.path)!r}",
            log.warning,
        ).acquire()
        try:
            self._open()
        except BaseException:
            self.lock.release()
            raise
        return self

    def __exit__(self, *exc) -> None:
        if self.lock is not None:
            self.lock.release()

    @property
    def manifest(self) -> Path:
        return self.directory / "manifest.json"

    def _read_manifest(self) -> tuple[str | None, str]:
        """The stored fingerprint, or None and why it cannot be read."""
        try:
            data = json.loads(self.manifest.read_text(encoding="utf-8"))
        except FileNotFoundError:
            return None, "missing"
        except (OSError, ValueError) as exc:
            return None, f"unreadable: {type(exc).__name__}"
        if not isinstance(data, dict) or not isinstance(data.get("fingerprint"), str):
            return None, "unreadable: no fingerprint in it"
        return data["fingerprint"], ""

    def _batch_fingerprints(self) -> set[str]:
        import xarray as xr

        found = set()
        for part in sorted(self.directory.glob("batch-*.nc")):
            try:
                with xr.open_dataset(part) as data:
                    value = data.attrs.get("fingerprint")
            except Exception:  # noqa: BLE001 - a damaged file is dealt with in done()
                continue
            if isinstance(value, str):
                found.add(value)
        return found

    def _different(self) -> None:
        if not self.force:
            raise ParameterError(
                f"{self.directory} holds a different, unfinished sweep; delete it, choose "
                f"another --out, or add --force to discard it"
            )
        log.warning("discarding the different, unfinished sweep in %s (--force)", self.directory)
        shutil.rmtree(self.directory)

    def _open(self) -> None:
        from aeroharvest.storage import write_json

        if self.directory.exists() and not self.directory.is_dir():
            raise ParameterError(f"{self.directory} exists and is not a directory: remove it")
        if self.directory.exists():
            stored, why = self._read_manifest()
            if stored is None:
                others = self._batch_fingerprints() - {self.fingerprint}
                if others:
                    self._different()
                else:
                    log.warning(
                        "%s is %s: written anew; the batch files are checked one by one",
                        self.manifest,
                        why,
                    )
            elif stored != self.fingerprint:
                self._different()
        self.directory.mkdir(parents=True, exist_ok=True)
        for stale in self.directory.glob(".*.part"):  # left by a process killed while writing
            stale.unlink(missing_ok=True)
        if self._read_manifest()[0] != self.fingerprint:
            write_json({"fingerprint": self.fingerprint}, self.manifest)

    def _check_batch(self, data) -> None:
        if "point" not in data.coords or data["point"].ndim != 1:
            raise ValueError("no point coordinate")
        points = data["point"].values
        if points.dtype.kind not in "iu" or points.size == 0:
            raise ValueError("its point coordinate is not a list of indices")
        if points.min() < 0 or points.max() >= self.plan.size:
            raise ValueError("its point indices are out of range for this sweep")
        if data.attrs.get("fingerprint", self.fingerprint) != self.fingerprint:
            raise ValueError("it belongs to a different sweep")
        if "status" not in data.data_vars:
            raise ValueError("it has no status variable")

    def done(self) -> dict[int, dict]:
        if self.directory is None:
            return {}
        import xarray as xr

        found: dict[int, dict] = {}
        for part in sorted(self.directory.glob("batch-*.nc")):
            try:
                with xr.open_dataset(part) as data:
                    data = data.load()
                self._check_batch(data)
                rows = {
                    int(flat): {name: _scalar(data[name].values[k]) for name in data.data_vars}
                    for k, flat in enumerate(data["point"].values)
                }
            except Exception as exc:  # noqa: BLE001 - any damage: recompute the batch
                reason = _reason(exc)
                log.warning(
                    "%s is damaged (%s): removed; its points are computed again", part, reason
                )
                part.unlink(missing_ok=True)
                continue
            for flat, row in rows.items():
                found.setdefault(flat, row)
        return found

    def write(self, rows: list[tuple[int, dict]]) -> None:
        if self.directory is None or not rows:
            return
        import xarray as xr

        from aeroharvest.storage import write_dataset

        names = sorted({name for _, row in rows for name in row})
        data = {}
        for name in names:
            values = [row.get(name) for _, row in rows]
            if name in ("status", "message"):
                data[name] = (
                    "point",
                    np.array(["" if v is None else str(v) for v in values], dtype=object),
                )
            else:
                data[name] = (
                    "point",
                    np.array([np.nan if v is None else float(v) for v in values]),
                )
        dataset = xr.Dataset(
            data,
            coords={"point": np.array([flat for flat, _ in rows], dtype=np.int64)},
            attrs={"fingerprint": self.fingerprint},
        )
        write_dataset(dataset, self.directory / f"batch-{rows[0][0]:09d}.nc")

    def finish(self) -> None:
        if self.directory is not None and self.directory.exists():
            shutil.rmtree(self.directory)


def _reason(exc: BaseException) -> str:
    """The first sentence of an error from a file reader, short enough for one line."""
    text = " ".join(str(exc).split())
    if "did not find a match in any of xarray" in text or not text:
        return "not a NetCDF file" if text else type(exc).__name__
    return text.split(". ")[0][:120]


def _scalar(value):
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, str):
        return value
    value = float(value)
    return None if math.isnan(value) else value


def _parse_values(key: str, values) -> np.ndarray:
    try:
        array = np.atleast_1d(np.asarray(values, dtype=float))
    except (TypeError, ValueError):
        array = None
    if array is None or array.ndim != 1 or array.size == 0:
        raise ParameterError(f"vary[{key!r}] must be a non-empty 1-D list of numbers")
    return array


def _in_process(plan: SweepPlan) -> bool:
    """Quantities whose batches run on the parallel batch kernel, which uses every core itself."""
    return plan.quantity == "response" or (
        plan.quantity == "search"
        and _settings_object("search", plan.settings).integrator.method == "rk4"
    )


#: Memory a sweep holds per point, in bytes: the rows as they arrive, the Dataset, the file written
#: (measured: about 1.45 kB a point for quantity "flutter", three variables).
BYTES_PER_POINT = 1000
BYTES_PER_VARIABLE = 150


def check_sweep_size(shape: tuple[int, ...], quantity: str, case: Case) -> None:
    """Refuse a sweep whose results cannot fit in memory, before anything is allocated."""
    from aeroharvest.resources import check_memory

    points = math.prod(int(n) for n in shape)
    per_point = BYTES_PER_POINT + BYTES_PER_VARIABLE * len(_quantity_variables(case, quantity))
    check_memory(
        points * per_point,
        f"the sweep's {points:,} points"
        + (f" ({' x '.join(f'{n:,}' for n in shape)})" if len(shape) > 1 else ""),
        "use fewer points (the N of --vary KEY=START:STOP:N), or split the sweep into several, "
        "each with its own store",
    )


def _case_with(table: dict, name: str, values: Mapping[str, float]) -> Case:
    changed = copy.deepcopy(table)
    for key, value in values.items():
        section, field_name = split_key(key)
        section_table(changed, section, create=True)[field_name] = float(value)
    return case_from_table(changed, name)


#: At most this many combinations of a section's other varied keys are tried for a value that
#: fails on its own (a value is refused only when no combination accepts it).
COMBINATIONS = 10_000


def _check_values(case: Case, arrays: Mapping[str, np.ndarray]) -> None:
    """Each value of each key through the case's own validation, once; no duplicates."""
    table = case_to_table(case)
    for key, values in arrays.items():
        if key == "speed":
            for value in values:
                try:
                    check_range("speed", float(value), at_least=0.0)
                except ParameterError as exc:
                    raise ParameterError(f"{exc} (a value of vary key 'speed')") from None
        else:
            section = split_key(key)[0]
            if section == "harvester" and case.harvester is None:
                raise ParameterError(
                    f"vary key {key!r}: the case has no harvester (give a case with a "
                    f"[harvester] section, or do not drop it)"
                )
            partners = [k for k in arrays if k != key and split_key(k)[0] == section]
            for value in np.unique(values):
                try:
                    _case_with(table, case.name, {key: value})
                except ParameterError as exc:
                    combinations = itertools.islice(
                        itertools.product(*(np.unique(arrays[k]) for k in partners)), COMBINATIONS
                    )
                    if (
                        partners
                        and np.isfinite(value)
                        and any(
                            _accepts(
                                table,
                                case.name,
                                {key: value, **dict(zip(partners, c, strict=True))},
                            )
                            for c in combinations
                        )
                    ):
                        continue  # valid with some values of the other keys: per-point errors
                    raise ParameterError(f"{exc} (a value of vary key {key!r})") from None
        unique, counts = np.unique(values, return_counts=True)
        if (counts > 1).any():
            raise ParameterError(
                f"vary key {key!r} has the value {float(unique[counts > 1][0])!r} "
                f"{int(counts.max())} times: give each value once"
            )


def _accepts(table: dict, name: str, values: Mapping[str, float]) -> bool:
    try:
        _case_with(table, name, values)
    except ParameterError:
        return False
    return True


def make_plan(
    case: Case, vary: Mapping[str, Iterable[float]], quantity: str, settings: Mapping | None = None
) -> SweepPlan:
    """Check the sweep's arguments and fix its points.

    Refused before anything is computed: an unknown key or quantity, a sweep too big for memory,
    a value the case's own validation refuses (named with its key), a value given twice, an
    unknown setting.
    """
    check_choice("quantity", quantity, QUANTITIES)
    if not vary:
        raise ParameterError(
            "vary is empty: give at least one key, e.g. {'harvester.kappa': [...]}"
        )
    for key in vary:
        if key == "speed":
            if quantity not in ("lco", "response"):
                raise ParameterError(
                    f"vary key 'speed' applies to quantities 'lco' and 'response' only, not "
                    f"{quantity!r} (it finds its own speed)"
                )
            continue
        section, name = split_key(key) if isinstance(key, str) else ("", "")
        if section not in SCHEMA or name not in SCHEMA[section] or key in NON_NUMERIC:
            allowed = [
                f"{s}.{k}"
                for s, keys in SCHEMA.items()
                for k in keys
                if f"{s}.{k}" not in NON_NUMERIC
            ]
            raise ParameterError(
                f"vary key {key!r} is not a numeric case key; allowed are "
                f"{', '.join(allowed)} and speed"
            )
    if quantity in ("lco", "response") and "speed" not in vary:
        raise ParameterError(f"quantity {quantity!r} needs 'speed' among the varied keys")
    if quantity != "flutter" and not case.aero.time_domain:
        case.aero.loads(0.0)  # raises: the model cannot march in time (one message for all)
    _settings_object(quantity, settings)  # validate now, not in a worker
    sizes = [len(v) if hasattr(v, "__len__") else None for v in vary.values()]
    if None not in sizes:  # before the values are converted (a range of 10^9 is refused here)
        check_sweep_size(tuple(sizes), quantity, case)
    arrays = {k: _parse_values(k, v) for k, v in vary.items()}
    check_sweep_size(tuple(a.size for a in arrays.values()), quantity, case)
    _check_values(case, arrays)
    return SweepPlan(
        case_table=case_to_table(case),
        keys=tuple(vary),
        values=tuple(tuple(float(v) for v in a) for a in arrays.values()),
        quantity=quantity,
        settings=dict(settings or {}),
    )


def _to_dataset(plan: SweepPlan, rows: dict[int, dict], case: Case):
    import xarray as xr

    names = _quantity_variables(case, plan.quantity)
    if plan.quantity == "flutter" and plan.settings.get("compare_theodorsen"):
        names.append("exact_theodorsen_speed")
    shape = plan.shape
    data = {}
    for name in names:
        array = np.full(plan.size, np.nan)
        for flat, row in rows.items():
            value = row.get(name)
            if value is not None:
                array[flat] = value
        data[name] = (plan.keys, array.reshape(shape))
    for name in ("status", "message"):
        array = np.array(
            [str(rows.get(f, {}).get(name, "")) for f in range(plan.size)], dtype=object
        )
        data[name] = (plan.keys, array.reshape(shape))
    coords = {key: np.array(values) for key, values in zip(plan.keys, plan.values, strict=True)}
    return xr.Dataset(
        data,
        coords=coords,
        attrs={
            "analysis": "sweep",
            "quantity": plan.quantity,
            "case": json.dumps(plan.case_table),
            "settings": json.dumps(plan.settings, default=float),
            "varied": json.dumps(plan.keys),
            "fingerprint": plan.fingerprint(),
        },
    )


class SweepError(RuntimeError):
    """A sweep that could not finish for a reason other than its input (its workers kept dying)."""


def _run_local(plan: SweepPlan, batches: list[list[int]], workers: int, arrived) -> None:
    """The batches on local worker processes; a pool whose worker died is rebuilt for the rest."""
    pending = batches
    for attempt in range(POOL_RESTARTS + 1):
        pool = LocalPool(min(workers, len(pending)))
        futures = {}
        try:
            futures = {pool.submit(run_batch, plan, batch): k for k, batch in enumerate(pending)}
            for future in as_completed(futures):
                arrived(future.result())
                futures[future] = None
            pool.close()
            return
        except BrokenProcessPool:
            # keep what finished before the pool broke, then run the rest on a new pool
            for future, k in futures.items():
                if k is not None and future.done() and not future.cancelled():
                    if future.exception() is None:
                        arrived(future.result())
                        futures[future] = None
            pending = [pending[k] for k in futures.values() if k is not None]
            with signals_ignored():
                pool.stop()
            if attempt == POOL_RESTARTS:
                raise SweepError(
                    f"a worker process died {POOL_RESTARTS + 1} times (killed, perhaps for "
                    f"memory); {len(pending)} batches are not computed"
                ) from None
            log.warning(
                "a worker process died; %d batches left, on a new pool of workers", len(pending)
            )
        except BaseException:
            with signals_ignored():
                pool.stop()
            raise


def sweep(
    case: Case,
    vary: Mapping[str, Iterable[float]],
    quantity: str = "flutter",
    *,
    settings: Mapping | None = None,
    store: str | os.PathLike | None = None,
    workers: int | None = None,
    batch_size: int | None = None,
    client=None,
    progress: bool | Callable[[int, int], None] = True,
    force: bool = False,
):
    """Evaluate ``quantity`` over the Cartesian product of ``vary`` (see module docstring).

    Parameters
    ----------
    case : Case or str
        The case every point starts from.
    vary : Mapping of str to iterable of float
        The keys varied (``"speed"`` or case keys such as ``"harvester.kappa"``), each with its
        values; the sweep covers their Cartesian product.
    quantity : str, optional
        ``"flutter"`` (linear flutter speed and frequency, vectorised over each batch),
        ``"search"`` (the paper's nonlinear flutter speed beside the Hopf speed; with RK4, the
        points of a batch search in lock-step on the batch kernel), ``"lco"``
        (period, amplitudes, mean powers of the closed cycle) or ``"response"`` (windowed mean
        powers and ``max_abs_<state>``, the largest ``|y|`` over the window, of a run from the
        initial conditions, all points of a batch advanced together by the parallel batch RK4
        kernel). ``"search"``, ``"lco"`` and ``"response"`` need ``"speed"`` among the keys.
    settings : Mapping, optional
        Keyword arguments of the quantity's settings (``FlutterSettings``, ``SearchSettings``,
        ``CycleSettings``, ``ResponseSettings``; :func:`setting_names` lists them).
    store : str or os.PathLike, optional
        NetCDF path (``.nc``): results are kept as they arrive and a rerun resumes; the final
        Dataset is written there. Locked while the sweep runs (``store.lock``).
    workers : int, optional
        Local processes (default: all cores); 1 runs in this process.
    batch_size : int, optional
        Points per batch (default: chosen from the number of points and workers).
    client : dask.distributed.Client, optional
        Run the batches on its cluster instead.
    progress : bool or callable, optional
        Show a progress bar (points done, time left), or a callable ``(done, total)``.
    force : bool, optional
        Overwrite a ``store`` file that is not this sweep's result, and discard a different
        sweep's unfinished store.

    Returns
    -------
    xarray.Dataset
        One dimension per varied key, the quantity's variables (with ``status`` and ``message`` per
        point), the case and settings in the attributes.

    Raises
    ------
    ParameterError
        For an unknown key or quantity, a value the case's validation refuses, a bad setting or
        store path, or a store that is another sweep's (without ``force``).
    aeroharvest.processes.Interrupted
        (a ``KeyboardInterrupt``) on SIGINT or SIGTERM, once the workers are stopped; the finished
        batches are in the store.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> case = ah.load_case("seed-quasi-steady")
    >>> data = ah.sweep(case, {"harvester.kappa": [2e-6, 8e-6]}, workers=1, progress=False)
    >>> data["flutter_speed"].round(4).values.tolist()
    [1.9811, 2.0847]
    """
    from aeroharvest.casefile import as_case
    from aeroharvest.storage import check_output

    case = as_case(case)
    plan = make_plan(case, vary, quantity, settings)
    for name, value in (("workers", workers), ("batch_size", batch_size)):
        if value is not None and (
            isinstance(value, bool) or not isinstance(value, int) or value < 1
        ):
            raise ParameterError(f"{name} = {value!r} is out of range: a whole number >= 1")
    if workers is not None and workers > MAX_WORKERS:
        raise ParameterError(
            f"workers = {workers!r} is out of range: at most {MAX_WORKERS} local processes "
            f"(this machine has {os.cpu_count()} cores)"
        )
    path = None if store is None else Path(store)
    if path is not None and path.suffix != ".nc":
        raise ParameterError(f"store {str(path)!r}: the file must end in .nc")
    keeper = _Store(path, plan, force=force)
    rows: dict[int, dict] = {}
    try:
        with stop_on_signals() as guard, contextlib.ExitStack() as stack:
            with guard.critical():  # files are read and written whole: signals wait
                if path is not None:
                    check_output(
                        path, kind="sweep", force=force, identity=plan.fingerprint(), option="store"
                    )
                stack.enter_context(keeper)
                rows.update(keeper.done())
            missing = [f for f in range(plan.size) if f not in rows]
            if rows:
                log.info(
                    "resuming %s: %d of %d points already computed; computing the other %d",
                    path,
                    plan.size - len(missing),
                    plan.size,
                    len(missing),
                )
            _compute(plan, keeper, rows, missing, workers, batch_size, client, progress, guard)
            dataset = _to_dataset(plan, rows, case)
            if path is not None:
                from aeroharvest.storage import write_dataset

                with guard.critical():
                    write_dataset(dataset, path)
                    keeper.finish()
    except (KeyboardInterrupt, SystemError) as raised:
        exc = interruption_of(raised)
        if exc is None:
            raise
        number = getattr(exc, "signal_number", int(signal.SIGINT))
        name = signal.Signals(number).name
        if path is not None and path.exists() and len(rows) == plan.size:
            message = f"sweep stopped by {name} once finished: all {plan.size} points are in {path}"
        else:
            where = (
                f"they are kept in {keeper.directory}/: run the same sweep again to resume"
                if keeper.directory is not None
                else "no store was given, so they are not kept"
            )
            message = (
                f"sweep stopped by {name}: {len(rows)} of {plan.size} points were computed; {where}"
            )
        raise Interrupted(number, message) from None
    return dataset


def _compute(plan, keeper, rows, missing, workers, batch_size, client, progress, guard) -> None:
    size = batch_size or max(
        1,
        min(
            DEFAULT_BATCH[plan.quantity],
            math.ceil(len(missing) / (4 * (workers or os.cpu_count() or 1))),
        ),
    )
    batches = [missing[i : i + size] for i in range(0, len(missing), size)]

    bar = None
    report = progress if callable(progress) else None
    if progress is True:
        from tqdm import tqdm

        tqdm.monitor_interval = 0  # no monitor thread: the pool forks
        bar = tqdm(
            total=plan.size,
            initial=plan.size - len(missing),
            unit="point",
            desc=f"sweep {plan.quantity}",
            disable=None,
        )

    def arrived(result):
        with guard.critical():  # a batch is kept whole, or not at all
            keeper.write(result)
            for flat, row in result:
                rows[flat] = row
            if bar is not None:
                bar.update(len(result))
        if report is not None:
            report(len(rows), plan.size)

    try:
        if client is not None:
            _run_dask(client, plan, batches, arrived)
        elif (workers or os.cpu_count() or 1) == 1 or len(batches) <= 1 or _in_process(plan):
            # (the response kernel runs on all cores itself: one process is enough)
            for batch in batches:
                arrived(run_batch(plan, batch))
        else:
            _run_local(plan, batches, workers or os.cpu_count() or 1, arrived)
    finally:
        if bar is not None:
            bar.close()


def _run_dask(client, plan: SweepPlan, batches: list[list[int]], arrived) -> None:
    from distributed import as_completed as dask_completed

    futures = client.map(run_batch, [plan] * len(batches), batches, pure=False)
    try:
        for future in dask_completed(futures):
            arrived(future.result())
    except BaseException:
        with signals_ignored():
            client.cancel(futures)
        raise


def range_count(text: str) -> int:
    """How many values :func:`parse_range` would give for ``text``, without making them."""
    if ":" in text:
        parts = text.split(":")
        if len(parts) == 3:
            try:
                return max(int(parts[2]), 0)
            except ValueError:
                pass
        return 0
    return text.count(",") + 1


def parse_range(text: str, *, log: bool = False) -> np.ndarray:
    """``start:stop:count`` (inclusive, linear or logarithmic) or ``a,b,c`` as values."""
    try:
        if ":" in text:
            start, stop, count = text.split(":")
            n = int(count)
            if n < 1:
                raise ValueError
            if log:
                if not (float(start) > 0 and float(stop) > 0):
                    raise ParameterError(
                        f"{text!r}: logarithmic spacing (--log) needs start and stop > 0"
                    )
                return np.geomspace(float(start), float(stop), n)
            return np.linspace(float(start), float(stop), n)
        return np.array([float(v) for v in text.split(",")])
    except ParameterError:
        raise
    except ValueError:
        raise ParameterError(
            f"{text!r} is not start:stop:count or a comma-separated list of numbers"
        ) from None
