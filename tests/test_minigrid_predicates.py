"""DoorKey's predicates fire exactly on the steps a scripted trajectory picks up the key, opens the
door and reaches the goal; the wrapper and the transform shape that trajectory alike; RSRS draws."""
from __future__ import annotations

from collections import deque
from importlib import resources

import pytest
import torch

minigrid = pytest.importorskip("minigrid")
import gymnasium as gym  # noqa: E402
from minigrid.wrappers import ImgObsWrapper  # noqa: E402
from torchrl.envs import GymWrapper, TransformedEnv, check_env_specs  # noqa: E402
from torchrl.envs.utils import step_mdp  # noqa: E402

from srs_torchrl.envs import minigrid_predicates as mp  # noqa: E402
from srs_torchrl.gym import SubgoalPredicates, SubgoalShapingWrapper  # noqa: E402
from srs_torchrl.shaping import CounterPotential  # noqa: E402
from srs_torchrl.shaping.subgoal_file import load_subgoal_file, parse_subgoal_doc  # noqa: E402

ENV_ID, SEED = "MiniGrid-DoorKey-5x5-v0", 3
HUMAN = resources.files("srs_torchrl") / "data" / "doorkey" / "human_subgoals.yaml"
LEFT, RIGHT, FORWARD, PICKUP, TOGGLE = 0, 1, 2, 3, 5
DIRS = [(1, 0), (0, 1), (-1, 0), (0, -1)]  # MiniGrid's agent_dir 0..3


def plan(env, done):
    """Shortest turn/forward actions until ``done(x, y, dir, front_cell)`` (BFS over poses)."""
    u = env.unwrapped
    start = (int(u.agent_pos[0]), int(u.agent_pos[1]), int(u.agent_dir))
    prev, queue = {start: None}, deque([start])
    while queue:
        x, y, d = s = queue.popleft()
        front = u.grid.get(x + DIRS[d][0], y + DIRS[d][1])
        if done(x, y, d, front):
            actions = []
            while prev[s] is not None:
                s, a = prev[s]
                actions.append(a)
            return actions[::-1]
        moves = [(LEFT, (x, y, (d - 1) % 4)), (RIGHT, (x, y, (d + 1) % 4))]
        if front is None or front.can_overlap():
            moves.append((FORWARD, (x + DIRS[d][0], y + DIRS[d][1], d)))
        for a, nxt in moves:
            if nxt not in prev:
                prev[nxt] = (s, a)
                queue.append(nxt)
    raise AssertionError("no plan")


def scripted():
    """The DoorKey-5x5 actions of seed ``SEED`` and the steps (0-based) of pickup, toggle and goal."""
    env = gym.make(ENV_ID)
    env.reset(seed=SEED)
    actions, events = [], {}
    for name, done, last in (("key", lambda x, y, d, f: f is not None and f.type == "key", PICKUP),
                             ("door", lambda x, y, d, f: f is not None and f.type == "door", TOGGLE),
                             ("goal", lambda x, y, d, f: getattr(env.unwrapped.grid.get(x, y), "type", None) == "goal",
                              None)):
        part = plan(env, done) + ([last] if last is not None else [])
        for a in part:
            env.step(a)
        actions += part
        events[name] = len(actions) - 1
    return actions, events


def test_predicates_fire_exactly_on_the_scripted_steps():
    actions, events = scripted()
    env = SubgoalPredicates(gym.make(ENV_ID), [mp.has_key, mp.door_open, mp.at_goal])
    _, info = env.reset(seed=SEED)
    assert info["subgoal_flags"].tolist() == [False, False, False]
    flags, terminated = [], False
    for a in actions:
        _, reward, terminated, truncated, info = env.step(a)
        flags.append(info["subgoal_flags"].tolist())
    assert terminated and reward > 0
    for j, name in enumerate(("key", "door", "goal")):
        fired = [t for t, f in enumerate(flags) if f[j]]
        assert fired and fired[0] == events[name], (name, fired, events)
        assert fired == list(range(events[name], len(actions)))  # held from then on (the key stays carried)


def test_the_human_file_counts_key_door_goal_on_those_steps():
    actions, events = scripted()
    env = SubgoalShapingWrapper.from_file(gym.make(ENV_ID), HUMAN, CounterPotential(0.1), gamma=0.99)
    _, info = env.reset(seed=SEED)
    counts = []
    for a in actions:
        _, reward, terminated, truncated, info = env.step(a)
        counts.append(info["subgoal_count"])
    changes = [t for t in range(len(counts)) if counts[t] != (counts[t - 1] if t else 0)]
    assert changes == [events["key"], events["door"], events["goal"]] and counts[-1] == 3
    assert terminated and info["subgoal_potential"] == pytest.approx(0.3)


def test_wrapper_equals_transform_on_doorkey():
    actions, _ = scripted()
    actions = actions + [FORWARD, LEFT] * 5  # and on, into the next episode
    sf = load_subgoal_file(HUMAN)
    # TorchRL: predicates under the image wrapper (the env's own state), the flags read from info
    base = GymWrapper(ImgObsWrapper(sf.wrap_predicates(gym.make(ENV_ID))), categorical_action_encoding=True)
    base.set_info_dict_reader(sf.info_reader())
    tenv = TransformedEnv(base, sf.transform(CounterPotential(0.1), gamma=0.99))
    check_env_specs(tenv)
    td = tenv.reset(seed=SEED)
    ref = []
    for a in actions:
        td["action"] = torch.tensor(a)
        td = tenv.step(td)
        nxt = td["next"]
        ref.append((nxt["reward"].item(), nxt["subgoal_count"].item()))
        td = tenv.reset() if nxt["done"].item() else step_mdp(td)
    env = SubgoalShapingWrapper.from_file(gym.make(ENV_ID), HUMAN, CounterPotential(0.1), gamma=0.99)
    env.reset(seed=SEED)
    got = []
    for a in actions:
        _, reward, terminated, truncated, info = env.step(a)
        got.append((float(torch.tensor(reward, dtype=torch.float32)), info["subgoal_count"]))
        if terminated or truncated:
            env.reset()
    assert got == ref and max(c for _, c in ref) == 3


def test_random_doorkey_series_are_seeded_and_run():
    cells = mp.doorkey_cells(ENV_ID)
    assert [4 - 1, 4 - 1] not in cells.tolist()  # the goal cell of 5x5 is (3, 3)
    assert all(1 <= x <= 3 and 1 <= y <= 3 for x, y in cells.tolist())
    a = mp.random_doorkey_subgoals(n_series=4, length=3, seed=5, cells=cells)
    assert a == mp.random_doorkey_subgoals(n_series=4, length=3, seed=5, cells=cells)
    assert a != mp.random_doorkey_subgoals(n_series=4, length=3, seed=6, cells=cells)
    sf = parse_subgoal_doc(a)
    assert sf.series.num_series == 4 and sf.series.num_subgoals == 3
    env = SubgoalShapingWrapper(sf.wrap_predicates(gym.make(ENV_ID)), sf.series, sf.achiever, CounterPotential(0.1),
                                0.99, in_key=sf.in_key, series_index=2)
    _, info = env.reset(seed=0)
    for a in [FORWARD, LEFT, FORWARD, RIGHT] * 5:
        _, _, terminated, truncated, info = env.step(a)
    assert 0 <= info["subgoal_count"] <= 3
