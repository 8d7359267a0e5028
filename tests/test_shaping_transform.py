"""SubgoalShaping: TorchRL's transform checklist, the bookkeeping, telescoping, bad input."""
from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import LazyTensorStorage, ReplayBuffer
from torchrl.envs import (
    Compose,
    ParallelEnv,
    SerialEnv,
    StepCounter,
    TransformedEnv,
    check_env_specs,
)

from srs_torchrl.envs import FourRoomsEnv
from srs_torchrl.shaping import (
    BoxAchiever,
    CounterPotential,
    ExactAchiever,
    NaivePotential,
    RadiusAchiever,
    SubgoalSeries,
    SubgoalShaping,
)

HALLWAYS = [25, 62]  # (3, 6) then (7, 9): the upper-right route to the goal


def make_transform(eta=0.5, gamma=0.9, series=None, **kw):
    series = SubgoalSeries.ordered([HALLWAYS]) if series is None else series
    return SubgoalShaping(series, potential=CounterPotential(eta), gamma=gamma, **kw)


def base_env(batch=1, slip=0.0, seed=0):
    return FourRoomsEnv(batch_size=[batch], slip=slip, seed=seed)


# -- TorchRL's TransformBase checklist -------------------------------------------------------
class TestTransformChecklist:
    def test_single_trans_env_check(self):
        env = TransformedEnv(base_env(3), Compose(StepCounter(20), make_transform()))
        check_env_specs(env)

    def test_serial_trans_env_check(self):
        env = SerialEnv(2, lambda: TransformedEnv(base_env(1), make_transform()))
        check_env_specs(env)

    def test_parallel_trans_env_check(self):
        env = ParallelEnv(2, lambda: TransformedEnv(base_env(1), make_transform()), mp_start_method="fork")
        try:
            check_env_specs(env)
        finally:
            env.close()

    def test_trans_serial_env_check(self):
        env = TransformedEnv(SerialEnv(2, lambda: base_env(1)), make_transform())
        check_env_specs(env)

    def test_trans_parallel_env_check(self):
        env = TransformedEnv(ParallelEnv(2, lambda: base_env(1), mp_start_method="fork"), make_transform())
        try:
            check_env_specs(env)
        finally:
            env.close()

    def test_transform_no_env(self):
        # Shaping needs the step/reset sequence: offline use is refused with a clear message.
        t = make_transform()
        with pytest.raises(RuntimeError, match="inside a TransformedEnv"):
            t(TensorDict({"observation": torch.tensor([25])}, [1]))

    def test_transform_compose(self):
        with pytest.raises(RuntimeError, match="inside a TransformedEnv"):
            Compose(make_transform())(TensorDict({"observation": torch.tensor([25])}, [1]))

    def test_transform_env(self):
        torch.manual_seed(0)
        # cells next to the start, so that a random walk of 30 steps achieves some of them
        series = SubgoalSeries.ordered([[10, 11, 1]])
        env = TransformedEnv(base_env(2), make_transform(eta=0.5, gamma=0.9, series=series))
        td = env.rollout(30, break_when_any_done=False)
        assert td["next", "subgoal_count"].max() > 0  # the check below is not vacuous
        assert td["next", "subgoal_count"].shape == (2, 30, 1)
        # shaped = env reward + gamma * Phi(s') - Phi(s), with Phi as the transform recorded it
        phi, phi_next = td["subgoal_potential"], td["next", "subgoal_potential"]
        phi_next = torch.where(td["next", "terminated"], torch.zeros_like(phi_next), phi_next)
        expected = td["next", "env_reward"] + 0.9 * phi_next - phi
        assert torch.allclose(td["next", "reward"], expected, atol=1e-6)
        assert torch.equal(phi_next, 0.5 * td["next", "subgoal_count"].float() * ~td["next", "terminated"])

    def test_transform_rb(self):
        # Shaped transitions go into a replay buffer like any other; the counter travels with them.
        env = TransformedEnv(base_env(2), make_transform())
        rb = ReplayBuffer(storage=LazyTensorStorage(100))
        rb.extend(env.rollout(10).reshape(-1))
        sample = rb.sample(4)
        assert ("next", "subgoal_count") in sample.keys(True)

    def test_transform_inverse(self):
        assert SubgoalShaping.invertible is False


