"""Copy a report and its jobs into ``docs/results/<folder>`` in the committed layout.

    python tools/publish_results.py --report /tmp/report --folder fourrooms_authors JOB [JOB ...]

Writes the report's ``report.md`` and CSV tables, its figures unless ``--no-figures``, and per job
``jobs/<name>/config.yaml``, ``subgoals.csv`` or ``subgoals.yaml`` (when the job has one) and ``summary.json.gz``
(compact JSON, gzip level 9, mtime 0 so that the same summary gives the same bytes).
``report.json`` is never copied (the report rewrites it; docs/results stays under 5 MB). The
folder's README.md is kept; every other file of the folder is replaced.
"""
from __future__ import annotations

import argparse
import gzip
import json
import shutil
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def publish(report: Path, folder: Path, jobs: list[Path], figures: bool = True) -> None:
    readme = (folder / "README.md").read_text() if (folder / "README.md").is_file() else None
    extra = {p.name: p.read_text() for p in folder.glob("*.md") if p.name not in ("README.md", "report.md")}
    if folder.exists():
        shutil.rmtree(folder)
    (folder / "jobs").mkdir(parents=True)
    for f in sorted(report.iterdir()):
        if f.suffix in (".md", ".csv") or (figures and f.suffix == ".png"):
            shutil.copy(f, folder / f.name)
    for job in jobs:
        name = job.name
        dst = folder / "jobs" / name
        dst.mkdir()
        shutil.copy(job / "config.yaml", dst / "config.yaml")
        for subgoals in ("subgoals.csv", "subgoals.yaml"):  # (the Gymnasium jobs write their file as YAML)
            if (job / subgoals).is_file():
                shutil.copy(job / subgoals, dst / subgoals)
        summary = json.loads((job / "summary.json").read_text())
        with gzip.GzipFile(dst / "summary.json.gz", "wb", compresslevel=9, mtime=0) as g:
            g.write(json.dumps(summary, separators=(",", ":")).encode())
    if readme is not None:
        (folder / "README.md").write_text(readme)
    for name, text in extra.items():
        (folder / name).write_text(text)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--report", type=Path, required=True)
    p.add_argument("--folder", required=True, help="the folder's name under docs/results")
    p.add_argument("--no-figures", action="store_true")
    p.add_argument("jobs", nargs="+", type=Path)
    a = p.parse_args(argv)
    names = [j.name for j in a.jobs]
    if len(set(names)) != len(names):
        print(f"error: two jobs share a directory name: {names}", file=sys.stderr)
        return 2
    publish(a.report, ROOT / "docs" / "results" / a.folder, a.jobs, not a.no_figures)
    return 0


if __name__ == "__main__":
    sys.exit(main())
