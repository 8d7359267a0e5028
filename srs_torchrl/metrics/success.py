"""Success-rate measures (pick-and-place): epochs to a success rate, and the asymptotic rate."""
from __future__ import annotations

import math
from collections.abc import Sequence

import torch

from srs_torchrl.metrics.summary import describe

__all__ = ["epochs_to_success", "summarize_success"]


def epochs_to_success(rates: torch.Tensor, thresholds: Sequence[float]) -> torch.Tensor:
    """Epochs (1-based) until a run's success rate first reaches ``>= threshold``; NaN if never.

    Examples:
        >>> epochs_to_success(torch.tensor([[0.1, 0.5, 0.9], [0.0, 0.0, 0.3]]), [0.2, 0.8])
        tensor([[2., 3.],
                [3., nan]], dtype=torch.float64)
    """
    out = torch.full((rates.shape[0], len(thresholds)), math.nan, dtype=torch.float64)
    for j, thr in enumerate(thresholds):
        hit = rates.double() >= thr - 1e-12  # NaN compares False
        out[:, j] = torch.where(hit.any(-1), hit.double().argmax(-1).double() + 1,
                                torch.tensor(math.nan, dtype=torch.float64))
    return out


def summarize_success(rates: torch.Tensor, series: torch.Tensor, thresholds: Sequence[float],
                      asymptotic_window: int) -> dict:
    """Per-run and aggregate measures from a ``[runs, epochs]`` matrix of success rates.

    Time to threshold is the first epoch with a success rate ``>= threshold``: the mean and S.D.
    are over the runs that reached it, with the others counted (``never_reached``); the
    ``*_capped`` fields count those as the epoch budget, as the paper's table does (NRS at 0.8:
    "200 (0)"). The asymptotic success rate is the mean over the last ``asymptotic_window``
    epochs (the paper: epochs 190-200 of 200, i.e. 11 epochs).

    Examples:
        >>> s = summarize_success(torch.tensor([[0.1, 0.5, 0.9]], dtype=torch.float64), torch.tensor([0]), [0.2], 2)
        >>> s["time_to_threshold"]["0.2"]["mean"], s["asymptotic_success_rate"]["mean"]
        (2.0, 0.7)
    """
    if torch.isnan(rates).any():
        raise ValueError("some runs did not finish every epoch: cannot summarize a partial job")
    runs, epochs = rates.shape
    window = min(int(asymptotic_window), epochs)
    if window < 1:
        raise ValueError(f"asymptotic_window={asymptotic_window} must be >= 1")
    ttt = epochs_to_success(rates, thresholds)
    asym = rates[:, -window:].double().mean(-1)
    per_run = [
        {"run": r, "series": int(series[r]),
         "time_to_threshold": {f"{t:g}": (None if math.isnan(ttt[r, j]) else int(ttt[r, j]))
                               for j, t in enumerate(thresholds)},
         "asymptotic_success_rate": asym[r].item()}
        for r in range(runs)
    ]
    return {
        "runs": runs,
        "epochs": epochs,
        "asymptotic_window": f"last {window} epochs ({epochs - window + 1}-{epochs})",
        "time_to_threshold": {f"{t:g}": describe(ttt[:, j], cap=float(epochs)) for j, t in enumerate(thresholds)},
        "asymptotic_success_rate": describe(asym),
        "per_run": per_run,
    }
