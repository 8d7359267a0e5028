"""Tests of the batched pinball env against the original implementation's recorded vectors.

``tests/data/pinball_trajectories.json`` was recorded from the original physics with action
noise 0 (see its ``meta``). Measured with this implementation: every one-step transition
matches to 4e-15 (max abs error over all 3004 recorded steps), and all 11 sequences run open
loop stay within 8e-15 for their whole length (300 steps; 4 for the target sequence), i.e.
every step stays within the 1e-9 tolerance.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs import StepCounter, TransformedEnv
from torchrl.envs.utils import check_env_specs

from srs_torchrl.envs.pinball import PinballEnv
from srs_torchrl.envs.pinball_map import STANDARD_MAPS, PinballMap

DATA = Path(__file__).parent / "data" / "pinball_trajectories.json"
ATOL = 1e-9  # the meta's "within 1e-9"
F64 = torch.float64


@pytest.fixture(scope="module")
def reference():
    data = json.loads(DATA.read_text())
    assert data["meta"]["noise"] == 0.0
    assert all(seq["cfg"] == "SIMPLE_CFG" for seq in data["sequences"])
    return data["sequences"]


def _step(env: PinballEnv, states: torch.Tensor, actions) -> TensorDict:
    td = env.set_state(states)
    td["action"] = torch.as_tensor(actions, dtype=torch.int64).reshape(env.batch_size)
    return env.step(td)["next"]


# (a) one step from every recorded state, all sequences batched (both physics backends) ----
@pytest.mark.parametrize("backend", ["torch", "numba"])
def test_one_step_matches_reference(reference, backend):
    prev, actions, nxt, rewards, dones = [], [], [], [], []
    for seq in reference:
        prev += [seq["initial_state"]] + seq["states"][:-1]
        actions += seq["actions"]
        nxt += seq["states"]
        rewards += seq["rewards"]
        dones += seq["dones"]
    env = PinballEnv(batch_size=[len(prev)], map="simple", noise=0.0, backend=backend)
    assert env.backend == backend
    out = _step(env, torch.tensor(prev, dtype=F64), actions)
    err = (out["observation"] - torch.tensor(nxt, dtype=F64)).abs()
    assert err.max().item() <= ATOL, f"max one-step error {err.max().item():.3g}"
    assert torch.equal(out["reward"].squeeze(-1), torch.tensor(rewards, dtype=torch.float32))
    assert torch.equal(out["done"].squeeze(-1), torch.tensor(dones))
    assert torch.equal(out["terminated"], out["done"])
    assert any(dones), "the reference should include a target hit"


# (b) open loop ---------------------------------------------------------------------------
@pytest.mark.parametrize("backend", ["torch", "numba"])
def test_open_loop_matches_reference(reference, backend):
    n, horizon = len(reference), max(len(s["actions"]) for s in reference)
    env = PinballEnv(batch_size=[n], map="simple", noise=0.0, backend=backend)
    td = env.set_state(torch.tensor([s["initial_state"] for s in reference], dtype=F64))
    worst, within = [0.0] * n, [0] * n
    for t in range(horizon):
        td["action"] = torch.tensor([s["actions"][t] if t < len(s["actions"]) else 4 for s in reference])
        td = env.step(td)["next"]
        for k, seq in enumerate(reference):
            if t >= len(seq["actions"]):
                continue
            err = (td["observation"][k] - torch.tensor(seq["states"][t], dtype=F64)).abs().max().item()
            worst[k] = max(worst[k], err)
            within[k] += worst[k] <= ATOL
            assert td["reward"][k].item() == seq["rewards"][t]
            assert td["done"][k].item() == seq["dones"][t]
    print(
        "open loop: max abs error per sequence",
        {s["id"]: f"{w:.1e} ({c}/{len(s['actions'])} steps within {ATOL})" for s, w, c in zip(reference, worst, within)},
    )
    for seq, w, c in zip(reference, worst, within):
        assert c == len(seq["actions"]), f"{seq['id']}: left the 1e-9 band (max error {w:.3g})"


# (b') the compiled kernel against its torch version on every standard map -------------------
@pytest.mark.parametrize("map_name", STANDARD_MAPS)
def test_numba_kernel_matches_the_torch_physics_on_every_map(map_name):
    """50 steps from 2000 random free states with random actions (collisions, corners, several
    obstacles, target hits): the two backends stay within 1e-13 and agree on every target hit."""
    g = torch.Generator().manual_seed(7)
    pmap = PinballMap.standard(map_name)
    torch_env = PinballEnv(batch_size=[1], map=pmap, backend="torch")
    numba_env = PinballEnv(batch_size=[1], map=pmap, backend="numba")
    xy = torch.rand(8000, 2, generator=g, dtype=F64)
    xy = xy[pmap.is_free(xy, margin=pmap.ball_radius)][:2000]
    state = torch.cat([xy, torch.rand(xy.shape[0], 2, generator=g, dtype=F64) * 4 - 2], -1)
    hits = 0
    for _ in range(50):
        action = torch.randint(0, 5, (state.shape[0],), generator=g)
        want, want_reached = torch_env.physics_step(state, action)
        got, got_reached = numba_env.physics(state, action)
        assert (got - want).abs().max().item() <= 1e-13
        assert torch.equal(got_reached, want_reached)
        hits += int(want_reached.sum())
        state = want
    assert map_name not in ("simple", "empty") or hits > 0


def test_backend_choice_and_refusals():
    assert PinballEnv(batch_size=[1]).backend == "numba"  # auto on CPU
    with pytest.raises(ValueError, match="backend='gpu'"):
        PinballEnv(batch_size=[1], backend="gpu")


# (c) free flight: drag law and moves ------------------------------------------------------
def test_free_flight_drag_law():
    env = PinballEnv(batch_size=[1], map="empty", noise=0.0)
    r = env.ball_radius
    state = torch.tensor([[0.5, 0.5, 0.3, -0.2]], dtype=F64)
    td = env.set_state(state)
    for _ in range(40):  # travels < 0.25: nowhere near a wall
        td["action"] = torch.tensor([4])
        td = env.step(td)["next"]
        expected = torch.cat((state[:, :2] + state[:, 2:] * r, state[:, 2:] * 0.995), -1)
        torch.testing.assert_close(td["observation"], expected, rtol=0.0, atol=1e-13)
        assert td["reward"].item() == -1.0 and not td["done"].item()
        state = td["observation"]


def test_impulse_and_clip():
    env = PinballEnv(batch_size=[5], map="empty", noise=0.0)
    start = torch.tensor([0.5, 0.5, 1.9, -1.9], dtype=F64)
    out = _step(env, start, [0, 1, 2, 3, 4])
    v = out["observation"][:, 2:]
    d = 0.995
    expected = torch.tensor([[2.0, -1.9], [1.9, -2.0], [1.7, -1.9], [1.9, -1.7], [1.9, -1.9]], dtype=F64) * d
    torch.testing.assert_close(v, expected, rtol=0.0, atol=1e-12)
    assert out["reward"].squeeze(-1).tolist() == [-5.0, -5.0, -5.0, -5.0, -1.0]


def test_wall_bounce_reflects():
    # Ball moving left into the left wall (inner face at x = 0.01): x velocity flips, y kept.
    env = PinballEnv(batch_size=[1], map="empty", noise=0.0)
    td = env.set_state(torch.tensor([0.035, 0.5, -1.0, 0.5], dtype=F64))
    for _ in range(3):
        td["action"] = torch.tensor([4])
        td = env.step(td)["next"]
    obs = td["observation"][0]
    assert obs[2] > 0 and obs[3] > 0
    torch.testing.assert_close(obs[2:].abs(), torch.tensor([1.0, 0.5], dtype=F64) * 0.995**3, rtol=0, atol=1e-12)
    assert obs[0] > 0.01 + env.ball_radius - 0.002


# (d) invariants under random actions ------------------------------------------------------
@pytest.mark.parametrize("map_name", ["simple", "hard"])
def test_random_rollout_stays_in_bounds(map_name):
    torch.manual_seed(0)
    env = PinballEnv(batch_size=[64], map=map_name, noise=0.1, seed=1)
    td = env.rollout(150, break_when_any_done=False)
    obs = td["next", "observation"]
    assert obs.dtype == F64
    assert (obs[..., 2:].abs() <= 2.0).all()
    assert ((obs[..., :2] >= 0.0) & (obs[..., :2] <= 1.0)).all()
    assert obs.shape == (64, 150, 4)  # rollout stacks time after the batch dims
    assert env.observation_spec["observation"].is_in(obs[:, -1])
    # The ball moves (not stuck in a wall) and mostly stays in free space.
    free = env.map.is_free(obs[..., :2])
    assert free.double().mean() > 0.99


# (e) the target --------------------------------------------------------------------------
def test_target_terminates_without_drag():
    env = PinballEnv(batch_size=[2], map="simple", noise=0.0)
    tx, ty = env.map.target
    # Env 0 falls into the target inside the substeps; env 1 flies in open space.
    start = torch.tensor([[tx, ty + 0.045, 0.0, -1.0], [0.5, 0.9, 0.5, 0.0]], dtype=F64)
    out = _step(env, start, [4, 4])
    assert out["terminated"].squeeze(-1).tolist() == [True, False]
    assert out["done"].squeeze(-1).tolist() == [True, False]
    assert out["reward"].squeeze(-1).tolist() == [10000.0, -1.0]
    obs = out["observation"]
    # Stopped at the first substep inside the circle (moves of 0.001), velocity without drag.
    assert math.hypot(obs[0, 0] - tx, obs[0, 1] - ty) < env.map.target_radius
    assert obs[0, 1] > ty + env.map.target_radius - 0.001
    assert obs[0, 2:].tolist() == [0.0, -1.0]
    assert obs[1, 2].item() == pytest.approx(0.5 * 0.995, abs=1e-15)


def test_recorded_target_sequence(reference):
    seq = next(s for s in reference if s["dones"][-1])
    env = PinballEnv(batch_size=[1], map="simple", noise=0.0)
    td = env.set_state(torch.tensor([seq["initial_state"]], dtype=F64))
    for t, a in enumerate(seq["actions"]):
        td["action"] = torch.tensor([a])
        td = env.step(td)["next"]
    assert td["terminated"].item() and td["reward"].item() == 10000.0
    torch.testing.assert_close(td["observation"][0], torch.tensor(seq["states"][-1], dtype=F64), rtol=0, atol=ATOL)


# (f) goal_only rewards -------------------------------------------------------------------
def test_goal_only_rewards():
    env = PinballEnv(batch_size=[3], map="simple", noise=0.0, reward_mode="goal_only")
    tx, ty = env.map.target
    start = torch.tensor([[0.5, 0.9, 0.0, 0.0], [0.5, 0.9, 0.0, 0.0], [tx, ty + 0.045, 0.0, -1.0]], dtype=F64)
    out = _step(env, start, [0, 4, 4])
    assert out["reward"].squeeze(-1).tolist() == [0.0, 0.0, 10000.0]
    with pytest.raises(ValueError, match="reward_mode"):
        PinballEnv(reward_mode="clipped")


# (g) specs and partial reset -------------------------------------------------------------
def test_check_env_specs():
    check_env_specs(PinballEnv(batch_size=[4], seed=0))
    check_env_specs(PinballEnv(batch_size=[2, 3], map="hard", seed=0))
    # As the trainer uses it: the 10000-step cap is a truncation from StepCounter.
    env = TransformedEnv(PinballEnv(batch_size=[3], seed=0), StepCounter(5))
    check_env_specs(env)
    td = env.rollout(5, break_when_any_done=False)
    assert td["next", "truncated"][:, -1].all() and not td["next", "terminated"][:, -1].any()


def test_specs_layout():
    env = PinballEnv(batch_size=[7])
    assert env.observation_spec["observation"].shape == (7, 4)
    assert env.observation_spec["observation"].dtype == F64
    assert env.action_spec.shape == (7,) and env.action_spec.dtype == torch.int64
    assert env.reward_spec.shape == (7, 1) and env.reward_spec.dtype == torch.float32
    assert env.full_done_spec["done"].shape == (7, 1)
    td = env.reset()
    assert td["observation"].tolist() == [[0.2, 0.9, 0.0, 0.0]] * 7


def test_partial_reset_only_masked_envs():
    env = PinballEnv(batch_size=[4], map="simple", noise=0.0, seed=0)
    td = env.reset()
    for _ in range(5):
        td["action"] = torch.tensor([0, 1, 2, 3])
        td = env.step(td)["next"]
    before = env.state.clone()
    td["_reset"] = torch.tensor([[True], [False], [True], [False]])
    out = env.reset(td)
    start = torch.tensor([0.2, 0.9, 0.0, 0.0], dtype=F64)
    for obs in (out["observation"], env.state):  # what the caller sees and what steps next
        assert torch.equal(obs[0], start) and torch.equal(obs[2], start)
        assert torch.equal(obs[1], before[1]) and torch.equal(obs[3], before[3])
    assert not torch.equal(before[1], start) and not torch.equal(before[3], start)


def test_several_start_points_drawn_uniformly():
    text = "ball 0.02\ntarget 0.9 0.2 0.04\nstart 0.2 0.9 0.3 0.5\n"
    env = PinballEnv(batch_size=[400], map=PinballMap.from_text(text), seed=0)
    xy = env.reset()["observation"][:, :2]
    first = (xy == torch.tensor([0.2, 0.9], dtype=F64)).all(-1)
    second = (xy == torch.tensor([0.3, 0.5], dtype=F64)).all(-1)
    assert (first | second).all() and 150 < first.sum() < 250


# (h) maps --------------------------------------------------------------------------------
HEADER = "ball 0.02\ntarget 0.9 0.2 0.04\nstart 0.2 0.9\n"


@pytest.mark.parametrize("name", STANDARD_MAPS)
def test_standard_maps_parse(name):
    m = PinballMap.standard(name)
    assert m.n_walls == 4 and len(m.polygons) >= 4
    assert all(p.dtype == F64 and p.shape[0] >= 3 and p.shape[1] == 2 for p in m.polygons)
    assert m.is_free(m.start, margin=m.ball_radius).all()
    assert m.is_free(torch.tensor(m.target, dtype=F64))
    PinballEnv(batch_size=[1], map=name)


def test_simple_map_values():
    m = PinballMap.standard("simple")
    assert (m.ball_radius, m.target, m.target_radius) == (0.02, (0.9, 0.2), 0.04)
    assert m.start.tolist() == [[0.2, 0.9]]


def test_map_from_file(tmp_path):
    path = tmp_path / "tiny.cfg"
    path.write_text(HEADER + "polygon 0.4 0.4 0.6 0.4 0.5 0.6\n")
    m = PinballMap.from_file(path)
    assert len(m.polygons) == 1 and m.source == str(path)
    env = PinballEnv(batch_size=[1], map=str(path))
    assert env.map.polygons[0].shape == (3, 2)


@pytest.mark.parametrize(
    "body, line, message",
    [
        ("polygon 0.1 0.1 0.2 0.2\n", 4, "at least 3 points"),
        ("polygon 0.1 0.1 0.2 0.2 0.3\n", 4, "odd count"),
        ("polygon 0.1 0.1 0.2 abc 0.3 0.1\n", 4, "expected a number.*'abc'"),
        ("\npolygon 0.1 0.8 0.3 0.8 0.3 1.0 0.1 1.0\n", 3, "start point .* inside the obstacle polygon on line 5"),
        ("bumper 0.1 0.2\n", 4, "unknown keyword 'bumper'"),
    ],
)
def test_map_parse_errors_name_the_line(body, line, message):
    with pytest.raises(ValueError, match=rf"bad\.cfg:{line}: .*{message}"):
        PinballMap.from_text(HEADER + body, source="bad.cfg")


@pytest.mark.parametrize(
    "text, message",
    [
        ("target 0.9 0.2 0.04\nstart 0.2 0.9\n", "bad.cfg: no 'ball' line"),
        ("ball 0.02\nstart 0.2 0.9\n", "bad.cfg: no 'target' line"),
        ("ball 0.02\ntarget 0.9 0.2 0.04\n", "bad.cfg: no 'start' line"),
        ("ball 0.02\ntarget 0.9 0.2 0.04\nstart 1.2 0.9\n", "bad.cfg:3: a start point is outside"),
        ("ball 0.02\ntarget 0.9 -0.2 0.04\nstart 0.2 0.9\n", "bad.cfg:2: the target .* outside"),
        ("ball x\n", "bad.cfg:1: expected a number after 'ball', got 'x'"),
    ],
)
def test_map_missing_or_out_of_range(text, message):
    with pytest.raises(ValueError, match=message):
        PinballMap.from_text(text, source="bad.cfg")


def test_start_inside_wall_is_allowed_but_not_free():
    # Walls are not "obstacles" for the start check, but is_free excludes them.
    m = PinballMap.standard("simple")
    pts = torch.tensor([[0.005, 0.5], [0.5, 0.5], [0.5, 0.5], [0.2, 0.9]], dtype=F64)
    assert m.is_free(pts[[0, 3]]).tolist() == [False, True]
    assert not m.is_free(torch.tensor([0.995, 0.5]))
    # margin: clearance from edges and from the square's border.
    assert m.is_free(torch.tensor([0.2, 0.9]), margin=0.02)
    assert not m.is_free(torch.tensor([0.025, 0.5]), margin=0.02)


def test_is_free_rejects_obstacle_interior():
    m = PinballMap.from_text(HEADER + "polygon 0.4 0.4 0.6 0.4 0.6 0.6 0.4 0.6\n")
    pts = torch.tensor([[0.5, 0.5], [0.3, 0.5], [0.39, 0.5]], dtype=F64)
    assert m.is_free(pts).tolist() == [False, True, True]
    assert m.is_free(pts, margin=0.02).tolist() == [False, True, False]
    assert m.is_free(pts.to(torch.float32)).tolist() == [False, True, True]


def test_bad_map_argument():
    with pytest.raises(ValueError, match="expected a PinballMap"):
        PinballEnv(map="no_such_map")


# (i) independence and seeding ------------------------------------------------------------
def _noisy_rollout(seed: int, n_steps: int = 30) -> torch.Tensor:
    env = PinballEnv(batch_size=[8], map="simple", noise=0.5, seed=seed)
    td = env.reset()
    states = []
    for _ in range(n_steps):
        td["action"] = torch.zeros(8, dtype=torch.int64)
        td = env.step(td)["next"]
        states.append(td["observation"])
    return torch.stack(states)


def test_same_seed_same_trajectory():
    a, b, c = _noisy_rollout(3), _noisy_rollout(3), _noisy_rollout(4)
    assert torch.equal(a, b)
    assert not torch.equal(a, c)
    # Same intended actions everywhere, but each env draws its own noise.
    assert len({tuple(a[-1, k].tolist()) for k in range(8)}) > 1


def test_set_seed_reseeds():
    env = PinballEnv(batch_size=[8], noise=0.5, seed=0)
    env.set_seed(11)
    td = env.reset()
    td["action"] = torch.zeros(8, dtype=torch.int64)
    first = env.step(td)["next", "observation"]
    env.set_seed(11)
    td = env.reset()
    td["action"] = torch.zeros(8, dtype=torch.int64)
    assert torch.equal(env.step(td)["next", "observation"], first)


def test_batched_envs_are_independent(reference):
    # Noise 0: an env's trajectory does not depend on what the others in the batch do.
    seqs = reference[:4]
    batch = PinballEnv(batch_size=[4], map="simple", noise=0.0)
    td = batch.reset()
    alone = PinballEnv(batch_size=[1], map="simple", noise=0.0)
    td1 = alone.reset()
    for t in range(100):
        td["action"] = torch.tensor([s["actions"][t] for s in seqs])
        td = batch.step(td)["next"]
        td1["action"] = torch.tensor([seqs[2]["actions"][t]])
        td1 = alone.step(td1)["next"]
        assert torch.equal(td["observation"][2], td1["observation"][0])
