"""A headless browser that takes part: the docs' screenshots and the end-to-end test share it.

It drives Debian's ``chromium`` through Playwright (``pip install playwright``; Playwright's own
browser download is not needed, and is unreachable on some machines). The helpers click the map
where a person would: a cell's or point's position on the canvas comes from the canvas's
size on the page and the task's grid, so they test the page's own coordinate mapping.

    python -m srs_torchrl.collect.screenshots --out docs/collect

writes one PNG per page and state (consent, map with subgoals, a refused click, confirmation,
and a phone-sized view) for each domain, each from a fresh server and database.
"""
from __future__ import annotations

import argparse
import shutil
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

__all__ = [
    "BROWSER_ARGS", "PHONE", "browser_page", "click_cell", "click_point", "focus_map", "horizontal_overflow",
    "make_screenshots", "missing_browser", "start", "submit", "wait_for_message", "wait_for_subgoals",
]

#: A phone's viewport (CSS pixels): the pages must fit it without scrolling sideways.
PHONE = {"width": 390, "height": 844}

#: Chromium flags for a sandboxed, offline, headless run (no sandbox: CI runs as root).
BROWSER_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
                "--disable-sync", "--no-first-run"]


def chromium_executable() -> str | None:
    """The system's chromium, or None."""
    return shutil.which("chromium") or shutil.which("chromium-browser")


def missing_browser() -> str | None:
    """Why a browser run cannot happen here (the reason a test skips with), or None if it can.

    Examples:
        >>> reason = missing_browser()
        >>> reason is None or "not installed" in reason
        True
    """
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "playwright is not installed (pip install playwright)"
    if chromium_executable() is None:
        return "chromium is not installed (apt-get install chromium)"
    return None


@contextmanager
def browser_page(width: int = 1000, height: int = 640) -> Iterator:
    """A Playwright page in headless chromium; the browser closes on exit."""
    from playwright.sync_api import sync_playwright

    reason = missing_browser()
    if reason:
        raise RuntimeError(reason)
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium_executable(), args=BROWSER_ARGS)
        try:
            # A context of its own (not browser.new_page): a test can open a second tab in it.
            page = browser.new_context(viewport={"width": width, "height": height}).new_page()
            page.set_default_timeout(15_000)
            yield page
        finally:
            browser.close()


def _shot(page, shots: Path | None, name: str) -> None:
    if shots is not None:
        page.screenshot(path=str(Path(shots) / f"{name}.png"), full_page=True)


def start(page, base_url: str, shots: Path | None = None, prefix: str = "") -> str:
    """Opens the consent page, agrees, waits for the task page; returns the participant id."""
    page.goto(base_url)
    page.wait_for_selector("#start")
    _shot(page, shots, f"{prefix}1-consent")
    page.click("#start")
    page.wait_for_url("**/task/*")
    page.wait_for_selector("#map[data-ready='1'], #answer")
    return page.url.rstrip("/").rsplit("/", 1)[-1]


def _task(page) -> dict:
    return page.evaluate("JSON.parse(document.getElementById('task-data').textContent)")


def _canvas_position(page, fx: float, fy: float) -> dict:
    """A position on the canvas element, from fractions of its width and height (from the top left)."""
    box = page.locator("#map").bounding_box()
    return {"x": fx * box["width"], "y": fy * box["height"]}


def click_cell(page, row: int, col: int) -> None:
    """Clicks the centre of a four-rooms cell on the canvas."""
    data = _task(page)
    page.click("#map", position=_canvas_position(page, (col + 0.5) / data["cols"], (row + 0.5) / data["rows"]))


def click_point(page, x: float, y: float) -> None:
    """Clicks a pinball point (map coordinates, y up) on the canvas."""
    page.click("#map", position=_canvas_position(page, x, 1.0 - y))


def wait_for_subgoals(page, n: int) -> list[str]:
    """Waits until the page lists ``n`` subgoals; returns their descriptions."""
    # A function, not an expression string: the page's Content-Security-Policy forbids eval.
    page.wait_for_function("n => document.querySelectorAll('#subgoal-list li').length === n", arg=int(n))
    return page.locator("#subgoal-list li").all_inner_texts()


def wait_for_message(page, text: str) -> str:
    """Waits until the page's message contains ``text``; returns the message."""
    page.wait_for_function("t => document.getElementById('message').textContent.includes(t)", arg=text)
    return page.inner_text("#message")


