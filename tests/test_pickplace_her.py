"""Hindsight experience replay in the pick-and-place trainer: what relabelling changes and keeps.

A relabelled transition has a new desired goal (an achieved goal of its own episode), its env
reward is the env's own ``compute_reward`` on that goal, and its shaping term is the one stored
with it (a stationary potential) or recomputed from its stored abstract states (the learned one).
Both samplers (``agent.her_sampler=index``, the default, and ``torchrl``) are held to this; the
index sampler against ``HERReplayBuffer`` itself: ``tests/test_her_sampler.py``.
"""
from __future__ import annotations

import pytest
import torch

pytest.importorskip("gymnasium_robotics")

from test_pickplace_training import collect, make  # noqa: E402

from srs_torchrl.envs.fetch import FetchRewardFn  # noqa: E402
from srs_torchrl.training.domains.fetch.build import build_fetch_experiment  # noqa: E402
from srs_torchrl.training.hindsight import HindsightReplay  # noqa: E402
from srs_torchrl.training.offpolicy import OffPolicyTrainer  # noqa: E402
from srs_torchrl.training.replay import is_hindsight  # noqa: E402

HER = ["env.goal=multi", "agent.her=future", "agent.replay_k=4"]
SAMPLERS = ["index", "torchrl"]


def stored_at(x, r, index):
    """Run ``r``'s stored transitions at ``index`` (either sampler's storage)."""
    if isinstance(x.buffer, HindsightReplay):
        return x.buffer.buffers[r].storage[index]
    return x.buffer.storage[index][:, r]


def sources(x, batch):
    """The stored transitions a ``[R, B]`` HER batch was drawn from (by its ``index``)."""
    return torch.stack([stored_at(x, r, batch["index"][r]) for r in range(x.runs)], 0)


def relabelled(batch, stored):
    return (batch["desired_goal"] != stored["desired_goal"]).any(-1)


