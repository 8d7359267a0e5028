"""Pinball maps (Konidaris & Barto's text format) and free-space queries.

A map file has one statement per line (blank lines and ``#`` comments are skipped)::

    ball RADIUS
    target X Y RADIUS
    start X Y [X Y ...]
    polygon X1 Y1 X2 Y2 X3 Y3 [...]

Coordinates are in the unit square, y pointing up. Polygons are kept in file order (the
physics checks them in that order); the standard maps list the four walls first.
"""
from __future__ import annotations

import importlib.resources
import math
import os
from dataclasses import dataclass, field

import torch

__all__ = ["PinballMap", "STANDARD_MAPS", "point_in_polygon"]

#: The maps shipped in ``srs_torchrl/data/pinball/maps``; the paper used ``"simple"``.
STANDARD_MAPS = ("simple", "hard", "medium", "box", "empty")


def point_in_polygon(xy: torch.Tensor, polygon: torch.Tensor) -> torch.Tensor:
    """Even-odd (ray casting) point-in-polygon test, vectorised over points.

    Args:
        xy: ``[..., 2]`` points.
        polygon: ``[n, 2]`` vertices (the closing edge back to the first point is implied).

    Returns:
        ``[...]`` bool, True strictly inside (points exactly on an edge may go either way).

    Examples:
        >>> square = torch.tensor([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
        >>> point_in_polygon(torch.tensor([[0.5, 0.5], [1.5, 0.5]]), square).tolist()
        [True, False]
    """
    poly = polygon.to(dtype=xy.dtype, device=xy.device)
    x, y = xy[..., 0:1], xy[..., 1:2]  # [..., 1] against [n] edges
    x0, y0 = poly[:, 0], poly[:, 1]
    x1, y1 = poly.roll(-1, 0)[:, 0], poly.roll(-1, 0)[:, 1]
    straddles = (y0 > y) != (y1 > y)
    dy = torch.where(straddles, y1 - y0, torch.ones_like(y1 - y0))
    x_cross = x0 + (y - y0) * (x1 - x0) / dy
    crossings = (straddles & (x < x_cross)).sum(-1)
    return crossings % 2 == 1


def _segment_distance(xy: torch.Tensor, polygon: torch.Tensor) -> torch.Tensor:
    """``[...]`` distance from each point to the polygon's boundary (all edges, closed)."""
    poly = polygon.to(dtype=xy.dtype, device=xy.device)
    p0, p1 = poly, poly.roll(-1, 0)
    edge = p1 - p0  # [n, 2]
    diff = xy.unsqueeze(-2) - p0  # [..., n, 2]
    t = ((diff * edge).sum(-1) / (edge * edge).sum(-1)).clamp(0.0, 1.0)
    closest = p0 + edge * t.unsqueeze(-1)
    return (xy.unsqueeze(-2) - closest).norm(dim=-1).amin(-1)


def _is_wall(polygon: torch.Tensor) -> bool:
    """A wall spans the whole unit square along x or y (the standard maps' four borders)."""
    lo, hi = polygon.amin(0), polygon.amax(0)
    return bool(((lo <= 0.0) & (hi >= 1.0)).any())


