"""The pinball job as data: one frozen spec built from the config, read by the builders of the
TorchRL modules and by the fused engine and its kernels alike (nothing is read back out of a
module or an optimizer)."""
from __future__ import annotations

from dataclasses import dataclass

from omegaconf import DictConfig

from srs_torchrl.training.domains.checks import finite_rate

__all__ = ["PinballSpec", "pinball_spec"]


@dataclass(frozen=True)
class PinballSpec:
    """The Fourier actor-critic on pinball: the budget, the learner's numbers and the env's."""

    n_envs: int
    episodes: int
    max_steps: int | None
    lr: float  # agent.lr (the actor's and the critic's unless given)
    actor_lr: float
    critic_lr: float
    gamma: float
    order: int
    variant: str  # paper | advantage
    normalize_step: bool
    init: float
    noise: float
    reward_mode: str
    device: str = "cpu"


def pinball_spec(cfg: DictConfig, n_envs: int) -> PinballSpec:
    ag, env = cfg.agent, cfg.env
    rate = {key: finite_rate(f"agent.{key}", ag.lr if ag[key] is None else ag[key]) for key in ("actor_lr", "critic_lr")}
    return PinballSpec(
        n_envs=n_envs, episodes=int(cfg.episodes) if cfg.episodes is not None else 0, max_steps=env.max_steps,
        lr=finite_rate("agent.lr", ag.lr), actor_lr=rate["actor_lr"], critic_lr=rate["critic_lr"], gamma=finite_rate("agent.gamma", ag.gamma),
        order=int(ag.order), variant=str(ag.variant), normalize_step=bool(ag.normalize_step), init=float(ag.init),
        noise=float(env.noise), reward_mode=str(env.reward_mode), device=str(cfg.device))
