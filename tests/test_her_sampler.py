"""The index hindsight sampler against torchrl's ``HERReplayBuffer`` (``HindsightReplay``).

Small buffers whose achieved goals encode their own slot (``[slot, run, 0]``) and whose stored goal
is never an achieved one (``-1``): a batch then shows which transitions were relabelled and from
which slot each goal came. Checked: the same seed gives the same batches, entry for entry
(both draw run by run, in the same order); the distribution of the relabelled share and of the
(step, future offset) pairs matches the exact one (chi-square goodness of fit) and the two samplers
match each other (chi-square contingency) on draws of different seeds; the recomputed reward is the
reward function on the new goal; the buffer wraps around whole episodes.
"""
from __future__ import annotations

import pytest
import torch
from scipy import stats
from tensordict import TensorDict

from srs_torchrl.training.her_sampler import HindsightReplayBuffer, hindsight_indices, relabelled_inputs
from srs_torchrl.training.hindsight import HindsightReplay

T, EPISODES, RUNS, B, K = 5, 6, 3, 10, 4  # 30 slots per run; 8 of 10 relabelled (k = 4)


def reward_fn(td):
    """0 where the next achieved goal is within 0.5 of the goal (here: the same slot), else -1."""
    return -((td["next", "achieved_goal"] - td["desired_goal"]).norm(dim=-1, keepdim=True) > 0.5).float()


def episodes(n_episodes=EPISODES, runs=RUNS, first=0):
    n = n_episodes * T
    slot = torch.arange(first, first + n, dtype=torch.float32).reshape(n, 1, 1).expand(n, runs, 1)
    run = torch.arange(runs, dtype=torch.float32).reshape(1, runs, 1).expand(n, runs, 1)
    done = (torch.arange(n) % T == T - 1).reshape(n, 1, 1).expand(n, runs, 1).clone()
    return TensorDict({
        "desired_goal": torch.full((n, runs, 3), -1.0), "observation": torch.randn(n, runs, 4),
        "next": {"achieved_goal": torch.cat([slot, run, torch.zeros(n, runs, 1)], -1),
                 "env_reward": -torch.ones(n, runs, 1), "done": done, "shaping": torch.randn(n, runs, 1),
                 "terminated": torch.zeros(n, runs, 1, dtype=torch.bool)}}, [n, runs])


def buffers(strategy, size=EPISODES * T):
    new = HindsightReplayBuffer(reward_fn, RUNS, size, B, strategy, K, T)
    old = HindsightReplay(RUNS, size, B, strategy, K, reward_fn, episode_steps=T)
    return new, old


@pytest.mark.parametrize("strategy", ["future", "final", "episode"])
def test_the_same_seed_gives_herreplaybuffers_batches(strategy):
    new, old = buffers(strategy, size=4 * T)
    for k in range(3):  # 6 episodes into 4 episodes' slots: the second extend wraps around
        data = episodes(2, first=2 * T * k)
        new.extend(data)
        old.extend(data)
        for seed in range(5):
            torch.manual_seed(seed)
            a = new.sample()
            torch.manual_seed(seed)
            b = old.sample()
            assert set(a.keys(True, True)) == set(b.keys(True, True))
            for key in b.keys(True, True):
                assert torch.equal(a[key], b[key]), key
    assert len(new) == len(old) == 4 * T and new.write_count == old.write_count == 6 * T


def draws(buffer, n_batches, seed):
    """(t, offset) of every relabelled transition, and the relabelled share per position in a batch."""
    torch.manual_seed(seed)
    pairs, moved = [], torch.zeros(B)
    for _ in range(n_batches):
        batch = buffer.sample()
        relabelled = batch["desired_goal"][..., 0] >= 0
        moved += relabelled.float().sum(0)
        source = batch["desired_goal"][..., 0].long()
        assert torch.equal(batch["desired_goal"][..., 1][relabelled],  # from the row's own run
                           torch.arange(RUNS).unsqueeze(-1).expand(RUNS, B)[relabelled].float())
        idx = batch["index"][relabelled]
        pairs.append(torch.stack([idx % T, source[relabelled] - idx], -1))
    return torch.cat(pairs), moved / (n_batches * RUNS)


def expected_pairs(strategy):
    """The exact probability of each (t, offset): t uniform, the offset by the strategy."""
    p = {}
    for t in range(T):
        offsets = {"future": range(0, T - t), "final": [T - 1 - t], "episode": range(-t, T - t)}[strategy]
        for k in offsets:
            p[(t, k)] = 1 / T / len(offsets)
    return p


