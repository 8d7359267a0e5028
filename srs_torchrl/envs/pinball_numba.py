"""The pinball physics of :meth:`PinballEnv.physics_step` as a numba-compiled per-ball loop (CPU).

The work of a pinball step is a loop with early exits: most substeps test a polygon's bounding
box and stop there, and only the edges a ball touches need ``atan2``. The batched torch version
must test every candidate edge of every ball with full tensor operations; this loop does only
the work that applies, one ball at a time (about 30 times faster on a CPU core). It follows the
same rules, in the same order (``reference/PINBALL.md``): the impulse on the first substep,
moves of ``v * r / 20``, the per-polygon bounding-box early-out, the per-edge hit test with the
original's angle helper and its ``pi / 1.99`` moving-away test, one edge (reflection, clipped),
a corner (``-v``), several obstacles (``-v``, not clipped), the extra move on a last-substep
hit, the strict target test that ends the substeps (no drag), drag and the bounds check.

``PinballEnv`` calls it on CPU (``backend="numba"``); the torch version stays for CUDA and as
the reference it is checked against (``tests/test_pinball_env.py``).
"""
from __future__ import annotations

import math

import numpy as np
import torch

try:  # numba is a dependency; the import guard only keeps the torch backend usable without it
    from numba import njit
except ImportError:  # pragma: no cover
    njit = None

__all__ = ["numba_available", "PinballKernel", "ball_step"]

N_SUBSTEPS = 20
DRAG = 0.995
MAX_SPEED = 2.0
TWO_PI = 2.0 * math.pi
MOVING_AWAY = math.pi / 1.99


def numba_available() -> bool:
    return njit is not None


def _ball_step(px, py, vx, vy, action, effects, bbox, edges, n_edges, r, tx, ty, tr):  # pragma: no cover - compiled
    """One env step of one ball: ``(x, y, xdot, ydot, action) -> (x', y', xdot', ydot', reached)``.

    The per-ball body of :func:`_physics`; the fused pinball kernel
    (``srs_torchrl.training.domains.pinball.kernel``) calls it too, so there is one copy of the rules."""
    k = r / 20.0
    rr = r * r
    n_poly = bbox.shape[0]
    vx = min(max(vx + effects[action, 0] / 5.0, -MAX_SPEED), MAX_SPEED)
    vy = min(max(vy + effects[action, 1] / 5.0, -MAX_SPEED), MAX_SPEED)
    hit_target = False
    for i in range(N_SUBSTEPS):
        px += vx * k
        py += vy * k
        n_obstacles = 0
        nvx, nvy = vx, vy
        for p in range(n_poly):
            if px - r > bbox[p, 2] or py - r > bbox[p, 3] or px + r < bbox[p, 0] or py + r < bbox[p, 1]:
                continue
            n_hit = 0
            hx, hy = 0.0, 0.0
            for e in range(n_edges[p]):
                sx, sy, ex, ey, dot = edges[p, e, 0], edges[p, e, 1], edges[p, e, 2], edges[p, e, 3], edges[p, e, 4]
                t = ((px - sx) * ex + (py - sy) * ey) / dot
                t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
                cx, cy = sx + ex * t - px, sy + ey * t - py  # ball -> closest point of the edge
                if cx * cx + cy * cy > rr:
                    continue
                a = math.atan2(cx, cy) - math.atan2(vx, vy)
                if a < 0.0:
                    a += TWO_PI
                if a > math.pi:
                    a = TWO_PI - a
                if a > MOVING_AWAY:  # already moving away
                    continue
                n_hit += 1
                hx, hy = ex, ey
            if n_hit == 0:
                continue
            n_obstacles += 1
            if n_hit > 1:  # a corner: -v (clipped: a no-op in [-2, 2])
                nvx, nvy = -vx, -vy
            else:
                if hx < 0.0:  # orient the edge so that its x component is >= 0
                    hx, hy = -hx, -hy
                theta = math.atan2(vx, vy) - math.atan2(hx, hy)
                if theta < 0.0:
                    theta += TWO_PI
                theta -= math.pi
                if theta < 0.0:
                    theta += TWO_PI
                intercept = math.atan2(-1.0, 0.0) - math.atan2(hx, hy)
                if intercept < 0.0:
                    intercept += TWO_PI
                theta += intercept
                if theta > TWO_PI:
                    theta -= TWO_PI
                speed = math.sqrt(vx * vx + vy * vy)
                nvx = min(max(speed * math.cos(theta), -MAX_SPEED), MAX_SPEED)
                nvy = min(max(speed * math.sin(theta), -MAX_SPEED), MAX_SPEED)
        if n_obstacles == 1:
            vx, vy = nvx, nvy
            if i == N_SUBSTEPS - 1:
                px += vx * k
                py += vy * k
        elif n_obstacles > 1:  # several obstacles: -v, not clipped
            vx, vy = -vx, -vy
        dx, dy = px - tx, py - ty
        if math.sqrt(dx * dx + dy * dy) < tr:  # strict: the substeps end here
            hit_target = True
            break
    if not hit_target:
        vx *= DRAG
        vy *= DRAG
    px = 0.95 if px > 1.0 else (0.05 if px < 0.0 else px)
    py = 0.95 if py > 1.0 else (0.05 if py < 0.0 else py)
    return px, py, vx, vy, hit_target


