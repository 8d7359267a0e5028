"""The trainer of a Gymnasium job: its learnings one after another, each a TorchRL ``Collector`` over
its ``num_envs`` env copies and its learner's update per batch, inside the shared job loop
(checkpoints, Ctrl-C, the NaN stop, the progress bar).

Runs are a loop here, not a batch dimension: each learning has its own networks, optimiser,
replay buffer and env copies, seeded ``run_seed(seed, run)``. A run ends when it has logged
``episodes`` episodes (its copies' episodes in the order they end; a batch's extra ones are not
logged). A checkpoint holds the finished runs; a resumed job re-runs the unfinished one from its
start with the same seed (a Gymnasium env's state cannot be saved in general), so on CPU its
outputs equal those of an uninterrupted job.
"""
from __future__ import annotations

import math
import time

import torch
from torchrl.collectors import Collector

from srs_torchrl.training.checkpoint import Checkpointer, NonFiniteError
from srs_torchrl.training.engines.base import EpisodeStats
from srs_torchrl.training.episode_log import EpisodeLog
from srs_torchrl.training.job_loop import LoopSteps, run_loop
from srs_torchrl.training.domains.gym.env import make_gym_env
from srs_torchrl.training.domains.gym.spec import run_seed

__all__ = ["GymTrainer"]


