"""The online training loop: a ``Collector`` over the batched env, one TD update per batch."""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import torch
from tensordict import TensorDict
from torchrl.collectors import Collector

from srs_torchrl.training.builders import Experiment
from srs_torchrl.training.checkpoint import Checkpointer, Interrupted, NonFiniteError, catch_sigint, \
    env_generators
from srs_torchrl.training.episode_log import EpisodeLog

__all__ = ["OnlineTrainer", "TrainStats", "Interrupted", "NonFiniteError"]



log = logging.getLogger(__name__)


@dataclass
class TrainStats:
    env_steps: int = 0
    iterations: int = 0
    wall_s: float = 0.0
    td_error_sum: float = 0.0
    td_error_count: int = 0
    extra: dict = field(default_factory=dict)


class OnlineTrainer:
    """Runs every env of the batch until each has learned for exactly ``episodes`` episodes.

    Each collector batch holds ``steps_per_batch`` steps of every env. A transition needs the
    action executed next (true SARSA), which is the first action of the next batch, so the last
    step of a batch waits for the next one; with ``steps_per_batch=1`` this is exact online
    SARSA: ``a'`` is drawn before ``Q(s, a)`` is updated. At a truncation the next action of the
    stream belongs to the reset state, so ``a'`` is drawn afresh from the policy at ``s'``. A run
    that has finished its budget keeps stepping (the batch is shared) but no longer learns and
    is no longer logged.

    Args:
        experiment: env, policy, loss and optimizer from :func:`build_experiment`.
        episodes: the episode budget of every run.
        steps_per_batch: env steps per collector batch.
        logger: a torchrl logger (or None) and ``log_interval`` in collector iterations.
        progress: a tqdm bar over finished episodes.

    Examples:
        >>> # see srs_torchrl.train for the full wiring from a config
    """

    def __init__(self, experiment: Experiment, episodes: int, steps_per_batch: int = 1, logger=None,
                 log_interval: int = 50, progress: bool = False):
        if episodes < 1:
            raise ValueError(f"episodes={episodes} must be >= 1")
        if steps_per_batch < 1:
            raise ValueError(f"steps_per_batch={steps_per_batch} must be >= 1")
        self.x = experiment
        self.episodes = episodes
        self.k = steps_per_batch
        self.logger = logger
        self.log_interval = log_interval
        self.progress = progress
        self.n_envs = experiment.env.batch_size.numel()
        self.episode_log = EpisodeLog(experiment.series_labels)
        self.stats = TrainStats()

    def _fresh_actions(self, next_obs: torch.Tensor) -> torch.Tensor:
        with torch.no_grad():
            td = TensorDict({"observation": next_obs}, batch_size=next_obs.shape[:1])
            return self.x.policy(td)["action"]

    # -- the learned potential (shaping.potential=learned) ----------------------------------
    def _learned_potential(self):
        transforms = getattr(self.x.env, "transform", None)
        for t in (transforms if transforms is not None else []):
            pot = getattr(t, "potential", None)
            if pot is not None and not pot.stationary:
                return pot
        return None

    def _learned_potential_state(self) -> dict | None:
        pot = self._learned_potential()
        return None if pot is None else {k: v.clone() for k, v in pot.named_buffers()}

    # -- checkpoints ------------------------------------------------------------------------
    def state_dict(self, collector, episodes_done, pending) -> dict:
        """Everything that determines the rest of the job (CPU: bit-identical continuation)."""
        base = self.x.env.base_env
        return {
            "episodes_done": episodes_done.clone(),
            "pending": None if pending is None else {k: v.clone() for k, v in pending.items()},
            "episode_log": [tuple(t.clone() for t in c) for c in self.episode_log._chunks],
            "carrier": collector._carrier.clone(),
            "env_buffers": {k: v.clone() for k, v in base.named_buffers()},
            "env_rngs": {k: g.get_state() for k, g in env_generators(base).items()},
            "torch_rng": torch.get_rng_state(),
            "loss": self.x.loss.state_dict(),
            "policy": self.x.policy.state_dict(),
            "optimizer": self.x.optimizer.state_dict(),
            "learned_potential": self._learned_potential_state(),
            "stats": {"env_steps": self.stats.env_steps, "iterations": self.stats.iterations,
                      "wall_s": self.stats.wall_s + time.perf_counter() - self._t0},
        }

    def _restore(self, state: dict, collector):
        base = self.x.env.base_env
        self.x.loss.load_state_dict(state["loss"])
        self.x.policy.load_state_dict(state["policy"])
        self.x.optimizer.load_state_dict(state["optimizer"])
        for k, v in state["env_buffers"].items():
            if "." not in k:  # the env's own buffers (its state); nested ones are constants
                getattr(base, k).copy_(v)
        for k, g in env_generators(base).items():
            g.set_state(state["env_rngs"][k])
        potential = self._learned_potential()
        if potential is not None and state.get("learned_potential") is not None:
            for k, v in state["learned_potential"].items():
                setattr(potential, k, v.clone())  # values and open segments (sized lazily: assigned, not copied)
        collector._carrier.update(state["carrier"])
        self.episode_log._chunks = list(state["episode_log"])
        self.episode_log.num_rows = sum(c[0].numel() for c in self.episode_log._chunks)
        self.stats.env_steps = state["stats"]["env_steps"]
        self.stats.iterations = state["stats"]["iterations"]
        self._wall_before = state["stats"]["wall_s"]
        # last: building the collector above may have drawn from the global RNG
        torch.set_rng_state(state["torch_rng"])
        return state["episodes_done"].clone(), state["pending"]

    def run(self, checkpointer: Checkpointer | None = None, resume: dict | None = None) -> EpisodeLog:
        """Trains until every run has its episodes; returns the episode log.

        With a ``checkpointer``, writes a checkpoint every ``interval_s`` seconds, at the end, and
        on SIGINT (then raises :class:`Interrupted`). ``resume`` is a loaded checkpoint to
        continue from.
        """
        x, k, n = self.x, self.k, self.n_envs
        self._t0 = time.perf_counter()
        self._wall_before = 0.0
        collector = Collector(x.env, x.policy, frames_per_batch=n * k, total_frames=-1)
        episodes_done = torch.zeros(n, dtype=torch.long)
        budget = self.episodes
        pending = None  # the last transition of the previous batch, waiting for its a'
        if resume is not None:
            episodes_done, pending = self._restore(resume, collector)
        with catch_sigint(checkpointer is not None) as interrupted:
            bar = None
            if self.progress:
                from tqdm.auto import tqdm

                bar = tqdm(total=n * budget, initial=int(episodes_done.clamp(max=budget).sum()), unit="ep",
                           desc="episodes", smoothing=0.05, mininterval=2.0)
            shaped = "env_reward" in x.env.reward_keys
            window_steps: list[torch.Tensor] = []
            t0 = t_log = time.perf_counter()
            steps_at_log = 0

            def per_env_step(t: torch.Tensor, batch_dims: int) -> torch.Tensor:
                return t.reshape(n, k, *t.shape[batch_dims:])  # keeps an observation's own dims (pinball: 4)

            try:
                for data in collector:
                    nxt = data.get("next")
                    done = nxt.get("done").reshape(n, k)
                    terminated = nxt.get("terminated").reshape(n, k)
                    # Episode index (0-based) each step belongs to; learn while it is within the budget.
                    ep_idx = episodes_done.unsqueeze(-1) + done.long().cumsum(-1) - done.long()
                    learn = ep_idx < budget
                    cur = {
                        "observation": per_env_step(data.get("observation"), data.batch_dims),
                        "action": data.get("action").reshape(n, k),
                        "next_observation": per_env_step(nxt.get("observation"), data.batch_dims),
                        "reward": nxt.get("reward").reshape(n, k),
                        "terminated": terminated,
                        "truncated": done & ~terminated,
                        "learn": learn,
                    }
                    if pending is None:
                        steps = {key: v[:, :-1] for key, v in cur.items()}
                        next_action = cur["action"][:, 1:]
                    else:
                        steps = {key: torch.cat([pending[key], v[:, :-1]], 1) for key, v in cur.items()}
                        next_action = cur["action"]
                    pending = {key: v[:, -1:].clone() for key, v in cur.items()}
                    if steps["action"].shape[1] > 0:
                        self._update(steps, next_action)
                    self._log_episodes(nxt, done, ep_idx, learn, shaped, window_steps, bar)
                    episodes_done += done.long().sum(-1)
                    self.stats.iterations += 1
                    self.stats.env_steps += n * k
                    if self.logger is not None and self.stats.iterations % self.log_interval == 0:
                        now = time.perf_counter()
                        self._log_scalars(window_steps, (self.stats.env_steps - steps_at_log) / max(now - t_log, 1e-9))
                        window_steps.clear()
                        t_log, steps_at_log = now, self.stats.env_steps
                    if bool((episodes_done >= budget).all()):
                        # The last transitions end episodes (terminated or truncated): a' is not
                        # needed or is drawn afresh, so they are learned from now, not dropped.
                        if bool(pending["learn"].any()):
                            self._update(pending, pending["action"])
                        break
                    if checkpointer is not None and (interrupted or checkpointer.due()):
                        checkpointer.save(self.state_dict(collector, episodes_done, pending))
                        if interrupted:
                            raise Interrupted(f"interrupted after {self.stats.env_steps} env steps; checkpoint in "
                                              f"{checkpointer.path}")
            finally:
                collector.shutdown()
                if bar is not None:
                    bar.close()
        self.stats.wall_s = self._wall_before + time.perf_counter() - t0
        return self.episode_log

    def _check_finite(self, name: str, value: torch.Tensor, learn: torch.Tensor) -> None:
        bad = ~torch.isfinite(value) & learn
        if bool(bad.any()):
            run, t = (int(i) for i in torch.nonzero(bad)[0])
            step = self.stats.env_steps // self.n_envs + t
            raise NonFiniteError(f"non-finite {name} ({value[run, t].item()}) at step {step} of run {run}; "
                                 "the last good checkpoint is kept")

    def _update(self, steps: dict, next_action: torch.Tensor) -> None:
        self._check_finite("reward", steps["reward"], steps["learn"])
        truncated = steps["truncated"]
        if bool(truncated.any()):
            next_action = next_action.clone()
            for t in torch.nonzero(truncated.any(0)).flatten().tolist():
                fresh = self._fresh_actions(steps["next_observation"][:, t])  # the Q table needs every run
                next_action[:, t] = torch.where(truncated[:, t], fresh, next_action[:, t])
        shape = steps["action"].shape
        td = TensorDict(
            {
                "observation": steps["observation"],
                "action": steps["action"],
                "learn_mask": steps["learn"],
                "next": {
                    "observation": steps["next_observation"],
                    "action": next_action,
                    "reward": steps["reward"],
                    "terminated": steps["terminated"],
                },
            },
            batch_size=shape,
        )
        out = self.x.loss(td)
        self._check_finite("td_error", out["td_error"].reshape(shape), steps["learn"])  # before the step
        self.x.optimizer.zero_grad(set_to_none=True)
        sum(v for key, v in out.items() if key.startswith("loss_")).backward()
        self.x.optimizer.step()
        learned = steps["learn"]

        self.stats.td_error_sum += float(out["td_error"][learned].sum())
        self.stats.td_error_count += int(learned.sum())

    def _log_episodes(self, nxt, done, ep_idx, learn, shaped, window_steps, bar) -> None:
        ended = done & learn
        if not bool(ended.any()):
            return
        n, k = done.shape
        run = torch.arange(n).unsqueeze(-1).expand(n, k)[ended]
        steps = nxt.get("step_count").reshape(n, k)[ended]
        shaped_ret = nxt.get("episode_reward").reshape(n, k)[ended]
        env_ret = nxt.get("episode_env_reward").reshape(n, k)[ended] if shaped else shaped_ret
        subgoals = nxt.get("subgoal_count").reshape(n, k)[ended] if shaped else torch.zeros_like(steps)
        terminated = nxt.get("terminated").reshape(n, k)[ended]
        self.episode_log.add(run, ep_idx[ended] + 1, steps, terminated, env_ret, shaped_ret, subgoals)
        window_steps.append(torch.stack([steps.double(), env_ret.double(), shaped_ret.double(), subgoals.double()]))
        if bar is not None:
            bar.update(int(ended.sum()))

    def _log_scalars(self, window_steps: list, sps: float) -> None:
        step = self.stats.env_steps
        lg = self.logger
        lg.log_scalar("charts/SPS", sps, step=step)
        potential = self._learned_potential()
        if potential is not None:  # its value of every abstract state, averaged over runs
            for k in range(potential.values.shape[-1]):
                lg.log_scalar(f"potential/value_node{k}", potential.values[:, k].mean().item(), step=step)
        if self.stats.td_error_count:
            lg.log_scalar("losses/td_error_abs_mean", self.stats.td_error_sum / self.stats.td_error_count, step=step)
            self.stats.td_error_sum, self.stats.td_error_count = 0.0, 0
        if not window_steps:
            return
        w = torch.cat(window_steps, 1)
        lg.log_scalar("charts/episode_steps_mean", w[0].mean().item(), step=step)
        for q in (0.1, 0.5, 0.9):
            lg.log_scalar(f"charts/episode_steps_q{int(q * 100):02d}", w[0].quantile(q).item(), step=step)
        lg.log_scalar("charts/episode_env_return_mean", w[1].mean().item(), step=step)
        lg.log_scalar("charts/episode_shaped_return_mean", w[2].mean().item(), step=step)
        lg.log_scalar("charts/subgoals_reached_mean", w[3].mean().item(), step=step)
        lg.log_scalar("charts/episodes_logged", float(self.episode_log.num_rows), step=step)