# -- bookkeeping --------------------------------------------------------------------------
def deterministic_path(env, actions):
    """Steps a batch-1 env through ``actions``; returns the per-step tensordicts."""
    td = env.reset()
    out = []
    for a in actions:
        td["action"] = torch.tensor([a])
        td = env.step(td)
        out.append(td["next"].clone())
        td = td["next"]
    return out


# Deterministic route 0 -> 25 (hallway) -> ... -> 62 (hallway) -> 103 (goal): 20 steps.
RIGHT, DOWN, UP, LEFT = 1, 0, 2, 3
ROUTE = [DOWN, DOWN, RIGHT, RIGHT, RIGHT, RIGHT, RIGHT, RIGHT, RIGHT, RIGHT, DOWN, DOWN, DOWN, DOWN, DOWN,
         DOWN, DOWN, DOWN, RIGHT, RIGHT]


def test_route_reaches_goal_through_both_hallways():
    env = TransformedEnv(base_env(), make_transform())
    steps = deterministic_path(env, ROUTE)
    states = [s["observation"].item() for s in steps]
    assert 25 in states and 62 in states and states[-1] == 103
    assert steps[-1]["terminated"].item()


def test_counter_and_shaped_reward_by_hand():
    eta, gamma = 0.5, 0.9
    env = TransformedEnv(base_env(), make_transform(eta, gamma))
    steps = deterministic_path(env, ROUTE)
    states = [s["observation"].item() for s in steps]
    count, phi = 0, 0.0
    for t, s in enumerate(steps):
        if count < 2 and states[t] == HALLWAYS[count]:
            count += 1
        terminal = states[t] == 103
        phi_next = 0.0 if terminal else eta * count  # terminal potential 0 by default
        expected = (1.0 if terminal else 0.0) + gamma * phi_next - phi
        assert s["subgoal_count"].item() == count
        assert s["reward"].item() == pytest.approx(expected, abs=1e-6), t
        assert s["env_reward"].item() == (1.0 if terminal else 0.0)
        phi = eta * count


def test_order_matters():
    # Series (62, 25): 25 is visited first but only counts after 62.
    env = TransformedEnv(base_env(), make_transform(series=SubgoalSeries.ordered([[62, 25]])))
    steps = deterministic_path(env, ROUTE)
    assert max(s["subgoal_count"].item() for s in steps) == 1


def test_authors_terminal_potential_is_not_zeroed():
    eta, gamma = 0.5, 0.9
    env = TransformedEnv(base_env(), make_transform(eta, gamma, terminal_potential="authors"))
    last = deterministic_path(env, ROUTE)[-1]
    # At the goal: r + gamma * eta * 2 - eta * 2
    assert last["reward"].item() == pytest.approx(1.0 + gamma * 1.0 - 1.0, abs=1e-6)


def test_telescoping_of_discounted_shaping():
    """sum_t gamma^t F_t = gamma^T Phi_T - Phi_0 with Phi_T = 0 at termination."""
    eta, gamma = 0.3, 0.95
    env = TransformedEnv(base_env(), make_transform(eta, gamma))
    steps = deterministic_path(env, ROUTE)
    F = torch.tensor([s["reward"].item() - s["env_reward"].item() for s in steps], dtype=torch.float64)
    disc = gamma ** torch.arange(len(F), dtype=torch.float64)
    assert (disc * F).sum().item() == pytest.approx(0.0, abs=1e-5)  # terminated: Phi_T = 0, Phi_0 = 0
    # Truncated before the goal: the sum is gamma^T * Phi_T (bootstrapped, not zeroed).
    part = steps[:15]
    F = torch.tensor([s["reward"].item() - s["env_reward"].item() for s in part], dtype=torch.float64)
    T = len(part)
    expected = gamma**T * eta * part[-1]["subgoal_count"].item()
    assert (disc[:T] * F).sum().item() == pytest.approx(expected, abs=1e-5)


