"""What every on-policy engine shares: the episode log, the stats, the progress bar, the
TensorBoard window, the checkpoint cadence and the SIGINT stop. An engine only steps and learns."""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import torch

from srs_torchrl.training.checkpoint import Checkpointer, NonFiniteError
from srs_torchrl.training.episode_log import EpisodeLog
from srs_torchrl.training.job_loop import LoopSteps, potential_state, restore_potential, run_loop

__all__ = ["OnPolicyEngine", "EpisodeStats", "check_finite", "check_parameters_finite", "first_nonfinite"]


@dataclass
class EpisodeStats:
    """Counters of an episode-budget job (the off-policy trainer's are ``offpolicy.EpochStats``)."""

    env_steps: int = 0       # env steps of learning runs (a finished run's steps no longer count)
    iterations: int = 0      # batched steps (collector: batches)
    wall_s: float = 0.0
    td_error_sum: float = 0.0
    td_error_count: int = 0
    extra: dict = field(default_factory=dict)


def first_nonfinite(checks, runs: torch.Tensor, first_step: int) -> None:
    """Raises :class:`NonFiniteError` naming the first non-finite value *in time*: the earliest
    step, then the lowest run, then the first of ``checks`` (the order they are computed in).

    ``checks`` are ``(name, value [m, T, ...])`` over the runs ``runs`` ``[m]`` (their env
    indices) and ``T`` consecutive steps, the first of which is the runs' 1-based env step
    ``first_step``; the numba kernels report the same failure (:mod:`.kernel_out`)."""
    flags = [~torch.isfinite(v.reshape(v.shape[0], v.shape[1], -1)) for _, v in checks]
    bad = torch.stack([f.any(-1) for f in flags]).any(0)  # [m, T]
    if not bool(bad.any()):
        return
    t = int(torch.nonzero(bad.any(0))[0])
    i = int(torch.nonzero(bad[:, t])[0])
    for (name, value), flag in zip(checks, flags):
        if bool(flag[i, t].any()):
            v = value.reshape(value.shape[0], value.shape[1], -1)[i, t][flag[i, t]][0].item()
            raise NonFiniteError(f"non-finite {name} ({v}) at step {first_step + t} of run {int(runs[i])}")


def check_finite(checks, runs: torch.Tensor, step: int) -> None:
    """:func:`first_nonfinite` for one step: ``checks`` are ``(name, value [m, ...])``."""
    first_nonfinite([(name, v.reshape(v.shape[0], 1, -1)) for name, v in checks], runs, step)


def check_parameters_finite(module: torch.nn.Module, when: str) -> None:
    """Raises :class:`NonFiniteError` naming the first parameter and run with a NaN or infinite weight.

    The parameters of the batched learners have the run as their leading dim (``[R, ...]``)."""
    for name, p in module.named_parameters():
        value = p.detach()
        if not bool(torch.isfinite(value).all()):
            bad = ~torch.isfinite(value.reshape(value.shape[0], -1) if value.ndim else value.reshape(1, 1))
            run = int(torch.nonzero(bad.any(-1))[0])
            raise NonFiniteError(f"non-finite learner parameter {name} in run {run} ({when})")


