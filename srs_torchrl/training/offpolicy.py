"""The off-policy trainer: Baselines' epochs of cycles (rollouts, then batches), for DDPG.

One epoch = ``cycles`` cycles, then ``test_rollouts`` greedy test episodes per env worker. One
cycle = ``rollouts_per_cycle`` exploring episodes of every env worker (a ``Collector`` batch of
whole episodes: it resets every env before each batch, and a batch is ``max_steps`` steps of
every env), stored in the replay buffer, the normaliser updated with them, then ``batches``
gradient steps on batches of ``batch_size`` transitions of every run, then one soft target
update. This is the loop of ``baselines/her/her.py: train`` with ``n_cycles``, ``n_batches``,
``rollout_batch_size`` and ``n_test_rollouts``.

Runs are a batch dimension: env ``b`` is worker ``b % W`` of run ``b // W``. The replay buffer
holds, in each slot, one transition of every run (``LazyTensorStorage`` of ``[R]`` elements),
so a sampled batch ``[B, R]`` is transposed to ``[R, B]``: row ``r`` holds only run ``r``'s
transitions. Each stored transition keeps the subgoal state of both of its ends
(``subgoal_count``/``subgoal_node``/``subgoal_potential`` at ``t`` and ``t + 1``) beside the
shaped and the env reward, so its shaping stays attached to it; a potential that changes while
learning (``Potential.stationary`` False: the learned one) has its shaping recomputed at sample
time from the stored abstract states: ``r = r_env + gamma * Phi(z') - Phi(z)``.

With hindsight replay (``agent.her``, a goal-conditioned env: the networks see
``[observation, desired_goal]``) the buffer is a ``her_sampler.HindsightReplayBuffer`` (with
``agent.her_sampler=torchrl`` a ``hindsight.HindsightReplay``: a ``HERReplayBuffer`` per run, the same
draws); a relabelled transition's env reward is ``compute_reward`` on the new goal, its shaping term
``F = r - r_env`` is kept (a learned one recomputed), ``r = r_env + F``; the normaliser sees relabelled goals.
Multi-goal envs draw a new goal every episode from their own generators; so that a resumed job
draws the same goals, the env is reseeded (``EnvBase.set_seed``) before every rollout batch with a
seed that depends only on the job's seed and the batch's index.

With ``agent.rollouts=async`` (or ``lagged``, the same data in one process) a cycle's rollouts
are those requested one cycle earlier, before that cycle's gradient steps (``rollout_actor``):
they run in a child process beside the gradient steps, their exploration noise from the actor's
own random stream.

Checkpoints are taken between cycles (every env has just ended an episode, so no env state is
in flight): networks, targets, optimisers, normaliser, the replay buffer (incrementally: the
transitions added since the last checkpoint, see ``buffer_checkpoint``), the learned
potential, the torch RNG and the logs (``async``: also the request in flight and the actor's
random state; a resumed job sends the request again). Fetch episodes start from the same state
whatever came before (the single-goal reset), so a resumed job is bit-identical on CPU.
"""
from __future__ import annotations

import time
from dataclasses import asdict, dataclass

import torch
from tensordict import TensorDictBase
from torchrl.collectors import Collector
from torchrl.data import ReplayBuffer
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.objectives import SoftUpdate

from srs_torchrl.agents.ddpg import BaselinesDDPGLoss, ObservationNormalizer
from srs_torchrl.shaping import SubgoalSeries, SubgoalShaping
from srs_torchrl.training.buffer_checkpoint import BufferCheckpoint
from srs_torchrl.training.checkpoint import Checkpointer, NonFiniteError
from srs_torchrl.training.epoch_log import EpochLog, episode_stats
from srs_torchrl.training.hindsight import HindsightCheckpoint, HindsightReplay
from srs_torchrl.training.job_loop import LoopSteps, potential_state, restore_potential, run_loop
from srs_torchrl.training.replay import sample_batch, store_rollouts
from srs_torchrl.training.rollout_actor import ROLLOUT_MODES, InlineRollouts, ProcessRollouts, RolloutActor, \
    RolloutRequest, actor_rng_state, load_potential, potential_snapshot, rollout_seed

__all__ = ["EpochStats", "OffPolicyExperiment", "OffPolicyTrainer"]


