"""What the fused engines share: the loop state of the runs still learning, the shaping's
per-env tensors for those runs, episode ends (log, reset) and dropping finished runs."""
from __future__ import annotations

import torch
from torchrl.envs import RewardSum

from srs_torchrl.shaping.transform import SubgoalShaping, advance_subgoals, shaping_term
from srs_torchrl.training.engines.base import OnPolicyEngine
from srs_torchrl.training.engines.kernel_out import (
    OUT_BATCHED, OUT_EPISODES, OUT_STEPS, OUT_TD_SUM, RunCounters, raise_failure,
)

__all__ = ["FusedEngine", "KERNELS", "common_unsupported", "env_transform", "resolve_kernel"]

#: engine=fused, its step kernel: ``auto`` (numba on CPU where the engine has one, else torch).
KERNELS = ("auto", "numba", "torch")


def env_transform(env, kind):
    """The first transform of type ``kind`` in a ``TransformedEnv`` (None if absent)."""
    for t in getattr(env, "transform", []):
        if isinstance(t, kind):
            return t
    return None


def resolve_kernel(kernel: str, compile: bool, why_not_numba: str | None, compiles: bool = True) -> str:
    """``numba`` or ``torch``: what ``kernel`` (``auto``, ``numba``, ``torch``) resolves to for a job
    whose numba kernel cannot run it for ``why_not_numba`` (None: it can); ``compile`` (torch.compile
    of the torch kernel) picks torch where the engine ``compiles``. The one place this is decided."""
    if kernel not in KERNELS:
        raise ValueError(f"kernel={kernel!r}: expected one of {KERNELS}")
    if kernel == "numba" and compile:
        raise ValueError("compile=true compiles the torch kernel with torch.compile: give kernel=torch (or auto), "
                         "not kernel=numba")
    if kernel == "numba" and why_not_numba is not None:
        raise ValueError(f"kernel=numba cannot run this job: {why_not_numba}; use kernel=torch (or kernel=auto)")
    return "torch" if kernel == "torch" or (compile and compiles) or why_not_numba is not None else "numba"


def common_unsupported(experiment) -> str | None:
    """What no fused engine implements (None if the env's transforms are the standard ones)."""
    env = experiment.env
    if getattr(experiment, "spec", None) is None:
        return "an experiment without a domain spec (build_experiment makes one)"
    if env_transform(env, RewardSum) is None:
        return "an env without RewardSum (the episode returns)"
    shaping = experiment.spec.shaping
    if shaping is not None and shaping.potential == "learned":
        return "a learned potential (the fused engines implement the fixed potentials)"
    if type(experiment.optimizer) is not torch.optim.SGD:
        return "an optimizer other than plain SGD"
    return None


