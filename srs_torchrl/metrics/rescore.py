"""``python -m srs_torchrl.metrics.rescore JOB [JOB ...]``: add every scoring convention to old summaries.

A job finished before ``env.metrics.convention`` existed has a ``summary.json`` scored under our
rule only. This recomputes its summary from its ``episodes.csv`` and ``config.yaml`` with
:func:`srs_torchrl.metrics.summarize_episodes`, checks that every value the old summary holds
(per-run times, asymptotes, aggregates) comes out the same, and only then writes the summary
with the ``conventions`` block added (the run's own fields, such as wall time and engine, kept).
A mismatch is an error and nothing is written.

Example:
    python -m srs_torchrl.metrics.rescore outputs/multirun/2026-12-17/09-31-00/*
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import torch
import yaml

__all__ = ["rescore_job", "main"]

MEASURE_KEYS = ("runs", "episodes", "smoothing", "goal_required", "asymptotic_window", "time_to_threshold",
                "asymptotic_steps", "per_run")


def _same(a, b, path="") -> str | None:
    """Where two JSON values differ (floats to 1e-12 relative), or None."""
    if isinstance(a, dict) and isinstance(b, dict):
        for k in a:
            if k not in b:
                return f"{path}.{k} missing"
            d = _same(a[k], b[k], f"{path}.{k}")
            if d:
                return d
        return None
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return f"{path}: {len(a)} vs {len(b)} items"
        for i, (x, y) in enumerate(zip(a, b)):
            d = _same(x, y, f"{path}[{i}]")
            if d:
                return d
        return None
    if isinstance(a, float) and isinstance(b, (int, float)):
        return None if math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-12) else f"{path}: {a} vs {b}"
    return None if a == b else f"{path}: {a!r} vs {b!r}"


def rescore_job(job: Path, write: bool = True) -> dict:
    """The job's summary with every convention; raises ``ValueError`` if its values would change."""
    from srs_torchrl.metrics import summarize_episodes
    from srs_torchrl.report import _read_curves

    cfg = yaml.safe_load((job / "config.yaml").read_text())
    old = json.loads((job / "summary.json").read_text())
    curve, goal, series = _read_curves(job / "episodes.csv", int(cfg["episodes"]), "episode", "steps")
    metrics = {"convention": "ours", **cfg["env"]["metrics"]}
    new = summarize_episodes(torch.from_numpy(curve), torch.from_numpy(series), cfg["env"]["name"], metrics,
                             torch.from_numpy(goal))
    for key in MEASURE_KEYS:
        if key in old:
            diff = _same(old[key], new[key], key)
            if diff:
                raise ValueError(f"{job}: the recomputed summary differs from the stored one at {diff}")
    merged = {**old, **new, "rescored": "srs_torchrl.metrics.rescore"}
    for key, value in old.items():  # the run's own fields (engine, wall time, commit) stay as they were
        if key not in MEASURE_KEYS:
            merged[key] = value
    if write:
        (job / "summary.json").write_text(json.dumps(merged, indent=1))
    return merged


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m srs_torchrl.metrics.rescore", description=__doc__.split("\n")[0])
    p.add_argument("jobs", nargs="+", type=Path, help="job directories (config.yaml, summary.json, episodes.csv)")
    args = p.parse_args(argv)
    for job in args.jobs:
        try:
            s = rescore_job(job)
        except (ValueError, FileNotFoundError) as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
        print(f"{job}: conventions {sorted(s['conventions'])} added; stored values unchanged")
    return 0


if __name__ == "__main__":
    sys.exit(main())
