"""Kept for existing imports: the Collector loop is now :class:`srs_torchrl.training.engines.CollectorEngine`."""
from srs_torchrl.training.checkpoint import Interrupted, NonFiniteError
from srs_torchrl.training.engines import CollectorEngine as OnlineTrainer
from srs_torchrl.training.engines import TrainStats

__all__ = ["OnlineTrainer", "TrainStats", "Interrupted", "NonFiniteError"]
