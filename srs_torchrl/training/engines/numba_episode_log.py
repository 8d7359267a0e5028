"""What the numba kernels of the fused engines share: writing a finished episode into the
preallocated :class:`~srs_torchrl.training.episode_log.EpisodeLog` arrays (its ``data`` columns
and ``filled``, as numpy views), from inside a compiled per-run loop."""
from __future__ import annotations

try:  # numba is a dependency; the guard only keeps the torch kernels usable without it
    from numba import njit
except ImportError:  # pragma: no cover
    njit = None

__all__ = ["write_episode"]


def _write_episode(log_steps, log_term, log_env_ret, log_shaped_ret, log_subgoals, filled, run, col, steps, terminated,
                   env_ret, shaped_ret, subgoals):  # pragma: no cover - compiled
    """Episode ``col + 1`` of env ``run``: one cell of each column, and the run's count of rows."""
    log_steps[run, col] = steps
    log_term[run, col] = 1 if terminated else 0
    log_env_ret[run, col] = env_ret
    log_shaped_ret[run, col] = shaped_ret
    log_subgoals[run, col] = subgoals
    filled[run] = col + 1


write_episode = njit(cache=True, nogil=True)(_write_episode) if njit is not None else None
