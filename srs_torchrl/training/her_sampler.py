"""Hindsight replay that draws indices and gathers only what a batch needs (Baselines' ``her_sampler``).

OpenAI Baselines' ``her/her_sampler.py`` stores episodes as ``[episodes, T]`` arrays and samples a
batch by drawing an episode and a time ``t`` per transition, then, for a share
``future_p = 1 - 1 / (1 + replay_k)``, a future offset; it gathers those transitions and only the
achieved goals at the future indices, and recomputes the reward on the new goal. This module does
the same behind TorchRL's replay-buffer interfaces:

- :class:`HindsightSampler` (a ``torchrl.data.replay_buffers.Sampler``) draws, for every run, the
  transitions' slots and the goal sources' slots; the storage holds ``[R]`` slots (one transition
  of every run per slot, as the plain buffer's, ``replay.stack_runs``) of whole ``T``-step episodes
  end to end, so transition ``i`` is step ``i % T`` of the episode that starts at ``i - i % T``: no
  episode boundaries to search;
- :class:`RunSlotStorage` (a ``LazyTensorStorage``) gathers the sampled transitions of all runs at
  once (``[R, B]``), one ``index_select`` per entry;
- :class:`HindsightReplayBuffer` (a ``TensorDictReplayBuffer`` over that storage and sampler) reads
  the one entry ``("next", "achieved_goal")`` at the goal sources, writes it as ``desired_goal`` and
  recomputes the env reward with ``reward_fn`` (the env's own ``compute_reward``).

The relabelling is that of torchrl's ``HERReplayBuffer`` as
:class:`~srs_torchrl.training.hindsight.HindsightReplay` uses it, draw for draw: run by run, the
same calls of the generator in the same order, so the same seed gives the same batches
(``tests/test_her_sampler.py`` checks that, and the distribution with chi-square tests). Slots are
uniform with replacement over the stored transitions; the first ``int(B * her_ratio)`` of each
run's ``B`` are relabelled (a fixed count, as ``HERReplayBuffer``; Baselines draws it binomially,
with the same mean); ``future``: the goal is the next achieved goal of a transition
``t' = t + floor(U * (T - t))`` in ``[t, T - 1]``, i.e. ``ag_{t+1..T}`` (Baselines' ``future_t``);
``final``: ``ag_T``; ``episode``: any ``ag_{1..T}`` of the episode. What the batch keeps is the same
too: a stored shaping term ``("next", "shaping")`` rides along untouched (``replay.sample_batch``
then rebuilds ``r = r_env' + F``).

The buffer is an ordinary ``TensorDictReplayBuffer`` (a ``LazyTensorStorage``, round-robin writer),
so :class:`~srs_torchrl.training.buffer_checkpoint.BufferCheckpoint` saves it incrementally, and its
draws come from torch's global generator (or the buffer's ``generator``): a checkpoint's RNG state
makes a resumed job draw the same batches.
"""
from __future__ import annotations

import math
from typing import Any, Callable

import torch
from tensordict import TensorDictBase
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from torchrl.data.replay_buffers import Sampler

__all__ = ["HindsightSampler", "HindsightReplayBuffer", "RunSlotStorage", "hindsight_indices", "relabelled_inputs"]

STRATEGIES = ("future", "final", "episode")


def hindsight_indices(n_slots: int, episode_steps: int, runs: int, batch_size: int, her_ratio: float,
                      strategy: str, generator: torch.Generator | None = None) -> tuple[torch.Tensor, torch.Tensor]:
    """``(slots, goal_slots)``: ``[R, B]`` transitions drawn uniformly from ``n_slots`` stored ones
    (whole ``episode_steps``-step episodes end to end), and ``[R, int(B * her_ratio)]`` goal sources for
    the first of them: whose next achieved goal becomes their desired goal.

    Examples:
        >>> _ = torch.manual_seed(0)
        >>> slots, goals = hindsight_indices(n_slots=20, episode_steps=5, runs=2, batch_size=10, her_ratio=0.8,
        ...                                  strategy="future")
        >>> slots.shape, goals.shape
        (torch.Size([2, 10]), torch.Size([2, 8]))
        >>> bool(((goals >= slots[:, :8]) & (goals // 5 == slots[:, :8] // 5)).all())  # later, same episode
        True
    """
    if n_slots < 1 or n_slots % episode_steps:
        raise ValueError(f"{n_slots} stored transitions are not whole episodes of {episode_steps} steps")
    if strategy not in STRATEGIES:
        raise ValueError(f"agent.her={strategy!r}: expected one of {STRATEGIES} or none")
    n_her = int(batch_size * her_ratio)
    slots, goals = [], []
    for _ in range(runs):  # run by run, in HERReplayBuffer's order of draws: its batches, bit for bit
        src = torch.randint(n_slots, (batch_size,), generator=generator)
        slots.append(src)
        src = src[:n_her]
        t = src % episode_steps
        start = src - t
        if strategy == "future":  # HERReplayBuffer's rule: floor(U * (span + 1)), clamped, span = T - 1 - t
            span = episode_steps - 1 - t
            offset = (torch.rand(n_her, generator=generator) * (span + 1).float()).long().clamp(max=span)
            goals.append(src + offset)
        elif strategy == "final":
            goals.append(start + episode_steps - 1)
        else:  # episode
            goals.append(start + (torch.rand(n_her, generator=generator) * float(episode_steps)).long())
    return torch.stack(slots), torch.stack(goals)


