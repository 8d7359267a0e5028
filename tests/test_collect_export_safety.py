"""No command can destroy the study's database, and the CSV opens safely in a spreadsheet (issue 26,
defects 1 and 4): through the CLI in a fresh process, the database checked afterwards."""
from __future__ import annotations

import csv
import os
import shutil
import subprocess
import sys

import pytest

from srs_torchrl.collect import SubmissionStore, make_task


def collect(*args):
    return subprocess.run([sys.executable, "-m", "srs_torchrl.collect", *map(str, args)], capture_output=True,
                          text=True, timeout=300)


@pytest.fixture
def study(tmp_path):
    """A database of two four-rooms submissions, and a copy of its bytes to compare with."""
    store, task = SubmissionStore(tmp_path / "s.sqlite"), make_task("fourrooms")
    for subgoals in ([{"row": 6, "col": 2}, {"row": 10, "col": 6}], [{"row": 3, "col": 6}]):
        pid = store.add_participant(task.domain, task.name, task.digest)
        store.add_submission(pid, task.parse({"subgoals": subgoals})[0])
    return store


def intact(store, tmp_path):
    assert [len(s["subgoals"]) for s in SubmissionStore(store.path).submissions()] == [2, 1]
    assert store.path.read_bytes()[:16] == b"SQLite format 3\x00"
    assert not list(tmp_path.rglob(".*.tmp")), "an export left a temporary file"


@pytest.mark.parametrize("spelling", ["same", "dotted", "symlink", "hardlink", "wal"])
def test_export_refuses_to_write_over_the_database(study, tmp_path, spelling):
    db = study.path
    out = {"same": db, "dotted": tmp_path / "." / "sub" / ".." / db.name, "symlink": tmp_path / "link.csv",
           "hardlink": tmp_path / "hard.csv", "wal": db.with_name(db.name + "-wal")}[spelling]
    (tmp_path / "sub").mkdir()
    if spelling == "symlink":
        out.symlink_to(db)
    elif spelling == "hardlink":
        os.link(db, out)
    r = collect("export", "--db", db, "--out", out)
    assert r.returncode == 2, r.stdout
    assert "wrote" not in r.stdout
    assert ("that is the database itself" in r.stderr) or ("wal file of the database" in r.stderr), r.stderr
    intact(study, tmp_path)


def test_export_refuses_a_folder_and_another_database_and_leaves_nothing(study, tmp_path):
    folder = tmp_path / "out"
    folder.mkdir()
    r = collect("export", "--db", study.path, "--out", folder)
    assert r.returncode == 2 and "is a folder: expected a file name" in r.stderr, r.stderr
    assert list(folder.iterdir()) == []
    other = tmp_path / "other.sqlite"
    shutil.copy(study.path, other)
    r = collect("export", "--db", study.path, "--out", other)
    assert r.returncode == 2 and "is a SQLite database" in r.stderr, r.stderr
    assert SubmissionStore(other).submissions()  # still a database
    r = collect("summary", "--db", study.path, "--plot", study.path)
    assert r.returncode == 2 and "--plot" in r.stderr and "the database itself" in r.stderr, r.stderr
    intact(study, tmp_path)
    # A good --out still works, and a stale temporary file of a killed export is no obstacle.
    (tmp_path / ".mine.csv.tmp").write_text("half a file")
    r = collect("export", "--db", study.path, "--out", tmp_path / "mine.csv")
    assert r.returncode == 0 and "2 series, 3 rows" in r.stdout, r.stderr
    intact(study, tmp_path)


FORMULAS = ['=HYPERLINK("http://evil.example/?leak="&A1,"click")', "+1+1", "-2+3", "@SUM(A1:A2)",
            "\tTab first", "\rCR first"]


def test_export_neutralises_formula_cells_and_the_database_keeps_the_text(tmp_path):
    pytest.importorskip("uvicorn")
    httpx = pytest.importorskip("httpx")
    from srs_torchrl.collect import create_app
    from srs_torchrl.collect.server import running

    store = SubmissionStore(tmp_path / "s.sqlite")
    with running(create_app(make_task("pickplace"), store)) as url:
        for answer in [*FORMULAS, "Reach the block, then grasp it."]:
            pid = httpx.post(url + "api/participants").json()["participant"]
            r = httpx.post(url + "api/submissions", json={"participant": pid, "answer": answer + " then lift"})
            assert r.status_code == 201, r.text
    out = tmp_path / "answers.csv"
    r = collect("export", "--db", store.path, "--out", out)
    assert r.returncode == 0, r.stderr
    cells = [row["answer"] for row in csv.DictReader(out.open(newline="", encoding="utf-8"))]
    stored = [s["answer"] for s in store.submissions()]
    # Stored as written (the server strips the surrounding white space of an answer, as before).
    assert stored == [(a + " then lift").strip() for a in [*FORMULAS, "Reach the block, then grasp it."]]
    for cell, original in zip(cells, stored):
        assert not cell.startswith(("=", "+", "-", "@", "\t", "\r")), cell
        assert cell == ("'" + original if original.startswith(("=", "+", "-", "@", "\t", "\r")) else original)
