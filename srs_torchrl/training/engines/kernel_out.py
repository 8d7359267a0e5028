"""What the numba kernels of the fused engines report, in one layout: the ``out`` array (float64
``[OUT_SIZE]``) that a block kernel fills, and the NaN stop built from it.

A kernel stops at the first non-finite value *in time*: when run ``i`` fails at step ``k`` of
the block, the runs after it are stepped only up to ``k`` (a run before it has already done
its steps without one), and an earlier failure replaces it; at equal steps the lower run wins.
So every engine names the same failure: the run's 1-based env step and the run.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from srs_torchrl.jit import njit
from srs_torchrl.training.checkpoint import NonFiniteError

__all__ = ["OUT_BATCHED", "OUT_EPISODES", "OUT_ERROR", "OUT_SIZE", "OUT_SLOT", "OUT_STEP", "OUT_STEPS", "OUT_TD_SUM",
           "OUT_VALUE", "RunCounters", "record_failure", "raise_failure"]

OUT_STEPS = 0     # env steps learned in the block
OUT_EPISODES = 1  # episodes ended
OUT_TD_SUM = 2    # sum of |TD error|
OUT_BATCHED = 3   # batched steps: the most steps any run made in the block
OUT_ERROR = 4     # 0, or the code of the first non-finite value (the kernel's names)
OUT_SLOT = 5      # its slot in the batch
OUT_STEP = 6      # its step in the block (0-based)
OUT_VALUE = 7     # the value
OUT_SIZE = 8


class RunCounters(NamedTuple):
    """The per-slot episode counters every kernel updates in place (numpy views of the engine's
    loop tensors): the shaping state, the episode's steps and returns, the episodes done."""

    node: np.ndarray
    count: np.ndarray
    phi: np.ndarray
    steps: np.ndarray
    ep_ret: np.ndarray
    ep_env_ret: np.ndarray
    episodes_done: np.ndarray


@njit
def record_failure(out, code, slot, step, value):  # pragma: no cover - compiled
    """Keeps the earliest failure (see the module docstring); returns the step limit for the
    runs after ``slot``."""
    if out[OUT_ERROR] == 0.0 or step < out[OUT_STEP]:
        out[OUT_ERROR], out[OUT_SLOT], out[OUT_STEP], out[OUT_VALUE] = code, slot, step, value
    return int(out[OUT_STEP])


def raise_failure(out, names: dict, idx, steps_before: int) -> None:
    """Raises the NaN stop a kernel reported (if it did): ``non-finite <name> (<value>) at step
    <the run's 1-based env step> of run <env index>``; ``steps_before`` are the batched steps
    before the block (every run still learning made them all)."""
    if out[OUT_ERROR] == 0.0:
        return
    run, step = int(idx[int(out[OUT_SLOT])]), steps_before + int(out[OUT_STEP]) + 1
    raise NonFiniteError(f"non-finite {names[int(out[OUT_ERROR])]} ({out[OUT_VALUE]}) at step {step} of run {run}")
