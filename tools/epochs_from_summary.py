"""Rebuild the ``epochs.csv`` of committed one-run pick-and-place jobs from their ``summary.json``.

The results folders commit each job's ``config.yaml``, ``summary.json`` and ``subgoals.json``, not
its ``epochs.csv``; ``python -m srs_torchrl.report`` reads, of that file, only ``run``, ``series``,
``epoch`` and the measured column (``test_success_rate``), which for a job of one run is the
summary's ``success_rate_curve``. This writes those columns, so that a folder's report can be
regenerated from what is committed:

    python tools/epochs_from_summary.py docs/results/pickplace_folded/jobs /tmp/pp
    python -m srs_torchrl.report /tmp/pp/* --out /tmp/pp_report   # the committed report.md
"""
from __future__ import annotations

import csv
import json
import shutil
import sys
from pathlib import Path


def rebuild(src: Path, dst: Path) -> list[Path]:
    """Copies every job folder of ``src`` to ``dst`` and writes its ``epochs.csv``; returns the copies."""
    out = []
    for job in sorted(p for p in src.iterdir() if p.is_dir()):
        s = json.loads((job / "summary.json").read_text())
        if s["runs"] != 1 or s["measured"] != "test_success_rate":
            raise ValueError(f"{job}: only one-run epoch jobs measured on test success can be rebuilt")
        d = dst / job.name
        d.mkdir(parents=True, exist_ok=True)
        for f in job.iterdir():
            shutil.copy(f, d / f.name)
        per_epoch = s["env_steps"] // s["epochs"]
        with (d / "epochs.csv").open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["run", "series", "epoch", "env_steps", "test_success_rate"])
            for e, v in enumerate(s["success_rate_curve"], 1):
                w.writerow([0, s["per_run"][0]["series"], e, per_epoch * e, f"{v:.6g}"])  # as EpochLog writes
        out.append(d)
    return out


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: python tools/epochs_from_summary.py JOBS_DIR OUT_DIR")
    for d in rebuild(Path(sys.argv[1]), Path(sys.argv[2])):
        print(d)
