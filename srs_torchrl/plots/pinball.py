"""Pictures of the pinball domain: the map, start, target, a ball state and subgoal series.

The paper's figures of the participants' and the random subgoals are
``save_pinball_figure("human.png", subgoals="human")`` and ``subgoals="random"``. Figures are
made with ``matplotlib.figure.Figure`` (rendered by Agg), never through ``pyplot``, so no
global backend is switched and nothing opens a window. From the command line::

    python -m srs_torchrl.plots.pinball --subgoals human --out human.png
    python -m srs_torchrl.plots.pinball --map hard --state 0.5 0.5 1 -0.5 --out ball.png
"""
from __future__ import annotations

import argparse
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import torch
from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon

from srs_torchrl.envs.pinball_map import STANDARD_MAPS, PinballMap
from srs_torchrl.shaping.series import SubgoalSeries
from srs_torchrl.shaping.sources import paper_subgoal_file, read_subgoal_csv

__all__ = ["draw_pinball", "load_subgoals", "main", "save_pinball_figure"]

SubgoalsLike = SubgoalSeries | Mapping | Sequence | str | os.PathLike


def _as_map(map: PinballMap | str | os.PathLike) -> PinballMap:
    if isinstance(map, PinballMap):
        return map
    if isinstance(map, str) and map in STANDARD_MAPS:
        return PinballMap.standard(map)
    if Path(map).is_file():
        return PinballMap.from_file(map)
    raise ValueError(f"map={map!r}: expected a PinballMap, one of {STANDARD_MAPS} or a map file path")


def load_subgoals(subgoals: SubgoalsLike) -> tuple[list[int], list[torch.Tensor], list[torch.Tensor | None]]:
    """Subgoal series as ``(labels, [K_n, 2] centres, [K_n] radii or None)`` per series.

    ``subgoals`` is ``"human"`` / ``"random"`` (the paper's pinball files), a CSV path in the
    same schema (``series,order,x,y[,radius]``), a :class:`SubgoalSeries`, a mapping
    ``label -> points`` or a sequence of point lists (labelled 0, 1, ...).

    Examples:
        >>> labels, centres, radii = load_subgoals("human")
        >>> len(labels), centres[0].shape, [round(r, 6) for r in radii[0].tolist()]
        (10, torch.Size([2, 2]), [0.04, 0.04])
    """
    if isinstance(subgoals, (str, os.PathLike)):
        path = paper_subgoal_file("pinball", subgoals) if subgoals in ("human", "random") else Path(subgoals)
        try:
            series, extra = read_subgoal_csv(path, ["x", "y"], ("radius",))
        except ValueError as e:
            if "missing column" not in str(e) or "radius" not in str(e):
                raise
            series, extra = read_subgoal_csv(path, ["x", "y"])
        radius = extra.get("radius")
        labels, centres, radii = _from_series(series)
        if radius is not None:
            radii = [radius[n, : c.shape[0]] for n, c in enumerate(centres)]
        return labels, centres, radii
    if isinstance(subgoals, SubgoalSeries):
        return _from_series(subgoals)
    items = subgoals.items() if isinstance(subgoals, Mapping) else enumerate(subgoals)
    labels, centres = [], []
    for label, points in items:
        pts = torch.as_tensor(points, dtype=torch.float64).reshape(-1, 2)
        labels.append(int(label))
        centres.append(pts)
    return labels, centres, [None] * len(labels)


def _from_series(series: SubgoalSeries):
    valid = series.valid
    labels = series.labels.tolist()
    centres = [series.centres[n][valid[n]].double()[:, :2] for n in range(series.num_series)]
    return labels, centres, [None] * len(labels)


