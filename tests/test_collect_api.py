"""The collection app's pages and API, through FastAPI's test client: every bad input is refused
with a clear message, and nothing of it is stored."""
from __future__ import annotations

import json

import pytest

pytest.importorskip("fastapi")
pytest.importorskip("httpx")
from fastapi.testclient import TestClient  # noqa: E402

from srs_torchrl.collect import SubmissionStore, create_app, make_task  # noqa: E402
from srs_torchrl.collect.pages import _data_block  # noqa: E402

HALLWAYS = [{"row": 6, "col": 2}, {"row": 10, "col": 6}]  # free cells of the paper's map (states 51, 88)
BASE = "http://127.0.0.1:8000"  # the app answers its own host only (tests/test_collect_hosts.py)


def make_client(tmp_path, domain="fourrooms", **task_kwargs):
    max_body = task_kwargs.pop("max_body", 4096)
    store = SubmissionStore(tmp_path / "db.sqlite")
    app = create_app(make_task(domain, **task_kwargs), store, max_body_bytes=max_body)
    return TestClient(app, base_url=BASE), store


@pytest.fixture
def fourrooms(tmp_path):
    client, store = make_client(tmp_path, max_subgoals=3)
    pid = client.post("/api/participants").json()["participant"]
    return client, store, pid


def stored(store) -> tuple[int, int]:
    """(submissions, subgoal rows) in the database."""
    with store._read() as con:
        return (con.execute("SELECT COUNT(*) FROM submissions").fetchone()[0],
                con.execute("SELECT COUNT(*) FROM subgoals").fetchone()[0])


# -- the participant's path through the pages --------------------------------------------------
def test_pages_from_consent_to_confirmation(fourrooms):
    client, store, _ = fourrooms
    consent = client.get("/")
    assert consent.status_code == 200 and "I agree, start" in consent.text and "name or e-mail" in consent.text
    start = client.post("/start", follow_redirects=False)
    assert start.status_code == 303 and start.headers["location"].startswith("/task/")
    pid = start.headers["location"].rsplit("/", 1)[-1]
    assert len(pid) == 32 and store.participant(pid)["domain"] == "fourrooms"
    page = client.get(f"/task/{pid}")
    assert page.status_code == 200 and '<canvas id="map"' in page.text
    data = json.loads(page.text.split('id="task-data">')[1].split("</script>")[0])
    assert data["participant"] == pid and data["rows"] == 13 and data["free"][0][0] == 0 and data["start"] == [1, 1]
    r = client.post("/api/submissions", json={"participant": pid, "subgoals": HALLWAYS})
    assert r.status_code == 201, r.text
    assert [g["state"] for g in r.json()["subgoals"]] == [51, 88]
    done = client.get(f"/done/{pid}")
    assert "Your 2 subgoals were saved" in done.text and "row 11 of 13, column 7 of 13 (a doorway)" in done.text
    assert '<svg id="saved-map"' in done.text and 'data-order="2" data-where="10,6"' in done.text
    # Once submitted, the task link leads to the confirmation, not to a second try.
    again = client.get(f"/task/{pid}", follow_redirects=False)
    assert again.status_code == 303 and again.headers["location"] == f"/done/{pid}"
    assert client.get("/static/collect.js").headers["content-type"].startswith("text/javascript")


def test_stores_no_personal_data_only_id_time_domain_map(fourrooms):
    client, store, pid = fourrooms
    client.post("/api/submissions", json={"participant": pid, "subgoals": HALLWAYS})
    with store._read() as con:
        columns = {r[1] for t in ("participants", "submissions") for r in con.execute(f"PRAGMA table_info({t})")}
    assert columns == {"id", "created_at", "domain", "map", "map_digest", "participant_id", "submitted_at", "answer"}


def test_unknown_participant_link_gives_a_page_with_the_reason(fourrooms):
    client, _, _ = fourrooms
    r = client.get("/task/" + "f" * 32)
    assert r.status_code == 404 and "unknown participant" in r.text and "<h1>This link does not work</h1>" in r.text
    assert client.get("/done/" + "0" * 500).status_code == 404


def test_security_headers_and_no_docs(fourrooms):
    client, _, _ = fourrooms
    headers = client.get("/").headers
    assert "script-src 'self'" in headers["content-security-policy"] and "unsafe-inline" not in headers[
        "content-security-policy"]
    assert headers["x-content-type-options"] == "nosniff"
    assert client.get("/docs").status_code == 404 and client.get("/openapi.json").status_code == 404


