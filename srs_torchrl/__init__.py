"""srs_torchrl: subgoal-based reward shaping for TorchRL."""
__version__ = "0.1.0"
