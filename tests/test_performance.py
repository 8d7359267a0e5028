"""Time to threshold follows the paper's rule: average over the window, then threshold."""
from __future__ import annotations

import torch

from srs_torchrl.metrics import summarize_runs, time_to_threshold


def test_a_smoothed_crossing_counts_whatever_its_last_episode():
    # issue 15, defect 3: steps [9000, 10000 (truncated), 500], window 2, threshold 9600.
    # Smoothed: [nan, 9500, 5250]; the paper's rule crosses at episode 2, the truncated one.
    steps = torch.tensor([[9000.0, 10000.0, 500.0]])
    goal = torch.tensor([[True, False, True]])
    assert time_to_threshold(steps, [9600], 2, goal).tolist() == [[2.0]]
    # the summary a job writes (train.py's call) uses the same rule
    s = summarize_runs(steps, torch.tensor([0]), [9600], 2, 1, goal)
    assert s["per_run"][0]["time_to_threshold"]["9600"] == 2 and s["goal_required"] is False


def test_the_goal_requirement_without_smoothing_and_as_a_switch():
    steps = torch.tensor([[150.0, 150.0, 150.0, 40.0]])  # a time limit of 150 below the threshold
    goal = torch.tensor([[False, False, True, True]])
    assert time_to_threshold(steps, [500], 1, goal).item() == 3.0  # a truncated episode never counts
    assert time_to_threshold(steps, [500], 1, goal, require_goal=False).item() == 1.0
    smoothed = torch.tensor([[9000.0, 10000.0, 500.0]])
    assert time_to_threshold(smoothed, [9600], 2, torch.tensor([[True, False, True]]), require_goal=True).item() == 3.0


def test_summary_counts_never_reaching_runs_as_the_budget():
    steps = torch.tensor([[600.0, 40.0, 30.0], [600.0, 600.0, 600.0]])
    s = summarize_runs(steps, torch.tensor([0, 0]), [50], 1, 1)["time_to_threshold"]["50"]
    assert (s["mean"], s["never_reached"], s["mean_capped"]) == (2.0, 1, 2.5)  # (2 + 3 episodes) / 2
