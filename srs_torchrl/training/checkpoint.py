"""Checkpoints of a training job: everything needed to continue bit-identically on CPU, and the
stops that write one (SIGINT) or keep the last one (a non-finite value)."""
from __future__ import annotations

import os
import signal
import time
from contextlib import contextmanager
from pathlib import Path

import torch

__all__ = ["Checkpointer", "Interrupted", "NonFiniteError", "catch_sigint", "env_generators"]


class Interrupted(Exception):
    """SIGINT stopped the job after its current batch; a checkpoint was written."""


class NonFiniteError(FloatingPointError):
    """A NaN or infinite value appeared in training; the last good checkpoint is kept."""


@contextmanager
def catch_sigint(enabled: bool = True):
    """Within the block, SIGINT appends to the yielded list instead of raising
    ``KeyboardInterrupt``, so a trainer can stop at a clean point (after a batch) with a
    checkpoint. Off the main thread (no signal handling there) the list stays empty."""
    flag: list = []
    previous = None
    if enabled:
        try:
            previous = signal.signal(signal.SIGINT, lambda *_: flag.append(True))
        except ValueError:  # not the main thread
            previous = None
    try:
        yield flag
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)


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
