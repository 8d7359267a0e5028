"""The report on Gymnasium jobs: smoothed return / success levels, its tables, tests and figures."""
from __future__ import annotations

import json

import torch
from entrypoints import run_module, train

from srs_torchrl.metrics.levels import episode_scores, summarize_levels, time_to_level

SUBGOALS = "achiever: {kind: box, indices: [0], half_widths: [0.1]}\nseries:\n  - [[-0.5], [-0.38]]\n"


def test_levels_higher_and_lower_is_better():
    scores = torch.tensor([[0.0, 0.0, 1.0, 1.0], [1.0, 1.0, 1.0, 1.0]], dtype=torch.float64)
    assert time_to_level(scores, [0.5], 2, True).tolist() == [[3.0], [2.0]]  # a full window first
    assert time_to_level(torch.tensor([[30.0, 10.0]]), [20], 1, False).tolist() == [[2.0]]
    s = summarize_levels(scores, torch.tensor([-1, -1]), "success", [0.5, 2.0], 2, 2)
    assert s["time_to_threshold"]["2"]["never_reached"] == 2 and s["time_to_threshold"]["2"]["mean_capped"] == 4.0
    ret = torch.tensor([[5.0, -3.0]])
    assert episode_scores("success", ret, torch.tensor([[0.0, 0.0]]), ret, "return", 0.0).tolist() == [[1.0, 0.0]]


def test_report_on_two_gym_conditions(tmp_path):
    sg = tmp_path / "sg.yaml"
    sg.write_text(SUBGOALS)
    common = ("env=gym", "env.id=MountainCar-v0", "agent=dqn", "env.max_steps=30", "runs=2", "episodes=4",
              "env.num_envs=2", "agent.init_random_frames=16", "env.metrics.thresholds=[-30,-29]",
              "env.metrics.smoothing=2", "logger=none", "progress=false")
    for i, extra in enumerate([("shaping=none",), ("shaping=hsrs", f"shaping.subgoals={sg}")]):
        r = train(*common, *extra, f"hydra.run.dir={tmp_path / 'sweep' / str(i)}")
        assert r.returncode == 0, r.stderr[-3000:]
    out = tmp_path / "report"
    r = run_module("srs_torchrl.report", str(tmp_path / "sweep"), "--out", str(out))
    assert r.returncode == 0, r.stderr[-3000:]
    md = (out / "report.md").read_text()
    assert "## MountainCar-v0_dqn" in md and "return reaches the threshold after a 2-episode moving average" in md
    dom = json.loads((out / "report.json").read_text())["domains"]["MountainCar-v0_dqn"]
    assert len(dom["methods"]) == 2 and dom["measure"] == "return"
    assert (out / "learning_curves_MountainCar-v0_dqn.png").is_file()
    assert (out / "kaplan_meier_MountainCar-v0_dqn.png").is_file()


def test_report_refuses_to_pool_jobs_of_different_terminal_potentials(tmp_path):
    """Two HSRS jobs at one eta, one with Phi(goal) = 0 and one never zeroed, are different conditions
    that the label does not tell apart: the report stops instead of pooling them."""
    sg = tmp_path / "sg.yaml"
    sg.write_text(SUBGOALS)
    common = ("env=gym", "env.id=MountainCar-v0", "agent=dqn", "env.max_steps=10", "runs=1", "episodes=2",
              "env.num_envs=2", "agent.init_random_frames=8", "logger=none", "progress=false", "shaping=hsrs",
              f"shaping.subgoals={sg}")
    for i, tp in enumerate(["zero", "authors"]):
        r = train(*common, f"shaping.terminal_potential={tp}", f"hydra.run.dir={tmp_path / 'sweep' / str(i)}")
        assert r.returncode == 0, r.stderr[-3000:]
    r = run_module("srs_torchrl.report", str(tmp_path / "sweep"), "--out", str(tmp_path / "report"))
    assert r.returncode != 0 and "differ in shaping.terminal_potential" in r.stderr, r.stderr[-2000:]
