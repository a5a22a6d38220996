"""What every result of an analysis has, whatever the analysis.

A result is a frozen object with a ``status`` (a member of its family's enumeration in
:mod:`aeroharvest.status`, a string), a ``message`` that says what was found or what to change,
``success`` (the status is an answer), ``to_dict()`` (plain data: the command line's JSON) and
``to_xarray()`` (an ``xarray.Dataset`` whose ``attrs["analysis"]`` names the analysis, with the
status and the message in the attributes too). :class:`Result` states it as a protocol;
:class:`Outcome` gives the results their ``success``.
"""

from __future__ import annotations

import json
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

from aeroharvest.status import ANSWER, Status, exit_code

if TYPE_CHECKING:
    import xarray as xr


@runtime_checkable
class Result(Protocol):
    """The protocol every result of an analysis follows (module docstring)."""

    status: Status
    message: str

    @property
    def success(self) -> bool:
        """Whether the status is an answer (exit code 0)."""
        ...

    def to_dict(self) -> dict:
        """Plain data (the CLI's JSON)."""
        ...

    def to_xarray(self) -> xr.Dataset:
        """An ``xarray.Dataset`` with ``attrs["analysis"]`` set."""
        ...


class Outcome:
    """A result's ``success``, read from its status (a mixin of the result classes)."""

    status: Status

    @property
    def success(self) -> bool:
        """Whether the analysis found the answer asked for (its status is of the answer class).

        Returns
        -------
        bool
            True where the status's exit code is 0.
        """
        return exit_code(self.status) == ANSWER


def scalar_dataset(data: dict, status: str, message: str, analysis: str) -> xr.Dataset:
    """The numeric entries of a result's ``to_dict()`` as 0-d variables; the rest in attributes.

    Parameters
    ----------
    data : dict
        What the result's ``to_dict()`` gives.
    status, message : str
        The result's status and message.
    analysis : str
        The analysis's name, in ``attrs["analysis"]``.

    Returns
    -------
    xarray.Dataset
        One 0-d variable per number (None as NaN); the analysis, status, message, settings and
        case (JSON) in the attributes.
    """
    import numpy as np
    import xarray as xr

    scalars: dict[str, Any] = {
        k: v
        for k, v in data.items()
        if (isinstance(v, int | float) and not isinstance(v, bool)) or v is None
    }
    return xr.Dataset(
        {k: ((), np.nan if v is None else float(v)) for k, v in scalars.items()},
        attrs={
            "analysis": analysis,
            "status": str(status),
            "message": message,
            "settings": json.dumps(data.get("settings", {}), default=float),
            "case": json.dumps(data.get("case", {}), default=float),
        },
    )
