"""A job's summary: time to threshold and asymptotic performance per run and over runs."""
from __future__ import annotations

import math
from collections.abc import Sequence

import torch

from srs_torchrl.metrics.conventions import SCORING_RULES, ScoringRule, scoring_rule
from srs_torchrl.metrics.performance import asymptotic_performance, time_to_threshold

__all__ = ["describe", "summarize_episodes", "summarize_runs"]


def describe(values: torch.Tensor, cap: float | None = None) -> dict:
    """Mean and S.D. of the finite values, with the runs that reached (finite) and did not (NaN).

    With ``cap`` (the budget), ``mean_capped``/``sd_capped`` count every NaN as ``cap``: the
    convention of the paper's tables, where a run that never reached a threshold counts as the
    budget.

    Examples:
        >>> d = describe(torch.tensor([2.0, 4.0, float("nan")], dtype=torch.float64), cap=10.0)
        >>> d["mean"], d["never_reached"], d["mean_capped"]
        (3.0, 1, 5.333333333333333)
    """
    finite = values[~torch.isnan(values)]
    n = finite.numel()
    out = {
        "mean": finite.mean().item() if n else None,
        "sd": finite.std(unbiased=True).item() if n > 1 else None,
        "reached": int(n),
        "never_reached": int(values.numel() - n),
    }
    if cap is not None:
        capped = torch.where(torch.isnan(values), torch.tensor(cap, dtype=values.dtype), values)
        out["mean_capped"] = capped.mean().item() if values.numel() else None
        out["sd_capped"] = capped.std(unbiased=True).item() if values.numel() > 1 else None
    return out


def summarize_runs(
    steps: torch.Tensor, series: torch.Tensor, thresholds: Sequence[float], smoothing: int, asymptotic_window: int,
    reached_goal: torch.Tensor | None = None, require_goal: bool | None = None,
) -> dict:
    """Per-run and aggregate measures from a ``[runs, episodes]`` matrix of episode lengths.

    Time to threshold is in episodes (1-based) after a ``smoothing``-episode moving average (the
    paper's rule: average, then threshold; ``require_goal`` as in ``time_to_threshold``: by
    default the crossing episode must have reached the goal only without smoothing). The mean
    and S.D. are over the runs that reached the threshold, with the runs that never did counted;
    ``mean_capped``/``sd_capped`` count those as the episode budget, as the paper's tables do.
    Asymptotic performance is the mean length over the last ``asymptotic_window`` episodes.

    Examples:
        >>> s = summarize_runs(torch.tensor([[600.0, 40.0], [45.0, 30.0]]), torch.tensor([0, 1]), [50], 1, 1)
        >>> s["time_to_threshold"]["50"]["mean"], s["asymptotic_steps"]["mean"]
        (1.5, 35.0)
    """
    if torch.isnan(steps).any():
        raise ValueError("some runs did not finish every episode: cannot summarize a partial job")
    # A job shorter than the window (a tiny test budget) uses all its episodes; the summary says so.
    asymptotic_window = min(asymptotic_window, steps.shape[1])
    if require_goal is None:
        require_goal = smoothing == 1
    ttt = time_to_threshold(steps, thresholds, smoothing, reached_goal, require_goal)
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
        "goal_required": bool(require_goal and reached_goal is not None),  # the crossing episode ended at the goal
        "asymptotic_window": f"last {asymptotic_window} episodes ({steps.shape[1] - asymptotic_window + 1}-{steps.shape[1]})",
        "time_to_threshold": {f"{thr:g}": describe(ttt[:, j], cap=float(steps.shape[1]))
                              for j, thr in enumerate(thresholds)},
        "asymptotic_steps": describe(asym),
        "per_run": per_run,
    }


def _scored(rule: ScoringRule, steps, series, thresholds, reached_goal) -> dict:
    """One convention's per-run times and asymptotes, and their aggregates."""
    ttt = rule.time_to_threshold(steps, reached_goal, thresholds)
    asym = rule.asymptotic(steps)
    return {
        "rule": rule.describe(steps.shape[1]),
        "asymptotic_window": rule.window_label(steps.shape[1]),
        "time_to_threshold": {f"{thr:g}": describe(ttt[:, j], cap=float(steps.shape[1]))
                              for j, thr in enumerate(thresholds)},
        "asymptotic_steps": describe(asym),
        "per_run": [{"time_to_threshold": {f"{thr:g}": (None if math.isnan(ttt[r, j]) else int(ttt[r, j]))
                                           for j, thr in enumerate(thresholds)},
                     "asymptotic_steps": asym[r].item()} for r in range(steps.shape[0])],
    }


def summarize_episodes(steps: torch.Tensor, series: torch.Tensor, env: str, metrics, reached_goal=None) -> dict:
    """A job's summary under its ``env.metrics.convention``, every other known convention beside it.

    The top level is :func:`summarize_runs` under our rule (``metrics.smoothing``,
    ``metrics.asymptotic_window``) or, with ``convention: authors``, the same keys computed under
    the authors' rule (:mod:`srs_torchrl.metrics.conventions`); ``convention`` names which.
    ``conventions`` holds each convention, the headline's included, as ``{rule, asymptotic_window,
    time_to_threshold, asymptotic_steps, per_run}``, so that a report can show both from the
    summary alone.

    Example:
        >>> s = summarize_episodes(torch.tensor([[600.0, 40.0]]), torch.tensor([0]), "fourrooms",
        ...                        {"thresholds": [50], "smoothing": 1, "asymptotic_window": 1})
        >>> s["convention"], s["asymptotic_steps"]["mean"], s["conventions"]["authors"]["asymptotic_steps"]["mean"]
        ('ours', 40.0, 319.0)
    """
    thresholds = list(metrics["thresholds"])
    headline = scoring_rule(env, metrics)
    summary = summarize_runs(steps, series, thresholds, int(metrics["smoothing"]), int(metrics["asymptotic_window"]),
                             reached_goal)
    rules = {"ours": scoring_rule(env, metrics, "ours"), **SCORING_RULES.get(env, {})}
    summary["conventions"] = {name: _scored(rule, steps, series, thresholds, reached_goal)
                              for name, rule in rules.items()}
    summary["convention"] = headline.name
    if headline.name != "ours":  # the headline keys under the chosen rule
        block = summary["conventions"][headline.name]
        summary["time_to_threshold"] = block["time_to_threshold"]
        summary["asymptotic_steps"] = block["asymptotic_steps"]
        summary["asymptotic_window"] = block["asymptotic_window"]
        summary["smoothing"] = headline.smoothing
        for run, scored in zip(summary["per_run"], block["per_run"]):
            run.update(scored)
    return summary
