"""notebooks/analysis.ipynb runs top to bottom on a tiny real job."""
from __future__ import annotations

from pathlib import Path

import pytest
from entrypoints import train

NOTEBOOK = Path(__file__).resolve().parent.parent / "notebooks" / "analysis.ipynb"


def test_analysis_notebook_executes(tmp_path, monkeypatch):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    sweep = tmp_path / "sweep"
    r = train("-m", "shaping=none,hsrs", "runs=2", "episodes=4", "env.max_steps=80", "progress=false", "logger=none",
              f"hydra.sweep.dir={sweep}", timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    monkeypatch.setenv("SRS_OUTPUTS", str(sweep))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    nb = nbformat.read(NOTEBOOK, as_version=4)
    nbclient.NotebookClient(nb, timeout=300, kernel_name="python3",
                            resources={"metadata": {"path": str(NOTEBOOK.parent)}}).execute()
    text = "".join(o.get("text", "") + str(o.get("data", {}).get("text/markdown", ""))
                   for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []))
    assert "Time to threshold" in text and "2 jobs" in text
