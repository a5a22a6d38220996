"""A sweep's plan: its points, checked before any work, and its identity for resuming.

:func:`make_plan` checks a sweep's arguments (the quantity, the varied keys, the settings, the
size against the memory, every value through the case's own validation) and fixes its points as a
:class:`SweepPlan`, whose :meth:`~SweepPlan.fingerprint` names the sweep in its store.
:func:`parse_range` and :func:`range_count` read the ``start:stop:count`` ranges of the command
line.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from collections.abc import Iterable, Mapping, Sized
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from aeroharvest.model import Case
from aeroharvest.model.keys import (
    NON_NUMERIC,
    SCHEMA,
    case_from_table,
    case_to_table,
    numeric_keys,
    split_key,
    with_values,
)
from aeroharvest.resources import check_memory
from aeroharvest.sweeps.quantities import quantity_named
from aeroharvest.validation import ParameterError, check_range

#: Memory a sweep holds per point, in bytes: the rows as they arrive, the Dataset, the file written
#: (measured: about 1.45 kB a point for quantity "flutter", three variables).
BYTES_PER_POINT = 1000
BYTES_PER_VARIABLE = 150
#: At most this many combinations of a section's other varied keys are tried for a value that
#: fails on its own (a value is refused only when no combination accepts it).
COMBINATIONS = 10_000


@dataclass(frozen=True)
class SweepPlan:
    """Everything that defines a sweep (and so its identity for resuming).

    Parameters
    ----------
    case_table : dict
        The case every point starts from, as the nested dictionary of a case file.
    keys : tuple of str
        The varied keys, one dimension each.
    values : tuple of tuple of float
        The values of each key.
    quantity : str
        The quantity evaluated.
    settings : dict
        The quantity's settings, as given (flat keywords).
    """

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

    def case(self) -> Case:
        """The case every point starts from."""
        return case_from_table(self.case_table, self.case_table.get("name", "case"))


def check_sweep_size(shape: tuple[int, ...], quantity: str, case: Case) -> None:
    """Refuse a sweep whose results cannot fit in memory, before anything is allocated."""
    points = math.prod(int(n) for n in shape)
    variables = quantity_named(quantity).variables(case)
    per_point = BYTES_PER_POINT + BYTES_PER_VARIABLE * len(variables)
    check_memory(
        points * per_point,
        f"the sweep's {points:,} points"
        + (f" ({' x '.join(f'{n:,}' for n in shape)})" if len(shape) > 1 else ""),
        "use fewer points (the N of --vary KEY=START:STOP:N), or split the sweep into several, "
        "each with its own store",
    )


def _parse_values(key: str, values: Any) -> np.ndarray:
    try:
        array = np.atleast_1d(np.asarray(values, dtype=float))
    except (TypeError, ValueError):
        array = None
    if array is None or array.ndim != 1 or array.size == 0:
        raise ParameterError(f"vary[{key!r}] must be a non-empty 1-D list of numbers")
    return array


def _case_with(case: Case, values: Mapping[str, float]) -> Case:
    return with_values(case, {key: float(value) for key, value in values.items()})


def _accepts(case: Case, values: Mapping[str, float]) -> bool:
    try:
        _case_with(case, values)
    except ParameterError:
        return False
    return True


def _check_speeds(values: np.ndarray) -> None:
    for value in values:
        try:
            check_range("speed", float(value), at_least=0.0)
        except ParameterError as exc:
            raise ParameterError(f"{exc} (a value of vary key 'speed')") from None


def _check_key_values(case: Case, key: str, arrays: Mapping[str, np.ndarray]) -> None:
    """Each value of ``key`` through the case's own validation; a value that fails alone is kept
    if some combination of the other varied keys of its section accepts it."""
    section = split_key(key)[0]
    if section == "harvester" and case.harvester is None:
        raise ParameterError(
            f"vary key {key!r}: the case has no harvester (give a case with a "
            f"[harvester] section, or do not drop it)"
        )
    partners = [k for k in arrays if k != key and split_key(k)[0] == section]
    for value in np.unique(arrays[key]):
        try:
            _case_with(case, {key: value})
        except ParameterError as exc:
            combinations = itertools.islice(
                itertools.product(*(np.unique(arrays[k]) for k in partners)), COMBINATIONS
            )
            if (
                partners
                and np.isfinite(value)
                and any(
                    _accepts(case, {key: value, **dict(zip(partners, c, strict=True))})
                    for c in combinations
                )
            ):
                continue  # valid with some values of the other keys: per-point errors
            raise ParameterError(f"{exc} (a value of vary key {key!r})") from None


def _check_values(case: Case, arrays: Mapping[str, np.ndarray]) -> None:
    """Each value of each key through the case's own validation, once; no duplicates."""
    for key, values in arrays.items():
        if key == "speed":
            _check_speeds(values)
        else:
            _check_key_values(case, key, arrays)
        unique, counts = np.unique(values, return_counts=True)
        if (counts > 1).any():
            raise ParameterError(
                f"vary key {key!r} has the value {float(unique[counts > 1][0])!r} "
                f"{int(counts.max())} times: give each value once"
            )


