"""Malformed text gets a 400 with a reason, never a 500; ``summary`` shows control characters escaped;
every error names the field and what was expected (issue 26, defects 2, 3 and 8). Through a real
server on loopback, or the CLI in a fresh process; the database is checked afterwards."""
from __future__ import annotations

import sqlite3
import subprocess
import sys

import pytest

httpx = pytest.importorskip("httpx")
pytest.importorskip("uvicorn")

from srs_torchrl.collect import SubmissionStore, create_app, make_task  # noqa: E402
from srs_torchrl.collect.server import running  # noqa: E402


def stored(db) -> int:
    con = sqlite3.connect(db)
    try:
        return con.execute("SELECT COUNT(*) FROM submissions").fetchone()[0]
    finally:
        con.close()


def post_raw(url: str, path: str, body: bytes) -> httpx.Response:
    return httpx.post(url + path, content=body, headers={"content-type": "application/json"}, timeout=60)


def _served(tmp_path, task: str):
    """A real server of ``task`` on loopback: its URL, its store and a fresh participant id."""
    store = SubmissionStore(tmp_path / "db.sqlite")
    with running(create_app(make_task(task), store)) as url:
        yield url, store, httpx.post(url + "api/participants").json()["participant"]


@pytest.fixture
def pickplace(tmp_path):
    yield from _served(tmp_path, "pickplace")


@pytest.mark.parametrize("body,message", [
    (b'{"participant": "\\ud800", "answer": "hi"}', "'participant' is not valid text: it holds a lone surrogate"),
    (b'{"participant": "PID", "answer": "grasp \\udfff it"}', "'answer' is not valid text: it holds a lone surrogate"),
    (b'{"participant": "PID", "answer": "\\ud83d"}', "(\\ud83d, half of a UTF-16 pair)"),
    (b'{"participant": "PID", "\\ud800": 1}', "a field name in the body is not valid text"),
    (b'{"participant": "PID", "answer": "caf\xe9"}', "the request body is not UTF-8 text: byte 0xe9 at position"),
    (b'{"participant": "PID", "answer": "\xed\xa0\x80"}', "the request body is not UTF-8 text: byte 0xed"),
], ids=["participant", "answer", "high-half", "key", "latin-1", "utf8-surrogate"])
def test_malformed_text_is_a_400_with_a_reason(pickplace, body, message):
    url, store, pid = pickplace
    for path in ("api/check", "api/submissions"):
        r = post_raw(url, path, body.replace(b"PID", pid.encode()))
        assert r.status_code == 400, r.text
        assert message in r.json()["detail"]
    # A link with a lone surrogate or odd bytes in it is an unknown participant, not a crash.
    for link in ("task/%ED%A0%80", "done/%ED%A0%80", "api/submissions/%ED%A0%80", "task/%FF"):
        assert httpx.get(url + link).status_code == 404, link
    assert stored(store.path) == 0
    # A proper surrogate pair is one character, and fine.
    assert post_raw(url, "api/submissions", b'{"participant": "%s", "answer": "\\ud83d\\ude00 grasp"}'
                    % pid.encode()).status_code == 201
    assert store.submission(pid)["answer"] == "\U0001F600 grasp"


HOSTILE = "grasp\x1b[2J\x1b]0;pwned\x07 it\x00 \u202eevil\u202c\nthen lift"


def test_summary_prints_control_and_bidi_characters_escaped(pickplace):
    url, store, pid = pickplace
    r = httpx.post(url + "api/submissions", json={"participant": pid, "answer": HOSTILE})
    assert r.status_code == 201, r.text
    out = subprocess.run([sys.executable, "-m", "srs_torchrl.collect", "summary", "--db", str(store.path)],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    for raw in ("\x1b", "\x07", "\x00", "\u202e", "\u202c"):
        assert raw not in out.stdout
    assert "grasp\\x1b[2J\\x1b]0;pwned\\x07 it\\x00 \\u202eevil\\u202c\\nthe" in out.stdout  # one line, cut at 60
    assert store.submission(pid)["answer"] == HOSTILE  # the database keeps the text as written


@pytest.fixture
def fourrooms(tmp_path):
    yield from _served(tmp_path, "fourrooms")


@pytest.mark.parametrize("body,status,message", [
    (b'{"participant": 5, "subgoals": []}', 422,
     "'participant' must be the participant id (text) from the start page, got the number 5"),
    (b"null", 422, 'expected a JSON object ({"participant": ..., ...}), got null'),
    (b'{"participant": "PID", "subgoals": [{"row": 1%s, "col": 2}]}' % (b"0" * 5000), 422,
     "subgoal 1: 'row' must be a whole number, got a 5001-digit number"),
    (b'{"participant": "PID", "subgoals": [{"row": 1, "col": 1}]}', 422,
     "subgoal 1: cell (row 1, col 1) is the start (S): a subgoal is a place on the way between them"),
    (b'{"participant": "PID", "subgoals": [{"row": 11, "col": 11}]}', 422,
     "subgoal 1: cell (row 11, col 11) is the goal (G)"),
    (b'{"participant": "PID", "subgoals": [{"row": 6, "col": 2}, {"row": 6, "col": 2}]}', 422,
     "subgoal 2: cell (row 6, col 2) is subgoal 1 already: each cell can be a subgoal once"),
], ids=["number-id", "null", "5000-digits", "start", "goal", "twice"])
def test_error_texts_name_the_field_and_what_was_expected(fourrooms, body, status, message):
    url, store, pid = fourrooms
    r = post_raw(url, "api/submissions", body.replace(b"PID", pid.encode()))
    assert r.status_code == status and message in r.json()["detail"], r.text
    assert "sys." not in r.text and "NoneType" not in r.text
    assert stored(store.path) == 0
