"""Conversions of scalar results (flutter speeds, searched speeds) to xarray and pandas."""

from __future__ import annotations

import json

import numpy as np


def scalar_dataset(data: dict, status: str, message: str):
    """The numeric entries of a result's ``to_dict()`` as 0-d variables; the rest in attributes."""
    import xarray as xr

    scalars = {
        k: v
        for k, v in data.items()
        if (isinstance(v, int | float) and not isinstance(v, bool)) or v is None
    }
    return xr.Dataset(
        {k: ((), np.nan if v is None else float(v)) for k, v in scalars.items()},
        attrs={
            "status": status,
            "message": message,
            "settings": json.dumps(data.get("settings", {}), default=float),
            "case": json.dumps(data.get("case", {}), default=float),
        },
    )
