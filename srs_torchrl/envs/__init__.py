"""Environments written natively in torch, batched over independent runs."""
from srs_torchrl.envs.fourrooms import FOURROOMS_LAYOUT, FourRoomsEnv, parse_layout
from srs_torchrl.envs.pinball import PinballEnv
from srs_torchrl.envs.pinball_map import STANDARD_MAPS, PinballMap

__all__ = ["FOURROOMS_LAYOUT", "FourRoomsEnv", "PinballEnv", "PinballMap", "STANDARD_MAPS", "parse_layout"]
