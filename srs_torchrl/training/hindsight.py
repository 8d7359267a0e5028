"""Hindsight experience replay for the off-policy trainer: one torchrl ``HERReplayBuffer`` per run.

Baselines' HER (``her_sampler.py``, ``replay_strategy='future'``, ``replay_k=4``) relabels a
share ``1 - 1 / (1 + k)`` of each batch: transition ``t`` of an episode gets as its goal the
achieved goal ``ag_{t'}`` of a future step ``t' in [t + 1, T]``, and its reward is recomputed by
the env's ``compute_reward(ag_{t+1}, g')``. torchrl's ``HERReplayBuffer`` does the same with
``achieved_goal_key=("next", "achieved_goal")`` (its future offset is uniform over the rest of
the episode, so the goal is a next achieved goal of transition ``t..T-1``, i.e. ``ag_{t+1..T}``).

Why one buffer per run: ``HERReplayBuffer`` finds episode boundaries on a 1-D storage of
scalar transitions (its ``done`` entry flattened); the trainer's plain buffer stores one
transition of every run per slot (``[R]`` elements), whose flattened ``done`` no longer lines up
with the slots. So each run keeps its own buffer (as each Baselines MPI worker keeps its own),
and a batch is the runs' samples stacked, ``[R, B]``, row ``r`` from run ``r``'s buffer only.

What the relabelling changes, and what it keeps (the authors' sampler keeps ``rs``):

- ``reward_key`` is ``("next", "env_reward")``: the env reward is recomputed on the new goal
  by the env's own ``compute_reward`` (:class:`srs_torchrl.envs.fetch.FetchRewardFn`);
- the shaping term ``F = r - r_env`` stored with each transition (``("next", "shaping")``) is
  not touched, and the trainer rebuilds ``r = r_env' + F``; the subgoals are over the gripper's
  and the object's positions, not the goal, so ``F`` does not depend on the goal;
- a learned potential recomputes ``F = gamma * Phi(z') - Phi(z)`` from the stored abstract
  states at sample time, as without HER (``offpolicy.recompute_shaping``).

Each buffer's capacity is rounded up to whole episodes, so an episode never straddles the
storage's wrap-around (whose write cursor ``HERReplayBuffer`` treats as an episode boundary).

A gap in torchrl 0.14.1, worked around with public API: ``HERReplayBuffer`` caches its episode
boundaries under a key ``(len(storage), storage's last cursor, full)`` and compares keys with
``!=``. After a multi-transition ``extend`` the cursor is an index tensor; once the storage is
full its length no longer changes, the comparison reaches the two cursor tensors and raises
("Boolean value of Tensor with more than one value is ambiguous") at the first ``sample`` after
the buffer wraps. So whenever a buffer is full after an ``extend`` (or a checkpoint load), its
last written transition is written again with ``storage.set(range(j, j + 1), ...)`` (the same
data): the cursor is then a ``range``, which compares as a plain bool and resolves to the same
last index. (Not done before the storage is full: a ``range`` write there lengthens the storage
by one.) ``tests/test_pickplace_her.py`` samples across the wrap-around.
"""
from __future__ import annotations

import math
from pathlib import Path

import torch
from tensordict import TensorDictBase
from torchrl.data import HERReplayBuffer, LazyTensorStorage

from srs_torchrl.training.buffer_checkpoint import BufferCheckpoint

__all__ = ["HER_STRATEGIES", "HindsightReplay", "HindsightCheckpoint"]

HER_STRATEGIES = ("future", "final", "episode")


