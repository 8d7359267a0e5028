"""The one-step actor-critic update of linear heads in closed form, as a pure function of tensors.

For a softmax actor ``pi = softmax(phi^T theta)`` and a linear critic ``phi^T w`` the gradients
of :class:`~srs_torchrl.agents.ActorCriticLoss`'s two losses are known in closed form::

    d loss_critic / d w[:, a]  = -k d phi(s)                       (paper: the column of a)
    d loss_actor  / d theta[:, b] = -k G (1[b = a] - pi(b | s)) phi(s)

``ActorCriticLoss`` hands these to autograd for linear heads (so ``loss.backward()`` then SGD
is the textbook update), and the fused pinball engine applies the same numbers directly: both
call :func:`linear_actor_critic_gradients`.
"""
from __future__ import annotations

import torch

from srs_torchrl.agents.fixed_order import per_run_matmul, per_run_outer_sum
from srs_torchrl.agents.sarsa_loss import td0_target

__all__ = ["linear_values", "linear_actor_critic_gradients", "PrecomputedGradient"]


def linear_values(features: torch.Tensor, weight: torch.Tensor) -> torch.Tensor:
    """``out[r, ..., a] = sum_f features[r, ..., f] * weight[r, f, a]`` (a matmul per run).

    ``LinearHead`` and the fused engine compute every linear output here, with
    :func:`~srs_torchrl.agents.fixed_order.per_run_matmul`: a run's outputs are the same bits at
    any batch position and memory offset, so the engines agree however they arrange the runs.
    (``torch.bmm`` is not: MKL rounds some rows differently by their address on AVX2 CPUs.)

    Examples:
        >>> linear_values(torch.ones(2, 3), torch.ones(2, 3, 4)).shape
        torch.Size([2, 4])
    """
    r, f, a = weight.shape
    flat = features.to(weight.dtype).reshape(r, -1, f)
    return per_run_matmul(flat, weight).reshape(*features.shape[:-1], a)


def linear_actor_critic_gradients(phi, phi_next, theta, w, action, next_action, reward, terminated, gamma: float,
                                  variant: str = "paper", normalize_step: bool = False, mask=None) -> dict:
    """Gradients of the actor-critic losses for linear heads, and the quantities around them.

    Args:
        phi, phi_next: ``[R, T, F]`` features of ``s`` and ``s'``.
        theta: ``[R, F, A]`` actor weights; ``w``: ``[R, F, A]`` (paper) or ``[R, F, 1]`` critic weights.
        action, next_action: ``[R, T]`` ``a`` and the executed ``a'`` (paper).
        reward, terminated: ``[R, T]``.
        gamma: the discount; variant: ``paper`` or ``advantage``; normalize_step: ``k = 1 / ||phi||``.
        mask: optional ``[R, T]`` bool, transitions that count.

    Returns:
        ``grad_actor`` ``[R, F, A]``, ``grad_critic`` like ``w``, ``td_error``, ``target``,
        ``weight`` (``k``, 0 where masked), ``value``, ``signal`` (``G``), ``logits``.

    Examples:
        >>> g = linear_actor_critic_gradients(torch.ones(1, 1, 2), torch.ones(1, 1, 2), torch.zeros(1, 2, 3),
        ...     torch.zeros(1, 2, 3), torch.tensor([[1]]), torch.tensor([[0]]), torch.ones(1, 1),
        ...     torch.tensor([[False]]), 0.9)
        >>> g["td_error"].tolist(), g["grad_critic"][0, :, 1].tolist()
        ([[1.0]], [-1.0, -1.0])
    """
    logits = linear_values(phi, theta)
    q = linear_values(phi, w)
    q_next = linear_values(phi_next, w)
    if variant == "paper":
        value = q.gather(-1, action.long().unsqueeze(-1)).squeeze(-1)
        v_next = q_next.gather(-1, next_action.long().unsqueeze(-1)).squeeze(-1)
    else:
        value, v_next = q[..., 0], q_next[..., 0]
    target = td0_target(reward.to(value.dtype), v_next, terminated, gamma)
    td = target - value
    weight = torch.ones_like(td)
    if normalize_step:
        weight = 1.0 / phi.to(value.dtype).norm(dim=-1).clamp_min(torch.finfo(value.dtype).tiny)
    if mask is not None:
        weight = torch.where(mask, weight, torch.zeros_like(weight))
    signal = value if variant == "paper" else td
    pi = torch.softmax(logits, -1)
    onehot = torch.nn.functional.one_hot(action.long(), logits.shape[-1]).to(pi.dtype)
    dlogits = -(weight * signal).unsqueeze(-1) * (onehot - pi)
    dq = -(weight * td).unsqueeze(-1)
    if variant == "paper":
        dq = onehot * dq
    return {"grad_actor": per_run_outer_sum(phi.to(theta.dtype), dlogits), "grad_critic": per_run_outer_sum(phi.to(w.dtype), dq),
            "td_error": td, "target": target, "weight": weight, "value": value, "signal": signal, "logits": logits}


class PrecomputedGradient(torch.autograd.Function):
    """``apply(loss, param, grad)``: returns ``loss``; its backward gives ``param`` the gradient ``grad``.

    A loss whose gradient is known in closed form keeps autograd's interface
    (``loss.backward()``, any optimizer) and the exact numbers of the closed form.

    Examples:
        >>> p = torch.nn.Parameter(torch.zeros(2))
        >>> PrecomputedGradient.apply(torch.tensor(3.0), p, torch.tensor([1.0, 2.0])).backward()
        >>> p.grad.tolist()
        [1.0, 2.0]
    """

    @staticmethod
    def forward(ctx, loss, param, grad):
        ctx.save_for_backward(grad)
        return loss.detach().clone()

    @staticmethod
    def backward(ctx, grad_output):
        (grad,) = ctx.saved_tensors
        return None, grad * grad_output, None
