"""``SARSALoss``: tabular SARSA as a TorchRL loss module."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.objectives import LossModule

from srs_torchrl.agents.qtable import QTable
from srs_torchrl.agents.td0 import TD0Keys, TD0TargetMixin
from srs_torchrl.jit import njit

__all__ = ["SARSALoss", "SARSA_TARGETS", "sgd_step_one", "softmax_mean_one", "td0_target", "td0_target_one"]

#: ``sarsa``: Q(s', a') with a' the action executed next (true SARSA).
#: ``expected``: sum_a' pi(a'|s') Q(s', a') (expected SARSA).
#: ``fresh``: Q(s', a') with a' freshly sampled from pi(.|s') (the authors' code).
SARSA_TARGETS = ("sarsa", "expected", "fresh")


def td0_target(reward: torch.Tensor, next_value: torch.Tensor, terminated: torch.Tensor, gamma: float) -> torch.Tensor:
    """The one-step TD target ``r + gamma * v' * (1 - terminated)`` (a truncation bootstraps).

    The SARSA and actor-critic losses and the fused engine all compute their target here; the
    TD error is ``target - v``.

    Examples:
        >>> td0_target(torch.tensor([0.5]), torch.tensor([2.0]), torch.tensor([False]), 0.5)
        tensor([1.5000])
    """
    return reward + gamma * torch.where(terminated, torch.zeros_like(next_value), next_value)


@njit
def td0_target_one(reward, next_value, terminated, gamma):  # pragma: no cover - compiled
    """:func:`td0_target` for one transition (its numba twin), in the arguments' precision."""
    if terminated:
        return reward + gamma * np.float32(0.0)
    return reward + gamma * next_value


@njit
def softmax_mean_one(q, temperature):  # pragma: no cover - compiled
    """``sum_a softmax(q / temperature)_a q_a`` (:meth:`SARSALoss.next_value` of ``expected``,
    its numba twin), in float64."""
    n = q.shape[0]
    top = q[0]
    for j in range(1, n):
        if q[j] > top:
            top = q[j]
    total, acc = 0.0, 0.0
    for j in range(n):
        w = math.exp((np.float64(q[j]) - top) / temperature)
        total += w
        acc += w * q[j]
    return acc / total


@njit
def sgd_step_one(q, td, lr, fused):  # pragma: no cover - compiled
    """The SGD step on :class:`SARSALoss` for one entry, ``q + lr * td`` in float32, rounded as
    torch's ``q.add(td, alpha=lr)`` rounds on this CPU: once (``fused``, a fused multiply-add;
    float64 holds ``lr * td`` exactly) or twice."""
    lr32 = np.float32(lr)
    if fused:
        return np.float32(np.float64(q) + np.float64(lr32) * np.float64(td))
    return q + lr32 * td


class SARSALoss(TD0TargetMixin, LossModule):
    """Half the squared SARSA TD error, summed over runs (and any other batch dims).

    The gradient of ``0.5 * (y - Q(s, a))**2`` with ``y`` detached is ``-(y - Q(s, a))``, so one
    plain SGD step with learning rate ``alpha`` on this loss is exactly the tabular update
    ``Q(s, a) += alpha * (r + gamma * Q(s', a') * (1 - terminated) - Q(s, a))`` for every run at
    once (summing, not averaging, keeps each run's step size ``alpha``). Truncated transitions
    bootstrap: only ``terminated`` stops the target.

    Args:
        qtable: the :class:`QTable`.
        target: one of :data:`SARSA_TARGETS`.
        temperature: the Boltzmann temperature, used by the ``expected`` and ``fresh`` targets.

    Examples:
        >>> loss = SARSALoss(QTable(runs=1, num_states=3, num_actions=2))
        >>> loss.make_value_estimator(gamma=0.9)
        >>> td = TensorDict({"observation": torch.tensor([0]), "action": torch.tensor([1]),
        ...     "next": {"observation": torch.tensor([2]), "action": torch.tensor([0]),
        ...              "reward": torch.ones(1, 1), "terminated": torch.zeros(1, 1, dtype=torch.bool)}}, [1])
        >>> loss(td)["loss_qvalue"]
        tensor(0.5000, grad_fn=<MulBackward0>)
    """

    @dataclass
    class _AcceptedKeys(TD0Keys):
        """Tensordict keys read by the loss (:class:`~srs_torchrl.agents.td0.TD0Keys`); change them
        with ``set_keys``."""

    tensor_keys: _AcceptedKeys
    default_keys = _AcceptedKeys
    qtable: QTable

    def __init__(self, qtable: QTable, target: str = "sarsa", temperature: float = 1.0):
        super().__init__()
        if target not in SARSA_TARGETS:
            raise ValueError(f"target={target!r}: expected one of {SARSA_TARGETS}")
        if target != "sarsa" and not temperature > 0:
            raise ValueError(f"temperature={temperature} must be > 0")
        self.qtable = qtable
        self.target = target
        self.temperature = float(temperature)
        self.gamma = 0.99
        self.generator: torch.Generator | None = None


    def next_value(self, q_next: torch.Tensor, next_action: torch.Tensor | None) -> torch.Tensor:
        """The bootstrap value at s' under the chosen target rule."""
        if self.target == "expected":
            return (torch.softmax(q_next / self.temperature, -1) * q_next).sum(-1)
        if self.target == "fresh":
            probs = torch.softmax(q_next / self.temperature, -1).reshape(-1, q_next.shape[-1])
            a = torch.multinomial(probs, 1, generator=self.generator).reshape(q_next.shape[:-1])
            return q_next.gather(-1, a.unsqueeze(-1)).squeeze(-1)
        if next_action is None:
            raise KeyError("target='sarsa' needs the executed next action at ('next', action)")
        return q_next.gather(-1, next_action.long().unsqueeze(-1)).squeeze(-1)

    def forward(self, tensordict: TensorDictBase) -> TensorDict:
        keys = self.tensor_keys
        obs = tensordict.get(keys.observation)
        action = tensordict.get(keys.action).long()
        nxt = tensordict.get("next")
        q = self.qtable(obs).gather(-1, action.unsqueeze(-1)).squeeze(-1)
        with torch.no_grad():
            q_next = self.qtable(nxt.get(keys.observation))
            next_action = nxt.get(keys.action, None) if self.target == "sarsa" else None
            v_next = self.next_value(q_next, next_action)
            reward = nxt.get(keys.reward).reshape(q.shape)
            terminated = nxt.get(keys.terminated).reshape(q.shape)
            target = td0_target(reward, v_next, terminated, self.gamma)
        td_error = target - q
        mask = tensordict.get(keys.mask, None)
        if mask is not None:
            td_error = torch.where(mask.reshape(q.shape), td_error, torch.zeros_like(td_error))
        loss = 0.5 * (td_error**2).sum()
        return TensorDict(
            {"loss_qvalue": loss, "td_error": td_error.detach().abs(), "target_value": target.detach()},
            batch_size=[],
        )
