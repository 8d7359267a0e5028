"""Property tests of SubgoalShaping on batched four-rooms, driven as a collector drives an env.

Random subgoal series (one per env, lengths 1-4, so shorter ones are padded; the start state
is a frequent subgoal), random branching series and partial orders (DAGs with one or several
roots), random eta and gamma, random action sequences, random partial resets (``td["_reset"]``
+ ``env.reset(td)``, on both of TorchRL's reset paths) and random time limits. Every step, and
every reset (the history ``h0 = [s0]``: a subgoal at the start state counts there), is checked
against a plain Python model of the subgoal counter; every episode against the telescoping
identity

    sum_t gamma^t (reward_t - env_reward_t) = gamma^T Phi_T - Phi_0,   Phi_0 = eta * count_0,

with ``Phi_T = 0`` when the episode terminated (``terminal_potential="zero"``; a truncation or a
reset keeps ``Phi_T = eta * count_T``).
"""
from __future__ import annotations

import math

import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from torchrl.envs import Compose, StepCounter, TransformedEnv
from torchrl.envs.utils import step_mdp

from srs_torchrl.envs import FourRoomsEnv
from srs_torchrl.shaping import CounterPotential, SubgoalSeries, SubgoalShaping


def _near_start(max_dist: int) -> list[int]:
    """States within ``max_dist`` deterministic moves of the start (so random walks reach them)."""
    table = FourRoomsEnv(batch_size=[1]).table
    seen, frontier = {0}, {0}
    for _ in range(max_dist):
        frontier = {int(s) for f in frontier for s in table[f].tolist()} - seen
        seen |= frontier
    return sorted(seen)


NEAR = _near_start(4)
CLOSE = _near_start(2)  # 0, 1, 2, 10, 11, 20: random walks of a few steps hit these often
STATE = st.one_of(st.sampled_from(CLOSE), st.sampled_from(NEAR), st.integers(0, 103))
SETTINGS = dict(max_examples=60, deadline=None)  # 60: a few seconds per property on one core


class Model:
    """The counter of an ordered or branching series as the docs define it: from node ``n``, a
    step whose next observation equals a successor's subgoal moves to the lowest-indexed such
    successor (one subgoal per step). A reset starts from node 0 and takes the reset
    observation as a step."""

    def __init__(self, successors: torch.Tensor, centres: list[int]):
        self.succ = successors.tolist()  # [K + 1][K + 1] bool
        self.centres = centres  # the real subgoals (no padding)

    def reset(self, obs: int):
        self.node, self.count = 0, 0
        self.step(obs)

    def step(self, obs: int):
        for j, c in enumerate(self.centres):
            if self.succ[self.node][j + 1] and c == obs:
                self.node, self.count = j + 1, self.count + 1
                return


class SetModel:
    """A partial order from its edges alone (no tensor of the series): the set of subgoals
    achieved; a step whose observation equals the subgoal of an unachieved ``j`` whose
    predecessors are all achieved adds ``j`` (the lowest such index; one per step)."""

    def __init__(self, centres: list[int], edges):
        self.centres = centres
        self.preds = [{i for i, jj in edges if jj == j} for j in range(len(centres))]

    def reset(self, obs: int):
        self.achieved: set[int] = set()
        self.step(obs)

    def step(self, obs: int):
        for j, c in enumerate(self.centres):
            if c == obs and j not in self.achieved and self.preds[j] <= self.achieved:
                self.achieved.add(j)
                return

    @property
    def count(self) -> int:
        return len(self.achieved)

    @property
    def node(self) -> int:  # the transform's encoding of the set
        return sum(1 << j for j in self.achieved)


