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
``[observation, desired_goal]``) the buffer is a :class:`~srs_torchrl.training.hindsight.HindsightReplay`
(one torchrl ``HERReplayBuffer`` per run): the env reward of a relabelled transition is the env's
``compute_reward`` on the new goal, its stored shaping term ``F = r - r_env`` is kept (a learned
potential recomputes it from the stored abstract states, as above), and ``r = r_env + F``.
Multi-goal envs draw a new goal every episode from their own generators; so that a resumed job
draws the same goals, the env is reseeded (``EnvBase.set_seed``) before every rollout batch with a
seed that depends only on the job's seed and the batch's index.

Checkpoints are taken between cycles (every env has just ended an episode, so no env state is
in flight): networks, targets, optimisers, normaliser, the replay buffer (incrementally: the
transitions added since the last checkpoint, see ``buffer_checkpoint``), the learned
potential, the torch RNG and the logs. Fetch episodes start from the same state
whatever came before (the single-goal reset), so a resumed job is bit-identical on CPU.
"""
from __future__ import annotations

import csv
import logging
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import torch
from tensordict import TensorDictBase
from torchrl.collectors import Collector
from torchrl.data import LazyTensorStorage, ReplayBuffer
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.objectives import SoftUpdate

from srs_torchrl.agents.ddpg import BaselinesDDPGLoss, ObservationNormalizer, policy_input
from srs_torchrl.shaping import SubgoalSeries, SubgoalShaping
from srs_torchrl.training.buffer_checkpoint import BufferCheckpoint
from srs_torchrl.training.checkpoint import Checkpointer, Interrupted, NonFiniteError, catch_sigint
from srs_torchrl.training.hindsight import HindsightCheckpoint, HindsightReplay

__all__ = ["EPOCH_COLUMNS", "GOAL_KEYS", "EpochLog", "OffPolicyExperiment", "OffPolicyTrainer", "STORED_KEYS",
           "make_replay_buffer",
           "recompute_shaping", "stack_runs"]

log = logging.getLogger(__name__)

EPOCH_COLUMNS = ("run", "series", "epoch", "env_steps", "success_rate", "test_success_rate", "subgoals",
                 "test_subgoals", "env_return", "shaped_return")

#: What a replay transition keeps (the subgoal entries only when the env is shaped).
STORED_KEYS = ("observation", "action", "subgoal_count", "subgoal_node", "subgoal_potential",
               ("next", "observation"), ("next", "reward"), ("next", "env_reward"), ("next", "done"),
               ("next", "terminated"), ("next", "truncated"), ("next", "is_success"), ("next", "subgoal_count"),
               ("next", "subgoal_node"), ("next", "subgoal_potential"), ("next", "step_count"))
#: What a goal-conditioned transition keeps besides (the desired goal once: it is constant within
#: an episode; the next achieved goal: the goals HER relabels with and the reward is computed on).
GOAL_KEYS = ("desired_goal", ("next", "achieved_goal"), ("next", "shaping"))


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


def make_replay_buffer(size: int, batch_size: int) -> ReplayBuffer:
    """A uniform replay buffer (with replacement, as Baselines) whose elements are ``[R]`` slots."""
    if size < 1 or batch_size < 1:
        raise ValueError(f"buffer_size={size} and batch_size={batch_size} must be >= 1")
    return ReplayBuffer(storage=LazyTensorStorage(int(size)), batch_size=int(batch_size))


def stack_runs(data: TensorDictBase, runs: int) -> TensorDictBase:
    """``[R * W, T]`` collected steps -> ``[W * T, R]`` replay slots (slot ``i`` holds one
    transition of every run, each from that run's own workers)."""
    n, t = data.batch_size[:2]
    if n % runs:
        raise ValueError(f"{n} envs do not split into {runs} runs")
    return data.reshape(runs, (n // runs) * t).transpose(0, 1).contiguous()


def recompute_shaping(batch: TensorDictBase, shaping: SubgoalShaping) -> None:
    """Replaces ``("next", "reward")`` by ``r_env + gamma * Phi(z') - Phi(z)`` under the current
    potential, from the stored abstract states (``[R, B]`` batches, run-major)."""
    pot = shaping.potential
    nxt = batch.get("next")
    phi = pot(batch.get("subgoal_count"), batch.get("subgoal_node"), None, None)
    phi_next = pot(nxt.get("subgoal_count"), nxt.get("subgoal_node"), None, None)
    if shaping.terminal_potential == "zero":
        phi_next = torch.where(nxt.get("terminated").reshape(phi_next.shape), torch.zeros_like(phi_next), phi_next)
    env_reward = nxt.get("env_reward")
    shaped = env_reward + (shaping.gamma * phi_next - phi).reshape(env_reward.shape).to(env_reward.dtype)
    nxt.set("reward", shaped)
    nxt.set("subgoal_potential", phi_next.reshape(nxt.get("subgoal_potential").shape))
    batch.set("subgoal_potential", phi.reshape(batch.get("subgoal_potential").shape))


@dataclass
class EpochLog:
    """Per-run, per-epoch rows; written as ``epochs.csv`` (columns :data:`EPOCH_COLUMNS`, then
    ``value_node<k>`` for a learned potential).

    ``success_rate`` is the share of the epoch's exploring training episodes that end in
    success (Baselines: ``is_success`` of the last step), ``test_success_rate`` the same for
    its greedy test episodes (Baselines' ``test/success_rate``, the paper's curve);
    ``subgoals``/``test_subgoals`` are the mean number of subgoals reached per episode.
    """

    series_labels: torch.Tensor
    rows: list = field(default_factory=list)
    extra_columns: list = field(default_factory=list)

    def add(self, epoch: int, env_steps: int, values: dict[str, torch.Tensor]) -> None:
        runs = self.series_labels.numel()
        for r in range(runs):
            row = {"run": r, "series": int(self.series_labels[r]), "epoch": epoch, "env_steps": env_steps}
            for key, v in values.items():
                row[key] = float(v[r])
                if key not in EPOCH_COLUMNS and key not in self.extra_columns:
                    self.extra_columns.append(key)
            self.rows.append(row)

    def matrix(self, column: str, runs: int, epochs: int) -> torch.Tensor:
        out = torch.full((runs, epochs), float("nan"), dtype=torch.float64)
        for row in self.rows:
            out[row["run"], row["epoch"] - 1] = row[column]
        return out

    def write_csv(self, path: str | Path) -> None:
        columns = [*EPOCH_COLUMNS, *self.extra_columns]
        with Path(path).open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(columns)
            for row in sorted(self.rows, key=lambda r: (r["run"], r["epoch"])):
                w.writerow([f"{row[c]:.6g}" if isinstance(row.get(c), float) else row.get(c, "") for c in columns])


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


class OffPolicyTrainer:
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

    # -- pieces ----------------------------------------------------------------------------
    def _episode_stats(self, data: TensorDictBase) -> dict[str, torch.Tensor]:
        """Per run: sums over its episodes of success, subgoals, returns (last step of each)."""
        r, w = self.x.runs, self.x.workers
        nxt = data.get("next")
        done = nxt.get("done")
        if not bool(done[:, -1].all()) or int(done.sum()) != self.n_envs:
            raise RuntimeError("a rollout batch must hold exactly one whole episode per env (max_steps steps)")
        last = nxt[:, -1]
        out = {"success": last.get("is_success").reshape(r, w).double().sum(-1)}
        shaped = "subgoal_count" in last.keys()
        out["subgoals"] = (last.get("subgoal_count").reshape(r, w).double().sum(-1) if shaped
                           else torch.zeros(r, dtype=torch.float64))
        shaped_ret = last.get("episode_reward").reshape(r, w).double().sum(-1)
        out["shaped_return"] = shaped_ret
        out["env_return"] = last.get("episode_env_reward").reshape(r, w).double().sum(-1) if shaped else shaped_ret
        return out

    def _store(self, data: TensorDictBase) -> None:
        x = self.x
        her = isinstance(x.buffer, HindsightReplay)
        extra = GOAL_KEYS if her else tuple(k for k in x.obs_keys if k not in STORED_KEYS)  # the goal, if observed
        keys = [k for k in (*STORED_KEYS, *extra) if k in data.keys(True)]
        selected = data.select(*keys)
        if her:
            nxt = selected.get("next")
            if "env_reward" not in nxt.keys():  # unshaped: the reward is the env's
                nxt.set("env_reward", nxt.get("reward").clone())
            elif not self.recompute:  # a stationary potential: its shaping term, kept through relabelling
                nxt.set("shaping", nxt.get("reward") - nxt.get("env_reward"))
        x.buffer.extend(stack_runs(selected, x.runs))
        raw = policy_input(data, x.obs_keys)
        x.normalizer.update(raw.reshape(x.runs, -1, raw.shape[-1]))

    def sample(self) -> TensorDictBase:
        """A ``[R, B]`` batch: row ``r`` holds run ``r``'s transitions, shaping current."""
        x = self.x
        if isinstance(x.buffer, HindsightReplay):
            batch = x.buffer.sample()  # [R, B], a share relabelled: ("next", "env_reward") on the new goal
            nxt = batch.get("next")
            env_reward = nxt.get("env_reward")
            nxt.set("reward", env_reward + nxt.get("shaping") if "shaping" in nxt.keys() else env_reward.clone())
        else:
            batch = x.buffer.sample().transpose(0, 1).contiguous()
        if self.recompute:
            recompute_shaping(batch, x.shaping)
        with torch.no_grad():
            batch.set("observation_norm", x.normalizer(policy_input(batch, x.obs_keys)))
            batch.set(("next", "observation_norm"), x.normalizer(policy_input(batch, x.obs_keys, ("next",))))
        return batch

    def _reseed(self, counter: int, test: bool = False) -> None:
        """Multi-goal envs: reseed every worker before rollout batch ``counter`` (test batches have
        their own stream): the goals drawn then depend only on the job's seed and the batch's
        index, so a resumed job draws the same."""
        if self.x.reseed is not None:
            import numpy as np

            seq = np.random.SeedSequence([int(self.x.reseed), int(test), int(counter)])
            seed = int(seq.generate_state(1)[0] % 2**31)
            self.x.env.set_seed(seed)

    def _learn(self) -> dict[str, float]:
        x = self.x
        totals = {"loss_value": 0.0, "loss_actor": 0.0, "pred_value": 0.0}
        for _ in range(self.batches):
            out = x.loss(self.sample())
            for k in ("loss_value", "loss_actor"):
                if not bool(torch.isfinite(out[k])):
                    raise NonFiniteError(f"non-finite {k} ({out[k].item()}) at gradient step "
                                         f"{self.stats.gradient_steps + 1}; the last good checkpoint is kept")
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
                    stats = self._episode_stats(td)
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
            "learned_potential": None if pot is None else {k: v.clone() for k, v in pot.named_buffers()},
        }

    def _restore(self, state: dict) -> tuple[int, int, dict | None, list]:
        x = self.x
        x.loss.load_state_dict(state["loss"])
        x.explore.load_state_dict(state["explore"])  # the normaliser's statistics, the actor, the noise
        x.actor_optimizer.load_state_dict(state["actor_optimizer"])
        x.critic_optimizer.load_state_dict(state["critic_optimizer"])
        self._buffer_checkpoint.load(state["buffer"])
        pot = self._learned_potential()
        if pot is not None and state["learned_potential"] is not None:
            for k, v in state["learned_potential"].items():
                setattr(pot, k, v.clone())  # values and open segments (sized lazily: assigned, not copied)
        self.epoch_log.rows = [dict(r) for r in state["epoch_log"]["rows"]]
        self.epoch_log.extra_columns = list(state["epoch_log"]["extra_columns"])
        saved = dict(state["stats"])
        self._wall_before = saved.pop("wall_s")
        self.stats = EpochStats(**saved)
        torch.set_rng_state(state["torch_rng"])  # last: building the collector may have drawn from it
        epoch, cycles_done = state["position"]
        return epoch, cycles_done, state["sums"], list(state["losses"])

    # -- the loop --------------------------------------------------------------------------
    def run(self, checkpointer: Checkpointer | None = None, resume: dict | None = None) -> EpochLog:
        """Trains for ``epochs`` epochs; returns the epoch log.

        With a ``checkpointer``, writes a checkpoint between cycles every ``interval_s`` seconds
        and on SIGINT (then raises :class:`Interrupted`); ``resume`` is a loaded checkpoint to
        continue from.
        """
        x = self.x
        frames = self.n_envs * x.max_steps
        self._t0, self._wall_before = time.perf_counter(), 0.0
        collector = Collector(x.env, x.explore, frames_per_batch=frames, total_frames=-1, reset_at_each_iter=True)
        start_epoch, start_cycle, sums, losses = 1, 0, None, []
        if resume is not None and checkpointer is None:
            raise ValueError("resuming needs the checkpointer of the job (its replay chunks are beside last.pt)")
        checkpoint_cls = HindsightCheckpoint if isinstance(x.buffer, HindsightReplay) else BufferCheckpoint
        self._buffer_checkpoint = None if checkpointer is None else checkpoint_cls(checkpointer.dir, x.buffer)
        if resume is not None:
            start_epoch, start_cycle, sums, losses = self._restore(resume)
        bar = None
        if self.progress:
            from tqdm.auto import tqdm

            bar = tqdm(total=self.epochs, initial=start_epoch - 1, unit="epoch", desc="epochs", mininterval=2.0)
        batches = iter(collector)
        try:
            with catch_sigint(checkpointer is not None) as interrupted:
                for epoch in range(start_epoch, self.epochs + 1):
                    t_epoch, steps_epoch = time.perf_counter(), self.stats.env_steps
                    first = start_cycle if epoch == start_epoch else 0
                    if first == 0:
                        sums, losses = None, []
                    for cycle in range(first, self.cycles):
                        t = time.perf_counter()
                        for i in range(self.rollouts):
                            self._reseed(((epoch - 1) * self.cycles + cycle) * self.rollouts + i)
                            data = next(batches)
                            stats = self._episode_stats(data)
                            sums = stats if sums is None else {k: sums[k] + v for k, v in stats.items()}
                            self._store(data)
                            self.stats.env_steps += frames
                            self.stats.train_env_steps += frames
                        t1 = time.perf_counter()
                        losses.append(self._learn())
                        t2 = time.perf_counter()
                        self.stats.rollout_s += t1 - t
                        self.stats.learn_s += t2 - t1
                        last_cycle = epoch == self.epochs and cycle == self.cycles - 1
                        if checkpointer is not None and not last_cycle and (interrupted or checkpointer.due()):
                            checkpointer.save(self.state_dict(epoch, cycle + 1, sums, losses))
                            self._buffer_checkpoint.prune()
                            if interrupted:
                                raise Interrupted(f"interrupted in epoch {epoch} after cycle {cycle + 1}; "
                                                  f"checkpoint in {checkpointer.path}")
                    self._end_epoch(epoch, sums, losses, t_epoch, steps_epoch)
                    if bar is not None:
                        bar.update(1)
                        bar.set_postfix(test_success=f"{float(self.epoch_log.rows[-1]['test_success_rate']):.2f}")
        finally:
            collector.shutdown(close_env=False)  # the caller owns the env
            if bar is not None:
                bar.close()
        self.stats.wall_s = self._wall_before + time.perf_counter() - self._t0
        return self.epoch_log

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

