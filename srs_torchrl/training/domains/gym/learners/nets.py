"""The actor and critic networks of the Gymnasium learners (MLPs over the flat observation)."""
from __future__ import annotations

import torch
from tensordict.nn import NormalParamExtractor, TensorDictModule
from torch import distributions as d
from torchrl.modules import MLP, ProbabilisticActor, TanhNormal, ValueOperator

from srs_torchrl.training.domains.gym.learners.base import action_kind, obs_dim

__all__ = ["make_actor", "make_state_value", "make_action_value"]


def make_actor(env, hidden, activation=torch.nn.Tanh) -> ProbabilisticActor:
    """A stochastic policy: Categorical logits (Discrete actions) or a TanhNormal within the action
    bounds (Box actions), returning the action's log-probability (PPO reads it).

    Examples:
        >>> from srs_torchrl.training.domains.gym.env import make_gym_env
        >>> from srs_torchrl.training.domains.gym.spec import GymSpec
        >>> actor = make_actor(make_gym_env(GymSpec("CartPole-v1", 2, 1, 1, 0.99, {}), 0), [8])
        >>> type(actor).__name__
        'ProbabilisticActor'
    """
    kind, n = action_kind(env)
    spec = env.action_spec_unbatched
    if kind == "discrete":
        net = MLP(in_features=obs_dim(env), out_features=n, num_cells=list(hidden), activation_class=activation)
        module = TensorDictModule(net, in_keys=["observation"], out_keys=["logits"])
        return ProbabilisticActor(module, in_keys=["logits"], spec=spec, distribution_class=d.Categorical,
                                  return_log_prob=True)
    net = torch.nn.Sequential(
        MLP(in_features=obs_dim(env), out_features=2 * n, num_cells=list(hidden), activation_class=activation),
        NormalParamExtractor())
    module = TensorDictModule(net, in_keys=["observation"], out_keys=["loc", "scale"])
    return ProbabilisticActor(module, in_keys=["loc", "scale"], spec=spec, distribution_class=TanhNormal,
                              distribution_kwargs={"low": spec.space.low, "high": spec.space.high},
                              return_log_prob=True)


def make_state_value(env, hidden, activation=torch.nn.Tanh) -> ValueOperator:
    """``V(observation)`` (PPO's critic)."""
    net = MLP(in_features=obs_dim(env), out_features=1, num_cells=list(hidden), activation_class=activation)
    return ValueOperator(net, in_keys=["observation"])


def make_action_value(env, hidden, activation=torch.nn.ReLU) -> ValueOperator:
    """``Q(observation, action)`` (SAC's critic): an MLP over their concatenation."""
    _, n = action_kind(env)
    net = MLP(in_features=obs_dim(env) + n, out_features=1, num_cells=list(hidden), activation_class=activation)
    return ValueOperator(net, in_keys=["observation", "action"])