def test_naive_potential_pays_on_subgoal_states_only():
    eta, gamma = 0.5, 1.0
    series = SubgoalSeries.ordered([HALLWAYS])
    env = TransformedEnv(base_env(), SubgoalShaping(series, potential=NaivePotential(eta), gamma=gamma))
    steps = deterministic_path(env, ROUTE)
    states = [s["observation"].item() for s in steps]
    for t, s in enumerate(steps):
        on = states[t] in HALLWAYS
        was = t > 0 and states[t - 1] in HALLWAYS
        F = s["reward"].item() - s["env_reward"].item()
        assert F == pytest.approx(eta * on - eta * was, abs=1e-6)


def test_partial_reset_resets_only_masked_envs():
    env = TransformedEnv(base_env(2), Compose(StepCounter(100), make_transform()))
    td = env.reset()
    for a in ROUTE[:4]:  # both envs pass hallway 25? no: 4 steps reach cell (3, 3)
        td["action"] = torch.tensor([a, a])
        td = env.step(td)["next"]
    for a in ROUTE[4:8]:
        td["action"] = torch.tensor([a, a])
        td = env.step(td)["next"]
    assert td["subgoal_count"].flatten().tolist() == [1, 1]
    td["_reset"] = torch.tensor([[True], [False]])
    out = env.reset(td)
    assert out["subgoal_count"].flatten().tolist() == [0, 1]
    assert out["subgoal_potential"].flatten().tolist() == [0.0, 0.5]
    assert out["observation"].tolist() == [0, td["observation"][1].item()]


def test_per_env_series():
    series = SubgoalSeries.ordered([[1], [10]])  # env 0 wants cell 1, env 1 cell 10
    env = TransformedEnv(base_env(2), make_transform(series=series))
    td = env.reset()
    td["action"] = torch.tensor([RIGHT, RIGHT])  # both go to state 1
    nxt = env.step(td)["next"]
    assert nxt["subgoal_count"].flatten().tolist() == [1, 0]


def test_branching_series_follows_one_path():
    # SubgoalSeries.branching: the old partial_order. 0 -> {A or B} -> C: A = 10 (down), B = 1 (right), C = 11.
    series = SubgoalSeries.branching([[10], [1], [11]], edges=[(0, 2), (1, 2)])
    env = TransformedEnv(base_env(), make_transform(eta=1.0, gamma=1.0, series=series))
    steps = deterministic_path(env, [RIGHT, DOWN])  # 0 -> 1 (B) -> 11 (C)
    assert [s["subgoal_count"].item() for s in steps] == [1, 2]
    assert [s["subgoal_node"].item() for s in steps] == [2, 3]
    # After A, only A's successor C can count: B is never credited, and C counts after A alone.
    steps = deterministic_path(env, [DOWN, RIGHT, UP, DOWN])  # 0 -> 10 (A) -> 11 (C) -> 1 (B) -> 11
    assert [s["subgoal_count"].item() for s in steps] == [1, 2, 2, 2]


def test_partial_order_counts_a_subgoal_once_all_its_predecessors_are_achieved():
    """Issue 15, part 5: edges A -> C and B -> C, visiting A, B, C (a valid order) gives counts
    [1, 2, 3] (it gave [1, 1, 2] when the abstract state was the last subgoal achieved)."""
    eta, gamma = 0.5, 0.9
    series = SubgoalSeries.partial_order([[10], [11], [12]], edges=[(0, 2), (1, 2)])  # A, B, C
    env = TransformedEnv(base_env(), make_transform(eta=eta, gamma=gamma, series=series))
    steps = deterministic_path(env, [DOWN, RIGHT, RIGHT])  # 0 -> 10 (A) -> 11 (B) -> 12 (C)
    assert [s["subgoal_count"].item() for s in steps] == [1, 2, 3]
    assert [s["subgoal_node"].item() for s in steps] == [0b001, 0b011, 0b111]  # the set achieved
    assert [s["subgoal_potential"].item() for s in steps] == pytest.approx([0.5, 1.0, 1.5])
    F = [s["reward"].item() - s["env_reward"].item() for s in steps]
    assert F == pytest.approx([gamma * 0.5, gamma * 1.0 - 0.5, gamma * 1.5 - 1.0])
    # C before both its predecessors does not count; it does once A and B are achieved.
    series = SubgoalSeries.partial_order([[10], [1], [11]], edges=[(0, 2), (1, 2)])
    env = TransformedEnv(base_env(), make_transform(eta=1.0, gamma=1.0, series=series))
    steps = deterministic_path(env, [DOWN, RIGHT, UP, DOWN])  # 0 -> 10 (A) -> 11 (C) -> 1 (B) -> 11 (C)
    assert [s["subgoal_count"].item() for s in steps] == [1, 1, 2, 3]
    # B then A: the roots count in either order.
    steps = deterministic_path(env, [RIGHT, LEFT, DOWN, RIGHT])  # 0 -> 1 (B) -> 0 -> 10 (A) -> 11 (C)
    assert [s["subgoal_count"].item() for s in steps] == [1, 1, 2, 3]


