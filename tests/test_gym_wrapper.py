"""SubgoalShapingWrapper: the transform's rules on a Gymnasium env, step for step.

The wrapper and ``SubgoalShaping`` over TorchRL's ``GymWrapper`` run the same action sequence
(through terminations, truncations and resets) and must give equal shaped rewards, counts and
potentials at every step; a scripted trajectory checks the terms by hand.
"""
from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium import spaces
from torchrl.envs import GymWrapper, TransformedEnv
from torchrl.envs.utils import step_mdp

from srs_torchrl.gym import SubgoalShapingWrapper
from srs_torchrl.shaping import (
    CounterPotential, LearnedPotential, NaivePotential, NaiveTransitionPotential, SubgoalSeries, SubgoalShaping,
)
from srs_torchrl.shaping.potentials import NaiveEntryBonus
from srs_torchrl.shaping.subgoal_file import parse_subgoal_doc

GAMMA = 0.9


class Drift(gym.Env):
    """A point on [-1, 1]^2 that moves 0.1 per step (+x, +y, -x, -y) from (-0.9, -0.9); the
    episode terminates in the corner x, y > 0.8."""

    observation_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
    action_space = spaces.Discrete(4)
    MOVES = np.array([[0.1, 0.0], [0.0, 0.1], [-0.1, 0.0], [0.0, -0.1]], np.float32)

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.p = np.array([-0.9, -0.9], np.float32)
        return self.p.copy(), {}

    def step(self, action):
        self.p = np.clip(self.p + self.MOVES[int(action)], -1.0, 1.0).astype(np.float32)
        done = bool((self.p > 0.8).all())
        return self.p.copy(), (1.0 if done else -0.01), done, False, {}


def drift(max_steps=60):
    return gym.wrappers.TimeLimit(Drift(), max_episode_steps=max_steps)


DRIFT_SUBGOALS = {"subgoals": [
    {"name": "middle", "kind": "box", "indices": [0], "low": [-0.25], "high": [0.25]},
    {"name": "near", "kind": "radius", "indices": [0, 1], "centre": [0.5, 0.5], "radius": 0.25},
    {"name": "corner", "kind": "box", "indices": [0, 1], "low": [0.75, 0.75], "high": [1.0, 1.0]},
]}


def frozen_lake(max_steps=100):
    return gym.make("FrozenLake-v1", is_slippery=False, max_episode_steps=max_steps)


def potentials(kind, eta=0.5, k=2):
    return {"counter": lambda: CounterPotential(eta), "naive": lambda: NaivePotential(eta),
            "transition": lambda: NaiveTransitionPotential(eta), "entry_bonus": lambda: NaiveEntryBonus(eta),
            "learned": lambda: LearnedPotential(eta, k + 1, lr=0.5)}[kind]()


def run_transform(gym_env, transform, actions, **wrapper_kw):
    """The transform over TorchRL's GymWrapper; resets after every done. Per step: shaped
    reward, env reward, count, potential (as float32 / int)."""
    env = TransformedEnv(GymWrapper(gym_env, categorical_action_encoding=True, **wrapper_kw), transform)
    td = env.reset(seed=0)
    out = []
    for a in actions:
        td["action"] = torch.tensor(a)
        td = env.step(td)
        nxt = td["next"]
        out.append((nxt["reward"].item(), nxt["env_reward"].item(), nxt["subgoal_count"].item(),
                    nxt["subgoal_potential"].item()))
        td = env.reset() if nxt["done"].item() else step_mdp(td)
    return out


def run_wrapper(env, actions):
    env.reset(seed=0)
    out = []
    for a in actions:
        _, reward, terminated, truncated, info = env.step(a)
        out.append((float(np.float32(reward)), float(np.float32(info["env_reward"])), info["subgoal_count"],
                    info["subgoal_potential"]))
        if terminated or truncated:
            env.reset()
    return out


def random_actions(n, p, seed=0):
    return np.random.default_rng(seed).choice(len(p), size=n, p=p).tolist()


@pytest.mark.parametrize("terminal_potential", ["zero", "authors"])
@pytest.mark.parametrize("kind", ["counter", "naive", "transition", "entry_bonus", "learned"])
def test_wrapper_equals_transform_on_frozen_lake(kind, terminal_potential):
    # down and right mostly: the walk reaches the subgoals, falls in holes, times out (100 steps)
    actions = random_actions(250, [0.1, 0.4, 0.4, 0.1])
    series = SubgoalSeries.ordered([[2, 10]])
    kw = dict(gamma=GAMMA, terminal_potential=terminal_potential)
    ref = run_transform(frozen_lake(), SubgoalShaping(series, potential=potentials(kind), **kw), actions)
    wrapper = SubgoalShapingWrapper(frozen_lake(), series, potential=potentials(kind), **kw)
    got = run_wrapper(wrapper, actions)
    assert got == ref
    assert max(c for _, _, c, _ in ref) == 2  # the walk achieved both subgoals