class HindsightReplay:
    """``runs`` independent ``HERReplayBuffer`` s behind one ``extend``/``sample``.

    Args:
        runs: independent learnings (one buffer each).
        size: transitions per run (rounded up to a multiple of ``episode_steps``).
        batch_size: transitions per run and batch.
        strategy: ``future`` | ``final`` | ``episode`` (torchrl's ``HindsightStrategy``).
        replay_k: relabelled share ``1 - 1 / (1 + replay_k)`` (Baselines' ``future_p``).
        reward_fn: the env reward of a relabelled transition (``HERReplayBuffer``'s ``reward_fn``).
        episode_steps: the episode length (every stored episode is whole).

    Examples:
        >>> from tensordict import TensorDict
        >>> def reward_fn(td):  # success within 0.05 of the goal
        ...     d = (td["next", "achieved_goal"] - td["desired_goal"]).norm(dim=-1, keepdim=True)
        ...     return -(d > 0.05).float()
        >>> rb = HindsightReplay(runs=2, size=8, batch_size=5, strategy="future", replay_k=4, reward_fn=reward_fn,
        ...                      episode_steps=4)
        >>> done = torch.tensor([False, False, False, True]).reshape(4, 1, 1).expand(4, 2, 1)
        >>> slots = TensorDict({"desired_goal": torch.full((4, 2, 3), 9.0),  # [slots, runs]: one episode per run
        ...     "next": {"achieved_goal": torch.rand(4, 2, 3), "env_reward": -torch.ones(4, 2, 1), "done": done,
        ...              "terminated": torch.zeros(4, 2, 1, dtype=torch.bool)}}, [4, 2])
        >>> rb.extend(slots)
        >>> batch = rb.sample()
        >>> batch.batch_size, len(rb), bool((batch["desired_goal"][:, :4] != 9.0).all())  # 4 of 5 relabelled
        (torch.Size([2, 5]), 4, True)
    """

    def __init__(self, runs: int, size: int, batch_size: int, strategy: str, replay_k: int, reward_fn,
                 episode_steps: int):
        if strategy not in HER_STRATEGIES:
            raise ValueError(f"agent.her={strategy!r}: expected one of {HER_STRATEGIES} or none")
        if replay_k < 0:
            raise ValueError(f"agent.replay_k={replay_k} must be >= 0")
        if size < 1 or batch_size < 1 or runs < 1 or episode_steps < 1:
            raise ValueError(f"buffer_size={size}, batch_size={batch_size}, runs={runs} and "
                             f"max_steps={episode_steps} must be >= 1")
        self.runs, self.batch_size = int(runs), int(batch_size)
        self.size = int(math.ceil(size / episode_steps) * episode_steps)
        self.her_ratio = 1.0 - 1.0 / (1.0 + replay_k)
        self.strategy = strategy
        self.buffers = [
            HERReplayBuffer(reward_fn, her_ratio=self.her_ratio, strategy=strategy, goal_key="desired_goal",
                            achieved_goal_key=("next", "achieved_goal"), reward_key=("next", "env_reward"),
                            end_key=("next", "done"), storage=LazyTensorStorage(self.size), batch_size=self.batch_size)
            for _ in range(self.runs)]

    def __len__(self) -> int:
        """Transitions per run (every run holds as many)."""
        return len(self.buffers[0])

    @property
    def write_count(self) -> int:
        return int(self.buffers[0].write_count)

    def extend(self, slots: TensorDictBase) -> None:
        """``[N, R]`` slots (``offpolicy.stack_runs``): column ``r`` goes to run ``r``'s buffer."""
        if slots.batch_size[1] != self.runs:
            raise ValueError(f"slots for {slots.batch_size[1]} runs, buffer for {self.runs}")
        for r, buffer in enumerate(self.buffers):
            buffer.extend(slots[:, r].contiguous())
            self.cursor_as_range(buffer)

    @staticmethod
    def cursor_as_range(buffer: HERReplayBuffer) -> None:
        """A full buffer: rewrites its last written transition through ``storage.set`` with a
        ``range`` index, so that its last cursor is not a tensor (see the module docstring)."""
        storage = buffer.storage
        if len(buffer) == storage.max_size and buffer.write_count > 0:
            j = (int(buffer.write_count) - 1) % storage.max_size
            storage.set(range(j, j + 1), storage[j:j + 1].clone())

    def sample(self) -> TensorDictBase:
        """``[R, B]``: row ``r`` is ``batch_size`` transitions of run ``r``, a share relabelled (the
        first ``int(her_ratio * B)``); ``index`` is where each was stored in its run's buffer."""
        return torch.stack([b.sample() for b in self.buffers], 0)


class HindsightCheckpoint:
    """Incremental checkpoints of a :class:`HindsightReplay`: one :class:`BufferCheckpoint` per run,
    its chunk files in ``<directory>/replay_run<r>/``; the same ``save``/``prune``/``load``.

    Examples:
        >>> import tempfile
        >>> from tensordict import TensorDict
        >>> fn = lambda td: torch.zeros_like(td["next", "env_reward"])
        >>> rb = HindsightReplay(2, 4, 2, "future", 4, fn, episode_steps=2)
        >>> done = torch.tensor([False, True]).reshape(2, 1, 1).expand(2, 2, 1)
        >>> td = TensorDict({"desired_goal": torch.rand(2, 2, 3), "next": {"achieved_goal": torch.rand(2, 2, 3),
        ...     "env_reward": torch.zeros(2, 2, 1), "done": done}}, [2, 2])
        >>> rb.extend(td)
        >>> d = tempfile.mkdtemp()
        >>> manifest = HindsightCheckpoint(d, rb).save()
        >>> again = HindsightReplay(2, 4, 2, "future", 4, fn, episode_steps=2)
        >>> HindsightCheckpoint(d, again).load(manifest)
        >>> len(again), bool((again.buffers[1].storage[:2]["desired_goal"] == td["desired_goal"][:, 1]).all())
        (2, True)
    """

    def __init__(self, directory: str | Path, replay: HindsightReplay):
        self.parts = [BufferCheckpoint(Path(directory) / f"replay_run{r}", b) for r, b in enumerate(replay.buffers)]

    def save(self) -> dict:
        return {"runs": [p.save() for p in self.parts]}

    def prune(self) -> None:
        for p in self.parts:
            p.prune()

    def load(self, manifest: dict) -> None:
        if len(manifest["runs"]) != len(self.parts):
            raise ValueError(f"the checkpoint holds {len(manifest['runs'])} runs' replay, this job {len(self.parts)}")
        for p, m in zip(self.parts, manifest["runs"]):
            p.load(m)
            HindsightReplay.cursor_as_range(p.buffer)