def focus_map(page, limit: int = 20) -> None:
    """Presses Tab until the map has the keyboard focus (as a person without a mouse would)."""
    for _ in range(limit):
        page.keyboard.press("Tab")
        if page.evaluate("() => document.activeElement && document.activeElement.id") == "map":
            return
    raise AssertionError(f"the map did not get the focus after {limit} presses of Tab")


def horizontal_overflow(page) -> int:
    """How many CSS pixels the page is wider than its viewport (0: no sideways scrolling)."""
    return page.evaluate("() => document.documentElement.scrollWidth - document.documentElement.clientWidth")


def submit(page) -> str:
    """Presses Submit and waits for the confirmation page; returns its text."""
    page.click("#submit")
    page.wait_for_url("**/done/*")
    return page.inner_text("#confirmation")


def make_screenshots(out: str | Path) -> list[Path]:
    """Takes part once per domain, saving a PNG of every page; returns the files written."""
    from srs_torchrl.collect.app import create_app
    from srs_torchrl.collect.server import running
    from srs_torchrl.collect.store import SubmissionStore
    from srs_torchrl.collect.tasks import make_task

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp, browser_page() as page:
        def server(domain: str):
            store = SubmissionStore(Path(tmp) / f"{domain}.sqlite")
            return running(create_app(make_task(domain), store))

        with server("fourrooms") as url:
            start(page, url, out, "fourrooms-")
            page.click("#submit")
            wait_for_message(page, "empty submission")
            click_cell(page, 0, 6)
            wait_for_message(page, "is a wall")
            _shot(page, out, "fourrooms-2-refused")
            for r, c in ((6, 2), (10, 6)):  # the paper's most common answer: the two hallways on the way
                click_cell(page, r, c)
            wait_for_subgoals(page, 2)
            _shot(page, out, "fourrooms-3-map")
            submit(page)
            _shot(page, out, "fourrooms-4-done")
            page.set_viewport_size(PHONE)
            start(page, url)
            click_cell(page, 6, 2)
            wait_for_subgoals(page, 1)
            _shot(page, out, "fourrooms-5-phone")
            page.set_viewport_size({"width": 1000, "height": 640})

        with server("pinball") as url:
            start(page, url, out, "pinball-")
            click_point(page, 0.344, 0.75)
            wait_for_subgoals(page, 1)
            click_point(page, 0.75, 0.305)  # participant 11's second subgoal: its circle overlaps an obstacle
            wait_for_message(page, "overlaps an obstacle")
            _shot(page, out, "pinball-2-refused")
            click_point(page, 0.66, 0.305)  # the nearest place where the whole circle is free
            wait_for_subgoals(page, 2)
            _shot(page, out, "pinball-3-map")
            submit(page)
            _shot(page, out, "pinball-4-done")

        with server("pickplace") as url:
            start(page, url, out, "pickplace-")
            page.fill("#answer", "First, move your open hand right above the block.\nThen close your hand around "
                                 "the block so that you hold it.\nThen carry it to the red ball and keep it there.")
            _shot(page, out, "pickplace-2-answer")
            submit(page)
            _shot(page, out, "pickplace-3-done")
            page.set_viewport_size(PHONE)
            start(page, url)
            _shot(page, out, "pickplace-4-phone")
    names = ("fourrooms-1-consent", "fourrooms-2-refused", "fourrooms-3-map", "fourrooms-4-done", "fourrooms-5-phone",
             "pinball-1-consent", "pinball-2-refused", "pinball-3-map", "pinball-4-done", "pickplace-1-consent",
             "pickplace-2-answer", "pickplace-3-done", "pickplace-4-phone")
    return [out / f"{name}.png" for name in names]


def main(argv: Sequence[str] | None = None) -> list[Path]:
    """``python -m srs_torchrl.collect.screenshots --out docs/collect``."""
    p = argparse.ArgumentParser(prog="python -m srs_torchrl.collect.screenshots", description=__doc__.split("\n")[0])
    p.add_argument("--out", default="docs/collect", help="folder for the PNG files (default docs/collect)")
    a = p.parse_args(argv)
    reason = missing_browser()
    if reason:
        p.error(reason)
    written = make_screenshots(a.out)
    for path in written:
        print(path)
    return written


if __name__ == "__main__":
    main()
