"""The committed results (docs/results/) are what the code computes from the committed job summaries.

Each results folder holds the report's tables (``time_to_threshold.csv``, ``asymptotic.csv``) and,
under ``jobs/``, every job's ``summary.json`` and ``config.yaml``. The summaries are written by the
trainer (``srs_torchrl.metrics.summarize_runs``) and the tables by the report from the jobs'
``episodes.csv``, or ``epochs.csv`` for a Fetch job (its own reader and time-to-threshold code), so recomputing every table cell from
the summaries' per-run values checks both paths against each other, and that no table drifted
from the jobs it claims to come from.
"""
from __future__ import annotations

import csv
import gzip
import json
import math
from pathlib import Path

import pytest
import yaml

from srs_torchrl.report import PAPER_METHOD_NAMES, job_method

RESULTS = Path(__file__).resolve().parent.parent / "docs" / "results"
FOLDERS = sorted(p.parent for p in RESULTS.glob("*/time_to_threshold.csv"))


def _jobs(folder: Path):
    """Each committed job's config and summary (``summary.json``, or gzipped where a folder holds
    many jobs: docs/results stays under 5 MB)."""
    for summary in sorted(p for p in (folder / "jobs").glob("*/summary.json*") if p.suffix in (".json", ".gz")):
        cfg = yaml.safe_load((summary.parent / "config.yaml").read_text())
        sh = cfg["shaping"]
        method = job_method(sh)
        text = gzip.decompress(summary.read_bytes()).decode() if summary.suffix == ".gz" else summary.read_text()
        yield cfg, method, float(sh.get("eta", 0.0)), json.loads(text)


def _domain(cfg: dict) -> str:
    """The report's domain name: the env's, or for a Gymnasium job its task and learner."""
    env = cfg["env"]["name"]
    return f"{cfg['env']['id']}_{cfg['agent']['name']}" if env == "gym" else env


def _mean_sd(xs):
    m = sum(xs) / len(xs)
    sd = math.sqrt(sum((x - m) ** 2 for x in xs) / (len(xs) - 1)) if len(xs) > 1 else float("nan")
    return m, sd


def test_there_are_committed_results():
    assert FOLDERS, "docs/results/ holds no report"


@pytest.mark.parametrize("folder", FOLDERS, ids=[f.name for f in FOLDERS])
def test_every_table_cell_is_recomputed_from_the_job_summaries(folder):
    pooled = {}
    for cfg, method, eta, s in _jobs(folder):
        key = (_domain(cfg), method, eta)
        # an epoch job (Fetch) counts epochs and scores the test success rate; the others count episodes
        epochs = cfg.get("episodes") is None
        entry = pooled.setdefault(key, {"runs": [], "budget": int(cfg["epochs"] if epochs else cfg["episodes"]),
                                        "asymptotic": "asymptotic_success_rate" if epochs
                                        else f"asymptotic_{s.get('measure', 'steps')}"})
        entry["runs"] += s["per_run"]
    assert pooled, f"{folder}: no job summaries under jobs/"
    rows = list(csv.DictReader((folder / "time_to_threshold.csv").open()))
    asym = list(csv.DictReader((folder / "asymptotic.csv").open()))
    checked = 0
    for (env, method, eta), p in pooled.items():
        label = PAPER_METHOD_NAMES.get(env, {}).get(method, method)  # (Gymnasium tasks: our names)
        mine = [r for r in rows if r["domain"] == env and r["method"].split(" eta=")[0] == label
                and math.isclose(float(r["eta"]), eta)]
        assert mine, f"{folder}: no table row for {env}/{label} eta={eta}"
        for r in mine:
            values = [run["time_to_threshold"][r["threshold"]] for run in p["runs"]]
            reached = [v for v in values if v is not None]
            assert int(r["runs"]) == len(values) and int(r["never_reached"]) == len(values) - len(reached)
            capped_mean, capped_sd = _mean_sd([p["budget"] if v is None else v for v in values])
            assert float(r["mean_capped"]) == pytest.approx(capped_mean, rel=1e-9)
            assert float(r["sd_capped"]) == pytest.approx(capped_sd, rel=1e-9, nan_ok=True)  # one run: nan
            if reached:
                assert float(r["mean"]) == pytest.approx(_mean_sd(reached)[0], rel=1e-9)
            checked += 1
        a = [r for r in asym if r["domain"] == env and r["method"].split(" eta=")[0] == label
             and math.isclose(float(r["eta"]), eta)]
        assert len(a) == 1
        assert float(a[0]["mean"]) == pytest.approx(_mean_sd([run[p["asymptotic"]] for run in p["runs"]])[0],
                                                    rel=1e-9)
    assert checked >= len(pooled)


@pytest.mark.parametrize("folder", FOLDERS, ids=[f.name for f in FOLDERS])
def test_each_result_names_its_preset_and_commit(folder):
    commits = {s["git_commit"] for _, _, _, s in _jobs(folder)}
    assert commits and "unknown" not in commits
    text = (folder / "report.md").read_text()
    assert "|" in text and (folder / "README.md").is_file()
    readme = (folder / "README.md").read_text()
    assert "experiment=" in readme and all(c[:7] in readme for c in commits)


CONVENTION_FOLDERS = sorted(p.parent for p in RESULTS.glob("*/conventions.csv"))


@pytest.mark.parametrize("folder", CONVENTION_FOLDERS, ids=[f.name for f in CONVENTION_FOLDERS])
def test_every_other_convention_cell_is_recomputed_from_the_job_summaries(folder):
    """``conventions.csv`` (the report's other scoring rule, from ``episodes.csv``) against each
    summary's ``conventions`` block (the trainer's, or ``srs_torchrl.metrics.rescore``'s)."""
    pooled = {}
    for cfg, method, eta, s in _jobs(folder):
        assert "conventions" in s, f"{folder}: a summary without its conventions (run srs_torchrl.metrics.rescore)"
        label = PAPER_METHOD_NAMES[cfg["env"]["name"]][method]
        for name, block in s["conventions"].items():
            p = pooled.setdefault((cfg["env"]["name"], label, name), {"runs": [], "budget": int(cfg["episodes"])})
            p["runs"] += block["per_run"]
    rows = list(csv.DictReader((folder / "conventions.csv").open()))
    assert rows
    for r in rows:
        p = pooled[(r["domain"], r["method"].split(" eta=")[0], r["convention"])]
        if r["threshold"] == "asymptotic":
            values = [run["asymptotic_steps"] for run in p["runs"]]
        else:
            values = [p["budget"] if run["time_to_threshold"][r["threshold"]] is None
                      else run["time_to_threshold"][r["threshold"]] for run in p["runs"]]
            assert int(r["never_reached"]) == sum(run["time_to_threshold"][r["threshold"]] is None for run in p["runs"])
        mean, sd = _mean_sd(values)
        assert float(r["mean_capped"]) == pytest.approx(mean, rel=1e-9), r
        assert float(r["sd_capped"]) == pytest.approx(sd, rel=1e-9), r