def closed_count(visits: list[int], centres: list[int], edges) -> int:
    """The size of the largest set of subgoals closed under predecessors along the visit order
    (``visits[0]`` the reset state), for subgoals at distinct states: subgoal ``j`` is achieved
    at the first visit of its state after all its predecessors were (at most one per step, so
    strictly after), and the set achieved grows only so."""
    preds = [{i for i, jj in edges if jj == j} for j in range(len(centres))]
    when: dict[int, int] = {}
    changed = True
    while changed:
        changed = False
        for j, c in enumerate(centres):
            if j in when or not preds[j] <= when.keys():
                continue
            after = max((when[i] + 1 for i in preds[j]), default=0)
            t = next((t for t in range(after, len(visits)) if visits[t] == c), None)
            if t is not None:
                when[j] = t
                changed = True
    return len(when)


TABLE = FourRoomsEnv(batch_size=[1]).table.tolist()


def path(actions, b: int) -> list[int]:
    """States env ``b`` visits under ``actions`` with no slip and no reset."""
    s, out = 0, []
    for acts in actions:
        s = TABLE[s][acts[b]]
        out.append(s)
    return out


@st.composite
def on_path(draw, states: list[int]):
    """1-4 states of ``states`` in the order they are visited, and a goal visited after them."""
    ix = sorted(draw(st.lists(st.integers(0, len(states) - 1), min_size=1, max_size=4)))
    later = [s for s in states[ix[-1]:] if s != 0]
    return [states[i] for i in ix], later


@st.composite
def rollouts(draw, batch: int):
    steps = draw(st.integers(1, 40))
    actions = draw(st.lists(st.lists(st.integers(0, 3), min_size=batch, max_size=batch),
                            min_size=steps, max_size=steps))
    rate = draw(st.sampled_from([0, 1, 4]))  # partial resets with probability 0, 1/32 or 1/8 per env and step
    resets = draw(st.lists(st.lists(st.integers(0, 31).map(lambda x: x < rate), min_size=batch, max_size=batch),
                           min_size=steps, max_size=steps))
    return actions, resets


def drive(env, models, actions, resets, eta, gamma, terminal_potential, reset_style, start, lengths):
    """Steps ``env`` like a collector, checking the properties; returns the episodes seen."""
    B = len(models)
    td = env.reset()
    ep = [None] * B

    def open_episode(b, td):
        """The reset state's history: the models take it as a step, the transform must agree."""
        obs = td["observation"][b].item()
        m = models[b]
        m.reset(obs)
        assert obs == start
        assert td["subgoal_count"][b].item() == m.count and td["subgoal_node"][b].item() == m.node, (b, obs)
        assert math.isclose(td["subgoal_potential"][b].item(), eta * m.count, rel_tol=1e-6, abs_tol=1e-6)
        ep[b] = dict(T=0, disc=0.0, count=m.count, phi0=eta * m.count, visits=[obs])

    for b in range(B):
        open_episode(b, td)
    episodes = []

    def close(b, terminated):
        e = ep[b]
        phi_T = 0.0 if (terminated and terminal_potential == "zero") else eta * e["count"]
        expected = gamma ** e["T"] * phi_T - e["phi0"]
        tol = 1e-6 * (2 + eta * max(lengths[b], 1)) * (e["T"] + 1)
        assert math.isclose(e["disc"], expected, abs_tol=tol), (b, e, expected, terminated)
        episodes.append((e["T"], e["count"], terminated, e["visits"]))

    for t, (acts, rst) in enumerate(zip(actions, resets)):
        td["action"] = torch.tensor(acts)
        td = env.step(td)
        nxt = td["next"]
        obs = nxt["observation"].tolist()
        count = nxt["subgoal_count"].flatten().tolist()
        node = nxt["subgoal_node"].flatten().tolist()
        phi = nxt["subgoal_potential"].flatten().tolist()
        F = (nxt["reward"] - nxt["env_reward"]).flatten().double().tolist()
        env_r = nxt["env_reward"].flatten().tolist()
        terminated = nxt["terminated"].flatten().tolist()
        done = nxt["done"].flatten().tolist()
        for b in range(B):
            e, m = ep[b], models[b]
            before = m.count
            m.step(obs[b])
            # (b) monotone within the episode, at most one subgoal per step, bounded by the length.
            assert before <= count[b] <= before + 1 and count[b] <= lengths[b], (t, b, before, count[b])
            assert (count[b], node[b]) == (m.count, m.node), (t, b, obs[b], count[b], node[b], m.count, m.node)
            assert math.isclose(phi[b], eta * count[b], rel_tol=1e-6, abs_tol=1e-6)
            assert env_r[b] == (1.0 if terminated[b] else 0.0)
            e["disc"] += gamma ** e["T"] * F[b]
            e["T"] += 1
            e["count"] = count[b]
            e["visits"].append(obs[b])
        # A collector resets the done envs; we add random partial resets on top.
        mask = [done[b] or rst[b] for b in range(B)]
        for b in range(B):
            if mask[b]:
                close(b, bool(terminated[b]))
        carry = step_mdp(td)
        if not any(mask):
            td = carry
            continue
        before = {k: carry[k].clone() for k in ("subgoal_count", "subgoal_node", "subgoal_potential", "observation")}
        carry["_reset"] = torch.tensor(mask).unsqueeze(-1)
        if reset_style == "collector":  # what EnvBase.maybe_reset does
            td = env.reset(carry, select_reset_only=True)
        else:
            td = env.reset(carry)
        # (c) a reset env restarts from the start state's history whatever its neighbours do; the
        # others keep their values.
        m_t = torch.tensor(mask)
        for k in ("subgoal_count", "subgoal_node", "subgoal_potential"):
            v = td[k].flatten()
            assert torch.equal(v[~m_t], before[k].flatten()[~m_t]), (k, v, before[k], mask)
        for b in range(B):
            if mask[b]:
                open_episode(b, td)
        assert (td["observation"][m_t] == start).all()
        assert torch.equal(td["observation"][~m_t], before["observation"][~m_t])
        assert not td["done"][m_t].any()
    for b in range(B):  # unfinished episodes: truncated by the end of the rollout
        if ep[b]["T"]:
            close(b, False)
    return episodes