class FusedEngine(OnPolicyEngine):
    """Base of the fused engines: every per-run tensor of the loop is ``[m]`` (or ``[m, ...]``)
    over the runs still learning, ``idx`` their env indices; random numbers are drawn for the
    whole batch (as the Collector engine draws them) and indexed with ``idx``.

    Subclasses list their loop tensors in ``STATE`` and implement ``_start()`` (the first
    state, before any step), ``_start_observation()`` (the observation of the reset state) and
    ``_iterate()``; they call :meth:`shape` for the shaping and :meth:`end_episodes` when some
    episode ended. An episode's shaping state starts from the history of the reset state
    (``SubgoalShaping.initial_state``, computed once per job: every episode starts there).
    """

    #: Loop tensors common to every fused engine (a subclass adds its own).
    STATE = ("idx", "node", "count", "phi", "steps", "ep_ret", "ep_env_ret", "episodes_done")

    #: ``unsupported(experiment) -> str | None``: why this engine cannot run a job (a subclass's;
    #: asked once, by ``runner.make_engine``).
    unsupported = staticmethod(lambda experiment: None)

    def __init__(self, experiment, episodes, logger=None, log_interval=50, progress=False):
        super().__init__(experiment, episodes, logger, log_interval, progress)
        self.spec = experiment.spec  # every number of the job (nothing is read back out of a module)
        self.base = experiment.env.base_env
        self.max_steps = self.spec.max_steps  # the time limit (a truncation)
        self.shaping = env_transform(experiment.env, SubgoalShaping)
        self.extra_state: dict = {}

    # -- loop state ------------------------------------------------------------------------------
    def _open(self, resume):
        n = self.n_envs
        self.idx = torch.arange(n)
        self.node = torch.zeros(n, dtype=torch.long)
        self.count = torch.zeros(n, dtype=torch.long)
        self.phi = torch.zeros(n, dtype=torch.float32)
        self.centres = self.valid = self.successors = self.requires = None
        if self.shaping is not None:
            # The history h0 = [s0] of the reset state, as SubgoalShaping._reset computes it: a
            # subgoal at the start state counts there, and Phi(h0) is its potential.
            node0, count0, phi0 = self.shaping.initial_state(self._start_observation(), torch.Size([n]))
            self.node0, self.count0, self.phi0 = node0.reshape(n), count0.reshape(n), phi0.reshape(n)
            self.node, self.count, self.phi = self.node0.clone(), self.count0.clone(), self.phi0.clone()
            self._rows()
        self.steps = torch.zeros(n, dtype=torch.long)
        self.ep_ret = torch.zeros(n, dtype=torch.float32)
        self.ep_env_ret = torch.zeros(n, dtype=torch.float32)
        self.episodes_done = torch.zeros(n, dtype=torch.long)
        self._start(resume is None)

    def _start(self, fresh: bool) -> None:
        raise NotImplementedError

    def _start_observation(self) -> torch.Tensor:
        """``[n_envs, ...]`` the observation of the reset state (what the shaping reads at a reset)."""
        raise NotImplementedError

    def _rows(self):
        """The shaping's per-env tensors for the runs in the batch."""
        sh, idx = self.shaping, self.idx
        self.centres = sh.centres[idx] if sh.centres.shape[0] > 1 else sh.centres
        self.valid = sh.valid[idx] if sh.valid.shape[0] > 1 else sh.valid
        self.successors = sh.successors[idx] if sh.successors.shape[0] > 1 else sh.successors
        # A partial order's predecessor bitmasks (None for ordered and branching series); read by
        # shape() from self, as it changes only with the rows.
        self.requires = None if sh.requires is None else (sh.requires[idx] if sh.requires.shape[0] > 1 else sh.requires)
        self.achiever = sh.achiever.rows(idx)
        self.node0_rows, self.count0_rows, self.phi0_rows = self.node0[idx], self.count0[idx], self.phi0[idx]

    def engine_state(self) -> dict:
        return {"loop": {k: getattr(self, k).clone() for k in self.STATE}, **self.extra_state_dict()}

    def extra_state_dict(self) -> dict:
        return {}

    def _restore(self, state: dict) -> None:
        for k in self.STATE:
            setattr(self, k, state["loop"][k].clone())
        if self.shaping is not None:
            self._rows()

    # -- pieces of a step ------------------------------------------------------------------------
    def shape(self, obs, reward, terminated, node, count, phi, centres, valid, successors):
        """The shaping of one step (``SubgoalShaping._step`` on flat tensors): new node, count,
        Phi and the shaped reward (the env reward without shaping)."""
        if self.shaping is None:
            return node, count, phi, reward
        sh = self.shaping
        hits = self.achiever(obs.reshape(obs.shape[0], -1), centres) & valid
        node, new_count, on_subgoal = advance_subgoals(hits, node, count, successors, self.requires)
        phi_next = sh.potential(new_count, node, on_subgoal, new_count != count).to(torch.float32)
        count = new_count
        spec = self.spec.shaping
        if sh.potential.potential_based:
            term = shaping_term(phi, phi_next, terminated, spec.gamma, spec.terminal_potential)
        else:  # a non-potential bonus (NaiveEntryBonus), as SubgoalShaping._step applies it
            term = sh.potential.bonus(phi, phi_next)
        shaped = reward + term.to(reward.dtype)
        return node, count, phi_next, shaped

    def end_episodes(self, done, terminated, steps, ep_ret, ep_env_ret, node, count, phi_next) -> bool:
        """Logs the episodes that ended, resets their runs' counters (to the values of the
        start state's history), drops the runs that have their budget; True when no run is
        left. The subclass has set its own next state."""
        idx = self.idx
        subgoals = count if self.shaping is not None else torch.zeros_like(steps)
        self.episode_log.add(idx[done], self.episodes_done[done] + 1, steps[done], terminated[done], ep_env_ret[done],
                             ep_ret[done], subgoals[done])
        self._episodes_ended(int(done.sum()))
        zero = torch.zeros((), dtype=torch.long)
        self.steps = torch.where(done, zero, steps)
        self.ep_ret = torch.where(done, 0.0, ep_ret)
        self.ep_env_ret = torch.where(done, 0.0, ep_env_ret)
        if self.shaping is not None:
            self.node = torch.where(done, self.node0_rows, node)
            self.count = torch.where(done, self.count0_rows, count)
            self.phi = torch.where(done, self.phi0_rows, phi_next)
        else:
            self.node, self.count = torch.where(done, zero, node), torch.where(done, zero, count)
            self.phi = phi_next
        self.episodes_done = self.episodes_done + done.long()
        return self.drop_finished()

    def _after_block(self, out, names: dict) -> bool:
        """The bookkeeping after a numba kernel's block (its ``out``, :mod:`.kernel_out`): stats,
        progress, the NaN stop, finished runs leaving the batch; True when no run is left."""
        steps = int(out[OUT_STEPS])
        self.stats.env_steps += steps
        if self.logger is not None:
            self.stats.td_error_sum += float(out[OUT_TD_SUM])
            self.stats.td_error_count += steps
        self._episodes_ended(int(out[OUT_EPISODES]))
        raise_failure(out, names, self.idx, self.stats.iterations)
        self.stats.iterations += max(int(out[OUT_BATCHED]), 1) - 1  # batched steps (the loop adds the last one)
        return self.drop_finished()

    def drop_finished(self) -> bool:
        """Drops the runs that have their budget from the batch; True when no run is left."""
        keep = self.episodes_done < self.episodes
        if bool(keep.all()):
            return False
        if not bool(keep.any()):
            return True
        self.keep_runs(keep)
        return False

    def numba_counters(self) -> RunCounters:
        """The loop's episode counters as the numba kernels' :class:`RunCounters` (numpy views)."""
        return RunCounters(self.node.numpy(), self.count.numpy(), self.phi.numpy(), self.steps.numpy(),
                           self.ep_ret.numpy(), self.ep_env_ret.numpy(), self.episodes_done.numpy())

    def after_step(self, td, any_done, done, terminated, next_episode) -> bool:
        """The end of a torch kernel's step: the logged TD errors, the env steps, then the episodes
        that ended (``next_episode``: steps, returns, node, count and Phi after the step)."""
        if self.logger is not None:
            self._observe_td(td.abs())
        self.stats.env_steps += self.idx.numel()
        if not any_done:
            self.continue_episodes(*next_episode)
            return False
        return self.end_episodes(done, terminated, *next_episode)

    def keep_runs(self, keep: torch.Tensor) -> None:
        """Drops the runs of the batch where ``keep`` is False: every loop tensor of ``STATE``
        (the one place rows leave the batch), then the shaping's per-run rows."""
        for k in self.STATE:
            setattr(self, k, getattr(self, k)[keep].contiguous())
        if self.shaping is not None:
            self._rows()

    def continue_episodes(self, steps, ep_ret, ep_env_ret, node, count, phi_next) -> None:
        self.node, self.count, self.phi = node, count, phi_next
        self.steps, self.ep_ret, self.ep_env_ret = steps, ep_ret, ep_env_ret