@dataclass
class OffPolicyExperiment:
    """Everything the off-policy trainer needs, built from one config (see ``domains.fetch.build``)."""

    env: EnvBase  # batched over runs x workers, run-major
    runs: int
    workers: int
    max_steps: int
    explore: torch.nn.Module  # acting policy with exploration (greedy under DETERMINISTIC)
    normalizer: ObservationNormalizer
    loss: BaselinesDDPGLoss
    actor_optimizer: torch.optim.Optimizer
    critic_optimizer: torch.optim.Optimizer
    updater: SoftUpdate
    buffer: ReplayBuffer | HindsightReplay
    series_labels: torch.Tensor  # [runs]: series label per run (-1: no shaping)
    series: SubgoalSeries | None = None  # one per run
    shaping: SubgoalShaping | None = None
    subgoals: dict | None = None  # the runs' subgoals as plain data (written as subgoals.json)
    obs_keys: tuple = ("observation",)  # the networks' input entries (goal-conditioned: + "desired_goal")
    reseed: int | None = None  # multi-goal envs: the base seed of the per-batch env reseeding (None: never)
    spec: object | None = None  # the DDPGSpec it was built from (domains.fetch.spec)
    norm_goals: str = "stored"  # HER: the normaliser's goals, relabelled (Baselines) | stored (replay.store_rollouts)
    rollouts: str = "sync"  # sync (Baselines) | lagged | async: see training/rollout_actor.py
    actor_seed: int = 0  # lagged/async: the seed of the actor's own torch random stream (the job's seed)
    config: dict | None = None  # async: the job's resolved config, from which the rollout process builds its env


@dataclass
class EpochStats:
    """Counters of an epoch-budget job (the on-policy engines' are ``engines.base.EpisodeStats``)."""

    env_steps: int = 0  # all envs together, test episodes included
    train_env_steps: int = 0
    gradient_steps: int = 0
    wall_s: float = 0.0
    rollout_s: float = 0.0
    learn_s: float = 0.0
    test_s: float = 0.0
    actor_s: float = 0.0  # lagged/async: the collection of the rollouts where it ran (async: the child, beside learn_s)
    actor_start_s: float = 0.0  # async: the learner's wait for the rollout process to be built (once per job or resume)


