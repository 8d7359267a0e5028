"""Achievers: the rule that says whether an observation achieves a subgoal."""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from torch import nn

from srs_torchrl.jit import njit

__all__ = ["Achiever", "ExactAchiever", "RadiusAchiever", "BoxAchiever", "make_achiever", "radius_hit_one"]


class Achiever(nn.Module):
    """Base class. ``forward(obs [N, D], centres [N or 1, K, d]) -> [N, K]`` bool.

    ``indices`` picks the observation dims compared with the subgoal (all dims by default).
    """

    def __init__(self, indices: Sequence[int] | None = None):
        super().__init__()
        self.indices = None if indices is None else [int(i) for i in indices]
        if self.indices is not None and len(self.indices) == 0:
            raise ValueError("indices is empty: name at least one observation dim, or pass None for all")

    def rows(self, index: torch.Tensor) -> Achiever:
        """This achiever for the envs ``index`` of its batch (per-env parameters indexed).

        The fused engine steps only the runs still learning; an achiever with one parameter
        per env (a radius per subgoal of every env) must follow that selection.
        """
        return self

    def select(self, obs: torch.Tensor) -> torch.Tensor:
        return obs if self.indices is None else obs[..., self.indices]

    def state_dim(self, obs_dim: int) -> int:
        """How many dims a subgoal centre must have for an observation of ``obs_dim`` dims."""
        if self.indices is None:
            return obs_dim
        bad = [i for i in self.indices if not -obs_dim <= i < obs_dim]
        if bad:
            raise ValueError(f"achiever indices {bad} are outside the observation's {obs_dim} dims")
        return len(self.indices)


class ExactAchiever(Achiever):
    """Achieved when the observation equals the subgoal state (discrete states).

    Examples:
        >>> ExactAchiever()(torch.tensor([[25.0], [3.0]]), torch.tensor([[[25.0], [62.0]]]))
        tensor([[ True, False],
                [False, False]])
    """

    def forward(self, obs: torch.Tensor, centres: torch.Tensor) -> torch.Tensor:
        x = self.select(obs).to(centres.dtype).unsqueeze(-2)  # [N, 1, d]
        return (x == centres).all(-1)


class RadiusAchiever(Achiever):
    """Achieved when the selected dims are strictly within ``radius`` (Euclidean) of the centre.

    ``radius`` is a float or a tensor broadcastable to ``[N, K]`` (one radius per subgoal).

    Examples:
        >>> a = RadiusAchiever(0.04, indices=[0, 1])
        >>> a(torch.tensor([[0.5, 0.5, 1.0, 0.0]]), torch.tensor([[[0.51, 0.5], [0.9, 0.2]]]))
        tensor([[ True, False]])
    """

    def __init__(self, radius: float | torch.Tensor, indices: Sequence[int] | None = None):
        super().__init__(indices)
        r = torch.as_tensor(radius, dtype=torch.float32)
        if not torch.isfinite(r).all() or (r <= 0).any():
            raise ValueError(f"radius={radius} must be finite and > 0")
        self.register_buffer("radius", r)

    def rows(self, index: torch.Tensor) -> RadiusAchiever:
        if self.radius.ndim < 2 or self.radius.shape[0] == 1:
            return self
        return RadiusAchiever(self.radius[index], self.indices)

    def forward(self, obs: torch.Tensor, centres: torch.Tensor) -> torch.Tensor:
        x = self.select(obs).to(centres.dtype).unsqueeze(-2)
        dist2 = ((x - centres) ** 2).sum(-1)
        return dist2 < self.radius.to(centres.dtype) ** 2


class BoxAchiever(Achiever):
    """Achieved when ``|obs[i] - centre[i]| <= half_width[i]`` for every selected dim.

    ``half_widths`` is a float, a ``[d]`` tensor or one broadcastable to ``[N, K, d]``; use
    ``inf`` for dims that a particular subgoal does not constrain.

    Examples:
        >>> a = BoxAchiever([0.07, 0.07], indices=[6, 7])
        >>> obs = torch.zeros(1, 25); obs[0, 6] = 0.05
        >>> a(obs, torch.zeros(1, 1, 2))
        tensor([[True]])
    """

    def __init__(self, half_widths: float | Sequence[float] | torch.Tensor, indices: Sequence[int] | None = None):
        super().__init__(indices)
        hw = torch.as_tensor(half_widths, dtype=torch.float32)
        if torch.isnan(hw).any() or (hw <= 0).any():
            raise ValueError(f"half_widths={half_widths} must be > 0")
        self.register_buffer("half_widths", hw)

    def rows(self, index: torch.Tensor) -> BoxAchiever:
        if self.half_widths.ndim < 3 or self.half_widths.shape[0] == 1:
            return self
        return BoxAchiever(self.half_widths[index], self.indices)

    def forward(self, obs: torch.Tensor, centres: torch.Tensor) -> torch.Tensor:
        x = self.select(obs).to(centres.dtype).unsqueeze(-2)
        return ((x - centres).abs() <= self.half_widths.to(centres.dtype)).all(-1)


def make_achiever(kind: str, radius=None, half_widths=None, indices=None) -> Achiever:
    """Builds an achiever from its config name: ``exact``, ``radius`` or ``box``."""
    if kind == "exact":
        return ExactAchiever(indices)
    if kind == "radius":
        if radius is None:
            raise ValueError("achiever 'radius' needs a radius")
        return RadiusAchiever(radius, indices)
    if kind == "box":
        if half_widths is None:
            raise ValueError("achiever 'box' needs half_widths")
        return BoxAchiever(half_widths, indices)
    raise ValueError(f"achiever={kind!r}: expected one of 'exact', 'radius', 'box'")


@njit
def radius_hit_one(obs, indices, centres, row, k, radius2, rrow):  # pragma: no cover - compiled
    """:class:`RadiusAchiever` for one run and subgoal ``k`` (its numba twin): whether the
    observed dims ``obs[indices]`` lie strictly within ``sqrt(radius2[rrow, k])`` of
    ``centres[row, k]``, in float32."""
    d2 = np.float32(0.0)
    for q in range(indices.shape[0]):
        diff = np.float32(obs[indices[q]]) - centres[row, k, q]
        d2 += diff * diff
    return d2 < radius2[rrow, k]
