"""The per-run episode log: one row per finished episode of every run."""
from __future__ import annotations

import csv
from pathlib import Path

import torch

__all__ = ["EpisodeLog", "EPISODE_COLUMNS"]

EPISODE_COLUMNS = ("run", "series", "episode", "steps", "terminated", "env_return", "shaped_return", "subgoals")


class EpisodeLog:
    """Accumulates finished episodes as tensors and writes them as ``episodes.csv``.

    ``run`` is the env index in the batch, ``series`` the subgoal-series label of that env
    (-1 without shaping), ``episode`` counts from 1 within a run, ``steps`` is the episode
    length, ``env_return`` and ``shaped_return`` are undiscounted sums of the env's and the
    shaped reward, ``subgoals`` the number of subgoals achieved in order, ``terminated`` 1 if
    the episode ended at a terminal state (the goal) and 0 if it was cut by the time limit.

    Examples:
        >>> log = EpisodeLog(series_labels=torch.tensor([3, 3]))
        >>> log.add(torch.tensor([1]), torch.tensor([1]), torch.tensor([20]), torch.tensor([True]),
        ...         torch.tensor([1.0]), torch.tensor([1.02]), torch.tensor([2]))
        >>> log.num_rows, log.columns()["series"].tolist()
        (1, [3])
    """

    def __init__(self, series_labels: torch.Tensor):
        self.series_labels = series_labels.cpu()
        self._chunks: list[tuple[torch.Tensor, ...]] = []
        self.num_rows = 0

    def add(self, run, episode, steps, terminated, env_return, shaped_return, subgoals) -> None:
        chunk = tuple(t.detach().reshape(-1).cpu() for t in
                      (run, episode, steps, terminated, env_return, shaped_return, subgoals))
        self._chunks.append(chunk)
        self.num_rows += chunk[0].numel()

    def columns(self) -> dict[str, torch.Tensor]:
        """All rows, sorted by run then episode, as named 1-d tensors."""
        if not self._chunks:
            return {c: torch.empty(0) for c in EPISODE_COLUMNS}
        cols = [torch.cat(parts) for parts in zip(*self._chunks)]
        run, episode = cols[0].long(), cols[1].long()
        order = torch.argsort(run * (episode.max() + 1) + episode)
        run, episode = run[order], episode[order]
        return {
            "run": run,
            "series": self.series_labels[run],
            "episode": episode,
            "steps": cols[2][order].long(),
            "terminated": cols[3][order].long(),
            "env_return": cols[4][order].double(),
            "shaped_return": cols[5][order].double(),
            "subgoals": cols[6][order].long(),
        }

    def matrix(self, column: str, runs: int, episodes: int) -> torch.Tensor:
        """``[runs, episodes]`` of one column (NaN where a run has not finished an episode)."""
        cols = self.columns()
        out = torch.full((runs, episodes), float("nan"), dtype=torch.float64)
        if cols["run"].numel():
            out[cols["run"], cols["episode"] - 1] = cols[column].double()
        return out

    def write_csv(self, path: str | Path) -> None:
        cols = self.columns()
        with Path(path).open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(EPISODE_COLUMNS)
            lists = [cols[c].tolist() for c in EPISODE_COLUMNS]
            for row in zip(*lists):
                w.writerow([f"{v:.6g}" if isinstance(v, float) else v for v in row])
