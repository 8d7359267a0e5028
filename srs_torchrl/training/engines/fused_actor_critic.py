"""The fused pinball engine: the Fourier actor-critic with subgoal shaping for all runs in one step.

It composes the pure functions that the TorchRL modules call (the physics of ``PinballEnv``
through its backend, ``executed_action`` and ``pinball_reward``, the shaping of
``SubgoalShaping``, ``gumbel_max`` of the softmax actor, the ``FourierBasis``, and
:func:`linear_actor_critic_gradients`, the closed-form gradients that ``ActorCriticLoss``
hands to autograd) on plain tensors, and applies the SGD step. It draws the same random numbers
in the same order as the Collector engine, so on CPU both write the same episodes.
"""
from __future__ import annotations

import torch

from srs_torchrl.agents.actor_critic_loss import ActorCriticLoss
from srs_torchrl.agents.linear_actor_critic import linear_actor_critic_gradients, linear_values
from srs_torchrl.agents.qtable import gumbel_max
from srs_torchrl.envs.pinball import PinballEnv, executed_action, pinball_reward
from srs_torchrl.training.engines.base import check_finite
from srs_torchrl.training.engines.fused import FusedEngine
from srs_torchrl.training.engines.fused_sarsa import common_unsupported

__all__ = ["FusedActorCriticEngine", "ac_fused_unsupported"]


def ac_fused_unsupported(experiment) -> str | None:
    """Why the fused actor-critic engine cannot run this experiment (None if it can)."""
    base = experiment.env.base_env
    if not isinstance(base, PinballEnv):
        return f"the fused actor-critic engine runs PinballEnv, not {type(base).__name__}"
    if base.starts.shape[0] != 1:
        return "a pinball map with several start points (their draws at resets follow the whole batch)"
    loss = experiment.loss
    if not isinstance(loss, ActorCriticLoss) or loss.linear_parts() is None:
        return "a learner other than the linear actor-critic"
    if len(experiment.optimizer.param_groups) != 2:
        return "an optimizer without the actor's and the critic's parameter groups"
    return common_unsupported(experiment)


