"""The Collector engine: TorchRL's ``Collector`` over the batched env (any TorchRL env), one TD
update per batch through the learner's ``LossModule`` and optimizer."""
from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.collectors import Collector

from srs_torchrl.training.checkpoint import env_generators
from srs_torchrl.training.engines.base import OnPolicyEngine, first_nonfinite

__all__ = ["CollectorEngine", "collector_carrier"]


def collector_carrier(collector: Collector) -> TensorDictBase:
    """The tensordict a ``Collector`` carries from one batch to the next (the envs' current step).

    TorchRL 0.14 has no public accessor for it and its ``state_dict`` leaves it out, yet a
    bit-identical resume must restore it. This is the one place that reads the private
    attribute; ``tests/test_engines.py`` fails loudly if a TorchRL upgrade renames it.
    """
    carrier = getattr(collector, "_carrier", None)
    if not isinstance(carrier, TensorDictBase):
        raise RuntimeError("torchrl.collectors.Collector no longer carries its state in `_carrier`: "
                           "srs_torchrl.training.engines.collector.collector_carrier needs updating")
    return carrier


class CollectorEngine(OnPolicyEngine):
    """Steps a TorchRL env with a ``Collector`` and learns online from each batch.

    Each collector batch holds ``steps_per_batch`` steps of every env. A transition needs the
    action executed next (true SARSA), which is the first action of the next batch, so the last
    step of a batch waits for the next one; with ``steps_per_batch=1`` this is exact online
    SARSA: ``a'`` is drawn before ``Q(s, a)`` is updated. At a truncation the next action of the
    stream belongs to the reset state, so ``a'`` is drawn afresh from the policy at ``s'`` (the
    policy is called on every env for every learned step, so that the random stream does not
    depend on where truncations fall: the fused engine draws the same numbers). A run that has
    finished its budget keeps stepping (the batch is shared) but no longer learns and is no
    longer logged.

    Args:
        experiment: env, policy, loss and optimizer from :func:`build_experiment`.
        episodes: the episode budget of every run.
        steps_per_batch: env steps per collector batch.
        logger, log_interval, progress: see :class:`OnPolicyEngine`.

    Examples:
        >>> # python -m srs_torchrl.train engine=collector   (srs_torchrl.training.runner wires it)
    """

    def __init__(self, experiment, episodes: int, steps_per_batch: int = 1, logger=None, log_interval: int = 50,
                 progress: bool = False):
        super().__init__(experiment, episodes, logger, log_interval, progress)
        if steps_per_batch < 1:
            raise ValueError(f"steps_per_batch={steps_per_batch} must be >= 1")
        self.k = steps_per_batch
        self.shaped = "env_reward" in experiment.env.reward_keys

    def _fresh_actions(self, next_obs: torch.Tensor) -> torch.Tensor:
        with torch.no_grad():
            td = TensorDict({"observation": next_obs}, batch_size=next_obs.shape[:1])
            return self.x.policy(td)["action"]

    # -- checkpoints ---------------------------------------------------------------------------
    def engine_state(self) -> dict:
        base = self.x.env.base_env
        return {
            "episodes_done": self.episodes_done.clone(),
            "pending": None if self.pending is None else {k: v.clone() for k, v in self.pending.items()},
            "carrier": collector_carrier(self.collector).clone(),
            "env_buffers": {k: v.clone() for k, v in base.named_buffers()},
            "env_rngs": {k: g.get_state() for k, g in env_generators(base).items()},
        }

    def _restore(self, state: dict) -> None:
        base = self.x.env.base_env
        for k, v in state["env_buffers"].items():
            if "." not in k:  # the env's own buffers (its state); nested ones are constants
                getattr(base, k).copy_(v)
        for k, g in env_generators(base).items():
            g.set_state(state["env_rngs"][k])
        collector_carrier(self.collector).update(state["carrier"])
        self.episodes_done = state["episodes_done"].clone()
        self.pending = state["pending"]

    # -- the loop --------------------------------------------------------------------------------
    def _open(self, resume):
        n, k = self.n_envs, self.k
        # Building the Collector calls the policy once to probe its outputs; that draw is given
        # back, so the job's random stream starts at its first action (as in the fused engine).
        rng = torch.get_rng_state()
        self.collector = Collector(self.x.env, self.x.policy, frames_per_batch=n * k, total_frames=-1)
        torch.set_rng_state(rng)
        self._batches = iter(self.collector)
        self.episodes_done = torch.zeros(n, dtype=torch.long)
        self.pending = None  # the last transition of the previous batch, waiting for its a'

    def _close(self):
        self.collector.shutdown()

    def _iterate(self) -> bool:
        n, k, budget = self.n_envs, self.k, self.episodes
        data = next(self._batches)

        def per_env_step(t: torch.Tensor) -> torch.Tensor:
            return t.reshape(n, k, *t.shape[data.batch_dims:])  # keeps an observation's own dims (pinball: 4)

        nxt = data.get("next")
        done = nxt.get("done").reshape(n, k)
        terminated = nxt.get("terminated").reshape(n, k)
        # Episode index (0-based) each step belongs to; learn while it is within the budget.
        ep_idx = self.episodes_done.unsqueeze(-1) + done.long().cumsum(-1) - done.long()
        learn = ep_idx < budget
        cur = {
            "observation": per_env_step(data.get("observation")),
            "action": data.get("action").reshape(n, k),
            "next_observation": per_env_step(nxt.get("observation")),
            "reward": nxt.get("reward").reshape(n, k),
            "terminated": terminated,
            "truncated": done & ~terminated,
            "learn": learn,
        }
        pending = self.pending
        # The 1-based env step of the first transition learned now: batch b holds steps b k + 1 ...
        # b k + k, and its last one waits for the next batch.
        first_step = self.stats.iterations * k + (0 if pending is not None else 1)
        if pending is None:
            steps = {key: v[:, :-1] for key, v in cur.items()}
            next_action = cur["action"][:, 1:]
        else:
            steps = {key: torch.cat([pending[key], v[:, :-1]], 1) for key, v in cur.items()}
            next_action = cur["action"]
        self.pending = {key: v[:, -1:].clone() for key, v in cur.items()}
        if steps["action"].shape[1] > 0:
            self._update(steps, next_action, first_step)
        self._log_episodes(nxt, done, ep_idx, learn)
        self.episodes_done += done.long().sum(-1)
        self.stats.env_steps += int(learn.sum())
        if bool((self.episodes_done >= budget).all()):
            # The last transitions end episodes (terminated or truncated): a' is not
            # needed or is drawn afresh, so they are learned from now, not dropped.
            if bool(self.pending["learn"].any()):
                # A next batch would first draw the policy's action at every env's next state;
                # that draw is taken (and dropped) here, so the fresh a' of a truncated last
                # transition comes from the same place in the stream as in the fused engine.
                self._fresh_actions(self.pending["next_observation"][:, -1])
                self._update(self.pending, self.pending["action"], (self.stats.iterations + 1) * k)
            return True
        return False

    def _update(self, steps: dict, next_action: torch.Tensor, first_step: int) -> None:
        learn = steps["learn"]
        runs = torch.arange(self.n_envs)
        reward = torch.where(learn, steps["reward"], 0.0)
        truncated = steps["truncated"] & learn
        next_action = next_action.clone()
        for t in range(truncated.shape[1]):
            fresh = self._fresh_actions(steps["next_observation"][:, t])  # the Q table needs every run
            next_action[:, t] = torch.where(truncated[:, t], fresh, next_action[:, t])
        shape = steps["action"].shape
        td = TensorDict(
            {
                "observation": steps["observation"],
                "action": steps["action"],
                "learn_mask": learn,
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
        # Before the step: the first non-finite reward or TD error in time (as the fused engines).
        first_nonfinite([("reward", reward), ("td_error", torch.where(learn, out["td_error"].reshape(shape), 0.0))], runs,
                        first_step)
        self.x.optimizer.zero_grad(set_to_none=True)
        sum(v for key, v in out.items() if key.startswith("loss_")).backward()
        self.x.optimizer.step()
        # The step itself may overflow (a finite TD error times a large lr): watch the weights too.
        last_step = first_step + shape[1] - 1
        for group in self.x.optimizer.param_groups:
            for p in group["params"]:
                first_nonfinite([("learner parameter after the update", p.detach().reshape(p.shape[0], 1, -1))],
                                runs, last_step)
        self._observe_td(out["td_error"].reshape(shape)[learn])

    def _log_episodes(self, nxt, done, ep_idx, learn) -> None:
        ended = done & learn
        if not bool(ended.any()):
            return
        n, k = done.shape
        run = torch.arange(n).unsqueeze(-1).expand(n, k)[ended]
        steps = nxt.get("step_count").reshape(n, k)[ended]
        shaped_ret = nxt.get("episode_reward").reshape(n, k)[ended]
        env_ret = nxt.get("episode_env_reward").reshape(n, k)[ended] if self.shaped else shaped_ret
        subgoals = nxt.get("subgoal_count").reshape(n, k)[ended] if self.shaped else torch.zeros_like(steps)
        terminated = nxt.get("terminated").reshape(n, k)[ended]
        self.episode_log.add(run, ep_idx[ended] + 1, steps, terminated, env_ret, shaped_ret, subgoals)
        self._episodes_ended(int(ended.sum()))
