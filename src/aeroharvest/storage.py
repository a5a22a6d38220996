"""Writing and reading results: NetCDF (through xarray) and CSV. Files are written whole or not at all."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np


def _atomic_target(path: Path):
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".part")
    os.close(handle)
    return Path(temporary)


def write_dataset(dataset, path: str | Path) -> Path:
    """Write an ``xarray.Dataset`` to NetCDF atomically (a temporary file renamed into place)."""
    path = Path(path)
    temporary = _atomic_target(path)
    try:
        dataset.to_netcdf(temporary)
        os.replace(temporary, path)
    finally:
        if temporary.exists():
            temporary.unlink()
    return path


def write_time_history(history, path: str | Path) -> Path:
    """Write a :class:`~aeroharvest.analysis.simulate.TimeHistory` to ``.nc`` or ``.csv``."""
    path = Path(path)
    if path.suffix == ".nc":
        return write_dataset(history.to_xarray(), path)
    temporary = _atomic_target(path)
    try:
        header = "t," + ",".join(history.labels)
        np.savetxt(
            temporary,
            np.column_stack([history.t, history.y]),
            delimiter=",",
            header=header,
            comments="",
            fmt="%.17g",
        )
        os.replace(temporary, path)
    finally:
        if temporary.exists():
            temporary.unlink()
    return path
