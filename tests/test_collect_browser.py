"""End to end in headless chromium: a participant clicks subgoals, the export trains a job.

Skipped (with the reason) only where playwright or chromium is missing; ``.ci/run`` installs both.
"""
from __future__ import annotations

import csv

import pytest

from srs_torchrl.collect.screenshots import missing_browser

pytestmark = pytest.mark.skipif(missing_browser() is not None, reason=str(missing_browser()))

from entrypoints import train  # noqa: E402
from srs_torchrl.collect.__main__ import main as collect_main  # noqa: E402
from srs_torchrl.collect import SubmissionStore, create_app, make_task  # noqa: E402
from srs_torchrl.collect.screenshots import (  # noqa: E402
    browser_page, click_cell, click_point, start, submit, wait_for_message, wait_for_subgoals,
)
from srs_torchrl.collect.server import running  # noqa: E402


@pytest.fixture(scope="module")
def page():
    with browser_page() as p:
        yield p


def test_click_undo_submit_export_and_train(page, tmp_path):
    db = tmp_path / "study.sqlite"
    store = SubmissionStore(db)
    with running(create_app(make_task("fourrooms"), store)) as url:
        pid = start(page, url, shots=tmp_path, prefix="e2e-")
        for row, col in ((6, 2), (10, 6), (3, 6)):
            click_cell(page, row, col)
        assert wait_for_subgoals(page, 3) == ["cell (row 6, col 2)", "cell (row 10, col 6)", "cell (row 3, col 6)"]
        page.click("#undo")
        assert wait_for_subgoals(page, 2) == ["cell (row 6, col 2)", "cell (row 10, col 6)"]
        assert "Your 2 subgoals were saved" in submit(page)
        assert page.locator("#saved li").all_inner_texts() == ["cell (row 6, col 2)", "cell (row 10, col 6)"]
    assert (tmp_path / "e2e-1-consent.png").read_bytes()[:4] == b"\x89PNG"  # the screenshot helper ran
    assert [g["state"] for g in store.submission(pid)["subgoals"]] == [51, 88]

    out = tmp_path / "my_subgoals.csv"
    # In-process (the CLI test runs the command itself); train below must be a fresh process.
    assert collect_main(["export", "--db", str(db), "--out", str(out)]) == 0
    assert [(row["series"], row["order"], row["state"]) for row in csv.DictReader(out.open())] == [
        ("1", "1", "51"), ("1", "2", "88")]

    job = tmp_path / "job"
    r = train("runs=2", "episodes=5", f"shaping.subgoals={out}", f"output_dir={job}", f"hydra.run.dir={job}",
              "logger=none", "progress=false", timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    # The job trained on the participant's series: its record of the subgoals used is theirs.
    used = list(csv.DictReader((job / "subgoals.csv").open()))
    assert {(row["series"], row["order"], row["state"]) for row in used} == {("1", "1", "51"), ("1", "2", "88")}
    episodes = list(csv.DictReader((job / "episodes.csv").open()))
    assert len(episodes) == 2 * 5


def test_refused_clicks_show_the_reason_on_the_page(page, tmp_path):
    store = SubmissionStore(tmp_path / "db.sqlite")
    with running(create_app(make_task("fourrooms", max_subgoals=1), store)) as url:
        start(page, url)
        page.click("#submit")
        assert "empty submission" in wait_for_message(page, "empty submission")
        click_cell(page, 0, 6)
        assert wait_for_message(page, "is a wall") == ("subgoal 1: cell (row 0, col 6) is a wall: "
                                                       "choose a free (white) cell")
        click_cell(page, 6, 2)
        wait_for_subgoals(page, 1)
        click_cell(page, 10, 6)
        assert "too many subgoals: 2 given, at most 1" in wait_for_message(page, "too many")
        assert wait_for_subgoals(page, 1) == ["cell (row 6, col 2)"]  # the refused click placed nothing
        page.click("#clear")
        wait_for_subgoals(page, 0)
    assert store.submissions() == []

    with running(create_app(make_task("pinball"), store)) as url:
        pid = start(page, url)
        click_point(page, 0.55, 0.85)  # inside the simple map's top obstacle
        assert "inside an obstacle" in wait_for_message(page, "inside an obstacle")
        click_point(page, 0.344, 0.75)
        (shown,) = wait_for_subgoals(page, 1)
        assert shown.startswith("point (0.34") and ", 0.7" in shown
        submit(page)
    (g,) = store.submission(pid)["subgoals"]
    # One canvas pixel is 1/520 of the map: the stored point is the clicked one to that precision.
    assert abs(g["x"] - 0.344) < 2e-3 and abs(g["y"] - 0.75) < 2e-3 and g["radius"] == 0.04


def test_pickplace_answer_round_trip_is_escaped(page, tmp_path):
    store = SubmissionStore(tmp_path / "db.sqlite")
    with running(create_app(make_task("pickplace"), store)) as url:
        pid = start(page, url)
        page.click("#submit")
        assert "empty submission" in wait_for_message(page, "empty submission")
        answer = "Reach the block. <img src=x onerror=alert(1)> Then grasp it."
        page.fill("#answer", answer)
        submit(page)
        assert page.inner_text("#answer") == answer  # shown as text, not as markup
        assert page.locator("#answer img").count() == 0
    assert store.submission(pid)["answer"] == answer
