"""The web app (FastAPI): routes for the three pages and the JSON API behind them.

Pages::

    GET  /                     consent and instructions
    POST /start                agree: a new random participant id, then a redirect to the task
    GET  /task/{participant}   the map (or the question)
    GET  /done/{participant}   the confirmation of what was stored

API (JSON in, JSON out; errors are ``{"detail": "<message>"}``, the text the page shows)::

    GET  /api/task                          the task's data (map, limits)
    POST /api/participants                  {"participant": id}                       201
    POST /api/check                         {"participant", "subgoals"} -> the subgoals as they would be stored
    POST /api/submissions                   {"participant", "subgoals" | "answer"}    201
    GET  /api/submissions/{participant}     that participant's own submission

A refused request stores nothing: 400 (the body is not UTF-8 JSON text, or holds a lone
surrogate), 403 (a foreign ``Host``, or a change requested from a foreign ``Origin``:
:mod:`~srs_torchrl.collect.hosts`), 404 (unknown participant), 409 (a second submission, or a
participant of another task), 413 (body over the size limit), 415 (not ``application/json``),
422 (a wall, an obstacle, outside the map, the start or the goal, a repeated subgoal, too many or
no subgoals, a wrong field). The responses carry a strict Content-Security-Policy and ``nosniff``.
"""
from __future__ import annotations

import json
from collections.abc import Sequence

from fastapi import FastAPI, HTTPException, Request
from fastapi.responses import HTMLResponse, RedirectResponse, Response
from starlette.concurrency import run_in_threadpool
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from srs_torchrl.collect.assets import SCRIPT, STYLE, scene_picture
from srs_torchrl.collect.hosts import LOOPBACK_HOSTS, HostGuard
from srs_torchrl.collect.jsonbody import read_json_object
from srs_torchrl.collect.pages import consent_page, done_page, error_page, task_page
from srs_torchrl.collect.store import AlreadySubmitted, SubmissionStore, UnknownParticipant
from srs_torchrl.collect.tasks import SubmissionError, Task, json_kind

__all__ = ["BodySizeLimit", "SecurityHeaders", "create_app"]

#: Default request body limit: a submission of 100 pinball points is under 5 kB.
MAX_BODY_BYTES = 64 * 1024

_SECURITY_HEADERS = {
    # Only this server's own script and style; no inline script (the task data is a JSON block).
    "content-security-policy": "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self'; "
                               "connect-src 'self'; form-action 'self'; frame-ancestors 'none'; base-uri 'none'",
    "x-content-type-options": "nosniff",
    # same-origin, not no-referrer: with no-referrer a browser sends "Origin: null" on the page's own
    # form POST, which the Origin check (hosts.py) must refuse; other sites still get no referrer.
    "referrer-policy": "same-origin",
    "cache-control": "no-store",
}


class _TooLarge(Exception):
    pass


