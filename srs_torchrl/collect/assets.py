"""The pages' script and style sheet, served as ``/static/collect.js`` and ``/static/collect.css``.

They live in this module rather than as ``.js``/``.css`` files so that any install of the package
(an editable one or a wheel) carries them without package-data rules. The script draws the map
from the task's JSON (the env's own grid or polygons), keeps the ordered list of subgoals, asks
``POST /api/check`` about every click (the server's rule decides, and its message is the one
shown), and submits with ``POST /api/submissions``. Clicks are queued, so fast clicks are
checked one after the other, in order.
"""
from __future__ import annotations

__all__ = ["SCRIPT", "STYLE"]

SCRIPT = r"""
"use strict";
(function () {
  const data = JSON.parse(document.getElementById("task-data").textContent);
  const message = document.getElementById("message");
  const submitButton = document.getElementById("submit");
  let subgoals = [];     // what the server accepted, in order
  let queue = Promise.resolve();
  let submitting = false;

  function say(text, kind) {
    message.textContent = text || "";
    message.className = kind || "";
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
      return {ok: false, status: 0, body: {detail: "The server cannot be reached: " + err}};
    }
    let parsed = {};
    try { parsed = await response.json(); } catch (err) { parsed = {detail: "Unexpected answer from the server."}; }
    return {ok: response.ok, status: response.status, body: parsed};
  }

  // -- pick-and-place: a text answer ---------------------------------------------------------
  if (data.domain === "pickplace") {
    const answer = document.getElementById("answer");
    const chars = document.getElementById("chars");
    answer.addEventListener("input", () => { chars.textContent = answer.value.length; });
    submitButton.addEventListener("click", async () => {
      if (submitting) return;
      submitting = true; submitButton.disabled = true;
      const r = await post("/api/submissions", {participant: data.participant, answer: answer.value});
      if (r.ok) { window.location.href = "/done/" + data.participant; return; }
      say(r.body.detail, "error");
      submitting = false; submitButton.disabled = false;
    });
    return;
  }

  // -- maps: four-rooms cells or pinball points ----------------------------------------------
  const canvas = document.getElementById("map");
  const ctx = canvas.getContext("2d");
  const list = document.getElementById("subgoal-list");
  const emptyList = document.getElementById("empty-list");
  const W = canvas.width, H = canvas.height;
  const grid = data.domain === "fourrooms";
  const cell = grid ? Math.min(W / data.cols, H / data.rows) : 0;
  if (grid) { canvas.width = Math.round(cell * data.cols); canvas.height = Math.round(cell * data.rows); }

  // Map coordinates <-> canvas pixels (pinball's y points up, the canvas's down).
  const px = (x) => x * canvas.width;
  const py = (y) => (1 - y) * canvas.height;

  function marker(cx, cy, r, label) {
    ctx.beginPath(); ctx.arc(cx, cy, r, 0, 2 * Math.PI);
    ctx.fillStyle = "rgba(34, 139, 34, 0.45)"; ctx.fill();
    ctx.lineWidth = 2; ctx.strokeStyle = "#1b6e1b"; ctx.stroke();
    ctx.fillStyle = "#000"; ctx.font = "bold " + Math.max(12, Math.round(cell * 0.5 || 14)) + "px sans-serif";
    ctx.textAlign = "center"; ctx.textBaseline = "middle";
    ctx.fillText(label, cx, cy);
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
    const box = (rc, color, label) => {
      ctx.fillStyle = color; ctx.fillRect(rc[1] * cell + 2, rc[0] * cell + 2, cell - 4, cell - 4);
      ctx.fillStyle = "#fff"; ctx.font = "bold " + Math.round(cell * 0.45) + "px sans-serif";
      ctx.textAlign = "center"; ctx.textBaseline = "middle";
      ctx.fillText(label, (rc[1] + 0.5) * cell, (rc[0] + 0.5) * cell);
    };
    box(data.start, "#d62728", "S");
    box(data.goal, "#1f4e9c", "G");
    subgoals.forEach((g, k) => marker((g.col + 0.5) * cell, (g.row + 0.5) * cell, cell * 0.4, String(k + 1)));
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
    ctx.beginPath(); ctx.arc(px(data.target[0]), py(data.target[1]), data.target_radius * canvas.width, 0, 2 * Math.PI);
    ctx.fillStyle = "rgba(31, 78, 156, 0.35)"; ctx.fill(); ctx.lineWidth = 2; ctx.strokeStyle = "#1f4e9c"; ctx.stroke();
    ctx.strokeStyle = "#d62728"; ctx.lineWidth = 3;
    data.start.forEach((s) => {
      const x = px(s[0]), y = py(s[1]), d = 7;
      ctx.beginPath();
      ctx.moveTo(x - d, y - d); ctx.lineTo(x + d, y + d); ctx.moveTo(x - d, y + d); ctx.lineTo(x + d, y - d);
      ctx.stroke();
    });
    subgoals.forEach((g, k) => marker(px(g.x), py(g.y), g.radius * canvas.width, String(k + 1)));
  }

  function describe(g) {
    return grid ? "cell (row " + g.row + ", col " + g.col + ")"
                : "point (" + g.x.toFixed(3) + ", " + g.y.toFixed(3) + ")";
  }

  function render() {
    if (grid) drawGrid(); else drawPinball();
    list.replaceChildren(...subgoals.map((g) => {
      const li = document.createElement("li");
      li.textContent = describe(g);  // text, never markup
      return li;
    }));
    emptyList.hidden = subgoals.length > 0;
    document.getElementById("undo").disabled = subgoals.length === 0;
    document.getElementById("clear").disabled = subgoals.length === 0;
  }

  function strip(g) { return grid ? {row: g.row, col: g.col} : {x: g.x, y: g.y}; }

  async function place(point) {
    const candidate = subgoals.map(strip).concat([point]);
    const r = await post("/api/check", {participant: data.participant, subgoals: candidate});
    if (r.ok) {
      subgoals = r.body.subgoals;
      say("Subgoal " + subgoals.length + " placed: " + describe(subgoals[subgoals.length - 1]) + ".", "ok");
      render();
    } else {
      say(r.body.detail, "error");
    }
  }

  canvas.addEventListener("click", (event) => {
    const rect = canvas.getBoundingClientRect();
    const cx = (event.clientX - rect.left) * canvas.width / rect.width;
    const cy = (event.clientY - rect.top) * canvas.height / rect.height;
    const point = grid ? {row: Math.floor(cy / cell), col: Math.floor(cx / cell)}
                       : {x: cx / canvas.width, y: 1 - cy / canvas.height};
    queue = queue.then(() => place(point));
  });
  document.getElementById("undo").addEventListener("click", () => {
    queue = queue.then(() => { subgoals.pop(); say("Last subgoal removed.", "ok"); render(); });
  });
  document.getElementById("clear").addEventListener("click", () => {
    queue = queue.then(() => { subgoals = []; say("All subgoals removed.", "ok"); render(); });
  });
  submitButton.addEventListener("click", () => {
    queue = queue.then(async () => {
      if (submitting) return;
      submitting = true; submitButton.disabled = true;
      const r = await post("/api/submissions", {participant: data.participant, subgoals: subgoals.map(strip)});
      if (r.ok) { window.location.href = "/done/" + data.participant; return; }
      say(r.body.detail, "error");
      submitting = false; submitButton.disabled = false;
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
canvas { border: 1px solid #999; background: #fff; cursor: crosshair; max-width: 100%; }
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
"""
