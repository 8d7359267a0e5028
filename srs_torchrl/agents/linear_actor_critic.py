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

import math
from typing import NamedTuple

import torch

from srs_torchrl.agents.fixed_order import per_run_matmul, per_run_outer_sum
from srs_torchrl.agents.sarsa_loss import td0_target, td0_target_one
from srs_torchrl.jit import njit

__all__ = ["linear_values", "linear_actor_critic_gradients", "PrecomputedGradient", "LinearACRates", "ac_update",
           "softmax_sample", "softmax_weights"]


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


class LinearACRates(NamedTuple):
    """The numbers of the actor-critic update (from the domain's spec), for :func:`ac_update`."""

    gamma: float
    actor_lr: float
    critic_lr: float
    paper: bool  # variant == "paper": a Q(s, a) critic, the actor weighted by Q
    normalize: bool  # normalize_step: the steps divided by ||phi(s)||_2


@njit
def softmax_weights(logits, out):  # pragma: no cover - compiled
    """``out = exp(logits - max(logits))``; returns their sum (the softmax is ``out / sum``)."""
    n = logits.shape[0]
    mx = logits[0]
    for b in range(1, n):
        if logits[b] > mx:
            mx = logits[b]
    total = 0.0
    for b in range(n):
        out[b] = math.exp(logits[b] - mx)
        total += out[b]
    return total


@njit
def softmax_sample(logits, u, tmp):  # pragma: no cover - compiled
    """An index drawn from ``softmax(logits)`` with the uniform ``u`` in [0, 1) (inverse CDF)."""
    n = logits.shape[0]
    threshold = u * softmax_weights(logits, tmp)
    c = 0.0
    for b in range(n):
        c += tmp[b]
        if threshold < c:
            return b
    return n - 1


@njit
def ac_update(th, wv, phi, a, a_prime, logits, pi, value, v_next, reward, terminated, rates):  # pragma: no cover
    """One run's actor-critic step in place (the numba twin of :func:`linear_actor_critic_gradients`
    and the SGD step on its output); returns the TD error. ``rates``: :class:`LinearACRates`.

    ``logits`` are the actor's at ``s`` (before the step), ``pi`` is scratch, ``value`` the
    critic's ``Q(s, a)`` (``V(s)``: advantage), ``v_next`` its value of ``s'`` (``Q(s', a')``)."""
    n_f, n_a = th.shape
    actor_lr, critic_lr, paper = rates.actor_lr, rates.critic_lr, rates.paper
    td = td0_target_one(reward, v_next, terminated, rates.gamma) - value
    k = 1.0
    if rates.normalize:
        sq = 0.0
        for f in range(n_f):
            sq += phi[f] * phi[f]
        k = 1.0 / max(math.sqrt(sq), 2.2250738585072014e-308)
    signal = value if paper else td
    total = softmax_weights(logits, pi)
    for b in range(n_a):  # pi becomes -lr * dloss/dlogits = lr k G (1[b = a] - pi_b)
        pi[b] = actor_lr * k * signal * ((1.0 if b == a else 0.0) - pi[b] / total)
    dq = critic_lr * k * td
    col = a if paper else 0
    if n_a == 5:  # pinball's actions: the coefficients in registers
        c0, c1, c2, c3, c4 = pi[0], pi[1], pi[2], pi[3], pi[4]
        for f in range(n_f):
            x = phi[f]
            th[f, 0] += x * c0
            th[f, 1] += x * c1
            th[f, 2] += x * c2
            th[f, 3] += x * c3
            th[f, 4] += x * c4
            wv[f, col] += x * dq
    else:
        for f in range(n_f):
            x = phi[f]
            for b in range(n_a):
                th[f, b] += x * pi[b]
            wv[f, col] += x * dq
    return td
