"""Many Fetch envs stepped in one loop, one TensorDict per batched step: the in-process batch of the
pick-and-place trainer.

TorchRL's ``SerialEnv`` of ``GymEnv`` copies builds, checks and stacks a TensorDict for every copy
at every step (``GymEnv._step`` converts the gymnasium outputs, reads the info dict, validates the
done flags; ``SerialEnv`` then copies each copy's TensorDict into its shared buffer): with 16 Fetch
copies that is about half a millisecond per copy and step on top of MuJoCo's own ~1 ms
(``docs/benchmarks_pickplace.md``). :class:`FetchBatchEnv` steps the same gymnasium envs (the same
``gymnasium.make`` of :func:`~srs_torchrl.envs.fetch.register_multi_goal` /
:func:`~srs_torchrl.envs.fetch.register_single_goal` ids, with the same arguments) in a Python loop
that writes into numpy arrays, and hands TorchRL one TensorDict of the whole batch per step.

It is a drop-in for ``make_fetch_batch(..., parallel=False)``'s former ``SerialEnv``: the same
specs, the same entries, the same gymnasium calls in the same order (seeding chains each copy's
seed with the seed chain of ``SerialEnv.set_seed`` does; a partial reset resets only
the copies its ``_reset`` mask names), so with the same seed and actions it gives the same
tensordicts, bit for bit (``tests/test_fetch_batch.py``).
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Binary, Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from srs_torchrl.envs.fetch import GOAL_KEYS, gym, register_multi_goal, register_single_goal

__all__ = ["FetchBatchEnv"]


def _next_seed(seed: int) -> int:
    """The seed after ``seed`` in TorchRL's chain of batched envs (``SerialEnv.set_seed`` seeds copy
    ``b + 1`` with this of copy ``b``'s seed): the formula of ``torchrl._utils.seed_generator``,
    which is not public. ``tests/test_fetch_batch.py`` checks the seeding against ``SerialEnv``."""
    return int.from_bytes(np.random.default_rng(seed).bytes(8), "big") % (2**32 - 1)


class FetchBatchEnv(EnvBase):
    """``len(task_seeds)`` gymnasium Fetch envs as one TorchRL env of batch size ``[len(task_seeds)]``.

    Copy ``b`` is ``gymnasium.make`` of the multi-goal (``goal="multi"``, :class:`MultiGoalFetch`:
    entries ``observation``, ``achieved_goal``, ``desired_goal``) or single-goal (``goal="single"``,
    :class:`SingleGoalFetch` with task seed ``task_seeds[b]``: ``observation`` alone) task with a
    ``max_steps`` time limit. Every step and reset also gives ``is_success`` (bool ``[B, 1]``),
    as ``make_fetch_env``'s info reader does. Episodes end only by truncation (Fetch tasks never
    terminate); the done flags are the env's own.

    Examples:
        >>> env = FetchBatchEnv("FetchPush-v4", task_seeds=[0, 0, 0], goal="multi")
        >>> env.set_seed(0) is not None
        True
        >>> td = env.rollout(4, break_when_any_done=False)
        >>> td["next", "desired_goal"].shape, td["next", "is_success"].dtype
        (torch.Size([3, 4, 3]), torch.bool)
        >>> env.close()
    """

    def __init__(self, base_id: str, task_seeds: Sequence[int], max_steps: int = 50, goal: str = "single",
                 fix_goal: bool = True, fix_object: bool = True, device: str | torch.device = "cpu"):
        n = len(task_seeds)
        if n < 1:
            raise ValueError("FetchBatchEnv needs at least one copy")
        super().__init__(batch_size=torch.Size([n]), device=device)
        if goal == "multi":
            env_id = register_multi_goal(base_id)
            self._envs = [gym.make(env_id, max_episode_steps=max_steps) for _ in range(n)]
            self._keys = GOAL_KEYS
        elif goal == "single":
            env_id = register_single_goal(base_id)
            self._envs = [gym.make(env_id, task_seed=int(s), fix_goal=fix_goal, fix_object=fix_object,
                                   max_episode_steps=max_steps) for s in task_seeds]
            self._keys = ("observation",)
        else:
            raise ValueError(f"env.goal={goal!r}: expected multi or single")
        space = self._envs[0].observation_space
        shapes = {k: (space[k] if goal == "multi" else space).shape for k in self._keys}
        self.observation_spec = Composite(
            {k: Unbounded(shape=(n, *shapes[k]), dtype=torch.float32, device=self.device) for k in self._keys}
            | {"is_success": Binary(1, shape=(n, 1), dtype=torch.bool, device=self.device)},
            shape=(n,), device=self.device)
        act = self._envs[0].action_space
        self.action_spec = Bounded(torch.as_tensor(act.low, dtype=torch.float32).expand(n, *act.shape),
                                   torch.as_tensor(act.high, dtype=torch.float32).expand(n, *act.shape),
                                   shape=(n, *act.shape), dtype=torch.float32, device=self.device)
        self.reward_spec = Unbounded(shape=(n, 1), dtype=torch.float32, device=self.device)
        flag = Categorical(2, shape=(n, 1), dtype=torch.bool, device=self.device)
        self.done_spec = Composite(done=flag.clone(), terminated=flag.clone(), truncated=flag.clone(),
                                   shape=(n,), device=self.device)
        # The last observation of every copy: a partial reset returns it for the copies it leaves alone.
        self._obs = {k: np.zeros((n, *shapes[k]), dtype=np.float32) for k in self._keys}
        self._success = np.zeros((n, 1), dtype=bool)

    # -- gymnasium outputs into arrays --------------------------------------------------------
    def _write_obs(self, b: int, obs) -> None:
        if len(self._keys) == 1:
            self._obs["observation"][b] = obs
        else:
            for k in self._keys:
                self._obs[k][b] = obs[k]

    def _out(self, **flags) -> TensorDictBase:
        # copies: the arrays are overwritten by the next step, the tensordict is kept (rollouts, buffers)
        data = {k: torch.from_numpy(v.copy()) for k, v in self._obs.items()}
        data["is_success"] = torch.from_numpy(self._success.copy())
        data.update({k: torch.from_numpy(v) for k, v in flags.items()})
        return TensorDict(data, batch_size=self.batch_size, device=self.device)

    # -- EnvBase -------------------------------------------------------------------------------
    def _open_envs(self) -> list:
        if not self._envs:
            raise RuntimeError("FetchBatchEnv was closed (its gymnasium envs are gone); build a new one")
        return self._envs

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        envs = self._open_envs()
        actions = tensordict.get("action").detach().cpu().numpy()
        n = self.batch_size[0]
        reward = np.empty((n, 1), dtype=np.float32)
        terminated = np.empty((n, 1), dtype=bool)
        truncated = np.empty((n, 1), dtype=bool)
        for b, env in enumerate(envs):
            obs, r, term, trunc, info = env.step(actions[b])
            self._write_obs(b, obs)
            reward[b, 0], terminated[b, 0], truncated[b, 0] = r, term, trunc
            self._success[b] = info["is_success"]
        return self._out(reward=reward, terminated=terminated, truncated=truncated,
                         done=terminated | truncated)

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        n = self.batch_size[0]
        mask = None if tensordict is None else tensordict.get("_reset", None)
        envs = self._open_envs()
        which = range(n) if mask is None else mask.reshape(n, -1).any(-1).nonzero().flatten().tolist()
        for b in which:
            obs, info = envs[b].reset(**kwargs)
            self._write_obs(b, obs)
            self._success[b] = info["is_success"]
        zeros = np.zeros((n, 1), dtype=bool)
        return self._out(terminated=zeros, truncated=zeros.copy(), done=zeros.copy())

    def set_seed(self, seed: int | None = None, static_seed: bool = False) -> int | None:
        """Seeds copy ``b`` with the ``b``-th seed of TorchRL's chain (``seed``, then
        :func:`_next_seed` of the previous) by a seeded reset, as ``SerialEnv.set_seed`` seeds its
        ``GymEnv`` copies; returns the next seed of the chain."""
        for env in self._open_envs():
            env.reset(seed=seed)
            if seed is not None and not static_seed:
                seed = _next_seed(seed)
        return seed

    def _set_seed(self, seed: int | None) -> None:  # set_seed above does the seeding
        self.set_seed(seed)

    def close(self, *, raise_if_closed: bool = True) -> None:
        for env in self._envs:
            env.close()
        self._envs = []
        super().close(raise_if_closed=raise_if_closed)
