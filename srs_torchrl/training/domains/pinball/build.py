"""The actor-critic learner's TorchRL modules, built from the spec: a Fourier basis of the env's
bounded observation, a linear softmax actor, a linear critic, ``ActorCriticLoss`` and SGD with the
actor's and the critic's step sizes."""
from __future__ import annotations

import torch
from torchrl.data import Bounded
from torchrl.envs import EnvBase

from srs_torchrl.agents import ActorCriticLoss, FourierBasis, LinearHead, linear_critic, softmax_actor
from srs_torchrl.training.domains.pinball.spec import PinballSpec

__all__ = ["build_actor_critic"]


def build_actor_critic(spec: PinballSpec, env: EnvBase):
    """``(policy, loss, optimizer)`` of the linear actor-critic over ``env``'s bounded observation."""
    obs = env.base_env.observation_spec["observation"]
    if not isinstance(obs, Bounded) or not obs.dtype.is_floating_point:
        raise ValueError(f"agent=actor_critic needs a bounded continuous observation (e.g. env=pinball); this env "
                         f"has {type(obs).__name__} {obs.dtype}")
    dim = obs.shape[-1]
    low = obs.space.low.reshape(-1, dim)[0].cpu()
    high = obs.space.high.reshape(-1, dim)[0].cpu()
    basis = FourierBasis(low, high, order=spec.order).to(spec.device)
    n_actions = env.base_env.action_spec.space.n
    paper = spec.variant == "paper"
    actor_head = LinearHead(spec.n_envs, basis.num_features, n_actions, init=spec.init).to(spec.device)
    critic_head = LinearHead(spec.n_envs, basis.num_features, n_actions if paper else 1, init=spec.init).to(spec.device)
    policy = softmax_actor(basis, actor_head, env.action_spec)
    critic = linear_critic(basis, critic_head, "action_value" if paper else "state_value")
    loss = ActorCriticLoss(policy, critic, variant=spec.variant, normalize_step=spec.normalize_step)
    loss.make_value_estimator(gamma=spec.gamma)
    optimizer = torch.optim.SGD([
        {"params": list(actor_head.parameters()), "lr": spec.actor_lr},
        {"params": list(critic_head.parameters()), "lr": spec.critic_lr},
    ], lr=spec.lr)
    return policy, loss, optimizer
