"""A tabular action-value function with a leading run dimension, and its Boltzmann policy."""
from __future__ import annotations

import torch
from tensordict.nn import InteractionType, TensorDictModule, TensorDictSequential
from torch import nn
from torchrl.modules import ProbabilisticActor

from srs_torchrl.jit import njit

__all__ = ["QTable", "BoltzmannLogits", "GumbelCategorical", "boltzmann_actor", "gumbel_argmax", "gumbel_max",
           "gumbel_noise"]


def gumbel_max(logits: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
    """A sample of ``softmax(logits)`` from uniforms ``u`` (same shape): ``argmax(logits + G)``
    with ``G = -log(-log(u))``. ``u`` is clamped in place away from 0. The policy's
    ``GumbelCategorical.sample`` and the fused engine both draw ``u`` with ``torch.rand`` and
    call this.

    Examples:
        >>> gumbel_max(torch.tensor([[0.0, 50.0]]), torch.tensor([[0.5, 0.5]])).tolist()
        [1]
    """
    return (logits + gumbel_noise(u)).argmax(-1)


@njit
def gumbel_argmax(q, temperature, gumbel):  # pragma: no cover - compiled
    """:func:`gumbel_max` for one run (its numba twin): ``argmax(q / temperature + gumbel)`` in
    float32, the first of equals, given the noise ``gumbel_noise(u)`` that torch computed."""
    best, best_j = q[0] / temperature + gumbel[0], 0
    for j in range(1, q.shape[0]):
        x = q[j] / temperature + gumbel[j]
        if x > best:
            best, best_j = x, j
    return best_j


def gumbel_noise(u: torch.Tensor) -> torch.Tensor:
    """``G = -log(-log(u))`` of :func:`gumbel_max` (``u`` clamped in place away from 0).

    Examples:
        >>> round(gumbel_noise(torch.tensor([0.5])).item(), 4)
        0.3665
    """
    return -torch.log(-torch.log(u.clamp_(min=torch.finfo(u.dtype).tiny)))


class GumbelCategorical(torch.distributions.Categorical):
    """``Categorical(logits)`` that samples by the Gumbel-max trick.

    The same distribution (``argmax(logits + Gumbel noise)`` is an exact sample of
    ``softmax(logits)``), but a handful of element-wise ops instead of ``softmax`` and
    ``multinomial``: the policy call is a large share of each env step when every run's
    action row has only 4 entries. Argument validation is off for the same reason.

    Examples:
        >>> _ = torch.manual_seed(0)
        >>> GumbelCategorical(logits=torch.tensor([[0.0, 50.0]])).sample()
        tensor([1])
    """

    def __init__(self, logits=None, probs=None, validate_args=None):
        super().__init__(probs=probs, logits=logits, validate_args=False)

    def sample(self, sample_shape=torch.Size()):
        shape = torch.Size(sample_shape) + self.logits.shape
        u = torch.rand(shape, dtype=self.logits.dtype, device=self.logits.device)
        return gumbel_max(self.logits.expand(shape), u)


class QTable(nn.Module):
    """``Q[r, s, a]`` for ``runs`` independent learners; ``forward(state) -> Q[r, state, :]``.

    ``state`` is ``[R]`` or ``[R, ...]`` long (one state per run, optionally with extra dims such
    as time); the output has one more trailing dim of size ``num_actions``.

    Examples:
        >>> q = QTable(runs=2, num_states=5, num_actions=3)
        >>> q(torch.tensor([0, 4])).shape
        torch.Size([2, 3])
    """

    def __init__(self, runs: int, num_states: int, num_actions: int, init: float = 0.0):
        super().__init__()
        if runs < 1 or num_states < 1 or num_actions < 1:
            raise ValueError(f"QTable needs runs, num_states, num_actions >= 1, got {runs}, {num_states}, {num_actions}")
        self.table = nn.Parameter(torch.full((runs, num_states, num_actions), float(init)))

    @property
    def runs(self) -> int:
        return self.table.shape[0]

    def forward(self, state: torch.Tensor) -> torch.Tensor:
        state = state.long()
        run = torch.arange(self.runs, device=state.device).reshape(-1, *([1] * (state.ndim - 1)))
        return self.table[run, state]


class BoltzmannLogits(nn.Module):
    """``logits = Q / temperature`` (a softmax policy over action values)."""

    def __init__(self, temperature: float):
        super().__init__()
        if not temperature > 0:
            raise ValueError(f"temperature={temperature} must be > 0")
        self.temperature = float(temperature)

    def forward(self, action_value: torch.Tensor) -> torch.Tensor:
        return action_value / self.temperature


def boltzmann_actor(qtable: QTable, temperature: float, action_spec=None) -> ProbabilisticActor:
    """A ``ProbabilisticActor`` sampling ``action ~ softmax(Q(s, .) / temperature)``.

    Writes ``action_value``, ``logits`` and ``action`` into the tensordict.

    Examples:
        >>> from tensordict import TensorDict
        >>> actor = boltzmann_actor(QTable(2, 5, 4), temperature=1.0)
        >>> actor(TensorDict({"observation": torch.tensor([0, 3])}, [2]))["action"].shape
        torch.Size([2])
    """
    module = TensorDictSequential(
        TensorDictModule(qtable, in_keys=["observation"], out_keys=["action_value"]),
        TensorDictModule(BoltzmannLogits(temperature), in_keys=["action_value"], out_keys=["logits"]),
    )
    return ProbabilisticActor(
        module,
        in_keys=["logits"],
        out_keys=["action"],
        distribution_class=GumbelCategorical,
        spec=action_spec,
        return_log_prob=False,
        # A softmax policy samples, also outside a collector (tensordict's default is the mode).
        default_interaction_type=InteractionType.RANDOM,
    )
