"""The finished steps of a long command, kept beside its output so that a rerun resumes after them.

A :class:`Journal` is the file ``OUT.steps`` next to a command's ``--out OUT``: a header line that
names the format and the computation (its *identity*: the case, the parameter and its values, the
settings), then one record per finished step (a value of a boundary, a run of a march), each written
and flushed to disk as it is made. A run that a signal stops, or that is killed outright, leaves it
behind; the same command run again finds it, takes the records (a torn last record, from a kill in
the middle of a write, is dropped) and computes only the rest, and the complete result is the same
bits as a run that was never stopped. A finished run removes it. While a run writes it, it holds
the lock ``OUT.steps.lock``: a second run of the same output is refused.

Records are lines of JSON (:func:`encode`, :func:`decode`): aeroharvest's dataclasses and
enumerations, NumPy arrays of numbers and plain types, floats to the last bit. Reading one makes
only those, after the header line has shown the file to be a journal: a journal is never a way to
run code, nor to make an array of objects from raw bytes (as a pickle's could).
"""

from __future__ import annotations

import dataclasses
import enum
import hashlib
import io
import json
import os
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from aeroharvest.storage import StoreLock
from aeroharvest.validation import ParameterError

#: The first bytes of a journal: its format.
MAGIC = b"aeroharvest-journal-1 "
#: The array types a record may hold: numbers only (an array of objects is never made).
_NUMERIC = ("float64", "int64", "bool", "complex128")


def encode(value: Any) -> Any:
    """A record as plain JSON data: aeroharvest's dataclasses and enumerations, NumPy arrays of
    numbers, tuples and the plain types, each tagged; floats exactly (JSON keeps their shortest
    repr, ``NaN`` and ``Infinity`` included)."""
    if isinstance(value, enum.Enum):
        member = type(value)
        return {"enum": f"{member.__module__}:{member.__qualname__}", "value": encode(value.value)}
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        kind = type(value)
        fields = {f.name: encode(getattr(value, f.name)) for f in dataclasses.fields(value)}
        return {"dataclass": f"{kind.__module__}:{kind.__qualname__}", "fields": fields}
    if isinstance(value, np.ndarray):
        if value.dtype.name not in _NUMERIC:
            raise TypeError(f"an array of {value.dtype} is not a record's")
        flat = value.ravel().tolist()
        if value.dtype.kind == "c":
            flat = [[z.real, z.imag] for z in flat]
        return {"array": value.dtype.name, "shape": list(value.shape), "data": flat}
    if isinstance(value, np.generic):
        return encode(value.item())
    if isinstance(value, complex):
        return {"complex": [value.real, value.imag]}
    if isinstance(value, tuple):
        return {"tuple": [encode(v) for v in value]}
    if isinstance(value, list):
        return [encode(v) for v in value]
    if isinstance(value, dict):
        if not all(isinstance(k, str) for k in value):
            raise TypeError("a record's mappings have text keys")
        return {"dict": {k: encode(v) for k, v in value.items()}}
    if value is None or isinstance(value, bool | int | float | str):
        return value
    raise TypeError(f"{type(value).__name__} is not a record's")


def _aeroharvest_class(name: str) -> type:
    module_name, _, qualname = name.partition(":")
    if not module_name.startswith("aeroharvest.") or "." in qualname or not qualname:
        raise ValueError(f"{name!r} is not a class of aeroharvest")
    import importlib

    found = getattr(importlib.import_module(module_name), qualname, None)
    if not isinstance(found, type):
        raise ValueError(f"{name!r} is not a class of aeroharvest")
    return found


def decode(data: Any) -> Any:
    """The record :func:`encode` wrote (a dataclass is made without running its ``__init__``,
    as pickle makes one; only aeroharvest's classes are made)."""
    if isinstance(data, list):
        return [decode(v) for v in data]
    if not isinstance(data, dict):
        return data
    if "enum" in data:
        kind = _aeroharvest_class(data["enum"])
        if not issubclass(kind, enum.Enum):
            raise ValueError(f"{data['enum']!r} is not an enumeration")
        return kind(decode(data["value"]))
    if "dataclass" in data:
        kind = _aeroharvest_class(data["dataclass"])
        if not dataclasses.is_dataclass(kind):
            raise ValueError(f"{data['dataclass']!r} is not a dataclass")
        names = {f.name for f in dataclasses.fields(kind)}
        fields = data["fields"]
        if set(fields) != names:
            raise ValueError(f"{data['dataclass']!r} does not have these fields")
        made: Any = object.__new__(kind)
        for name, value in fields.items():
            object.__setattr__(made, name, decode(value))
        return made
    if "array" in data:
        if data["array"] not in _NUMERIC:
            raise ValueError(f"an array of {data['array']!r} is not a record's")
        flat = data["data"]
        if data["array"] == "complex128":
            flat = [complex(re, im) for re, im in flat]
        return np.array(flat, dtype=data["array"]).reshape(data["shape"])
    if "complex" in data:
        re, im = data["complex"]
        return complex(re, im)
    if "tuple" in data:
        return tuple(decode(v) for v in data["tuple"])
    if "dict" in data:
        return {k: decode(v) for k, v in data["dict"].items()}
    raise ValueError("not a record")