def draw_pinball(
    map: PinballMap | str | os.PathLike = "simple",
    state: Sequence[float] | torch.Tensor | None = None,
    subgoals: SubgoalsLike | None = None,
    ax: Axes | None = None,
    radius: float | None = None,
    numbers: bool = True,
    legend: bool = True,
    title: str | None = None,
) -> Axes:
    """Draws a pinball map on ``ax`` (a new figure's axes if None) and returns the axes.

    Obstacles are grey polygons (the walls darker), start points red crosses, the target a navy
    (hatched) circle of its radius. ``state`` (``[4]`` or ``[N, 4]``: x, y, xdot, ydot) draws the ball(s)
    at the ball radius with a velocity arrow. ``subgoals`` (see :func:`load_subgoals`) draws one
    colour per series: each subgoal a circle of its radius (``radius``, else the file's radius
    column, else the target's), numbered by its order and joined in order by a thin line.

    Examples:
        >>> ax = draw_pinball("simple", state=[0.2, 0.9, 1.0, 0.0], subgoals="human")
        >>> [float(v) for v in ax.get_xlim()], len(ax.patches) > 10
        ([0.0, 1.0], True)
    """
    pmap = _as_map(map)
    if ax is None:
        ax = Figure(figsize=(5, 5)).add_subplot()
    for poly in pmap.polygons:
        lo, hi = poly.amin(0), poly.amax(0)
        wall = bool(((lo <= 0.0) & (hi >= 1.0)).any())
        ax.add_patch(Polygon(poly.tolist(), closed=True, facecolor="0.35" if wall else "0.7",
                             edgecolor="0.2", linewidth=0.6, zorder=1))
    ax.add_patch(Circle(pmap.target, pmap.target_radius, facecolor="none", edgecolor="navy", hatch="////",
                        linewidth=1.8, zorder=4, label="target"))
    starts = pmap.start.tolist()
    ax.scatter([p[0] for p in starts], [p[1] for p in starts], marker="x", color="tab:red", s=50, zorder=4,
               label="start")
    if subgoals is not None:
        labels, centres, radii = load_subgoals(subgoals)
        cmap = colormaps["tab10"]
        for n, (label, pts, rad) in enumerate(zip(labels, centres, radii)):
            color = cmap(n % 10)
            if pts.shape[0] > 1:
                ax.plot(pts[:, 0].tolist(), pts[:, 1].tolist(), color=color, linewidth=0.8, alpha=0.6, zorder=2)
            for k, (x, y) in enumerate(pts.tolist()):
                r = radius if radius is not None else (float(rad[k]) if rad is not None else pmap.target_radius)
                ax.add_patch(Circle((x, y), r, facecolor=color, alpha=0.3, edgecolor=color, linewidth=1.0, zorder=3,
                                    label=f"series {label}" if k == 0 else None))
                if numbers:
                    ax.text(x, y, str(k + 1), ha="center", va="center", fontsize=6, color="black", zorder=5)
    if state is not None:
        s = torch.as_tensor(state, dtype=torch.float64).reshape(-1, 4)
        for i, (x, y, vx, vy) in enumerate(s.tolist()):
            ax.add_patch(Circle((x, y), pmap.ball_radius, facecolor="black", edgecolor="black", zorder=6,
                                label="ball" if i == 0 else None))
            if vx or vy:
                scale = 0.05  # arrow length per unit of velocity
                ax.arrow(x, y, vx * scale, vy * scale, width=0.003, color="black", length_includes_head=True,
                         zorder=6)
    ax.set_xlim(0.0, 1.0)
    ax.set_ylim(0.0, 1.0)
    ax.set_aspect("equal")
    ax.set_xticks([0.0, 0.5, 1.0])
    ax.set_yticks([0.0, 0.5, 1.0])
    if title:
        ax.set_title(title)
    if legend:
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False)
    return ax


def save_pinball_figure(path: str | os.PathLike, map: PinballMap | str | os.PathLike = "simple",
                        state=None, subgoals: SubgoalsLike | None = None, radius: float | None = None,
                        title: str | None = None, dpi: int = 150, legend: bool = True) -> Path:
    """Draws with :func:`draw_pinball` and writes the figure (format from the suffix: png, pdf, svg).

    Examples:
        >>> import tempfile
        >>> out = save_pinball_figure(Path(tempfile.mkdtemp()) / "random.png", subgoals="random")
        >>> out.read_bytes()[:4]
        b'\\x89PNG'
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = Figure(figsize=(6.2 if legend else 5.0, 5.0), layout="constrained")
    draw_pinball(map, state=state, subgoals=subgoals, ax=fig.add_subplot(), radius=radius, legend=legend,
                 title=title)
    fig.savefig(path, dpi=dpi)
    return path


def main(argv: Sequence[str] | None = None) -> Path:
    """The command line: ``python -m srs_torchrl.plots.pinball --subgoals human --out fig.png``."""
    p = argparse.ArgumentParser(prog="python -m srs_torchrl.plots.pinball", description=__doc__.split("\n")[0])
    p.add_argument("--map", default="simple", help=f"one of {', '.join(STANDARD_MAPS)} or a map file path")
    p.add_argument("--subgoals", default=None, help="human | random | a CSV path (series,order,x,y[,radius])")
    p.add_argument("--state", type=float, nargs=4, default=None, metavar=("X", "Y", "XDOT", "YDOT"))
    p.add_argument("--radius", type=float, default=None, help="subgoal circle radius (default: file, else target)")
    p.add_argument("--title", default=None)
    p.add_argument("--dpi", type=int, default=150)
    p.add_argument("--no-legend", action="store_true")
    p.add_argument("--out", required=True, help="output image (.png, .pdf, .svg)")
    a = p.parse_args(argv)
    try:
        return save_pinball_figure(a.out, a.map, state=a.state, subgoals=a.subgoals, radius=a.radius,
                                   title=a.title, dpi=a.dpi, legend=not a.no_legend)
    except ValueError as e:
        p.error(str(e))


if __name__ == "__main__":
    main()
