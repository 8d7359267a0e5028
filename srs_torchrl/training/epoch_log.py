"""The per-run, per-epoch log of an epoch-budget job (``epochs.csv``)."""
from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import torch
from tensordict import TensorDictBase

__all__ = ["EPOCH_COLUMNS", "EpochLog", "episode_stats"]

EPOCH_COLUMNS = ("run", "series", "epoch", "env_steps", "success_rate", "test_success_rate", "subgoals",
                 "test_subgoals", "env_return", "shaped_return")


@dataclass
class EpochLog:
    """Per-run, per-epoch rows; written as ``epochs.csv`` (columns :data:`EPOCH_COLUMNS`, then
    ``value_node<k>`` for a learned potential).

    ``success_rate`` is the share of the epoch's exploring training episodes that end in
    success (Baselines: ``is_success`` of the last step), ``test_success_rate`` the same for
    its greedy test episodes (Baselines' ``test/success_rate``, the paper's curve);
    ``subgoals``/``test_subgoals`` are the mean number of subgoals reached per episode.
    """

    series_labels: torch.Tensor
    rows: list = field(default_factory=list)
    extra_columns: list = field(default_factory=list)

    def add(self, epoch: int, env_steps: int, values: dict[str, torch.Tensor]) -> None:
        runs = self.series_labels.numel()
        for r in range(runs):
            row = {"run": r, "series": int(self.series_labels[r]), "epoch": epoch, "env_steps": env_steps}
            for key, v in values.items():
                row[key] = float(v[r])
                if key not in EPOCH_COLUMNS and key not in self.extra_columns:
                    self.extra_columns.append(key)
            self.rows.append(row)

    def matrix(self, column: str, runs: int, epochs: int) -> torch.Tensor:
        out = torch.full((runs, epochs), float("nan"), dtype=torch.float64)
        for row in self.rows:
            out[row["run"], row["epoch"] - 1] = row[column]
        return out

    def write_csv(self, path: str | Path) -> None:
        columns = [*EPOCH_COLUMNS, *self.extra_columns]
        with Path(path).open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(columns)
            for row in sorted(self.rows, key=lambda r: (r["run"], r["epoch"])):
                w.writerow([f"{row[c]:.6g}" if isinstance(row.get(c), float) else row.get(c, "") for c in columns])


def episode_stats(data: TensorDictBase, runs: int, workers: int) -> dict[str, torch.Tensor]:
    """Per run: sums over its episodes of success, subgoals, returns (the last step of each) of a
    rollout batch ``[runs * workers, max_steps]`` that holds one whole episode per env."""
    r, w = runs, workers
    nxt = data.get("next")
    done = nxt.get("done")
    if not bool(done[:, -1].all()) or int(done.sum()) != r * w:
        raise RuntimeError("a rollout batch must hold exactly one whole episode per env (max_steps steps)")
    last = nxt[:, -1]
    out = {"success": last.get("is_success").reshape(r, w).double().sum(-1)}
    shaped = "subgoal_count" in last.keys()
    out["subgoals"] = (last.get("subgoal_count").reshape(r, w).double().sum(-1) if shaped
                       else torch.zeros(r, dtype=torch.float64))
    shaped_ret = last.get("episode_reward").reshape(r, w).double().sum(-1)
    out["shaped_return"] = shaped_ret
    out["env_return"] = last.get("episode_env_reward").reshape(r, w).double().sum(-1) if shaped else shaped_ret
    return out
