"""Checkpoints of a training job: everything needed to continue bit-identically on CPU."""
from __future__ import annotations

import os
import time
from pathlib import Path

import torch

__all__ = ["Checkpointer", "env_generators"]


def env_generators(env) -> dict[str, torch.Generator]:
    """The ``torch.Generator`` attributes of an env (its own RNG streams), by name."""
    return {k: v for k, v in vars(env).items() if isinstance(v, torch.Generator)}


class Checkpointer:
    """Writes ``<job>/ckpt/last.pt`` atomically every ``interval_s`` seconds (and on demand).

    A write goes to a temporary file that is renamed over the last one, so a job killed at any
    moment leaves the previous complete checkpoint in place.

    Examples:
        >>> import tempfile
        >>> c = Checkpointer(tempfile.mkdtemp(), interval_s=0.0)
        >>> c.save({"x": torch.ones(2)}); c.load()["x"].tolist()
        [1.0, 1.0]
    """

    def __init__(self, job_dir: str | Path, interval_s: float):
        if interval_s < 0:
            raise ValueError(f"checkpoint interval {interval_s} s must be >= 0")
        self.dir = Path(job_dir) / "ckpt"
        self.path = self.dir / "last.pt"
        self.interval_s = float(interval_s)
        self._last = time.monotonic()

    def due(self) -> bool:
        return time.monotonic() - self._last >= self.interval_s

    def save(self, state: dict) -> None:
        self.dir.mkdir(parents=True, exist_ok=True)
        tmp = self.path.with_suffix(".tmp")
        torch.save(state, tmp)
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
        os.replace(tmp, self.path)
        self._last = time.monotonic()

    def exists(self) -> bool:
        return self.path.is_file()

    def load(self) -> dict:
        if not self.exists():
            raise ValueError(f"{self.dir.parent}: no checkpoint at {self.path}")
        return torch.load(self.path, weights_only=False)
