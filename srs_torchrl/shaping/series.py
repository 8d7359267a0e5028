"""Subgoal series as tensors: totally ordered chains, branching paths and partial orders (DAGs)."""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import torch

__all__ = ["SubgoalSeries", "MAX_PARTIAL_ORDER_SUBGOALS"]

#: A partial order's abstract state is an int64 bitmask of the subgoals achieved (kept >= 0).
MAX_PARTIAL_ORDER_SUBGOALS = 62


@dataclass
class SubgoalSeries:
    """A batch of subgoal series, one per env (or one shared by all envs).

    Two kinds of series, told apart by ``requires``:

    - **paths** (``requires is None``: :meth:`ordered` and :meth:`branching`): the abstract
      state ``node`` is the last subgoal achieved (0: none yet, ``k``: subgoal ``k - 1``).
      ``successors[n, i, j]`` says that from node ``i`` of series ``n`` achieving subgoal
      ``j - 1`` moves the agent to node ``j``. A totally ordered series is the chain
      0 -> 1 -> ... -> K; a branching one any DAG over the nodes, of which the agent follows
      one path.
    - **partial orders** (:meth:`partial_order`): the abstract state ``node`` is the set of
      subgoals achieved, as the int64 bitmask ``sum_{k achieved} 2**k``; subgoal ``k`` can be
      achieved once every subgoal of the bitmask ``requires[n, k]`` (its predecessors) is.
      ``successors`` then holds the graph as given (node 0 -> the subgoals without a
      predecessor, ``i + 1 -> j + 1`` for each edge), for the report and ``valid``; the rule
      is ``requires``.

    In both, the count (the potential's input) is the number of subgoals achieved so far.
    Series of different lengths are padded; padded subgoals are unreachable.
    :func:`~srs_torchrl.shaping.transform.advance_subgoals` applies the rule of either kind.

    Attributes:
        centres: ``[N, K, d]`` the subgoal states (what the achiever compares the observation
            with); integer states are stored as float (exact up to 2**24).
        successors: ``[N, K + 1, K + 1]`` bool adjacency over abstract states (see above).
        labels: ``[N]`` long, the series id of each row (e.g. the participant number).
        requires: ``[N, K]`` int64 bitmasks of each subgoal's predecessors (partial orders),
            or None (paths).

    Examples:
        >>> s = SubgoalSeries.ordered([[25, 62], [51, 88]], labels=[10, 3])
        >>> s.centres.shape, s.num_series, s.lengths.tolist()
        (torch.Size([2, 2, 1]), 2, [2, 2])
        >>> s.repeat(3).labels.tolist()
        [10, 10, 10, 3, 3, 3]
        >>> p = SubgoalSeries.partial_order([[10], [1], [11]], edges=[(0, 2), (1, 2)])
        >>> p.requires.tolist(), p.max_node  # subgoal 2 needs subgoals 0 and 1 (bits 1 + 2)
        ([[0, 0, 3]], 7)
    """

    centres: torch.Tensor
    successors: torch.Tensor
    labels: torch.Tensor
    requires: torch.Tensor | None = None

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
        if self.requires is not None:
            if self.requires.shape != (n, k) or self.requires.dtype != torch.int64:
                raise ValueError(f"requires must be int64 [N, K] = {(n, k)}, got {self.requires.dtype} "
                                 f"{tuple(self.requires.shape)}")
            if k > MAX_PARTIAL_ORDER_SUBGOALS:
                raise ValueError(f"a partial order of {k} subgoals: at most {MAX_PARTIAL_ORDER_SUBGOALS} (the set "
                                 "of subgoals achieved is an int64 bitmask)")
            own = self.requires & (1 << torch.arange(k, device=self.requires.device))
            if (own != 0).any() or (self.requires < 0).any() or (self.requires >> k).any():
                raise ValueError("requires[n, k] must be a bitmask of other subgoals of the series (0..K-1, not k)")

    # -- constructors ----------------------------------------------------------------------
    @classmethod
    def ordered(cls, series: Sequence, labels: Sequence[int] | None = None) -> SubgoalSeries:
        """Totally ordered series from nested lists: ``series[n][k]`` is a state (scalar or vector).

        Series may have different lengths.

        Examples:
            >>> SubgoalSeries.ordered([[25, 62], [51]]).lengths.tolist()
            [2, 1]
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

        The abstract state is the set of subgoals achieved. A subgoal counts when every one of
        its predecessors has been achieved (and it has not been); subgoals without a
        predecessor can be achieved first, in any order. The count (what the counter potential
        scales) is the size of the set. At most one subgoal counts per step (the lowest index).

        Examples:
            >>> s = SubgoalSeries.partial_order([[10], [1], [11]], edges=[(0, 2), (1, 2)])
            >>> s.requires.tolist()  # A and B are roots; C requires both
            [[0, 0, 3]]
        """
        t, successors = cls._graph(subgoals, edges)
        k = t.shape[0]
        if k > MAX_PARTIAL_ORDER_SUBGOALS:
            raise ValueError(f"a partial order of {k} subgoals: at most {MAX_PARTIAL_ORDER_SUBGOALS}")
        requires = torch.zeros(1, k, dtype=torch.int64)
        for i, j in edges:
            requires[0, j] |= 1 << i
        return cls(t.float().unsqueeze(0), successors, torch.tensor([label]), requires)

    @classmethod
    def branching(
        cls, subgoals: Sequence, edges: Sequence[tuple[int, int]], label: int = 0
    ) -> SubgoalSeries:
        """One branching series: a path through the DAG ``edges`` ((i, j): ``j`` may follow ``i``).

        The abstract state is the last subgoal achieved; only its direct successors can count
        next, so the agent follows one path from a subgoal without a predecessor (what
        ``partial_order`` built before it became a true partial order). The count is the
        number of subgoals on the path taken.

        Examples:
            >>> s = SubgoalSeries.branching([[10], [1], [11]], edges=[(0, 2), (1, 2)])
            >>> s.successors[0].nonzero().tolist()  # 0 -> A, 0 -> B, A -> C, B -> C
            [[0, 1], [0, 2], [1, 3], [2, 3]]
        """
        t, successors = cls._graph(subgoals, edges)
        return cls(t.float().unsqueeze(0), successors, torch.tensor([label]))

    @staticmethod
    def _graph(subgoals: Sequence, edges: Sequence[tuple[int, int]]) -> tuple[torch.Tensor, torch.Tensor]:
        """The states ``[K, d]`` and the graph ``[1, K + 1, K + 1]`` of a DAG (node 0 -> roots)."""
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
        # A cycle would make its subgoals unreachable (a partial order) or let the counter grow
        # without bound (a branching path): reject it (Kahn's algorithm).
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
        return t, successors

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
    def is_partial_order(self) -> bool:
        """True when the abstract state is the set of subgoals achieved (``requires`` is set)."""
        return self.requires is not None

    @property
    def max_node(self) -> int:
        """The largest abstract state: ``K`` for a path, ``2**K - 1`` (all achieved) for a partial order."""
        k = self.num_subgoals
        return (1 << k) - 1 if self.is_partial_order else k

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
            None if self.requires is None else self.requires.repeat_interleave(runs, 0),
        )

    def to(self, device) -> SubgoalSeries:
        return SubgoalSeries(self.centres.to(device), self.successors.to(device), self.labels.to(device),
                             None if self.requires is None else self.requires.to(device))
