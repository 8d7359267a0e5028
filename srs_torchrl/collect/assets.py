"""The pages' script and style sheet, served as ``/static/collect.js`` and ``/static/collect.css``.

They live in this module rather than as ``.js``/``.css`` files so that any install of the package
(an editable one or a wheel) carries them without package-data rules. The script draws the map
from the task's JSON (the env's own grid or polygons), keeps the ordered list of subgoals, asks
``POST /api/check`` about every click (the server's rule decides, and its message is the one
shown), and submits with ``POST /api/submissions``. Clicks are queued, so fast clicks are
checked one after the other, in order.
"""
from __future__ import annotations

__all__ = ["SCRIPT", "STYLE", "scene_picture"]


def scene_picture() -> bytes:
    """The pick-and-place picture (``static/pickplace-scene.png``, made by :mod:`~srs_torchrl.collect.scene`)."""
    import importlib.resources

    return (importlib.resources.files("srs_torchrl.collect") / "static" / "pickplace-scene.png").read_bytes()

SCRIPT = r"""
"use strict";
(function () {
  const data = JSON.parse(document.getElementById("task-data").textContent);
  const message = document.getElementById("message");
  const submitButton = document.getElementById("submit");
  let subgoals = [];     // what the server accepted, in order
  let refused = null;    // the last refused click: drawn red until the next action
  let queue = Promise.resolve();
  let submitting = false;
  let finished = false;  // submitted already (here or in another tab): nothing more to do

  function say(text, kind, link) {
    message.textContent = text || "";
    message.className = kind || "";
    if (link) {
      const a = document.createElement("a");
      a.href = link.href; a.textContent = link.text;
      message.append(" ", a);
    }
  }

  async function post(url, body) {
    let response;
    try {
      response = await fetch(url, {
        method: "POST",
        headers: {"Content-Type": "application/json"},
        body: JSON.stringify(body),
      });
    } catch (err) {
      return {ok: false, status: 0, body: {detail: "The server cannot be reached: check your connection, or ask " +
        "the person running the study. Nothing is lost: your work is still on this page, try again in a moment."}};
    }
    let parsed = {};
    try { parsed = await response.json(); } catch (err) {
      parsed = {detail: "The server gave an unexpected answer (status " + response.status + "): try again."};
    }
    return {ok: response.ok, status: response.status, body: parsed};
  }

  // After a refused submission: a 409 means this participant has submitted (another tab, a
  // double click), a 404 that the link is not known. Both are final: lock the page.
  function afterRefusedSubmit(r, controls) {
    if (r.status === 409 && String(r.body.detail).startsWith("already submitted")) {
      finished = true;
      say(r.body.detail, "error", {href: "/done/" + data.participant, text: "See what was saved."});
    } else if (r.status === 404) {
      finished = true;
      say(r.body.detail, "error", {href: "/", text: "Start again."});
    } else {
      say(r.body.detail, "error");
    }
    submitting = false;
    submitButton.disabled = finished;
    if (finished) controls.forEach((c) => { c.disabled = true; });
  }

  // -- pick-and-place: a text answer ---------------------------------------------------------
  if (data.domain === "pickplace") {
    const answer = document.getElementById("answer");
    const chars = document.getElementById("chars");
    answer.addEventListener("input", () => { chars.textContent = answer.value.length; });
    submitButton.addEventListener("click", async () => {
      if (submitting || finished) return;
      submitting = true; submitButton.disabled = true;
      const r = await post("/api/submissions", {participant: data.participant, answer: answer.value});
      if (r.ok) { window.location.href = "/done/" + data.participant; return; }
      afterRefusedSubmit(r, [answer]);
    });
    return;
  }

  // -- maps: four-rooms cells or pinball points ----------------------------------------------
  const canvas = document.getElementById("map");
  const ctx = canvas.getContext("2d");
  const list = document.getElementById("subgoal-list");
  const emptyList = document.getElementById("empty-list");
  const cursorText = document.getElementById("cursor");
  const undoButton = document.getElementById("undo");
  const clearButton = document.getElementById("clear");
  const W = canvas.width, H = canvas.height;
  const grid = data.domain === "fourrooms";
  const cell = grid ? Math.min(W / data.cols, H / data.rows) : 0;
  if (grid) { canvas.width = Math.round(cell * data.cols); canvas.height = Math.round(cell * data.rows); }
  let cursor = null;     // the keyboard's position: {row, col} or {x, y}
  let hover = null;      // the pointer's position (pinball: where the next circle would go)

  // Map coordinates <-> canvas pixels (pinball's y points up, the canvas's down).
  const px = (x) => x * canvas.width;
  const py = (y) => (1 - y) * canvas.height;

  function circle(cx, cy, r, fill, stroke, dashed) {
    ctx.beginPath(); ctx.arc(cx, cy, r, 0, 2 * Math.PI);
    if (fill) { ctx.fillStyle = fill; ctx.fill(); }
    ctx.setLineDash(dashed ? [5, 4] : []);
    ctx.lineWidth = 2; ctx.strokeStyle = stroke; ctx.stroke();
    ctx.setLineDash([]);
  }

  function label(text, cx, cy, color) {
    ctx.fillStyle = color || "#000";
    ctx.font = "bold " + Math.max(12, Math.round(cell * 0.5 || 14)) + "px sans-serif";
    ctx.textAlign = "center"; ctx.textBaseline = "middle";
    ctx.fillText(text, cx, cy);
  }

  function marker(cx, cy, r, text) {
    circle(cx, cy, r, "rgba(34, 139, 34, 0.45)", "#1b6e1b");
    label(text, cx, cy);
  }

  function drawGrid() {
    for (let r = 0; r < data.rows; r++) {
      for (let c = 0; c < data.cols; c++) {
        ctx.fillStyle = data.free[r][c] ? "#ffffff" : "#333333";
        ctx.fillRect(c * cell, r * cell, cell, cell);
        ctx.strokeStyle = "#cccccc"; ctx.lineWidth = 1;
        ctx.strokeRect(c * cell + 0.5, r * cell + 0.5, cell - 1, cell - 1);
      }
    }
    const box = (rc, color, text) => {
      ctx.fillStyle = color; ctx.fillRect(rc[1] * cell + 2, rc[0] * cell + 2, cell - 4, cell - 4);
      ctx.fillStyle = "#fff"; ctx.font = "bold " + Math.round(cell * 0.45) + "px sans-serif";
      ctx.textAlign = "center"; ctx.textBaseline = "middle";
      ctx.fillText(text, (rc[1] + 0.5) * cell, (rc[0] + 0.5) * cell);
    };
    box(data.start, "#d62728", "S");
    box(data.goal, "#1f4e9c", "G");
    subgoals.forEach((g, k) => marker((g.col + 0.5) * cell, (g.row + 0.5) * cell, cell * 0.4, String(k + 1)));
    if (refused) {
      ctx.lineWidth = 3; ctx.strokeStyle = "#d00000";
      ctx.strokeRect(refused.col * cell + 2, refused.row * cell + 2, cell - 4, cell - 4);
      label("\u00d7", (refused.col + 0.5) * cell, (refused.row + 0.5) * cell, "#d00000");
    }
    if (cursor) {
      ctx.setLineDash([4, 3]); ctx.lineWidth = 3; ctx.strokeStyle = "#7a3db8";
      ctx.strokeRect(cursor.col * cell + 1.5, cursor.row * cell + 1.5, cell - 3, cell - 3);
      ctx.setLineDash([]);
    }
  }

  function drawPinball() {
    ctx.fillStyle = "#ffffff"; ctx.fillRect(0, 0, canvas.width, canvas.height);
    data.polygons.forEach((poly, i) => {
      ctx.beginPath();
      poly.forEach((p, j) => (j ? ctx.lineTo(px(p[0]), py(p[1])) : ctx.moveTo(px(p[0]), py(p[1]))));
      ctx.closePath();
      ctx.fillStyle = data.walls[i] ? "#595959" : "#b3b3b3"; ctx.fill();
      ctx.strokeStyle = "#333333"; ctx.lineWidth = 1; ctx.stroke();
    });
    const r = data.radius * canvas.width;
    subgoals.forEach((g, k) => marker(px(g.x), py(g.y), g.radius * canvas.width, String(k + 1)));
    if (refused) {
      circle(px(refused.x), py(refused.y), r, "rgba(208, 0, 0, 0.35)", "#d00000");
      label("\u00d7", px(refused.x), py(refused.y), "#d00000");
    }
    const preview = cursor || hover;
    if (preview) circle(px(preview.x), py(preview.y), r, null, cursor ? "#7a3db8" : "#555555", true);
    // The target and the start on top: no circle hides them.
    circle(px(data.target[0]), py(data.target[1]), data.target_radius * canvas.width, "rgba(31, 78, 156, 0.35)",
           "#1f4e9c");
    ctx.strokeStyle = "#d62728"; ctx.lineWidth = 3;
    data.start.forEach((s) => {
      const x = px(s[0]), y = py(s[1]), d = 7;
      ctx.beginPath();
      ctx.moveTo(x - d, y - d); ctx.lineTo(x + d, y + d); ctx.moveTo(x - d, y + d); ctx.lineTo(x + d, y - d);
      ctx.stroke();
    });
  }

  function isWall(r, c) { return r < 0 || c < 0 || r >= data.rows || c >= data.cols || !data.free[r][c]; }

  // The same words as pages.describe on the server (rows and columns counted from 1).
  function describe(g) {
    if (grid) {
      const door = (isWall(g.row, g.col - 1) && isWall(g.row, g.col + 1)) ||
                   (isWall(g.row - 1, g.col) && isWall(g.row + 1, g.col));
      return "row " + (g.row + 1) + " of " + data.rows + ", column " + (g.col + 1) + " of " + data.cols +
             (door ? " (a doorway)" : "");
    }
    return "point " + Math.round(g.x * 100) + "% from the left, " + Math.round(g.y * 100) + "% from the bottom";
  }

  function render() {
    if (grid) drawGrid(); else drawPinball();
    list.replaceChildren(...subgoals.map((g) => {
      const li = document.createElement("li");
      li.textContent = describe(g);  // text, never markup
      return li;
    }));
    emptyList.hidden = subgoals.length > 0;
    undoButton.disabled = finished || subgoals.length === 0;
    clearButton.disabled = finished || subgoals.length === 0;
    canvas.dataset.refused = refused ? (grid ? refused.row + "," + refused.col : refused.x + "," + refused.y) : "";
    canvas.dataset.count = String(subgoals.length);
  }

  function strip(g) { return grid ? {row: g.row, col: g.col} : {x: g.x, y: g.y}; }

  async function place(point) {
    if (finished) return;
    const candidate = subgoals.map(strip).concat([point]);
    const r = await post("/api/check", {participant: data.participant, subgoals: candidate});
    if (r.ok) {
      subgoals = r.body.subgoals;
      refused = null;
      say("Subgoal " + subgoals.length + " placed: " + describe(subgoals[subgoals.length - 1]) + ".", "ok");
    } else {
      refused = r.status === 422 ? point : null;  // a refused place is drawn red, with the reason below
      say(r.body.detail, "error");
    }
    render();
  }

  canvas.addEventListener("click", (event) => {
    const rect = canvas.getBoundingClientRect();
    const cx = (event.clientX - rect.left) * canvas.width / rect.width;
    const cy = (event.clientY - rect.top) * canvas.height / rect.height;
    const point = grid ? {row: Math.floor(cy / cell), col: Math.floor(cx / cell)}
                       : {x: cx / canvas.width, y: 1 - cy / canvas.height};
    queue = queue.then(() => place(point));
  });
  if (!grid) {
    canvas.addEventListener("mousemove", (event) => {
      const rect = canvas.getBoundingClientRect();
      hover = {x: (event.clientX - rect.left) / rect.width, y: 1 - (event.clientY - rect.top) / rect.height};
      render();
    });
    canvas.addEventListener("mouseleave", () => { hover = null; render(); });
  }

  // Keyboard: the arrow keys move a dashed cursor (a cell, or a circle in steps of 0.01; with
  // Shift, 0.05), Enter or Space places a subgoal there.
  function showCursor() {
    cursorText.textContent = "Cursor: " + describe(cursor) + ". Press Enter to place a subgoal there.";
    render();
  }
  function showCursorAtStart() {
    cursor = grid ? {row: data.start[0], col: data.start[1]} : {x: data.start[0][0], y: data.start[0][1]};
    showCursor();
  }
  canvas.addEventListener("focus", () => {
    if (!canvas.matches(":focus-visible")) return;  // focused by a click: the pointer places, no cursor
    if (!cursor) cursor = grid ? {row: data.start[0], col: data.start[1]} : {x: data.start[0][0], y: data.start[0][1]};
    showCursor();
  });
  canvas.addEventListener("blur", () => { cursor = null; cursorText.textContent = ""; render(); });
  canvas.addEventListener("keydown", (event) => {
    const moves = {ArrowUp: [-1, 0], ArrowDown: [1, 0], ArrowLeft: [0, -1], ArrowRight: [0, 1]};
    if (!cursor && (event.key in moves || event.key === "Enter")) showCursorAtStart();
    if (!cursor) return;
    if (event.key in moves) {
      const [dr, dc] = moves[event.key];
      if (grid) {
        cursor = {row: Math.min(data.rows - 1, Math.max(0, cursor.row + dr)),
                  col: Math.min(data.cols - 1, Math.max(0, cursor.col + dc))};
      } else {
        const step = event.shiftKey ? 0.05 : 0.01;
        const clamp = (v) => Math.round(Math.min(1, Math.max(0, v)) * 1000) / 1000;
        cursor = {x: clamp(cursor.x + dc * step), y: clamp(cursor.y - dr * step)};
      }
      event.preventDefault();
      showCursor();
    } else if (event.key === "Enter" || event.key === " ") {
      event.preventDefault();
      const point = grid ? {row: cursor.row, col: cursor.col} : {x: cursor.x, y: cursor.y};
      queue = queue.then(() => place(point));
    }
  });

  undoButton.addEventListener("click", () => {
    queue = queue.then(() => { subgoals.pop(); refused = null; say("Last subgoal removed.", "ok"); render(); });
  });
  clearButton.addEventListener("click", () => {
    queue = queue.then(() => { subgoals = []; refused = null; say("All subgoals removed.", "ok"); render(); });
  });
  submitButton.addEventListener("click", () => {
    queue = queue.then(async () => {
      if (submitting || finished) return;
      submitting = true; submitButton.disabled = true;
      const r = await post("/api/submissions", {participant: data.participant, subgoals: subgoals.map(strip)});
      if (r.ok) { window.location.href = "/done/" + data.participant; return; }
      afterRefusedSubmit(r, [undoButton, clearButton]);
      render();
    });
  });
  render();
  canvas.dataset.ready = "1";  // for tests and screenshots: the map is drawn
})();
"""