class OffPolicyTrainer(LoopSteps):
    """Baselines' DDPG loop over a batch of independent runs (see the module docstring).

    Args:
        experiment: from :func:`srs_torchrl.training.domains.fetch.build.build_fetch_experiment`.
        epochs, cycles, rollouts_per_cycle, batches, test_rollouts: the loop's counts.
        logger: a torchrl logger or None (TensorBoard scalars once per epoch).
        progress: a tqdm bar over epochs.
    """

    def __init__(self, experiment: OffPolicyExperiment, epochs: int, cycles: int, rollouts_per_cycle: int,
                 batches: int, test_rollouts: int, logger=None, progress: bool = False):
        for name, v in (("epochs", epochs), ("agent.cycles", cycles), ("agent.rollouts_per_cycle", rollouts_per_cycle)):
            if v < 1:
                raise ValueError(f"{name}={v} must be >= 1")
        for name, v in (("agent.batches", batches), ("agent.test_rollouts", test_rollouts)):
            if v < 0:
                raise ValueError(f"{name}={v} must be >= 0")
        self.x = experiment
        self.epochs, self.cycles, self.rollouts, self.batches = epochs, cycles, rollouts_per_cycle, batches
        self.test_rollouts = test_rollouts
        self.logger, self.progress = logger, progress
        self.n_envs = experiment.env.batch_size.numel()
        self.epoch_log = EpochLog(experiment.series_labels.cpu())
        self.stats = EpochStats()
        shaping = experiment.shaping
        self.recompute = shaping is not None and not shaping.potential.stationary
        self._epoch = 0  # the epoch whose test episodes run (their env seeds)
        if experiment.rollouts not in ROLLOUT_MODES:
            raise ValueError(f"agent.rollouts={experiment.rollouts!r}: expected one of {ROLLOUT_MODES}")

    # -- pieces ----------------------------------------------------------------------------
    def sample(self) -> TensorDictBase:
        """A ``[R, B]`` batch: row ``r`` holds run ``r``'s transitions, shaping current."""
        return sample_batch(self.x, self.recompute)

    def _reseed(self, counter: int, test: bool = False) -> None:
        """Multi-goal envs: reseed every worker before rollout batch ``counter`` (test batches have
        their own stream): the goals drawn then depend only on the job's seed and the batch's
        index, so a resumed job draws the same."""
        if self.x.reseed is not None:
            self.x.env.set_seed(rollout_seed(self.x.reseed, counter, test))

    def _learn(self) -> dict[str, float]:
        x = self.x
        totals = {"loss_value": 0.0, "loss_actor": 0.0, "pred_value": 0.0}
        for _ in range(self.batches):
            out = x.loss(self.sample())
            for k in ("loss_value", "loss_actor"):
                if not bool(torch.isfinite(out[k])):
                    raise NonFiniteError(f"non-finite {k} ({out[k].item()}) at gradient step "
                                         f"{self.stats.gradient_steps + 1}")
            x.actor_optimizer.zero_grad(set_to_none=True)
            x.critic_optimizer.zero_grad(set_to_none=True)
            (out["loss_value"] + out["loss_actor"]).backward()
            x.critic_optimizer.step()
            x.actor_optimizer.step()
            for k in totals:
                totals[k] += out[k].detach().item()
            self.stats.gradient_steps += 1
        x.updater.step()
        return {k: v / max(self.batches, 1) for k, v in totals.items()}

    @torch.no_grad()
    def _test(self) -> dict[str, torch.Tensor]:
        x = self.x
        sums = None
        potential = x.shaping.potential if x.shaping is not None else None
        learning = getattr(potential, "learning", None)
        if learning is not None:
            potential.learning = False  # test episodes do not train the learned potential
        try:
            with set_exploration_type(ExplorationType.DETERMINISTIC):
                for i in range(self.test_rollouts):
                    self._reseed(self._epoch * self.test_rollouts + i, test=True)
                    td = x.env.rollout(x.max_steps, x.explore, auto_reset=True, break_when_any_done=False)
                    stats = episode_stats(td, x.runs, x.workers)
                    sums = stats if sums is None else {k: sums[k] + v for k, v in stats.items()}
                    self.stats.env_steps += self.n_envs * x.max_steps
        finally:
            if learning is not None:
                potential.learning = learning
        episodes = self.test_rollouts * x.workers
        return {k: v / episodes for k, v in sums.items()} if sums else {}

    # -- checkpoints ------------------------------------------------------------------------
    def _learned_potential(self):
        shaping = self.x.shaping
        return shaping.potential if shaping is not None and not shaping.potential.stationary else None

    def state_dict(self, epoch: int, cycles_done: int, sums: dict | None, losses: list) -> dict:
        """Everything that determines the rest of the job, between two cycles."""
        x = self.x
        pot = self._learned_potential()
        return {
            "position": (epoch, cycles_done),
            "sums": None if sums is None else {k: v.clone() for k, v in sums.items()},
            "losses": list(losses),
            "epoch_log": {"rows": [dict(r) for r in self.epoch_log.rows],
                          "extra_columns": list(self.epoch_log.extra_columns)},
            "stats": asdict(self.stats) | {"wall_s": self._wall_before + time.perf_counter() - self._t0},
            "torch_rng": torch.get_rng_state(),
            "loss": x.loss.state_dict(),
            "explore": x.explore.state_dict(),
            "actor_optimizer": x.actor_optimizer.state_dict(),
            "critic_optimizer": x.critic_optimizer.state_dict(),
            "buffer": self._buffer_checkpoint.save(),
            "learned_potential": potential_state(pot),
            # lagged/async: the next cycle's rollouts, requested and in flight (sent again on resume)
            "rollout_request": None if self._request is None else dict(vars(self._request)),
            "actor_rng": None if self._actor_rng is None else self._actor_rng.clone(),
        }

    def _restore(self, state: dict) -> tuple[int, int, dict | None, list]:
        x = self.x
        x.loss.load_state_dict(state["loss"])
        x.explore.load_state_dict(state["explore"])  # the normaliser's statistics, the actor, the noise
        x.actor_optimizer.load_state_dict(state["actor_optimizer"])
        x.critic_optimizer.load_state_dict(state["critic_optimizer"])
        self._buffer_checkpoint.load(state["buffer"])
        restore_potential(self._learned_potential(), state["learned_potential"])
        self.epoch_log.rows = [dict(r) for r in state["epoch_log"]["rows"]]
        self.epoch_log.extra_columns = list(state["epoch_log"]["extra_columns"])
        saved = dict(state["stats"])
        self._wall_before = saved.pop("wall_s")
        self.stats = EpochStats(**saved)
        request = state.get("rollout_request")
        self._request = None if request is None else RolloutRequest(**request)
        self._actor_rng = state.get("actor_rng")
        torch.set_rng_state(state["torch_rng"])  # last: building the collector may have drawn from it
        epoch, cycles_done = state["position"]
        return epoch, cycles_done, state["sums"], list(state["losses"])

    # -- the loop (run_loop's steps: one cycle, or an epoch's end) ----------------------------
    def run(self, checkpointer: Checkpointer | None = None, resume: dict | None = None) -> EpochLog:
        """Trains for ``epochs`` epochs in :func:`~srs_torchrl.training.job_loop.run_loop` (with a
        ``checkpointer``: a checkpoint between cycles every ``interval_s`` seconds and on SIGINT,
        then :class:`Interrupted`); returns the epoch log. ``resume`` is a loaded checkpoint."""
        if resume is not None and checkpointer is None:
            raise ValueError("resuming needs the checkpointer of the job (its replay chunks are beside last.pt)")
        self._t0, self._wall_before = time.perf_counter(), 0.0
        self._checkpointer = checkpointer
        run_loop(self, checkpointer, resume)
        self.stats.wall_s = self._wall_before + time.perf_counter() - self._t0
        return self.epoch_log

    def loop_open(self, resume):
        x = self.x
        self._frames = self.n_envs * x.max_steps
        self._collector = Collector(x.env, x.explore, frames_per_batch=self._frames, total_frames=-1,
                                    reset_at_each_iter=True)
        checkpoint_cls = HindsightCheckpoint if isinstance(x.buffer, HindsightReplay) else BufferCheckpoint
        ckpt = self._checkpointer
        self._buffer_checkpoint = None if ckpt is None else checkpoint_cls(ckpt.dir, x.buffer)
        self._pos, self._sums, self._losses = (1, 0), None, []
        self._request, self._actor_rng = None, None  # lagged/async: the request in flight, the actor's stream
        if resume is not None:
            epoch, cycle, self._sums, self._losses = self._restore(resume)
            self._pos = (epoch, cycle)
        self._batches = iter(self._collector)
        self._rollouts = None  # lagged/async: the executor of the rollout requests
        if x.rollouts != "sync":
            pot = self._learned_potential()
            inline = RolloutActor(x.env, x.explore, self._batches, pot, x.reseed, restore=True)
            self._inline = inline
            if x.rollouts == "async":
                if x.config is None:
                    raise ValueError("agent.rollouts=async needs the job's config (OffPolicyExperiment.config)")
                self._rollouts = ProcessRollouts(x.config, threads=torch.get_num_threads())
            else:
                self._rollouts = InlineRollouts(inline)
            self._actor_rng = actor_rng_state(x.actor_seed) if self._actor_rng is None else self._actor_rng
            if self._request is not None:  # resumed with the next cycle's rollouts in flight: send them again
                self._rollouts.submit(self._request)
        self._t_epoch, self._steps_epoch = time.perf_counter(), self.stats.env_steps

    def progress_bar(self) -> dict:
        return dict(total=self.epochs, initial=self._pos[0] - 1, unit="epoch", desc="epochs")

    def loop_step(self) -> bool:
        epoch, cycle = self._pos
        if cycle == self.cycles:  # the epoch's end: its test episodes, its row of the log
            self._end_epoch(epoch, self._sums, self._losses, self._t_epoch, self._steps_epoch)
            if self.bar is not None:
                self.bar.update(1)
                self.bar.set_postfix(test_success=f"{float(self.epoch_log.rows[-1]['test_success_rate']):.2f}")
            self._pos, self._sums, self._losses = (epoch + 1, 0), None, []
            self._t_epoch, self._steps_epoch = time.perf_counter(), self.stats.env_steps
            return epoch == self.epochs
        t = time.perf_counter()
        index = (epoch - 1) * self.cycles + cycle  # the cycle's index in the job
        if self._rollouts is None:
            for i in range(self.rollouts):
                self._reseed(index * self.rollouts + i)
                self._store(next(self._batches))
        else:
            self._lagged_rollouts(index)
        t1 = time.perf_counter()
        self._losses.append(self._learn())
        self.stats.rollout_s += t1 - t
        self.stats.learn_s += time.perf_counter() - t1
        self._pos = (epoch, cycle + 1)
        return False

    def _store(self, data: TensorDictBase) -> None:
        stats = episode_stats(data, self.x.runs, self.x.workers)
        self._sums = stats if self._sums is None else {k: self._sums[k] + v for k, v in stats.items()}
        store_rollouts(self.x, data, self.recompute)
        self.stats.env_steps += self._frames
        self.stats.train_env_steps += self._frames

    def _counters(self, index: int) -> list:
        return [index * self.rollouts + i if self.x.reseed is not None else None for i in range(self.rollouts)]

    def _lagged_rollouts(self, index: int) -> None:
        """Cycle ``index``'s rollouts (``lagged``/``async``): those requested one cycle ago, before the
        previous gradient steps (the job's first cycle: collected now); then the next cycle's are
        requested with the policy as it is now, and run while this cycle's gradient steps do."""
        if self._request is None:  # the job's first cycle
            result = self._inline.run(self._make_request(index))
        else:
            result = self._rollouts.result()
            self.stats.actor_start_s += self._rollouts.startup_s  # (counted once: it is 0 after the first)
            self._rollouts.startup_s = 0.0
        load_potential(self._learned_potential(), result.potential)  # as it learned during these rollouts
        for data in result.batches:
            self._store(data)
        self._actor_rng = result.rng
        self.stats.actor_s += result.seconds
        self._request = None
        if index + 1 < self.epochs * self.cycles:
            self._request = self._make_request(index + 1)  # after the store: the normaliser includes this cycle
            self._rollouts.submit(self._request)

    def _make_request(self, index: int) -> RolloutRequest:
        explore = {k: v.detach().clone() for k, v in self.x.explore.state_dict().items()}
        return RolloutRequest(explore, potential_snapshot(self._learned_potential()), self._counters(index),
                              self._actor_rng.clone())

    def may_checkpoint(self) -> bool:
        """Between cycles (not after an epoch's end), and not after the job's last cycle."""
        epoch, cycle = self._pos
        return 0 < cycle and not (epoch == self.epochs and cycle == self.cycles)

    def checkpoint_state(self) -> dict:
        epoch, cycle = self._pos
        return self.state_dict(epoch, cycle, self._sums, self._losses)

    def after_checkpoint(self) -> None:
        self._buffer_checkpoint.prune()

    def position(self) -> str:
        epoch, cycle = self._pos
        return f"in epoch {epoch} after cycle {cycle}"

    def loop_close(self) -> None:
        if self._rollouts is not None:
            self._rollouts.close()
        self._collector.shutdown(close_env=False)  # the caller owns the env

    def _end_epoch(self, epoch: int, sums: dict, losses: list, t_epoch: float, steps_epoch: int) -> None:
        """The epoch's test episodes, then its row of the log and its TensorBoard scalars."""
        x = self.x
        t = time.perf_counter()
        self._epoch = epoch
        test = self._test()
        self.stats.test_s += time.perf_counter() - t
        episodes = self.cycles * self.rollouts * x.workers
        row = {
            "success_rate": sums["success"] / episodes,
            "test_success_rate": test.get("success", torch.full((x.runs,), float("nan"))),
            "subgoals": sums["subgoals"] / episodes,
            "test_subgoals": test.get("subgoals", torch.full((x.runs,), float("nan"))),
            "env_return": sums["env_return"] / episodes,
            "shaped_return": sums["shaped_return"] / episodes,
        }
        values = self._potential_values()
        for k in range(values.shape[1] if values is not None else 0):
            row[f"value_node{k}"] = values[:, k]
        self.epoch_log.add(epoch, self.stats.train_env_steps // x.runs, row)
        sps = (self.stats.env_steps - steps_epoch) / max(time.perf_counter() - t_epoch, 1e-9)
        self._log_epoch(epoch, row, losses, sps)

    def _potential_values(self) -> torch.Tensor | None:
        shaping = self.x.shaping
        if shaping is None or not hasattr(shaping.potential, "values"):
            return None
        return shaping.potential.values.detach().cpu()

    def _log_epoch(self, epoch: int, row: dict, losses: list, sps: float) -> None:
        lg = self.logger
        if lg is None:
            return
        step = self.stats.train_env_steps // self.x.runs  # env steps of one run
        lg.log_scalar("charts/epoch", float(epoch), step=step)
        lg.log_scalar("charts/SPS", sps, step=step)
        names = {"success_rate": "success_rate", "test_success_rate": "test_success_rate",
                 "subgoals": "subgoals_reached_mean", "test_subgoals": "test_subgoals_reached_mean",
                 "env_return": "episode_env_return_mean", "shaped_return": "episode_shaped_return_mean"}
        for key, name in names.items():
            lg.log_scalar(f"charts/{name}", row[key].double().mean().item(), step=step)
        if losses:
            for key in losses[0]:
                lg.log_scalar(f"losses/{key}", sum(d[key] for d in losses) / len(losses), step=step)
        for key, v in row.items():
            if key.startswith("value_node"):
                lg.log_scalar(f"potential/{key}", v.double().mean().item(), step=step)

