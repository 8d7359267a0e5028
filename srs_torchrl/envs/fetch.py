"""Single-goal Fetch tasks (gymnasium-robotics) as TorchRL envs: the paper's pick-and-place domain.

The paper turns the multi-goal ``FetchPickAndPlace`` task into a single-goal one, because
potential-based shaping is defined for one task (Ng et al. 1999): within a run, the goal and the
object's start position are fixed; they vary across runs ("the random seeds and the locations
of the goal and object were varied every learning"). :class:`SingleGoalFetch` does that to any
gymnasium-robotics Fetch env; :func:`make_fetch_env` returns it as a TorchRL ``GymEnv`` (the
wrapped task is registered with gymnasium as ``srs_torchrl/<base id>``), and
:func:`make_fetch_batch` puts several workers of several runs into one batched env.

Needs the ``pickplace`` extra (``gymnasium-robotics`` and ``mujoco``); ``srs_torchrl.envs``
does not import this module, so the rest of the package works without MuJoCo.
"""
from __future__ import annotations

import contextlib
import functools
import io
from collections.abc import Sequence

import numpy as np
import torch

try:
    import gymnasium as gym
    from gymnasium import spaces

    # gymnasium-robotics 1.4.2 prints a notice about its Adroit tasks to stderr on import (in
    # every env worker process); it does not concern the Fetch tasks.
    with contextlib.redirect_stderr(io.StringIO()):
        import gymnasium_robotics
except ImportError as e:  # pragma: no cover - depends on the install
    raise ImportError("the Fetch tasks need gymnasium-robotics and mujoco: pip install 'srs_torchrl[pickplace]'") from e

gym.register_envs(gymnasium_robotics)

__all__ = ["FetchRewardFn", "MultiGoalFetch", "SingleGoalFetch", "fetch_task_seed", "make_fetch_batch",
           "make_fetch_env", "observation_ranges", "register_multi_goal", "register_single_goal",
           "FETCH_OBSERVATION_FIELDS"]

#: The 25-dim pick-and-place observation, field by field (FetchReach has only the gripper
#: fields: grip_pos 0-2, gripper_state 3-4, grip_velp 5-7, gripper_vel 8-9).
FETCH_OBSERVATION_FIELDS = {
    "grip_pos": (0, 3), "object_pos": (3, 6), "object_rel_pos": (6, 9), "gripper_state": (9, 11),
    "object_rot": (11, 14), "object_velp": (14, 17), "object_velr": (17, 20), "grip_velp": (20, 23),
    "gripper_vel": (23, 25),
}
PREFIX = "srs_torchrl/"
MULTI_PREFIX = "srs_torchrl_goal/"
GOAL_KEYS = ("observation", "achieved_goal", "desired_goal")


def fetch_task_seed(seed: int, run: int) -> int:
    """The seed of run ``run``'s task (goal and object start) in a job seeded ``seed``.

    Independent of the worker index, so that all workers of a run share one task, and
    different for every (seed, run) pair (numpy ``SeedSequence`` mixing).

    Examples:
        >>> fetch_task_seed(0, 0) == fetch_task_seed(0, 0), fetch_task_seed(0, 0) != fetch_task_seed(0, 1)
        (True, True)
    """
    return int(np.random.SeedSequence([int(seed), int(run)]).generate_state(1)[0])


