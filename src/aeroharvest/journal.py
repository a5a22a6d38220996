"""The finished steps of a long command, kept beside its output so that a rerun resumes after them.

A :class:`Journal` is the file ``OUT.steps`` next to a command's ``--out OUT``: a header line that
names the format and the computation (its *identity*: the case, the parameter and its values, the
settings), then one record per finished step (a value of a boundary, a run of a march), each written
and flushed to disk as it is made. A run that a signal stops, or that is killed outright, leaves it
behind; the same command run again finds it, takes the records (a torn last record, from a kill in
the middle of a write, is dropped) and computes only the rest, and the complete result is the same
bits as a run that was never stopped. A finished run removes it. While a run writes it, it holds
the lock ``OUT.steps.lock``: a second run of the same output is refused.

Records are pickles read back by an unpickler that makes only the dataclasses and enumerations of
aeroharvest, NumPy arrays and Python's plain types, and only after the header line has shown the
file to be a journal: a journal is never a way to run code.
"""

from __future__ import annotations

import dataclasses
import enum
import hashlib
import io
import json
import os
import pickle
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from aeroharvest.storage import StoreLock
from aeroharvest.validation import ParameterError

#: The first bytes of a journal: its format.
MAGIC = b"aeroharvest-journal-1 "
#: The plain types a record may hold, by module.
_PLAIN = {
    "builtins": frozenset(
        ("tuple", "list", "dict", "set", "frozenset", "complex", "float", "int", "str", "bytes",
         "bytearray", "bool", "slice", "range")
    ),
    "numpy": frozenset(("ndarray", "dtype")),
    "numpy.core.multiarray": frozenset(("_reconstruct", "scalar")),
    "numpy._core.multiarray": frozenset(("_reconstruct", "scalar")),
    "numpy.core.numeric": frozenset(("_frombuffer",)),
    "numpy._core.numeric": frozenset(("_frombuffer",)),
}  # fmt: skip


class _Unpickler(pickle.Unpickler):
    def find_class(self, module: str, name: str) -> Any:
        if name in _PLAIN.get(module, ()):
            return super().find_class(module, name)
        if module.startswith("aeroharvest.") and "." not in name:
            found = super().find_class(module, name)
            if isinstance(found, type) and (
                dataclasses.is_dataclass(found) or issubclass(found, enum.Enum)
            ):
                return found
        raise pickle.UnpicklingError(f"{module}.{name} is not a record's")


def identity_of(*parts: Any) -> str:
    """The identity of a computation: a digest of its inputs in JSON (NumPy arrays by value)."""

    def plain(value: Any) -> Any:
        if hasattr(value, "tolist"):
            return value.tolist()
        return repr(value)

    text = json.dumps(parts, default=plain, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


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
    """

    def __init__(
        self,
        out: str | os.PathLike,
        identity: str,
        what: str = "the output",
        notify: Callable[[str], None] | None = None,
    ):
        out = Path(out)
        self.path = out.with_name(out.name + ".steps")
        self.identity = identity
        self.notify = notify or (lambda message: None)
        self._lock = StoreLock(self.path.with_name(self.path.name + ".lock"), what)
        self._file: io.BufferedWriter | None = None
        self._records: list[Any] = []
        #: Whether :meth:`finish` was called (the run complete, the file removed).
        self.finished = False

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
                self.notify(f"{self.path} kept the steps of a run of other inputs: it is replaced")
                return []
            records: list[Any] = []
            while not fresh:
                try:
                    records.append(_Unpickler(stream).load())
                except EOFError:
                    break
                except Exception:  # noqa: BLE001 - a torn last record (killed while writing)
                    break
        return records

    def _not_ours(self, kind: str) -> ParameterError:
        return ParameterError(
            f"{str(self.path)!r} is not a journal aeroharvest wrote ({kind}): move it away, or "
            "give another --out (--force does not remove it)"
        )

    def start(self, records: Sequence[Any] = ()) -> Journal:
        """Take the lock; the journal is written anew (whole) with ``records`` at the first
        :meth:`keep`, or here if there are any."""
        self._lock.acquire()
        self._records = list(records)
        if self._records:
            self._open()
        return self

    def _open(self) -> None:
        temporary = self.path.with_name(self.path.name + ".new")
        with open(temporary, "wb") as stream:
            stream.write(self._header())
            for record in self._records:
                pickle.dump(record, stream)
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(temporary, self.path)
        self._file = open(self.path, "ab")  # noqa: SIM115 - open until finish() or close()

    def keep(self, record: Any) -> None:
        """Append one finished step, on disk before this returns."""
        if self._file is None:
            self._open()
        assert self._file is not None
        self._file.write(pickle.dumps(record))
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self) -> None:
        """Close the file and keep it (the run did not finish: a rerun resumes from it)."""
        if self._file is not None:
            self._file.close()
            self._file = None
        self._lock.release()

    def finish(self) -> None:
        """Close and remove the file: the run is complete."""
        if self._file is not None:
            self._file.close()
            self._file = None
        self.path.unlink(missing_ok=True)
        self.finished = True
        self._lock.release()
