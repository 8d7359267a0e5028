"""The submissions database: versioned schema, one transaction per write, durable on a crash."""
from __future__ import annotations

import sqlite3
import subprocess
import sys

import pytest

from srs_torchrl.collect.store import MIGRATIONS, SCHEMA_VERSION, AlreadySubmitted, SubmissionStore, \
    UnknownParticipant

CELL = {"row": 6, "col": 2, "state": 51}


def test_new_database_gets_the_current_schema_and_reopens_unchanged(tmp_path):
    store = SubmissionStore(tmp_path / "db.sqlite")
    assert store.version == SCHEMA_VERSION == max(MIGRATIONS)
    pid = store.add_participant("fourrooms", "fourrooms", "d")
    store.add_submission(pid, [CELL])
    again = SubmissionStore(tmp_path / "db.sqlite")  # no second migration, nothing lost
    assert again.version == SCHEMA_VERSION and again.submission(pid)["subgoals"] == [CELL]


def test_a_database_from_a_newer_version_is_refused(tmp_path):
    path = tmp_path / "db.sqlite"
    SubmissionStore(path)
    con = sqlite3.connect(path)
    con.execute(f"PRAGMA user_version = {SCHEMA_VERSION + 1}")
    con.close()
    with pytest.raises(ValueError, match=f"schema version {SCHEMA_VERSION + 1} was written by a newer srs_torchrl"):
        SubmissionStore(path)


def test_a_file_that_is_not_a_database_is_refused(tmp_path):
    path = tmp_path / "notes.sqlite"
    path.write_text("these are my notes, not a database\n" * 100)
    with pytest.raises(ValueError, match="not a subgoal database"):
        SubmissionStore(path)
    with pytest.raises(ValueError, match="does not exist"):
        SubmissionStore(tmp_path / "missing" / "db.sqlite")


def test_a_failing_write_stores_nothing(tmp_path):
    store = SubmissionStore(tmp_path / "db.sqlite")
    pid = store.add_participant("fourrooms", "fourrooms", "d")
    # The second subgoal cannot be stored (a list is no SQL value): the submission row written
    # before it in the same transaction must go too.
    with pytest.raises(sqlite3.Error):
        store.add_submission(pid, [CELL, {"row": 6, "col": [2], "state": 51}])
    assert store.submissions() == [] and store.submission(pid) is None
    assert store.add_submission(pid, [CELL]) >= 1  # and the participant may still submit


def test_unknown_participant_and_double_submission(tmp_path):
    store = SubmissionStore(tmp_path / "db.sqlite")
    with pytest.raises(UnknownParticipant):
        store.add_submission("nobody", [CELL])
    pid = store.add_participant("fourrooms", "fourrooms", "d")
    store.add_submission(pid, [CELL])
    with pytest.raises(AlreadySubmitted):
        store.add_submission(pid, [{"row": 3, "col": 6, "state": 25}])
    assert [s["subgoals"] for s in store.submissions()] == [[CELL]]


def test_participant_ids_are_random_and_unrelated(tmp_path):
    store = SubmissionStore(tmp_path / "db.sqlite")
    ids = {store.add_participant("pinball", "simple", "d") for _ in range(20)}
    assert len(ids) == 20 and all(len(i) == 32 and int(i, 16) >= 0 for i in ids)


def test_a_submission_survives_the_process_dying_right_after_it(tmp_path):
    # "Saved" means on disk: a process killed without any cleanup (os._exit) right after the
    # write returns leaves the submission in the file.
    path = tmp_path / "db.sqlite"
    code = ("import os, sys; from srs_torchrl.collect.store import SubmissionStore\n"
            "s = SubmissionStore(sys.argv[1]); pid = s.add_participant('fourrooms', 'fourrooms', 'd')\n"
            "s.add_submission(pid, [{'row': 6, 'col': 2, 'state': 51}]); print(pid, flush=True); os._exit(9)")
    r = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 9, r.stderr
    assert SubmissionStore(path).submission(r.stdout.strip())["subgoals"] == [CELL]
