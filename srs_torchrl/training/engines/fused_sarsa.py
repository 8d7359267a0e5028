"""The fused four-rooms engine: tabular SARSA with subgoal shaping for all runs in one step.

It composes the pure functions that the TorchRL modules call (``fourrooms_move`` of
``FourRoomsEnv``, ``advance_subgoals``/``shaping_term`` of ``SubgoalShaping``, ``gumbel_max``
of the Boltzmann actor, ``td0_target`` of ``SARSALoss``) on plain tensors, without the
Collector, the transforms' TensorDicts or autograd, and applies the update that one SGD step
on ``SARSALoss`` makes (``Q(s, a) += lr * td``). It draws the same random numbers in the same
order as the Collector engine, so on CPU without compilation both write the same episodes.
"""
from __future__ import annotations

import torch
from torchrl.envs import RewardSum

from srs_torchrl.agents.qtable import BoltzmannLogits, gumbel_max
from srs_torchrl.agents.sarsa_loss import td0_target
from srs_torchrl.envs.fourrooms import FourRoomsEnv, fourrooms_move
from srs_torchrl.shaping.transform import SubgoalShaping
from srs_torchrl.training.engines.base import check_finite
from srs_torchrl.training.engines.fused import FusedEngine, env_transform

__all__ = ["FusedSARSAEngine", "fused_unsupported", "common_unsupported"]


def common_unsupported(experiment) -> str | None:
    """What no fused engine implements (None if the env's transforms are the standard ones)."""
    env = experiment.env
    if env_transform(env, RewardSum) is None:
        return "an env without RewardSum (the episode returns)"
    shaping = env_transform(env, SubgoalShaping)
    if shaping is not None and not shaping.potential.stationary:
        return "a learned potential (the fused engines implement the fixed potentials)"
    if type(experiment.optimizer) is not torch.optim.SGD:
        return "an optimizer other than plain SGD"
    return None


def fused_unsupported(experiment) -> str | None:
    """Why the fused SARSA engine cannot run this experiment (None if it can)."""
    base = experiment.env.base_env
    if not isinstance(base, FourRoomsEnv):
        return f"the fused SARSA engine runs FourRoomsEnv, not {type(base).__name__}"
    if base.slip_mode != "sutton":
        return f"env.slip_mode={base.slip_mode!r} (the fused engine implements the 'sutton' slip)"
    target = getattr(experiment.loss, "target", None)
    if target not in ("sarsa", "expected"):
        return f"agent.target={target!r} (the fused engine implements 'sarsa' and 'expected')"
    return common_unsupported(experiment)


