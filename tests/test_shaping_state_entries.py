"""SubgoalShaping(state_entries="count"): only subgoal_count kept, every reward and count as with all three."""
from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs import StepCounter, TransformedEnv
from torchrl.envs.utils import check_env_specs

from srs_torchrl.envs import FourRoomsEnv
from srs_torchrl.shaping import (
    BoxAchiever,
    CounterPotential,
    ExactAchiever,
    LearnedPotential,
    NaivePotential,
    RadiusAchiever,
    SubgoalSeries,
    SubgoalShaping,
)
from srs_torchrl.shaping.potentials import NaiveTransitionPotential

N = 6
ROWS = [[[0.0, 1.0], [2.0, 0.0], [1.0, 1.0]], [[2.0, 2.0], [0.0, 1.0]]]  # two series, lengths 3 and 2 (padded)


def _achiever(kind):
    return {"exact": ExactAchiever(indices=[1, 2]), "box": BoxAchiever([0.5, 0.25], indices=[1, 2]),
            "radius": RadiusAchiever(0.6, indices=[1, 2])}[kind]


def _inputs(steps=80, seed=0):
    g = torch.Generator().manual_seed(seed)
    obs = torch.randint(0, 3, (steps, N, 4), generator=g).float()
    noisy = torch.rand(steps, N, 4, generator=g) < 0.5
    obs = obs + torch.where(noisy, torch.rand(steps, N, 4, generator=g) - 0.5, 0.0) * 0.8
    term = torch.rand(steps, N, 1, generator=g) < 0.1
    return obs, term, torch.randn(steps, N, 1, generator=g)


def _run(t: SubgoalShaping, step, obs_seq, term_seq, reward_seq):
    """Each step's output, the carried state fed back as an env's step_mdp does (only what ``t`` keeps)."""
    root = TensorDict({"subgoal_count": torch.zeros(N, 1, dtype=torch.long)}, [N])
    if t.state_entries == "full":
        root["subgoal_node"], root["subgoal_potential"] = torch.zeros(N, 1, dtype=torch.long), torch.zeros(N, 1)
    out = []
    for obs, term, rew in zip(obs_seq, term_seq, reward_seq):
        nxt = TensorDict({"observation": obs, "terminated": term, "done": term, "reward": rew}, [N])
        nxt = step(t)(root, nxt)
        out.append(nxt)
        root = nxt.select(*[k for k in nxt.keys() if k.startswith("subgoal_")])
    return out


@pytest.mark.parametrize("path", ["kernel", "torch_table", "general"])
@pytest.mark.parametrize("achiever", ["exact", "box", "radius"])
@pytest.mark.parametrize("terminal", ["zero", "authors"])
def test_count_state_gives_the_full_states_rewards_and_counts(path, achiever, terminal, monkeypatch):
    if path == "torch_table":
        monkeypatch.setattr(SubgoalShaping, "_kernel_inputs", lambda self, table, rows, valid, n: None)
    series = SubgoalSeries.ordered(ROWS).repeat(N // 2)
    make = lambda entries: SubgoalShaping(series, achiever=_achiever(achiever), potential=CounterPotential(0.37),  # noqa: E731
                                          gamma=0.97, terminal_potential=terminal, state_entries=entries)
    full, lean = make("full"), make("count")
    assert lean.state_entries == "count" and full.state_entries == "full"
    step = (lambda t: t._step_general) if path == "general" else (lambda t: t._step)
    if path != "general":
        table = lean._step_table(N)
        assert table is not None and (table["kernel"] is None) == (path == "torch_table" or achiever == "radius")
    obs, term, reward = _inputs(seed=len(achiever))
    hits = 0
    for a, b in zip(_run(full, step, obs, term, reward), _run(lean, step, obs, term, reward)):
        assert set(a.keys()) - set(b.keys()) == {"subgoal_node", "subgoal_potential"}
        for key in ("reward", "env_reward", "subgoal_count"):
            assert a[key].dtype == b[key].dtype and torch.equal(a[key], b[key]), key
        assert torch.equal(a["subgoal_node"], b["subgoal_count"])  # on an ordered series the node is the count
        hits += int(b["subgoal_count"].sum())
    assert hits > 0


def test_count_state_through_a_torchrl_env_with_partial_resets():
    """Four-rooms, 8 envs, random actions through their ends: the rollouts of both agree; the specs check."""
    series = SubgoalSeries.ordered([[25, 62], [51, 88]]).repeat(4)
    out = {}
    for entries in ("full", "count"):
        env = TransformedEnv(FourRoomsEnv(batch_size=[8]), StepCounter(max_steps=150))
        env.append_transform(SubgoalShaping(series, potential=CounterPotential(0.5), gamma=0.9,
                                            state_entries=entries))
        check_env_specs(env, seed=0)
        env.set_seed(1)
        torch.manual_seed(1)
        out[entries] = env.rollout(600, break_when_any_done=False)
    full, lean = out["full"], out["count"]
    assert "subgoal_node" not in lean["next"].keys() and "subgoal_potential" not in lean.keys()
    for key in (("next", "reward"), ("next", "env_reward"), ("next", "subgoal_count"), "subgoal_count"):
        assert torch.equal(full[key], lean[key]), key
    assert int(lean["next", "subgoal_count"].max()) == 2 and bool(lean["next", "done"].any())


@pytest.mark.parametrize("potential, series, why", [
    (NaivePotential(0.5), SubgoalSeries.ordered([[1, 2]]), "NaivePotential is not a function of the count"),
    (NaiveTransitionPotential(0.5), SubgoalSeries.ordered([[1, 2]]), "not a function of the count"),
    (LearnedPotential(0.5, 3, lr=0.1), SubgoalSeries.ordered([[1, 2]]), "LearnedPotential"),
    (CounterPotential(0.5), SubgoalSeries.branching([[1], [2], [3]], edges=[(0, 2), (1, 2)]), "not ordered"),
    (CounterPotential(0.5), SubgoalSeries.partial_order([[1], [2], [3]], edges=[(0, 2)]), "partial order"),
])
def test_count_state_refused_where_it_does_not_hold_and_auto_keeps_all(potential, series, why):
    with pytest.raises(ValueError, match=why):
        SubgoalShaping(series, potential=potential, state_entries="count")
    auto = SubgoalShaping(series, potential=potential, state_entries="auto")
    assert auto.state_entries == "full" and "subgoal_node" in auto.out_keys
    assert SubgoalShaping(SubgoalSeries.ordered([[1, 2]]), state_entries="auto").state_entries == "count"


def test_bad_state_entries_and_a_potential_replaced_later():
    with pytest.raises(ValueError, match="state_entries='all'"):
        SubgoalShaping(SubgoalSeries.ordered([[1, 2]]), state_entries="all")
    t = SubgoalShaping(SubgoalSeries.ordered([[1, 2]]), potential=CounterPotential(1.0), state_entries="count")
    t.potential = NaivePotential(1.0)  # the node and Phi it does not keep would be wrong: refused at the step
    root = TensorDict({"subgoal_count": torch.zeros(2, 1, dtype=torch.long)}, [2])
    nxt = TensorDict({"observation": torch.tensor([[1], [0]]), "terminated": torch.zeros(2, 1, dtype=torch.bool),
                      "reward": torch.zeros(2, 1)}, [2])
    with pytest.raises(RuntimeError, match="state_entries='full'"):
        t._step(root, nxt)
    with pytest.raises(RuntimeError, match="state_entries='full'"):
        t._step_general(root, nxt)