class HindsightSampler(Sampler):
    """A TorchRL ``Sampler`` of hindsight batches from a storage of ``[R]`` slots of whole episodes.

    ``sample(storage, batch_size)`` returns the index ``(slots, runs)`` (``[R, B]`` each: the storage
    is indexed along its slots and its run dimension at once) and ``info["goal_index"]``, the goal
    sources' slots (``[R, int(B * her_ratio)]``, see :func:`hindsight_indices`).

    Args:
        runs: the storage elements' run dimension ``R``.
        episode_steps: ``T``, the length of every stored episode.
        her_ratio: the relabelled share (Baselines' ``future_p``).
        strategy: ``future`` | ``final`` | ``episode``.

    Examples:
        >>> from tensordict import TensorDict
        >>> storage = LazyTensorStorage(8)
        >>> storage.set(torch.arange(8), TensorDict({"x": torch.zeros(8, 3)}, [8, 3]))
        >>> (slots, runs), info = HindsightSampler(3, 4, 0.5, "final").sample(storage, 6)
        >>> slots.shape, runs[:, 0].tolist(), info["goal_index"].shape
        (torch.Size([3, 6]), [0, 1, 2], torch.Size([3, 3]))
    """

    def __init__(self, runs: int, episode_steps: int, her_ratio: float, strategy: str):
        if strategy not in STRATEGIES:
            raise ValueError(f"agent.her={strategy!r}: expected one of {STRATEGIES} or none")
        if not 0.0 <= her_ratio <= 1.0:
            raise ValueError(f"her_ratio={her_ratio} must be in [0, 1]")
        if runs < 1 or episode_steps < 1:
            raise ValueError(f"runs={runs} and episode_steps={episode_steps} must be >= 1")
        self.runs, self.episode_steps, self.her_ratio, self.strategy = runs, episode_steps, her_ratio, strategy

    def sample(self, storage, batch_size: int) -> tuple[tuple[torch.Tensor, torch.Tensor], dict]:
        if len(storage) == 0:
            raise RuntimeError("cannot sample from an empty replay buffer")
        slots, goals = hindsight_indices(len(storage), self.episode_steps, self.runs, batch_size, self.her_ratio,
                                         self.strategy, self._rng)
        runs = torch.arange(self.runs).unsqueeze(-1).expand_as(slots)
        return (slots, runs), {"goal_index": goals}

    # a stateless sampler: nothing to save, empty or load (the draws come from the generator)
    def _empty(self):
        pass

    def dumps(self, path):
        pass

    def loads(self, path):
        pass

    def state_dict(self) -> dict[str, Any]:
        return {}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        return

    def __repr__(self):
        return (f"{type(self).__name__}(runs={self.runs}, episode_steps={self.episode_steps}, "
                f"her_ratio={self.her_ratio}, strategy={self.strategy!r})")


