"""``ActorCriticLoss``: one-step actor-critic with linear heads as a TorchRL loss module."""
from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModuleBase
from tensordict.utils import NestedKey
from torchrl.modules import ProbabilisticActor
from torchrl.objectives import LossModule

from srs_torchrl.agents.linear_actor_critic import PrecomputedGradient, linear_actor_critic_gradients
from srs_torchrl.agents.sarsa_loss import td0_target
from srs_torchrl.agents.td0 import TD0Keys, TD0TargetMixin

__all__ = ["AC_VARIANTS", "ActorCriticLoss"]

#: ``paper``: the critic is ``Q(s, a)`` learned by SARSA on the executed next action, and the
#: actor's policy gradient is weighted by ``Q(s, a)`` (the paper's pinball learner, as in the
#: authors' code). ``advantage``: the critic is ``V(s)`` and the actor is weighted by the TD
#: error ``r + gamma V(s') - V(s)`` (the standard one-step actor-critic).
AC_VARIANTS = ("paper", "advantage")


class ActorCriticLoss(TD0TargetMixin, LossModule):
    """One-step actor-critic losses, summed over runs (and any other batch dims).

    With ``k_i = 1`` (or ``1 / ||phi(s_i)||_2`` when ``normalize_step``, the authors' step size)
    and ``d_i`` the TD error, the losses are::

        loss_critic = 0.5 * sum_i k_i d_i^2                 (target detached)
        loss_actor  = -sum_i k_i G_i log pi(a_i | s_i)      (G_i detached)

    ``paper``: ``d = r + gamma Q(s', a') - Q(s, a)`` with ``a'`` the executed next action, and
    ``G = Q(s, a)``. ``advantage``: ``d = r + gamma V(s') - V(s)`` and ``G = d``. Only
    ``terminated`` stops the bootstrap (a truncation is not a termination). For linear heads
    over features ``phi``, one plain SGD step with step sizes ``alpha_w``, ``alpha_theta`` on
    ``loss_critic + loss_actor`` is exactly the textbook update of every run at once::

        w_a     += alpha_w     k d phi(s)                       (paper: the column of a)
        theta_b += alpha_theta k G (1[b = a] - pi(b | s)) phi(s)  for every action b

    computed from the parameters before the step (so the actor's ``Q(s, a)`` is the critic
    before its update, as in the authors' code, which updated the actor first).

    Args:
        actor_network: a ``ProbabilisticActor`` over a categorical distribution (e.g.
            :func:`~srs_torchrl.agents.linear.softmax_actor`).
        critic_network: a module writing ``action_value`` ``[..., A]`` (``paper``) or
            ``state_value`` ``[..., 1]`` (``advantage``), and ``features`` (for
            ``normalize_step``), e.g. :func:`~srs_torchrl.agents.linear.linear_critic`.
        variant: one of :data:`AC_VARIANTS`.
        normalize_step: divide each transition's step by ``||phi(s)||_2`` (the authors' code).

    Examples:
        >>> from srs_torchrl.agents import FourierBasis, LinearHead, linear_critic, softmax_actor
        >>> basis = FourierBasis([0.0], [1.0], order=1)
        >>> actor = softmax_actor(basis, LinearHead(1, 2, 3))
        >>> critic = linear_critic(basis, LinearHead(1, 2, 3))
        >>> loss = ActorCriticLoss(actor, critic)
        >>> loss.make_value_estimator(gamma=0.99)
        >>> td = TensorDict({"observation": torch.zeros(1, 1), "action": torch.tensor([1]),
        ...     "next": {"observation": torch.ones(1, 1), "action": torch.tensor([0]),
        ...              "reward": torch.ones(1, 1), "terminated": torch.ones(1, 1, dtype=torch.bool)}}, [1])
        >>> out = loss(td)
        >>> out["loss_critic"].item(), out["loss_actor"].item()
        (0.5, -0.0)
    """

    @dataclass
    class _AcceptedKeys(TD0Keys):
        """Tensordict keys read or written by the loss: those of every TD(0) loss
        (:class:`~srs_torchrl.agents.td0.TD0Keys`) and the critic's; change them with ``set_keys``.

        Attributes:
            action_value: the critic's ``Q(s, .)`` output (``paper``).
            value: the critic's ``V(s)`` output (``advantage``).
            features: the critic's feature output (its norm scales the step with ``normalize_step``).
        """

        action_value: NestedKey = "action_value"
        value: NestedKey = "state_value"
        features: NestedKey = "features"

    tensor_keys: _AcceptedKeys
    default_keys = _AcceptedKeys
    actor_network: ProbabilisticActor
    critic_network: TensorDictModuleBase

    def __init__(self, actor_network: ProbabilisticActor, critic_network: TensorDictModuleBase,
                 variant: str = "paper", normalize_step: bool = False, closed_form: bool = True):
        super().__init__()
        if variant not in AC_VARIANTS:
            raise ValueError(f"variant={variant!r}: expected one of {AC_VARIANTS}")
        self.actor_network = actor_network
        self.critic_network = critic_network
        self.variant = variant
        self.normalize_step = bool(normalize_step)
        self.gamma = 0.99
        # Linear heads over one feature module: the gradients in closed form
        # (srs_torchrl.agents.linear_actor_critic; the fused engine applies the same numbers).
        self.closed_form = bool(closed_form)

    def linear_parts(self):
        """``(basis, actor head, critic head)`` when both networks are linear heads over one
        feature module (``softmax_actor`` / ``linear_critic``), else None."""
        from tensordict.nn import TensorDictModule

        from srs_torchrl.agents.linear import LinearHead

        def parts(net):
            heads = [m for m in net.modules() if isinstance(m, LinearHead)]
            bases = [m.module for m in net.modules()
                     if isinstance(m, TensorDictModule) and list(m.out_keys) == [self.tensor_keys.features]]
            return (heads[0], bases[0]) if len(heads) == 1 and len(bases) == 1 else (None, None)

        actor_head, actor_basis = parts(self.actor_network)
        critic_head, critic_basis = parts(self.critic_network)
        if actor_head is None or critic_head is None or actor_basis is not critic_basis:
            return None
        return actor_basis, actor_head, critic_head


    def _value(self, td: TensorDictBase, action: torch.Tensor | None) -> torch.Tensor:
        """The critic's value of ``td`` (run in place): ``Q(s, action)`` or ``V(s)``, shaped like the batch."""
        self.critic_network(td)
        if self.variant == "paper":
            if action is None:
                raise KeyError("variant='paper' needs the executed next action at ('next', action)")
            q = td.get(self.tensor_keys.action_value)
            return q.gather(-1, action.long().unsqueeze(-1)).squeeze(-1)
        return td.get(self.tensor_keys.value).reshape(td.batch_size)

    def _forward_linear(self, tensordict: TensorDictBase, parts) -> TensorDict:
        basis, actor_head, critic_head = parts
        keys = self.tensor_keys
        action = tensordict.get(keys.action).long()
        batch = action.shape
        r = batch[0]
        nxt = tensordict.get("next")
        phi = basis(tensordict.get(keys.observation))
        phi = phi.reshape(r, -1, phi.shape[-1])
        phi_next = basis(nxt.get(keys.observation))
        phi_next = phi_next.reshape(r, -1, phi_next.shape[-1])
        next_action = nxt.get(keys.action, None) if self.variant == "paper" else None
        if self.variant == "paper" and next_action is None:
            raise KeyError("variant='paper' needs the executed next action at ('next', action)")
        mask = tensordict.get(keys.mask, None)
        theta, w = actor_head.weight, critic_head.weight
        with torch.no_grad():
            g = linear_actor_critic_gradients(
                phi, phi_next, theta, w, action.reshape(r, -1),
                None if next_action is None else next_action.reshape(r, -1), nxt.get(keys.reward).reshape(r, -1),
                nxt.get(keys.terminated).reshape(r, -1), self.gamma, self.variant, self.normalize_step,
                None if mask is None else mask.reshape(r, -1))
            weight, td = g["weight"], g["td_error"]
            log_pi = torch.log_softmax(g["logits"], -1)
            log_prob = log_pi.gather(-1, action.reshape(r, -1, 1)).squeeze(-1)
            loss_critic = 0.5 * (weight * td**2).sum()
            loss_actor = -(weight * g["signal"] * log_prob).sum()
            entropy = -(log_pi.exp() * log_pi).sum(-1).mean()
        return TensorDict(
            {
                "loss_actor": PrecomputedGradient.apply(loss_actor, theta, g["grad_actor"]),
                "loss_critic": PrecomputedGradient.apply(loss_critic, w, g["grad_critic"]),
                "td_error": (td * (weight != 0)).abs().reshape(batch),
                "target_value": g["target"].reshape(batch),
                "entropy": entropy,
            },
            batch_size=[],
        )

    def forward(self, tensordict: TensorDictBase) -> TensorDict:
        parts = self.linear_parts() if self.closed_form else None
        if parts is not None:
            return self._forward_linear(tensordict, parts)
        keys = self.tensor_keys
        action = tensordict.get(keys.action).long()
        batch = action.shape
        nxt = tensordict.get("next")
        cur = TensorDict({keys.observation: tensordict.get(keys.observation)}, batch_size=batch)
        value = self._value(cur, action)
        with torch.no_grad():
            nxt_td = TensorDict({keys.observation: nxt.get(keys.observation)}, batch_size=batch)
            next_action = nxt.get(keys.action, None) if self.variant == "paper" else None
            v_next = self._value(nxt_td, next_action)
            reward = nxt.get(keys.reward).reshape(batch).to(value.dtype)
            terminated = nxt.get(keys.terminated).reshape(batch)
            target = td0_target(reward, v_next, terminated, self.gamma)
        td_error = target - value
        dist = self.actor_network.get_dist(cur)
        log_prob = dist.log_prob(action)
        signal = (value if self.variant == "paper" else td_error).detach()
        weight = torch.ones_like(td_error)
        if self.normalize_step:
            norm = cur.get(keys.features).detach().to(value.dtype).norm(dim=-1)
            weight = 1.0 / norm.clamp_min(torch.finfo(value.dtype).tiny)
        mask = tensordict.get(keys.mask, None)
        if mask is not None:
            weight = torch.where(mask.reshape(batch), weight, torch.zeros_like(weight))
        loss_critic = 0.5 * (weight * td_error**2).sum()
        loss_actor = -(weight * signal * log_prob).sum()
        td_abs = (td_error.detach() * (weight != 0)).abs()
        return TensorDict(
            {
                "loss_actor": loss_actor,
                "loss_critic": loss_critic,
                "td_error": td_abs,
                "target_value": target.detach(),
                "entropy": dist.entropy().detach().mean(),
            },
            batch_size=[],
        )
