"""What every domain's spec shares: its common fields and the value checks (one rule each)."""
from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["EpisodeSpec", "episode_fields", "finite_rate"]


@dataclass(frozen=True)
class EpisodeSpec:
    """The fields of every episode-budget spec (a domain's spec adds its learner's and env's)."""

    n_envs: int  # runs x series: one env per independent run
    episodes: int
    max_steps: int | None  # the time limit (a truncation)
    gamma: float
    lr: float  # agent.lr (pinball: the actor's and the critic's unless they are given)
    init: float  # the learner's initial weights
    device: str


def finite_rate(key: str, value) -> float:
    """``value`` as a float, or a ``ValueError`` naming ``key``: a step size, a discount or an
    eta must be a finite number >= 0."""
    v = float(value)
    if not math.isfinite(v) or v < 0:
        raise ValueError(f"{key}={value}: expected a finite number >= 0")
    return v


def episode_fields(cfg, n_envs: int) -> dict:
    """The :class:`EpisodeSpec` fields of a config (``n_envs``: its envs, one per independent run)."""
    return dict(n_envs=n_envs, episodes=int(cfg.episodes) if cfg.episodes is not None else 0,
                max_steps=cfg.env.max_steps, gamma=finite_rate("agent.gamma", cfg.agent.gamma),
                lr=finite_rate("agent.lr", cfg.agent.lr), init=float(cfg.agent.init), device=str(cfg.device))
