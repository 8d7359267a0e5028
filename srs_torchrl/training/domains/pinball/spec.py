"""The pinball job as data: one frozen spec built from the config, read by the builders of the
TorchRL modules and by the fused engine and its kernels alike (nothing is read back out of a
module or an optimizer)."""
from __future__ import annotations

from dataclasses import dataclass

from omegaconf import DictConfig

from srs_torchrl.training.domains.checks import EpisodeSpec, episode_fields, finite_rate

__all__ = ["PinballSpec", "pinball_spec"]


@dataclass(frozen=True)
class PinballSpec(EpisodeSpec):
    """The Fourier actor-critic on pinball: the budget (:class:`EpisodeSpec`), the learner's numbers and the env's."""

    actor_lr: float
    critic_lr: float
    order: int
    variant: str  # paper | advantage
    normalize_step: bool
    noise: float
    reward_mode: str


def pinball_spec(cfg: DictConfig, n_envs: int) -> PinballSpec:
    ag, env = cfg.agent, cfg.env
    common = episode_fields(cfg, n_envs)
    rate = {key: finite_rate(f"agent.{key}", common["lr"] if ag[key] is None else ag[key])
            for key in ("actor_lr", "critic_lr")}
    return PinballSpec(**common, actor_lr=rate["actor_lr"], critic_lr=rate["critic_lr"], order=int(ag.order),
                       variant=str(ag.variant), normalize_step=bool(ag.normalize_step), noise=float(env.noise),
                       reward_mode=str(env.reward_mode))