def test_partial_order_node_spec_and_refusals():
    series = SubgoalSeries.partial_order([[10], [11], [12]], edges=[(0, 2), (1, 2)])
    env = TransformedEnv(base_env(2), Compose(StepCounter(20), make_transform(series=series)))
    assert env.observation_spec["subgoal_node"].space.high.flatten().tolist() == [7, 7]  # the set {A, B, C}
    assert env.observation_spec["subgoal_count"].space.high.flatten().tolist() == [3, 3]
    check_env_specs(env)
    ordered = TransformedEnv(base_env(), make_transform(series=SubgoalSeries.ordered([[10, 11, 12]])))
    assert ordered.observation_spec["subgoal_node"].space.high.flatten().tolist() == [3]
    from srs_torchrl.shaping import LearnedPotential

    with pytest.raises(ValueError, match="partial order"):
        SubgoalShaping(series, potential=LearnedPotential(1.0, num_nodes=4))
    with pytest.raises(ValueError, match="requires"):
        SubgoalSeries(series.centres, series.successors, series.labels, torch.tensor([[1, 0, 0]]))


def test_a_subgoal_at_the_start_state_counts_at_reset():
    """Issue 15, part 4: series [0, 1] on four-rooms (start state 0). Subgoal 0 is credited by
    the reset (h0 = [s0]), subgoal 1 counts when reached, and the first step's shaping is
    gamma * Phi(h1) - Phi(h0); on full and partial resets alike."""
    eta, gamma = 0.5, 0.9
    series = SubgoalSeries.ordered([[0, 1]])
    env = TransformedEnv(base_env(2), Compose(StepCounter(100), make_transform(eta, gamma, series=series)))
    td = env.reset()
    assert td["subgoal_count"].flatten().tolist() == [1, 1]
    assert td["subgoal_node"].flatten().tolist() == [1, 1]
    assert td["subgoal_potential"].flatten().tolist() == [eta, eta]
    td["action"] = torch.tensor([RIGHT, DOWN])  # env 0 reaches subgoal 1 (state 1), env 1 goes to 10
    out = env.step(td)["next"]
    assert out["subgoal_count"].flatten().tolist() == [2, 1]
    F = (out["reward"] - out["env_reward"]).flatten().tolist()
    assert F == pytest.approx([gamma * 2 * eta - eta, gamma * eta - eta])
    out["_reset"] = torch.tensor([[True], [False]])  # a partial reset: env 0 back to the start
    again = env.reset(out)
    assert again["subgoal_count"].flatten().tolist() == [1, 1]
    assert again["subgoal_potential"].flatten().tolist() == [eta, eta]
    # The naive potential: Phi(h0) = eta on a subgoal start state, so leaving it takes eta back.
    naive = TransformedEnv(base_env(), SubgoalShaping(series, potential=NaivePotential(eta), gamma=gamma))
    td = naive.reset()
    assert td["subgoal_potential"].item() == eta
    td["action"] = torch.tensor([DOWN])
    out = naive.step(td)["next"]
    assert out["reward"].item() - out["env_reward"].item() == pytest.approx(-eta)
    # One subgoal per step at the reset too: a partial order with two roots at the start counts one.
    dag = SubgoalSeries.partial_order([[0], [0], [1]], edges=[(0, 2)])
    env = TransformedEnv(base_env(), make_transform(eta, gamma, series=dag))
    td = env.reset()
    assert (td["subgoal_count"].item(), td["subgoal_node"].item()) == (1, 0b001)
    td["action"] = torch.tensor([UP])  # a wall: stays at 0, the second root counts now
    assert env.step(td)["next", "subgoal_count"].item() == 2


