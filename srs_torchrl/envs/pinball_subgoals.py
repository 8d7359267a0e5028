"""Where a pinball subgoal may lie: one geometric test, shared by the trainer and the collection app.

A pinball subgoal is a circle (a centre and a radius) on a :class:`~srs_torchrl.envs.pinball_map.PinballMap`.
:func:`subgoal_fit` says, per circle, whether it is free or why not (:data:`FIT_REASONS`):

- ``outside``: the centre is outside the unit square;
- ``inside``: the centre is inside a polygon (an obstacle or a wall);
- ``leaves``: the centre is free, but part of the circle lies outside the unit square;
- ``overlaps``: the centre is free, but the circle reaches into a polygon (closer than the radius
  to one of its edges).

With ``radius=0`` only the centre is tested: that is the trainer's check of a subgoal file
(:func:`~srs_torchrl.training.builders.check_pinball_subgoals`), which must keep accepting the
paper's shipped random series (three of their centres lie inside obstacles; it warns). The
collection app tests the whole circle (``radius`` = the subgoal's), so a participant cannot place
a circle that overlaps an obstacle or leaves the map. :func:`subgoals_free` is ``fit == "free"``;
for ``radius > 0`` it equals ``PinballMap.is_free(xy, margin=radius)``.
"""
from __future__ import annotations

import torch

from srs_torchrl.envs.pinball_map import PinballMap, _segment_distance, point_in_polygon

__all__ = ["FIT_REASONS", "subgoal_fit", "subgoals_free"]

#: The codes :func:`subgoal_fit` returns, by index: 0 is free, the others say why not.
FIT_REASONS = ("free", "outside", "inside", "leaves", "overlaps")


def subgoal_fit(pmap: PinballMap, centres: torch.Tensor, radius: float = 0.0) -> torch.Tensor:
    """Per circle, the index in :data:`FIT_REASONS` of whether it is free (0) or why not.

    Args:
        pmap: the map.
        centres: ``[..., 2]`` circle centres (map coordinates, y up).
        radius: the circles' radius; 0 tests the centres only.

    Returns:
        ``[...]`` long tensor of indices into :data:`FIT_REASONS` (the first reason that applies,
        in that order).

    Examples:
        >>> m = PinballMap.standard("simple")
        >>> xy = torch.tensor([[0.3, 0.75], [1.2, 0.5], [0.55, 0.85], [0.3, 0.03], [0.33, 0.9]], dtype=torch.float64)
        >>> [FIT_REASONS[i] for i in subgoal_fit(m, xy, radius=0.04).tolist()]
        ['free', 'outside', 'inside', 'leaves', 'overlaps']
        >>> [FIT_REASONS[i] for i in subgoal_fit(m, xy).tolist()]  # the centres only
        ['free', 'outside', 'inside', 'free', 'free']
    """
    if not radius >= 0.0:
        raise ValueError(f"radius={radius}: expected a circle radius >= 0")
    xy = torch.as_tensor(centres)
    if not xy.is_floating_point():
        xy = xy.to(torch.float64)
    fit = torch.zeros(xy.shape[:-1], dtype=torch.long)
    inside = torch.zeros_like(fit, dtype=torch.bool)
    near = torch.zeros_like(inside)
    for poly in pmap.polygons:
        inside = inside | point_in_polygon(xy, poly)
        if radius > 0.0:
            near = near | (_segment_distance(xy, poly) < radius)
    outside = ~((xy >= 0.0) & (xy <= 1.0)).all(-1)
    leaves = ~((xy >= radius) & (xy <= 1.0 - radius)).all(-1)
    # Later assignments lose to earlier reasons: fill from the last reason to the first.
    for code, hit in ((4, near), (3, leaves), (2, inside), (1, outside)):
        fit = torch.where(hit, torch.full_like(fit, code), fit)
    return fit


def subgoals_free(pmap: PinballMap, centres: torch.Tensor, radius: float = 0.0) -> torch.Tensor:
    """``[...]`` bool: True where the circle (``radius=0``: the centre) lies wholly in free space.

    Examples:
        >>> m = PinballMap.standard("simple")
        >>> subgoals_free(m, torch.tensor([[0.2, 0.9], [0.005, 0.5]])).tolist()
        [True, False]
    """
    return subgoal_fit(pmap, centres, radius) == 0
