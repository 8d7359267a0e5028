"""Policy invariance, checked exactly: value iteration on the MDP over (state, subgoal node)."""
from __future__ import annotations

from dataclasses import dataclass

import torch

from srs_torchrl.shaping.series import SubgoalSeries
from srs_torchrl.shaping.transform import advance_subgoals

__all__ = ["ProductMDP", "product_mdp", "value_iteration"]


@dataclass
class ProductMDP:
    """A tabular MDP over ``(s, n)``: env state ``s`` and abstract subgoal state ``n``.

    ``P[x, a, y]`` transition probabilities, ``R[x, a, y]`` rewards (env reward plus the
    shaping term), ``terminal[y]`` whether ``y`` ends the episode; ``x = s * num_nodes + i``,
    where ``nodes[i]`` is the abstract state (``SubgoalShaping``'s ``subgoal_node``) of index
    ``i``: ``0..K`` for an ordered or branching series, the reachable sets of achieved
    subgoals (bitmasks) for a partial order. ``initial[s]`` is the product state of the
    history ``[s]``, where an episode reset to ``s`` starts (``s`` may achieve a subgoal).
    """

    P: torch.Tensor
    R: torch.Tensor
    terminal: torch.Tensor
    potential: torch.Tensor  # [X] Phi of each product state
    num_nodes: int
    nodes: torch.Tensor  # [num_nodes] the abstract state of each node index
    initial: torch.Tensor  # [S] the product state an episode reset to s starts in


def product_mdp(
    P: torch.Tensor,
    env_reward: torch.Tensor,
    terminal_states: torch.Tensor,
    series: SubgoalSeries | None,
    eta: float,
    gamma: float,
    potential: str = "counter",
    terminal_potential: str = "zero",
) -> ProductMDP:
    """Builds the product MDP of a tabular env and one subgoal series (exact achiever).

    The abstract transitions are those of ``SubgoalShaping``: :func:`advance_subgoals` on the
    series' rule (ordered, branching or partial order), one subgoal per step at most.

    Args:
        P: ``[S, A, S]`` env transition probabilities.
        env_reward: ``[S]`` reward for entering a state.
        terminal_states: ``[S]`` bool.
        series: one series over state ids (``num_series == 1``), or None for no shaping.
        eta, gamma: shaping scale and discount.
        potential: ``counter`` (eta * subgoals achieved) or ``naive`` (eta on subgoal states).
        terminal_potential: ``zero`` or ``authors`` (never zeroed), as in ``SubgoalShaping``.

    The potential of a product state is that of every history leading there, as
    ``SubgoalShaping`` computes it, the start included (``initial``: the reset state's history
    counts a subgoal at the start state).

    Examples:
        >>> P = torch.zeros(2, 1, 2, dtype=torch.float64); P[:, 0, 1] = 1
        >>> m = product_mdp(P, torch.tensor([0.0, 1.0]), torch.tensor([False, True]), None, 0.0, 0.9)
        >>> m.P.shape
        torch.Size([2, 1, 2])
        >>> dag = SubgoalSeries.partial_order([[0], [1]], edges=[])  # two roots; state 0 is one
        >>> m = product_mdp(P, torch.tensor([0.0, 1.0]), torch.tensor([False, True]), dag, 1.0, 0.9)
        >>> m.nodes.tolist(), m.initial.tolist()  # sets {}, {0}, {1}, {0, 1}; [0] starts in {0}
        ([0, 1, 2, 3], [1, 6])
    """
    S, A, _ = P.shape
    states = torch.arange(S)
    if series is None:
        nodes_t = torch.zeros(1, dtype=torch.long)
        count = torch.zeros(1)
        next_idx = torch.zeros(1, S, dtype=torch.long)
        on_subgoal = torch.zeros(S, dtype=torch.bool)
    else:
        if series.num_series != 1:
            raise ValueError(f"product_mdp takes one series, got {series.num_series}")
        succ = series.successors[:1]
        requires = None if series.requires is None else series.requires[:1]
        centres = series.centres[0, :, 0].round().long()
        # Padding slots (a shorter series in a padded batch) are no subgoals: never hit.
        centres = torch.where(series.valid[0], centres, torch.full_like(centres, -1))
        hits = centres.unsqueeze(0) == states.unsqueeze(-1)  # [S, K]
        on_subgoal = hits.any(-1)

        def step(node: int) -> torch.Tensor:
            """``[S]`` the abstract state after entering each state from ``node``."""
            zeros = torch.zeros(S, dtype=torch.long)
            return advance_subgoals(hits, torch.full((S,), node, dtype=torch.long), zeros, succ, requires)[0]

        if requires is None:
            nodes = list(range(series.num_subgoals + 1))
            count = _depths(succ[0])
        else:
            nodes = _reachable_sets(step)
            # The counter counts the set: its size, whatever the order it was achieved in.
            count = torch.tensor([float(bin(v).count("1")) for v in nodes])
        index = {v: i for i, v in enumerate(nodes)}
        nodes_t = torch.tensor(nodes, dtype=torch.long)
        next_idx = torch.stack([torch.tensor([index[int(v)] for v in step(n).tolist()]) for n in nodes])
    num_nodes = nodes_t.numel()
    X = S * num_nodes
    s_idx = torch.arange(X) // num_nodes
    n_idx = torch.arange(X) % num_nodes
    # Phi of a product state, as SubgoalShaping computes it for the history that led there.
    if potential == "counter":
        phi = eta * count[n_idx].double()
    elif potential == "naive":
        phi = eta * on_subgoal[s_idx].double()
    else:
        raise ValueError(f"potential={potential!r}: expected counter or naive")
    Pp = torch.zeros(X, A, X, dtype=torch.float64)
    Rp = torch.zeros(X, A, X, dtype=torch.float64)
    for x in range(X):
        s, n = int(s_idx[x]), int(n_idx[x])
        ys = states * num_nodes + next_idx[n]
        Pp[x, :, ys] = P[s].double()
        phi_next = phi[ys].clone()
        if terminal_potential == "zero":
            phi_next[terminal_states] = 0.0
        Rp[x, :, ys] = (env_reward.double() + gamma * phi_next - phi[x]).unsqueeze(0).expand(A, S)
    initial = states * num_nodes + next_idx[0]  # node index 0 is the empty history
    return ProductMDP(Pp, Rp, terminal_states[s_idx], phi, num_nodes, nodes_t, initial)