class SingleGoalFetch(gym.Wrapper):
    """A gymnasium wrapper that makes a Fetch task single-goal.

    The task (the goal and, if the task has an object, the object's start ``(x, y)``) is what
    the env's own ``reset(seed=task_seed)`` draws: uniform within ``target_range``/``obj_range``
    of the gripper, the object at least 0.1 from it, the goal in the air with probability 1/2
    for pick-and-place. Every ``reset`` is first the env's plain reset (which seeds and advances
    the env's own generator as usual); with ``fix_object`` a second reset, seeded with
    ``task_seed``, then puts the object back at the task's start (the env's own generator is
    restored afterwards), and with ``fix_goal`` the goal is set to :attr:`goal`. So every episode
    of the run starts from the same state, and only public APIs are used: gymnasium's
    ``reset(seed=...)`` and ``np_random``, the robotics env's ``goal`` and ``compute_reward``,
    MuJoCo's named access to ``data``. The observation is the env's ``observation`` entry
    alone (25 dims for pick-and-place, 10 for reach; the goal is constant, so it is not
    observed), as float32. The reward is ``-1`` per step and ``0`` on a step that ends with the
    object (reach: the gripper) within ``distance_threshold`` (0.05) of the goal; the env never
    terminates; the time limit (``max_episode_steps``, 50) truncates. ``info["is_success"]``
    is kept as a bool array of shape ``(1,)`` (also at reset). :attr:`goal` may be changed
    (the next reset uses it); :attr:`object_xy` only reports the task's object start.

    Args:
        env: a gymnasium-robotics Fetch env (e.g. ``gymnasium.make("FetchPickAndPlace-v4")``).
        task_seed: the seed of this run's goal and object start.
        fix_goal, fix_object: False keeps the env's own random goal / object start.

    Examples:
        >>> env = SingleGoalFetch(gym.make("FetchPickAndPlace-v4"), task_seed=3)
        >>> obs, info = env.reset(seed=0)
        >>> obs.shape, obs.dtype, bool(info["is_success"][0])
        ((25,), dtype('float32'), False)
        >>> bool((env.reset(seed=1)[0] == obs).all())  # the same start state in every episode
        True
    """

    def __init__(self, env, task_seed: int, fix_goal: bool = True, fix_object: bool = True):
        super().__init__(env)
        u = env.unwrapped
        for attr in ("goal", "has_object", "compute_reward", "reward_type", "distance_threshold", "data"):
            if not hasattr(u, attr):
                raise ValueError(f"{type(u).__name__} is not a gymnasium-robotics Fetch env (no {attr!r})")
        self.task_seed = int(task_seed)
        self.fix_goal, self.fix_object = bool(fix_goal), bool(fix_object) and bool(u.has_object)
        shape = env.observation_space["observation"].shape
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=shape, dtype=np.float32)
        # The task is the first reset's draw; this also seeds the env's own generator with task_seed.
        self.env.reset(seed=self.task_seed)
        self.goal = np.array(u.goal, dtype=np.float64)
        self.object_xy = u.data.joint("object0:joint").qpos[:2].copy() if u.has_object else None

    def _task_reset(self, options):
        """The env's own reset seeded with ``task_seed`` (the task's object start and goal), its
        own generator left as it was: a seeded reset draws the same task every time."""
        u = self.env.unwrapped
        own = u.np_random
        try:
            obs, _ = self.env.reset(seed=self.task_seed, options=options)
        finally:
            u.np_random = own  # public setter (it forgets the seed's number, not the generator's state)
        return obs

    def _succeeded(self, achieved_goal) -> bool:
        """The env's success rule through its public reward: sparse ``0`` / dense ``-distance``."""
        u = self.env.unwrapped
        reward = float(u.compute_reward(achieved_goal, u.goal, {}))
        return reward == 0.0 if u.reward_type == "sparse" else -reward < u.distance_threshold

    def reset(self, *, seed=None, options=None):
        obs, _ = self.env.reset(seed=seed, options=options)
        u = self.env.unwrapped
        if self.fix_object:
            goal = u.goal.copy()  # the plain reset's random goal, kept unless the goal is fixed too
            obs = self._task_reset(options)
            u.goal = goal
        if self.fix_goal:  # the goal is not part of the observation entry: obs stays valid
            u.goal = self.goal.copy()
        success = self._succeeded(obs["achieved_goal"])
        return self._obs(obs), {"is_success": np.array([success])}

    def step(self, action):
        obs, _, terminated, truncated, info = self.env.step(action)
        success = bool(info["is_success"])
        return self._obs(obs), 0.0 if success else -1.0, bool(terminated), bool(truncated), \
            {"is_success": np.array([success])}

    @staticmethod
    def _obs(obs):
        return np.asarray(obs["observation"], dtype=np.float32)