def test_partial_order_rejects_cycles():
    with pytest.raises(ValueError, match="cycle"):
        SubgoalSeries.partial_order([[1], [2]], edges=[(0, 1), (1, 0)])


def test_works_on_a_gym_env():
    pytest.importorskip("gymnasium")
    from torchrl.envs import GymEnv

    env = TransformedEnv(
        GymEnv("CartPole-v1"),
        SubgoalShaping(SubgoalSeries.ordered([[[0.0, 0.0]]]), achiever=RadiusAchiever(10.0, indices=[0, 2]),
                       potential=CounterPotential(1.0), gamma=0.99),
    )
    check_env_specs(env)
    td = env.rollout(3)
    assert td["next", "subgoal_count"][0].item() == 1  # any state is within radius 10 of 0


# -- achievers ------------------------------------------------------------------------------
def test_achievers():
    obs = torch.tensor([[0.5, 0.5, 1.0], [0.0, 0.0, 0.0]])
    centres = torch.tensor([[[0.52, 0.5], [0.0, 0.0]]])
    assert RadiusAchiever(0.04, indices=[0, 1])(obs, centres).tolist() == [[True, False], [False, True]]
    assert BoxAchiever([0.01, 0.01], indices=[0, 1])(obs, centres).tolist() == [[False, False], [False, True]]
    assert ExactAchiever(indices=[2])(obs, torch.tensor([[[1.0]]])).tolist() == [[True], [False]]


# -- bad input: a ValueError naming the value -------------------------------------------------
def test_empty_series():
    with pytest.raises(ValueError, match="empty"):
        SubgoalSeries.ordered([[]])
    with pytest.raises(ValueError, match="no subgoal series"):
        SubgoalSeries.ordered([])


def test_state_outside_env():
    t = make_transform(series=SubgoalSeries.ordered([[25, 104]]))
    with pytest.raises(ValueError, match="104"):
        TransformedEnv(base_env(), t).observation_spec


def test_radius_must_be_positive():
    for r in (0.0, -1.0):
        with pytest.raises(ValueError, match=f"radius={r}"):
            RadiusAchiever(r)


def test_mismatched_dims():
    series = SubgoalSeries.ordered([[[1.0, 2.0]]])  # a 2-d subgoal on a scalar-state env
    with pytest.raises(ValueError, match="mismatched dims"):
        TransformedEnv(base_env(), make_transform(series=series)).observation_spec


def test_series_count_must_match_batch():
    t = make_transform(series=SubgoalSeries.ordered([[1], [2], [3]]))
    env = TransformedEnv(base_env(2), t)
    with pytest.raises(ValueError, match="3 subgoal series"):
        env.rollout(2)


def test_bad_arguments():
    with pytest.raises(ValueError, match="terminal_potential"):
        make_transform(terminal_potential="never")
    with pytest.raises(ValueError, match="gamma=1.5"):
        make_transform(gamma=1.5)
    with pytest.raises(ValueError, match="eta=-1"):
        CounterPotential(-1.0)


def test_authors_naive_potential_pays_eta_on_the_achieving_step_only():
    """shaping=nrs shaping.variant=authors: Phi = eta on the step a new subgoal is achieved, 0 after
    (the authors' NaiveSRS), by hand on a deterministic walk right along the top row: 0 -> 1 -> 2 -> 3
    with the series [1, 2]."""
    from torchrl.envs import TransformedEnv

    from srs_torchrl.envs import FourRoomsEnv
    from srs_torchrl.shaping import SubgoalSeries, SubgoalShaping, make_potential

    eta, gamma = 0.5, 0.9
    env = TransformedEnv(FourRoomsEnv(batch_size=[1], slip=0.0), SubgoalShaping(
        SubgoalSeries.ordered([[1, 2]]), potential=make_potential("naive", eta, variant="authors"), gamma=gamma))
    td = env.reset()
    shaped = []
    for _ in range(3):
        td["action"] = torch.tensor([1])
        out = env.step(td)
        shaped.append(out["next", "reward"].item() - out["next", "env_reward"].item())
        td = env.step_mdp(out) if hasattr(env, "step_mdp") else out["next"]
    assert shaped == pytest.approx([gamma * eta, gamma * eta - eta, -eta])
    with pytest.raises(ValueError, match="naive potential"):
        make_potential("counter", eta, variant="authors")
