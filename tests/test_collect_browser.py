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
    PHONE, browser_page, click_cell, click_point, focus_map, horizontal_overflow, start, submit, wait_for_message,
    wait_for_subgoals,
)
from srs_torchrl.collect.server import running  # noqa: E402


DOOR_6_2, DOOR_10_6 = "row 7 of 13, column 3 of 13 (a doorway)", "row 11 of 13, column 7 of 13 (a doorway)"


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
        assert wait_for_subgoals(page, 3) == [DOOR_6_2, DOOR_10_6, "row 4 of 13, column 7 of 13 (a doorway)"]
        page.click("#undo")
        assert wait_for_subgoals(page, 2) == [DOOR_6_2, DOOR_10_6]
        assert "Your 2 subgoals were saved" in submit(page)
        assert page.locator("#saved li").all_inner_texts() == [DOOR_6_2, DOOR_10_6]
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
        assert wait_for_subgoals(page, 1) == [DOOR_6_2]  # the refused click placed nothing
        page.click("#clear")
        wait_for_subgoals(page, 0)
    assert store.submissions() == []

    with running(create_app(make_task("pinball"), store)) as url:
        pid = start(page, url)
        click_point(page, 0.55, 0.85)  # inside the simple map's top obstacle
        assert "inside an obstacle" in wait_for_message(page, "inside an obstacle")
        click_point(page, 0.344, 0.75)
        (shown,) = wait_for_subgoals(page, 1)
        assert shown.startswith("point 34% from the left, 7") and shown.endswith("% from the bottom")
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


# -- issue 26: what a participant sees -----------------------------------------------------------
def test_confirmation_shows_the_map_with_the_numbered_subgoals(page, tmp_path):
    store = SubmissionStore(tmp_path / "db.sqlite")
    with running(create_app(make_task("fourrooms", min_subgoals=2, max_subgoals=2), store)) as url:
        pid = start(page, url)
        assert "(exactly 2)" in page.inner_text(".hint")  # not "(2 to 2)"
        click_cell(page, 1, 1)  # the start
        assert "is the start (S)" in wait_for_message(page, "is the start")
        for row, col in ((10, 6), (10, 6)):
            click_cell(page, row, col)
        assert "is subgoal 1 already" in wait_for_message(page, "already")
        click_cell(page, 6, 2)
        wait_for_subgoals(page, 2)
        submit(page)
        marks = page.locator("#saved-map g.subgoal")
        assert marks.count() == 2 and page.locator("#saved-map").is_visible()
        assert [marks.nth(k).get_attribute("data-where") for k in range(2)] == ["10,6", "6,2"]
        assert [marks.nth(k).locator("text").text_content() for k in range(2)] == ["1", "2"]
        assert page.locator("#saved li").all_inner_texts() == [DOOR_10_6, DOOR_6_2]
    assert [(g["row"], g["col"]) for g in store.submission(pid)["subgoals"]] == [(10, 6), (6, 2)]


def test_a_circle_over_an_obstacle_is_drawn_red_and_refused(page, tmp_path):
    store = SubmissionStore(tmp_path / "db.sqlite")
    with running(create_app(make_task("pinball"), store)) as url:
        pid = start(page, url)
        click_point(page, 0.75, 0.305)  # the centre is free, the circle reaches into an obstacle
        assert "its circle (radius 0.04) overlaps an obstacle" in wait_for_message(page, "overlaps")
        assert page.locator("#message").get_attribute("class") == "error"
        assert page.get_attribute("#map", "data-refused") and page.get_attribute("#map", "data-count") == "0"
        # The refused circle is red on the canvas: a pixel inside it, beside the centre's mark.
        r, g, b = page.evaluate("""() => {
            const c = document.getElementById("map");
            const x = Math.round(0.75 * c.width + 0.025 * c.width), y = Math.round((1 - 0.305) * c.height);
            return Array.from(c.getContext("2d").getImageData(x, y, 1, 1).data.slice(0, 3));
        }""")
        assert r > 200 and g < 190 and b < 190 and r - g > 50, (r, g, b)
        click_point(page, 0.66, 0.305)
        wait_for_subgoals(page, 1)
        assert page.get_attribute("#map", "data-refused") == ""
        submit(page)
        assert page.locator("#saved-map g.subgoal").count() == 1
    (g,) = store.submission(pid)["subgoals"]
    assert abs(g["x"] - 0.66) < 2e-3 and abs(g["y"] - 0.305) < 2e-3


