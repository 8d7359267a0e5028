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


def test_hsrs_through_the_jobs_vector_env_equals_hand_computed():
    """The job's own env (two copies in one SyncVectorEnv with SAME_STEP autoreset, stepped as the
    Collector steps it, ``step_and_maybe_reset``): copy 0 solves DoorKey again and again, copy 1 picks
    up the key and turns until the time limit. Every shaped reward equals env reward + gamma Phi(s') -
    Phi(s) with Phi = eta x (key, door, goal achieved in order), Phi = 0 after the goal, the count
    carried through a truncation's last step and 0 again in each new episode."""
    from hydra import compose, initialize_config_dir

    from srs_torchrl.config import register_configs
    from srs_torchrl.config_dir import CONF_DIR
    from srs_torchrl.training.domains.gym.build import build_gym_experiment
    from srs_torchrl.training.domains.gym.env import make_gym_env

    register_configs()
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        cfg = compose("config", ["env=doorkey", "shaping=hsrs", f"shaping.subgoals={HUMAN}", "runs=1",
                                 "env.num_envs=2", "env.max_steps=40"])
    x = build_gym_experiment(cfg)
    eta, gamma = float(cfg.shaping.eta), x.spec.gamma
    env = make_gym_env(x.spec, 0, x.shaping_for(0), x.subgoals)
    copies = env.base_env._env.envs  # the two gymnasium envs, to plan on
    td = env.reset()
    count, todo = [0, 0], [[], []]
    events = {"goal": 0, "truncated": 0, "new_key": 0}
    for _ in range(150):
        actions = []
        for i, e in enumerate(copies):
            u = e.unwrapped
            if not todo[i]:
                if u.carrying is None:
                    todo[i] = plan(e, lambda x_, y, d, f: f is not None and f.type == "key") + [PICKUP]
                elif i == 0 and not any(o.is_open for o in mp._objects(e, "door")):
                    todo[i] = plan(e, lambda x_, y, d, f: f is not None and f.type == "door") + [TOGGLE]
                elif i == 0:
                    todo[i] = plan(e, lambda x_, y, d, f: getattr(u.grid.get(x_, y), "type", None) == "goal")
                else:
                    todo[i] = [LEFT]
            actions.append(todo[i].pop(0))
        td["action"] = torch.tensor(actions)
        td, td_next = env.step_and_maybe_reset(td)
        nxt = td["next"]
        for i, e in enumerate(copies):
            term, trunc = bool(nxt["terminated"][i]), bool(nxt["truncated"][i])
            u = e.unwrapped
            if term:  # the goal, after the key and the door
                new = 3
            elif trunc:  # the copy has reset already: the count of the episode's last state
                new = count[i]
            else:
                new = max(count[i], int(u.carrying is not None) + int(any(o.is_open for o in mp._objects(e, "door"))))
            phi_next = 0.0 if term else eta * new
            expected = nxt["env_reward"][i].item() + gamma * phi_next - eta * count[i]
            assert nxt["reward"][i].item() == pytest.approx(expected, abs=1e-6)
            assert int(nxt["subgoal_count"][i]) == new
            events["goal"] += term
            events["truncated"] += trunc
            events["new_key"] += new == 1 and count[i] == 0 and (events["goal"] + events["truncated"]) > 0
            count[i] = 0 if term or trunc else new
            if term or trunc:
                todo[i] = []
        td = td_next
    assert events["goal"] >= 3 and events["truncated"] >= 2 and events["new_key"] >= 3, events
