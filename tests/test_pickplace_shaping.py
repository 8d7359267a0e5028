"""Box subgoals (the participants' reach-then-grasp series), random series, the learned potential."""
from __future__ import annotations

import json
import math

import pytest
import torch
from torchrl.envs import TransformedEnv

from srs_torchrl.envs import FourRoomsEnv
from srs_torchrl.shaping import BoxAchiever, SubgoalSeries, SubgoalShaping
from srs_torchrl.shaping.box_subgoals import paper_box_subgoal_file, random_box_subgoals, read_box_subgoals
from srs_torchrl.shaping.learned_potential import LearnedPotential


def obs_with(rel=(0.0, 0.0, 0.0), fingers=(0.05, 0.05)) -> torch.Tensor:
    obs = torch.zeros(25)
    obs[6:9] = torch.tensor(rel)
    obs[9:11] = torch.tensor(fingers)
    return obs


# -- the box achiever on the participants' subgoals ------------------------------------------
def test_reach_and_grasp_boxes():
    box = read_box_subgoals(paper_box_subgoal_file("pickplace"), obs_dim=25)
    assert box.indices == [6, 7, 8, 9, 10] and box.names == [["reach", "grasp"]]
    achiever = BoxAchiever(box.half_widths, indices=box.indices)
    centres = box.series.centres  # [1, 2, 5]
    cases = {
        # gripper at the object, fingers open: reach only (the reach box leaves the fingers free)
        "open at object": (obs_with((0.01, -0.02, 0.03), (0.05, 0.05)), [True, False]),
        # fingers closed on the 5 cm block (0.02 each, +-0.005): reach and grasp
        "grasping": (obs_with((0.0, 0.0, 0.0), (0.022, 0.018)), [True, True]),
        # on the reach box edge (|d| <= half-width, inclusive) and just outside it
        "edge": (obs_with((0.07, 0.0, 0.0), (0.0245, 0.02)), [True, True]),
        "far": (obs_with((0.0701, 0.0, 0.0), (0.02, 0.02)), [False, False]),
        "fingers too closed": (obs_with((0.0, 0.0, 0.0), (0.01, 0.01)), [True, False]),
    }
    for name, (obs, expected) in cases.items():
        assert achiever(obs.unsqueeze(0), centres)[0].tolist() == expected, name


def test_margin_override_and_bad_files(tmp_path):
    box = read_box_subgoals(paper_box_subgoal_file("pickplace"), margin=0.01)
    finite = box.half_widths[torch.isfinite(box.half_widths)]
    assert torch.allclose(finite, torch.full_like(finite, 0.01))
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"series": [{"series": 0, "subgoals": [{"indices": [30], "target": [0.0],
                                                                       "half_width": [0.1]}]}]}))
    with pytest.raises(ValueError, match="outside the observation's 25 dims"):
        read_box_subgoals(bad, obs_dim=25)
    bad.write_text(json.dumps({"series": [{"subgoals": [{"indices": [1, 2], "target": [0.0], "half_width": [1, 1]}]}]}))
    with pytest.raises(ValueError, match="same non-zero length"):
        read_box_subgoals(bad)
    bad.write_text("{not json")
    with pytest.raises(ValueError, match="not valid JSON"):
        read_box_subgoals(bad)


def test_random_series_lie_inside_the_observed_ranges():
    human = read_box_subgoals(paper_box_subgoal_file("pickplace"))
    low, high = -torch.rand(25) - 0.1, torch.rand(25) + 0.1
    rnd = random_box_subgoals(human, low, high, n_series=50, seed=3)
    assert rnd.series.centres.shape == (50, 2, 5) and rnd.indices == human.indices
    assert torch.equal(rnd.half_widths, human.half_widths.expand(50, -1, -1))
    c = rnd.series.centres
    listed = torch.isfinite(rnd.half_widths)
    lo, hi = low[human.indices].float(), high[human.indices].float()
    assert bool(((c >= lo - 1e-6) & (c <= hi + 1e-6) | ~listed).all())
    assert len({tuple(s.flatten().tolist()) for s in c}) == 50  # every run its own series
    again = random_box_subgoals(human, low, high, n_series=50, seed=3)
    assert torch.equal(again.series.centres, c)


# -- the learned potential ---------------------------------------------------------------------
def step(p, r, z, z2, done=False, terminated=False, gamma=0.5):
    t = lambda v, dt=None: torch.tensor([[v]], dtype=dt)  # noqa: E731
    p.observe(t(float(r)), t(z), t(z2), t(terminated), t(done or terminated), gamma=gamma)