class OnPolicyEngine(LoopSteps):
    """Runs every env of the batch until each has learned for exactly ``episodes`` episodes.

    Subclasses implement ``_open(resume)`` (build the loop state, or restore it),
    ``_iterate() -> bool`` (one batched step and its update; True when every run is done),
    ``_close()`` and ``engine_state()`` / ``_restore(state)`` for checkpoints. The base class
    owns the loop: checkpoints every ``checkpointer.interval_s``, SIGINT (a checkpoint, then
    :class:`Interrupted`), the progress bar over finished episodes and the TensorBoard
    scalars of the episodes finished since the last log.

    Args:
        experiment: env, policy, loss and optimizer from :func:`build_experiment`.
        episodes: the episode budget of every run.
        logger: a torchrl logger (or None); ``log_interval`` in iterations.
        progress: a tqdm bar over finished episodes.
    """

    #: Scalars are logged every ``log_interval`` iterations but at most this often: a fused
    #: engine iterates thousands of times a second.
    MIN_LOG_S = 0.5

    def __init__(self, experiment, episodes: int, logger=None, log_interval: int = 50, progress: bool = False):
        if episodes < 1:
            raise ValueError(f"episodes={episodes} must be >= 1")
        self.x = experiment
        self.episodes = int(episodes)
        self.logger = logger
        self.log_interval = max(int(log_interval), 1)
        self.progress = progress
        self.n_envs = experiment.env.batch_size.numel()
        self.episode_log = EpisodeLog(experiment.series_labels, self.episodes)
        self.stats = EpisodeStats()
        self._logged_filled = torch.zeros(self.n_envs, dtype=torch.long)

    # -- to implement --------------------------------------------------------------------------
    def _open(self, resume: dict | None) -> None:
        raise NotImplementedError

    def _iterate(self) -> bool:
        raise NotImplementedError

    def _close(self) -> None:
        pass

    def engine_state(self) -> dict:
        raise NotImplementedError

    def _restore(self, state: dict) -> None:
        raise NotImplementedError

    # -- shared --------------------------------------------------------------------------------
    def learned_potential(self):
        """The env's learned (non-stationary) potential, if its shaping has one."""
        transforms = getattr(self.x.env, "transform", None)
        for t in (transforms if transforms is not None else []):
            pot = getattr(t, "potential", None)
            if pot is not None and not pot.stationary:
                return pot
        return None

    def state_dict(self) -> dict:
        """Everything that determines the rest of the job (CPU: bit-identical continuation)."""
        pot = self.learned_potential()
        return {
            "engine": type(self).__name__,
            "episode_log": self.episode_log.state_dict(),
            "torch_rng": torch.get_rng_state(),
            "loss": self.x.loss.state_dict(),
            "policy": self.x.policy.state_dict(),
            "optimizer": self.x.optimizer.state_dict(),
            "learned_potential": potential_state(pot),
            "stats": {"env_steps": self.stats.env_steps, "iterations": self.stats.iterations,
                      "wall_s": self._wall_before + time.perf_counter() - self._t0},
            **self.engine_state(),
        }

    def load_state_dict(self, state: dict) -> None:
        if state.get("engine") != type(self).__name__:
            raise ValueError(f"the checkpoint was written by engine {state.get('engine')!r}, this job runs "
                             f"{type(self).__name__}: resume with the job's own engine= setting")
        self.x.loss.load_state_dict(state["loss"])
        self.x.policy.load_state_dict(state["policy"])
        self.x.optimizer.load_state_dict(state["optimizer"])
        restore_potential(self.learned_potential(), state.get("learned_potential"))
        self.episode_log.load_state_dict(state["episode_log"])
        self._logged_filled = self.episode_log.filled.clone()
        self.stats.env_steps = state["stats"]["env_steps"]
        self.stats.iterations = state["stats"]["iterations"]
        self._wall_before = state["stats"]["wall_s"]
        self._restore(state)
        torch.set_rng_state(state["torch_rng"])  # last: building the loop state may have drawn from it

    def run(self, checkpointer: Checkpointer | None = None, resume: dict | None = None) -> EpisodeLog:
        """Trains until every run has its episodes (in :func:`~srs_torchrl.training.job_loop.run_loop`:
        checkpoints every ``interval_s`` seconds and on SIGINT, then :class:`Interrupted`); returns
        the episode log. ``resume`` is a loaded checkpoint to continue from."""
        self._t0 = time.perf_counter()
        self._wall_before = 0.0
        run_loop(self, checkpointer, resume)
        self.stats.wall_s = self._wall_before + time.perf_counter() - self._t0
        loop_s, loop_steps = time.perf_counter() - self._t_loop, self.stats.env_steps - self._steps0
        full_s, full_steps = self._full_batch or (loop_s, loop_steps)
        if full_s > 0 and full_steps > 0 and loop_s > 0:
            # The tail: how much longer the job took than its learned steps at the full batch's rate.
            full_sps = full_steps / full_s
            self.stats.extra.update(full_batch_steps_per_second=full_sps, full_batch_s=full_s,
                                    tail_ratio=loop_s / (loop_steps / full_sps))
        return self.episode_log

    # -- the steps of the job loop -------------------------------------------------------------
    def loop_open(self, resume):
        self._open(resume)
        if resume is not None:
            self.load_state_dict(resume)
        self._t_log, self._steps_at_log = time.perf_counter(), self.stats.env_steps
        self._iterations_at_log = self.stats.iterations
        self._t_loop, self._steps0, self._full_batch = time.perf_counter(), self.stats.env_steps, None

    def progress_bar(self) -> dict:
        return dict(total=self.n_envs * self.episodes, initial=self.episode_log.num_rows, unit="ep", desc="episodes",
                    smoothing=0.05)

    def loop_step(self) -> bool:
        done = self._iterate()
        self.stats.iterations += 1
        if done:
            return True
        if self._full_batch is None and self.active_runs() < self.n_envs:
            self._full_batch = (time.perf_counter() - self._t_loop, self.stats.env_steps - self._steps0)
        # Every log_interval iterations (an engine may do several batched steps per call), at
        # most every MIN_LOG_S.
        if (self.logger is not None and self.stats.iterations - self._iterations_at_log >= self.log_interval
                and time.perf_counter() - self._t_log >= self.MIN_LOG_S):
            self._log_scalars()
        return False

    def checkpoint_state(self) -> dict:
        # Every parameter, as often as checkpoints (the steps check what they use).
        check_parameters_finite(self.x.loss, f"after {self.stats.env_steps} env steps")
        return self.state_dict()

    def position(self) -> str:
        return f"after {self.stats.env_steps} env steps"

    def loop_finish(self) -> None:
        # A job never ends normally with NaN or infinite weights, whatever its engine.
        check_parameters_finite(self.x.loss, "at the end of the job")
        if self.logger is not None:
            self._log_scalars()

    def loop_close(self) -> None:
        self._close()

    def active_runs(self) -> int:
        """How many runs the engine still steps (a fused engine drops the finished ones)."""
        idx = getattr(self, "idx", None)
        return self.n_envs if idx is None else int(idx.shape[0])

    def _episodes_ended(self, count: int) -> None:
        if self.bar is not None:
            self.bar.update(count)

    def _observe_td(self, td_abs: torch.Tensor) -> None:
        """Adds learned transitions' absolute TD errors to the logged mean (when logging)."""
        if self.logger is not None:  # (a host read per step: only when the scalars are logged)
            self.stats.td_error_sum += float(td_abs.sum())
            self.stats.td_error_count += int(td_abs.numel())

    def _log_scalars(self) -> None:
        step = self.stats.env_steps
        now = time.perf_counter()
        lg = self.logger
        lg.log_scalar("charts/SPS", (step - self._steps_at_log) / max(now - self._t_log, 1e-9), step=step)
        self._t_log, self._steps_at_log, self._iterations_at_log = now, step, self.stats.iterations
        potential = self.learned_potential()
        if potential is not None:  # its value of every abstract state, averaged over runs
            for k in range(potential.values.shape[-1]):
                lg.log_scalar(f"potential/value_node{k}", potential.values[:, k].mean().item(), step=step)
        if self.stats.td_error_count:
            lg.log_scalar("losses/td_error_abs_mean", self.stats.td_error_sum / self.stats.td_error_count, step=step)
            self.stats.td_error_sum, self.stats.td_error_count = 0.0, 0
        # The episodes finished since the last log, read from the log itself (nothing accumulates per step).
        log = self.episode_log
        lo, hi = int(self._logged_filled.min()), int(log.filled.max())  # only the columns that can be new
        if hi <= lo:
            return
        cols = torch.arange(lo, hi).unsqueeze(0)
        window = (cols >= self._logged_filled.unsqueeze(1)) & (cols < log.filled.unsqueeze(1))
        self._logged_filled = log.filled.clone()
        if not bool(window.any()):
            return
        data = {k: v[:, lo:hi][window] for k, v in log.data.items()}
        steps = data["steps"].double()
        lg.log_scalar("charts/episode_steps_mean", steps.mean().item(), step=step)
        for q in (0.1, 0.5, 0.9):
            lg.log_scalar(f"charts/episode_steps_q{int(q * 100):02d}", steps.quantile(q).item(), step=step)
        lg.log_scalar("charts/episode_env_return_mean", data["env_return"].mean().item(), step=step)
        lg.log_scalar("charts/episode_shaped_return_mean", data["shaped_return"].mean().item(), step=step)
        lg.log_scalar("charts/subgoals_reached_mean", data["subgoals"].double().mean().item(), step=step)
        lg.log_scalar("charts/episodes_logged", float(log.num_rows), step=step)


