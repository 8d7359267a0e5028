"""A job's summary: time to threshold and asymptotic performance per run and over runs."""
from __future__ import annotations

import math
from collections.abc import Sequence

import torch

from srs_torchrl.metrics.performance import asymptotic_performance, time_to_threshold

__all__ = ["summarize_runs"]


def _stats(values: torch.Tensor) -> dict:
    finite = values[~torch.isnan(values)]
    n = finite.numel()
    return {
        "mean": finite.mean().item() if n else None,
        "sd": finite.std(unbiased=True).item() if n > 1 else None,
        "reached": int(n),
        "never_reached": int(values.numel() - n),
    }


def summarize_runs(
    steps: torch.Tensor, series: torch.Tensor, thresholds: Sequence[float], smoothing: int, asymptotic_window: int,
    reached_goal: torch.Tensor | None = None,
) -> dict:
    """Per-run and aggregate measures from a ``[runs, episodes]`` matrix of episode lengths.

    Time to threshold is in episodes (1-based) after a ``smoothing``-episode moving average;
    the mean and S.D. are over the runs that reached the threshold, and the runs that never did
    are counted (not capped). Asymptotic performance is the mean length over the last
    ``asymptotic_window`` episodes.

    Examples:
        >>> s = summarize_runs(torch.tensor([[600.0, 40.0], [45.0, 30.0]]), torch.tensor([0, 1]), [50], 1, 1)
        >>> s["time_to_threshold"]["50"]["mean"], s["asymptotic_steps"]["mean"]
        (1.5, 35.0)
    """
    if torch.isnan(steps).any():
        raise ValueError("some runs did not finish every episode: cannot summarize a partial job")
    # A job shorter than the window (a tiny test budget) uses all its episodes; the summary says so.
    asymptotic_window = min(asymptotic_window, steps.shape[1])
    ttt = time_to_threshold(steps, thresholds, smoothing, reached_goal)
    asym = asymptotic_performance(steps, asymptotic_window)
    per_run = []
    for r in range(steps.shape[0]):
        per_run.append(
            {
                "run": r,
                "series": int(series[r]),
                "time_to_threshold": {
                    f"{thr:g}": (None if math.isnan(ttt[r, j]) else int(ttt[r, j])) for j, thr in enumerate(thresholds)
                },
                "asymptotic_steps": asym[r].item(),
            }
        )
    return {
        "runs": steps.shape[0],
        "episodes": steps.shape[1],
        "smoothing": smoothing,
        "asymptotic_window": f"last {asymptotic_window} episodes ({steps.shape[1] - asymptotic_window + 1}-{steps.shape[1]})",
        "time_to_threshold": {f"{thr:g}": _stats(ttt[:, j]) for j, thr in enumerate(thresholds)},
        "asymptotic_steps": _stats(asym),
        "per_run": per_run,
    }