class BodySizeLimit:
    """ASGI middleware: a request body over ``max_bytes`` gets 413 before the app sees it.

    The declared ``Content-Length`` is checked first; a body sent without one (chunked) is
    counted as it arrives, so an endless body is cut off at the limit, not read into memory.

    Examples:
        >>> import tempfile; from pathlib import Path
        >>> from fastapi.testclient import TestClient
        >>> from srs_torchrl.collect import SubmissionStore, make_task
        >>> app = create_app(make_task(), SubmissionStore(Path(tempfile.mkdtemp()) / "db.sqlite"), max_body_bytes=100)
        >>> client = TestClient(app, base_url="http://127.0.0.1:8000")
        >>> r = client.post("/api/check", content=b"x" * 101, headers={"content-type": "application/json"})
        >>> r.status_code, r.json()["detail"]
        (413, 'request body too large: 101 bytes, the limit is 100 bytes')
    """

    def __init__(self, app: ASGIApp, max_bytes: int):
        self.app, self.max_bytes = app, max_bytes

    async def _refuse(self, send: Send, size: str) -> None:
        body = json.dumps({"detail": f"request body too large: {size}, the limit is {self.max_bytes} bytes"}).encode()
        await send({"type": "http.response.start", "status": 413,
                    "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]})
        await send({"type": "http.response.body", "body": body})

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        length = dict(scope["headers"]).get(b"content-length")
        if length is not None:
            try:
                declared = int(length)
            except ValueError:
                declared = None
            if declared is not None and declared > self.max_bytes:
                return await self._refuse(send, f"{declared} bytes")
        seen, started = 0, False

        async def counted_receive() -> Message:
            nonlocal seen
            message = await receive()
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > self.max_bytes:
                    raise _TooLarge()
            return message

        async def tracked_send(message: Message) -> None:
            nonlocal started
            started = started or message["type"] == "http.response.start"
            await send(message)

        try:
            await self.app(scope, counted_receive, tracked_send)
        except _TooLarge:
            if not started:
                await self._refuse(send, f"more than {self.max_bytes} bytes")


class SecurityHeaders:
    """ASGI middleware: adds :data:`_SECURITY_HEADERS` to every response that does not set them.

    A plain ASGI middleware rather than ``@app.middleware("http")``: that one runs the app in a
    task group, which would wrap :class:`BodySizeLimit`'s signal in an exception group.
    """

    def __init__(self, app: ASGIApp):
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            return await self.app(scope, receive, send)

        async def with_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                present = {k.lower() for k, _ in message.get("headers", [])}
                extra = [(k.encode(), v.encode()) for k, v in _SECURITY_HEADERS.items() if k.encode() not in present]
                message = {**message, "headers": [*message.get("headers", []), *extra]}
            await send(message)

        await self.app(scope, receive, with_headers)


def _html(page: str, status: int = 200) -> HTMLResponse:
    return HTMLResponse(page, status_code=status)


def create_app(task: Task, store: SubmissionStore, max_body_bytes: int = MAX_BODY_BYTES,
               hosts: Sequence[str] = LOOPBACK_HOSTS, allowed_hosts: Sequence[str] = ()) -> FastAPI:
    """The app for one task and one database.

    Args:
        task: what participants are asked (:func:`~srs_torchrl.collect.tasks.make_task`).
        store: where submissions go.
        max_body_bytes: the largest request body accepted (413 above it).
        hosts: the ``Host`` names it answers (default this machine's loopback names;
            :func:`~srs_torchrl.collect.hosts.served_hosts` gives those of another address).
        allowed_hosts: more names (``--allow-host``: a reverse proxy's public name), also accepted
            as the host of a request's ``Origin``.

    Examples:
        >>> import tempfile; from pathlib import Path
        >>> from fastapi.testclient import TestClient
        >>> from srs_torchrl.collect import SubmissionStore, make_task
        >>> store = SubmissionStore(Path(tempfile.mkdtemp()) / "db.sqlite")
        >>> client = TestClient(create_app(make_task("fourrooms"), store), base_url="http://127.0.0.1:8000")
        >>> pid = client.post("/api/participants").json()["participant"]
        >>> r = client.post("/api/submissions", json={"participant": pid, "subgoals": [{"row": 0, "col": 0}]})
        >>> r.status_code, r.json()["detail"]
        (422, 'subgoal 1: cell (row 0, col 0) is a wall: choose a free (white) cell')
        >>> client.post("/api/submissions", json={"participant": pid, "subgoals": [{"row": 6, "col": 2}]}).status_code
        201
    """
    app = FastAPI(title="srs_torchrl subgoal collection", docs_url=None, redoc_url=None, openapi_url=None)

    # The last added runs first: the headers go on every answer, a foreign request gets nothing
    # else, and a body over the limit is refused before anything reads it.
    app.add_middleware(BodySizeLimit, max_bytes=max_body_bytes)
    app.add_middleware(HostGuard, hosts=hosts, allowed=allowed_hosts)
    app.add_middleware(SecurityHeaders)

    # -- helpers ---------------------------------------------------------------------------------
    def known(participant: str) -> dict:
        """The participant's row; 404 if unknown, 409 if they started another task."""
        # An id is 32 hex digits: anything else (too long, not ASCII) is no one's, unasked.
        row = store.participant(participant) if len(participant) <= 64 and participant.isascii() else None
        if row is None:
            raise HTTPException(404, "unknown participant: open the start page to get a new link")
        if (row["domain"], row["map_digest"]) != (task.domain, task.digest):
            raise HTTPException(409, f"this participant started another task ({row['domain']}, map {row['map']}), "
                                     f"not the one this server asks ({task.domain}, map {task.name})")
        return row

    async def json_object(request: Request) -> dict:
        ctype = request.headers.get("content-type", "").split(";")[0].strip().lower()
        if ctype != "application/json":
            raise HTTPException(415, f"expected a JSON body (content-type application/json), got {ctype or 'none'!r}")
        try:
            return read_json_object(await request.body())
        except SubmissionError as e:
            raise HTTPException(e.status, str(e)) from None

    def participant_of(payload: dict) -> dict:
        if "participant" not in payload:
            raise HTTPException(422, "missing field 'participant': expected the participant id (text) from the "
                                     "start page")
        pid = payload["participant"]
        if not isinstance(pid, str):
            raise HTTPException(422, f"'participant' must be the participant id (text) from the start page, got "
                                     f"{json_kind(pid)}")
        return known(pid)

    def parse(payload: dict, final: bool) -> tuple[list[dict], str | None]:
        try:
            return task.parse(payload, final=final)
        except SubmissionError as e:
            raise HTTPException(e.status, str(e)) from None

    def public(sub: dict) -> dict:
        return {"submission": sub["id"], "participant": sub["participant_id"], "submitted_at": sub["submitted_at"],
                "domain": sub["domain"], "map": sub["map"], "subgoals": sub["subgoals"], "answer": sub["answer"]}

    # -- pages -----------------------------------------------------------------------------------
    @app.get("/", response_class=HTMLResponse)
    def consent():
        return _html(consent_page(task))

    @app.post("/start")
    def start():
        pid = store.add_participant(task.domain, task.name, task.digest)
        return RedirectResponse(f"/task/{pid}", status_code=303)

    @app.get("/task/{participant}", response_class=HTMLResponse)
    def task_view(participant: str):
        try:
            known(participant)
        except HTTPException as e:
            return _html(error_page("This link does not work", e.detail), e.status_code)
        if store.submission(participant) is not None:
            return RedirectResponse(f"/done/{participant}", status_code=303)
        return _html(task_page(task, participant))

    @app.get("/done/{participant}", response_class=HTMLResponse)
    def done(participant: str):
        try:
            known(participant)
        except HTTPException as e:
            return _html(error_page("This link does not work", e.detail), e.status_code)
        sub = store.submission(participant)
        if sub is None:
            return _html(error_page("Nothing submitted yet", "this participant has not submitted: go back to the "
                                                            "map and press Submit"), 404)
        return _html(done_page(task, sub))

    @app.get("/static/collect.js")
    def script():
        return Response(SCRIPT, media_type="text/javascript")

    @app.get("/static/collect.css")
    def style():
        return Response(STYLE, media_type="text/css")

    @app.get("/static/pickplace-scene.png")
    def scene():
        return Response(scene_picture(), media_type="image/png")

    # -- API -------------------------------------------------------------------------------------
    @app.get("/api/task")
    def api_task():
        return task.page_data()

    @app.post("/api/participants", status_code=201)
    def api_participant():
        return {"participant": store.add_participant(task.domain, task.name, task.digest)}

    def check(payload: dict) -> dict:
        participant_of(payload)
        subgoals, answer = parse(payload, final=False)
        return {"subgoals": subgoals, "answer": answer}

    def submit(payload: dict) -> dict:
        row = participant_of(payload)
        subgoals, answer = parse(payload, final=True)
        try:
            store.add_submission(row["id"], subgoals, answer)
        except AlreadySubmitted:
            raise HTTPException(409, "already submitted: each participant submits once (your first submission "
                                     "is kept)") from None
        except UnknownParticipant as e:
            raise HTTPException(404, str(e)) from None
        return public(store.submission(row["id"]))

    # The body is read on the event loop; the database work runs on the thread pool, as it does
    # for the plain (sync) routes, so a writer waiting for SQLite's lock never blocks the loop.
    @app.post("/api/check")
    async def api_check(request: Request):
        return await run_in_threadpool(check, await json_object(request))

    @app.post("/api/submissions", status_code=201)
    async def api_submit(request: Request):
        return await run_in_threadpool(submit, await json_object(request))

    @app.get("/api/submissions/{participant}")
    def api_submission(participant: str):
        known(participant)
        sub = store.submission(participant)
        if sub is None:
            raise HTTPException(404, "this participant has not submitted")
        return public(sub)

    return app
