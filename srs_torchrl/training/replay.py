"""The replay memory of the off-policy trainer: what a transition keeps, the buffer, runs as a
slot dimension, and the shaping recomputed at sample time from the stored abstract states."""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.data import LazyTensorStorage, ReplayBuffer

from srs_torchrl.agents.ddpg import policy_input
from srs_torchrl.shaping import SubgoalShaping
from srs_torchrl.training.her_sampler import HindsightReplayBuffer, relabelled_inputs
from srs_torchrl.training.hindsight import HindsightReplay

__all__ = ["GOAL_KEYS", "HER_SAMPLERS", "STORED_KEYS", "is_hindsight", "make_hindsight_buffer",
           "make_replay_buffer", "recompute_shaping", "sample_batch", "stack_runs", "store_rollouts"]

#: ``agent.her_sampler``: ``index`` (:class:`HindsightReplayBuffer`) | ``torchrl`` (:class:`HindsightReplay`).
HER_SAMPLERS = ("index", "torchrl")

#: What a replay transition keeps (the subgoal entries only when the env is shaped).
STORED_KEYS = ("observation", "action", "subgoal_count", "subgoal_node", "subgoal_potential",
               ("next", "observation"), ("next", "reward"), ("next", "env_reward"), ("next", "done"),
               ("next", "terminated"), ("next", "truncated"), ("next", "is_success"), ("next", "subgoal_count"),
               ("next", "subgoal_node"), ("next", "subgoal_potential"), ("next", "step_count"))
#: What a goal-conditioned transition keeps besides (the desired goal once: it is constant within
#: an episode; the next achieved goal: the goals HER relabels with and the reward is computed on).
GOAL_KEYS = ("desired_goal", ("next", "achieved_goal"), ("next", "shaping"))


def make_replay_buffer(size: int, batch_size: int) -> ReplayBuffer:
    """A uniform replay buffer (with replacement, as Baselines) whose elements are ``[R]`` slots."""
    if size < 1 or batch_size < 1:
        raise ValueError(f"buffer_size={size} and batch_size={batch_size} must be >= 1")
    return ReplayBuffer(storage=LazyTensorStorage(int(size)), batch_size=int(batch_size))


def make_hindsight_buffer(spec, runs: int):
    """The hindsight replay a Fetch job's spec (``domains.fetch.spec.DDPGSpec``: ``her``, ``replay_k``,
    ``her_sampler``, ``buffer_size``, ``batch_size``) asks for, for ``runs`` learnings, its rewards
    by the env's ``compute_reward``."""
    from srs_torchrl.envs.fetch import FetchRewardFn

    if spec.her_sampler not in HER_SAMPLERS:
        raise ValueError(f"agent.her_sampler={spec.her_sampler!r}: expected one of {HER_SAMPLERS}")
    reward_fn = FetchRewardFn(spec.gym_id)
    if spec.her_sampler == "torchrl":
        return HindsightReplay(runs, spec.buffer_size, spec.batch_size, spec.her, spec.replay_k, reward_fn,
                               episode_steps=spec.max_steps)
    return HindsightReplayBuffer(reward_fn, runs, spec.buffer_size, spec.batch_size, spec.her, spec.replay_k,
                                 spec.max_steps)


def is_hindsight(buffer) -> bool:
    """Whether ``buffer`` relabels goals (either sampler)."""
    return isinstance(buffer, (HindsightReplay, HindsightReplayBuffer))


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
    if not pot.potential_based:
        raise ValueError(f"{type(pot).__name__} is not potential based: replayed shaping is recomputed as "
                         "gamma * Phi' - Phi, which would not be its bonus")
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


def store_rollouts(x, data: TensorDictBase, recompute: bool) -> None:
    """Stores a rollout batch of the off-policy experiment ``x`` (its replay slots, run-major) and
    updates its normaliser; ``recompute``: a learned potential (its shaping recomputed at sample time).
    Under HER with ``x.norm_goals == "relabelled"`` the normaliser sees what Baselines' ``store_episode``
    feeds it: as many transitions as were stored, drawn from them with hindsight goals."""
    her = is_hindsight(x.buffer)
    extra = GOAL_KEYS if her else tuple(k for k in x.obs_keys if k not in STORED_KEYS)  # the goal, if observed
    keys = [k for k in (*STORED_KEYS, *extra) if k in data.keys(True)]
    selected = data.select(*keys)
    if her:
        nxt = selected.get("next")
        if "env_reward" not in nxt.keys():  # unshaped: the reward is the env's
            nxt.set("env_reward", nxt.get("reward").clone())
        elif not recompute:  # a stationary potential: its shaping term, kept through relabelling
            nxt.set("shaping", nxt.get("reward") - nxt.get("env_reward"))
    slots = stack_runs(selected, x.runs)
    x.buffer.extend(slots)
    if her and x.norm_goals == "relabelled":
        x.normalizer.update(relabelled_inputs(slots, x.max_steps, x.buffer.her_ratio, x.buffer.strategy, x.obs_keys))
        return
    raw = policy_input(data, x.obs_keys)
    x.normalizer.update(raw.reshape(x.runs, -1, raw.shape[-1]))


def sample_batch(x, recompute: bool) -> TensorDictBase:
    """A ``[R, B]`` batch of ``x``'s replay: row ``r`` holds run ``r``'s transitions, shaping current."""
    if is_hindsight(x.buffer):
        batch = x.buffer.sample()  # [R, B], a share relabelled: ("next", "env_reward") on the new goal
        nxt = batch.get("next")
        env_reward = nxt.get("env_reward")
        nxt.set("reward", env_reward + nxt.get("shaping") if "shaping" in nxt.keys() else env_reward.clone())
    else:
        batch = x.buffer.sample().transpose(0, 1).contiguous()
    if recompute:
        recompute_shaping(batch, x.shaping)
    with torch.no_grad():
        batch.set("observation_norm", x.normalizer(policy_input(batch, x.obs_keys)))
        batch.set(("next", "observation_norm"), x.normalizer(policy_input(batch, x.obs_keys, ("next",))))
    return batch
