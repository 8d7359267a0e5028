"""FetchBatchEnv against TorchRL's SerialEnv of GymEnv copies: the same specs, and the same
tensordicts, bit for bit, through a collector (reset at each batch, reseeded between batches) and a
rollout that runs past the time limit (partial resets through ``step_and_maybe_reset``)."""
import functools

import pytest

pytest.importorskip("gymnasium_robotics")

import torch  # noqa: E402
from torchrl.collectors import Collector  # noqa: E402
from torchrl.envs import Compose, RewardSum, SerialEnv, StepCounter, TransformedEnv  # noqa: E402

from srs_torchrl.envs.fetch import fetch_task_seed, make_fetch_batch, make_fetch_env  # noqa: E402
from srs_torchrl.envs.fetch_batch import FetchBatchEnv  # noqa: E402


def _serial(base_id, seeds, goal):
    fn = functools.partial(make_fetch_env, base_id, max_steps=50, goal=goal)
    return SerialEnv(len(seeds), [fn] * len(seeds), create_env_kwargs=[{"task_seed": s} for s in seeds])


def _random_policy(td):
    return td.set("action", torch.rand(*td.batch_size, 4) * 2 - 1)


def _trajectories(env, seed):
    """Two collector batches (reseeded between them, as the trainer does) and a 60-step rollout."""
    first_seed_after = env.set_seed(seed)
    torch.manual_seed(0)
    env = TransformedEnv(env, Compose(StepCounter(50), RewardSum()))
    collector = Collector(env, _random_policy, frames_per_batch=env.batch_size.numel() * 50, total_frames=-1,
                          reset_at_each_iter=True)
    try:
        batches = iter(collector)
        a = next(batches)
        env.set_seed(seed + 1)
        b = next(batches)
        c = env.rollout(60, _random_policy, auto_reset=True, break_when_any_done=False)
    finally:
        collector.shutdown(close_env=False)  # as the trainer: SerialEnv would start afresh after a close
    return first_seed_after, (a, b, c)


@pytest.mark.parametrize("base_id, goal", [("FetchPush-v4", "multi"), ("FetchPickAndPlace-v4", "single")])
def test_fetch_batch_env_gives_what_serial_env_gives(base_id, goal):
    seeds = [fetch_task_seed(3, r) for r in range(2) for _ in range(2)]  # 2 runs x 2 workers
    old, new = _serial(base_id, seeds, goal), FetchBatchEnv(base_id, seeds, 50, goal=goal)
    for name in ("full_observation_spec", "full_action_spec", "full_reward_spec", "full_done_spec"):
        assert getattr(old, name) == getattr(new, name), name
    seed_old, out_old = _trajectories(old, 7)
    seed_new, out_new = _trajectories(new, 7)
    assert seed_old == seed_new  # the same seed chain
    for x, y in zip(out_old, out_new):
        assert set(x.keys(True, True)) == set(y.keys(True, True))
        for key in x.keys(True, True):
            assert torch.equal(x[key], y[key]), key
    c = out_new[2]
    assert c["next", "truncated"][:, 49].all() and not c["next", "truncated"][:, 50:].any()
    if goal == "multi":  # a new goal after the time limit's reset, as the serial env draws it
        assert not torch.equal(c["desired_goal"][:, 0], c["desired_goal"][:, 50])
    old.close()
    new.close()


def test_partial_reset_resets_only_the_named_copies():
    env = FetchBatchEnv("FetchPush-v4", [0, 0, 0], goal="multi")
    env.set_seed(0)
    td = env.reset()
    moved = env.step(td.set("action", torch.ones(3, 4)))["next"]
    again = env.reset(moved.clone().set("_reset", torch.tensor([[False], [True], [False]])))
    assert torch.equal(again["observation"][[0, 2]], moved["observation"][[0, 2]])  # left alone
    assert not torch.equal(again["observation"][1], moved["observation"][1])
    assert not again["done"].any()
    env.close()


def test_make_fetch_batch_builds_it_in_process_and_checks_its_arguments():
    env = make_fetch_batch("FetchPush-v4", [0], workers=3, parallel=False, goal="multi")
    assert isinstance(env, FetchBatchEnv) and env.batch_size == (3,)
    env.close()
    with pytest.raises(RuntimeError, match="was closed"):
        env.rollout(2)
    with pytest.raises(ValueError, match="expected multi or single"):
        FetchBatchEnv("FetchPush-v4", [0], goal="both")
    with pytest.raises(ValueError, match="at least one"):
        FetchBatchEnv("FetchPush-v4", [])
    with pytest.raises(ValueError, match="not a registered gymnasium env"):
        FetchBatchEnv("FetchPsh-v4", [0])