class MultiGoalFetch(gym.Wrapper):
    """A gymnasium-robotics Fetch task as it is (multi-goal), its entries as float32.

    The env's own reset draws a new goal (and object start) every episode from the env's own
    generator, as in Baselines' HER experiments. The observation stays a dict of the three
    entries ``observation`` (25 dims for pick-and-place and push, 10 for reach),
    ``achieved_goal`` and ``desired_goal`` (3 each), as float32; TorchRL's ``GymEnv`` keeps
    them as three entries. Reward, termination and truncation are the env's (sparse: ``-1``
    per step, ``0`` when ``achieved_goal`` is within ``distance_threshold`` of the goal);
    ``info["is_success"]`` is a bool array of shape ``(1,)``, also at reset (where it is the
    env's ``compute_reward`` on the reset state). Relabelled rewards use the same public
    ``compute_reward`` (:class:`FetchRewardFn`).

    Examples:
        >>> env = MultiGoalFetch(gym.make("FetchPush-v4"))
        >>> obs, info = env.reset(seed=0)
        >>> {k: v.shape for k, v in obs.items()}, obs["desired_goal"].dtype
        ({'observation': (25,), 'achieved_goal': (3,), 'desired_goal': (3,)}, dtype('float32'))
        >>> bool((env.reset(seed=1)[0]["desired_goal"] == obs["desired_goal"]).all())  # a new goal
        False
    """

    def __init__(self, env):
        super().__init__(env)
        u = env.unwrapped
        for attr in ("goal", "compute_reward", "reward_type", "distance_threshold"):
            if not hasattr(u, attr):
                raise ValueError(f"{type(u).__name__} is not a gymnasium-robotics Fetch env (no {attr!r})")
        self.observation_space = spaces.Dict({
            k: spaces.Box(-np.inf, np.inf, shape=env.observation_space[k].shape, dtype=np.float32) for k in GOAL_KEYS})

    def _succeeded(self, obs) -> bool:
        u = self.env.unwrapped
        reward = float(u.compute_reward(obs["achieved_goal"], obs["desired_goal"], {}))
        return reward == 0.0 if u.reward_type == "sparse" else -reward < u.distance_threshold

    def reset(self, *, seed=None, options=None):
        obs, _ = self.env.reset(seed=seed, options=options)
        return self._obs(obs), {"is_success": np.array([self._succeeded(obs)])}

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return self._obs(obs), float(reward) + 0.0, bool(terminated), bool(truncated), \
            {"is_success": np.array([bool(info["is_success"])])}

    @staticmethod
    def _obs(obs):
        return {k: np.asarray(obs[k], dtype=np.float32) for k in GOAL_KEYS}


class FetchRewardFn:
    """The env reward of (next achieved goal, desired goal) pairs by the env's own public
    ``compute_reward``, as ``HERReplayBuffer``'s ``reward_fn`` (Baselines' ``reward_fun``).

    Called on a tensordict of relabelled transitions (``desired_goal`` already replaced); returns
    a float32 tensor shaped like ``reward_like`` (``("next", "env_reward")``: ``[*batch, 1]``).

    Examples:
        >>> from tensordict import TensorDict
        >>> fn = FetchRewardFn("FetchPush-v4")
        >>> td = TensorDict({"desired_goal": torch.zeros(2, 3),
        ...                  "next": {"achieved_goal": torch.tensor([[0.0, 0.0, 0.01], [0.0, 0.2, 0.0]]),
        ...                           "env_reward": torch.zeros(2, 1)}}, [2])
        >>> fn(td).flatten().tolist()  # 0.01 away: success (0); 0.2 away: -1
        [0.0, -1.0]
    """

    def __init__(self, base_id: str, achieved_key=("next", "achieved_goal"), goal_key="desired_goal",
                 reward_like=("next", "env_reward")):
        self.base_id = base_id
        self.env = gym.make(base_id).unwrapped  # never stepped: only its compute_reward is used
        self.achieved_key, self.goal_key, self.reward_like = achieved_key, goal_key, reward_like

    def __call__(self, td) -> torch.Tensor:
        ag = td.get(self.achieved_key).detach().cpu().double().numpy()
        g = td.get(self.goal_key).detach().cpu().double().numpy()
        r = np.asarray(self.env.compute_reward(ag, g, {}), dtype=np.float32) + np.float32(0.0)  # -0.0 -> 0.0
        like = td.get(self.reward_like)
        return torch.as_tensor(r, device=like.device).reshape(like.shape).to(like.dtype)

    def __getstate__(self):  # picklable (the env is rebuilt)
        return {"base_id": self.base_id, "keys": (self.achieved_key, self.goal_key, self.reward_like)}

    def __setstate__(self, state):
        self.__init__(state["base_id"], *state["keys"])


