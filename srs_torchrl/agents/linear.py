"""Linear heads over features with a leading run dimension, and the softmax actor / critic built on them."""
from __future__ import annotations

import torch
from tensordict.nn import InteractionType, TensorDictModule, TensorDictSequential
from torch import nn
from torchrl.modules import ProbabilisticActor

from srs_torchrl.agents.fixed_order import per_run_matmul, per_run_outer_sum
from srs_torchrl.agents.linear_actor_critic import linear_values
from srs_torchrl.agents.qtable import GumbelCategorical

__all__ = ["LinearHead", "linear_critic", "softmax_actor"]


class _BatchedLinear(torch.autograd.Function):
    """``x [R, T, F] @ w [R, F, A]`` per run, forward and backward in
    :mod:`~srs_torchrl.agents.fixed_order`'s position-independent form (the fused engine's
    numbers: a run's result does not depend on its batch position)."""

    @staticmethod
    def forward(ctx, x: torch.Tensor, w: torch.Tensor) -> torch.Tensor:
        ctx.save_for_backward(x, w)
        return per_run_matmul(x, w)

    @staticmethod
    def backward(ctx, grad: torch.Tensor):
        x, w = ctx.saved_tensors
        grad_x = per_run_matmul(grad, w.transpose(1, 2)) if ctx.needs_input_grad[0] else None
        grad_w = per_run_outer_sum(x, grad) if ctx.needs_input_grad[1] else None
        return grad_x, grad_w


class LinearHead(nn.Module):
    """``out[r, ..., a] = sum_f features[r, ..., f] * weight[r, f, a]`` for ``runs`` independent learners.

    The weight is ``[R, F, A]``; the features' leading dim is the run (``[R, F]`` or
    ``[R, T, F]``, e.g. several steps of each run). No bias: the Fourier basis has a constant
    feature.

    Args:
        runs: number of independent learners ``R``.
        in_features: ``F``.
        out_features: ``A`` (the actions for an actor or an action-value critic, 1 for a state value).
        init: initial value of every weight.

    Examples:
        >>> head = LinearHead(runs=2, in_features=3, out_features=5)
        >>> head(torch.ones(2, 3)).shape, head(torch.ones(2, 7, 3)).shape
        (torch.Size([2, 5]), torch.Size([2, 7, 5]))
    """

    def __init__(self, runs: int, in_features: int, out_features: int, init: float = 0.0):
        super().__init__()
        if runs < 1 or in_features < 1 or out_features < 1:
            raise ValueError(f"LinearHead needs runs, in_features, out_features >= 1, got {runs}, {in_features}, "
                             f"{out_features}")
        self.weight = nn.Parameter(torch.full((runs, in_features, out_features), float(init)))

    @property
    def runs(self) -> int:
        return self.weight.shape[0]

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        r, f, a = self.weight.shape
        if features.shape[0] != r or features.shape[-1] != f:
            raise ValueError(f"features of shape {tuple(features.shape)} do not match the head's [runs={r}, ..., "
                             f"features={f}]")
        if not torch.is_grad_enabled() or not self.weight.requires_grad:
            return linear_values(features, self.weight)  # the fused engine's numbers
        flat = features.to(self.weight.dtype).reshape(r, -1, f)
        return _BatchedLinear.apply(flat, self.weight).reshape(*features.shape[:-1], a)


def _featurized(basis: nn.Module, head: LinearHead, out_key: str, in_key="observation") -> TensorDictSequential:
    # The features are computed inside the module from the observation, so the collector, the
    # trainer's fresh actions and the loss all see the same function of the raw state.
    return TensorDictSequential(
        TensorDictModule(basis, in_keys=[in_key], out_keys=["features"]),
        TensorDictModule(head, in_keys=["features"], out_keys=[out_key]),
    )


def softmax_actor(basis: nn.Module, head: LinearHead, action_spec=None, in_key="observation") -> ProbabilisticActor:
    """A ``ProbabilisticActor`` sampling ``action ~ softmax(theta_r^T phi(s))`` (temperature 1).

    Writes ``features``, ``logits`` and ``action``.

    Examples:
        >>> from tensordict import TensorDict
        >>> from srs_torchrl.agents.fourier import FourierBasis
        >>> basis = FourierBasis([0.0, 0.0], [1.0, 1.0], order=1)
        >>> actor = softmax_actor(basis, LinearHead(2, basis.num_features, 5))
        >>> actor(TensorDict({"observation": torch.rand(2, 2)}, [2]))["action"].shape
        torch.Size([2])
    """
    return ProbabilisticActor(
        _featurized(basis, head, "logits", in_key),
        in_keys=["logits"],
        out_keys=["action"],
        distribution_class=GumbelCategorical,  # softmax(logits), sampled by the Gumbel-max trick
        spec=action_spec,
        return_log_prob=False,
        default_interaction_type=InteractionType.RANDOM,  # a softmax policy samples
    )


def linear_critic(basis: nn.Module, head: LinearHead, out_key: str = "action_value",
                  in_key="observation") -> TensorDictSequential:
    """A critic ``w_r^T phi(s)``: ``Q(s, .)`` under ``action_value`` (head with A outputs) or
    ``V(s)`` under ``state_value`` (head with 1 output).

    Examples:
        >>> from tensordict import TensorDict
        >>> from srs_torchrl.agents.fourier import FourierBasis
        >>> basis = FourierBasis([0.0], [1.0], order=2)
        >>> critic = linear_critic(basis, LinearHead(3, basis.num_features, 1), "state_value")
        >>> critic(TensorDict({"observation": torch.rand(3, 1)}, [3]))["state_value"].shape
        torch.Size([3, 1])
    """
    return _featurized(basis, head, out_key, in_key)
