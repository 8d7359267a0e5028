"""The four-rooms job as data: one frozen spec built from the config, read by the builders of
the TorchRL modules and by the fused engine and its kernel alike (nothing is read back out of a
module or an optimizer)."""
from __future__ import annotations

from dataclasses import dataclass

from omegaconf import DictConfig

from srs_torchrl.training.domains.checks import finite_rate

__all__ = ["FourRoomsSpec", "fourrooms_spec", "SARSA_FUSED_TARGETS"]

#: The SARSA targets the fused engine implements.
SARSA_FUSED_TARGETS = ("sarsa", "expected")


@dataclass(frozen=True)
class FourRoomsSpec:
    """Tabular SARSA on four-rooms: the budget, the learner's numbers and the env's."""

    n_envs: int  # runs x series: one env per independent run
    episodes: int
    max_steps: int | None  # the time limit (a truncation)
    lr: float
    gamma: float
    temperature: float
    target: str  # sarsa | expected | fresh
    init: float
    slip: float
    slip_mode: str
    goal_reward: float
    device: str = "cpu"


def fourrooms_spec(cfg: DictConfig, n_envs: int) -> FourRoomsSpec:
    ag, env = cfg.agent, cfg.env
    return FourRoomsSpec(
        n_envs=n_envs, episodes=int(cfg.episodes) if cfg.episodes is not None else 0, max_steps=env.max_steps,
        lr=finite_rate("agent.lr", ag.lr), gamma=finite_rate("agent.gamma", ag.gamma),
        temperature=float(ag.temperature), target=str(ag.target), init=float(ag.init), slip=float(env.slip),
        slip_mode=str(env.slip_mode), goal_reward=float(env.goal_reward), device=str(cfg.device))
