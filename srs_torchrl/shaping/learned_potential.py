"""The learned potential: a value over abstract states, trained online by an SMDP TD update.

For pick-and-place the paper shapes with a learned value of the subgoal progress instead of the
counter: "the input of the network was only the observation of subgoal achievement, and the
network learned from the discount accumulated reward until subgoal achievement", ``eta = 1``.
The abstract state ``z`` is the node of the subgoal series (0: none achieved, ``k``: subgoal
``k`` was the last one achieved), so ``V`` is a table ``[groups, K + 1]``: a network over a
one-hot input of ``K + 1`` values is such a table with shared initialisation, and the table is
its exact, cheap form. ``Phi(h) = eta * V(z(h))``.

The update is semi-Markov TD(0) over segments (Bradtke & Duff 1995; Sutton, Precup & Singh
1999): a segment starts when the episode starts (at the node of the reset state, which may
already achieve a subgoal) or a subgoal is achieved, and ends when the next subgoal is achieved
or the episode ends. With ``G = sum_{i<tau} gamma^i r_i`` the
discounted env reward over the segment's ``tau`` steps and ``z'`` the abstract state at its end,

    V(z) <- V(z) + lr * (G + gamma^tau * V(z') * [not terminated] - V(z))

(a truncation bootstraps, a termination does not). Segments of the envs of one group that end
on the same step and start from the same ``z`` are averaged into one update.
"""
from __future__ import annotations

import math

import torch

from srs_torchrl.shaping.potentials import Potential

__all__ = ["LearnedPotential"]


