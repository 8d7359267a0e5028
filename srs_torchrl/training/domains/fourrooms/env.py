"""The four-rooms env of a config: the layout (the paper's or a file), start, goal, slip."""
from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig

from srs_torchrl.envs import FOURROOMS_LAYOUT, FourRoomsEnv

__all__ = ["build_fourrooms_env", "layout_text"]


def layout_text(env_cfg: DictConfig) -> str:
    """The grid of ``env.layout`` (a text file), or the paper's four-rooms grid when it is null."""
    if env_cfg.layout is None:
        return FOURROOMS_LAYOUT
    path = Path(env_cfg.layout)
    if not path.is_file():
        raise ValueError(f"env.layout={env_cfg.layout!r}: no such file")
    return path.read_text()


def build_fourrooms_env(env_cfg: DictConfig, batch_size: int, device: str, seed: int) -> FourRoomsEnv:
    env = FourRoomsEnv(
        batch_size=[batch_size], layout=layout_text(env_cfg), start=env_cfg.start, goal=env_cfg.goal, slip=env_cfg.slip,
        slip_mode=env_cfg.slip_mode, goal_reward=env_cfg.goal_reward, device=device,
    )
    env.set_seed(seed)
    return env