# -- bad input: a clear message, a status, nothing stored ---------------------------------------
BAD_FOURROOMS = [
    ([{"row": 0, "col": 6}], 422, "subgoal 1: cell (row 0, col 6) is a wall"),
    ([{"row": 6, "col": 2}, {"row": 6, "col": 1}], 422, "subgoal 2: cell (row 6, col 1) is a wall"),
    ([{"row": 13, "col": 2}], 422, "is outside the map (13 rows x 13 columns"),
    ([{"row": -1, "col": 2}], 422, "cell (row -1, col 2) is outside the map"),
    ([{"row": 2, "col": 2}] * 4, 422, "too many subgoals: 4 given, at most 3 are allowed"),
    ([], 422, "empty submission: place at least one subgoal"),
    ([{"row": True, "col": 2}], 422, "'row' must be a whole number, got true"),
    ([{"row": 1.5, "col": 2}], 422, "'row' must be a whole number, got the number 1.5"),
    ([{"row": 1, "col": 1}], 422, "subgoal 1: cell (row 1, col 1) is the start (S): a subgoal is a place on the way"),
    ([{"row": 11, "col": 11}], 422, "subgoal 1: cell (row 11, col 11) is the goal (G)"),
    ([{"row": 6, "col": 2}, {"row": 6, "col": 2}], 422, "subgoal 2: cell (row 6, col 2) is subgoal 1 already"),
    ([{"row": 1}], 422, "must have exactly the fields ['row', 'col']"),
    ([{"row": 1, "col": 1, "name": "Ann"}], 422, "must have exactly the fields"),
    ([[1, 1]], 422, 'subgoal 1 must be an object ({"row": 6, "col": 2}), got a list'),
    ("6,2", 422, "'subgoals' must be a list of subgoals, got text ('6,2')"),
]


@pytest.mark.parametrize("subgoals,status,message", BAD_FOURROOMS)
def test_bad_fourrooms_subgoals_are_refused(fourrooms, subgoals, status, message):
    client, store, pid = fourrooms
    for url in ("/api/submissions", "/api/check"):
        r = client.post(url, json={"participant": pid, "subgoals": subgoals})
        if url == "/api/check" and subgoals == []:
            assert r.status_code == 200  # clicking starts from nothing: only the submission must not be empty
            continue
        assert r.status_code == status, r.text
        assert message in r.json()["detail"]
    assert stored(store) == (0, 0)
    # The participant can still submit a good series afterwards.
    assert client.post("/api/submissions", json={"participant": pid, "subgoals": HALLWAYS}).status_code == 201


def test_double_submit_is_refused_and_the_first_is_kept(fourrooms):
    client, store, pid = fourrooms
    assert client.post("/api/submissions", json={"participant": pid, "subgoals": HALLWAYS}).status_code == 201
    r = client.post("/api/submissions", json={"participant": pid, "subgoals": [{"row": 3, "col": 6}]})
    assert r.status_code == 409 and "already submitted" in r.json()["detail"]
    assert stored(store) == (1, 2)
    assert [g["state"] for g in store.submission(pid)["subgoals"]] == [51, 88]


@pytest.mark.parametrize("body,ctype,status,message", [
    (b"{not json", "application/json", 400, "not valid JSON"),
    (b"", "application/json", 400, "the request body is empty"),
    (b'{"participant": "x", "subgoals": [{"row": NaN, "col": 1}]}', "application/json", 400, "NaN is not valid JSON"),
    (b"[1, 2]", "application/json", 422, 'expected a JSON object ({"participant": ..., ...}), got a list'),
    (b'"text"', "application/json", 422, "expected a JSON object ({\"participant\": ..., ...}), got text ('text')"),
    (b"\xff\xfe\x00", "application/json", 400, "the request body is not UTF-8 text: byte 0xff at position 0"),
    (b"[" * 5000 + b"]" * 5000, "application/json", 413, "request body too large"),
    (b"participant=x", "application/x-www-form-urlencoded", 415, "expected a JSON body"),
    (b'{"subgoals": []}', "application/json", 422, "missing field 'participant'"),
    (b'{"participant": 7, "subgoals": []}', "application/json", 422,
     "'participant' must be the participant id (text) from the start page, got the number 7"),
], ids=["broken", "empty", "nan", "list", "string", "bytes", "oversized", "form", "no-participant", "number-id"])
def test_malformed_bodies_are_refused(fourrooms, body, ctype, status, message):
    client, store, _ = fourrooms
    r = client.post("/api/submissions", content=body, headers={"content-type": ctype})
    assert r.status_code == status, r.text
    assert message in r.json()["detail"]
    assert stored(store) == (0, 0)