def test_wrapper_equals_transform_with_a_region_file_through_resets():
    actions = random_actions(500, [0.35, 0.35, 0.15, 0.15], seed=1)
    sf = parse_subgoal_doc(DRIFT_SUBGOALS, Drift.observation_space)
    ref = run_transform(drift(), sf.transform(CounterPotential(1.0), gamma=GAMMA), actions)
    got = run_wrapper(SubgoalShapingWrapper(drift(), sf.series, sf.achiever, CounterPotential(1.0), GAMMA), actions)
    assert got == ref
    counts = [c for _, _, c, _ in ref]
    assert max(counts) == 3 and counts.count(0) > 0  # all three, and episodes restarted from none


def test_wrapper_equals_transform_on_a_partial_order():
    doc = {"series": [{"order": "partial", "edges": [["middle", "corner"], ["near", "corner"]],
                       "subgoals": DRIFT_SUBGOALS["subgoals"]}]}
    sf = parse_subgoal_doc(doc, Drift.observation_space)
    actions = random_actions(200, [0.35, 0.35, 0.15, 0.15], seed=2)
    ref = run_transform(drift(), sf.transform(CounterPotential(1.0), gamma=GAMMA), actions)
    got = run_wrapper(SubgoalShapingWrapper(drift(), sf.series, sf.achiever, CounterPotential(1.0), GAMMA), actions)
    assert got == ref


def test_several_series_pick_their_row():
    series = SubgoalSeries.ordered([[2, 10], [1], [4, 8]], labels=[7, 8, 9])
    actions = random_actions(150, [0.1, 0.4, 0.4, 0.1])
    for row in range(3):
        one = SubgoalSeries.ordered([[[2, 10], [1], [4, 8]][row]])
        ref = run_transform(frozen_lake(), SubgoalShaping(one, potential=CounterPotential(0.5), gamma=GAMMA), actions)
        w = SubgoalShapingWrapper(frozen_lake(), series, potential=CounterPotential(0.5), gamma=GAMMA, series_index=row)
        assert w.label == 7 + row and run_wrapper(w, actions) == ref


# -- hand-computed terms --------------------------------------------------------------------
RIGHT, DOWN = 2, 1
PATH = [RIGHT, RIGHT, DOWN, DOWN, DOWN, RIGHT]  # states 1, 2, 6, 10, 14, 15 (the goal)


@pytest.mark.parametrize("terminal_potential, last", [("zero", 1.0 + 0.0 - 1.0), ("authors", 1.0 + 0.9 * 1.0 - 1.0)])
def test_shaping_terms_equal_the_hand_computed_ones(terminal_potential, last):
    env = SubgoalShapingWrapper(frozen_lake(), SubgoalSeries.ordered([[2, 10]]), potential=CounterPotential(0.5),
                                gamma=0.9, terminal_potential=terminal_potential)
    obs, info = env.reset(seed=0)
    assert (info["subgoal_count"], info["subgoal_potential"]) == (0, 0.0)
    rewards, counts = [], []
    for a in PATH:
        obs, reward, terminated, truncated, info = env.step(a)
        rewards.append(reward)
        counts.append(info["subgoal_count"])
        assert info["shaping"] == pytest.approx(reward - info["env_reward"])
    assert obs == 15 and terminated and not truncated
    # Phi = 0.5 * count: 0 -> 0 -> 0.5 -> 0.5 -> 1 -> 1 -> end; each term 0.9 * Phi' - Phi
    expected = [0.0, 0.9 * 0.5, 0.9 * 0.5 - 0.5, 0.9 * 1.0 - 0.5, 0.9 * 1.0 - 1.0, last]
    assert rewards == pytest.approx(expected, abs=1e-6)
    assert counts == [0, 1, 1, 2, 2, 2]