def make_env(series, B, eta, gamma, slip, seed, goal, terminal_potential, max_steps):
    base = FourRoomsEnv(batch_size=[B], slip=slip, goal=goal, seed=seed)
    shaping = SubgoalShaping(series, potential=CounterPotential(eta), gamma=gamma,
                             terminal_potential=terminal_potential)
    transforms = ([StepCounter(max_steps)] if max_steps else []) + [shaping]
    return TransformedEnv(base, Compose(*transforms))


GOAL = st.one_of(st.sampled_from([n for n in NEAR if n != 0]), st.just(103))  # a near goal terminates often
COMMON = dict(
    eta=st.floats(0.0, 10.0),
    gamma=st.floats(0.5, 1.0),
    slip=st.sampled_from([0.0, 1.0 / 3.0]),
    seed=st.integers(0, 2**31 - 1),
    terminal_potential=st.sampled_from(["zero", "authors"]),
    reset_style=st.sampled_from(["collector", "full"]),
    max_steps=st.one_of(st.none(), st.integers(1, 30)),  # a time limit: a truncation, not a termination
)


@settings(**SETTINGS)
@given(data=st.data(), batch=st.integers(1, 4), **COMMON)
def test_ordered_series_properties(data, batch, eta, gamma, slip, seed, terminal_potential, reset_style, max_steps):
    actions, resets = data.draw(rollouts(batch))
    # Some series are drawn along the path the actions take without slip or resets (so several
    # subgoals get achieved in order, and the goal after them), the others anywhere.
    per_env, goals = [], []
    for b in range(batch):
        if data.draw(st.booleans()):
            sg, later = data.draw(on_path(path(actions, b)))
            goals += later
        else:
            sg = data.draw(st.lists(STATE, min_size=1, max_size=4))
        per_env.append(sg)
    goal = data.draw(GOAL if not goals or data.draw(st.booleans()) else st.sampled_from(goals))
    series = SubgoalSeries.ordered(per_env)
    env = make_env(series, batch, eta, gamma, slip, seed, goal, terminal_potential, max_steps)
    models = [Model(series.successors[b], per_env[b]) for b in range(batch)]
    drive(env, models, actions, resets, eta, gamma, terminal_potential, reset_style, 0,
          [len(s) for s in per_env])