@pytest.mark.parametrize("sampler", SAMPLERS)
@pytest.mark.parametrize("strategy", ["future", "final", "episode"])
def test_relabelled_reward_is_compute_reward_and_the_shaping_term_is_kept(strategy, sampler):
    cfg = make(["shaping=hsrs", "shaping.potential=counter", "shaping.eta=0.5", "env.subgoal_margin=0.25", *HER,
                f"agent.her={strategy}", f"agent.her_sampler={sampler}"])
    x = build_fetch_experiment(cfg)
    try:
        assert is_hindsight(x.buffer) and x.obs_keys == ("observation", "desired_goal")
        assert isinstance(x.buffer, HindsightReplay) == (sampler == "torchrl")
        trainer = OffPolicyTrainer(x, epochs=1, cycles=1, rollouts_per_cycle=1, batches=0, test_rollouts=0)
        raw = collect(trainer, batches=2)
        assert torch.cat([d["next", "subgoal_count"] for d in raw], 1).max() >= 1  # some shaping to keep
        reward_fn = FetchRewardFn(cfg.env.gym_id)
        gamma, eta = cfg.agent.gamma, cfg.shaping.eta
        n_relabelled = 0
        for _ in range(3):
            batch = trainer.sample()
            stored = sources(x, batch)
            moved = relabelled(batch, stored)
            n_relabelled += int(moved.sum())
            # the first int(0.8 * B) of every run's batch are relabelled (some keep their goal by chance)
            assert int(moved[:, int(0.8 * batch.shape[1]):].sum()) == 0
            # the env reward: compute_reward on (next achieved goal, the goal now in the batch)
            torch.testing.assert_close(batch["next", "env_reward"], reward_fn(batch))
            # the shaping term: the stored one, unchanged, and the reward is env reward + it
            stored_shaping = stored["next", "reward"] - stored["next", "env_reward"]
            torch.testing.assert_close(batch["next", "shaping"], stored_shaping)
            torch.testing.assert_close(batch["next", "reward"], batch["next", "env_reward"] + batch["next", "shaping"])
            c, c2 = batch["subgoal_count"].float(), batch["next", "subgoal_count"].float()
            torch.testing.assert_close(batch["next", "shaping"], gamma * eta * c2 - eta * c)
            # a transition that keeps its goal keeps its reward
            keep = ~moved
            assert torch.equal(batch["next", "reward"][keep], stored["next", "reward"][keep])
            # what relabelling does not touch is the stored transition's
            for key in ("observation", "action", ("next", "observation"), ("next", "achieved_goal"), "subgoal_count"):
                assert torch.equal(batch[key], stored[key]), key
            # the networks see [observation, desired goal] (the relabelled one)
            assert batch["observation_norm"].shape[-1] == 25 + 3
        assert n_relabelled > 0
        if strategy == "final":  # the goal is the episode's last achieved goal
            ends = (batch["index"] // 50) * 50 + 49
            last = torch.stack([stored_at(x, r, ends[r])["next", "achieved_goal"] for r in range(x.runs)])
            m = relabelled(batch, sources(x, batch))
            assert torch.equal(batch["desired_goal"][m], last[m])
    finally:
        x.env.close()


@pytest.mark.parametrize("sampler", SAMPLERS)
def test_future_goals_come_from_the_same_episode_at_a_later_step(sampler):
    cfg = make(["shaping=none", *HER, f"agent.her_sampler={sampler}"])
    x = build_fetch_experiment(cfg)
    try:
        trainer = OffPolicyTrainer(x, epochs=1, cycles=1, rollouts_per_cycle=1, batches=0, test_rollouts=0)
        collect(trainer, batches=2)
        batch = trainer.sample()
        stored = sources(x, batch)
        moved = relabelled(batch, stored)
        for r in range(x.runs):
            for i in moved[r].nonzero().flatten().tolist():
                idx = int(batch["index"][r, i])
                episode = torch.arange((idx // 50) * 50, (idx // 50) * 50 + 50)
                later = stored_at(x, r, episode[episode >= idx])["next", "achieved_goal"]  # ag_{t+1} .. ag_T
                assert (later == batch["desired_goal"][r, i]).all(-1).any()
        assert int(moved.sum()) > 0
        torch.testing.assert_close(batch["next", "reward"], batch["next", "env_reward"])  # unshaped: r = r_env
    finally:
        x.env.close()


@pytest.mark.parametrize("sampler", SAMPLERS)
def test_learned_potential_is_recomputed_from_the_stored_abstract_states_under_her(sampler):
    cfg = make(["shaping=hsrs", "env.subgoal_margin=0.25", *HER, f"agent.her_sampler={sampler}"])
    x = build_fetch_experiment(cfg)
    try:
        trainer = OffPolicyTrainer(x, epochs=1, cycles=1, rollouts_per_cycle=1, batches=0, test_rollouts=0)
        assert trainer.recompute
        collect(trainer, batches=1)
        values = torch.tensor([[-3.0, -2.0, -1.0], [-30.0, -20.0, -10.0]])
        x.shaping.potential.values.copy_(values)
        batch = trainer.sample()
        assert int(relabelled(batch, sources(x, batch)).sum()) > 0
        torch.testing.assert_close(batch["next", "env_reward"], FetchRewardFn(cfg.env.gym_id)(batch))
        z, z2 = batch["subgoal_node"].squeeze(-1), batch["next", "subgoal_node"].squeeze(-1)
        rows = torch.arange(x.runs).unsqueeze(-1)
        expected = batch["next", "env_reward"].squeeze(-1) + cfg.agent.gamma * values[rows, z2] - values[rows, z]
        torch.testing.assert_close(batch["next", "reward"].squeeze(-1), expected)
    finally:
        x.env.close()


@pytest.mark.parametrize("norm_goals", ["relabelled", "stored"])
def test_the_normaliser_sees_relabelled_goals_as_in_baselines(norm_goals, monkeypatch):
    """``agent.norm_goals=relabelled``: after storing a batch of episodes the normaliser is updated
    with as many transitions drawn from them with hindsight goals (Baselines' ``store_episode``);
    ``stored``: with the batch's own observations and desired goals."""
    import srs_torchrl.training.replay as replay

    fed, real = [], replay.relabelled_inputs
    monkeypatch.setattr(replay, "relabelled_inputs", lambda *a, **k: fed.append(real(*a, **k)) or fed[-1])
    x = build_fetch_experiment(make(["shaping=none", *HER, f"agent.norm_goals={norm_goals}"]))
    try:
        assert x.norm_goals == norm_goals
        trainer = OffPolicyTrainer(x, epochs=1, cycles=1, rollouts_per_cycle=1, batches=0, test_rollouts=0)
        raw = collect(trainer, batches=2)
        n = x.workers * x.max_steps  # transitions per run and batch
        assert x.normalizer.count.flatten().tolist() == [2.0 * n] * x.runs
        goals = torch.cat([d["desired_goal"].reshape(x.runs, -1, 3) for d in raw], 1).double()  # run-major
        goal_sums = x.normalizer.sum[:, 0, -3:]
        if norm_goals == "stored":
            assert not fed
            torch.testing.assert_close(goal_sums, goals.sum(1))
            return
        assert len(fed) == 2 and fed[0].shape == (x.runs, n, 28)
        torch.testing.assert_close(x.normalizer.sum[:, 0], torch.cat(fed, 1).double().sum(1))
        assert not torch.allclose(goal_sums, goals.sum(1))
        achieved = {tuple(g.tolist()) for d in raw for g in d["next", "achieved_goal"].reshape(-1, 3)}
        relabelled = torch.cat([f[:, :int(0.8 * n), -3:] for f in fed], 1).reshape(-1, 3)
        assert all(tuple(g.tolist()) in achieved for g in relabelled)  # the first 80%: achieved goals
    finally:
        x.env.close()


def test_the_multi_goal_env_without_her_keeps_goals_and_rewards():
    """DDPG without HER on the multi-goal task (the issue's comparison): the goal is stored and
    observed, nothing is relabelled."""
    cfg = make(["shaping=hsrs", "shaping.potential=counter", "env.goal=multi", "agent.her=none"])
    x = build_fetch_experiment(cfg)
    try:
        assert not is_hindsight(x.buffer) and x.obs_keys == ("observation", "desired_goal")
        trainer = OffPolicyTrainer(x, epochs=1, cycles=1, rollouts_per_cycle=1, batches=1, test_rollouts=0)
        raw = collect(trainer, batches=1)
        batch = trainer.sample()
        assert batch["observation_norm"].shape[-1] == 28 and "desired_goal" in batch.keys()
        goals = {tuple(g.tolist()) for g in raw[0]["desired_goal"].reshape(-1, 3)}
        assert {tuple(g.tolist()) for g in batch["desired_goal"].reshape(-1, 3)} <= goals  # the episodes' own goals
        trainer._learn()
    finally:
        x.env.close()


def test_her_needs_the_multi_goal_env():
    with pytest.raises(ValueError, match="env.goal=multi"):
        build_fetch_experiment(make(["shaping=none", "env.goal=single", "agent.her=future"]))


def test_goal_conditioned_env_keeps_the_three_entries_and_reseeds_goals():
    cfg = make(["shaping=none", *HER])
    x = build_fetch_experiment(cfg)
    try:
        keys = set(x.env.observation_spec.keys())
        assert {"observation", "achieved_goal", "desired_goal"} <= keys
        trainer = OffPolicyTrainer(x, epochs=1, cycles=1, rollouts_per_cycle=1, batches=0, test_rollouts=0)
        goals = []
        for counter in (0, 1, 0):
            trainer._reseed(counter)
            goals.append(x.env.reset()["desired_goal"].clone())
        assert torch.equal(goals[0], goals[2]) and not torch.equal(goals[0], goals[1])
        assert not torch.equal(goals[0][0], goals[0][1])  # every worker its own goal
    finally:
        x.env.close()


class _Enough(Exception):
    pass


@pytest.mark.parametrize("her", ["future", "none"])
def test_nothing_grows_per_cycle_once_the_replay_buffer_is_full(her):
    """Structure, not timing (the RSS is measured in benchmarks/memory_growth.py): once the replay
    buffer is full, the cycles leave no Python objects or tensors behind; only the epoch log grows,
    by one row per run and epoch."""
    import gc

    overrides = ["shaping=hsrs", "env.workers=1", "agent.buffer_size=100", "agent.batch_size=16"]
    overrides += HER if her != "none" else ["env.goal=single", "agent.her=none"]
    x = build_fetch_experiment(make(overrides))
    counts = []
    try:
        trainer = OffPolicyTrainer(x, epochs=50, cycles=2, rollouts_per_cycle=1, batches=2, test_rollouts=1)
        learn = trainer._learn

        def counted():
            out = learn()
            if len(x.buffer) == 100:  # full (2 runs x 1 worker: 50 transitions per run and cycle)
                gc.collect()
                objs = gc.get_objects()
                counts.append((sum(isinstance(o, torch.Tensor) for o in objs), len(objs) - len(trainer.epoch_log.rows)))
            if len(counts) == 10:
                raise _Enough
            return out

        trainer._learn = counted
        with pytest.raises(_Enough):
            trainer.run()
    finally:
        x.env.close()
    for position in (0, 1):  # the same cycle of each epoch (the epoch's sums live from its first cycle to its end)
        tensors, objects = zip(*counts[2 + position::2])
        assert len(set(tensors)) == 1, tensors
        assert max(objects) - min(objects) <= 20, objects  # nothing per step (a cycle is 50 steps of each env)


def test_her_buffer_samples_after_it_wraps_around():
    """torchrl 0.14.1's HERReplayBuffer raises at the first sample after a full storage is extended
    (its cache key compares cursor tensors); HindsightReplay keeps it working, goals within episodes."""
    from tensordict import TensorDict

    def episode(k):  # one 4-step episode per run whose achieved goals are all k
        done = torch.tensor([False, False, False, True]).reshape(4, 1, 1).expand(4, 2, 1)
        return TensorDict({"desired_goal": torch.full((4, 2, 3), -1.0),
                           "next": {"achieved_goal": torch.full((4, 2, 3), float(k)),
                                    "env_reward": -torch.ones(4, 2, 1), "done": done,
                                    "terminated": torch.zeros(4, 2, 1, dtype=torch.bool)}}, [4, 2])

    rb = HindsightReplay(2, 8, 64, "future", 4, lambda td: torch.zeros_like(td["next", "env_reward"]), episode_steps=4)
    for k in range(7):  # 28 transitions into 8 slots per run
        rb.extend(episode(k))
        batch = rb.sample()
        goals = batch["desired_goal"][:, :51]  # the relabelled share: int(0.8 * 64)
        assert bool((goals == batch["next", "achieved_goal"][:, :51]).all())  # from its own episode
    assert len(rb) == 8 and rb.write_count == 28
