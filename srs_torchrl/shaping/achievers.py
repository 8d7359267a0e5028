"""Achievers: the rule that says whether an observation achieves a subgoal."""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from torch import nn

from srs_torchrl.jit import njit

__all__ = ["Achiever", "ExactAchiever", "RadiusAchiever", "BoxAchiever", "FlagAchiever", "RegionAchiever",
           "REGION_KINDS", "make_achiever", "radius_hit_one"]


def _contiguous_slice(indices: list[int]) -> slice | None:
    """``indices`` as a slice when they are consecutive and of one sign, else None."""
    first, last = indices[0], indices[-1]
    if indices != list(range(first, last + 1)) or (first < 0 <= last):
        return None
    return slice(first, None if last == -1 else last + 1)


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
        """``obs[..., indices]`` (the same values): a slice (a view) when the indices are contiguous,
        else ``index_select`` with an index tensor, both cached (a Python list indexes slowly)."""
        if self.indices is None:
            return obs
        cache = self.__dict__.get("_select_cache")
        if cache is None or cache[0] != self.indices:  # built again if ``indices`` is replaced or edited
            cache = (list(self.indices), _contiguous_slice(self.indices), {})
            self.__dict__["_select_cache"] = cache
        if cache[1] is not None:
            return obs[..., cache[1]]
        index = cache[2].get(obs.device)
        if index is None:
            index = cache[2][obs.device] = torch.tensor(cache[0], dtype=torch.long, device=obs.device)
        return obs.index_select(-1, index % obs.shape[-1] if min(cache[0]) < 0 else index)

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


#: The kinds of :class:`RegionAchiever`, in the order of their codes.
REGION_KINDS = ("exact", "box", "radius")


class RegionAchiever(Achiever):
    """One rule per subgoal: ``exact`` (equal), ``box`` (``low <= x <= high``) or ``radius``.

    The achiever of a subgoal file (:mod:`srs_torchrl.shaping.subgoal_file`), whose subgoals
    may be of different kinds and constrain different observation dims. ``indices`` is the
    union of the dims of all subgoals (the centres' ``d`` dims), and per subgoal:

    - ``kind`` ``[S, K]`` long, an index into :data:`REGION_KINDS`;
    - ``mask`` ``[S, K, d]`` bool, the dims the subgoal constrains (the others are ignored);
    - ``low``, ``high`` ``[S, K, d]`` the bounds of a box (inclusive, compared as given, so a
      value on the edge counts on both sides of the comparison);
    - ``radius`` ``[S, K]`` the radius of a ``radius`` subgoal (strictly within, as
      :class:`RadiusAchiever`), Euclidean over its masked dims.

    An exact or radius subgoal compares the observation with the series' centre; a box
    ignores the centre (the file puts the box's middle there, for display and spec checks).
    ``S`` is 1 (shared by all envs) or the number of envs.

    Examples:
        >>> kind = torch.tensor([[1, 2, 0]])  # box, radius, exact
        >>> mask = torch.tensor([[[True, False], [True, True], [False, True]]])
        >>> low = torch.tensor([[[-1.0, 0.0], [0.0, 0.0], [0.0, 0.0]]]); high = low + 0.5
        >>> a = RegionAchiever(kind, mask, low, high, torch.tensor([[1.0, 0.1, 1.0]]), indices=[0, 1])
        >>> centres = torch.tensor([[[-0.75, 0.0], [0.5, 0.5], [0.0, 3.0]]])
        >>> a(torch.tensor([[-0.5, 3.0], [0.55, 0.5]]), centres)
        tensor([[ True, False,  True],
                [False,  True, False]])
    """

    def __init__(self, kind: torch.Tensor, mask: torch.Tensor, low: torch.Tensor, high: torch.Tensor,
                 radius: torch.Tensor, indices: Sequence[int] | None = None):
        super().__init__(indices)
        kind, mask = torch.as_tensor(kind, dtype=torch.long), torch.as_tensor(mask, dtype=torch.bool)
        low, high = torch.as_tensor(low, dtype=torch.float32), torch.as_tensor(high, dtype=torch.float32)
        radius = torch.as_tensor(radius, dtype=torch.float32)
        if kind.ndim != 2 or mask.ndim != 3 or mask.shape[:2] != kind.shape:
            raise ValueError(f"kind must be [S, K] and mask [S, K, d], got {tuple(kind.shape)} and {tuple(mask.shape)}")
        if low.shape != mask.shape or high.shape != mask.shape or radius.shape != kind.shape:
            raise ValueError(f"low and high must be {tuple(mask.shape)} and radius {tuple(kind.shape)}, got "
                             f"{tuple(low.shape)}, {tuple(high.shape)} and {tuple(radius.shape)}")
        if ((kind < 0) | (kind >= len(REGION_KINDS))).any():
            raise ValueError(f"kind codes must index {REGION_KINDS}")
        if (high < low)[mask & (kind == 1).unsqueeze(-1)].any():
            raise ValueError("a box has high < low")
        if (~(radius > 0))[kind == 2].any():
            raise ValueError("a radius subgoal needs a radius > 0")
        for name, value in (("kind", kind), ("mask", mask), ("low", low), ("high", high), ("radius", radius)):
            self.register_buffer(name, value)

    def rows(self, index: torch.Tensor) -> RegionAchiever:
        if self.kind.shape[0] == 1:
            return self
        return RegionAchiever(self.kind[index], self.mask[index], self.low[index], self.high[index],
                              self.radius[index], self.indices)

    def forward(self, obs: torch.Tensor, centres: torch.Tensor) -> torch.Tensor:
        x = self.select(obs).to(centres.dtype).unsqueeze(-2)  # [N, 1, d]
        free = ~self.mask  # dims a subgoal does not constrain pass every test
        exact = ((x == centres) | free).all(-1)
        box = (((x >= self.low.to(centres.dtype)) & (x <= self.high.to(centres.dtype))) | free).all(-1)
        dist2 = torch.where(self.mask, (x - centres) ** 2, torch.zeros((), dtype=centres.dtype)).sum(-1)
        near = dist2 < self.radius.to(centres.dtype) ** 2
        return torch.where(self.kind == 0, exact, torch.where(self.kind == 1, box, near))


