"""``python -m srs_torchrl.collect``: serve on 127.0.0.1 by default, export, summary."""
from __future__ import annotations

import csv
import re
import subprocess
import sys
import urllib.request

import pytest

from srs_torchrl.collect import SubmissionStore, make_task
from srs_torchrl.collect.__main__ import main
from srs_torchrl.shaping.sources import read_subgoal_csv


def submit(store, task, *series, answer=None):
    for subgoals in series:
        pid = store.add_participant(task.domain, task.name, task.digest)
        store.add_submission(pid, task.parse({"subgoals": subgoals})[0] if answer is None else [], answer)


@pytest.fixture
def fourrooms_db(tmp_path):
    store, task = SubmissionStore(tmp_path / "study.sqlite"), make_task("fourrooms")
    submit(store, task, [{"row": 6, "col": 2}, {"row": 10, "col": 6}], [{"row": 3, "col": 6}])
    return store


def test_export_writes_the_training_schema(fourrooms_db, tmp_path, capsys):
    out = tmp_path / "mine.csv"
    assert main(["export", "--db", str(fourrooms_db.path), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "2 series, 3 rows" in printed and f"python -m srs_torchrl.train shaping.subgoals={out}" in printed
    rows = list(csv.DictReader(out.open()))
    assert list(rows[0]) == ["series", "order", "state", "row", "col"]
    assert [(r["series"], r["order"], r["state"]) for r in rows] == [
        ("1", "1", "51"), ("1", "2", "88"), ("2", "1", "25")]
    series, _ = read_subgoal_csv(out, ["state"])
    assert series.num_series == 2 and series.labels.tolist() == [1, 2]


def test_export_pinball_and_pickplace(tmp_path):
    store = SubmissionStore(tmp_path / "db.sqlite")
    pinball = make_task("pinball", "hard")
    submit(store, pinball, [{"x": 0.1, "y": 0.9}])  # near the hard map's start: the whole circle free
    pick = make_task("pickplace")
    submit(store, pick, None, answer='Reach it, then "grasp",\nthen lift.')
    with pytest.raises(ValueError, match="several maps; choose one: --domain pinball --map hard .*--domain pickplace"):
        from srs_torchrl.collect.export import export_csv
        export_csv(store, tmp_path / "x.csv")
    main(["export", "--db", str(store.path), "--out", str(tmp_path / "p.csv"), "--domain", "pinball"])
    _, extra = read_subgoal_csv(tmp_path / "p.csv", ["x", "y"], ("radius",))
    assert extra["radius"].shape == (1, 1) and float(extra["radius"][0, 0]) == pytest.approx(0.04)
    main(["export", "--db", str(store.path), "--out", str(tmp_path / "a.csv"), "--domain", "pickplace"])
    assert [r["answer"] for r in csv.DictReader((tmp_path / "a.csv").open(newline=""))] == [
        'Reach it, then "grasp",\nthen lift.']


def test_export_and_summary_errors_are_clear(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        main(["export", "--db", str(tmp_path / "nope.sqlite"), "--out", str(tmp_path / "x.csv")])
    assert e.value.code == 2 and "no such database file" in capsys.readouterr().err
    assert not (tmp_path / "nope.sqlite").exists()  # a reading command never creates a database
    SubmissionStore(tmp_path / "empty.sqlite")
    with pytest.raises(SystemExit):
        main(["export", "--db", str(tmp_path / "empty.sqlite"), "--out", str(tmp_path / "x.csv")])
    assert "no submissions yet" in capsys.readouterr().err and not (tmp_path / "x.csv").exists()


def test_summary_prints_the_table_and_draws_the_heat_map(fourrooms_db, tmp_path, capsys):
    plot = tmp_path / "heat.png"
    assert main(["summary", "--db", str(fourrooms_db.path), "--plot", str(plot)]) == 0
    out = capsys.readouterr().out
    assert "fourrooms, map fourrooms: 2 started, 2 submitted" in out and "(6,2) -> (10,6)" in out
    assert plot.read_bytes()[:4] == b"\x89PNG"


def test_summary_of_a_layout_file_needs_that_file(tmp_path, capsys):
    layout = tmp_path / "tiny.txt"
    layout.write_text("wwwww\nw   w\nw w w\nwwwww\n")
    store, task = SubmissionStore(tmp_path / "db.sqlite"), make_task("fourrooms", str(layout))
    submit(store, task, [{"row": 1, "col": 2}])
    plot = tmp_path / "tiny.png"
    main(["summary", "--db", str(store.path), "--map", str(layout), "--plot", str(plot)])
    assert plot.is_file()
    layout.write_text("wwwww\nw   w\nw   w\nwwwww\n")  # the file changed since the study: not the map shown
    with pytest.raises(SystemExit):
        main(["summary", "--db", str(store.path), "--map", str(layout), "--plot", str(plot)])
    assert "fingerprints differ" in capsys.readouterr().err


def test_serve_binds_localhost_by_default_and_prints_the_url(tmp_path):
    db = tmp_path / "study.sqlite"
    p = subprocess.Popen([sys.executable, "-m", "srs_torchrl.collect", "--port", "0", "--db", str(db)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = ""
        while "Open http" not in line:
            line = p.stdout.readline()
            assert line or p.poll() is None, p.stderr.read()
        url = re.search(r"http://\S+/", line).group(0)
        assert url.startswith("http://127.0.0.1:")
        with urllib.request.urlopen(url, timeout=30) as r:
            assert r.status == 200 and "I agree, start" in r.read().decode()
    finally:
        p.terminate()
        p.wait(timeout=30)
    assert SubmissionStore(db).version >= 1


def test_serve_refuses_a_bad_map(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        main(["--domain", "pinball", "--map", "nowhere.cfg", "--db", str(tmp_path / "db.sqlite")])
    assert e.value.code == 2 and "neither a standard pinball map" in capsys.readouterr().err
