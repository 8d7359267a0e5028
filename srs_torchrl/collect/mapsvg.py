"""The map with a participant's numbered subgoals as an SVG image, for the confirmation page.

Drawn on the server from the task's own data (the grid or the polygons the page's canvas drew),
so the confirmation needs no script and shows what was stored, not what the page remembers. The
colours are the task page's: walls and obstacles grey, start red, goal blue, subgoals green with
their number. Only presentation attributes are used (no ``style``), which the pages'
Content-Security-Policy allows.
"""
from __future__ import annotations

from srs_torchrl.collect.tasks import Task

__all__ = ["map_svg"]

SIZE = 520  # pixels, as the task page's canvas


def _svg(body: list[str], width: float, height: float, label: str) -> str:
    return (f'<svg id="saved-map" xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {width:g} {height:g}" '
            f'width="{width:g}" height="{height:g}" role="img" aria-label="{label}">'
            f"<title>{label}</title>" + "".join(body) + "</svg>")


def _subgoal(k: int, cx: float, cy: float, r: float, font: float, where: str) -> str:
    return (f'<g class="subgoal" data-order="{k}" data-where="{where}">'
            f'<circle cx="{cx:.2f}" cy="{cy:.2f}" r="{r:.2f}" fill="#228b22" fill-opacity="0.45" stroke="#1b6e1b" '
            f'stroke-width="2"/><text x="{cx:.2f}" y="{cy:.2f}" font-size="{font:.1f}" font-weight="bold" '
            f'font-family="sans-serif" text-anchor="middle" dominant-baseline="central">{k}</text></g>')


def map_svg(task: Task, subgoals: list[dict]) -> str:
    """The task's map with ``subgoals`` (as stored) numbered in order, as an inline ``<svg>`` element.

    Examples:
        >>> from srs_torchrl.collect.tasks import make_task
        >>> svg = map_svg(make_task("fourrooms"), [{"row": 6, "col": 2, "state": 51}])
        >>> svg.startswith('<svg id="saved-map"') and 'data-where="6,2"' in svg and '>1</text>' in svg
        True
    """
    data = task.page_data()
    n = len(subgoals)
    label = f"the map with your {n} subgoal{'s' if n != 1 else ''}, numbered in order"
    body = []
    if data["domain"] == "fourrooms":
        cell = SIZE / max(data["rows"], data["cols"])
        for r, row in enumerate(data["free"]):
            for c, free in enumerate(row):
                body.append(f'<rect x="{c * cell:.2f}" y="{r * cell:.2f}" width="{cell:.2f}" height="{cell:.2f}" '
                            f'fill="{"#ffffff" if free else "#333333"}" stroke="#cccccc" stroke-width="1"/>')
        for (r, c), color, text in ((data["start"], "#d62728", "S"), (data["goal"], "#1f4e9c", "G")):
            body.append(f'<rect x="{c * cell + 2:.2f}" y="{r * cell + 2:.2f}" width="{cell - 4:.2f}" '
                        f'height="{cell - 4:.2f}" fill="{color}"/><text x="{(c + 0.5) * cell:.2f}" '
                        f'y="{(r + 0.5) * cell:.2f}" font-size="{cell * 0.45:.1f}" font-weight="bold" fill="#ffffff" '
                        f'font-family="sans-serif" text-anchor="middle" dominant-baseline="central">{text}</text>')
        for k, g in enumerate(subgoals, start=1):
            r, c = int(g["row"]), int(g["col"])
            body.append(_subgoal(k, (c + 0.5) * cell, (r + 0.5) * cell, cell * 0.4, max(12.0, cell * 0.5), f"{r},{c}"))
        return _svg(body, cell * data["cols"], cell * data["rows"], label)
    if data["domain"] == "pinball":
        def pt(x: float, y: float) -> tuple[float, float]:  # map (y up) to picture (y down)
            return x * SIZE, (1.0 - y) * SIZE

        body.append(f'<rect x="0" y="0" width="{SIZE}" height="{SIZE}" fill="#ffffff"/>')
        for poly, wall in zip(data["polygons"], data["walls"]):
            points = " ".join("{:.2f},{:.2f}".format(*pt(x, y)) for x, y in poly)
            body.append(f'<polygon points="{points}" fill="{"#595959" if wall else "#b3b3b3"}" stroke="#333333" '
                        f'stroke-width="1"/>')
        for k, g in enumerate(subgoals, start=1):
            x, y = float(g["x"]), float(g["y"])
            body.append(_subgoal(k, *pt(x, y), float(g["radius"]) * SIZE, 14.0, f"{x:.4f},{y:.4f}"))
        tx, ty = pt(*data["target"])  # drawn over the circles: never hidden
        body.append(f'<circle cx="{tx:.2f}" cy="{ty:.2f}" r="{data["target_radius"] * SIZE:.2f}" fill="#1f4e9c" '
                    f'fill-opacity="0.35" stroke="#1f4e9c" stroke-width="2"/>')
        for s in data["start"]:
            x, y = pt(*s)
            body.append(f'<path d="M{x - 7:.2f},{y - 7:.2f} L{x + 7:.2f},{y + 7:.2f} M{x - 7:.2f},{y + 7:.2f} '
                        f'L{x + 7:.2f},{y - 7:.2f}" stroke="#d62728" stroke-width="3"/>')
        return _svg(body, SIZE, SIZE, label)
    raise ValueError(f"domain {data['domain']!r} has no map to draw")
