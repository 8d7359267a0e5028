"""The four-rooms job as data: one frozen spec built from the config, read by the builders of
the TorchRL modules and by the fused engine and its kernel alike (nothing is read back out of a
module or an optimizer)."""
from __future__ import annotations

from dataclasses import dataclass

from omegaconf import DictConfig

from srs_torchrl.envs.fourrooms import parse_layout, resolve_goal
from srs_torchrl.training.domains.checks import EpisodeSpec, episode_fields
from srs_torchrl.training.domains.fourrooms.env import layout_text

__all__ = ["FourRoomsSpec", "fourrooms_spec", "SARSA_FUSED_TARGETS"]

#: The SARSA targets the fused engine implements.
SARSA_FUSED_TARGETS = ("sarsa", "expected")


@dataclass(frozen=True)
class FourRoomsSpec(EpisodeSpec):
    """Tabular SARSA on four-rooms: the budget (:class:`EpisodeSpec`), the learner's numbers and the env's."""

    temperature: float
    target: str  # sarsa | expected | fresh
    slip: float
    slip_mode: str
    goal_reward: float
    start: int
    goal: int  # resolved by envs.fourrooms.resolve_goal, as FourRoomsEnv resolves it


def fourrooms_spec(cfg: DictConfig, n_envs: int) -> FourRoomsSpec:
    ag, env = cfg.agent, cfg.env
    goal = resolve_goal(parse_layout(layout_text(env))[0].shape[0], env.goal)  # FourRoomsEnv's rule
    return FourRoomsSpec(**episode_fields(cfg, n_envs), temperature=float(ag.temperature), target=str(ag.target),
                         slip=float(env.slip), slip_mode=str(env.slip_mode), goal_reward=float(env.goal_reward),
                         start=int(env.start), goal=goal)
