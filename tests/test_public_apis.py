"""What the package relies on in its dependencies' public APIs, checked by name.

The single-goal Fetch wrapper and the replay-buffer checkpoints use no private attribute of
gymnasium, gymnasium-robotics, MuJoCo or torchrl; they rely instead on the behaviours below. A
dependency upgrade that changes one fails here first, with the behaviour in the test's name.
"""
from __future__ import annotations

import numpy as np
import pytest
import torch
from tensordict import TensorDict
from torchrl.data import LazyTensorStorage, ReplayBuffer

from srs_torchrl.training.buffer_checkpoint import BufferCheckpoint

OBJECT = slice(3, 6)  # object_pos in the pick-and-place observation


@pytest.fixture
def fetch():
    pytest.importorskip("gymnasium_robotics")
    import gymnasium as gym

    from srs_torchrl.envs.fetch import SingleGoalFetch

    def make(task_seed=3, base="FetchPickAndPlace-v4", **kw):
        return SingleGoalFetch(gym.make(base, max_episode_steps=50), task_seed=task_seed, **kw)

    return make


def test_a_seeded_fetch_reset_draws_the_same_task_every_time(fetch):
    import gymnasium as gym

    env = gym.make("FetchPickAndPlace-v4", max_episode_steps=50)
    u = env.unwrapped
    first, _ = env.reset(seed=11)
    goal = u.goal.copy()
    env.reset(seed=12)
    again, _ = env.reset(seed=11)
    np.testing.assert_array_equal(again["observation"], first["observation"])
    np.testing.assert_array_equal(u.goal, goal)
    # MuJoCo's named access reads the object's free joint: its (x, y) is the observed object's
    np.testing.assert_allclose(u.data.joint("object0:joint").qpos[:2], first["observation"][OBJECT][:2], atol=1e-9)


def test_the_wrapper_leaves_the_envs_own_generator_as_plain_resets_would(fetch):
    import gymnasium as gym

    env = fetch(task_seed=3)
    plain = gym.make("FetchPickAndPlace-v4", max_episode_steps=50)
    plain.reset(seed=3)  # what the wrapper's construction does
    for seed in (5, None, None):
        env.reset(seed=seed)
        plain.reset(seed=seed)
        assert env.unwrapped.np_random.bit_generator.state == plain.unwrapped.np_random.bit_generator.state
    # and the random goal of a plain reset is kept when only the object is fixed
    env = fetch(task_seed=3, fix_goal=False)
    plain.reset(seed=7)
    env.reset(seed=7)
    np.testing.assert_array_equal(env.unwrapped.goal, plain.unwrapped.goal)


def test_the_observation_entry_does_not_hold_the_goal(fetch):
    # fix_goal sets the goal after the reset and keeps the observation the reset returned
    fixed, free = fetch(task_seed=3), fetch(task_seed=3, fix_goal=False)
    a, _ = fixed.reset(seed=1)
    b, _ = free.reset(seed=1)
    np.testing.assert_array_equal(a, b)
    assert np.abs(fixed.unwrapped.goal - free.unwrapped.goal).max() > 1e-3


def test_compute_reward_is_the_success_rule_at_reset(fetch):
    env = fetch(task_seed=3)
    u = env.unwrapped
    assert u.reward_type == "sparse"
    assert float(u.compute_reward(env.goal, env.goal, {})) == 0.0
    assert float(u.compute_reward(env.goal + 2 * u.distance_threshold, env.goal, {})) == -1.0
    obs, info = env.reset(seed=0)
    assert not info["is_success"][0]
    env.goal = obs[OBJECT].astype(np.float64).copy()  # the object rests on the goal from the start
    _, info = env.reset(seed=1)
    assert info["is_success"][0]
    _, _, _, _, step_info = env.step(np.zeros(4, dtype=np.float32))
    assert step_info["is_success"][0]  # the env's own flag agrees


@pytest.mark.parametrize("added", [3, 10, 23])  # within, at and past a wrap of the 10 slots
def test_replay_buffer_refills_from_chunks_through_public_calls(tmp_path, added):
    rb = ReplayBuffer(storage=LazyTensorStorage(10), batch_size=4)
    ckpt = BufferCheckpoint(tmp_path, rb)
    manifest = None
    for start in range(0, added, 4):  # several chunks, one per checkpoint
        n = min(4, added - start)
        rb.extend(TensorDict({"x": torch.arange(start, start + n, dtype=torch.float32)}, [n]))
        manifest = ckpt.save()
        ckpt.prune()
    again = ReplayBuffer(storage=LazyTensorStorage(10), batch_size=4)
    BufferCheckpoint(tmp_path, again).load(manifest)
    assert len(again) == len(rb) == min(added, 10) and again.write_count == rb.write_count == added
    assert torch.equal(again.storage[: len(rb)]["x"], rb.storage[: len(rb)]["x"])
    # the writer's cursor came back too: the next writes land in the same slots
    more = TensorDict({"x": torch.arange(100.0, 106.0)}, [6])
    rb.extend(more)
    again.extend(more)
    assert torch.equal(again.storage[:10]["x"], rb.storage[:10]["x"])
