"""Measures for tasks other than shortest paths: per-episode return or success, smoothed, and the
episodes until they reach a level (Gymnasium jobs: ``env.metrics.measure``).

``return`` and ``success`` are higher-is-better (the first episode whose ``smoothing``-episode
moving average is ``>=`` a threshold), ``steps`` lower-is-better (``<=``, the paper's measure).
Asymptotic performance is the mean of the last ``asymptotic_window`` episodes (of the raw
measure: a success rate for ``success``).
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import torch

from srs_torchrl.metrics.performance import moving_average
from srs_torchrl.metrics.summary import describe

__all__ = ["LEVEL_MEASURES", "episode_scores", "summarize_levels", "time_to_level"]

#: measure -> higher is better.
LEVEL_MEASURES = {"return": True, "success": True, "steps": False}
SUCCESS_RULES = ("terminated", "return")


def episode_scores(measure: str, steps, terminated, env_return, success: str = "terminated",
                   success_return: float | None = None) -> torch.Tensor:
    """``[runs, episodes]`` of the measure from the episode columns (float64; NaN stays NaN).

    Examples:
        >>> steps, term, ret = torch.tensor([[9.0, 4.0]]), torch.tensor([[0.0, 1.0]]), torch.tensor([[0.0, 0.5]])
        >>> episode_scores("success", steps, term, ret).tolist(), episode_scores("return", steps, term, ret).tolist()
        ([[0.0, 1.0]], [[0.0, 0.5]])
    """
    if measure not in LEVEL_MEASURES:
        raise ValueError(f"env.metrics.measure={measure!r}: expected one of {list(LEVEL_MEASURES)}")
    if measure == "steps":
        return steps.double()
    if measure == "return":
        return env_return.double()
    if success == "terminated":
        hit = terminated.double()
    elif success == "return":
        if success_return is None:
            raise ValueError("env.metrics.success=return needs env.metrics.success_return (the return of a success)")
        hit = (env_return.double() >= success_return).double()
    else:
        raise ValueError(f"env.metrics.success={success!r}: expected one of {SUCCESS_RULES}")
    return torch.where(torch.isnan(steps.double()), math.nan, hit)


def time_to_level(scores: torch.Tensor, thresholds: Sequence[float], smoothing: int, higher: bool) -> torch.Tensor:
    """``[runs, len(thresholds)]``: the first episode (1-based) whose trailing ``smoothing``-episode
    average reaches each threshold (``>=`` if ``higher`` else ``<=``); NaN where never.

    Examples:
        >>> time_to_level(torch.tensor([[0.0, 1.0, 1.0, 0.0]]), [0.5, 1.0], 2, True)
        tensor([[2., 3.]], dtype=torch.float64)
    """
    smoothed = moving_average(scores, smoothing)
    out = torch.full((scores.shape[0], len(thresholds)), math.nan, dtype=torch.float64)
    for j, thr in enumerate(thresholds):
        hit = smoothed >= thr if higher else smoothed <= thr  # NaN compares False
        first = hit.double().argmax(-1)
        out[:, j] = torch.where(hit.any(-1), first.double() + 1, torch.tensor(math.nan, dtype=torch.float64))
    return out


def summarize_levels(scores: torch.Tensor, series: torch.Tensor, measure: str, thresholds: Sequence[float],
                     smoothing: int, asymptotic_window: int) -> dict:
    """A Gymnasium job's summary: time to each level and the asymptotic ``measure``, per run and over runs.

    The keys mirror the paper's summary (``time_to_threshold``: mean, S.D., reached, never, and
    ``mean_capped`` counting a never-reaching run as the budget), with ``asymptotic_<measure>``.

    Examples:
        >>> s = summarize_levels(torch.tensor([[0.0, 1.0], [1.0, 1.0]]), torch.tensor([-1, -1]), "success", [1.0], 1, 1)
        >>> s["time_to_threshold"]["1"]["mean"], s["asymptotic_success"]["mean"], s["higher_is_better"]
        (1.5, 1.0, True)
    """
    if torch.isnan(scores).any():
        raise ValueError("some runs did not finish every episode: cannot summarize a partial job")
    higher = LEVEL_MEASURES[measure]
    window = min(int(asymptotic_window), scores.shape[1])
    ttt = time_to_level(scores, thresholds, int(smoothing), higher)
    asym = scores[:, -window:].mean(-1)
    key = f"asymptotic_{measure}"
    return {
        "runs": scores.shape[0], "episodes": scores.shape[1], "measure": measure, "higher_is_better": higher,
        "smoothing": int(smoothing),
        "asymptotic_window": f"last {window} episodes ({scores.shape[1] - window + 1}-{scores.shape[1]})",
        "time_to_threshold": {f"{t:g}": describe(ttt[:, j], cap=float(scores.shape[1]))
                              for j, t in enumerate(thresholds)},
        key: describe(asym),
        "curve": scores.mean(0).tolist(),
        "per_run": [{"run": r, "series": int(series[r]),
                     "time_to_threshold": {f"{t:g}": (None if math.isnan(ttt[r, j]) else int(ttt[r, j]))
                                           for j, t in enumerate(thresholds)}, key: asym[r].item()}
                    for r in range(scores.shape[0])],
    }


#: A Gymnasium job's ``env.metrics.measure`` -> the report's measure key (``srs_torchrl.report.MEASURES``).
REPORT_MEASURES = {"return": "return", "success": "episode_success", "steps": "episode_steps"}


def read_level_curves(episodes_csv, cfg: dict):
    """A finished Gymnasium job's ``[runs, episodes]`` measure, goal flags and series labels, from its
    ``episodes.csv`` and its saved config (what the report reads), and the report's measure key.

    Examples:
        >>> # curve, goal, series, key = read_level_curves(job / "episodes.csv", yaml.safe_load(config))
    """
    import csv

    import numpy as np

    with open(episodes_csv, newline="") as f:
        rows = list(csv.DictReader(f))
    runs, episodes = (max(int(r["run"]) for r in rows) + 1 if rows else 0), int(cfg["episodes"])
    cols = {k: torch.full((runs, episodes), math.nan, dtype=torch.float64)
            for k in ("steps", "terminated", "env_return")}
    series = np.full(runs, -1)
    for r in rows:
        i, e = int(r["run"]), int(r["episode"]) - 1
        for k in cols:
            cols[k][i, e] = float(r[k])
        series[i] = int(r["series"])
    m = cfg["env"]["metrics"]
    scores = episode_scores(m["measure"], cols["steps"], cols["terminated"], cols["env_return"],
                            m.get("success", "terminated"), m.get("success_return"))
    goal = (cols["terminated"] == 1).numpy()
    return scores.numpy(), goal, series, REPORT_MEASURES[m["measure"]]