def _multi_entry_point(base_id: str, max_episode_steps: int = 50, **kwargs):
    return MultiGoalFetch(gym.make(base_id, max_episode_steps=max_episode_steps, **kwargs))


def register_multi_goal(base_id: str) -> str:
    """Registers ``srs_torchrl_goal/<base_id>`` (:class:`MultiGoalFetch`) with gymnasium (idempotent)."""
    return _register(MULTI_PREFIX + base_id, base_id, _multi_entry_point)


def _register(env_id: str, base_id: str, entry_point) -> str:
    """Registers ``env_id`` as ``entry_point(base_id, ...)`` with gymnasium, once; a clear error
    when ``base_id`` is not a registered env."""
    if env_id not in gym.registry:
        if base_id not in gym.registry:
            fetch = sorted(k for k in gym.registry if k.startswith("Fetch"))
            raise ValueError(f"env.gym_id={base_id!r} is not a registered gymnasium env (Fetch tasks: {fetch})")
        gym.register(id=env_id, entry_point=functools.partial(entry_point, base_id), disable_env_checker=True)
    return env_id


def _entry_point(base_id: str, task_seed: int = 0, fix_goal: bool = True, fix_object: bool = True,
                 max_episode_steps: int = 50, **kwargs):
    return SingleGoalFetch(gym.make(base_id, max_episode_steps=max_episode_steps, **kwargs), task_seed,
                           fix_goal=fix_goal, fix_object=fix_object)


def register_single_goal(base_id: str) -> str:
    """Registers ``srs_torchrl/<base_id>`` with gymnasium (idempotent) and returns the new id."""
    return _register(PREFIX + base_id, base_id, _entry_point)


def make_fetch_env(base_id: str = "FetchPickAndPlace-v4", task_seed: int = 0, max_steps: int = 50,
                   fix_goal: bool = True, fix_object: bool = True, device: str = "cpu", goal: str = "single"):
    """One Fetch task as a TorchRL ``GymEnv`` with ``is_success`` in its tensordicts.

    ``goal="single"``: :class:`SingleGoalFetch` (the ``observation`` entry alone);
    ``goal="multi"``: :class:`MultiGoalFetch` (``observation``, ``achieved_goal``,
    ``desired_goal``; ``task_seed``, ``fix_goal`` and ``fix_object`` do not apply).

    Examples:
        >>> env = make_fetch_env("FetchPickAndPlace-v4", task_seed=3)
        >>> td = env.rollout(3)
        >>> td["next", "observation"].shape, td["next", "is_success"].dtype
        (torch.Size([3, 25]), torch.bool)
        >>> make_fetch_env("FetchPush-v4", goal="multi").rollout(2)["next", "desired_goal"].shape
        torch.Size([2, 3])
    """
    from torchrl.data import Binary, Composite
    from torchrl.envs import GymEnv
    from torchrl.envs.gym_like import default_info_dict_reader

    if goal == "multi":
        env = GymEnv(register_multi_goal(base_id), max_episode_steps=max_steps, device=device)
    elif goal == "single":
        env = GymEnv(register_single_goal(base_id), task_seed=task_seed, fix_goal=fix_goal, fix_object=fix_object,
                     max_episode_steps=max_steps, device=device)
    else:
        raise ValueError(f"env.goal={goal!r}: expected multi or single")
    spec = Composite(is_success=Binary(1, shape=(1,), dtype=torch.bool))
    reader = default_info_dict_reader(["is_success"], spec=spec)
    env.set_info_dict_reader(reader)
    return env


