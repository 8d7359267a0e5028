"""Learners as TorchRL modules and loss modules (no training loop here)."""
from srs_torchrl.agents.qtable import BoltzmannLogits, QTable, boltzmann_actor
from srs_torchrl.agents.sarsa_loss import SARSA_TARGETS, SARSALoss

__all__ = ["BoltzmannLogits", "QTable", "SARSALoss", "SARSA_TARGETS", "boltzmann_actor"]