STYLE = r"""
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 0; background: #f6f6f4; color: #1a1a1a; }
main { max-width: 60rem; margin: 0 auto; padding: 1.5rem 1.25rem 3rem; }
h1 { font-size: 1.6rem; margin: 0 0 1rem; }
h2 { font-size: 1.1rem; margin: 0 0 0.5rem; }
p { line-height: 1.5; max-width: 46rem; }
.privacy { background: #eef3ea; border-left: 4px solid #5b8c3a; padding: 0.6rem 0.9rem; }
.hint, .muted, .counter { color: #555; }
.work { display: flex; gap: 1.5rem; flex-wrap: wrap; align-items: flex-start; }
canvas { border: 1px solid #999; background: #fff; cursor: crosshair; max-width: 100%; height: auto; }
.side { min-width: 14rem; }
ol { padding-left: 1.4rem; }
.buttons { display: flex; gap: 0.5rem; }
button { font-size: 1rem; padding: 0.45rem 1rem; border-radius: 4px; border: 1px solid #777; background: #fff; cursor: pointer; }
button:disabled { opacity: 0.5; cursor: default; }
button.primary, form button { background: #1f4e9c; color: #fff; border-color: #1f4e9c; margin-top: 0.5rem; }
#message { min-height: 1.5em; font-weight: 600; }
#message.error, .error { color: #b00020; }
#message.ok { color: #1b6e1b; }
textarea { width: 100%; max-width: 46rem; font: inherit; padding: 0.5rem; box-sizing: border-box; }
label.question { display: block; font-weight: 600; margin: 1rem 0 0.5rem; }
blockquote { background: #fff; border-left: 4px solid #1f4e9c; margin: 1rem 0; padding: 0.25rem 1rem; }
blockquote.answer { white-space: pre-wrap; overflow-wrap: anywhere; padding: 0.75rem 1rem; max-width: 46rem; }
canvas:focus-visible { outline: 3px solid #7a3db8; outline-offset: 2px; }
svg#saved-map { border: 1px solid #999; background: #fff; max-width: 100%; height: auto; }
figure#scene { margin: 0 0 1rem; }
figure#scene img { max-width: 100%; height: auto; border: 1px solid #999; display: block; }
#message a { margin-left: 0.25rem; }
@media (max-width: 40rem) {
  main { padding: 1rem 0.75rem 2rem; }
  .work { gap: 1rem; }
  .side { min-width: 0; width: 100%; }
  canvas { width: 100%; height: auto; }
}
"""
