"""A sweep's resumable store, and its points assembled into a Dataset.

:class:`SweepStore` writes each finished batch at once, atomically, as a small NetCDF file under
``PATH.partial/`` beside a manifest that names the sweep (its plan's fingerprint); a sweep run again
with the same arguments reads those and computes only the missing points. The store is locked
(``PATH.lock``, with the PID) so that a second run on it is refused; a damaged batch file or
manifest is named, set aside and its points computed again. :func:`to_dataset` assembles the rows
of every point into the sweep's ``xarray.Dataset``.
"""

from __future__ import annotations

import json
import logging
import math
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from aeroharvest.model import Case
from aeroharvest.storage import StoreLock, write_dataset, write_json
from aeroharvest.sweeps.plan import SweepPlan
from aeroharvest.sweeps.quantities import Row, quantity_named
from aeroharvest.validation import ParameterError

log = logging.getLogger("aeroharvest.sweeps")


class SweepStore:
    """Batches written as they arrive, as NetCDF files under ``PATH.partial/``, locked.

    Use as a context manager: the lock ``PATH.lock`` is held inside. Damaged files are named (a
    warning), removed, and their points computed again. With no ``path`` nothing is kept.

    Parameters
    ----------
    path : pathlib.Path or None
        The sweep's result file (``.nc``); the store is ``PATH.partial/`` beside it.
    plan : SweepPlan
        The sweep.
    force : bool, optional
        Discard a different sweep's unfinished store instead of refusing it.
    """

    def __init__(self, path: Path | None, plan: SweepPlan, *, force: bool = False):
        self.path = path
        self.plan = plan
        self.force = force
        self.fingerprint = plan.fingerprint()
        self.directory = None if path is None else path.with_name(path.name + ".partial")
        self.lock: StoreLock | None = None

    def __enter__(self) -> SweepStore:
        if self.path is None:
            return self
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

    def __exit__(self, *exc: object) -> None:
        if self.lock is not None:
            self.lock.release()

    @property
    def folder(self) -> Path:
        """The folder of the batch files (only for a store with a path)."""
        if self.directory is None:
            raise ValueError("a sweep without a store path keeps no files")
        return self.directory

    @property
    def manifest(self) -> Path:
        return self.folder / "manifest.json"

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
        for part in sorted(self.folder.glob("batch-*.nc")):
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
        shutil.rmtree(self.folder)

    def _open(self) -> None:
        folder = self.folder
        if folder.is_symlink():  # its batches would go elsewhere, and the clean-up would fail
            raise ParameterError(
                f"{folder} is a symbolic link: move it away, or choose another --out"
            )
        if folder.exists() and not folder.is_dir():
            raise ParameterError(f"{folder} exists and is not a directory: remove it")
        if folder.exists():
            stored, why = self._read_manifest()
            foreign = sorted(
                p.name
                for p in folder.iterdir()
                if not (p.is_file() and (p.name == "manifest.json" or _store_file(p.name)))
            )
            if stored is None and foreign and not self.force:  # not a store: a folder of the user's
                raise ParameterError(
                    f"{folder} exists and holds what no sweep wrote ({', '.join(foreign[:3])}"
                    f"{', ...' if len(foreign) > 3 else ''}): move it away, choose another --out, "
                    f"or add --force to discard it"
                )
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
        folder.mkdir(parents=True, exist_ok=True)
        for stale in folder.glob(".*.part"):  # left by a process killed while writing
            stale.unlink(missing_ok=True)
        if self._read_manifest()[0] != self.fingerprint:
            write_json({"fingerprint": self.fingerprint}, self.manifest)

    def _check_batch(self, data: Any) -> None:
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

    def done(self) -> dict[int, Row]:
        """The rows of the points already in the store, by point index."""
        if self.directory is None:
            return {}
        import xarray as xr

        found: dict[int, Row] = {}
        for part in sorted(self.directory.glob("batch-*.nc")):
            try:
                with xr.open_dataset(part) as data:
                    data = data.load()
                self._check_batch(data)
                rows = {
                    int(flat): {str(name): _scalar(data[name].values[k]) for name in data.data_vars}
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

    def write(self, rows: list[tuple[int, Row]]) -> None:
        """Keep a finished batch (its rows by point index), atomically."""
        if self.directory is None or not rows:
            return
        import xarray as xr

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
        """The sweep's result is written: remove the partial store."""
        if self.directory is not None and self.directory.exists():
            shutil.rmtree(self.directory)


def _store_file(name: str) -> bool:
    """Whether a file of a partial store's folder is one a sweep writes (a batch, or a batch or
    manifest being written)."""
    return (name.startswith("batch-") and name.endswith(".nc")) or (
        name.startswith(".") and name.endswith(".part")
    )


def _reason(exc: BaseException) -> str:
    """The first sentence of an error from a file reader, short enough for one line."""
    text = " ".join(str(exc).split())
    if "did not find a match in any of xarray" in text or not text:
        return "not a NetCDF file" if text else type(exc).__name__
    return text.split(". ")[0][:120]


def _scalar(value: Any) -> Any:
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, str):
        return value
    value = float(value)
    return None if math.isnan(value) else value


def to_dataset(plan: SweepPlan, rows: dict[int, Row], case: Case) -> Any:
    """The sweep's ``xarray.Dataset``: one dimension per varied key, the quantity's variables
    (NaN where a point has no value), ``status`` and ``message``, the case and settings in the
    attributes."""
    import xarray as xr

    quantity = quantity_named(plan.quantity)
    names = quantity.variables(case) + quantity.optional_variables(quantity.settings(plan.settings))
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
        text = np.array(
            [str(rows.get(f, {}).get(name, "")) for f in range(plan.size)], dtype=object
        )
        data[name] = (plan.keys, text.reshape(shape))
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
