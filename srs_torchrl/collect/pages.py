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
import math

from srs_torchrl.collect.tasks import PICKPLACE_SCENE, PRIVACY, Task, limits_text

__all__ = ["consent_page", "describe", "done_page", "error_page", "paragraphs", "task_page"]

_DOMAIN_TITLES = {"fourrooms": "Four rooms", "pinball": "Pinball", "pickplace": "Pick and place"}


def paragraphs(text: str) -> str:
    """Plain text as escaped ``<p>`` paragraphs (split on blank lines).

    Examples:
        >>> paragraphs("Hello <b>you</b>.\\n\\nSecond.")
        '<p>Hello &lt;b&gt;you&lt;/b&gt;.</p>\\n<p>Second.</p>'
    """
    parts = [" ".join(p.split()) for p in text.replace("\r\n", "\n").split("\n\n")]
    return "\n".join(f"<p>{html.escape(p)}</p>" for p in parts if p)


def describe(task: Task, subgoal: dict) -> str:
    """A subgoal in words for the participant (rows and columns counted from 1, as people count).

    The page's script writes the same words for the list beside the map.

    Examples:
        >>> from srs_torchrl.collect.tasks import make_task
        >>> describe(make_task("fourrooms"), {"row": 6, "col": 2, "state": 51})
        'row 7 of 13, column 3 of 13 (a doorway)'
        >>> describe(make_task("pinball"), {"x": 0.3, "y": 0.75, "radius": 0.04})
        'point 30% from the left, 75% from the bottom'
    """
    if "row" in subgoal:
        data = task.page_data()
        r, c, free = int(subgoal["row"]), int(subgoal["col"]), data["free"]
        wall = lambda i, j: not (0 <= i < data["rows"] and 0 <= j < data["cols"]) or not free[i][j]  # noqa: E731
        door = (wall(r, c - 1) and wall(r, c + 1)) or (wall(r - 1, c) and wall(r + 1, c))
        return f"row {r + 1} of {data['rows']}, column {c + 1} of {data['cols']}" + (" (a doorway)" if door else "")
    def percent(v) -> int:  # as the script's Math.round
        return math.floor(float(v) * 100 + 0.5)

    return f"point {percent(subgoal['x'])}% from the left, {percent(subgoal['y'])}% from the bottom"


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
        scene = data["scene"]
        work = f"""<figure id="scene">
<img src="{html.escape(scene["src"])}" width="{int(scene["width"])}" height="{int(scene["height"])}"
 alt="{html.escape(scene["alt"])}">
</figure>
<section id="instructions">{paragraphs(PICKPLACE_SCENE)}</section>
<label for="answer" class="question">{html.escape(data["question"])}</label>
<textarea id="answer" rows="10" maxlength="{int(data["max_chars"])}" placeholder="First, ... Then, ..."></textarea>
<p class="counter"><span id="chars">0</span> / {int(data["max_chars"])} characters</p>"""
    else:
        limits = limits_text(task.min_subgoals, task.max_subgoals)
        legend = ("Red S: the start. Blue G: the goal." if task.domain == "fourrooms"
                  else "Red cross: the start. Blue circle: the target. A red circle was refused.")
        work = f"""<p class="hint">Click the map to place subgoals in order ({html.escape(limits)}). {legend}
Keyboard: Tab to the map, arrow keys to move, Enter to place.</p>
<div class="work">
<canvas id="map" width="520" height="520" tabindex="0"
 aria-label="map: click, or move with the arrow keys and press Enter, to place the next subgoal"></canvas>
<div class="side">
<p id="cursor" class="muted" aria-live="polite"></p>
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
        # As written, line breaks included (the style sheet keeps them: white-space: pre-wrap).
        shown = f'<blockquote id="answer" class="answer">{html.escape(submission["answer"] or "")}</blockquote>'
    else:
        from srs_torchrl.collect.mapsvg import map_svg

        items = "".join(f"<li>{html.escape(describe(task, g))}</li>" for g in submission["subgoals"])
        shown = f"""<div class="work">
{map_svg(task, submission["subgoals"])}
<div class="side"><h2>In order</h2><ol id="saved">{items}</ol></div>
</div>"""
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
