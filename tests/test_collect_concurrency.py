"""Twenty participants submitting at the same moment to a real server do not mix their data."""
from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor

import pytest

httpx = pytest.importorskip("httpx")
pytest.importorskip("uvicorn")

from srs_torchrl.collect import SubmissionStore, create_app, export_csv, make_task  # noqa: E402
from srs_torchrl.collect.server import running  # noqa: E402
from srs_torchrl.shaping.sources import read_subgoal_csv  # noqa: E402

N = 20


def free_cells(task, n):
    data = task.page_data()
    cells = [(r, c) for r in range(data["rows"]) for c in range(data["cols"]) if data["free"][r][c]]
    return [rc for rc in cells if rc not in (tuple(data["start"]), tuple(data["goal"]))][:n]  # not subgoals


def at_once(n, fn):
    """Runs ``fn(i)`` for i < n in n threads released together by a barrier; returns the results."""
    barrier = threading.Barrier(n)

    def run(i):
        barrier.wait(timeout=30)
        return fn(i)

    with ThreadPoolExecutor(n) as pool:
        return list(pool.map(run, range(n)))


def test_twenty_simultaneous_submissions_each_keep_their_own_subgoals(tmp_path):
    task = make_task("fourrooms", max_subgoals=3)
    store = SubmissionStore(tmp_path / "db.sqlite")
    cells = free_cells(task, 3 * N)
    with running(create_app(task, store)) as url, httpx.Client(base_url=url, timeout=60) as client:
        pids = [client.post("/api/participants").json()["participant"] for _ in range(N)]
        # Participant i clicks three cells of their own: a mix-up would show in the stored states.
        mine = {pid: [{"row": r, "col": c} for r, c in cells[3 * i: 3 * i + 3]] for i, pid in enumerate(pids)}

        def submit(i):
            with httpx.Client(base_url=url, timeout=60) as own:  # one connection per participant
                return own.post("/api/submissions", json={"participant": pids[i], "subgoals": mine[pids[i]]})

        responses = at_once(N, submit)
    assert [r.status_code for r in responses] == [201] * N, [r.text for r in responses if r.status_code != 201]
    for r in responses:
        body = r.json()
        assert [{"row": g["row"], "col": g["col"]} for g in body["subgoals"]] == mine[body["participant"]]
    subs = store.submissions()
    assert len(subs) == N and len({s["id"] for s in subs}) == N
    for s in subs:
        assert [{"row": g["row"], "col": g["col"]} for g in s["subgoals"]] == mine[s["participant_id"]]
    # The exported series are the participants' own, in order, one series per submission.
    series, _ = read_subgoal_csv(export_csv(store, tmp_path / "all.csv").path, ["state"])
    by_label = {s["id"]: [g["state"] for g in s["subgoals"]] for s in subs}
    assert series.num_series == N
    for n, label in enumerate(series.labels.tolist()):
        assert series.centres[n, :, 0].long().tolist() == by_label[label]


def test_twenty_simultaneous_double_submits_store_exactly_one(tmp_path):
    task = make_task("pinball")
    store = SubmissionStore(tmp_path / "db.sqlite")
    with running(create_app(task, store)) as url:
        pid = httpx.post(url + "api/participants").json()["participant"]

        def submit(i):  # the same participant, twenty different series, at once
            return httpx.post(url + "api/submissions", timeout=60,
                              json={"participant": pid, "subgoals": [{"x": 0.25 + 0.002 * i, "y": 0.75}]})

        codes = sorted(r.status_code for r in at_once(N, submit))
    assert codes == [201] + [409] * (N - 1)
    assert len(store.submissions()) == 1 and len(store.submission(pid)["subgoals"]) == 1
