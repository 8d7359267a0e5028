"""Environments written natively in torch, batched over independent runs."""
from srs_torchrl.envs.fourrooms import FOURROOMS_LAYOUT, FourRoomsEnv, parse_layout

__all__ = ["FOURROOMS_LAYOUT", "FourRoomsEnv", "parse_layout"]