def _reachable_sets(step) -> list[int]:
    """The sets of achieved subgoals (bitmasks) reachable from the empty one, sorted.

    ``step(node)`` gives the next abstract state on entering each env state; every state is
    taken as enterable (a superset of what the env reaches, so the product MDP is closed).
    """
    seen, frontier = {0}, [0]
    while frontier:
        node = frontier.pop()
        for v in set(step(node).tolist()) - seen:
            seen.add(v)
            frontier.append(v)
    return sorted(seen)


def _depths(succ: torch.Tensor) -> torch.Tensor:
    """Subgoals on the path to each node of an ordered or branching series.

    The counter counts the path actually taken, so (state, node) is a Markov state only when
    every path to a node has the same length; other branching series are refused (a partial
    order has no such limit: its abstract state is the set achieved, and the count its size).
    """
    nodes = succ.shape[0]
    longest = torch.zeros(nodes)
    shortest = torch.full((nodes,), float("inf"))
    shortest[0] = 0.0
    for _ in range(nodes):
        for i in range(nodes):
            for j in torch.nonzero(succ[i]).flatten().tolist():
                longest[j] = max(longest[j], longest[i] + 1)
                shortest[j] = min(shortest[j], shortest[i] + 1)
    reachable = torch.isfinite(shortest)
    uneven = reachable & (shortest != longest)
    if uneven.any():
        bad = (torch.nonzero(uneven).flatten() - 1).tolist()
        raise ValueError(f"subgoals {bad} are reachable by paths of different lengths: the MDP over "
                         "(state, node) cannot carry the count; product_mdp supports such branching "
                         "series only with equal path lengths (a partial order has no such limit)")
    return longest


def value_iteration(mdp: ProductMDP, gamma: float, tol: float = 1e-12, max_iter: int = 100_000) -> torch.Tensor:
    """Optimal ``Q[x, a]``; terminal states have value 0."""
    X, A, _ = mdp.P.shape
    V = torch.zeros(X, dtype=torch.float64)
    cont = (~mdp.terminal).double()
    for _ in range(max_iter):
        Q = (mdp.P * (mdp.R + gamma * (V * cont).unsqueeze(0).unsqueeze(0))).sum(-1)
        V_new = Q.max(-1).values
        if (V_new - V).abs().max() < tol:
            return Q
        V = V_new
    return Q
