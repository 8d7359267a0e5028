"""The fused four-rooms engine: tabular SARSA with subgoal shaping for all runs in one step.

It composes the pure functions that the TorchRL modules call (``fourrooms_move`` of
``FourRoomsEnv``, ``advance_subgoals``/``shaping_term`` of ``SubgoalShaping``, ``gumbel_max``
of the Boltzmann actor, ``td0_target`` of ``SARSALoss``) on plain tensors, without the
Collector, the transforms' TensorDicts or autograd, and applies the update that one SGD step
on ``SARSALoss`` makes (``Q(s, a) += lr * td``). It draws the same random numbers in the same
order as the Collector engine, so on CPU without compilation both write the same episodes.
On CPU the step runs by default as the numba loop of :mod:`.kernel` (``kernel=auto``), which
applies the same rules to blocks of steps and writes the same episodes as these torch ops.
"""
from __future__ import annotations

import numpy as np
import torch

from srs_torchrl.agents.qtable import gumbel_max, gumbel_noise
from srs_torchrl.agents.sarsa_loss import td0_target
from srs_torchrl.envs.fourrooms import FourRoomsEnv, fourrooms_move
from srs_torchrl.training.domains.fourrooms import kernel as sarsa_numba
from srs_torchrl.training.engines.base import check_finite
from srs_torchrl.training.domains.fourrooms.spec import SARSA_FUSED_TARGETS, FourRoomsSpec
from srs_torchrl.shaping.transform import SubgoalShaping
from srs_torchrl.training.engines.fused import FusedEngine, common_unsupported, env_transform, resolve_kernel
from srs_torchrl.training.engines.kernel_out import OUT_ERROR, OUT_SIZE, OUT_SLOT

__all__ = ["FusedSARSAEngine", "fused_unsupported"]


