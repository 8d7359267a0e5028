"""The SARSA learner's TorchRL modules, built from the spec: a Q table, the Boltzmann actor,
``SARSALoss`` and plain SGD (one SGD step on the summed squared TD error is the tabular update)."""
from __future__ import annotations

import torch
from torchrl.envs import EnvBase

from srs_torchrl.agents import QTable, SARSALoss, boltzmann_actor
from srs_torchrl.training.domains.fourrooms.spec import FourRoomsSpec

__all__ = ["build_sarsa"]


def build_sarsa(spec: FourRoomsSpec, env: EnvBase):
    """``(policy, loss, optimizer)`` of tabular SARSA over ``env``'s finite states, one table per env."""
    base = env.base_env
    qtable = QTable(spec.n_envs, base.n_states, base.n_actions, init=spec.init).to(spec.device)
    policy = boltzmann_actor(qtable, spec.temperature, env.action_spec)
    loss = SARSALoss(qtable, target=spec.target, temperature=spec.temperature)
    loss.make_value_estimator(gamma=spec.gamma)
    optimizer = torch.optim.SGD(qtable.parameters(), lr=spec.lr)
    return policy, loss, optimizer