def test_learned_potential_update_on_a_hand_computed_episode():
    p = LearnedPotential(eta=2.0, num_nodes=3, groups=1, lr=0.5)
    # Episode 1 (gamma 0.5): two steps in node 0, subgoal 1 reached on the 2nd; a step that reaches
    # subgoal 2 with reward 0; one step in node 2, then the time limit (a truncation).
    step(p, -1, 0, 0)
    assert p.values.tolist() == [[0.0, 0.0, 0.0]]  # no segment has ended yet
    step(p, -1, 0, 1)  # segment 0 -> 1: G = -1 + 0.5 * -1 = -1.5, target -1.5 + 0.25 * V(1) = -1.5
    assert p.values.tolist() == [[-0.75, 0.0, 0.0]]
    step(p, 0, 1, 2)  # segment 1 -> 2: G = 0, target 0 + 0.5 * V(2) = 0
    assert p.values.tolist() == [[-0.75, 0.0, 0.0]]
    step(p, -1, 2, 2, done=True)  # truncated in node 2: G = -1, target -1 + 0.5 * V(2) = -1
    assert p.values.tolist() == [[-0.75, 0.0, -0.5]]
    # Episode 2: one step in node 0 reaches subgoal 1; three steps in node 1, then the time limit.
    step(p, -1, 0, 1)  # target -1 + 0.5 * V(1) = -1 -> V(0) = -0.75 + 0.5 * (-1 + 0.75) = -0.875
    for r in (-1, -1):
        step(p, r, 1, 1)
    step(p, -1, 1, 1, done=True)  # G = -1 - 0.5 - 0.25 = -1.75, target -1.75 + 0.125 * V(1) = -1.75
    assert p.values.tolist() == [[-0.875, -0.875, -0.5]]
    # Episode 3 ends in a termination from node 2: no bootstrap (V(z') of a terminal state is 0)
    p.values[0, 2] = -0.5
    step(p, -1, 0, 2, terminated=True)  # (a jump to node 2 in one step) target -1 -> V(0) = -0.9375
    assert p.values[0, 0].item() == pytest.approx(-0.9375)
    # Phi = eta * V(z)
    assert p(None, torch.tensor([[0], [1], [2]]).reshape(1, 3), None).tolist() == [[-1.875, -1.75, -1.0]]
    # frozen: no update
    p.learning = False
    before = p.values.clone()
    step(p, -1, 0, 1)
    assert torch.equal(p.values, before)


def test_learned_potential_groups_are_independent_and_same_step_segments_average():
    p = LearnedPotential(eta=1.0, num_nodes=2, groups=2, lr=1.0)
    # 4 envs, 2 per group; both envs of group 0 end a segment from node 0 on this step, group 1's don't
    p.observe(torch.tensor([[-1.0], [-3.0], [-1.0], [-1.0]]), torch.zeros(4, 1, dtype=torch.long),
              torch.tensor([[1], [1], [0], [0]]), torch.zeros(4, 1, dtype=torch.bool),
              torch.zeros(4, 1, dtype=torch.bool), gamma=0.9)
    assert p.values.tolist() == [[-2.0, 0.0], [0.0, 0.0]]  # mean of the two targets, -1 and -3
    # A [G, B] batch of stored nodes maps row g to group g
    assert p(None, torch.tensor([[0, 1], [0, 1]]), None).tolist() == [[-2.0, 0.0], [0.0, 0.0]]


def test_learned_potential_inside_the_transform():
    """Through SubgoalShaping: the env reward trains V, a reset starts at Phi = eta * V(0), and the
    shaped reward is r + gamma * Phi(z') - Phi(z) with the values of the step."""
    env_base = FourRoomsEnv(batch_size=[2], slip=0.0)
    series = SubgoalSeries.ordered([[1, 2]])  # cells along the top corridor, right of the start
    pot = LearnedPotential(eta=1.0, num_nodes=3, groups=2, lr=0.5)
    env = TransformedEnv(env_base, SubgoalShaping(series, potential=pot, gamma=0.9))
    td = env.reset()
    assert td["subgoal_potential"].tolist() == [[0.0], [0.0]]
    right = torch.tensor([1, 1])
    td["action"] = right
    td = env.step(td)["next"]  # state 1: subgoal 1 reached; segment 0 -> 1 with env reward 0
    assert td["subgoal_node"].flatten().tolist() == [1, 1] and td["env_reward"].flatten().tolist() == [0.0, 0.0]
    assert pot.values[:, 0].tolist() == [0.0, 0.0] and pot.updates == 2
    pot.values.fill_(-1.0)
    td2 = env.reset()
    assert td2["subgoal_potential"].flatten().tolist() == [-1.0, -1.0]  # eta * V(0) at a fresh start
    td2["action"] = right
    nxt = env.step(td2)["next"]
    # shaped = 0 + 0.9 * Phi(node 1) - Phi(node 0) under the values used at this step
    expected = 0.9 * -1.0 - (-1.0)
    assert nxt["reward"].flatten().tolist() == pytest.approx([expected, expected])


def test_learned_potential_with_a_subgoal_at_the_start_state():
    """Issue 15, part 4: series [0, 1] on four-rooms (start state 0). The reset credits subgoal 0
    (node 1, Phi = eta * V(1)), and the first segment starts from node 1, so its update goes to
    V(1), not V(0); on a partial reset too."""
    series = SubgoalSeries.ordered([[0, 1]])
    pot = LearnedPotential(eta=1.0, num_nodes=3, groups=1, lr=0.5, init=-1.0)
    env = TransformedEnv(FourRoomsEnv(batch_size=[1], slip=0.0), SubgoalShaping(series, potential=pot, gamma=0.9))
    td = env.reset()
    assert td["subgoal_node"].item() == 1 and td["subgoal_potential"].item() == -1.0
    td["action"] = torch.tensor([1])  # right, to state 1: subgoal 1, segment 1 -> 2 with reward 0
    nxt = env.step(td)["next"]
    assert nxt["subgoal_node"].item() == 2
    assert pot.values.tolist() == [[-1.0, pytest.approx(-1.0 + 0.5 * (0.9 * -1.0 + 1.0)), -1.0]]
    nxt["_reset"] = torch.tensor([[True]])
    td = env.reset(nxt)
    assert td["subgoal_node"].item() == 1
    v1 = pot.values[0, 1].item()
    td["action"] = torch.tensor([1])  # the same segment 1 -> 2 again
    env.step(td)
    assert pot.values.tolist() == [[-1.0, pytest.approx(v1 + 0.5 * (0.9 * -1.0 - v1)), -1.0]]


def test_learned_potential_rejects_bad_arguments():
    for kwargs in ({"num_nodes": 1}, {"num_nodes": 3, "lr": 0.0}, {"num_nodes": 3, "groups": 0},
                   {"num_nodes": 3, "init": math.inf}):
        with pytest.raises(ValueError):
            LearnedPotential(1.0, **kwargs)