def test_subgoals_can_be_placed_with_the_keyboard_only(page, tmp_path):
    store = SubmissionStore(tmp_path / "db.sqlite")
    with running(create_app(make_task("fourrooms"), store)) as url:
        page.goto(url)
        page.wait_for_selector("#start")
        page.focus("#start")
        page.keyboard.press("Enter")  # the consent form's button
        page.wait_for_selector("#map[data-ready='1']")
        pid = page.url.rstrip("/").rsplit("/", 1)[-1]
        focus_map(page)
        assert "Cursor: row 2 of 13, column 2 of 13" in page.inner_text("#cursor")  # starts on S
        for key in ["ArrowDown"] * 5 + ["ArrowRight"]:  # (1, 1) -> (6, 2)
            page.keyboard.press(key)
        page.keyboard.press("Enter")
        assert wait_for_subgoals(page, 1) == [DOOR_6_2]
        for key in ["ArrowDown"] * 4 + ["ArrowRight"] * 4:  # -> (10, 6)
            page.keyboard.press(key)
        page.keyboard.press("Enter")
        assert wait_for_subgoals(page, 2) == [DOOR_6_2, DOOR_10_6]
        page.focus("#submit")
        page.keyboard.press("Enter")
        page.wait_for_url("**/done/*")
    assert [g["state"] for g in store.submission(pid)["subgoals"]] == [51, 88]

    with running(create_app(make_task("pinball"), SubmissionStore(tmp_path / "pinball.sqlite"))) as url:
        start(page, url)
        focus_map(page)
        for key in ["Shift+ArrowDown"] * 3 + ["Shift+ArrowRight"]:  # (0.2, 0.9) -> (0.25, 0.75)
            page.keyboard.press(key)
        page.keyboard.press("Enter")
        assert wait_for_subgoals(page, 1) == ["point 25% from the left, 75% from the bottom"]


@pytest.mark.parametrize("domain", ["fourrooms", "pinball", "pickplace"])
def test_pages_fit_a_phone_without_sideways_scrolling(page, domain, tmp_path):
    store = SubmissionStore(tmp_path / "db.sqlite")
    phone, size = page, page.viewport_size
    phone.set_viewport_size(PHONE)
    with running(create_app(make_task(domain), store)) as url:
        phone.goto(url)
        assert horizontal_overflow(phone) == 0
        start(phone, url)
        assert horizontal_overflow(phone) == 0, "task page"
        if domain == "pickplace":
            assert phone.locator("#scene img").evaluate("img => img.complete && img.naturalWidth") == 640
            phone.fill("#answer", "Reach the block.\nThen grasp it.")
        else:
            box = phone.locator("#map").bounding_box()
            assert box["x"] >= 0 and box["x"] + box["width"] <= PHONE["width"]
            (click_cell(phone, 6, 2) if domain == "fourrooms" else click_point(phone, 0.344, 0.75))
            wait_for_subgoals(phone, 1)
        submit(phone)
        assert horizontal_overflow(phone) == 0, "confirmation page"
        if domain == "pickplace":
            assert phone.inner_text("#answer") == "Reach the block.\nThen grasp it."  # line breaks kept
    phone.set_viewport_size(size)
    assert len(store.submissions()) == 1


def test_a_second_tab_after_a_submission_and_a_server_that_is_down(page, tmp_path):
    store = SubmissionStore(tmp_path / "db.sqlite")
    with running(create_app(make_task("fourrooms"), store)) as url:
        pid = start(page, url)
        click_cell(page, 6, 2)
        wait_for_subgoals(page, 1)
        other = page.context.new_page()  # the same participant's link in a second tab
        try:
            other.goto(page.url)
            other.wait_for_selector("#map[data-ready='1']")
            submit(page)
            click_cell(other, 10, 6)
            wait_for_subgoals(other, 1)
            other.click("#submit")
            assert "already submitted" in wait_for_message(other, "already submitted")
            assert other.locator("#submit").is_disabled() and other.locator("#message a").get_attribute("href") == (
                f"/done/{pid}")
        finally:
            other.close()
        page.goto(url)
        start(page, url)
    click_cell(page, 6, 2)  # the server has stopped
    message = wait_for_message(page, "cannot be reached")
    assert "TypeError" not in message and "Nothing is lost" in message
    assert [len(s["subgoals"]) for s in store.submissions()] == [1]