def _physics(state, action, effects, bbox, edges, n_edges, r, tx, ty, tr, out, reached):  # pragma: no cover - compiled
    for b in range(state.shape[0]):
        px, py, vx, vy, hit = ball_step(state[b, 0], state[b, 1], state[b, 2], state[b, 3], action[b], effects, bbox,
                                        edges, n_edges, r, tx, ty, tr)
        out[b, 0] = px
        out[b, 1] = py
        out[b, 2] = vx
        out[b, 3] = vy
        reached[b] = hit


ball_step = None if njit is None else njit(cache=True, nogil=True)(_ball_step)
_physics_nb = None if njit is None else njit(cache=True, nogil=True)(_physics)


class PinballKernel:
    """The compiled physics of one map: ``kernel(state [N, 4] float64, action [N]) -> (next, reached)``.

    Examples:
        >>> from srs_torchrl.envs.pinball_map import PinballMap
        >>> kernel = PinballKernel(PinballMap.standard("simple"))
        >>> nxt, reached = kernel(torch.tensor([[0.2, 0.9, 0.0, 0.0]], dtype=torch.float64), torch.tensor([0]))
        >>> [round(v, 4) for v in nxt[0].tolist()], reached.tolist()
        ([0.204, 0.9, 0.199, 0.0], [False])
    """

    def __init__(self, pmap, effects=((1.0, 0.0), (0.0, -1.0), (-1.0, 0.0), (0.0, 1.0), (0.0, 0.0))):
        if _physics_nb is None:
            raise RuntimeError("the numba pinball backend needs numba (pip install numba); use backend='torch'")
        polys = pmap.polygons
        self.bbox = np.array([[*p.amin(0).tolist(), *p.amax(0).tolist()] for p in polys], dtype=np.float64).reshape(-1, 4)
        n_e = max((p.shape[0] for p in polys), default=1)
        self.edges = np.zeros((len(polys), n_e, 5), dtype=np.float64)
        self.n_edges = np.zeros(len(polys), dtype=np.int64)
        for i, p in enumerate(polys):
            pts = p.tolist()
            for j, (x0, y0) in enumerate(pts):
                x1, y1 = pts[(j + 1) % len(pts)]
                ex, ey = x1 - x0, y1 - y0
                self.edges[i, j] = (x0, y0, ex, ey, ex * ex + ey * ey)
            self.n_edges[i] = len(pts)
        self.effects = np.asarray(effects, dtype=np.float64)
        self.r = float(pmap.ball_radius)
        self.target = tuple(float(c) for c in pmap.target)
        self.target_radius = float(pmap.target_radius)

    def __call__(self, state: torch.Tensor, action: torch.Tensor):
        s = state.detach().to(torch.float64).contiguous().numpy()
        a = action.detach().to(torch.int64).contiguous().numpy()
        out = torch.empty((s.shape[0], 4), dtype=torch.float64)
        reached = torch.empty(s.shape[0], dtype=torch.bool)
        _physics_nb(s, a, self.effects, self.bbox, self.edges, self.n_edges, self.r, self.target[0], self.target[1],
                    self.target_radius, out.numpy(), reached.numpy())
        return out, reached
