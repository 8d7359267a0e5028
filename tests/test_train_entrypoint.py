"""The real entry point, `python -m srs_torchrl.train`, with tiny budgets in their own processes
(tests/entrypoints.py)."""
from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
from entrypoints import train

TINY = ["runs=2", "episodes=3", "env.max_steps=60", "progress=false"]


def read_episodes(job: Path):
    with (job / "episodes.csv").open() as f:
        return list(csv.DictReader(f))


def test_single_job_writes_every_output(tmp_path):
    job = tmp_path / "job"
    r = train(*TINY, "shaping=hsrs", f"hydra.run.dir={job}")
    assert r.returncode == 0, r.stderr[-3000:]
    rows = read_episodes(job)
    assert len(rows) == 10 * 2 * 3  # 10 participant series x 2 runs x 3 episodes
    assert {int(r["episode"]) for r in rows} == {1, 2, 3}
    assert {int(r["series"]) for r in rows} == {2, 3, 4, 6, 7, 9, 10, 11, 12, 13}
    for row in rows:
        steps, term = int(row["steps"]), int(row["terminated"])
        assert 1 <= steps <= 60 and (term == 1 or steps == 60)
        assert float(row["env_return"]) == float(term)  # +1 only at the goal
        assert 0 <= int(row["subgoals"]) <= 2
    summary = json.loads((job / "summary.json").read_text())
    assert summary["method"] == "hsrs" and summary["runs"] == 20 and summary["episodes"] == 3
    assert set(summary["time_to_threshold"]) == {"500", "300", "100", "50"}
    assert len(summary["per_run"]) == 20 and summary["git_commit"]
    cfg = (job / "config.yaml").read_text()
    assert "max_steps: 60" in cfg and "eta: 0.01" in cfg
    assert list((job / "tb").rglob("events.out.tfevents*"))


def test_asymptotic_matches_the_episode_log(tmp_path):
    job = tmp_path / "job"
    r = train(*TINY, "shaping=none", "logger=none", f"hydra.run.dir={job}")
    assert r.returncode == 0, r.stderr[-3000:]
    rows = read_episodes(job)
    assert len(rows) == 2 * 3 and {r["series"] for r in rows} == {"-1"}
    summary = json.loads((job / "summary.json").read_text())
    for run in summary["per_run"]:
        steps = [int(x["steps"]) for x in rows if int(x["run"]) == run["run"]]
        assert run["asymptotic_steps"] == pytest.approx(sum(steps) / len(steps))  # window = all 3
        assert all(float(x["shaped_return"]) == float(x["env_return"]) for x in rows)


def test_multirun_of_all_methods(tmp_path):
    sweep = tmp_path / "sweep"
    r = train("-m", "shaping=none,hsrs,rsrs,nrs", "runs=1", "episodes=2", "env.max_steps=30", "progress=false",
              "logger=none", f"hydra.sweep.dir={sweep}")
    assert r.returncode == 0, r.stderr[-3000:]
    methods = {json.loads(p.read_text())["method"] for p in sweep.glob("*/summary.json")}
    assert methods == {"none", "hsrs", "rsrs", "nrs"}


def test_user_subgoal_file_and_generated_series(tmp_path):
    sg = tmp_path / "mine.csv"
    sg.write_text("series,order,state\n7,1,25\n7,2,62\n8,1,51\n")
    job = tmp_path / "job"
    r = train(*TINY, f"shaping.subgoals={sg}", "logger=none", f"hydra.run.dir={job}")
    assert r.returncode == 0, r.stderr[-3000:]
    assert {r["series"] for r in read_episodes(job)} == {"7", "8"}
    job2 = tmp_path / "job2"
    r = train(*TINY, "shaping=rsrs", "shaping.subgoals=generate", "shaping.generate_series=3", "logger=none",
              f"hydra.run.dir={job2}")
    assert r.returncode == 0, r.stderr[-3000:]
    assert len({r["series"] for r in read_episodes(job2)}) == 3


@pytest.mark.parametrize(
    "content,match",
    [("series,order,state\n1,1,25\n1,2,200\n", "subgoal state 200 is outside"),
     ("series,order,cell\n1,1,25\n", "missing column"),
     ("series,order,state\n1,1,x\n", "line 2")],
)
def test_bad_subgoal_file_fails_before_training(tmp_path, content, match):
    sg = tmp_path / "bad.csv"
    sg.write_text(content)
    job = tmp_path / "job"
    r = train(*TINY, f"shaping.subgoals={sg}", f"hydra.run.dir={job}")
    assert r.returncode != 0
    assert match in r.stderr
    assert not (job / "episodes.csv").exists()


def test_unknown_key_fails(tmp_path):
    r = train(*TINY, "env.max_step=5", f"hydra.run.dir={tmp_path / 'job'}")
    assert r.returncode != 0 and "max_step" in r.stderr