def test_a_truncation_keeps_the_next_potential_and_a_reset_restarts():
    env = SubgoalShapingWrapper(frozen_lake(max_steps=2), SubgoalSeries.ordered([[2, 10]]),
                                potential=CounterPotential(0.5), gamma=0.9)
    env.reset(seed=0)
    env.step(RIGHT)
    obs, reward, terminated, truncated, info = env.step(RIGHT)  # state 2, the first subgoal, at the time limit
    assert truncated and not terminated and reward == pytest.approx(0.9 * 0.5)  # not zeroed
    obs, info = env.reset()
    assert (info["subgoal_count"], info["subgoal_node"], info["subgoal_potential"]) == (0, 0, 0.0)


def test_a_start_state_subgoal_counts_at_the_reset():
    env = SubgoalShapingWrapper(frozen_lake(), SubgoalSeries.ordered([[0, 1]]), potential=CounterPotential(0.5),
                                gamma=0.9)
    _, info = env.reset(seed=0)
    assert (info["subgoal_count"], info["subgoal_potential"]) == (1, 0.5)
    _, reward, *_ = env.step(RIGHT)
    assert reward == pytest.approx(0.9 * 1.0 - 0.5)


def test_bad_use_is_refused():
    series = SubgoalSeries.ordered([[2, 10]])
    with pytest.raises(RuntimeError, match="call reset"):
        SubgoalShapingWrapper(frozen_lake(), series).step(0)
    with pytest.raises(ValueError, match="series_index=1"):
        SubgoalShapingWrapper(frozen_lake(), series, series_index=1)
    with pytest.raises(ValueError, match="terminal_potential='never'"):
        SubgoalShapingWrapper(frozen_lake(), series, terminal_potential="never")
    with pytest.raises(ValueError, match="one env needs one group"):
        SubgoalShapingWrapper(frozen_lake(), series, potential=LearnedPotential(1.0, 3, groups=2))
    with pytest.raises(ValueError, match="mismatched dims"):
        SubgoalShapingWrapper(drift(), series).reset(seed=0)
    with pytest.raises(KeyError, match="wrap the env in SubgoalPredicates"):
        SubgoalShapingWrapper(frozen_lake(), series, in_key="subgoal_flags").reset(seed=0)


def test_from_file_checks_the_file_against_the_space(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text("subgoals:\n  - {name: far, kind: box, indices: [0], low: [2.0], high: [3.0]}\n")
    with pytest.raises(ValueError, match=r"series 0, subgoal 1 'far': the box \[2, 3\] on index 0 is outside"):
        SubgoalShapingWrapper.from_file(drift(), path)


def test_stable_baselines3_ppo_trains_with_the_wrapper():
    sb3 = pytest.importorskip("stable_baselines3")
    env = SubgoalShapingWrapper(frozen_lake(), SubgoalSeries.ordered([[2, 10]]), potential=CounterPotential(0.1),
                                gamma=0.99)
    model = sb3.PPO("MlpPolicy", env, n_steps=64, batch_size=32, n_epochs=2, gamma=0.99, seed=0, device="cpu")
    model.learn(total_timesteps=256)
    assert model.num_timesteps >= 256


def test_the_readme_sb3_snippet_runs(capsys):
    pytest.importorskip("stable_baselines3")
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    code = re.search(r"<!-- snippet: gym-wrapper.*?-->\s*```python\n(.*?)```", text, re.S).group(1)
    exec(compile(code, "README.md", "exec"), {})
    assert capsys.readouterr().out.strip()


def test_subgoal_predicates_refuse_bad_input_and_fill_info():
    from srs_torchrl.gym import SubgoalPredicates

    with pytest.raises(ValueError, match="no predicates given"):
        SubgoalPredicates(frozen_lake(), [])
    with pytest.raises(ValueError, match=r"predicates \[1\] are not callable"):
        SubgoalPredicates(frozen_lake(), [lambda e, o, i: True, "has_key"])
    env = SubgoalPredicates(frozen_lake(), [lambda e, o, i: o == 1, lambda e, o, i: o == 2], info_key="flags")
    _, info = env.reset(seed=0)
    assert info["flags"].tolist() == [False, False]
    _, _, _, _, info = env.step(RIGHT)
    assert info["flags"].tolist() == [True, False]
    # flags of the wrong length for the file's subgoals: refused at the first reset
    doc = {"subgoals": [{"kind": "predicate", "predicate": "srs_torchrl.envs.minigrid_predicates:agent_at",
                         "args": {"x": x, "y": 1}} for x in (1, 2, 3)]}
    sf = parse_subgoal_doc(doc)
    with pytest.raises(ValueError, match="the flag entry has 2 values but the subgoals name 3 flags"):
        SubgoalShapingWrapper(env, sf.series, sf.achiever, in_key="flags").reset(seed=0)
