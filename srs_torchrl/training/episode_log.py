"""The per-run episode log: one row per finished episode of every run, preallocated."""
from __future__ import annotations

import csv
from pathlib import Path
from typing import NamedTuple

import numpy as np
import torch

from srs_torchrl.jit import njit

__all__ = ["EpisodeLog", "EPISODE_COLUMNS", "EpisodeArrays", "write_episode"]

EPISODE_COLUMNS = ("run", "series", "episode", "steps", "terminated", "env_return", "shaped_return", "subgoals")

#: The stored columns and their dtypes. Returns are kept in float64: the sums arrive as float32
#: (exactly representable) or float64, and episodes.csv prints them with 6 significant digits.
_STORED = (("steps", torch.int32), ("terminated", torch.int8), ("env_return", torch.float64),
           ("shaped_return", torch.float64), ("subgoals", torch.int32))  # 25 bytes per episode


class EpisodeLog:
    """Finished episodes of every run in preallocated ``[runs, episodes]`` tensors.

    The budget (``episodes`` per run) is known before training, so every column is allocated
    once and written in place: logging allocates nothing per step, and a long job's memory is
    flat (a log of small tensors appended per step fragments the heap; see
    ``benchmarks/memory_growth.py``). Runs finish their episodes in order, so the rows of a run
    are a prefix of its row; ``columns()`` and ``episodes.csv`` are that prefix, run-major.

    ``run`` is the env index in the batch, ``series`` the subgoal-series label of that env
    (-1 without shaping), ``episode`` counts from 1 within a run, ``steps`` is the episode
    length, ``env_return`` and ``shaped_return`` are undiscounted sums of the env's and the
    shaped reward, ``subgoals`` the number of subgoals achieved in order, ``terminated`` 1 if
    the episode ended at a terminal state (the goal) and 0 if it was cut by the time limit.

    Args:
        series_labels: ``[runs]`` the series label of each run.
        episodes: the episode budget of every run (the columns' second dim).

    Examples:
        >>> log = EpisodeLog(series_labels=torch.tensor([3, 3]), episodes=4)
        >>> log.add(torch.tensor([1]), torch.tensor([1]), torch.tensor([20]), torch.tensor([True]),
        ...         torch.tensor([1.0]), torch.tensor([1.02]), torch.tensor([2]))
        >>> log.num_rows, log.columns()["series"].tolist(), log.matrix("steps", 2, 4)[1, :2].tolist()
        (1, [3], [20.0, nan])
    """

    def __init__(self, series_labels: torch.Tensor, episodes: int):
        if episodes < 1:
            raise ValueError(f"episodes={episodes} must be >= 1")
        self.series_labels = series_labels.cpu()
        self.runs, self.episodes = int(self.series_labels.numel()), int(episodes)
        self.data = {name: torch.zeros(self.runs, self.episodes, dtype=dtype) for name, dtype in _STORED}
        self.filled = torch.zeros(self.runs, dtype=torch.long)  # episodes logged per run

    @property
    def num_rows(self) -> int:
        return int(self.filled.sum())

    def add(self, run, episode, steps, terminated, env_return, shaped_return, subgoals) -> None:
        """Writes finished episodes in place: ``run`` ``[m]`` and ``episode`` ``[m]`` (from 1) say where."""
        run = run.reshape(-1).cpu().long()
        if run.numel() == 0:
            return
        col = episode.reshape(-1).cpu().long() - 1
        if bool(((col < 0) | (col >= self.episodes)).any()):
            raise ValueError(f"episode numbers {(col + 1).tolist()} outside the budget 1..{self.episodes}")
        for (name, _), value in zip(_STORED, (steps, terminated, env_return, shaped_return, subgoals)):
            self.data[name].index_put_((run, col), value.detach().reshape(-1).cpu().to(self.data[name].dtype))
        # Episodes of a run arrive in order (several of them in one call with steps_per_batch > 1).
        self.filled.scatter_reduce_(0, run, col + 1, reduce="amax")

    # -- views ---------------------------------------------------------------------------------
    def _mask(self) -> torch.Tensor:
        return torch.arange(self.episodes).unsqueeze(0) < self.filled.unsqueeze(1)

    def columns(self) -> dict[str, torch.Tensor]:
        """All rows, run-major then by episode, as named 1-d tensors."""
        mask = self._mask()
        run = torch.arange(self.runs).unsqueeze(1).expand(-1, self.episodes)[mask]
        episode = torch.arange(1, self.episodes + 1).unsqueeze(0).expand(self.runs, -1)[mask]
        out = {"run": run, "series": self.series_labels[run], "episode": episode}
        out.update({name: self.data[name][mask] for name in ("env_return", "shaped_return")})
        out.update({name: self.data[name][mask].long() for name in ("steps", "terminated", "subgoals")})
        return out

    def matrix(self, column: str, runs: int, episodes: int) -> torch.Tensor:
        """``[runs, episodes]`` of one column (NaN where a run has not finished an episode)."""
        if (runs, episodes) != (self.runs, self.episodes):
            raise ValueError(f"the log holds [{self.runs}, {self.episodes}], asked for [{runs}, {episodes}]")
        out = self.data[column].double().clone()
        out[~self._mask()] = float("nan")
        return out

    def write_csv(self, path: str | Path) -> None:
        cols = self.columns()
        with Path(path).open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(EPISODE_COLUMNS)
            lists = [cols[c].tolist() for c in EPISODE_COLUMNS]
            for row in zip(*lists):
                w.writerow([f"{v:.6g}" if isinstance(v, float) else v for v in row])

    def arrays(self) -> EpisodeArrays:
        """The columns and ``filled`` as numpy views, for :func:`write_episode` (CPU)."""
        d = self.data
        return EpisodeArrays(d["steps"].numpy(), d["terminated"].numpy(), d["env_return"].numpy(),
                             d["shaped_return"].numpy(), d["subgoals"].numpy(), self.filled.numpy())

    # -- checkpoints -----------------------------------------------------------------------------
    def state_dict(self) -> dict:
        return {"filled": self.filled.clone(), **{k: v.clone() for k, v in self.data.items()}}

    def load_state_dict(self, state: dict) -> None:
        if state["filled"].shape != self.filled.shape or state["steps"].shape != self.data["steps"].shape:
            raise ValueError("checkpointed episode log has another shape than this job's [runs, episodes]")
        self.filled.copy_(state["filled"])
        for k in self.data:
            self.data[k].copy_(state[k])


class EpisodeArrays(NamedTuple):
    """An :class:`EpisodeLog`'s columns and ``filled`` as numpy views (what a compiled kernel writes)."""

    steps: np.ndarray
    terminated: np.ndarray
    env_return: np.ndarray
    shaped_return: np.ndarray
    subgoals: np.ndarray
    filled: np.ndarray


@njit
def write_episode(log, run, col, steps, terminated, env_ret, shaped_ret, subgoals):  # pragma: no cover - compiled
    """The numba twin of :meth:`EpisodeLog.add` for one episode: episode ``col + 1`` of env ``run``
    into :class:`EpisodeArrays` ``log``, and the run's count of rows."""
    log.steps[run, col] = steps
    log.terminated[run, col] = 1 if terminated else 0
    log.env_return[run, col] = env_ret
    log.shaped_return[run, col] = shaped_ret
    log.subgoals[run, col] = subgoals
    log.filled[run] = col + 1
