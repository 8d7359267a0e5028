"""Policy invariance on four-rooms as an MDP over (cell, subgoal count), by value iteration."""
from __future__ import annotations

import pytest
import torch

from srs_torchrl.envs import FourRoomsEnv
from srs_torchrl.shaping import SubgoalSeries
from srs_torchrl.shaping.invariance import product_mdp, value_iteration
from srs_torchrl.shaping.sources import paper_subgoal_file, read_subgoal_csv

GAMMA = 0.99


@pytest.fixture(scope="module")
def fourrooms():
    env = FourRoomsEnv(batch_size=[1])
    P = env.transition_matrix()
    terminal = torch.zeros(env.n_states, dtype=torch.bool)
    terminal[env.goal] = True
    return P, terminal.double(), terminal


def greedy(Q, terminal):
    keep = ~terminal
    return Q[keep].argmax(-1), Q[keep]


@pytest.mark.parametrize("row", [0, 3, 7])
@pytest.mark.parametrize("potential,eta", [("counter", 0.01), ("counter", 10.0), ("naive", 1.0)])
def test_shaping_leaves_the_greedy_policy_unchanged(fourrooms, row, potential, eta):
    P, reward, terminal = fourrooms
    human, _ = read_subgoal_csv(paper_subgoal_file("fourrooms", "human"), ["state"])
    series = SubgoalSeries(human.centres[row : row + 1], human.successors[row : row + 1], human.labels[row : row + 1])
    plain = product_mdp(P, reward, terminal, series, eta=0.0, gamma=GAMMA)
    shaped = product_mdp(P, reward, terminal, series, eta=eta, gamma=GAMMA, potential=potential)
    Q0, Q1 = value_iteration(plain, GAMMA), value_iteration(shaped, GAMMA)
    # Wiewiora / Ng: Q_shaped(x, a) = Q(x, a) - Phi(x), hence the same argmax.
    assert torch.allclose(Q1, Q0 - shaped.potential.unsqueeze(-1), atol=1e-8)
    a0, q0 = greedy(Q0, plain.terminal)
    a1, _ = greedy(Q1, shaped.terminal)
    top2 = q0.topk(2, -1).values
    clear = (top2[:, 0] - top2[:, 1]) > 1e-9  # ignore exact ties
    assert torch.equal(a0[clear], a1[clear])


def test_never_zeroed_terminal_potential_breaks_invariance_for_large_eta(fourrooms):
    # With Phi(goal) != 0 the shaping pays gamma*Phi at the goal: a counterexample, so the
    # check above is not vacuous.
    P, reward, terminal = fourrooms
    series = SubgoalSeries.ordered([[51, 88]])  # the lower-left route's hallways
    plain = product_mdp(P, reward, terminal, series, eta=0.0, gamma=GAMMA)
    authors = product_mdp(P, reward, terminal, series, eta=100.0, gamma=GAMMA, terminal_potential="authors")
    a0, _ = greedy(value_iteration(plain, GAMMA), plain.terminal)
    a1, _ = greedy(value_iteration(authors, GAMMA), authors.terminal)
    assert not torch.equal(a0, a1)


def test_padding_is_not_a_subgoal(fourrooms):
    P, reward, terminal = fourrooms
    padded = SubgoalSeries.ordered([[5], [7, 9]])
    row0 = SubgoalSeries(padded.centres[:1], padded.successors[:1], padded.labels[:1])
    m = product_mdp(P, reward, terminal, row0, eta=1.0, gamma=GAMMA, potential="naive")
    assert m.potential[0].item() == 0.0  # state 0 (the padding's centre) is no subgoal


def test_uneven_branching_series_are_refused(fourrooms):
    P, reward, terminal = fourrooms
    dag = SubgoalSeries.branching([[1], [2], [11]], edges=[(0, 1), (1, 2), (0, 2)])
    with pytest.raises(ValueError, match="paths of different lengths"):
        product_mdp(P, reward, terminal, dag, eta=1.0, gamma=GAMMA)
    # As a partial order the same DAG is fine: the abstract state is the set, the count its size.
    m = product_mdp(P, reward, terminal, SubgoalSeries.partial_order([[1], [2], [11]], [(0, 1), (1, 2), (0, 2)]),
                    eta=1.0, gamma=GAMMA)
    assert m.nodes.tolist() == [0b000, 0b001, 0b011, 0b111]


# Two roots, the start cell 0 and the hallway 25; the hallway 62 needs both (a small DAG: the
# product MDP has 104 cells x 5 sets).
SEVERAL_ROOTS = ([[0], [25], [62]], [(0, 2), (1, 2)])


@pytest.mark.parametrize("potential,eta", [("counter", 0.01), ("counter", 10.0), ("naive", 1.0)])
def test_partial_order_with_several_roots_is_invariant(fourrooms, potential, eta):
    """The product MDP over (cell, set of subgoals achieved) of a DAG with several roots: the
    shaped optimum is the unshaped one and Q_shaped + Phi = Q (``audit_series`` solves both)."""
    from srs_torchrl.audit import audit_series

    P, reward, terminal = fourrooms
    dag = SubgoalSeries.partial_order(*SEVERAL_ROOTS)
    m = product_mdp(P, reward, terminal, dag, eta=eta, gamma=GAMMA, potential=potential)
    # The abstract states are the sets closed under predecessors: {}, {0}, {1}, {0, 1}, {0, 1, 2}.
    assert m.nodes.tolist() == [0b000, 0b001, 0b010, 0b011, 0b111]
    if potential == "counter":  # Phi = eta * the size of the set
        assert m.potential[: m.num_nodes].tolist() == pytest.approx([0.0, eta, eta, 2 * eta, 3 * eta])
    # An episode starts in the history [0]: subgoal 0 (the start cell) is achieved.
    assert m.initial[0].item() == 1
    row = audit_series(P, reward, terminal, 0, dag, eta, GAMMA, potential, "zero")
    assert row["policy_agrees"] and row["states_differ"] == 0 and row["reachable_states_differ"] == 0
    assert row["max_q_deviation"] < 1e-8  # Q_shaped + Phi = Q on every non-terminal product state
    assert row["order"] == "partial" and row["edges"] == [[0, 2], [1, 2]] and row["abstract_states"] == 5
    assert row["v_start_shaped"] == pytest.approx(row["v_start"] - eta, abs=1e-8)  # Phi(h0) = eta


def test_start_state_subgoal_counts_in_the_product_mdp(fourrooms):
    """Issue 15, part 4, in the audit: series [0, 1] starts at node 1 (subgoal 0 is the start
    state), so the shaped start value is V - eta (it was V, from the unreachable node 0)."""
    from srs_torchrl.audit import audit_series

    P, reward, terminal = fourrooms
    series = SubgoalSeries.ordered([[0, 1]])
    m = product_mdp(P, reward, terminal, series, eta=1.0, gamma=GAMMA)
    assert m.initial[0].item() == 0 * m.num_nodes + 1 and m.initial[5].item() == 5 * m.num_nodes
    row = audit_series(P, reward, terminal, 0, series, 2.0, GAMMA, "counter", "zero")
    assert row["policy_agrees"] and row["v_start_diff"] == pytest.approx(2.0, abs=1e-8)
