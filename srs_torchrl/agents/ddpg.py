"""DDPG as in OpenAI Baselines (the ``her`` package without hindsight replay), batched over runs.

The paper ran pick-and-place with "an OpenAI Baselines implementation for DDPG with default
hyper-parameter settings": the Baselines DDPG that has epochs of cycles, ten MPI workers and
success rates is the one in ``baselines/her`` (``replay_strategy='none'`` turns hindsight
replay off). Its pieces, in TorchRL's anatomy:

- :class:`RunMLP`: an MLP whose weights carry a leading run dimension ``[R, in, out]``, so one
  module holds ``R`` independent networks (DESIGN decision 1) and every run learns only from
  its own data. Inputs are run-major: ``[R * m, ...]`` or ``[R, m, ...]``.
- :class:`ObservationNormalizer`: Baselines' running mean/std per run (``clip_obs`` first,
  ``std >= norm_eps``, then clipped to ``+-norm_clip``), writing ``observation_norm``.
- :func:`ddpg_actor` / :func:`ddpg_critic`: ``tanh`` actor scaled by ``max_u`` and a critic on
  ``[observation_norm, action / max_u]``; Xavier-uniform weights and zero biases (TF defaults).
- :func:`exploration_policy`: normaliser, actor, torchrl's ``AdditiveGaussianModule``
  (``noise_eps * max_u``, projected on the action box) and ``EGreedyModule`` (a uniformly
  random action with probability ``random_eps``), both off under deterministic exploration.
- :class:`BaselinesDDPGLoss`: torchrl's ``DDPGLoss`` with target actor and critic, the
  Baselines target clipping (``clip_return``) and the quadratic action penalty
  (``action_l2``), and losses averaged over each run's batch and summed over runs.
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule, TensorDictSequential
from torch import nn
from torchrl.modules import AdditiveGaussianModule, EGreedyModule
from torchrl.objectives import DDPGLoss
from torchrl.objectives.utils import distance_loss

__all__ = ["BaselinesDDPGLoss", "GoalConcat", "ObservationNormalizer", "RunMLP", "ddpg_actor", "ddpg_critic",
           "exploration_policy", "policy_input"]


def _run_major(x: torch.Tensor, runs: int) -> torch.Tensor:
    if x.ndim == 1:
        x = x.unsqueeze(0)
    if x.shape[0] % runs:
        raise ValueError(f"input batch {tuple(x.shape[:-1])} does not split into {runs} runs (run-major first dim)")
    return x.reshape(runs, -1, x.shape[-1])


class RunMLP(nn.Module):
    """``R`` independent MLPs in one module: weights ``[R, in, out]``, applied with ``baddbmm``.

    The input's first dim is run-major (``[R, m, in]`` or ``[R * m, in]``: row ``b`` belongs to
    run ``b // m``); the output has the input's leading shape.

    Examples:
        >>> net = RunMLP(runs=3, in_features=5, out_features=2, hidden=(8, 8))
        >>> net(torch.zeros(3, 7, 5)).shape, net(torch.zeros(6, 5)).shape
        (torch.Size([3, 7, 2]), torch.Size([6, 2]))
    """

    def __init__(self, runs: int, in_features: int, out_features: int, hidden: Sequence[int] = (256, 256, 256),
                 activation: type[nn.Module] = nn.ReLU):
        super().__init__()
        if runs < 1:
            raise ValueError(f"runs={runs} must be >= 1")
        sizes = [int(in_features), *[int(h) for h in hidden], int(out_features)]
        if min(sizes) < 1:
            raise ValueError(f"layer sizes {sizes} must be >= 1")
        self.runs = runs
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for fan_in, fan_out in zip(sizes[:-1], sizes[1:]):
            bound = math.sqrt(6.0 / (fan_in + fan_out))  # Xavier uniform (tf.contrib xavier_initializer)
            self.weights.append(nn.Parameter(torch.empty(runs, fan_in, fan_out).uniform_(-bound, bound)))
            self.biases.append(nn.Parameter(torch.zeros(runs, 1, fan_out)))
        self.activation = activation()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        lead = x.shape[:-1]
        h = _run_major(x, self.runs)
        last = len(self.weights) - 1
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            h = torch.baddbmm(b, h, w)
            if i < last:
                h = self.activation(h)
        return h.reshape(*lead, h.shape[-1]) if len(lead) else h.reshape(-1)


class ObservationNormalizer(nn.Module):
    """Running per-run observation normalisation (Baselines' ``Normalizer``).

    ``forward(obs) = clip((clip(obs, +-clip_obs) - mean) / std, +-norm_clip)`` with
    ``std = sqrt(max(norm_eps**2, E[x^2] - E[x]^2))``; :meth:`update` adds a run-major batch to
    the statistics (in float64). Before any update the mean is 0 and the std 1 (Baselines'
    initial values); the trainer updates the statistics with every new rollout before it learns.

    Examples:
        >>> norm = ObservationNormalizer(runs=2, dim=1, norm_eps=0.01, norm_clip=5.0)
        >>> norm.update(torch.tensor([[[1.0], [3.0]], [[0.0], [0.0]]]))
        >>> norm(torch.tensor([[[3.0]], [[0.0]]])).flatten().tolist()
        [1.0, 0.0]
    """

    def __init__(self, runs: int, dim: int, norm_eps: float = 0.01, norm_clip: float = 5.0, clip_obs: float = 200.0):
        super().__init__()
        for name, v in (("norm_eps", norm_eps), ("norm_clip", norm_clip), ("clip_obs", clip_obs)):
            if not v > 0:
                raise ValueError(f"{name}={v} must be > 0")
        self.runs, self.dim = runs, dim
        self.norm_eps, self.norm_clip, self.clip_obs = float(norm_eps), float(norm_clip), float(clip_obs)
        self.register_buffer("sum", torch.zeros(runs, 1, dim, dtype=torch.float64))
        self.register_buffer("sumsq", torch.zeros(runs, 1, dim, dtype=torch.float64))
        self.register_buffer("count", torch.zeros(runs, 1, 1, dtype=torch.float64))
        self.register_buffer("mean", torch.zeros(runs, 1, dim))
        self.register_buffer("std", torch.ones(runs, 1, dim))  # Baselines: mean 0, std 1 until the first update

    @torch.no_grad()
    def update(self, obs: torch.Tensor) -> None:
        x = _run_major(obs, self.runs).double().clamp(-self.clip_obs, self.clip_obs)
        self.sum += x.sum(1, keepdim=True)
        self.sumsq += (x * x).sum(1, keepdim=True)
        self.count += x.shape[1]
        mean = self.sum / self.count
        var = (self.sumsq / self.count - mean * mean).clamp_min(self.norm_eps ** 2)
        self.mean.copy_(mean.float())
        self.std.copy_(var.sqrt().float())

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        lead = obs.shape[:-1]
        x = _run_major(obs, self.runs).clamp(-self.clip_obs, self.clip_obs)
        x = ((x - self.mean) / self.std).clamp(-self.norm_clip, self.norm_clip)
        return x.reshape(*lead, self.dim) if len(lead) else x.reshape(-1)


class _Actor(nn.Module):
    def __init__(self, net: RunMLP, max_u: float):
        super().__init__()
        self.net, self.max_u = net, float(max_u)

    def forward(self, obs):
        return self.max_u * torch.tanh(self.net(obs))


class _Critic(nn.Module):
    def __init__(self, net: RunMLP, max_u: float):
        super().__init__()
        self.net, self.max_u = net, float(max_u)

    def forward(self, obs, action):
        return self.net(torch.cat([obs, action / self.max_u], -1))


def ddpg_actor(runs: int, obs_dim: int, action_dim: int, hidden: Sequence[int], max_u: float = 1.0,
               in_key: str = "observation_norm") -> TensorDictModule:
    """The deterministic actor ``max_u * tanh(MLP(observation_norm))`` of every run."""
    return TensorDictModule(_Actor(RunMLP(runs, obs_dim, action_dim, hidden), max_u), in_keys=[in_key],
                            out_keys=["action"])


def ddpg_critic(runs: int, obs_dim: int, action_dim: int, hidden: Sequence[int], max_u: float = 1.0,
                in_key: str = "observation_norm") -> TensorDictModule:
    """The critic ``Q(observation_norm, action / max_u)`` of every run."""
    return TensorDictModule(_Critic(RunMLP(runs, obs_dim + action_dim, 1, hidden), max_u),
                            in_keys=[in_key, "action"], out_keys=["state_action_value"])


class GoalConcat(nn.Module):
    """``[observation, desired_goal]``: the goal-conditioned input of Baselines' HER networks.

    Examples:
        >>> GoalConcat()(torch.zeros(2, 25), torch.ones(2, 3)).shape
        torch.Size([2, 28])
    """

    def forward(self, *entries: torch.Tensor) -> torch.Tensor:
        return torch.cat(entries, -1)


def policy_input(td: TensorDictBase, keys: Sequence, prefix: tuple = ()) -> torch.Tensor:
    """The networks' raw input of ``td`` (or of its ``prefix`` sub-tensordict, e.g. ``("next",)``):
    the entries ``keys`` concatenated. An entry missing under ``prefix`` is read from the root
    (the desired goal is constant within an episode, so a transition stores it once)."""
    parts = []
    for k in keys:
        key = (*prefix, *((k,) if isinstance(k, str) else k))
        parts.append(td.get(key) if key in td.keys(True) else td.get(k))
    return parts[0] if len(parts) == 1 else torch.cat(parts, -1)


def exploration_policy(normalizer: ObservationNormalizer, actor: TensorDictModule, action_spec, noise_eps: float,
                       random_eps: float, max_u: float = 1.0, obs_keys: Sequence = ("observation",)
                       ) -> tuple[TensorDictSequential, TensorDictSequential]:
    """``(explore, greedy)``: the acting policy with Baselines' exploration, and without.

    ``obs_keys``: the entries the networks see, concatenated (goal-conditioned: ``("observation",
    "desired_goal")``, written as ``policy_input`` before the normaliser).

    Exploration: ``a = clip(pi(o) + noise_eps * max_u * N(0, 1))``, then with probability
    ``random_eps`` a uniformly random action. Both modules act only under
    ``ExplorationType.RANDOM`` (the collector's default), so ``explore`` under
    ``set_exploration_type(DETERMINISTIC)`` is the greedy policy of Baselines' test rollouts.
    """
    if not 0.0 <= random_eps <= 1.0:
        raise ValueError(f"agent.random_eps={random_eps} must be in [0, 1]")
    if noise_eps < 0:
        raise ValueError(f"agent.noise_eps={noise_eps} must be >= 0")
    obs_keys = list(obs_keys)
    pre = []
    if len(obs_keys) > 1:
        pre = [TensorDictModule(GoalConcat(), in_keys=obs_keys, out_keys=["policy_input"])]
        obs_keys = ["policy_input"]
    norm = TensorDictModule(normalizer, in_keys=obs_keys, out_keys=["observation_norm"])
    greedy = TensorDictSequential(*pre, norm, actor)
    sigma = float(noise_eps * max_u)
    noise = AdditiveGaussianModule(action_spec, sigma_init=sigma, sigma_end=sigma, annealing_num_steps=1)
    rand = EGreedyModule(action_spec, eps_init=float(random_eps), eps_end=float(random_eps), annealing_num_steps=1)
    return TensorDictSequential(*pre, norm, actor, noise, rand), greedy


class BaselinesDDPGLoss(DDPGLoss):
    """torchrl's ``DDPGLoss`` with Baselines' target clipping and action penalty, per run.

    - value: ``(Q(o, a) - clip(r + gamma * Q'(o', pi'(o')), *clip_range))^2`` with target actor
      and critic (``delay_actor=True``, ``delay_value=True``; update them with ``SoftUpdate``);
      truncation bootstraps (only ``terminated`` stops it).
    - actor: ``-Q(o, pi(o)) + action_l2 * mean((pi(o) / max_u)^2)``.

    Both are averaged over each run's batch and summed over runs (the leading ``run_dims``
    dims of the batch), so every run gets the update it would get alone.

    Args:
        actor_network, value_network: the actor and critic (see :func:`ddpg_actor`).
        action_l2: the action penalty weight (Baselines: 1.0).
        max_u: the action bound the penalty is relative to.
        clip_range: ``(low, high)`` for the TD target, or None (no clipping).
        run_dims: leading batch dims that index runs (1: a ``[R, B]`` batch).

    Examples:
        >>> from tensordict import TensorDict
        >>> actor, critic = ddpg_actor(2, 3, 1, (8,)), ddpg_critic(2, 3, 1, (8,))
        >>> loss = BaselinesDDPGLoss(actor, critic, clip_range=(-50.0, 0.0))
        >>> loss.make_value_estimator(gamma=0.98)
        >>> td = TensorDict({"observation_norm": torch.zeros(2, 4, 3), "action": torch.zeros(2, 4, 1),
        ...     "next": {"observation_norm": torch.zeros(2, 4, 3), "reward": -torch.ones(2, 4, 1),
        ...              "done": torch.zeros(2, 4, 1, dtype=torch.bool),
        ...              "terminated": torch.zeros(2, 4, 1, dtype=torch.bool)}}, [2, 4])
        >>> sorted(k for k in loss(td).keys() if k.startswith("loss"))
        ['loss_actor', 'loss_value']
    """

    def __init__(self, actor_network: TensorDictModule, value_network: TensorDictModule, *, action_l2: float = 1.0,
                 max_u: float = 1.0, clip_range: tuple[float, float] | None = None, run_dims: int = 1):
        super().__init__(actor_network, value_network, loss_function="l2", delay_actor=True, delay_value=True,
                         reduction="none")
        if action_l2 < 0:
            raise ValueError(f"action_l2={action_l2} must be >= 0")
        if clip_range is not None and not clip_range[0] < clip_range[1]:
            raise ValueError(f"clip_range={clip_range} must be (low, high) with low < high")
        self.action_l2, self.max_u, self.run_dims = float(action_l2), float(max_u), int(run_dims)
        self.clip_range = None if clip_range is None else (float(clip_range[0]), float(clip_range[1]))

    def _per_run_mean_sum(self, x: torch.Tensor) -> torch.Tensor:
        if x.ndim <= self.run_dims:
            return x.sum()
        return x.flatten(self.run_dims).mean(-1).sum()

    def loss_actor(self, tensordict: TensorDictBase):
        td = tensordict.select(*self.actor_in_keys, *self.value_exclusive_keys, strict=False).detach()
        with self.actor_network_params.to_module(self.actor_network, preserve_module_state=False):
            td = self.actor_network(td)
        with self._cached_detached_value_params.to_module(self.value_network, preserve_module_state=False):
            td = self.value_network(td)
        q = td.get(self.tensor_keys.state_action_value).squeeze(-1)
        action = td.get("action")
        loss = -q + self.action_l2 * (action / self.max_u).pow(2).mean(-1)
        return self._per_run_mean_sum(loss), {"action_l2_mean": (action / self.max_u).pow(2).mean().detach()}

    def loss_value(self, tensordict: TensorDictBase):
        td = tensordict.select(*self.value_network.in_keys, strict=False).detach()
        with self.value_network_params.to_module(self.value_network, preserve_module_state=False):
            self.value_network(td)
        pred = td.get(self.tensor_keys.state_action_value).squeeze(-1)
        with torch.no_grad():
            target = self.value_estimator.value_estimate(tensordict, target_params=self._cached_target_params)
            target = target.squeeze(-1)
            if self.clip_range is not None:
                target = target.clamp(*self.clip_range)
        loss = distance_loss(pred, target, loss_function=self.loss_function)
        td_error = (pred - target).detach().abs()
        metadata = {"td_error": td_error, "pred_value": pred.detach().mean(), "target_value": target.mean(),
                    "target_value_max": target.max(), "pred_value_max": pred.detach().max()}
        return self._per_run_mean_sum(loss), metadata

    def forward(self, tensordict: TensorDictBase):
        from tensordict import TensorDict

        loss_value, metadata = self.loss_value(tensordict)
        loss_actor, meta_actor = self.loss_actor(tensordict)
        metadata.update(meta_actor)
        return TensorDict({"loss_actor": loss_actor, "loss_value": loss_value, **metadata}, batch_size=[])
