"""Subgoal series as tensors: totally ordered chains and partial orders (DAGs)."""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import torch

__all__ = ["SubgoalSeries"]


@dataclass
class SubgoalSeries:
    """A batch of subgoal series, one per env (or one shared by all envs).

    A series is a graph over abstract states: node 0 is "no subgoal achieved yet", node ``k``
    (1..K) "subgoal ``k-1`` was the last one achieved". ``successors[n, i, j]`` says that from
    node ``i`` of series ``n`` achieving subgoal ``j - 1`` moves the agent to node ``j``. A
    totally ordered series is the chain 0 -> 1 -> ... -> K; a partial order is any DAG. Series
    of different lengths are padded; padded subgoals are unreachable.

    Attributes:
        centres: ``[N, K, d]`` the subgoal states (what the achiever compares the observation
            with); integer states are stored as float (exact up to 2**24).
        successors: ``[N, K + 1, K + 1]`` bool adjacency over abstract states.
        labels: ``[N]`` long, the series id of each row (e.g. the participant number).

    Examples:
        >>> s = SubgoalSeries.ordered([[25, 62], [51, 88]], labels=[10, 3])
        >>> s.centres.shape, s.num_series, s.lengths.tolist()
        (torch.Size([2, 2, 1]), 2, [2, 2])
        >>> s.repeat(3).labels.tolist()
        [10, 10, 10, 3, 3, 3]
    """

    centres: torch.Tensor
    successors: torch.Tensor
    labels: torch.Tensor

    def __post_init__(self):
        if self.centres.ndim != 3:
            raise ValueError(f"centres must be [N, K, d], got shape {tuple(self.centres.shape)}")
        n, k, _ = self.centres.shape
        if k == 0 or n == 0:
            raise ValueError("subgoal series is empty: give at least one subgoal per series")
        if self.successors.shape != (n, k + 1, k + 1):
            raise ValueError(
                f"successors must be [N, K+1, K+1] = {(n, k + 1, k + 1)}, got {tuple(self.successors.shape)}"
            )
        if self.labels.shape != (n,):
            raise ValueError(f"labels must be [N] = ({n},), got {tuple(self.labels.shape)}")
        if self.successors[:, :, 0].any():
            raise ValueError("node 0 (no subgoal achieved) cannot be a successor")
        empty = ~self.successors[:, 0].any(-1)
        if empty.any():
            bad = self.labels[empty].tolist()
            raise ValueError(f"subgoal series {bad} is empty: no subgoal can be achieved first")

    # -- constructors ----------------------------------------------------------------------
    @classmethod
    def ordered(cls, series: Sequence, labels: Sequence[int] | None = None) -> SubgoalSeries:
        """Totally ordered series from nested lists: ``series[n][k]`` is a state (scalar or vector).

        Series may have different lengths.
        """
        if len(series) == 0:
            raise ValueError("no subgoal series given: expected at least one series")
        rows = []
        for n, s in enumerate(series):
            t = torch.as_tensor(s, dtype=torch.float64)
            if t.numel() == 0:
                raise ValueError(f"subgoal series {n if labels is None else labels[n]} is empty")
            rows.append(t.reshape(t.shape[0], -1))
        dims = {r.shape[1] for r in rows}
        if len(dims) != 1:
            raise ValueError(f"subgoal series have mismatched state dimensions {sorted(dims)}")
        k = max(r.shape[0] for r in rows)
        d = dims.pop()
        centres = torch.zeros(len(rows), k, d, dtype=torch.float64)
        successors = torch.zeros(len(rows), k + 1, k + 1, dtype=torch.bool)
        for n, r in enumerate(rows):
            centres[n, : r.shape[0]] = r
            idx = torch.arange(r.shape[0])
            successors[n, idx, idx + 1] = True
        labels_t = torch.arange(len(rows)) if labels is None else torch.as_tensor(list(labels), dtype=torch.long)
        return cls(centres.float(), successors, labels_t)

    @classmethod
    def partial_order(
        cls, subgoals: Sequence, edges: Sequence[tuple[int, int]], label: int = 0
    ) -> SubgoalSeries:
        """One partially ordered series: ``edges`` (i, j) say subgoal ``i`` precedes ``j``.

        Subgoals without a predecessor can be achieved first. The potential of the counter
        counts the subgoals achieved along the path taken (the depth), not the node index.
        """
        t = torch.as_tensor(subgoals, dtype=torch.float64)
        if t.numel() == 0:
            raise ValueError("subgoal series is empty: give at least one subgoal")
        t = t.reshape(t.shape[0], -1)
        k = t.shape[0]
        successors = torch.zeros(1, k + 1, k + 1, dtype=torch.bool)
        has_pred = torch.zeros(k, dtype=torch.bool)
        for i, j in edges:
            for v in (i, j):
                if not 0 <= v < k:
                    raise ValueError(f"edge ({i}, {j}) names subgoal {v}: expected 0..{k - 1}")
            if i == j:
                raise ValueError(f"edge ({i}, {j}) is a self-loop")
            successors[0, i + 1, j + 1] = True
            has_pred[j] = True
        successors[0, 0, 1:] = ~has_pred
        # A cycle would let the counter grow without bound: reject it (Kahn's algorithm).
        adj = successors[0, 1:, 1:].clone()
        indeg = adj.sum(0)
        frontier = [v for v in range(k) if indeg[v] == 0]
        seen = 0
        while frontier:
            v = frontier.pop()
            seen += 1
            for w in torch.nonzero(adj[v]).flatten().tolist():
                indeg[w] -= 1
                if indeg[w] == 0:
                    frontier.append(w)
        if seen != k:
            raise ValueError(f"edges {list(edges)} contain a cycle: a partial order must be acyclic")
        return cls(t.float().unsqueeze(0), successors, torch.tensor([label]))

    # -- views -----------------------------------------------------------------------------
    @property
    def num_series(self) -> int:
        return self.centres.shape[0]

    @property
    def num_subgoals(self) -> int:
        return self.centres.shape[1]

    @property
    def state_dim(self) -> int:
        return self.centres.shape[2]

    @property
    def valid(self) -> torch.Tensor:
        """``[N, K]`` bool: which subgoal slots are real (not padding)."""
        return self.successors.any(1)[:, 1:]

    @property
    def lengths(self) -> torch.Tensor:
        """``[N]`` number of real subgoals per series."""
        return self.valid.sum(-1)

    def repeat(self, runs: int) -> SubgoalSeries:
        """Each series ``runs`` times in a row: env ``b`` gets series ``b // runs``."""
        if runs < 1:
            raise ValueError(f"runs={runs} must be >= 1")
        return SubgoalSeries(
            self.centres.repeat_interleave(runs, 0),
            self.successors.repeat_interleave(runs, 0),
            self.labels.repeat_interleave(runs, 0),
        )

    def to(self, device) -> SubgoalSeries:
        return SubgoalSeries(self.centres.to(device), self.successors.to(device), self.labels.to(device))