def test_deeply_nested_json_under_the_limit_is_a_clear_error(tmp_path):
    client, store = make_client(tmp_path, max_body=100_000)
    r = client.post("/api/submissions", content=b"[" * 20_000 + b"]" * 20_000,
                    headers={"content-type": "application/json"})
    assert r.status_code in (400, 422) and r.json()["detail"]
    assert stored(store) == (0, 0)


def test_unknown_participant_and_unknown_fields(fourrooms):
    client, store, pid = fourrooms
    r = client.post("/api/submissions", json={"participant": "nobody", "subgoals": HALLWAYS})
    assert r.status_code == 404 and "unknown participant" in r.json()["detail"]
    r = client.post("/api/submissions", json={"participant": pid, "subgoals": HALLWAYS, "email": "a@b.c"})
    assert r.status_code == 422 and "unknown field(s) ['email']" in r.json()["detail"]
    assert stored(store) == (0, 0)


def test_oversized_body_is_refused_before_it_is_read(fourrooms):
    client, store, pid = fourrooms
    big = json.dumps({"participant": pid, "subgoals": HALLWAYS, "pad": "x" * 5000}).encode()
    r = client.post("/api/submissions", content=big, headers={"content-type": "application/json"})
    assert r.status_code == 413 and "the limit is 4096 bytes" in r.json()["detail"]

    def chunks():  # no Content-Length: the limit counts the bytes as they arrive
        for _ in range(10):
            yield b" " * 1000

    r = client.post("/api/submissions", content=chunks(), headers={"content-type": "application/json"})
    assert r.status_code == 413 and "more than 4096 bytes" in r.json()["detail"]
    assert stored(store) == (0, 0)


def test_a_participant_of_another_map_cannot_submit_here(tmp_path):
    store = SubmissionStore(tmp_path / "db.sqlite")
    simple = TestClient(create_app(make_task("pinball", "simple"), store), base_url=BASE)
    hard = TestClient(create_app(make_task("pinball", "hard"), store), base_url=BASE)
    pid = simple.post("/api/participants").json()["participant"]
    r = hard.post("/api/submissions", json={"participant": pid, "subgoals": [{"x": 0.5, "y": 0.5}]})
    assert r.status_code == 409 and "started another task (pinball, map simple)" in r.json()["detail"]
    assert stored(store) == (0, 0)


def test_check_stores_nothing_and_returns_what_would_be_stored(fourrooms):
    client, store, pid = fourrooms
    r = client.post("/api/check", json={"participant": pid, "subgoals": HALLWAYS[:1]})
    assert r.status_code == 200 and r.json()["subgoals"] == [{"row": 6, "col": 2, "state": 51}]
    assert stored(store) == (0, 0)


def test_min_subgoals(tmp_path):
    client, store = make_client(tmp_path, min_subgoals=2, max_subgoals=2)
    pid = client.post("/api/participants").json()["participant"]
    assert client.post("/api/check", json={"participant": pid, "subgoals": HALLWAYS[:1]}).status_code == 200
    r = client.post("/api/submissions", json={"participant": pid, "subgoals": HALLWAYS[:1]})
    assert r.status_code == 422 and "too few subgoals: 1 given, at least 2" in r.json()["detail"]
    assert stored(store) == (0, 0)


# -- pinball ----------------------------------------------------------------------------------
@pytest.mark.parametrize("point,message", [
    ({"x": 0.55, "y": 0.85}, "point (0.550, 0.850) is inside an obstacle"),  # the top obstacle of the simple map
    ({"x": 0.005, "y": 0.5}, "is inside an obstacle or a wall"),  # the left wall
    ({"x": 1.2, "y": 0.5}, "is outside the map: x and y must lie in [0, 1]"),
    ({"x": -0.1, "y": 0.5}, "is outside the map"),
    ({"x": "0.5", "y": 0.5}, "'x' must be a number, got text ('0.5')"),
    ('{"x": 1e400, "y": 0.5}', "'x' must be a finite number, got inf"),  # valid JSON that overflows a float
])
def test_bad_pinball_points_are_refused(tmp_path, point, message):
    client, store = make_client(tmp_path, "pinball")
    pid = client.post("/api/participants").json()["participant"]
    point = point if isinstance(point, str) else json.dumps(point)
    body = f'{{"participant": "{pid}", "subgoals": [{{"x": 0.3, "y": 0.75}}, {point}]}}'
    r = client.post("/api/submissions", content=body, headers={"content-type": "application/json"})
    assert r.status_code == 422 and message in r.json()["detail"], r.text
    assert stored(store) == (0, 0)


