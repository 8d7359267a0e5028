"""Subgoal sources: the shipped paper data, user CSV files and their errors, random series."""
from __future__ import annotations

import pytest
import torch

from srs_torchrl.envs import FourRoomsEnv
from srs_torchrl.shaping.sources import paper_subgoal_file, random_series, reachable_states, read_subgoal_csv


def test_shipped_human_series():
    series, _ = read_subgoal_csv(paper_subgoal_file("fourrooms", "human"), ["state"])
    assert series.num_series == 10 and series.num_subgoals == 2
    assert series.labels.tolist() == [2, 3, 4, 6, 7, 9, 10, 11, 13, 12]
    assert series.centres[1, :, 0].tolist() == [51.0, 88.0]  # participant 3: the lower-left hallways


def test_shipped_pinball_series_with_radius():
    series, extra = read_subgoal_csv(paper_subgoal_file("pinball", "human"), ["x", "y"], ("radius",))
    assert series.state_dim == 2 and torch.allclose(extra["radius"], torch.full((10, 2), 0.04))


def write(tmp_path, text):
    p = tmp_path / "sg.csv"
    p.write_text(text)
    return p


def test_user_file_with_different_lengths(tmp_path):
    p = write(tmp_path, "series,order,state\n1,1,25\n1,2,62\n2,1,51\n")
    series, _ = read_subgoal_csv(p, ["state"])
    assert series.lengths.tolist() == [2, 1]


@pytest.mark.parametrize(
    "text,match",
    [
        ("series,order,cell\n1,1,25\n", r"missing column\(s\) \['state'\]"),
        ("series,order,state\n1,1,abc\n", "line 2: values do not parse"),
        ("series,order,state\n1,1,25\n1,3,62\n", r"orders \[1, 3\]"),
        ("series,order,state\n", "empty"),
    ],
)
def test_bad_files(tmp_path, text, match):
    with pytest.raises(ValueError, match=match):
        read_subgoal_csv(write(tmp_path, text), ["state"])


def test_missing_file(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        read_subgoal_csv(tmp_path / "nope.csv", ["state"])


def test_random_series_are_seeded_and_reachable():
    env = FourRoomsEnv(batch_size=[1])
    cands = reachable_states(env.table, env.start)
    assert cands.numel() == 104  # every free cell is reachable on the paper's map
    a = random_series(cands, 10, 2, seed=3)
    b = random_series(cands, 10, 2, seed=3)
    c = random_series(cands, 10, 2, seed=4)
    assert torch.equal(a.centres, b.centres) and not torch.equal(a.centres, c.centres)
    assert (a.centres[:, 0] != a.centres[:, 1]).all()  # distinct within a series


def test_unreachable_states_are_not_candidates():
    env = FourRoomsEnv(batch_size=[1], layout="wwwww\nw w w\nwwwww", goal=0)
    assert reachable_states(env.table, 0).tolist() == [0]
