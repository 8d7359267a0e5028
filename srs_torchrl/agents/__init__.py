"""Learners as TorchRL modules and loss modules (no training loop here)."""
from srs_torchrl.agents.actor_critic_loss import AC_VARIANTS, ActorCriticLoss
from srs_torchrl.agents.ddpg import (
    BaselinesDDPGLoss, ObservationNormalizer, RunMLP, ddpg_actor, ddpg_critic, exploration_policy,
)
from srs_torchrl.agents.fourier import FourierBasis
from srs_torchrl.agents.linear import LinearHead, linear_critic, softmax_actor
from srs_torchrl.agents.qtable import BoltzmannLogits, QTable, boltzmann_actor
from srs_torchrl.agents.sarsa_loss import SARSA_TARGETS, SARSALoss

__all__ = [
    "AC_VARIANTS", "ActorCriticLoss", "BaselinesDDPGLoss", "BoltzmannLogits", "FourierBasis", "LinearHead",
    "ObservationNormalizer", "QTable", "RunMLP", "SARSALoss", "SARSA_TARGETS", "boltzmann_actor", "ddpg_actor",
    "ddpg_critic", "exploration_policy", "linear_critic", "softmax_actor",
]
