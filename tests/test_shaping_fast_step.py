"""SubgoalShaping's fast step (lookup tables, the compiled kernel) equals its general rule bit for bit."""
from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from srs_torchrl.jit import numba_available
from srs_torchrl.shaping import (
    BoxAchiever,
    CounterPotential,
    ExactAchiever,
    NaivePotential,
    RadiusAchiever,
    SubgoalSeries,
    SubgoalShaping,
)
from srs_torchrl.shaping.achievers import Achiever
from srs_torchrl.shaping.potentials import NaiveEntryBonus, NaiveTransitionPotential
from srs_torchrl.shaping.transform import _has_cycle

N = 6


def _series(kind: str, per_env: bool):
    if kind == "ordered":
        rows = [[[0.0, 1.0], [2.0, 0.0], [1.0, 1.0]], [[2.0, 2.0], [0.0, 1.0]]] if per_env else [[[0.0, 1.0], [2.0, 0.0], [1.0, 1.0]]]
        s = SubgoalSeries.ordered(rows)
        return s.repeat(N // s.num_series) if per_env else s
    if kind == "branching":
        return SubgoalSeries.branching([[0.0, 1.0], [2.0, 0.0], [1.0, 1.0]], edges=[(0, 2), (1, 2)])
    return SubgoalSeries.partial_order([[0.0, 1.0], [2.0, 0.0], [1.0, 1.0]], edges=[(0, 2), (1, 2)])


def _achiever(kind: str):
    if kind == "exact":
        return ExactAchiever(indices=[1, 2])
    if kind == "box":
        return BoxAchiever([0.5, 0.25], indices=[1, 2])
    return RadiusAchiever(0.6, indices=[1, 2])


def _run(t: SubgoalShaping, general: bool, obs_seq, term_seq, reward_seq):
    node = torch.zeros(N, 1, dtype=torch.long)
    count, phi = node.clone(), torch.zeros(N, 1)
    out = []
    for obs, term, rew in zip(obs_seq, term_seq, reward_seq):
        root = TensorDict({"subgoal_node": node, "subgoal_count": count, "subgoal_potential": phi}, [N])
        nxt = TensorDict({"observation": obs, "terminated": term, "done": term, "reward": rew}, [N])
        nxt = (t._step_general if general else t._step)(root, nxt)
        out.append(nxt)
        node, count, phi = nxt["subgoal_node"], nxt["subgoal_count"], nxt["subgoal_potential"]
    return out


def _inputs(obs_dtype, steps=60, seed=0):
    g = torch.Generator().manual_seed(seed)
    obs = torch.randint(0, 3, (steps, N, 4), generator=g).to(obs_dtype)
    if obs_dtype.is_floating_point:
        noisy = torch.rand(steps, N, 4, generator=g) < 0.5  # the others exact (the exact achiever's hits)
        obs = obs + torch.where(noisy, torch.rand(steps, N, 4, generator=g) - 0.5, 0.0).to(obs_dtype) * 0.8
    term = torch.rand(steps, N, 1, generator=g) < 0.1
    reward = torch.randn(steps, N, 1, generator=g)
    return obs, term, reward


@pytest.mark.parametrize("series", ["ordered", "ordered_per_env", "branching", "partial"])
@pytest.mark.parametrize("achiever", ["exact", "box", "radius"])
@pytest.mark.parametrize("potential", ["counter", "naive", "transition"])
@pytest.mark.parametrize("terminal", ["zero", "authors"])
@pytest.mark.parametrize("obs_dtype", [torch.float32, torch.uint8])
def test_fast_step_equals_general_rule(series, achiever, potential, terminal, obs_dtype):
    s = _series(series.removesuffix("_per_env"), series.endswith("_per_env"))
    pot = {"counter": CounterPotential(0.37), "naive": NaivePotential(0.7),
           "transition": NaiveTransitionPotential(0.3)}[potential]
    t = SubgoalShaping(s, achiever=_achiever(achiever), potential=pot, gamma=0.97, terminal_potential=terminal)
    table = t._step_table(N)
    assert table is not None  # every case here takes the fast path
    assert (table["kernel"] is not None) == (numba_available() and achiever != "radius")
    obs, term, reward = _inputs(obs_dtype)
    fast, slow = _run(t, False, obs, term, reward), _run(t, True, obs, term, reward)
    hits = 0
    for a, b in zip(fast, slow):
        assert set(a.keys()) == set(b.keys())
        for key in b.keys():
            assert a[key].dtype == b[key].dtype and a[key].shape == b[key].shape, key
            assert torch.equal(a[key], b[key]), key
        hits += int(b["subgoal_count"].sum())
    assert hits > 0  # the trajectories do achieve subgoals


def test_torch_table_path_equals_general_rule(monkeypatch):
    """The table path without the kernel (no numba, or an achiever the kernel lacks)."""
    t = SubgoalShaping(_series("ordered", True), achiever=BoxAchiever([0.5, 0.25], indices=[1, 2]),
                       potential=CounterPotential(0.5), gamma=0.9)
    monkeypatch.setattr(SubgoalShaping, "_kernel_inputs", lambda self, table, rows, valid, n: None)
    assert t._step_table(N)["kernel"] is None
    obs, term, reward = _inputs(torch.float32, seed=3)
    for a, b in zip(_run(t, False, obs, term, reward), _run(t, True, obs, term, reward)):
        for key in b.keys():
            assert torch.equal(a[key], b[key]), key


def test_general_rule_where_no_table():
    """A cyclic series, a learned-like (non-stationary) or non-potential bonus take the general rule."""
    cyc = SubgoalSeries.ordered([[[0.0, 1.0], [2.0, 0.0]]])
    cyc.successors[0, 2, 1] = True  # after subgoal 2, subgoal 1 may count again
    assert _has_cycle(cyc.successors) and not _has_cycle(SubgoalSeries.ordered([[1, 2, 3]]).successors)
    t = SubgoalShaping(cyc, achiever=ExactAchiever(indices=[1, 2]), potential=CounterPotential(1.0))
    assert t._step_table(N) is None
    t = SubgoalShaping(_series("ordered", False), achiever=ExactAchiever(indices=[1, 2]),
                       potential=NaiveEntryBonus(0.5))
    assert t._step_table(N) is None


def test_table_rebuilt_when_eta_changes():
    t = SubgoalShaping(_series("ordered", False), achiever=ExactAchiever(indices=[1, 2]),
                       potential=CounterPotential(0.5), gamma=0.9)
    first = t._step_table(N)
    assert t._step_table(N) is first
    t.potential.eta = 0.25
    assert t._step_table(N) is not first
    obs, term, reward = _inputs(torch.float32, seed=5)
    for a, b in zip(_run(t, False, obs, term, reward), _run(t, True, obs, term, reward)):
        for key in b.keys():
            assert torch.equal(a[key], b[key]), key


@pytest.mark.parametrize("indices", [[0], [1, 2, 3], [-1], [-3, -2], [0, 2], [3, 1], [-1, 0], [2, 2]])
def test_achiever_select_equals_list_indexing(indices):
    x = torch.randn(5, 4)
    a = Achiever(indices)
    assert torch.equal(a.select(x), x[..., indices])
    assert torch.equal(a.select(x), x[..., indices])  # cached
    a.indices = [0]
    assert torch.equal(a.select(x), x[..., [0]])  # a new list: the cache follows it


@pytest.mark.parametrize("kernel", [True, False])
def test_state_outside_the_tables_takes_the_general_rule(kernel, monkeypatch):
    """A count past K (a state the bookkeeping never makes) is stepped by the general rule."""
    if not kernel:
        monkeypatch.setattr(SubgoalShaping, "_kernel_inputs", lambda self, table, rows, valid, n: None)
    t = SubgoalShaping(_series("ordered", False), achiever=ExactAchiever(indices=[1, 2]),
                       potential=CounterPotential(0.5), gamma=0.9)
    node = torch.zeros(N, 1, dtype=torch.long)
    count = torch.full((N, 1), 7)
    root = TensorDict({"subgoal_node": node, "subgoal_count": count, "subgoal_potential": torch.zeros(N, 1)}, [N])
    obs = torch.zeros(N, 4)
    obs[:, 2] = 1.0  # subgoal 1 (0, 1)
    nxt = TensorDict({"observation": obs, "terminated": torch.zeros(N, 1, dtype=torch.bool),
                      "reward": torch.zeros(N, 1)}, [N])
    out = t._step(root, nxt.clone())
    ref = t._step_general(root, nxt.clone())
    for key in ref.keys():
        assert torch.equal(out[key], ref[key]), key
    assert out["subgoal_count"].tolist() == [[8]] * N


def test_table_follows_new_buffers_and_copies():
    """A buffer replaced (``.to``, ``load_state_dict`` of new tensors) or a deep copy: the table is built again."""
    import copy

    t = SubgoalShaping(_series("ordered", False), achiever=BoxAchiever([0.5, 0.25], indices=[1, 2]),
                       potential=CounterPotential(0.5), gamma=0.9)
    first = t._step_table(N)
    t.successors = t.successors.clone()
    assert t._step_table(N) is not first
    c = copy.deepcopy(t)
    obs, term, reward = _inputs(torch.float32, seed=7)
    for a, b in zip(_run(c, False, obs, term, reward), _run(t, True, obs, term, reward)):
        for key in b.keys():
            assert torch.equal(a[key], b[key]), key


@pytest.mark.parametrize("change", ["copy_successors", "copy_centres", "half_widths", "half_widths_copy",
                                    "indices_edit", "double", "load_state_dict", "register_buffer", "batch"])
def test_table_cache_follows_every_change(change):
    """The cached table (checked per step by version counters and the few attributes that can change
    without this module's ``__setattr__``) is built again after each kind of change, and the step
    after it still equals the general rule."""
    t = SubgoalShaping(_series("ordered", False), achiever=BoxAchiever([0.5, 0.25], indices=[1, 2]),
                       potential=CounterPotential(0.5), gamma=0.9)
    n = N
    first = t._step_table(n)
    assert first is not None and t._step_table(n) is first
    if change == "copy_successors":
        t.successors.copy_(t.successors)  # same values, a new version: rebuilt (the values may differ)
    elif change == "copy_centres":
        t.centres[0, 0, 0] = 2.0  # subgoal 0 moves: the kernel's centres must follow
    elif change == "half_widths":
        t.achiever.half_widths = torch.tensor([1.5, 0.25])
    elif change == "half_widths_copy":
        t.achiever.half_widths.mul_(3.0)
    elif change == "indices_edit":
        t.achiever.indices[0] = 0  # a list edited in place
    elif change == "double":
        t.double()
    elif change == "load_state_dict":
        t.load_state_dict({k: v.clone() for k, v in t.state_dict().items()}, assign=True)
    elif change == "register_buffer":
        t.register_buffer("valid", t.valid.clone())
    elif change == "batch":
        n = 1
    assert t._step_table(n) is not first
    if n != N:
        return
    obs, term, reward = _inputs(torch.float32, seed=11)
    for a, b in zip(_run(t, False, obs, term, reward), _run(t, True, obs, term, reward)):
        for key in b.keys():
            assert torch.equal(a[key], b[key]), (change, key)