class FlagAchiever(Achiever):
    """Subgoal ``k`` is achieved when the flag its centre names is set: ``obs[..., centres[k]]``.

    The observation is a ``[N, F]`` vector of named predicates' values (the
    ``info["subgoal_flags"]`` of :class:`srs_torchrl.gym.SubgoalPredicates`, read into the
    tensordict by TorchRL's info dict reader); a subgoal's one-dim centre is the index of its
    flag, so series of different orders (or random ones, RSRS) share one flag vector.

    Args:
        num_flags: ``F``, the length of the flag vector (checked against the env's spec).

    Examples:
        >>> a = FlagAchiever(3)
        >>> flags = torch.tensor([[True, False, False], [True, True, False]])
        >>> a(flags, torch.tensor([[[1.0], [0.0]]]))  # subgoal 0 is flag 1, subgoal 1 is flag 0
        tensor([[False,  True],
                [ True,  True]])
    """

    def __init__(self, num_flags: int):
        super().__init__(None)
        if int(num_flags) < 1:
            raise ValueError(f"num_flags={num_flags} must be >= 1")
        self.num_flags = int(num_flags)

    def state_dim(self, obs_dim: int) -> int:
        if obs_dim != self.num_flags:
            raise ValueError(f"the flag entry has {obs_dim} values but the subgoals name {self.num_flags} flags")
        return 1

    def forward(self, obs: torch.Tensor, centres: torch.Tensor) -> torch.Tensor:
        flags = obs.reshape(obs.shape[0], -1).bool()
        # An index past the flags makes gather raise; the subgoal file checks them when it loads.
        which = centres[..., 0].long().expand(flags.shape[0], centres.shape[1])  # [N, K]
        return flags.gather(-1, which)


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