@dataclass
class PinballMap:
    """A pinball map: ball size, target, start points and polygon obstacles.

    Attributes:
        ball_radius: radius ``r`` of the ball (also scales the physics step, ``v * r / 20``).
        target: ``(x, y)`` centre of the target circle.
        target_radius: the episode ends when the ball centre is strictly within it.
        start: ``[N, 2]`` float64 start points (one is drawn uniformly at each reset).
        polygons: ``[n_i, 2]`` float64 vertex tensors, in file order (walls first).
        source: where the map came from (file path or ``"<string>"``), for messages.

    Examples:
        >>> m = PinballMap.standard("simple")
        >>> m.ball_radius, m.target, m.target_radius, m.start.tolist()
        (0.02, (0.9, 0.2), 0.04, [[0.2, 0.9]])
        >>> len(m.polygons), m.n_walls
        (10, 4)
        >>> m.is_free(torch.tensor([[0.2, 0.9], [0.005, 0.5]])).tolist()
        [True, False]
    """

    ball_radius: float
    target: tuple[float, float]
    target_radius: float
    start: torch.Tensor
    polygons: list[torch.Tensor] = field(default_factory=list)
    source: str = "<string>"

    # -- construction -------------------------------------------------------------------
    @classmethod
    def standard(cls, name: str) -> "PinballMap":
        """One of the shipped maps: ``simple``, ``hard``, ``medium``, ``box`` or ``empty``."""
        if name not in STANDARD_MAPS:
            raise ValueError(f"unknown standard pinball map {name!r}: expected one of {STANDARD_MAPS}")
        try:
            data = importlib.resources.files("srs_torchrl.data")
        except (ModuleNotFoundError, TypeError):  # the data folder is not importable
            data = importlib.resources.files("srs_torchrl") / "data"
        resource = data / "pinball" / "maps" / f"{name}.cfg"
        return cls.from_text(resource.read_text(), source=f"{name}.cfg")

    @classmethod
    def from_file(cls, path: str | os.PathLike) -> "PinballMap":
        """Parses a map file (see the module docstring for the format)."""
        with open(path) as f:
            text = f.read()
        return cls.from_text(text, source=os.fspath(path))

    @classmethod
    def from_text(cls, text: str, source: str = "<string>") -> "PinballMap":
        """Parses a map from its text; errors raise ``ValueError`` naming ``source:line``.

        Examples:
            >>> m = PinballMap.from_text("ball 0.02\\ntarget 0.9 0.2 0.04\\nstart 0.2 0.9")
            >>> m.polygons
            []
            >>> PinballMap.from_text("ball 0.02\\ntarget 0.9 0.2 0.04\\nstart 0.2 0.9\\npolygon 0 0 1 1")
            Traceback (most recent call last):
            ...
            ValueError: <string>:4: a polygon needs at least 3 points (6 numbers), got 4 numbers
        """
        ball = target = start = None
        lines: dict[str, int] = {}
        polygons: list[torch.Tensor] = []
        polygon_lines: list[int] = []

        for lineno, raw in enumerate(text.splitlines(), start=1):
            line = raw.split("#", 1)[0].strip()
            if not line:
                continue
            keyword, *tokens = line.split()
            where = f"{source}:{lineno}"
            numbers = []
            for tok in tokens:
                try:
                    value = float(tok)
                except ValueError:
                    raise ValueError(f"{where}: expected a number after {keyword!r}, got {tok!r}") from None
                if not math.isfinite(value):
                    raise ValueError(f"{where}: expected a finite number after {keyword!r}, got {tok!r}")
                numbers.append(value)
            if keyword in ("ball", "target", "start") and keyword in lines:
                raise ValueError(f"{where}: duplicate {keyword!r} line (first on line {lines[keyword]})")
            if keyword == "ball":
                if len(numbers) != 1 or numbers[0] <= 0.0:
                    raise ValueError(f"{where}: expected 'ball RADIUS' with one positive number, got {tokens}")
                ball = numbers[0]
            elif keyword == "target":
                if len(numbers) != 3 or numbers[2] <= 0.0:
                    raise ValueError(
                        f"{where}: expected 'target X Y RADIUS' (3 numbers, RADIUS > 0), got {tokens}"
                    )
                if not all(0.0 <= c <= 1.0 for c in numbers[:2]):
                    raise ValueError(f"{where}: the target ({numbers[0]}, {numbers[1]}) is outside [0, 1]^2")
                target = numbers
            elif keyword == "start":
                if len(numbers) < 2 or len(numbers) % 2:
                    raise ValueError(
                        f"{where}: expected 'start X Y [X Y ...]' (an even number >= 2 of numbers), "
                        f"got {len(numbers)} numbers"
                    )
                if not all(0.0 <= c <= 1.0 for c in numbers):
                    raise ValueError(f"{where}: a start point is outside [0, 1]^2: {numbers}")
                start = torch.tensor(numbers, dtype=torch.float64).reshape(-1, 2)
            elif keyword == "polygon":
                if len(numbers) % 2:
                    raise ValueError(
                        f"{where}: a polygon needs x y pairs, got an odd count of {len(numbers)} numbers"
                    )
                if len(numbers) < 6:
                    raise ValueError(
                        f"{where}: a polygon needs at least 3 points (6 numbers), got {len(numbers)} numbers"
                    )
                polygons.append(torch.tensor(numbers, dtype=torch.float64).reshape(-1, 2))
                polygon_lines.append(lineno)
            else:
                raise ValueError(
                    f"{where}: unknown keyword {keyword!r}: expected one of 'ball', 'target', 'start', 'polygon'"
                )
            lines[keyword] = lines.get(keyword, lineno)

        for keyword, value, form in (
            ("ball", ball, "ball RADIUS"),
            ("target", target, "target X Y RADIUS"),
            ("start", start, "start X Y [X Y ...]"),
        ):
            if value is None:
                raise ValueError(f"{source}: no {keyword!r} line: expected a line '{form}'")

        for poly, plineno in zip(polygons, polygon_lines):
            if _is_wall(poly):
                continue
            inside = point_in_polygon(start, poly)
            if inside.any():
                pt = start[inside.nonzero()[0, 0]].tolist()
                raise ValueError(
                    f"{source}:{lines['start']}: the start point ({pt[0]}, {pt[1]}) is inside the obstacle "
                    f"polygon on line {plineno}: expected a start in free space"
                )
        return cls(
            ball_radius=float(ball),
            target=(float(target[0]), float(target[1])),
            target_radius=float(target[2]),
            start=start,
            polygons=polygons,
            source=source,
        )

    # -- queries ------------------------------------------------------------------------
    @property
    def n_walls(self) -> int:
        """How many polygons are walls (spanning the whole square along x or y)."""
        return sum(_is_wall(p) for p in self.polygons)

    def is_free(self, xy: torch.Tensor, margin: float = 0.0) -> torch.Tensor:
        """True where a point is in free space.

        A point is free if it lies in ``[margin, 1 - margin]^2``, inside no polygon (walls
        included) and, for ``margin > 0``, at least ``margin`` away from every polygon edge.
        With ``margin = ball_radius`` these are the centres the ball can occupy without
        touching anything.

        Args:
            xy: ``[..., 2]`` points (any float dtype/device).
            margin: required clearance.

        Returns:
            ``[...]`` bool tensor.
        """
        xy = torch.as_tensor(xy)
        if not xy.is_floating_point():
            xy = xy.to(torch.float64)
        free = ((xy >= margin) & (xy <= 1.0 - margin)).all(-1)
        for poly in self.polygons:
            free = free & ~point_in_polygon(xy, poly)
            if margin > 0.0:
                free = free & (_segment_distance(xy, poly) >= margin)
        return free

    def edges(self, dtype=torch.float64, device=None) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """All polygon edges stacked and padded, for vectorised collision tests.

        Returns:
            start: ``[P, E, 2]`` first point of each edge (``E`` = most vertices of a polygon).
            vector: ``[P, E, 2]`` ``p[k+1] - p[k]``, including the closing edge.
            mask: ``[P, E]`` bool, False for padding.
        """
        n_poly = len(self.polygons)
        n_edge = max((p.shape[0] for p in self.polygons), default=1)
        start = torch.zeros(n_poly, n_edge, 2, dtype=torch.float64)
        vector = torch.zeros(n_poly, n_edge, 2, dtype=torch.float64)
        vector[..., 0] = 1.0  # harmless non-degenerate padding
        mask = torch.zeros(n_poly, n_edge, dtype=torch.bool)
        for i, p in enumerate(self.polygons):
            n = p.shape[0]
            start[i, :n] = p
            vector[i, :n] = p.roll(-1, 0) - p
            mask[i, :n] = True
        return start.to(dtype=dtype, device=device), vector.to(dtype=dtype, device=device), mask.to(device)