def _check_keys(vary: Mapping[str, Any], quantity: str, needs_speed: bool) -> None:
    for key in vary:
        if key == "speed":
            if not needs_speed:
                raise ParameterError(
                    f"vary key 'speed' applies to quantities 'lco' and 'response' only, not "
                    f"{quantity!r} (it finds its own speed)"
                )
            continue
        section, name = split_key(key) if isinstance(key, str) else ("", "")
        if section not in SCHEMA or name not in SCHEMA[section] or key in NON_NUMERIC:
            raise ParameterError(
                f"vary key {key!r} is not a numeric case key; allowed are "
                f"{', '.join(numeric_keys())} and speed"
            )
    if needs_speed and "speed" not in vary:
        raise ParameterError(f"quantity {quantity!r} needs 'speed' among the varied keys")


def make_plan(
    case: Case,
    vary: Mapping[str, Iterable[float]],
    quantity: str,
    settings: Mapping | None = None,
) -> SweepPlan:
    """Check the sweep's arguments and fix its points.

    Refused before anything is computed: an unknown key or quantity, a sweep too big for memory,
    a value the case's own validation refuses (named with its key), a value given twice, an
    unknown setting.
    """
    kind = quantity_named(quantity)
    if not vary:
        raise ParameterError(
            "vary is empty: give at least one key, e.g. {'harvester.kappa': [...]}"
        )
    _check_keys(vary, quantity, kind.needs_speed)
    if quantity != "flutter" and not case.aero.time_domain:
        case.aero.loads(0.0)  # raises: the model cannot march in time (one message for all)
    kind.settings(settings)  # validate now, not in a worker
    sizes = [len(v) if isinstance(v, Sized) else None for v in vary.values()]
    if None not in sizes:  # before the values are converted (a range of 10^9 is refused here)
        check_sweep_size(tuple(int(n) for n in sizes if n is not None), quantity, case)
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


def parse_range(text: str, *, log: bool = False, option: str = "") -> np.ndarray:
    """``start:stop:count`` (inclusive, linear or logarithmic) or ``a,b,c`` as values
    (``option`` names where ``text`` was given, in a mistake's message: ``--speeds``)."""
    given = f"{option}{text}" if option.endswith("=") else f"{option} {text!r}".strip()
    try:
        if ":" in text:
            start, stop, count = text.split(":")
            n = int(count)
            if n < 1:
                raise ValueError
            if not (np.isfinite(float(start)) and np.isfinite(float(stop))):
                raise ParameterError(f"{given}: start and stop must be finite numbers")
            if log:
                if not (float(start) > 0 and float(stop) > 0):
                    raise ParameterError(
                        f"{given}: logarithmic spacing (--log) needs start and stop > 0"
                    )
                return np.geomspace(float(start), float(stop), n)
            return np.linspace(float(start), float(stop), n)
        return np.array([float(v) for v in text.split(",")])
    except ParameterError:
        raise
    except ValueError:
        raise ParameterError(
            f"{given} is not start:stop:count (count >= 1) or a comma-separated list of numbers"
        ) from None