class GymTrainer(LoopSteps):
    """Trains every learning of a :class:`~srs_torchrl.training.domains.gym.build.GymExperiment`.

    Args:
        experiment: from :func:`~srs_torchrl.training.domains.gym.build.build_gym_experiment`.
        logger: a torchrl logger or None; ``log_interval``: batches between TensorBoard points.
        progress: a tqdm bar over logged episodes.

    Examples:
        >>> # python -m srs_torchrl.train env=gym env.id=CartPole-v1 agent=dqn shaping=none runs=2 episodes=20
    """

    def __init__(self, experiment, logger=None, log_interval: int = 50, progress: bool = False):
        self.x = experiment
        spec = experiment.spec
        self.logger, self.log_interval, self.progress = logger, max(int(log_interval), 1), progress
        self.episodes, self.learnings = spec.episodes, spec.learnings
        self.episode_log = EpisodeLog(experiment.series_labels, spec.episodes)
        self.stats = EpisodeStats()
        self.n_envs = spec.learnings  # the log's rows (the runner's EpisodeJob reads it so)
        self.run_steps = [0] * spec.learnings  # env steps each finished run took
        self.collector = None

    # -- one run ---------------------------------------------------------------------------------
    def _start_run(self, r: int) -> None:
        spec = self.x.spec
        seed = run_seed(spec.seed, r)
        torch.manual_seed(seed)
        env = make_gym_env(spec, seed, self.x.shaping_for(r), self.x.subgoals)
        self.learner = self.x.learner_cls(spec.agent, env, spec.gamma)
        n = spec.num_envs
        frames = math.ceil(self.learner.frames_per_batch / n) * n
        rng = torch.get_rng_state()
        self.collector = Collector(env, self.learner.policy, frames_per_batch=frames, total_frames=-1,
                                   init_random_frames=self.learner.init_random_frames or None,
                                   auto_register_policy_transforms=False)
        torch.set_rng_state(rng)
        self._batches = iter(self.collector)
        self.episode_log.filled[r] = 0  # a resumed run starts again
        self.current, self.run_frames, self.run_batches, self.done_r = r, 0, 0, 0
        self._window = []

    def _end_run(self) -> None:
        self.run_steps[self.current] = self.run_frames
        self.collector.shutdown()
        self.collector = None

    def _log_episodes(self, data) -> None:
        nxt = data.get("next")
        done = nxt.get("done").squeeze(-1)  # [N, T]
        if not bool(done.any()):
            return
        # Episodes in the order they end: by time, then by env copy.
        t_idx, e_idx = done.transpose(0, 1).nonzero(as_tuple=True)
        take = min(int(t_idx.numel()), self.episodes - self.done_r)
        t_idx, e_idx = t_idx[:take], e_idx[:take]

        def at(key):
            return nxt.get(key).squeeze(-1)[e_idx, t_idx]

        shaped = at("episode_reward")
        env_ret = at("episode_env_reward") if self.x.shaped else shaped
        subgoals = at("subgoal_count") if self.x.shaped else torch.zeros_like(t_idx)
        episode = self.done_r + torch.arange(1, take + 1)
        run = torch.full((take,), self.current, dtype=torch.long)
        self.episode_log.add(run, episode, at("step_count"), at("terminated"), env_ret, shaped, subgoals)
        self.done_r += take
        self._window.append((env_ret.double(), shaped.double(), at("step_count").double(), subgoals.double()))
        if self.bar is not None:
            self.bar.update(take)

    # -- run_loop's steps ------------------------------------------------------------------------
    def loop_open(self, resume):
        start = 0
        if resume is not None:
            self.episode_log.load_state_dict(resume["episode_log"])
            self.run_steps = list(resume["run_steps"])
            start = int(resume["run"])
            self.stats.env_steps = sum(self.run_steps)
            self._wall_before = float(resume["wall_s"])
        self._t_log, self._steps_log = time.perf_counter(), self.stats.env_steps
        self._start_run(start)

    def loop_step(self) -> bool:
        data = next(self._batches)
        frames = data.numel()
        reward = data.get(("next", "reward"))
        if not bool(torch.isfinite(reward).all()):
            raise NonFiniteError(f"non-finite reward in run {self.current} within env steps {self.run_frames + 1}-"
                                 f"{self.run_frames + frames}")
        self.run_frames += frames
        self.stats.env_steps += frames
        self.stats.iterations += 1
        self.run_batches += 1
        self._log_episodes(data)
        if self.done_r >= self.episodes:
            self._end_run()
            if self.current + 1 == self.learnings:
                return True
            self._start_run(self.current + 1)
            return False
        losses = self.learner.update(data)
        self.learner.after_batch(frames)
        if self.logger is not None and self.run_batches % self.log_interval == 0:
            self._log_scalars(losses)
        return False

    def _log_scalars(self, losses: dict) -> None:
        lg, step, now = self.logger, self.stats.env_steps, time.perf_counter()
        lg.log_scalar("charts/SPS", (step - self._steps_log) / max(now - self._t_log, 1e-9), step=step)
        self._t_log, self._steps_log = now, step
        lg.log_scalar("charts/run", float(self.current), step=step)
        for k, v in losses.items():
            lg.log_scalar(f"losses/{k}", v, step=step)
        if self._window:
            cols = [torch.cat(c) for c in zip(*self._window)]
            for name, v in zip(("episode_env_return_mean", "episode_shaped_return_mean", "episode_steps_mean",
                                "subgoals_reached_mean"), cols):
                lg.log_scalar(f"charts/{name}", v.mean().item(), step=step)
            self._window = []

    def checkpoint_state(self) -> dict:
        """The finished runs (the running one starts again on resume, with its own seed)."""
        state = self.episode_log.state_dict()
        state["filled"][self.current] = 0
        return {"engine": type(self).__name__, "run": self.current, "episode_log": state,
                "run_steps": list(self.run_steps), "wall_s": self._wall_before + time.perf_counter() - self._t0}

    def position(self) -> str:
        return f"in run {self.current + 1} of {self.learnings} after {self.run_frames} of its env steps"

    def progress_bar(self) -> dict:
        return dict(total=self.learnings * self.episodes, initial=self.episode_log.num_rows, unit="ep",
                    desc="episodes")

    def loop_close(self) -> None:
        if self.collector is not None:
            self.collector.shutdown()
            self.collector = None

    def run(self, checkpointer: Checkpointer | None = None, resume: dict | None = None) -> EpisodeLog:
        """Trains every run (checkpoints every ``interval_s`` and on Ctrl-C); returns the episode log."""
        self._t0, self._wall_before = time.perf_counter(), 0.0
        if resume is not None and resume.get("engine") != type(self).__name__:
            raise ValueError(f"the checkpoint was written by {resume.get('engine')!r}, not a Gymnasium job")
        run_loop(self, checkpointer, resume)
        self.stats.env_steps = sum(self.run_steps)
        self.stats.wall_s = self._wall_before + time.perf_counter() - self._t0
        return self.episode_log
