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
from torchrl.envs import RewardSum, StepCounter

from srs_torchrl.agents.qtable import BoltzmannLogits, gumbel_max
from srs_torchrl.agents.sarsa_loss import td0_target
from srs_torchrl.envs.fourrooms import FourRoomsEnv, fourrooms_move
from srs_torchrl.shaping.transform import SubgoalShaping, advance_subgoals, shaping_term
from srs_torchrl.training.engines.base import OnPolicyEngine, check_finite

__all__ = ["FusedSARSAEngine", "fused_unsupported"]

#: Loop state per learning run (compacted to the runs still learning).
_STATE = ("idx", "s", "a", "node", "count", "phi", "steps", "ep_ret", "ep_env_ret", "episodes_done")


def _transform(env, kind):
    for t in getattr(env, "transform", []):
        if isinstance(t, kind):
            return t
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
    shaping = _transform(experiment.env, SubgoalShaping)
    if shaping is not None and not shaping.potential.stationary:
        return "a learned potential (the fused engine implements the fixed potentials)"
    if len(experiment.optimizer.param_groups) != 1 or type(experiment.optimizer) is not torch.optim.SGD:
        return "an optimizer other than plain SGD"
    return None


class FusedSARSAEngine(OnPolicyEngine):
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

    def __init__(self, experiment, episodes: int, logger=None, log_interval: int = 50, progress: bool = False,
                 compile: bool = False):
        super().__init__(experiment, episodes, logger, log_interval, progress)
        why = fused_unsupported(experiment)
        if why is not None:
            raise ValueError(f"engine=fused cannot run this job: {why}; use engine=collector")
        env, x = experiment.env, experiment
        self.base: FourRoomsEnv = env.base_env
        counter = _transform(env, StepCounter)
        self.max_steps = counter.max_steps if counter is not None else None
        if _transform(env, RewardSum) is None:
            raise ValueError("engine=fused needs the env's RewardSum (the episode returns)")
        self.shaping = _transform(env, SubgoalShaping)
        self.qtable = x.loss.qtable
        self.temperature = next(m for m in x.policy.modules() if isinstance(m, BoltzmannLogits)).temperature
        self.lr = float(x.optimizer.param_groups[0]["lr"])
        self.gamma = float(x.loss.gamma)
        self.kernel = torch.compile(self._kernel, dynamic=True, fullgraph=True) if compile else self._kernel

    # -- state ---------------------------------------------------------------------------------
    def _policy(self, s: torch.Tensor) -> torch.Tensor:
        """Actions of the runs in the batch at states ``s``; draws ``[n, 4]`` uniforms like the actor."""
        table = self.qtable.table.detach()
        u = torch.rand(self.n_envs, self.base.n_actions)
        return gumbel_max(table[self.idx, s] / self.temperature, u[self.idx])

    def _open(self, resume):
        n = self.n_envs
        self.idx = torch.arange(n)
        self.s = torch.full((n,), self.base.start, dtype=torch.long)
        self.node = torch.zeros(n, dtype=torch.long)
        self.count = torch.zeros(n, dtype=torch.long)
        self.phi = torch.zeros(n, dtype=torch.float32)
        self.centres = self.valid = self.successors = None
        if self.shaping is not None:  # Phi of a fresh history (0 for the counter and naive potentials)
            self.phi0 = self.shaping.potential(self.count, self.node, torch.zeros(n, dtype=torch.bool)).float()
            self.phi = self.phi0.clone()
            self._rows()
        self.steps = torch.zeros(n, dtype=torch.long)
        self.ep_ret = torch.zeros(n, dtype=torch.float32)
        self.ep_env_ret = torch.zeros(n, dtype=torch.float32)
        self.episodes_done = torch.zeros(n, dtype=torch.long)
        self.a = None if resume is not None else self._policy(self.s)  # the Collector's first policy call

    def _rows(self):
        """The shaping's per-env tensors for the runs in the batch."""
        sh, idx = self.shaping, self.idx
        self.centres = sh.centres[idx] if sh.centres.shape[0] > 1 else sh.centres
        self.valid = sh.valid[idx] if sh.valid.shape[0] > 1 else sh.valid
        self.successors = sh.successors[idx] if sh.successors.shape[0] > 1 else sh.successors
        self.achiever = sh.achiever.rows(idx)
        self.phi0_rows = self.phi0[idx]

    def engine_state(self) -> dict:
        return {"loop": {k: getattr(self, k).clone() for k in _STATE},
                "env_rng": self.base.rng.get_state()}

    def _restore(self, state: dict) -> None:
        for k in _STATE:
            setattr(self, k, state["loop"][k].clone())
        self.base.rng.set_state(state["env_rng"])
        if self.shaping is not None:
            self._rows()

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
        if self.shaping is not None:
            sh = self.shaping
            hits = self.achiever(s2.reshape(-1, 1), centres) & valid
            node, count, on_subgoal = advance_subgoals(hits, node, count, successors)
            phi_next = sh.potential(count, node, on_subgoal).to(torch.float32)
            shaped = reward + shaping_term(phi, phi_next, terminated, sh.gamma, sh.terminal_potential).to(reward.dtype)
        else:
            phi_next, shaped = phi, reward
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
        return (s2, s_next, a_next, node, count, phi_next, steps, ep_ret, ep_env_ret, shaped, td, q_sa.add(td, alpha=self.lr),
                terminated, done, flags)

    def _iterate(self) -> bool:
        idx, n = self.idx, self.n_envs
        u_slip, shift = self.base.slip_draws()
        # The policy's two draws of the Collector engine: a_{t+1} at the next state, then a fresh a'.
        u_next = torch.rand(n, self.base.n_actions)
        u_fresh = torch.rand(n, self.base.n_actions)
        table = self.qtable.table.detach()
        (s2, s_next, a_next, node, count, phi_next, steps, ep_ret, ep_env_ret, shaped, td, q_new, terminated,
         done, flags) = self.kernel(table, idx, self.centres, self.valid, self.successors, self.s, self.a, self.node, self.count, self.phi, self.steps, self.ep_ret,
                                    self.ep_env_ret, u_slip, shift, u_next, u_fresh)
        any_done, nonfinite = flags.tolist()
        if nonfinite:
            step = self.stats.iterations
            check_finite("reward", shaped, idx, step)
            check_finite("td_error", td, idx, step)
        table.index_put_((idx, self.s, self.a), q_new)  # = one SGD step on SARSALoss: Q(s, a) + lr * td
        if self.logger is not None:
            self._observe_td(td.abs())
        self.stats.env_steps += idx.numel()
        if not any_done:
            self.s, self.a, self.node, self.count, self.phi = s2, a_next, node, count, phi_next
            self.steps, self.ep_ret, self.ep_env_ret = steps, ep_ret, ep_env_ret
            return False
        # Episodes ended: log them, reset their runs, and drop the runs that have their budget.
        subgoals = count if self.shaping is not None else torch.zeros_like(steps)
        self.episode_log.add(idx[done], self.episodes_done[done] + 1, steps[done], terminated[done], ep_env_ret[done],
                             ep_ret[done], subgoals[done])
        self._episodes_ended(int(done.sum()))
        zero = torch.zeros((), dtype=torch.long)
        self.s, self.a = s_next, a_next
        self.steps = torch.where(done, zero, steps)
        self.ep_ret = torch.where(done, 0.0, ep_ret)
        self.ep_env_ret = torch.where(done, 0.0, ep_env_ret)
        self.node, self.count = torch.where(done, zero, node), torch.where(done, zero, count)
        self.phi = torch.where(done, self.phi0_rows, phi_next) if self.shaping is not None else phi_next
        self.episodes_done = self.episodes_done + done.long()
        keep = self.episodes_done < self.episodes
        if bool(keep.all()):
            return False
        if not bool(keep.any()):
            return True
        for k in _STATE:
            setattr(self, k, getattr(self, k)[keep])
        if self.shaping is not None:
            self._rows()
        return False