class LearnedPotential(Potential):
    """``Phi(h) = eta * V[g, z(h)]``: a per-group table over abstract states, learned online.

    ``SubgoalShaping`` calls :meth:`observe` on every env step with the env reward (not the
    shaped one) and :meth:`reset_segments` on resets; the update runs while ``learning`` is
    True (set it False to freeze the values, e.g. for test episodes; not ``nn.Module.eval``:
    ``TransformedEnv`` puts its transforms in eval mode). Envs map to groups run-major:
    with ``n`` envs and ``G`` groups, env ``b`` is in group ``b // (n // G)``; a batch
    ``[G, B, ...]`` of stored transitions maps row ``g`` to group ``g``. One group per
    independent run, so runs never share values.

    Args:
        eta: the scale of the potential.
        num_nodes: ``K + 1`` abstract states of a series of ``K`` subgoals.
        groups: how many independent tables (runs).
        lr: the step size of the SMDP TD update.
        init: the initial value of every abstract state.

    Examples:
        >>> p = LearnedPotential(eta=1.0, num_nodes=3, groups=1, lr=0.5)
        >>> node, nxt = torch.tensor([[0]]), torch.tensor([[1]])
        >>> p.observe(-torch.ones(1, 1), node, nxt, torch.tensor([[False]]), torch.tensor([[False]]), gamma=0.9)
        >>> p.values.tolist()  # V(0) <- 0 + 0.5 * (-1 + 0.9 * V(1) - V(0))
        [[-0.5, 0.0, 0.0]]
        >>> p(node, nxt, None).tolist()  # Phi of node 1
        [[0.0]]
    """

    stationary = False

    def __init__(self, eta: float, num_nodes: int, groups: int = 1, lr: float = 0.1, init: float = 0.0):
        super().__init__(eta)
        if num_nodes < 2:
            raise ValueError(f"num_nodes={num_nodes} must be >= 2 (no subgoal achieved, and at least one subgoal)")
        if groups < 1:
            raise ValueError(f"groups={groups} must be >= 1")
        if not (math.isfinite(lr) and 0.0 < lr <= 1.0):
            raise ValueError(f"lr={lr} must be in (0, 1]")
        if not math.isfinite(init):
            raise ValueError(f"init={init} must be finite")
        self.num_nodes, self.groups, self.lr = int(num_nodes), int(groups), float(lr)
        self.register_buffer("values", torch.full((groups, num_nodes), float(init)))
        # Per-env segment state, sized on the first step: discounted return so far, the discount
        # of the next reward, and the abstract state the segment started from (-1: opened by a
        # reset, it starts from the node of the next step, that of the reset state).
        self.register_buffer("seg_return", torch.zeros(0))
        self.register_buffer("seg_discount", torch.zeros(0))
        self.register_buffer("seg_start", torch.zeros(0, dtype=torch.long))
        self.updates = 0
        self.learning = True

    # -- the potential ----------------------------------------------------------------------
    def _grouped(self, node: torch.Tensor) -> torch.Tensor:
        flat = node.reshape(-1).long()
        if flat.numel() % self.groups:
            raise ValueError(f"{flat.numel()} abstract states do not split into {self.groups} groups")
        return flat.reshape(self.groups, -1)

    def forward(self, count, node, on_subgoal, advanced=None):
        idx = self._grouped(node)
        return (self.eta * self.values.gather(1, idx)).reshape(node.shape)

    # -- learning ---------------------------------------------------------------------------
    def _ensure(self, n: int, device) -> None:
        if self.seg_return.numel() != n:
            self.seg_return = torch.zeros(n, device=device)
            self.seg_discount = torch.ones(n, device=device)
            self.seg_start = torch.full((n,), -1, dtype=torch.long, device=device)

    def reset_segments(self, reset: torch.Tensor | None) -> None:
        """Drops the open segments of the envs being reset (all envs when ``reset`` is None)."""
        if reset is None:
            self.seg_return = torch.zeros(0, device=self.values.device)
            return
        n = reset.numel()
        self._ensure(n, reset.device)
        mask = reset.reshape(-1)
        self.seg_return = torch.where(mask, 0.0, self.seg_return)
        self.seg_discount = torch.where(mask, 1.0, self.seg_discount)
        self.seg_start = torch.where(mask, -1, self.seg_start)

    @torch.no_grad()
    def observe(self, reward, node, next_node, terminated, done, gamma: float) -> None:
        if not self.learning:
            return
        r = reward.reshape(-1).to(self.values.dtype)
        n = r.numel()
        self._ensure(n, r.device)
        next_node = next_node.reshape(-1).long()
        # A segment opened by a reset starts at the reset state's node (not 0 where the start
        # state achieves a subgoal): the node before this step.
        self.seg_start = torch.where(self.seg_start < 0, node.reshape(-1).long(), self.seg_start)
        terminated, done = terminated.reshape(-1).bool(), done.reshape(-1).bool()
        self.seg_return = self.seg_return + self.seg_discount * r
        self.seg_discount = self.seg_discount * gamma
        end = (next_node != node.reshape(-1).long()) | done
        if bool(end.any()):
            group = torch.arange(n, device=r.device) // (n // self.groups)
            boot = torch.where(terminated, 0.0, self.values[group, next_node])
            target = self.seg_return + self.seg_discount * boot
            error = target - self.values[group, self.seg_start]
            cell = (group * self.num_nodes + self.seg_start)[end]
            total = torch.zeros(self.values.numel(), device=r.device).index_add_(0, cell, error[end])
            count = torch.zeros(self.values.numel(), device=r.device).index_add_(0, cell, torch.ones_like(error[end]))
            self.values += (self.lr * total / count.clamp_min(1.0)).reshape(self.values.shape)
            self.updates += int(end.sum())
            self.seg_return = torch.where(end, 0.0, self.seg_return)
            self.seg_discount = torch.where(end, 1.0, self.seg_discount)
            self.seg_start = torch.where(end, torch.where(done, -1, next_node), self.seg_start)

    def bounds(self, reward_range: tuple[float, float], gamma: float) -> tuple[float, float]:
        """The range of ``Phi`` when rewards lie in ``reward_range`` (values are convex
        combinations of discounted returns and the initial value)."""
        lo, hi = reward_range
        horizon = 1.0 / (1.0 - gamma) if gamma < 1 else float("inf")
        init_lo, init_hi = float(self.values.min()), float(self.values.max())
        v_lo, v_hi = min(lo * horizon, init_lo, 0.0), max(hi * horizon, init_hi, 0.0)
        return self.eta * v_lo, self.eta * v_hi
