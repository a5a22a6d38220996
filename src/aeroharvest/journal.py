"""The finished steps of a long command, kept beside its output so that a rerun resumes after them.

A :class:`Journal` is the file ``OUT.steps`` next to a command's ``--out OUT``: a header that names
the computation (its *identity*: the case, the parameter and its values, the settings), then one
record per finished step (a value of a boundary, a run of a march), each written and flushed to disk
as it is made. A run that a signal stops, or that is killed outright, leaves it behind; the same
command run again finds it, takes the records (a torn last record, from a kill in the middle of a
write, is dropped) and computes only the rest, and the complete result is the same bits as a run
that was never stopped. A finished run removes it.

Records are pickles read back by an unpickler that makes only the classes of aeroharvest, NumPy
and Python's plain types: a journal is never a way to run code.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import pickle
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from aeroharvest.validation import ParameterError

#: The header's first entry: the format of the file.
MAGIC = "aeroharvest-journal-1"
#: The modules whose classes a journal's records may hold.
_ALLOWED = ("aeroharvest.", "numpy", "builtins", "collections", "enum", "copyreg")


_PLAIN = frozenset(
    ("tuple", "list", "dict", "set", "frozenset", "complex", "float", "int", "str", "bytes",
     "bytearray", "bool", "slice", "range", "object")
)  # fmt: skip


class _Unpickler(pickle.Unpickler):
    def find_class(self, module: str, name: str) -> Any:
        plain = module == "builtins" and name in _PLAIN
        if not plain and (module == "builtins" or not module.startswith(_ALLOWED)):
            raise pickle.UnpicklingError(f"{module}.{name} is not a record's")
        return super().find_class(module, name)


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
    """

    def __init__(self, out: str | os.PathLike, identity: str):
        out = Path(out)
        self.path = out.with_name(out.name + ".steps")
        self.identity = identity
        self._file: io.BufferedWriter | None = None

    def load(self) -> list[Any]:
        """The records of an earlier run of the same computation, or ``[]``.

        Raises
        ------
        ParameterError
            If ``OUT.steps`` is not a journal this program wrote (a folder, a link, another file):
            it is the user's, and is left alone.
        """
        if not os.path.lexists(self.path):
            return []
        if self.path.is_symlink() or not self.path.is_file():
            raise ParameterError(
                f"{str(self.path)!r} is not a file aeroharvest wrote (a link, a folder or a "
                "device): move it away, or give another --out"
            )
        records: list[Any] = []
        with open(self.path, "rb") as stream:
            try:
                header = _Unpickler(stream).load()
            except Exception:  # noqa: BLE001 - anything unreadable is not a journal
                header = None
            if not (isinstance(header, dict) and header.get("magic") == MAGIC):
                raise ParameterError(
                    f"{str(self.path)!r} is not a journal aeroharvest wrote: move it away, or "
                    "give another --out"
                )
            if header.get("identity") != self.identity:
                return []  # another computation's: this one starts anew and replaces it
            while True:
                try:
                    records.append(_Unpickler(stream).load())
                except EOFError:
                    break
                except Exception:  # noqa: BLE001 - a torn last record (killed while writing)
                    break
        return records

    def start(self, records: Sequence[Any] = ()) -> None:
        """Write the header and ``records`` anew (the file replaced whole), then keep it open."""
        temporary = self.path.with_name(self.path.name + ".new")
        with open(temporary, "wb") as stream:
            pickle.dump({"magic": MAGIC, "identity": self.identity}, stream)
            for record in records:
                pickle.dump(record, stream)
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(temporary, self.path)
        self._file = open(self.path, "ab")  # noqa: SIM115 - open until finish() or close()

    def keep(self, record: Any) -> None:
        """Append one finished step, on disk before this returns."""
        if self._file is None:
            raise RuntimeError("Journal.keep before Journal.start")
        self._file.write(pickle.dumps(record))
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self) -> None:
        """Close the file and keep it (the run did not finish: a rerun resumes from it)."""
        if self._file is not None:
            self._file.close()
            self._file = None

    def finish(self) -> None:
        """Close and remove the file: the run is complete."""
        self.close()
        self.path.unlink(missing_ok=True)