@st.composite
def dags(draw):
    """1-5 subgoals and a random DAG over them, its edges in a random topological order (so the
    lowest index is not always the first subgoal): often several roots."""
    k = draw(st.integers(1, 5))
    subgoals = draw(st.lists(STATE, min_size=k, max_size=k))
    order = draw(st.permutations(range(k)))  # order[0] first, ...
    pairs = [(order[i], order[j]) for i in range(k) for j in range(i + 1, k)]
    edges = [p for p in pairs if draw(st.booleans())]
    return subgoals, edges


def longest_path_nodes(k: int, edges) -> int:
    """Subgoals on the longest chain of the DAG."""
    best = [1] * k
    for _ in range(k):
        for i, j in edges:
            best[j] = max(best[j], best[i] + 1)
    return max(best)


def dag_setup(data, dag, batch):
    subgoals, edges = dag
    actions, resets = data.draw(rollouts(batch))
    goal = data.draw(GOAL)
    if data.draw(st.booleans()):  # subgoals along env 0's path (in a random order), the goal at its end
        visited = [0, *path(actions, 0)]
        subgoals = data.draw(st.lists(st.sampled_from(visited), min_size=len(subgoals), max_size=len(subgoals)))
        if visited[-1] != 0 and data.draw(st.booleans()):
            goal = visited[-1]
    return subgoals, edges, actions, resets, goal


@settings(**SETTINGS)
@given(data=st.data(), dag=dags(), batch=st.integers(1, 3), **COMMON)
def test_branching_series_count_the_path_taken(data, dag, batch, eta, gamma, slip, seed, terminal_potential,
                                               reset_style, max_steps):
    subgoals, edges, actions, resets, goal = dag_setup(data, dag, batch)
    series = SubgoalSeries.branching(subgoals, edges)  # one series shared by every env
    env = make_env(series, batch, eta, gamma, slip, seed, goal, terminal_potential, max_steps)
    models = [Model(series.successors[0], subgoals) for _ in range(batch)]
    longest = longest_path_nodes(len(subgoals), edges)
    episodes = drive(env, models, actions, resets, eta, gamma, terminal_potential, reset_style, 0,
                     [longest] * batch)
    # The count is the number of subgoals on the path taken (the model's), never more than the
    # longest chain (checked per step inside drive, with the bound `longest`).
    assert all(c <= longest for _, c, _, _ in episodes)


@settings(**SETTINGS)
@given(data=st.data(), dag=dags(), batch=st.integers(1, 3), **COMMON)
def test_partial_order_counts_the_set_achieved(data, dag, batch, eta, gamma, slip, seed, terminal_potential,
                                               reset_style, max_steps):
    subgoals, edges, actions, resets, goal = dag_setup(data, dag, batch)
    series = SubgoalSeries.partial_order(subgoals, edges)  # one series shared by every env
    env = make_env(series, batch, eta, gamma, slip, seed, goal, terminal_potential, max_steps)
    models = [SetModel(subgoals, edges) for _ in range(batch)]
    # Per step and reset inside drive: count = |set| and node = the set's bitmask (the model's),
    # Phi = eta * count, the count within [0, K] and up by at most one per step.
    episodes = drive(env, models, actions, resets, eta, gamma, terminal_potential, reset_style, 0,
                     [len(subgoals)] * batch)
    if len(set(subgoals)) == len(subgoals):  # distinct states: the closed-form reference applies
        for _, c, _, visits in episodes:
            assert c == closed_count(visits, subgoals, edges), (visits, subgoals, edges, c)