def test_pinball_submission_stores_circles_of_the_target_radius(tmp_path):
    client, store = make_client(tmp_path, "pinball")
    page = client.get(f"/task/{client.post('/api/participants').json()['participant']}").text
    assert '"target_radius": 0.04' in page and '"polygons": [[[' in page
    pid = client.post("/api/participants").json()["participant"]
    r = client.post("/api/submissions", json={"participant": pid, "subgoals": [{"x": 0.344, "y": 0.75},
                                                                                {"x": 0.66, "y": 0.305}]})
    assert r.status_code == 201, r.text
    assert store.submission(pid)["subgoals"] == [{"x": 0.344, "y": 0.75, "radius": 0.04},
                                                 {"x": 0.66, "y": 0.305, "radius": 0.04}]
    assert "point 66% from the left, 31% from the bottom" in client.get(f"/done/{pid}").text


# -- pick-and-place: free text, escaped when shown ------------------------------------------------
def test_pickplace_answer_is_stored_as_written_and_escaped_when_shown(tmp_path):
    client, store = make_client(tmp_path, "pickplace")
    pid = client.post("/api/participants").json()["participant"]
    page = client.get(f"/task/{pid}").text
    assert "Please teach behavior like you would teach your child." in page and '<textarea id="answer"' in page
    answer = 'Reach the block.</p><script>alert("x")</script> Then <b>grasp</b> it & lift.'
    assert client.post("/api/submissions", json={"participant": pid, "answer": answer}).status_code == 201
    assert store.submission(pid)["answer"] == answer
    done = client.get(f"/done/{pid}").text
    assert "<script>alert" not in done and "<b>grasp" not in done
    assert "&lt;script&gt;alert(&quot;x&quot;)&lt;/script&gt;" in done and "&amp; lift" in done


@pytest.mark.parametrize("payload,message", [
    ({"answer": "   \n "}, "empty submission: write your answer"),
    ({"answer": "x" * 5001}, "the answer is too long: 5001 characters, at most 5000"),
    ({"answer": 12}, "'answer' must be text"),
    ({"subgoals": []}, "unknown field(s) ['subgoals']"),
])
def test_bad_pickplace_answers_are_refused(tmp_path, payload, message):
    client, store = make_client(tmp_path, "pickplace", max_body=65536)
    pid = client.post("/api/participants").json()["participant"]
    r = client.post("/api/submissions", json={"participant": pid, **payload})
    assert r.status_code == 422 and message in r.json()["detail"], r.text
    assert stored(store) == (0, 0)


def test_configured_text_is_escaped_and_the_data_block_cannot_close_its_script():
    from srs_torchrl.collect.pages import consent_page

    page = consent_page(make_task("fourrooms", instructions='Hi </p><script>alert(1)</script>\n\nSecond "part".'))
    assert "<script>alert" not in page and "&lt;script&gt;alert(1)&lt;/script&gt;" in page
    assert "<p>Second &quot;part&quot;.</p>" in page
    block = _data_block({"map": "</script><script>alert(1)</script>"})
    assert block.count("</script>") == 1 and json.loads(block.split(">", 1)[1].rsplit("<", 1)[0])["map"].startswith(
        "</script>")


# -- issue 26: what a participant sees (the browser test checks the same on the page) ----------
def test_pickplace_page_shows_the_scene_and_the_confirmation_keeps_line_breaks(tmp_path):
    client, store = make_client(tmp_path, "pickplace", max_body=65536)
    pid = client.post("/api/participants").json()["participant"]
    page = client.get(f"/task/{pid}").text
    assert '<img src="/static/pickplace-scene.png"' in page and "On the next page" not in page
    picture = client.get("/static/pickplace-scene.png")
    assert picture.status_code == 200 and picture.headers["content-type"] == "image/png"
    assert picture.content[:4] == b"\x89PNG"
    answer = "Reach the block.\nThen grasp it.\n\nThen lift it."
    assert client.post("/api/submissions", json={"participant": pid, "answer": answer}).status_code == 201
    assert f'<blockquote id="answer" class="answer">{answer}</blockquote>' in client.get(f"/done/{pid}").text


def test_the_limits_read_exactly_when_min_and_max_agree(tmp_path):
    client, _ = make_client(tmp_path, min_subgoals=2, max_subgoals=2)
    page = client.get(f"/task/{client.post('/api/participants').json()['participant']}").text
    assert "(exactly 2)" in page and "2 to 2" not in page
