"""Collecting subgoals from people: the paper's user study as a local web app.

The paper's human subgoals came from participants who saw the four-rooms and the pinball maps
and marked, in order, the subgoals they would pass through (for pick-and-place they wrote what
to achieve first). This package is that study, from the click to a training run::

    python -m srs_torchrl.collect --domain fourrooms --db study.sqlite    # prints the URL to open
    python -m srs_torchrl.collect export --db study.sqlite --out my_subgoals.csv
    python -m srs_torchrl.collect summary --db study.sqlite               # table + heat map
    python -m srs_torchrl.train shaping.subgoals=my_subgoals.csv

A participant sees three pages: consent and instructions, the map (drawn from the env's own
data; clicks place numbered subgoals, with undo and clear; pinball subgoals are circles of the
target's radius) or, for pick-and-place, the paper's question, and a confirmation.

The pieces, one file each:

- :mod:`~srs_torchrl.collect.tasks`: what is asked per domain and which answers are valid;
- :mod:`~srs_torchrl.collect.maps`: a custom ``--map`` file, checked;
- :mod:`~srs_torchrl.collect.jsonbody`: a request body read strictly as a JSON object;
- :mod:`~srs_torchrl.collect.hosts`: which ``Host`` and ``Origin`` the server answers;
- :mod:`~srs_torchrl.collect.store`: the SQLite database (versioned schema, one transaction per write);
- :mod:`~srs_torchrl.collect.app`: the FastAPI app (pages and JSON API);
- :mod:`~srs_torchrl.collect.pages` and :mod:`~srs_torchrl.collect.assets`: the HTML, script and style;
- :mod:`~srs_torchrl.collect.mapsvg`: the map with the numbered subgoals, on the confirmation page;
- :mod:`~srs_torchrl.collect.scene`: the pick-and-place picture (a MuJoCo render) and its command;
- :mod:`~srs_torchrl.collect.server`: uvicorn, in the foreground or in a thread;
- :mod:`~srs_torchrl.collect.export` and :mod:`~srs_torchrl.collect.summary`: the CSV and the pictures;
- :mod:`~srs_torchrl.collect.safe_text`: a participant's text made harmless for a terminal or a spreadsheet;
- :mod:`~srs_torchrl.collect.screenshots`: a headless browser that takes part (the docs' pictures, the e2e test).

The web dependencies (fastapi, uvicorn) are the ``collect`` extra: ``pip install -e ".[collect]"``.
Nothing here is imported by the rest of the package.

Examples:
    >>> import tempfile; from pathlib import Path
    >>> from fastapi.testclient import TestClient
    >>> from srs_torchrl.collect import SubmissionStore, create_app, export_csv, make_task
    >>> tmp = Path(tempfile.mkdtemp())
    >>> store = SubmissionStore(tmp / "study.sqlite")
    >>> client = TestClient(create_app(make_task("fourrooms"), store), base_url="http://127.0.0.1:8000")
    >>> pid = client.post("/api/participants").json()["participant"]
    >>> client.post("/api/submissions", json={"participant": pid,
    ...     "subgoals": [{"row": 6, "col": 2}, {"row": 10, "col": 6}]}).status_code
    201
    >>> export_csv(store, tmp / "mine.csv").rows
    2
"""
from __future__ import annotations

import importlib

__all__ = ["DOMAINS", "SCHEMA_VERSION", "SubmissionError", "SubmissionStore", "create_app", "export_csv", "make_task"]

# Imported on first use: the store alone needs only the standard library (a script that reads a
# database pays for no torch import), and the app needs fastapi (the ``collect`` extra).
_HOMES = {"DOMAINS": "tasks", "SubmissionError": "tasks", "make_task": "tasks", "SCHEMA_VERSION": "store",
          "SubmissionStore": "store", "create_app": "app", "export_csv": "export"}


def __getattr__(name: str):
    if name in _HOMES:
        return getattr(importlib.import_module(f"{__name__}.{_HOMES[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