class RunSlotStorage(LazyTensorStorage):
    """A ``LazyTensorStorage`` of ``[runs]`` slots (one transition of every run each) that gathers
    ``(slots, runs)`` index pairs as rows of its entries flattened to ``[max_size * R]``.

    ``get((slots, runs))`` returns what ``LazyTensorStorage`` returns for that index (``[R, B]``) but
    with one ``index_select`` per entry over contiguous rows, 2-3 times faster than the advanced
    indexing of two index tensors at a million slots (``benchmarks/her_sample.py``); any other index
    goes to ``LazyTensorStorage``. :meth:`gather` reads one entry at such pairs.

    Examples:
        >>> from tensordict import TensorDict
        >>> storage = RunSlotStorage(4, runs=2)
        >>> storage.set(torch.arange(4), TensorDict({"x": torch.arange(8.0).reshape(4, 2)}, [4, 2]))
        >>> slots, runs = torch.tensor([[3, 0], [1, 1]]), torch.tensor([[0, 0], [1, 1]])
        >>> storage.get((slots, runs))["x"].tolist(), storage.gather("x", slots, runs).tolist()
        ([[6.0, 0.0], [3.0, 3.0]], [[6.0, 0.0], [3.0, 3.0]])
    """

    def __init__(self, max_size: int, runs: int, **kwargs):
        super().__init__(max_size, **kwargs)
        self.runs = int(runs)

    def get(self, index):
        if not (isinstance(index, tuple) and len(index) == 2 and all(isinstance(i, torch.Tensor) for i in index)):
            return super().get(index)
        slots, runs = index
        rows = self._rows(slots, runs)
        return super().get(slice(None)).apply(lambda x: self._take(x, rows, slots.shape), batch_size=slots.shape)

    def gather(self, key, slots: torch.Tensor, runs: torch.Tensor) -> torch.Tensor:
        """Entry ``key`` at the ``(slots, runs)`` pairs (``[*slots.shape, *entry]``)."""
        return self._take(super().get(slice(None)).get(key), self._rows(slots, runs), slots.shape)

    def _rows(self, slots, runs):
        return (slots * self.runs + runs).flatten()

    @staticmethod
    def _take(x: torch.Tensor, rows: torch.Tensor, shape) -> torch.Tensor:
        return x.flatten(0, 1).index_select(0, rows.to(x.device)).unflatten(0, shape)


