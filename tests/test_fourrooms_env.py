"""The four-rooms env against the recorded reference table and the paper's dynamics."""
from __future__ import annotations

import csv
from pathlib import Path

import pytest
import torch
from torchrl.envs import StepCounter, TransformedEnv, check_env_specs

from srs_torchrl.envs import FourRoomsEnv, parse_layout

DATA = Path(__file__).parent / "data"


def reference_table():
    with (DATA / "fourrooms_transitions.csv").open() as f:
        rows = list(csv.DictReader(f))
    cells = [(int(r["row"]), int(r["col"])) for r in rows]
    table = [[int(r[c]) for c in ("next_a0_down", "next_a1_right", "next_a2_up", "next_a3_left")] for r in rows]
    return cells, table


def test_next_state_table_equals_reference():
    env = FourRoomsEnv(batch_size=[1])
    cells, table = reference_table()
    assert env.n_states == 104
    assert env.cells.tolist() == [list(c) for c in cells]
    assert env.table.tolist() == table


def test_layout_facts():
    env = FourRoomsEnv(batch_size=[1])
    assert env.cells[0].tolist() == [1, 1] and env.start == 0
    assert env.cells[103].tolist() == [11, 11] and env.goal == 103
    hallways = {25: (3, 6), 51: (6, 2), 62: (7, 9), 88: (10, 6)}
    for s, rc in hallways.items():
        assert tuple(env.cells[s].tolist()) == rc


def test_deterministic_steps_follow_the_table():
    env = FourRoomsEnv(batch_size=[104 * 4], slip=0.0)
    _, table = reference_table()
    states = torch.arange(104).repeat_interleave(4)
    actions = torch.arange(4).repeat(104)
    env.state = states.clone()
    td = env.reset()
    env.state = states.clone()
    td["action"] = actions
    nxt = env.step(td)["next"]
    expected = torch.tensor(table)[states, actions]
    assert torch.equal(nxt["observation"], expected)
    assert torch.equal(nxt["terminated"].squeeze(-1), expected == 103)
    assert torch.equal(nxt["reward"].squeeze(-1), (expected == 103).float())


def test_sutton_slip_frequencies():
    # From the centre of a room, every action moves: slip 1/3 sends 1/9 to each other direction.
    n = 90_000
    env = FourRoomsEnv(batch_size=[n], seed=123)
    centre = 33  # cell (4, 3): all four neighbours free
    assert (env.table[centre] != centre).all()
    env.reset()
    env.state = torch.full((n,), centre)
    td = env.reset()
    env.state = torch.full((n,), centre)
    td["action"] = torch.zeros(n, dtype=torch.long)  # intend "down"
    nxt = env.step(td)["next", "observation"]
    freq = torch.stack([(nxt == env.table[centre, a]).double().mean() for a in range(4)])
    expected = torch.tensor([2 / 3, 1 / 9, 1 / 9, 1 / 9], dtype=torch.float64)
    se = (expected * (1 - expected) / n).sqrt()
    assert ((freq - expected).abs() < 5 * se).all(), freq


def test_uniform_neighbour_slip_and_transition_matrix():
    env = FourRoomsEnv(batch_size=[1], slip_mode="uniform_neighbour", slip=0.5)
    P = env.transition_matrix()
    assert torch.allclose(P.sum(-1), torch.ones(104, 4, dtype=torch.float64))
    corner = 0  # (1, 1): free neighbours are down and right only
    assert P[corner, 2, 0].item() == pytest.approx(0.5)  # up is blocked: stays, with prob 0.5
    assert P[corner, 2, 10].item() == pytest.approx(0.25)
    assert P[corner, 2, 1].item() == pytest.approx(0.25)


def test_transition_matrix_matches_sampling():
    n = 40_000
    env = FourRoomsEnv(batch_size=[n], seed=7)
    P = env.transition_matrix()
    s, a = 25, 1  # hallway, moving right
    env.reset()
    env.state = torch.full((n,), s)
    td = env.reset()
    env.state = torch.full((n,), s)
    td["action"] = torch.full((n,), a)
    nxt = env.step(td)["next", "observation"]
    emp = torch.bincount(nxt, minlength=104).double() / n
    assert (emp - P[s, a]).abs().max() < 0.015


def test_check_env_specs_and_truncation():
    env = TransformedEnv(FourRoomsEnv(batch_size=[4], seed=0), StepCounter(7))
    check_env_specs(env)
    td = env.rollout(7, break_when_any_done=False)
    assert td["next", "truncated"][:, -1].all()
    assert not td["next", "terminated"][:, -1].any()


def test_partial_reset():
    env = FourRoomsEnv(batch_size=[3], slip=0.0)
    td = env.reset()
    td["action"] = torch.tensor([0, 1, 1])
    td = env.step(td)["next"]
    td["_reset"] = torch.tensor([[False], [True], [False]])
    out = env.reset(td)
    assert out["observation"].tolist() == [10, 0, 1]


def test_other_layouts_and_bad_input():
    cells, table, grid = parse_layout("wwww\nw  w\nwwww")
    assert cells.tolist() == [[1, 1], [1, 2]] and table.tolist() == [[0, 1, 0, 0], [1, 1, 1, 0]]
    env = FourRoomsEnv(batch_size=[1], layout="wwww\nw  w\nwwww")
    assert env.goal == 1
    with pytest.raises(ValueError, match="goal=104"):
        FourRoomsEnv(batch_size=[1], goal=104)
    with pytest.raises(ValueError, match="slip=1.5"):
        FourRoomsEnv(batch_size=[1], slip=1.5)
    with pytest.raises(ValueError, match="no free cell"):
        parse_layout("www\nwww")
