"""The paper's performance measures: time to threshold and asymptotic performance."""
from __future__ import annotations

import math
from collections.abc import Sequence

import torch

__all__ = ["moving_average", "time_to_threshold", "asymptotic_performance"]


def moving_average(curves: torch.Tensor, window: int, min_periods: int | None = None) -> torch.Tensor:
    """Trailing simple moving average along the last dim; the first ``window - 1`` are NaN.

    ``min_periods`` (pandas' ``rolling(window, min_periods)``): the first episodes average over
    the ones so far once there are at least that many (NaN before).

    Examples:
        >>> moving_average(torch.tensor([[4.0, 2.0, 0.0]]), 2)
        tensor([[nan, 3., 1.]], dtype=torch.float64)
        >>> moving_average(torch.tensor([[4.0, 2.0, 0.0]]), 2, min_periods=1)
        tensor([[4., 3., 1.]], dtype=torch.float64)
    """
    if window < 1:
        raise ValueError(f"window={window} must be >= 1")
    need = window if min_periods is None else min_periods
    if not 1 <= need <= window:
        raise ValueError(f"min_periods={min_periods} must be in 1..window={window}")
    x = curves.double()
    if window == 1:
        return x.clone()
    c = torch.nn.functional.pad(x.cumsum(-1), (1, 0))
    end = torch.arange(1, x.shape[-1] + 1)
    count = end - (end - window).clamp(min=0)  # episodes in each trailing window
    out = (c[..., end] - c[..., end - count]) / count.double()
    return torch.where(count >= need, out, torch.tensor(math.nan, dtype=x.dtype))


def time_to_threshold(
    steps: torch.Tensor, thresholds: Sequence[float], window: int = 1, reached_goal: torch.Tensor | None = None,
    require_goal: bool | None = None,
) -> torch.Tensor:
    """Episodes (1-based) until a run's (smoothed) episode length first falls to ``<= threshold``.

    ``steps`` is ``[runs, episodes]``. The paper's rule: average over a trailing ``window`` of
    episodes, then threshold; a truncated episode enters the average with its length. A run that
    never reaches a threshold gets NaN (the callers count it, or cap it at the budget).

    ``reached_goal`` (bool ``[runs, episodes]``) marks the episodes that ended at the goal.
    ``require_goal`` says whether the crossing episode must be one of them: ``None`` (default)
    requires it only where ``window == 1``, so that an episode cut short by a time limit below
    the threshold never counts as reaching it, while a smoothed crossing is the paper's, whatever
    its last episode was; ``True`` requires it at every window (the crossing is then the first
    goal-reaching episode whose average is below the threshold), ``False`` never.

    Examples:
        >>> time_to_threshold(torch.tensor([[900.0, 400.0, 40.0], [900.0, 900.0, 900.0]]), [500, 50])
        tensor([[2., 3.],
                [nan, nan]], dtype=torch.float64)
        >>> steps, goal = torch.tensor([[9000.0, 10000.0, 500.0]]), torch.tensor([[True, False, True]])
        >>> time_to_threshold(steps, [9600], 2, goal)  # (9000 + 10000) / 2 <= 9600 at episode 2
        tensor([[2.]], dtype=torch.float64)
        >>> time_to_threshold(steps, [9600], 2, goal, require_goal=True)
        tensor([[3.]], dtype=torch.float64)
    """
    if require_goal is None:
        require_goal = window == 1
    smoothed = moving_average(steps, window)
    out = torch.full((steps.shape[0], len(thresholds)), math.nan, dtype=torch.float64)
    for j, thr in enumerate(thresholds):
        hit = smoothed <= thr  # NaN compares False
        if require_goal and reached_goal is not None:
            hit &= reached_goal.bool()
        first = hit.double().argmax(-1)
        out[:, j] = torch.where(hit.any(-1), first.double() + 1, torch.tensor(math.nan, dtype=torch.float64))
    return out


def asymptotic_performance(steps: torch.Tensor, window: int) -> torch.Tensor:
    """Mean episode length of each run over its last ``window`` episodes.

    Examples:
        >>> asymptotic_performance(torch.tensor([[100.0, 20.0, 18.0]]), 2)
        tensor([19.], dtype=torch.float64)
    """
    if not 1 <= window <= steps.shape[-1]:
        raise ValueError(f"asymptotic window={window} must be in 1..{steps.shape[-1]} (the episodes run)")
    return steps[..., -window:].double().mean(-1)