class HindsightReplayBuffer(TensorDictReplayBuffer):
    """One replay memory for ``runs`` independent learnings, sampled with hindsight relabelling.

    ``extend`` takes ``[N, R]`` slots (``N`` a whole number of ``T``-step episodes per run, done only
    on each episode's last step); ``sample()`` returns ``[R, B]``: row ``r`` holds run ``r``'s
    transitions, its first ``int(B * her_ratio)`` with a hindsight goal and the env reward on it;
    ``index`` is each transition's slot. Overrides ``_sample`` only to relabel what the parent
    gathered (as torchrl's ``HERReplayBuffer`` does), and ``extend`` only to check the episodes.

    Args:
        reward_fn: the env reward of relabelled transitions (a tensordict with the goal replaced ->
            a tensor shaped like ``reward_key``'s entry): :class:`srs_torchrl.envs.fetch.FetchRewardFn`.
        runs: learnings (the slots' second dimension).
        size: transitions per run (rounded up to whole episodes, so that none straddles the wrap-around).
        batch_size: transitions per run and batch.
        strategy: ``future`` | ``final`` | ``episode``.
        replay_k: the relabelled share is ``1 - 1 / (1 + replay_k)``.
        episode_steps: ``T``.
        goal_key, achieved_goal_key, reward_key, end_key: the entries read and written.

    Examples:
        >>> from tensordict import TensorDict
        >>> def reward_fn(td):  # success within 0.05 of the goal
        ...     d = (td["next", "achieved_goal"] - td["desired_goal"]).norm(dim=-1, keepdim=True)
        ...     return -(d > 0.05).float()
        >>> rb = HindsightReplayBuffer(reward_fn, runs=2, size=8, batch_size=5, strategy="future", replay_k=4,
        ...                            episode_steps=4)
        >>> done = torch.tensor([False, False, False, True]).reshape(4, 1, 1).expand(4, 2, 1)
        >>> slots = TensorDict({"desired_goal": torch.full((4, 2, 3), 9.0),  # [slots, runs]: one episode per run
        ...     "next": {"achieved_goal": torch.rand(4, 2, 3), "env_reward": -torch.ones(4, 2, 1), "done": done}},
        ...     [4, 2])
        >>> _ = rb.extend(slots)
        >>> batch = rb.sample()
        >>> batch.batch_size, len(rb), bool((batch["desired_goal"][:, :4] != 9.0).all())  # 4 of 5 relabelled
        (torch.Size([2, 5]), 4, True)
    """

    def __init__(self, reward_fn: Callable[[TensorDictBase], torch.Tensor], runs: int, size: int, batch_size: int,
                 strategy: str, replay_k: int, episode_steps: int, goal_key="desired_goal",
                 achieved_goal_key=("next", "achieved_goal"), reward_key=("next", "env_reward"),
                 end_key=("next", "done")):
        if replay_k < 0:
            raise ValueError(f"agent.replay_k={replay_k} must be >= 0")
        if size < 1 or batch_size < 1 or runs < 1 or episode_steps < 1:
            raise ValueError(f"buffer_size={size}, batch_size={batch_size}, runs={runs} and "
                             f"max_steps={episode_steps} must be >= 1")
        self.runs, self.episode_steps, self.strategy = int(runs), int(episode_steps), strategy
        self.size = int(math.ceil(size / episode_steps) * episode_steps)
        self.her_ratio = 1.0 - 1.0 / (1.0 + replay_k)
        sampler = HindsightSampler(self.runs, self.episode_steps, self.her_ratio, strategy)
        super().__init__(storage=RunSlotStorage(self.size, self.runs), sampler=sampler, batch_size=int(batch_size))
        self.reward_fn = reward_fn
        self.goal_key, self.achieved_goal_key, self.reward_key, self.end_key = (
            goal_key, achieved_goal_key, reward_key, end_key)
        self._next_goal_key = ("next", *((goal_key,) if isinstance(goal_key, str) else goal_key))

    def extend(self, tensordicts: TensorDictBase, **kwargs) -> torch.Tensor:
        """Stores ``[N, R]`` slots of whole episodes (checked: the sampler relies on it)."""
        n, t = tensordicts.batch_size[0], self.episode_steps
        if tensordicts.batch_dims != 2 or tensordicts.batch_size[1] != self.runs:
            raise ValueError(f"expected [slots, {self.runs} runs] transitions, got {tuple(tensordicts.batch_size)}")
        whole = n % t == 0 and self.write_count % t == 0
        if whole:
            ends = tensordicts.get(self.end_key).reshape(n // t, t, self.runs)
            whole = bool(ends[:, -1].all()) and not bool(ends[:, :-1].any())
        if not whole:
            raise ValueError(f"HindsightReplayBuffer stores whole {t}-step episodes (done on their last step "
                             f"only); got {n} slots")
        return super().extend(tensordicts, **kwargs)

    def _sample(self, batch_size: int) -> tuple[TensorDictBase, dict]:
        data, info = super()._sample(batch_size)  # the sampled transitions, every entry, [R, B]
        slots, runs = info["index"]
        info["index"] = slots  # each transition's slot in its run's column
        goals = info.pop("goal_index")
        n = goals.shape[-1]
        if n:
            # the one entry the relabelling needs, read at the goal sources only (a view of the storage)
            achieved = self._storage.gather(self.achieved_goal_key, goals, runs[:, :n])
            data.get(self.goal_key)[:, :n] = achieved
            relabelled = data[:, :n]  # views: writing into them writes into the batch
            if self._next_goal_key in data.keys(True):
                relabelled.get(self._next_goal_key).copy_(achieved)
            relabelled.get(self.reward_key).copy_(self.reward_fn(relabelled))
        return data, info


def relabelled_inputs(slots: TensorDictBase, episode_steps: int, her_ratio: float, strategy: str,
                      keys=("observation", "desired_goal"), achieved_goal_key=("next", "achieved_goal"),
                      goal_key="desired_goal") -> torch.Tensor:
    """What Baselines feeds its normaliser after storing episodes (``DDPG.store_episode``): as many
    transitions as ``slots`` holds (``[N, R]``, whole episodes), drawn from them with hindsight
    relabelling, as ``[R, N, dim]`` network inputs (``keys`` concatenated, the relabelled goal in
    place of the stored one).

    Examples:
        >>> from tensordict import TensorDict
        >>> slots = TensorDict({"observation": torch.zeros(4, 1, 2), "desired_goal": torch.full((4, 1, 3), 9.0),
        ...                     "next": {"achieved_goal": torch.ones(4, 1, 3)}}, [4, 1])
        >>> x = relabelled_inputs(slots, episode_steps=2, her_ratio=0.5, strategy="future")
        >>> x.shape, x[0, :, 2:].tolist()  # 2 of 4 with an achieved goal (1), 2 with the stored one (9)
        (torch.Size([1, 4, 5]), [[1.0, 1.0, 1.0], [1.0, 1.0, 1.0], [9.0, 9.0, 9.0], [9.0, 9.0, 9.0]])
    """
    n, runs = slots.batch_size[:2]
    index, goals = hindsight_indices(n, episode_steps, runs, n, her_ratio, strategy)
    rows = torch.arange(runs).unsqueeze(-1)
    parts = []
    for key in keys:
        part = slots.get(key)[index, rows]  # [R, N, d]: row r from run r's column
        if key == goal_key:
            part[:, :goals.shape[1]] = slots.get(achieved_goal_key)[goals, rows]
        parts.append(part)
    return torch.cat(parts, -1)
