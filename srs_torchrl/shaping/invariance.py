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
    """Subgoals on the path to each node; a DAG node reachable by paths of different lengths
    takes the longest (the counter itself counts the path actually taken)."""
    nodes = succ.shape[0]
    depth = torch.zeros(nodes)
    for _ in range(nodes):
        for i in range(nodes):
            for j in torch.nonzero(succ[i]).flatten().tolist():
                depth[j] = max(depth[j], depth[i] + 1)
    return depth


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
