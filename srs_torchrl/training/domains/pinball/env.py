"""The pinball env of a config: the map (a standard one or a file), noise, reward mode, physics."""
from __future__ import annotations

from omegaconf import DictConfig

from srs_torchrl.envs import PinballEnv

__all__ = ["build_pinball_env"]


def build_pinball_env(env_cfg: DictConfig, batch_size: int, device: str, seed: int) -> PinballEnv:
    from srs_torchrl.training.builders import pinball_map

    env = PinballEnv(batch_size=[batch_size], map=pinball_map(env_cfg.map), noise=env_cfg.noise,
                     reward_mode=env_cfg.reward_mode, device=device, backend=env_cfg.backend)
    env.set_seed(seed)
    return env