def make_fetch_batch(base_id: str, task_seeds: Sequence[int], workers: int, max_steps: int = 50,
                     parallel: bool = True, seed: int = 0, fix_goal: bool = True, fix_object: bool = True,
                     device: str = "cpu", mp_start_method: str | None = None, goal: str = "single",
                     serial_env: bool = False):
    """``len(task_seeds)`` runs x ``workers`` env workers in one batched env of ``R * W`` envs.

    Env ``b`` belongs to run ``b // workers`` (run-major); all workers of a run share its task.
    ``parallel`` gives a ``ParallelEnv`` (one process per env, started by ``mp_start_method``:
    None is torchrl's default, spawn), otherwise all envs step in this process: a
    :class:`~srs_torchrl.envs.fetch_batch.FetchBatchEnv` (one TensorDict per batched step), or with
    ``serial_env`` TorchRL's ``SerialEnv`` of ``GymEnv`` copies, which gives the same tensordicts
    more slowly (kept for comparisons: ``benchmarks/pickplace_throughput.py``).
    Worker ``b`` is seeded with the ``b``-th seed of TorchRL's chain from ``seed`` (the env's own
    generator; with a fixed task it only matters for tasks that keep some randomness; with
    ``goal="multi"`` it draws every goal).
    """
    from torchrl.envs import ParallelEnv, SerialEnv

    from srs_torchrl.envs.fetch_batch import FetchBatchEnv

    if workers < 1:
        raise ValueError(f"env.workers={workers} must be >= 1")
    if len(task_seeds) < 1:
        raise ValueError("need at least one run")
    register_single_goal(base_id)  # fail here, with a clear message, on a bad id
    if not parallel and not serial_env:
        env = FetchBatchEnv(base_id, [int(s) for s in task_seeds for _ in range(workers)], max_steps=max_steps,
                            goal=goal, fix_goal=fix_goal, fix_object=fix_object, device=device)
        env.set_seed(int(seed))
        return env
    fns, kwargs = [], []
    for s in task_seeds:
        for _ in range(workers):
            fns.append(functools.partial(make_fetch_env, base_id, max_steps=max_steps, fix_goal=fix_goal,
                                         fix_object=fix_object, device=device, goal=goal))
            kwargs.append({"task_seed": int(s)})
    if parallel:
        extra = {} if mp_start_method is None else {"mp_start_method": mp_start_method}
        env = ParallelEnv(len(fns), fns, create_env_kwargs=kwargs, device=device, **extra)
    else:
        env = SerialEnv(len(fns), fns, create_env_kwargs=kwargs, device=device)
    env.set_seed(int(seed))
    return env


def observation_ranges(base_id: str = "FetchPickAndPlace-v4", episodes: int = 20, seed: int = 0,
                       max_steps: int = 50, quantile: float = 0.0) -> tuple[torch.Tensor, torch.Tensor]:
    """Per-dim ``(low, high)`` of the observation over ``episodes`` uniformly random-action
    episodes with the env's own random goals and object starts (the range the observation
    actually takes; ``quantile`` > 0 trims that share at both ends). Seeded, so deterministic.

    Examples:
        >>> low, high = observation_ranges("FetchPickAndPlace-v4", episodes=2, seed=0)
        >>> low.shape, bool((low <= high).all())
        (torch.Size([25]), True)
    """
    if episodes < 1:
        raise ValueError(f"episodes={episodes} must be >= 1")
    env = SingleGoalFetch(gym.make(base_id, max_episode_steps=max_steps), task_seed=seed, fix_goal=False,
                          fix_object=False)
    env.action_space.seed(int(seed))
    seen = []
    try:
        for e in range(episodes):
            obs, _ = env.reset(seed=int(seed) + e)
            seen.append(obs)
            done = False
            while not done:
                obs, _, terminated, truncated, _ = env.step(env.action_space.sample())
                seen.append(obs)
                done = terminated or truncated
    finally:
        env.close()
    x = torch.as_tensor(np.stack(seen), dtype=torch.float64)
    if quantile > 0:
        return x.quantile(quantile, 0), x.quantile(1 - quantile, 0)
    return x.min(0).values, x.max(0).values
