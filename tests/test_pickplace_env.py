"""The single-goal Fetch wrapper and its TorchRL envs (gymnasium-robotics FetchPickAndPlace-v4)."""
from __future__ import annotations

import numpy as np
import pytest
import torch

pytest.importorskip("gymnasium_robotics")

import gymnasium as gym  # noqa: E402
from torchrl.envs.utils import check_env_specs  # noqa: E402

from srs_torchrl.envs.fetch import (  # noqa: E402
    FETCH_OBSERVATION_FIELDS, SingleGoalFetch, fetch_task_seed, make_fetch_batch, make_fetch_env, observation_ranges,
)

OBJECT = slice(*FETCH_OBSERVATION_FIELDS["object_pos"])


def wrapped(task_seed: int, base: str = "FetchPickAndPlace-v4") -> SingleGoalFetch:
    return SingleGoalFetch(gym.make(base, max_episode_steps=50), task_seed=task_seed)


def test_goal_and_object_fixed_within_a_run_and_different_across_runs():
    env = wrapped(fetch_task_seed(0, 0))
    starts = [env.reset(seed=s)[0] for s in range(4)]  # the env's own generator differs every reset
    for obs in starts[1:]:
        np.testing.assert_array_equal(obs, starts[0])
    np.testing.assert_array_equal(env.unwrapped.goal, env.goal)
    other = wrapped(fetch_task_seed(0, 1))
    obs_other, _ = other.reset(seed=0)
    assert np.abs(obs_other[OBJECT] - starts[0][OBJECT]).max() > 1e-3
    assert np.abs(other.goal - env.goal).max() > 1e-3
    # the same (seed, run) gives the same task; the drawn object start obeys the env's own rule
    again = wrapped(fetch_task_seed(0, 0))
    np.testing.assert_array_equal(again.reset(seed=9)[0], starts[0])
    u = env.unwrapped
    assert np.linalg.norm(env.object_xy - u.initial_gripper_xpos[:2]) >= 0.1
    assert np.abs(env.object_xy - u.initial_gripper_xpos[:2]).max() <= u.obj_range
    assert abs(env.goal[2] - u.height_offset) <= 0.45 + 1e-9


def test_observation_reward_and_success_flags():
    env = wrapped(3)
    obs, info = env.reset(seed=0)
    assert obs.shape == (25,) and obs.dtype == np.float32 and env.observation_space.dtype == np.float32
    assert info["is_success"].dtype == bool and not info["is_success"][0]
    _, reward, terminated, truncated, info = env.step(np.zeros(4, dtype=np.float32))
    assert reward == -1.0 and not terminated and not truncated and not info["is_success"][0]
    # Put the goal where the object rests: the next step succeeds, with reward 0 (and never terminates).
    env.goal = obs[OBJECT].astype(np.float64).copy()
    env.reset(seed=1)
    _, reward, terminated, _, info = env.step(np.zeros(4, dtype=np.float32))
    assert info["is_success"][0] and reward == 0.0 and not terminated


def test_torchrl_env_truncates_at_50_steps_and_keeps_the_success_flag():
    env = make_fetch_env("FetchPickAndPlace-v4", task_seed=5)
    check_env_specs(env)
    td = env.rollout(60, break_when_any_done=False)
    nxt = td["next"]
    assert nxt["observation"].dtype == torch.float32 and nxt["observation"].shape == (60, 25)
    assert nxt["truncated"].flatten().nonzero().flatten().tolist() == [49]
    assert not nxt["terminated"].any()
    assert nxt["is_success"].dtype == torch.bool and nxt["is_success"].shape == (60, 1)
    assert torch.equal(nxt["reward"], nxt["is_success"].float() - 1.0)
    torch.testing.assert_close(td["observation"][50], td["observation"][0])  # same start after the reset


def test_batch_is_run_major_and_workers_share_their_run_task():
    env = make_fetch_batch("FetchPickAndPlace-v4", [fetch_task_seed(1, 0), fetch_task_seed(1, 1)], workers=2,
                           parallel=False, seed=1)
    obs = env.reset()["observation"]
    assert obs.shape == (4, 25)
    torch.testing.assert_close(obs[0], obs[1])
    torch.testing.assert_close(obs[2], obs[3])
    assert (obs[0, OBJECT] - obs[2, OBJECT]).abs().max() > 1e-3
    env.close()


def test_parallel_env_workers():
    # fork: the workers start in a second instead of importing everything again (spawn, the default)
    env = make_fetch_batch("FetchPickAndPlace-v4", [fetch_task_seed(2, 0)], workers=2, parallel=True, seed=2,
                           mp_start_method="fork")
    try:
        td = env.rollout(3)
        assert td.batch_size == (2, 3) and td["next", "is_success"].shape == (2, 3, 1)
        torch.testing.assert_close(td["observation"][0, 0], td["observation"][1, 0])
    finally:
        env.close()


def test_observation_ranges_cover_the_random_episodes():
    low, high = observation_ranges("FetchPickAndPlace-v4", episodes=2, seed=0)
    low2, high2 = observation_ranges("FetchPickAndPlace-v4", episodes=2, seed=0)
    assert torch.equal(low, low2) and torch.equal(high, high2)  # seeded
    gripper = slice(*FETCH_OBSERVATION_FIELDS["gripper_state"])
    assert (low[gripper] >= -0.01).all() and (high[gripper] <= 0.06).all()


def test_fetch_reach_is_single_goal_too():
    env = wrapped(4, "FetchReach-v4")
    obs, _ = env.reset(seed=0)
    assert obs.shape == (10,) and env.object_xy is None
    np.testing.assert_array_equal(env.reset(seed=3)[0], obs)