def identity_of(*parts: Any) -> str:
    """The identity of a computation: a digest of its inputs in JSON (NumPy arrays by value)."""

    def plain(value: Any) -> Any:
        if hasattr(value, "tolist"):
            return value.tolist()
        return repr(value)

    text = json.dumps(parts, default=plain, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def _line(record: Any) -> bytes:
    """A record's line: its digest, a space, its JSON (a line changed by hand, or damaged on disk,
    no longer matches its digest and is not read)."""
    text = json.dumps(encode(record), separators=(",", ":")).encode()
    return hashlib.sha256(text).hexdigest()[:32].encode() + b" " + text + b"\n"


def _record_of(line: bytes) -> Any:
    """The record of a line :func:`_line` wrote; ValueError if it is not one."""
    digest, _, text = line.rstrip(b"\n").partition(b" ")
    if hashlib.sha256(text).hexdigest()[:32].encode() != digest:
        raise ValueError("the line does not match its digest")
    return decode(json.loads(text))


class Journal:
    """The steps of one computation kept in ``OUT.steps`` (module docstring).

    Parameters
    ----------
    out : str or os.PathLike
        The command's output file.
    identity : str
        The computation's identity (:func:`identity_of`): a journal of another one is not resumed.
    what : str, optional
        The computation in words, for the lock's messages.
    notify : callable, optional
        Called with a sentence when a journal of other inputs is replaced.
    kind : type, optional
        The class of every record: a journal holding anything else (another version's) is
        replaced.
    """

    def __init__(
        self,
        out: str | os.PathLike,
        identity: str,
        what: str = "the output",
        notify: Callable[[str], None] | None = None,
        kind: type | None = None,
    ):
        out = Path(out)
        self.path = out.with_name(out.name + ".steps")
        self.identity = identity
        self.kind = kind
        self.notify = notify or (lambda message: None)
        self._lock = StoreLock(self.path.with_name(self.path.name + ".lock"), what)
        self._file: io.BufferedWriter | None = None
        self._records: list[Any] = []
        #: Whether :meth:`finish` was called (the run complete, the file removed).
        self.finished = False
        #: The steps kept: those of the run resumed and the new ones.
        self.count = 0
        self._locked = False

    def _header(self) -> bytes:
        return MAGIC + self.identity.encode() + b"\n"

    def load(self, fresh: bool = False) -> list[Any]:
        """The records of an earlier run of the same computation, or ``[]`` (``fresh``: always
        ``[]``, after the same checks).

        Raises
        ------
        ParameterError
            If ``OUT.steps`` is not a journal this program wrote (a folder, a link, another file):
            it is the user's, and is left alone (``--force`` does not remove it).
        """
        if not os.path.lexists(self.path):
            return []
        if self.path.is_symlink() or not self.path.is_file():
            raise self._not_ours("a link, a folder or a device")
        with open(self.path, "rb") as stream:
            first = stream.readline(len(MAGIC) + 200)
            if not first.startswith(MAGIC) or not first.endswith(b"\n"):
                raise self._not_ours("another file")
            if first != self._header():
                self.notify(
                    f"{self.path} kept the steps of a run of other inputs: this run's replace them"
                )
                return []
            records: list[Any] = []
            for line in [] if fresh else stream:
                if not line.endswith(b"\n"):
                    break  # a torn last record (killed while writing)
                try:
                    record = _record_of(line)
                except (ValueError, TypeError, KeyError, AttributeError, ImportError,
                        RecursionError):  # fmt: skip
                    record = None
                if self.kind is not None and not isinstance(record, self.kind):
                    self.notify(
                        f"{self.path} holds steps this version cannot read: this run's replace them"
                    )
                    return []
                records.append(record)
        return records

    def _not_ours(self, kind: str) -> ParameterError:
        return ParameterError(
            f"{str(self.path)!r} is not a journal aeroharvest wrote ({kind}): move it away, or "
            "give another --out (--force does not remove it)"
        )

    def acquire(self) -> Journal:
        """Take the lock (before :meth:`load`, so that a second run is refused before it reads)."""
        if not self._locked:
            self._lock.acquire()
            self._locked = True
        return self

    def start(self, records: Sequence[Any] = ()) -> Journal:
        """Take the lock; the journal is written anew (whole) with ``records`` at the first
        :meth:`keep`, or here if there are any."""
        self.acquire()
        self._records = list(records)
        self.count = len(self._records)
        if self._records:
            self._open()
        return self

    def _open(self) -> None:
        # a new name of its own in the folder (never a file of the user's), renamed into place
        descriptor, name = tempfile.mkstemp(prefix=".aeroharvest-", dir=self.path.parent)
        mask = os.umask(0)
        os.umask(mask)
        os.fchmod(descriptor, 0o666 & ~mask)  # as an ordinary file, not mkstemp's 0600
        try:
            with os.fdopen(descriptor, "wb") as stream:
                stream.write(self._header())
                for record in self._records:
                    stream.write(_line(record))
                stream.flush()
                os.fsync(stream.fileno())
            os.replace(name, self.path)
        except BaseException:
            Path(name).unlink(missing_ok=True)
            raise
        self._file = open(self.path, "ab")  # noqa: SIM115 - open until finish() or close()

    def restart(self) -> None:
        """Forget the records loaded (they did not fit the run): the file is written anew at the
        next :meth:`keep`."""
        if self._file is not None:
            self._file.close()
            self._file = None
        self._records = []
        self.count = 0

    def keep(self, record: Any) -> None:
        """Append one finished step, on disk before this returns."""
        if self._file is None:
            self._open()
        assert self._file is not None
        self._file.write(_line(record))
        self.count += 1
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self) -> None:
        """Close the file and keep it (the run did not finish: a rerun resumes from it)."""
        if self._file is not None:
            self._file.close()
            self._file = None
        self._lock.release()
        self._locked = False

    def finish(self) -> None:
        """Close and remove the file: the run is complete."""
        if self._file is not None:
            self._file.close()
            self._file = None
        self.path.unlink(missing_ok=True)
        self.finished = True
        self._lock.release()
        self._locked = False
