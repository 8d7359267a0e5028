"""Policy invariance, checked exactly: value iteration on the MDP over (state, subgoal node)."""
from __future__ import annotations

from dataclasses import dataclass

import torch

from srs_torchrl.shaping.series import SubgoalSeries

__all__ = ["ProductMDP", "product_mdp", "value_iteration"]


@dataclass
class ProductMDP:
    """A tabular MDP over ``(s, n)``: env state ``s`` and abstract subgoal state ``n``.

    ``P[x, a, y]`` transition probabilities, ``R[x, a, y]`` rewards (env reward plus the
    shaping term), ``terminal[y]`` whether ``y`` ends the episode; ``x = s * (K + 1) + n``.
    """

    P: torch.Tensor
    R: torch.Tensor
    terminal: torch.Tensor
    potential: torch.Tensor  # [X] Phi of each product state
    num_nodes: int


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

    Args:
        P: ``[S, A, S]`` env transition probabilities.
        env_reward: ``[S]`` reward for entering a state.
        terminal_states: ``[S]`` bool.
        series: one series over state ids (``num_series == 1``), or None for no shaping.
        eta, gamma: shaping scale and discount.
        potential: ``counter`` (eta * subgoals achieved) or ``naive`` (eta on subgoal states).
        terminal_potential: ``zero`` or ``authors`` (never zeroed), as in ``SubgoalShaping``.

    The start state's potential follows the product state (for ``naive`` it is ``eta`` when the
    start is a subgoal), where ``SubgoalShaping`` starts every episode at ``Phi = 0`` (an empty
    history); this shifts values at the start, never the greedy policy.

    Examples:
        >>> P = torch.zeros(2, 1, 2, dtype=torch.float64); P[:, 0, 1] = 1
        >>> m = product_mdp(P, torch.tensor([0.0, 1.0]), torch.tensor([False, True]), None, 0.0, 0.9)
        >>> m.P.shape
        torch.Size([2, 1, 2])
    """
    S, A, _ = P.shape
    if series is None:
        K = 0
        succ = torch.zeros(1, 1, dtype=torch.bool)
        centres = torch.empty(0, dtype=torch.long)
        depth = torch.zeros(1)
    else:
        if series.num_series != 1:
            raise ValueError(f"product_mdp takes one series, got {series.num_series}")
        K = series.num_subgoals
        succ = series.successors[0]
        centres = series.centres[0, :, 0].round().long()
        # Padding slots (a shorter series in a padded batch) are no subgoals: never hit.
        centres = torch.where(series.valid[0], centres, torch.full_like(centres, -1))
        depth = _depths(succ)
    nodes = K + 1
    X = S * nodes
    # next node for (node, next state): the first successor whose subgoal equals the state.
    next_node = torch.arange(nodes).unsqueeze(-1).expand(nodes, S).clone()
    if K:
        hit = centres.unsqueeze(-1) == torch.arange(S).unsqueeze(0)  # [K, S]
        for n in range(nodes):
            cand = succ[n, 1:].unsqueeze(-1) & hit  # [K, S]
            any_ = cand.any(0)
            first = cand.to(torch.uint8).argmax(0) + 1
            next_node[n] = torch.where(any_, first, next_node[n])
    on_subgoal = torch.zeros(S, dtype=torch.bool)
    if K:
        on_subgoal = (centres.unsqueeze(-1) == torch.arange(S)).any(0)
    s_idx = torch.arange(X) // nodes
    n_idx = torch.arange(X) % nodes
    # Phi of a product state, as SubgoalShaping computes it for the history that led there.
    if potential == "counter":
        phi = eta * depth[n_idx].double()
    elif potential == "naive":
        phi = eta * on_subgoal[s_idx].double()
    else:
        raise ValueError(f"potential={potential!r}: expected counter or naive")
    Pp = torch.zeros(X, A, X, dtype=torch.float64)
    Rp = torch.zeros(X, A, X, dtype=torch.float64)
    for x in range(X):
        s, n = int(s_idx[x]), int(n_idx[x])
        ys = torch.arange(S) * nodes + next_node[n]
        Pp[x, :, ys] = P[s].double()
        phi_next = phi[ys].clone()
        if terminal_potential == "zero":
            phi_next[terminal_states] = 0.0
        Rp[x, :, ys] = (env_reward.double() + gamma * phi_next - phi[x]).unsqueeze(0).expand(A, S)
    return ProductMDP(Pp, Rp, terminal_states[s_idx], phi, nodes)


def _depths(succ: torch.Tensor) -> torch.Tensor:
    """Subgoals on the path to each node.

    The counter counts the path actually taken, so (state, node) is a Markov state only when
    every path to a node has the same length; other partial orders are refused.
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
                         "(state, node) cannot carry the count; product_mdp supports such orders only "
                         "with equal path lengths")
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
