"""Which subgoals of a series a learner can achieve at all: centres in obstacles or walls, flagged.

A subgoal nobody can achieve silently caps a series: shaping stops at the subgoal before it. The
paper's shipped pinball random series hold three such centres (``data/pinball/random_subgoals.csv``:
series 2 subgoal 1, series 6 subgoal 1, series 8 subgoal 2, inside obstacles of the simple map).
:func:`pinball_flags` checks each circle two ways: is its centre in free space (the issue's and
the trainer's test, :func:`srs_torchrl.training.builders.check_pinball_subgoals`), and can the
ball's centre get strictly inside the circle while the ball touches nothing (points of the disc
sampled on rings, each tested with ``PinballMap.is_free(margin=ball_radius)``). Four-rooms
subgoals are cells: :func:`fourrooms_flags` flags a state that is no free cell or that cannot be
reached from the start.

Example:
    >>> from srs_torchrl.envs.pinball_map import PinballMap
    >>> flags = pinball_flags(PinballMap.standard("simple"), {6: [(0.4447, 0.8109)], 0: [(0.2, 0.9)]}, 0.04)
    >>> [(f.series, f.order, f.centre_free, f.reachable) for f in flags]
    [(6, 1, False, False)]
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import torch

__all__ = ["SubgoalFlag", "fourrooms_flags", "pinball_flags", "flags_from_rows", "unachievable_series"]


@dataclass(frozen=True)
class SubgoalFlag:
    """A subgoal of a series that lies where the learner cannot (or can hardly) achieve it.

    Example:
        >>> SubgoalFlag(2, 1, (0.86, 0.34), "centre inside an obstacle", centre_free=False, reachable=True).why
        'centre inside an obstacle'
    """

    series: int
    order: int  # 1-based position in the series
    where: tuple
    why: str
    centre_free: bool
    reachable: bool  # can the agent get there at all (pinball: the ball strictly inside the circle)

    def text(self) -> str:
        loc = ", ".join(f"{v:.4g}" for v in self.where)
        reach = "reachable by the ball at its rim" if self.reachable else "not reachable"
        return f"series {self.series} subgoal {self.order} at ({loc}): {self.why}; {reach}"


def _disc_points(centre: torch.Tensor, radius: float, rings: int = 16, per_ring: int = 64) -> torch.Tensor:
    """Points of the open disc: its centre and ``rings`` circles of ``per_ring`` points inside it."""
    r = radius * torch.arange(1, rings + 1, dtype=torch.float64) / (rings + 1)
    a = torch.arange(per_ring, dtype=torch.float64) * (2 * math.pi / per_ring)
    ring = torch.stack([r[:, None] * torch.cos(a), r[:, None] * torch.sin(a)], -1).reshape(-1, 2)
    return torch.cat([centre[None], centre + ring])


def pinball_flags(pmap, series: Mapping[int, Sequence[Sequence[float]]], radius: float) -> list[SubgoalFlag]:
    """The subgoals (``{series label: [(x, y), ...]}`` in order) that are not plainly achievable."""
    out = []
    for label, centres in series.items():
        for k, xy in enumerate(centres):
            c = torch.tensor([float(xy[0]), float(xy[1])], dtype=torch.float64)
            centre_free = bool(pmap.is_free(c))
            reachable = bool(pmap.is_free(_disc_points(c, radius), margin=float(pmap.ball_radius)).any())
            if centre_free and reachable:
                continue
            why = "centre inside an obstacle or outside the walls" if not centre_free else \
                "centre free, but the ball cannot get inside the circle"
            out.append(SubgoalFlag(int(label), k + 1, (float(xy[0]), float(xy[1])), why, centre_free, reachable))
    return out


def fourrooms_flags(env, series: Mapping[int, Sequence[int]]) -> list[SubgoalFlag]:
    """The subgoal states that are no free cell of ``env`` or that the start cannot reach."""
    from srs_torchrl.shaping.sources import reachable_states

    reach = set(reachable_states(env.table.cpu(), env.start).tolist())
    out = []
    for label, states in series.items():
        for k, s in enumerate(states):
            s = int(s)
            if 0 <= s < env.n_states and s in reach:
                continue
            why = "not a free cell (in a wall or outside the map)" if not 0 <= s < env.n_states else \
                "not reachable from the start"
            out.append(SubgoalFlag(int(label), k + 1, (s,), why, centre_free=0 <= s < env.n_states, reachable=False))
    return out


def flags_from_rows(env_cfg: Mapping, rows: Sequence[Mapping]) -> list[SubgoalFlag]:
    """Flags for a job's ``subgoals.csv`` rows (``series, order`` and the state columns)."""
    by: dict[int, list] = {}
    for r in sorted(rows, key=lambda r: (int(r["series"]), int(r["order"]))):
        if env_cfg["name"] == "pinball":
            by.setdefault(int(r["series"]), []).append((float(r["x"]), float(r["y"])))
        else:
            by.setdefault(int(r["series"]), []).append(int(float(r["state"])))
    if env_cfg["name"] == "pinball":
        from srs_torchrl.training.builders import pinball_map

        radius = (env_cfg.get("achiever") or {}).get("radius") or 0.04  # the shipped files' radius column
        return pinball_flags(pinball_map(env_cfg.get("map", "simple")), by, float(radius))
    if env_cfg["name"] == "fourrooms":
        from omegaconf import OmegaConf

        from srs_torchrl.training.builders import build_base_env

        return fourrooms_flags(build_base_env(OmegaConf.create(dict(env_cfg)), 1, "cpu", 0), by)
    return []


def unachievable_series(flags: Sequence[SubgoalFlag]) -> list[int]:
    """The series with a subgoal whose centre lies in an obstacle or a wall (the sensitivity check's)."""
    return sorted({f.series for f in flags if not f.centre_free})