class FusedSARSAEngine(FusedEngine):
    """Exact online SARSA (``steps_per_batch=1``) with HSRS/RSRS/NRS shaping on ``FourRoomsEnv``.

    Runs that have finished their budget leave the batch (their rows are dropped), so the tail
    of a job costs only the runs still learning. The random numbers are still drawn for the
    whole batch, as the Collector engine draws them, and indexed: the episodes do not depend on
    when other runs finish.

    Args:
        experiment: from :func:`build_experiment` (four-rooms, SARSA; see :func:`fused_unsupported`).
        episodes: the episode budget of every run.
        logger, log_interval, progress: see :class:`OnPolicyEngine`.
        compile: run the step through ``torch.compile`` (same kernels fused by inductor; the
            outcome is the same in distribution, not bit for bit).

    Examples:
        >>> # python -m srs_torchrl.train engine=fused   (the default for env=fourrooms)
    """

    unsupported = staticmethod(fused_unsupported)  # checked by FusedEngine.__init__
    STATE = FusedEngine.STATE + ("s", "a")

    def __init__(self, experiment, episodes: int, logger=None, log_interval: int = 50, progress: bool = False,
                 kernel: str = "auto", compile: bool = False):
        super().__init__(experiment, episodes, logger, log_interval, progress)
        self.kernel_name = "torch"
        x = experiment
        self.qtable = x.loss.qtable
        self.temperature = next(m for m in x.policy.modules() if isinstance(m, BoltzmannLogits)).temperature
        self.lr = float(x.optimizer.param_groups[0]["lr"])
        self.gamma = float(x.loss.gamma)
        self.kernel = torch.compile(self._kernel, dynamic=True, fullgraph=True) if compile else self._kernel

    def _start(self, fresh: bool) -> None:
        self.s = torch.full((self.n_envs,), self.base.start, dtype=torch.long)
        # The Collector's first policy call: [n, 4] uniforms for a_0 at the reset state.
        u = torch.rand(self.n_envs, self.base.n_actions) if fresh else None
        self.a = None if u is None else gumbel_max(self.qtable.table.detach()[self.idx, self.s] / self.temperature, u)

    def _start_observation(self) -> torch.Tensor:
        return torch.full((self.n_envs,), self.base.start, dtype=torch.long)

    def extra_state_dict(self) -> dict:
        return {"env_rng": self.base.rng.get_state()}

    def _restore(self, state: dict) -> None:
        super()._restore(state)
        self.base.rng.set_state(state["env_rng"])

    # -- one step --------------------------------------------------------------------------------
    def _kernel(self, table, idx, centres, valid, successors, s, a, node, count, phi, steps, ep_ret, ep_env_ret,
                u_slip, shift, u_next, u_fresh):
        """One env step, its shaping, the next actions and the SARSA TD error of every run in the batch.

        Everything that changes during a job is an argument (what changes when runs leave the
        batch, too), so that ``torch.compile`` traces it once."""
        base = self.base
        if u_slip is not None:
            u_slip, shift = u_slip[idx], shift[idx]
        u_next, u_fresh = u_next[idx], u_fresh[idx]
        s2 = fourrooms_move(base.table, s, a, base.slip, u_slip, shift)
        terminated = s2 == base.goal
        reward = terminated.to(torch.float32) * base.goal_reward
        steps = steps + 1
        truncated = torch.zeros_like(terminated) if self.max_steps is None else steps >= self.max_steps
        done = terminated | truncated
        truncated = done & ~terminated
        node, count, phi_next, shaped = self.shape(s2, reward, terminated, node, count, phi, centres, valid, successors)
        ep_ret = ep_ret + shaped
        ep_env_ret = ep_env_ret + reward
        # The next state of the stream (a reset one where the episode ended) and its action.
        s_next = torch.where(done, base.start, s2)
        a_next = gumbel_max(table[idx, s_next] / self.temperature, u_next)
        # a' of the transition: the executed next action, or drawn afresh at s' after a truncation.
        q_next = table[idx, s2]
        fresh = gumbel_max(q_next / self.temperature, u_fresh)
        a_prime = torch.where(truncated, fresh, a_next)
        q_sa = table[idx, s, a]
        target = td0_target(shaped, self.x.loss.next_value(q_next, a_prime), terminated, self.gamma)
        td = target - q_sa
        # One host read per step: did an episode end, is anything non-finite (checked before the update).
        flags = torch.stack((done.any(), ~(torch.isfinite(shaped) & torch.isfinite(td)).all()))
        return (s_next, a_next, node, count, phi_next, steps, ep_ret, ep_env_ret, shaped, td, q_sa.add(td, alpha=self.lr),
                terminated, done, flags)

    def _iterate(self) -> bool:
        idx, n = self.idx, self.n_envs
        u_slip, shift = self.base.slip_draws()
        # The policy's two draws of the Collector engine: a_{t+1} at the next state, then a fresh a'.
        u_next = torch.rand(n, self.base.n_actions)
        u_fresh = torch.rand(n, self.base.n_actions)
        table = self.qtable.table.detach()
        (s_next, a_next, node, count, phi_next, steps, ep_ret, ep_env_ret, shaped, td, q_new, terminated, done,
         flags) = self.kernel(table, idx, self.centres, self.valid, self.successors, self.s, self.a, self.node,
                              self.count, self.phi, self.steps, self.ep_ret, self.ep_env_ret, u_slip, shift, u_next,
                              u_fresh)
        any_done, nonfinite = flags.tolist()
        if nonfinite:
            check_finite("reward", shaped, idx, self.stats.iterations)
            check_finite("td_error", td, idx, self.stats.iterations)
        table.index_put_((idx, self.s, self.a), q_new)  # = one SGD step on SARSALoss: Q(s, a) + lr * td
        if self.logger is not None:
            self._observe_td(td.abs())
        self.stats.env_steps += idx.numel()
        self.s, self.a = s_next, a_next
        if not any_done:
            self.continue_episodes(steps, ep_ret, ep_env_ret, node, count, phi_next)
            return False
        return self.end_episodes(done, terminated, steps, ep_ret, ep_env_ret, node, count, phi_next)