@pytest.mark.parametrize("strategy", ["future", "final", "episode"])
def test_relabelling_distribution_is_herreplaybuffers(strategy):
    new, old = buffers(strategy)
    data = episodes()
    new.extend(data)
    old.extend(data)
    n_batches = 400
    (pairs_new, share_new), (pairs_old, share_old) = draws(new, n_batches, 1), draws(old, n_batches, 2)
    n_her = int(B * (1 - 1 / (1 + K)))
    # the relabelled share: the first int(B * future_p) of every batch, both samplers
    assert share_new.tolist() == share_old.tolist() == [1.0] * n_her + [0.0] * (B - n_her)
    p = expected_pairs(strategy)
    cells = sorted(p)
    counts = {}
    for name, pairs in (("index", pairs_new), ("torchrl", pairs_old)):
        found = {tuple(x) for x in pairs.tolist()}
        assert found <= set(cells), (name, found - set(cells))  # never outside the episode, never earlier (future)
        counts[name] = [int(((pairs[:, 0] == t) & (pairs[:, 1] == k)).sum()) for t, k in cells]
        total = sum(counts[name])
        assert total == n_batches * RUNS * n_her
        if len(cells) > 1:
            fit = stats.chisquare(counts[name], [total * p[c] for c in cells])
            assert fit.pvalue > 1e-3, (name, fit)
    if len(cells) > 1:
        both = stats.chi2_contingency([counts["index"], counts["torchrl"]])
        assert both.pvalue > 1e-3, both


def test_transitions_are_uniform_over_the_stored_slots():
    new, _ = buffers("future")
    new.extend(episodes())
    torch.manual_seed(0)
    idx = torch.cat([new.sample()["index"].flatten() for _ in range(300)])
    counts = torch.bincount(idx, minlength=EPISODES * T)
    assert stats.chisquare(counts.tolist()).pvalue > 1e-3


def test_reward_is_recomputed_on_the_new_goal_and_the_rest_is_the_stored_transition():
    new, _ = buffers("future")
    data = episodes()
    new.extend(data)
    batch = new.sample()
    runs = torch.arange(RUNS).unsqueeze(-1)
    stored = data[batch["index"], runs]
    relabelled = batch["desired_goal"][..., 0] >= 0
    torch.testing.assert_close(batch["next", "env_reward"][relabelled], reward_fn(batch)[relabelled])
    assert bool((batch["next", "env_reward"][relabelled] == 0).any())  # some goals are the transition's own
    assert torch.equal(batch["next", "env_reward"][~relabelled], stored["next", "env_reward"][~relabelled])
    for key in ("observation", ("next", "achieved_goal"), ("next", "shaping"), ("next", "done")):
        assert torch.equal(batch[key], stored[key]), key  # the stored shaping term rides along untouched


def test_only_whole_episodes_are_stored():
    new, _ = buffers("future")
    with pytest.raises(ValueError, match="whole 5-step episodes"):
        new.extend(episodes()[:7])
    bad = episodes()
    bad["next", "done"][2] = True
    with pytest.raises(ValueError, match="whole 5-step episodes"):
        new.extend(bad)
    with pytest.raises(ValueError, match="3 runs"):
        new.extend(episodes(runs=2))
    with pytest.raises(ValueError, match="whole episodes"):
        hindsight_indices(7, 5, 1, 4, 0.8, "future")


def test_the_normalisers_sample_is_baselines_store_episode_sample():
    """``relabelled_inputs``: as many transitions as stored, drawn from them, the first
    ``int(N * future_p)`` with a future achieved goal of their own episode."""
    data = episodes()
    n = EPISODES * T
    torch.manual_seed(0)
    x = relabelled_inputs(data, T, 0.8, "future")
    assert x.shape == (RUNS, n, 4 + 3)
    n_her = int(n * 0.8)
    goals = x[..., 4:]
    assert bool((goals[:, :n_her, 0] >= 0).all()) and bool((goals[:, n_her:] == -1).all())
    assert torch.equal(goals[:, :n_her, 1], torch.arange(RUNS).unsqueeze(-1).expand(RUNS, n_her).float())
    # each observation is a stored one of its run, and a goal is a later achieved goal of its episode
    for r in range(RUNS):
        rows = [int((data["observation"][:, r] == o).all(-1).nonzero()) for o in x[r, :, :4]]
        rows = torch.tensor(rows)
        src = goals[r, :n_her, 0].long()
        assert bool(((src >= rows[:n_her]) & (src // T == rows[:n_her] // T)).all())
