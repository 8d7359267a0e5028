"""The DDPG sanity checks: the pick-and-place trainer learns FetchReach, with HER (multi-goal,
``env=fetchreach``: test success >= 0.9 within 5 epochs, about 4 minutes) and without (single-goal).

Slow (about 10 minutes on 2 cores): ``python -m pytest -m slow tests/test_fetchreach_sanity.py``.
It runs ``python -m srs_torchrl.train experiment=fetchreach_single_goal`` as documented in
docs/benchmarks_pickplace.md and checks what is recorded there: every run's greedy test
episodes reach the goal (test success rate >= 0.9) in every epoch from 12 (24,000 env steps
per run) to 16.
"""
from __future__ import annotations

import csv

import pytest
from entrypoints import train

pytest.importorskip("gymnasium_robotics")


@pytest.mark.slow
def test_ddpg_learns_single_goal_fetch_reach(tmp_path):
    job = tmp_path / "job"
    r = train("experiment=fetchreach_single_goal", "seed=0", "progress=false", "logger=none", f"hydra.run.dir={job}",
              timeout=3600)
    assert r.returncode == 0, r.stderr[-3000:]
    rows = list(csv.DictReader((job / "epochs.csv").open()))
    runs = sorted({int(row["run"]) for row in rows})
    assert runs == [0, 1, 2, 3]
    for run in runs:
        rates = {int(row["epoch"]): float(row["test_success_rate"]) for row in rows if int(row["run"]) == run}
        assert rates[1] == 0.0  # it starts unable: the check is that it learns
        late = [rates[e] for e in range(12, 17)]
        assert min(late) >= 0.9, f"run {run}: test success rates of epochs 12-16 {late}"
        assert int(next(row["env_steps"] for row in rows if int(row["run"]) == run and row["epoch"] == "12")) == 24000


@pytest.mark.slow
def test_ddpg_her_learns_fetch_reach_within_five_epochs(tmp_path):
    """``python -m srs_torchrl.train env=fetchreach``: 3 runs, HER 'future', Baselines' behaviour
    policy; every run's greedy test episodes reach their goals (>= 0.9) by epoch 5 (measured on
    seeds 0, 1, 2 in docs/benchmarks_pickplace.md)."""
    job = tmp_path / "job"
    r = train("env=fetchreach", "seed=0", "progress=false", "logger=none", f"hydra.run.dir={job}", timeout=3600)
    assert r.returncode == 0, r.stderr[-3000:]
    rows = list(csv.DictReader((job / "epochs.csv").open()))
    assert sorted({int(row["run"]) for row in rows}) == [0, 1, 2]
    for run in range(3):
        rates = [float(row["test_success_rate"]) for row in rows if int(row["run"]) == run]
        assert len(rates) == 5 and max(rates) >= 0.9 and rates[-1] >= 0.9, f"run {run}: {rates}"