def fused_unsupported(experiment) -> str | None:
    """Why the fused SARSA engine cannot run this experiment (None if it can)."""
    base, spec = experiment.env.base_env, getattr(experiment, "spec", None)
    if not isinstance(base, FourRoomsEnv) or not isinstance(spec, FourRoomsSpec):
        return f"the fused SARSA engine runs FourRoomsEnv, not {type(base).__name__}"
    env_numbers = (base.start, base.goal, base.slip, base.goal_reward)
    if env_numbers != (spec.start, spec.goal, spec.slip, spec.goal_reward):  # a hand-built experiment
        return f"an env whose start, goal, slip, goal reward {env_numbers} are not its spec's"
    if spec.slip_mode != "sutton":
        return f"env.slip_mode={spec.slip_mode!r} (the fused engine implements the 'sutton' slip)"
    if spec.target not in SARSA_FUSED_TARGETS:
        return f"agent.target={spec.target!r} (the fused engine implements 'sarsa' and 'expected')"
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
        kernel: ``torch`` (the eager torch ops; on CPU the same episodes as the Collector engine),
            ``numba`` (:mod:`~srs_torchrl.training.domains.fourrooms.kernel`: a compiled per-run loop
            over blocks of :attr:`BLOCK` steps; for target ``sarsa`` the same episodes and Q values bit
            for bit, ``expected``: the same in distribution),
            or ``auto`` (numba on CPU, unless ``compile``).
        compile: run the torch step through ``torch.compile`` (same kernels fused by inductor; the
            outcome is the same in distribution, not bit for bit).

    Examples:
        >>> # python -m srs_torchrl.train engine=fused   (the default for env=fourrooms)
    """

    unsupported = staticmethod(fused_unsupported)  # asked by runner.make_engine
    STATE = FusedEngine.STATE + ("s", "a")
    #: kernel=numba: env steps of every run per call (fixed, so that a resumed job draws the
    #: same random numbers as an uninterrupted one).
    BLOCK = 64

    def __init__(self, experiment, episodes: int, logger=None, log_interval: int = 50, progress: bool = False,
                 kernel: str = "auto", compile: bool = False):
        super().__init__(experiment, episodes, logger, log_interval, progress)
        on_cpu = experiment.loss.qtable.table.device.type == "cpu"
        shaping = env_transform(experiment.env, SubgoalShaping)
        if shaping is not None and not shaping.potential.potential_based:  # FusedEngine.shape applies it
            why = "it tabulates potential-based shaping only (shaping.variant=entry_bonus is not)"
        else:
            why = None if on_cpu and sarsa_numba.numba_available() else "the numba kernel runs on CPU, with numba installed"
        self.kernel_name = resolve_kernel(kernel, compile, why)
        spec = self.spec
        self.qtable = experiment.loss.qtable
        self.temperature, self.lr, self.gamma = spec.temperature, spec.lr, spec.gamma
        self.kernel = torch.compile(self._kernel, dynamic=True, fullgraph=True) if compile else self._kernel

    def _open(self, resume):
        super()._open(resume)
        if self.kernel_name == "numba":
            self._numba_tables()

    def _numba_tables(self) -> None:
        """The shaping rule as tables (``SubgoalShaping.lookup_tables``), the reset values, the
        dynamics and the update's numbers, as the compiled loop's named tuples of numpy arrays."""
        n, base, spec, nb = self.n_envs, self.base, self.spec, sarsa_numba
        self._env = nb.FourRoomsDynamics(base.table.numpy(), spec.goal, spec.start, spec.goal_reward,
                                         float(np.float32(spec.slip)), 0 if self.max_steps is None else int(self.max_steps))
        self._rates = nb.SarsaRates(self.gamma, self.lr, sarsa_numba.torch_add_fuses(), self.temperature,
                                    spec.target == "expected")
        if self.shaping is not None:
            obs = torch.arange(base.table.shape[0], dtype=self._start_observation().dtype)
            tab = self.shaping.lookup_tables(obs, torch.Size([n]))
            rows = tab["new_node"].shape[0]
            self._tables = nb.LookupTables(
                True, tab["new_node"].numpy(), tab["advanced"].numpy(), tab["on_subgoal"].numpy(),
                tab["potential"].numpy(), (torch.arange(n) if rows > 1 else torch.zeros(n, dtype=torch.long)).numpy(),
                self.node0.numpy(), self.count0.numpy(), self.phi0.numpy(),
                spec.shaping.terminal_potential == "zero", spec.shaping.gamma)
        else:
            self._tables = nb.LookupTables(
                False, np.zeros((1, 1, 1), np.int64), np.zeros((1, 1, 1), np.bool_), np.zeros((1, 1), np.bool_),
                np.zeros((1, 1, 2, 2), np.float32), np.zeros(n, np.int64), np.zeros(n, np.int64),
                np.zeros(n, np.int64), np.zeros(n, np.float32), False, 0.0)

    def _start(self, fresh: bool) -> None:
        self.s = torch.full((self.n_envs,), self.spec.start, dtype=torch.long)
        # The Collector's first policy call: [n, 4] uniforms for a_0 at the reset state.
        u = torch.rand(self.n_envs, self.base.n_actions) if fresh else None
        self.a = None if u is None else gumbel_max(self.qtable.table.detach()[self.idx, self.s] / self.temperature, u)

    def _start_observation(self) -> torch.Tensor:
        return torch.full((self.n_envs,), self.spec.start, dtype=torch.long)

    def extra_state_dict(self) -> dict:
        return {"env_rng": self.base.rng.get_state()}

    def _restore(self, state: dict) -> None:
        super()._restore(state)
        self.base.rng.set_state(state["env_rng"])

    # -- one step --------------------------------------------------------------------------------
    def _kernel(self, table, idx, rows, loop, draws):
        """One env step, its shaping, the next actions and the SARSA TD error of every run in the batch.

        Everything that changes during a job is an argument (what changes when runs leave the
        batch, too), so that ``torch.compile`` traces it once: the shaping's ``rows`` (centres,
        valid, successors), the ``loop`` tensors (s, a, node, count, phi, steps, returns) and the
        step's ``draws`` (slip u and shift, the uniforms of a_{t+1} and of a fresh a')."""
        base = self.base
        centres, valid, successors = rows
        s, a, node, count, phi, steps, ep_ret, ep_env_ret = loop
        u_slip, shift, u_next, u_fresh = draws
        if u_slip is not None:
            u_slip, shift = u_slip[idx], shift[idx]
        u_next, u_fresh = u_next[idx], u_fresh[idx]
        s2 = fourrooms_move(base.table, s, a, self.spec.slip, u_slip, shift)
        terminated = s2 == self.spec.goal
        reward = terminated.to(torch.float32) * self.spec.goal_reward
        steps = steps + 1
        truncated = torch.zeros_like(terminated) if self.max_steps is None else steps >= self.max_steps
        done = terminated | truncated
        truncated = done & ~terminated
        node, count, phi_next, shaped = self.shape(s2, reward, terminated, node, count, phi, centres, valid, successors)
        ep_ret = ep_ret + shaped
        ep_env_ret = ep_env_ret + reward
        # The next state of the stream (a reset one where the episode ended) and its action.
        s_next = torch.where(done, self.spec.start, s2)
        a_next = gumbel_max(table[idx, s_next] / self.temperature, u_next)
        # a' of the transition: the executed next action, or drawn afresh at s' after a truncation.
        q_next = table[idx, s2]
        fresh = gumbel_max(q_next / self.temperature, u_fresh)
        a_prime = torch.where(truncated, fresh, a_next)
        q_sa = table[idx, s, a]
        target = td0_target(shaped, self.x.loss.next_value(q_next, a_prime), terminated, self.gamma)
        td = target - q_sa
        q_new = q_sa.add(td, alpha=self.lr)
        # One host read per step: did an episode end, is anything non-finite (checked before the update
        # is written: a finite TD error times a large lr may still overflow).
        flags = torch.stack((done.any(), ~(torch.isfinite(shaped) & torch.isfinite(td) & torch.isfinite(q_new)).all()))
        return (s_next, a_next, node, count, phi_next, steps, ep_ret, ep_env_ret, shaped, td, q_new, terminated, done,
                flags)

    def _iterate(self) -> bool:
        if self.kernel_name == "numba":
            return self._iterate_numba()
        idx, n = self.idx, self.n_envs
        u_slip, shift = self.base.slip_draws()
        # The policy's two draws of the Collector engine: a_{t+1} at the next state, then a fresh a'.
        u_next = torch.rand(n, self.base.n_actions)
        u_fresh = torch.rand(n, self.base.n_actions)
        table = self.qtable.table.detach()
        (s_next, a_next, node, count, phi_next, steps, ep_ret, ep_env_ret, shaped, td, q_new, terminated, done,
         flags) = self.kernel(table, idx, (self.centres, self.valid, self.successors),
                              (self.s, self.a, self.node, self.count, self.phi, self.steps, self.ep_ret,
                               self.ep_env_ret), (u_slip, shift, u_next, u_fresh))
        any_done, nonfinite = flags.tolist()
        if nonfinite:  # the runs' 1-based env step: every run in the batch made the job's iterations
            check_finite([("reward", shaped), ("td_error", td), ("Q value after the update", q_new)], idx,
                         self.stats.iterations + 1)
        table.index_put_((idx, self.s, self.a), q_new)  # = one SGD step on SARSALoss: Q(s, a) + lr * td
        self.s, self.a = s_next, a_next
        return self.after_step(td, any_done, done, terminated, (steps, ep_ret, ep_env_ret, node, count, phi_next))

    def _iterate_numba(self) -> bool:
        """A block of :attr:`BLOCK` steps of every run in the batch (:func:`sarsa_numba.sarsa_block`)."""
        base, n, k = self.base, self.n_envs, self.BLOCK
        # The torch kernel's draws of k steps, in its order (for the whole batch, indexed by env):
        # the env's slip u and shift, then the policy's [n, 4] uniforms of a_{t+1} and of a fresh a'.
        if self.spec.slip != 0.0:
            u_slip, shift = base.slip_draws(steps=k)
        else:
            u_slip, shift = torch.zeros(1, 1), torch.zeros(1, 1, dtype=torch.long)
        u_act = torch.rand(k, 2, n, base.n_actions)  # = k steps of two torch.rand(n, 4)
        # The noise of the runs in the batch only (a job's tail costs the runs still learning).
        g_act = gumbel_noise(u_act if self.idx.numel() == n else u_act[:, :, self.idx])
        loop = sarsa_numba.SarsaLoop(self.idx.numpy(), self.qtable.table.detach().numpy(), self.s.numpy(),
                                     self.a.numpy())
        draws = sarsa_numba.SarsaDraws(u_slip.numpy(), shift.numpy(), g_act.numpy())
        out = np.zeros(OUT_SIZE)
        sarsa_numba.sarsa_block(k, self.episodes, loop, self.numba_counters(), draws, self._env, self._tables,
                                self._rates, self.episode_log.arrays(), out)
        if out[OUT_ERROR] == sarsa_numba.COUNT_OVERFLOW:
            raise RuntimeError(f"run {int(self.idx[int(out[OUT_SLOT])])} counted more subgoals than its series has: "
                               "the series' graph has a cycle (a bug: SubgoalSeries builds acyclic ones)")
        return self._after_block(out, sarsa_numba.ERROR_NAMES)
