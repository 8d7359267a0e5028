"""The three pages a participant sees, as HTML strings: consent, the task, the confirmation.

Every piece of text that did not come from this file (instructions from a file, map names, a
participant's answer, an error message) goes through :func:`html.escape`, and the task's data
reaches the page's script as a JSON block in which ``<`` is escaped, so nothing typed or
configured can close a tag or run as script. The pages load no resource from elsewhere (no
CDN, no fonts): the app works offline and the Content-Security-Policy forbids it anyway.
"""
from __future__ import annotations

import html
import json

from srs_torchrl.collect.tasks import PRIVACY, Task

__all__ = ["consent_page", "done_page", "error_page", "paragraphs", "task_page"]

_DOMAIN_TITLES = {"fourrooms": "Four rooms", "pinball": "Pinball", "pickplace": "Pick and place"}


def paragraphs(text: str) -> str:
    """Plain text as escaped ``<p>`` paragraphs (split on blank lines).

    Examples:
        >>> paragraphs("Hello <b>you</b>.\\n\\nSecond.")
        '<p>Hello &lt;b&gt;you&lt;/b&gt;.</p>\\n<p>Second.</p>'
    """
    parts = [" ".join(p.split()) for p in text.replace("\r\n", "\n").split("\n\n")]
    return "\n".join(f"<p>{html.escape(p)}</p>" for p in parts if p)


def _page(title: str, body: str, script: bool = False) -> str:
    return f"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>{html.escape(title)}</title>
<link rel="stylesheet" href="/static/collect.css">
</head>
<body>
<main>
{body}
</main>
{'<script src="/static/collect.js"></script>' if script else ''}
</body>
</html>
"""


def _title(task: Task) -> str:
    return f"Subgoals: {_DOMAIN_TITLES.get(task.domain, task.domain)}"


def consent_page(task: Task) -> str:
    """Instructions, what is stored, and the button that starts (a form POST to ``/start``).

    Examples:
        >>> from srs_torchrl.collect.tasks import make_task
        >>> page = consent_page(make_task("fourrooms", instructions="Click <here>."))
        >>> "Click &lt;here&gt;." in page and 'action="/start"' in page
        True
    """
    return _page(_title(task), f"""<h1>{html.escape(_title(task))}</h1>
<section id="instructions">
{paragraphs(task.instructions)}
</section>
<p class="privacy">{html.escape(PRIVACY)}</p>
<form method="post" action="/start">
<button type="submit" id="start">I agree, start</button>
</form>""")


def _data_block(data: dict) -> str:
    # JSON inside <script type="application/json"> is not run, but "</script>" in a string would end
    # the element: escape every "<" (and "&" for good measure) as a JSON unicode escape.
    text = json.dumps(data).replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")
    return f'<script type="application/json" id="task-data">{text}</script>'


def task_page(task: Task, participant: str) -> str:
    """The map to click on (four-rooms, pinball) or the question to answer (pick-and-place).

    The page's script (``/static/collect.js``) reads the task's data from the ``task-data``
    block, checks each click with ``POST /api/check`` and submits to ``POST /api/submissions``.

    Examples:
        >>> from srs_torchrl.collect.tasks import make_task
        >>> page = task_page(make_task("pinball"), "0" * 32)
        >>> '<canvas id="map"' in page and '"radius": 0.04' in page
        True
    """
    data = {**task.page_data(), "participant": participant}
    if task.domain == "pickplace":
        work = f"""<section id="instructions">{paragraphs(task.instructions)}</section>
<label for="answer" class="question">{html.escape(data["question"])}</label>
<textarea id="answer" rows="10" maxlength="{int(data["max_chars"])}" placeholder="First, ... Then, ..."></textarea>
<p class="counter"><span id="chars">0</span> / {int(data["max_chars"])} characters</p>"""
    else:
        limits = (f"at most {task.max_subgoals}" if task.min_subgoals == 1
                  else f"{task.min_subgoals} to {task.max_subgoals}")
        legend = ("Red: the start. Blue: the goal." if task.domain == "fourrooms"
                  else "Red cross: the start. Blue circle: the target.")
        work = f"""<p class="hint">Click the map to place subgoals in order ({html.escape(limits)}). {legend}</p>
<div class="work">
<canvas id="map" width="520" height="520" aria-label="map: click to place the next subgoal"></canvas>
<div class="side">
<h2>Your subgoals</h2>
<ol id="subgoal-list"></ol>
<p id="empty-list" class="muted">None yet.</p>
<div class="buttons">
<button type="button" id="undo">Undo</button>
<button type="button" id="clear">Clear</button>
</div>
</div>
</div>"""
    return _page(_title(task), f"""<h1>{html.escape(_title(task))}</h1>
{work}
<p id="message" role="alert" aria-live="assertive"></p>
<button type="button" id="submit" class="primary">Submit</button>
{_data_block(data)}""", script=True)


def done_page(task: Task, submission: dict) -> str:
    """The confirmation: what was stored, shown back to the participant (escaped).

    Examples:
        >>> from srs_torchrl.collect.tasks import make_task
        >>> sub = {"id": 3, "subgoals": [], "answer": "<script>alert(1)</script>"}
        >>> "<script>alert" in done_page(make_task("pickplace"), sub)
        False
    """
    if task.domain == "pickplace":
        shown = f'<blockquote id="answer">{paragraphs(submission["answer"] or "")}</blockquote>'
    else:
        items = []
        for g in submission["subgoals"]:
            if "state" in g:
                items.append(f"cell (row {int(g['row'])}, col {int(g['col'])})")
            else:
                items.append(f"point ({float(g['x']):.3f}, {float(g['y']):.3f})")
        shown = '<ol id="saved">' + "".join(f"<li>{html.escape(i)}</li>" for i in items) + "</ol>"
    n = len(submission["subgoals"])
    what = "Your answer was" if task.domain == "pickplace" else f"Your {n} subgoal{'s' if n != 1 else ''} were"
    if n == 1 and task.domain != "pickplace":
        what = "Your subgoal was"
    return _page(_title(task), f"""<h1>Thank you</h1>
<p id="confirmation">{html.escape(what)} saved (submission {int(submission["id"])}). You can close this page.</p>
{shown}""")


def error_page(title: str, message: str) -> str:
    """A page for a bad link (an unknown participant id) or a refused request.

    Examples:
        >>> "&lt;x&gt;" in error_page("Not found", "no participant <x>")
        True
    """
    return _page(title, f"""<h1>{html.escape(title)}</h1>
<p id="message" class="error">{html.escape(message)}</p>
<p><a href="/">Start again</a></p>""")