class FusedActorCriticEngine(FusedEngine):
    """Online one-step actor-critic with HSRS/RSRS/NRS shaping on ``PinballEnv``.

    As :class:`FusedSARSAEngine`: runs that have their budget leave the batch, the random
    numbers are drawn for the whole batch and indexed. The Fourier features of a state are the
    same numbers whatever the batch (``FourierBasis``), so they match the Collector engine's.

    Args:
        experiment: from :func:`build_experiment` (pinball, actor-critic; see :func:`ac_fused_unsupported`).
        episodes: the episode budget of every run.
        logger, log_interval, progress: see :class:`OnPolicyEngine`.
        kernel: ``auto`` or ``torch`` (the torch ops; the physics is compiled, numba on CPU).
        compile: accepted for the config's sake.

    Examples:
        >>> # python -m srs_torchrl.train env=pinball engine=fused   (the default for env=pinball)
    """

    unsupported = staticmethod(ac_fused_unsupported)  # checked by FusedEngine.__init__
    STATE = FusedEngine.STATE + ("s", "a", "features")

    def __init__(self, experiment, episodes: int, logger=None, log_interval: int = 50, progress: bool = False,
                 kernel: str = "auto", compile: bool = False):
        super().__init__(experiment, episodes, logger, log_interval, progress)
        if kernel == "numba":
            raise ValueError("kernel=numba: the fused actor-critic engine has no numba kernel (its physics is "
                             "numba already, env.backend); use kernel=auto or kernel=torch")
        self.kernel_name = "torch"
        x = experiment
        self.basis, actor_head, critic_head = x.loss.linear_parts()
        self.theta, self.w = actor_head.weight, critic_head.weight
        groups = x.optimizer.param_groups
        lr = {id(p): g["lr"] for g in groups for p in g["params"]}
        self.actor_lr, self.critic_lr = float(lr[id(self.theta)]), float(lr[id(self.w)])
        self.loss = x.loss
        self.start_state = torch.zeros(4, dtype=torch.float64)
        self.start_state[:2] = self.base.starts[0]

    def _start(self, fresh: bool) -> None:
        n = self.n_envs
        self.s = self.start_state.expand(n, 4).clone()
        self.features = self.basis(self.s)
        self.a = None
        if fresh:  # the Collector's first policy call: [n, 5] uniforms for a_0 at the reset state
            u = torch.rand(n, self.base.n_actions)
            self.a = gumbel_max(linear_values(self.features, self.theta.detach()), u)

    def _start_observation(self) -> torch.Tensor:
        return self.start_state.expand(self.n_envs, 4)

    def extra_state_dict(self) -> dict:
        return {"env_rng": self.base.rng.get_state()}

    def _restore(self, state: dict) -> None:
        super()._restore(state)
        self.base.rng.set_state(state["env_rng"])

    def _iterate(self) -> bool:
        idx, n, base = self.idx, self.n_envs, self.base
        u_noise, random_action = base.noise_draws()
        # The policy's two draws of the Collector engine: a_{t+1} at the next state, then a fresh a'.
        u_next = torch.rand(n, base.n_actions)[idx]
        u_fresh = torch.rand(n, base.n_actions)[idx]
        if u_noise is not None:
            u_noise, random_action = u_noise[idx], random_action[idx]
        executed = executed_action(self.a, base.noise, u_noise, random_action)
        s2, reached = base.physics(self.s, executed)
        reward = pinball_reward(executed, reached, base.reward_mode)
        terminated = reached
        steps = self.steps + 1
        truncated = torch.zeros_like(terminated) if self.max_steps is None else steps >= self.max_steps
        done = terminated | truncated
        truncated = done & ~terminated
        node, count, phi_next, shaped = self.shape(s2, reward, terminated, self.node, self.count, self.phi,
                                                   self.centres, self.valid, self.successors)
        ep_ret, ep_env_ret = self.ep_ret + shaped, self.ep_env_ret + reward
        any_done = bool(done.any())
        theta, w = self.theta.detach(), self.w.detach()
        if theta.shape[0] != idx.shape[0]:
            theta, w = theta[idx], w[idx]
        # Features of s' (the transition's), and of the stream's next state (a reset one where done).
        features_next = self.basis(s2)
        s_next, features_stream = s2, features_next
        if any_done:
            s_next = torch.where(done.unsqueeze(-1), self.start_state, s2)
            features_stream = self.basis(s_next)
        logits_next = linear_values(features_next, theta)
        a_next = gumbel_max(logits_next if not any_done else linear_values(features_stream, theta), u_next)
        fresh = gumbel_max(logits_next, u_fresh)  # a' drawn afresh at s' (used after a truncation)
        a_prime = torch.where(truncated, fresh, a_next)
        g = linear_actor_critic_gradients(
            self.features.unsqueeze(1), features_next.unsqueeze(1), theta, w, self.a.unsqueeze(1),
            a_prime.unsqueeze(1), shaped.unsqueeze(1), terminated.unsqueeze(1), self.loss.gamma, self.loss.variant,
            self.loss.normalize_step)
        td = g["td_error"].squeeze(1)
        if not bool((torch.isfinite(shaped) & torch.isfinite(td)).all()):
            check_finite("reward", shaped, idx, self.stats.iterations)
            check_finite("td_error", td, idx, self.stats.iterations)
        # The SGD step on ActorCriticLoss: p - lr * grad (in place while every run is in the batch).
        if theta.shape[0] == self.n_envs:
            self.theta.data.add_(g["grad_actor"], alpha=-self.actor_lr)
            self.w.data.add_(g["grad_critic"], alpha=-self.critic_lr)
        else:
            self.theta.data[idx] = theta.add(g["grad_actor"], alpha=-self.actor_lr)
            self.w.data[idx] = w.add(g["grad_critic"], alpha=-self.critic_lr)
        if self.logger is not None:
            self._observe_td(td.abs())
        self.stats.env_steps += idx.numel()
        self.s, self.a, self.features = s_next, a_next, features_stream
        if not any_done:
            self.continue_episodes(steps, ep_ret, ep_env_ret, node, count, phi_next)
            return False
        return self.end_episodes(done, terminated, steps, ep_ret, ep_env_ret, node, count, phi_next)
