"""The journal of a long command's finished steps (``OUT.steps``): kept as made, read back after a
kill (a torn last record dropped), never another computation's, never a way to run code."""

from __future__ import annotations

import json
import os
import pickle

import numpy as np
import pytest

from aeroharvest.journal import Journal, identity_of
from aeroharvest.validation import ParameterError


def test_steps_are_read_back_and_a_torn_last_one_is_dropped(tmp_path):
    journal = Journal(tmp_path / "r.nc", identity_of("march", [1.0, 2.0]))
    assert journal.path.name == "r.nc.steps" and journal.load() == []
    journal.start()
    journal.keep({"index": 0, "state": np.arange(3.0)})
    journal.keep({"index": 1, "state": np.arange(3.0) + 1 / 3})
    journal.close()
    with open(journal.path, "ab") as stream:  # killed in the middle of a third record
        stream.write(b'{"dict":{"index":2')
    again = Journal(tmp_path / "r.nc", identity_of("march", [1.0, 2.0]))
    records = again.load()
    assert [r["index"] for r in records] == [0, 1]
    np.testing.assert_array_equal(records[1]["state"], np.arange(3.0) + 1 / 3)  # to the bit
    again.start(records)  # rewritten whole: the torn record is gone
    again.finish()
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_records_round_trip_to_the_bit():
    from aeroharvest.journal import decode, encode

    values = [
        np.array([[1 / 3, np.nan], [np.inf, -0.0]]),
        np.array([1 + 2j, 1 / 7j]),
        (1, 2.5, "x", None, True),
    ]
    for value in values:
        back = decode(json.loads(json.dumps(encode(value))))
        if isinstance(value, np.ndarray):
            assert back.dtype == value.dtype and back.tobytes() == value.tobytes()
        else:
            assert back == value
    with pytest.raises(TypeError):
        encode(np.array([object()]))  # an array of objects is never a record


def test_another_computations_journal_is_not_resumed():
    assert identity_of("march", [1.0, 2.0]) != identity_of("march", [1.0, 2.5])


def test_another_computations_journal_is_replaced(tmp_path):
    first = Journal(tmp_path / "r.nc", identity_of("a"))
    first.start()
    first.keep(1)
    first.close()
    assert Journal(tmp_path / "r.nc", identity_of("b")).load() == []


@pytest.mark.parametrize("kind", ["text", "folder", "link"])
def test_a_file_of_the_users_at_the_journals_place_is_refused_and_kept(tmp_path, kind):
    place = tmp_path / "r.nc.steps"
    if kind == "text":
        place.write_text("my notes")
    elif kind == "folder":
        place.mkdir()
    else:
        os.symlink(tmp_path / "elsewhere", place)
    with pytest.raises(ParameterError, match="aeroharvest wrote"):
        Journal(tmp_path / "r.nc", identity_of("a")).load()
    assert os.path.lexists(place)


def test_a_record_that_names_another_class_is_not_made(tmp_path):
    journal = Journal(tmp_path / "r.nc", identity_of("a"))
    journal.start()
    journal.keep(7)
    journal.close()
    with open(journal.path, "ab") as stream:  # a planted record: os.system is not aeroharvest's
        stream.write(b'{"dataclass":"os:system","fields":{}}\n')
        stream.write(b'{"array":"object","shape":[1],"data":[0]}\n')
    assert Journal(tmp_path / "r.nc", identity_of("a")).load() == [7, None, None]
    typed = Journal(tmp_path / "r.nc", identity_of("a"), kind=int, notify=lambda m: None)
    assert typed.load() == []  # records of another kind: another version's, replaced


def test_a_planted_pickle_is_refused_before_anything_is_read(tmp_path):
    # the red team's: a pickle in the journal's place that calls numpy's runstring (exec)
    import numpy.testing._private.utils as utils

    class Planted:
        def __reduce__(self):
            return (utils.runstring, (f"open({str(tmp_path / 'pwned')!r}, 'w')", {}))

    (tmp_path / "r.nc.steps").write_bytes(pickle.dumps(Planted()))
    with pytest.raises(ParameterError, match="not a journal aeroharvest wrote"):
        Journal(tmp_path / "r.nc", identity_of("a")).load()
    journal = Journal(tmp_path / "r.nc", identity_of("a"))
    (tmp_path / "r.nc.steps").write_bytes(journal._header() + pickle.dumps(Planted()) + b"\n")
    assert journal.load() == [None]  # not JSON: not a record
    assert not (tmp_path / "pwned").exists()


def test_a_file_of_the_users_named_like_the_temporary_is_kept(tmp_path):
    # the journal was written through r.nc.steps.new: a user's file, or a link, of that name
    (tmp_path / "r.nc.steps.new").write_text("mine")
    journal = Journal(tmp_path / "r.nc", identity_of("a")).start()
    journal.keep(1)
    journal.finish()
    assert (tmp_path / "r.nc.steps.new").read_text() == "mine"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.nc.steps.new"]


def test_a_journal_is_made_at_its_first_step_and_locked_while_in_use(tmp_path):
    journal = Journal(tmp_path / "r.nc", identity_of("a")).start()
    assert not journal.path.exists()  # nothing kept yet: no file
    with pytest.raises(ParameterError, match="in use by another run"):
        Journal(tmp_path / "r.nc", identity_of("a")).start()
    journal.keep(1)
    journal.close()
    assert journal.path.exists() and not journal.finished
    second = Journal(tmp_path / "r.nc", identity_of("a"))
    assert second.load() == [1]
    assert second.load(fresh=True) == []  # --force: a run anew, after the same checks
    second.start().finish()
    assert not second.path.exists() and second.finished


def test_force_does_not_remove_a_users_file_at_the_journals_place(tmp_path):
    (tmp_path / "r.nc.steps").write_text("my precious notes")
    with pytest.raises(ParameterError, match="--force does not remove it"):
        Journal(tmp_path / "r.nc", identity_of("a")).load(fresh=True)
    assert (tmp_path / "r.nc.steps").read_text() == "my precious notes"


def test_a_journal_of_other_inputs_is_replaced_and_said(tmp_path):
    said = []
    first = Journal(tmp_path / "r.nc", identity_of("a")).start()
    first.keep(1)
    first.close()
    other = Journal(tmp_path / "r.nc", identity_of("b"), notify=said.append)
    assert other.load() == [] and "other inputs" in said[0]


def test_a_record_changed_on_disk_no_longer_matches_its_digest(tmp_path):
    journal = Journal(tmp_path / "r.nc", identity_of("a")).start()
    journal.keep({"amplitude": 0.25})
    journal.close()
    text = journal.path.read_bytes().replace(b"0.25", b"0.75")  # edited by hand, or damaged
    journal.path.write_bytes(text)
    said = []
    assert Journal(tmp_path / "r.nc", identity_of("a")).load() == [None]
    assert Journal(tmp_path / "r.nc", identity_of("a"), kind=dict, notify=said.append).load() == []
    assert "cannot read" in said[0]


def test_a_restart_forgets_the_records_and_writes_anew(tmp_path):
    first = Journal(tmp_path / "r.nc", identity_of("a")).start()
    first.keep(1)
    first.keep(2)
    first.close()
    again = Journal(tmp_path / "r.nc", identity_of("a"))
    again.start(again.load())
    assert again.count == 2
    again.restart()
    again.keep(3)
    again.close()
    assert Journal(tmp_path / "r.nc", identity_of("a")).load() == [3]
