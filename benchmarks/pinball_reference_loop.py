"""A one-run pinball learner in plain Python/numpy, the way the paper's code ran, for the benchmark.

    python benchmarks/pinball_reference_loop.py --check        # validate against PinballEnv and the loss
    python benchmarks/pinball_reference_loop.py --seconds 20   # env steps per second of one run

One ball, one learner, a Python loop per env step (as the authors' rlpy-style code did):

* the physics of ``reference/PINBALL.md`` on the paper's ``simple`` map: 20 substeps, the
  impulse on the first, per-polygon bounding-box early-out, per-edge collision with the
  original's swapped-argument angle helper and its ``pi / 1.99`` moving-away test, the corner
  rule (``-v``), several obstacles (``-v``, not clipped), the extra move on a last-substep hit,
  the strict target test that ends the substeps (no drag), drag ``0.995`` and the teleporting
  bounds check. Action noise 0.1 (uniform over all five actions), rewards -1 / -5 / +10000.
  Scalars are Python floats with ``math`` (faster than numpy for 2-vectors; the original used
  small numpy arrays, so this baseline is, if anything, quicker than the paper's code);
* the order-3 Fourier basis over ``(x, y, xdot, ydot)`` scaled by ``[0, 1]^2 x [-2, 2]^2``
  (256 features, numpy float64);
* the ``agent=actor_critic`` defaults (``variant=paper``): critic ``Q_w(s, a) = w_a . phi(s)``
  by SARSA on the executed next action, softmax actor ``pi = softmax(theta^T phi(s))`` with
  ``theta += lr Q(s, a) (1[b = a] - pi(b | s)) phi(s)``, both from the parameters before the
  step, lr 0.01, gamma 0.99; a truncation (10000 steps) bootstraps with an action drawn afresh
  at ``s'``, a termination does not bootstrap;
* HSRS shaping: ``Phi = eta * count`` (eta 100) over the first participant series of
  ``human_subgoals.csv``, a subgoal achieved when ``||(x, y) - centre|| < 0.04``, at most one
  per step, in order; ``Phi(terminal) = 0``.

This is the same work per env step as ``python -m srs_torchrl.train env=pinball shaping=hsrs``
does for each of its envs. ``--check`` asserts it: with noise 0 every recorded transition of
``tests/data/pinball_trajectories.json`` (3004 one-step transitions, all 11 sequences) is
stepped here and by ``PinballEnv``, which must agree to 1e-9 (and with the recording); the
features must equal ``FourierBasis`` and one actor-critic update must equal one SGD step on
``ActorCriticLoss``.
"""
from __future__ import annotations

import argparse
import csv
import itertools
import json
import math
import random
import time
from pathlib import Path

import numpy as np

from srs_torchrl.envs.pinball_map import PinballMap

ROOT = Path(__file__).resolve().parent.parent
TRAJECTORIES = ROOT / "tests" / "data" / "pinball_trajectories.json"

EFFECTS = ((1.0, 0.0), (0.0, -1.0), (-1.0, 0.0), (0.0, 1.0), (0.0, 0.0))
N_SUBSTEPS = 20
DRAG = 0.995
MAX_SPEED = 2.0
TWO_PI = 2.0 * math.pi
MOVING_AWAY = math.pi / 1.99
GOAL_REWARD = 10000.0
MAX_STEPS = 10000


def _angle(ax, ay, bx, by):
    """The original's helper: ``atan2(a.x, a.y) - atan2(b.x, b.y)``, wrapped into [0, 2 pi)."""
    d = math.atan2(ax, ay) - math.atan2(bx, by)
    return d + TWO_PI if d < 0 else d


def _clip(v):
    return -MAX_SPEED if v < -MAX_SPEED else (MAX_SPEED if v > MAX_SPEED else v)


class Pinball:
    """One pinball ball on a map, stepped in Python."""

    def __init__(self, pmap: PinballMap | str = "simple", noise: float = 0.1, seed: int = 0):
        pmap = PinballMap.standard(pmap) if isinstance(pmap, str) else pmap
        self.r = float(pmap.ball_radius)
        self.target = tuple(float(c) for c in pmap.target)
        self.target_radius = float(pmap.target_radius)
        self.start = tuple(float(c) for c in pmap.start[0].tolist())
        self.noise = float(noise)
        self.rng = random.Random(seed)
        # Per polygon, in file order: bounding box and its edges (closing edge included), each
        # as start, vector and |vector|^2 (fixed numbers of the map: computing them once is not
        # a change of the physics).
        self.polygons = []
        for poly in pmap.polygons:
            pts = [tuple(map(float, p)) for p in poly.tolist()]
            xs, ys = [p[0] for p in pts], [p[1] for p in pts]
            edges = []
            for k, (x0, y0) in enumerate(pts):
                x1, y1 = pts[(k + 1) % len(pts)]
                ex, ey = x1 - x0, y1 - y0
                edges.append((x0, y0, ex, ey, ex * ex + ey * ey))
            self.polygons.append((min(xs), min(ys), max(xs), max(ys), edges))

    # -- collisions ------------------------------------------------------------------------
    def _collide(self, poly, px, py, vx, vy):
        """None (no hit) or the effect ``(vx, vy)`` of hitting ``poly`` (before the clip)."""
        minx, miny, maxx, maxy, edges = poly
        r = self.r
        if px - r > maxx or py - r > maxy or px + r < minx or py + r < miny:
            return None
        rr = r * r
        hit_edge = None
        n_hit = 0
        for sx, sy, ex, ey, dot in edges:
            t = ((px - sx) * ex + (py - sy) * ey) / dot
            t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
            tx, ty = sx + ex * t - px, sy + ey * t - py  # ball -> closest point of the edge
            if tx * tx + ty * ty > rr:
                continue
            a = _angle(tx, ty, vx, vy)
            if a > math.pi:
                a = TWO_PI - a
            if a > MOVING_AWAY:  # already moving away
                continue
            n_hit += 1
            hit_edge = (ex, ey)
        if n_hit == 0:
            return None
        if n_hit > 1:  # a corner
            return -vx, -vy
        ex, ey = hit_edge
        if ex < 0.0:  # orient the edge so that its x component is >= 0
            ex, ey = -ex, -ey
        theta = _angle(vx, vy, ex, ey) - math.pi
        if theta < 0.0:
            theta += TWO_PI
        theta += _angle(-1.0, 0.0, ex, ey)
        if theta > TWO_PI:
            theta -= TWO_PI
        speed = math.sqrt(vx * vx + vy * vy)
        return speed * math.cos(theta), speed * math.sin(theta)

    # -- one env step ----------------------------------------------------------------------
    def physics(self, state, action):
        """One env step from ``state`` with the executed ``action``: ``(next_state, reached)``."""
        px, py, vx, vy = state
        fx, fy = EFFECTS[action]
        vx, vy = _clip(vx + fx / 5.0), _clip(vy + fy / 5.0)
        k = self.r / 20.0
        tx, ty, tr = self.target[0], self.target[1], self.target_radius
        reached = False
        for i in range(N_SUBSTEPS):
            px += vx * k
            py += vy * k
            effects = []
            for poly in self.polygons:
                e = self._collide(poly, px, py, vx, vy)
                if e is not None:
                    effects.append(e)
            if len(effects) == 1:
                vx, vy = _clip(effects[0][0]), _clip(effects[0][1])
                if i == N_SUBSTEPS - 1:
                    px += vx * k
                    py += vy * k
            elif len(effects) > 1:
                vx, vy = -vx, -vy
            dx, dy = px - tx, py - ty
            if math.sqrt(dx * dx + dy * dy) < tr:
                reached = True
                break
        if not reached:
            vx *= DRAG
            vy *= DRAG
        px = 0.95 if px > 1.0 else (0.05 if px < 0.0 else px)
        py = 0.95 if py > 1.0 else (0.05 if py < 0.0 else py)
        return (px, py, vx, vy), reached

    def step(self, state, action):
        """Noisy step: ``(next_state, env_reward, terminated)``."""
        if self.noise > 0.0 and self.rng.random() < self.noise:
            action = self.rng.randrange(5)
        nxt, reached = self.physics(state, action)
        reward = GOAL_REWARD if reached else (-1.0 if action == 4 else -5.0)
        return nxt, reward, reached


# -- learner ---------------------------------------------------------------------------------
LOW = np.array([0.0, 0.0, -MAX_SPEED, -MAX_SPEED])
SCALE = 1.0 / (np.array([1.0, 1.0, MAX_SPEED, MAX_SPEED]) - LOW)
COEFFS = np.array(list(itertools.product(range(4), repeat=4)), dtype=np.float64)  # [256, 4]
PI_COEFFS = math.pi * COEFFS


def features(state) -> np.ndarray:
    """Order-3 Fourier features ``cos(pi c . s~)``, ``[256]`` float64."""
    return np.cos(PI_COEFFS @ ((np.asarray(state, dtype=np.float64) - LOW) * SCALE))


def softmax(logits: np.ndarray) -> np.ndarray:
    e = np.exp(logits - logits.max())
    return e / e.sum()


def sample(p: np.ndarray, rng: random.Random) -> int:
    u = rng.random()
    c = 0.0
    for a, pa in enumerate(p.tolist()[:4]):
        c += pa
        if u < c:
            return a
    return 4


def ac_update(theta, w, phi, a, target_next, reward, terminated, lr_actor, lr_critic, gamma):
    """The paper's actor-critic step (in place), from the parameters before the step.

    ``target_next`` is ``Q(s', a')`` (ignored when ``terminated``). Returns the TD error."""
    q = phi @ w  # [5]
    q_sa = q[a]
    d = reward + (0.0 if terminated else gamma * target_next) - q_sa
    p = softmax(phi @ theta)
    grad = -p
    grad[a] += 1.0
    theta += (lr_actor * q_sa) * np.outer(phi, grad)
    w[:, a] += (lr_critic * d) * phi
    return d


def read_series(label_index: int = 0):
    """Subgoal centres and radii of one participant series of ``human_subgoals.csv``."""
    path = ROOT / "srs_torchrl" / "data" / "pinball" / "human_subgoals.csv"
    rows: dict[int, list] = {}
    with path.open() as f:
        for row in csv.DictReader(f):
            rows.setdefault(int(row["series"]), []).append(
                (int(row["order"]), float(row["x"]), float(row["y"]), float(row["radius"])))
    label = list(rows)[label_index]
    return [(x, y, r) for _, x, y, r in sorted(rows[label])]


def numpy_one_run(seconds: float, lr=0.01, gamma=0.99, eta=100.0, noise=0.1, seed=0, series_index=0,
                  max_steps=MAX_STEPS) -> float:
    """Env steps per second (including the update) of one HSRS pinball run learning in Python."""
    env = Pinball("simple", noise=noise, seed=seed)
    rng = random.Random(seed + 1)
    subgoals = read_series(series_index)
    theta = np.zeros((256, 5))
    w = np.zeros((256, 5))
    steps = 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        s = (env.start[0], env.start[1], 0.0, 0.0)
        phi = features(s)
        a = sample(softmax(phi @ theta), rng)
        count, t = 0, 0
        while True:
            s2, r_env, term = env.step(s, a)
            t += 1
            count2 = count
            if count < len(subgoals):
                gx, gy, gr = subgoals[count]
                dx, dy = s2[0] - gx, s2[1] - gy
                if dx * dx + dy * dy < gr * gr:
                    count2 = count + 1
            r = r_env + gamma * (0.0 if term else eta * count2) - eta * count
            phi2 = features(s2)
            a2 = sample(softmax(phi2 @ theta), rng)  # a' before the update (online SARSA)
            ac_update(theta, w, phi, a, float(phi2 @ w[:, a2]), r, term, lr, lr, gamma)
            steps += 1
            if term or t >= max_steps:
                break
            s, phi, a, count = s2, phi2, a2, count2
        if not np.isfinite(w).all():
            raise FloatingPointError("the numpy learner diverged")
    return steps / (time.perf_counter() - t0)


# -- validation ------------------------------------------------------------------------------
def check() -> dict:
    """Asserts that the loop does what ``srs_torchrl`` does; returns the measured errors."""
    import torch
    from tensordict import TensorDict

    from srs_torchrl.agents import ActorCriticLoss, FourierBasis, LinearHead, linear_critic, softmax_actor
    from srs_torchrl.envs.pinball import PinballEnv

    data = json.loads(TRAJECTORIES.read_text())
    assert data["meta"]["noise"] == 0.0
    prev, actions, nxt, rewards, dones = [], [], [], [], []
    for seq in data["sequences"]:
        prev += [seq["initial_state"]] + seq["states"][:-1]
        actions += seq["actions"]
        nxt += seq["states"]
        rewards += seq["rewards"]
        dones += seq["dones"]
    ref = Pinball("simple", noise=0.0)
    ours = [ref.step(tuple(s), a) for s, a in zip(prev, actions)]
    mine = np.array([o[0] for o in ours])

    env = PinballEnv(batch_size=[len(prev)], map="simple", noise=0.0)
    td = env.set_state(torch.tensor(prev, dtype=torch.float64))
    td["action"] = torch.tensor(actions)
    out = env.step(td)["next"]
    theirs = out["observation"].numpy()
    err_env = float(np.abs(mine - theirs).max())
    err_rec = float(np.abs(mine - np.array(nxt)).max())
    assert err_env <= 1e-9, f"one-step max error vs PinballEnv {err_env:.3g}"
    assert err_rec <= 1e-9, f"one-step max error vs the recording {err_rec:.3g}"
    assert [o[1] for o in ours] == rewards == out["reward"].squeeze(-1).tolist()
    assert [o[2] for o in ours] == dones == out["done"].squeeze(-1).tolist()

    # Open loop along every sequence (errors could only grow here).
    err_open = 0.0
    for seq in data["sequences"]:
        s = tuple(seq["initial_state"])
        for a, want in zip(seq["actions"], seq["states"]):
            s, _, _ = ref.step(s, a)
            err_open = max(err_open, max(abs(x - y) for x, y in zip(s, want)))
    assert err_open <= 1e-9, f"open-loop max error {err_open:.3g}"

    # Features and one learner update against the torch modules (float64 there too).
    torch.manual_seed(0)
    states = torch.tensor(prev[:50], dtype=torch.float64)
    basis = FourierBasis([0.0, 0.0, -2.0, -2.0], [1.0, 1.0, 2.0, 2.0], order=3, dtype=torch.float64)
    err_phi = float(np.abs(np.stack([features(s) for s in prev[:50]]) - basis(states).numpy()).max())
    assert err_phi <= 1e-12, f"Fourier features differ by {err_phi:.3g}"

    actor_head, critic_head = LinearHead(1, 256, 5).double(), LinearHead(1, 256, 5).double()
    with torch.no_grad():
        actor_head.weight.normal_(0, 0.05)
        critic_head.weight.normal_(0, 0.5)
    theta, w = actor_head.weight[0].detach().numpy().copy(), critic_head.weight[0].detach().numpy().copy()
    loss = ActorCriticLoss(softmax_actor(basis, actor_head), linear_critic(basis, critic_head), variant="paper")
    loss.make_value_estimator(gamma=0.99)
    opt = torch.optim.SGD([{"params": actor_head.parameters(), "lr": 0.01},
                           {"params": critic_head.parameters(), "lr": 0.01}])
    err_upd = 0.0
    f64 = torch.float64
    transitions = ((prev[3], 1, nxt[3], 2, -5.0, False), (prev[7], 4, nxt[7], 0, 95.0, False),
                   (prev[9], 2, nxt[9], 3, 10000.0, True))
    for s, a, s2, a2, r, term in transitions:
        td = TensorDict({"observation": torch.tensor([s], dtype=f64), "action": torch.tensor([a]),
                         "next": {"observation": torch.tensor([s2], dtype=f64), "action": torch.tensor([a2]),
                                  "reward": torch.tensor([[r]]), "terminated": torch.tensor([[term]])}}, [1])
        out = loss(td)
        opt.zero_grad()
        (out["loss_actor"] + out["loss_critic"]).backward()
        opt.step()
        phi2 = features(s2)
        ac_update(theta, w, features(s), a, float(phi2 @ w[:, a2]), r, term, 0.01, 0.01, 0.99)
        err_upd = max(err_upd, float(np.abs(theta - actor_head.weight[0].detach().numpy()).max()),
                      float(np.abs(w - critic_head.weight[0].detach().numpy()).max()))
    assert err_upd <= 1e-9, f"actor-critic update differs by {err_upd:.3g}"
    return {"transitions": len(prev), "one_step_max_abs_err_vs_PinballEnv": err_env,
            "one_step_max_abs_err_vs_recording": err_rec, "open_loop_max_abs_err": err_open,
            "fourier_max_abs_err": err_phi, "ac_update_max_abs_err": err_upd}


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--check", action="store_true", help="validate against PinballEnv and ActorCriticLoss, then exit")
    args = p.parse_args()
    if args.check:
        import torch

        torch.set_num_threads(1)
        print(json.dumps({"check": "passed", **check()}, indent=1))
        return
    print(json.dumps({"numpy_one_run_steps_per_s": numpy_one_run(args.seconds)}))


if __name__ == "__main__":
    main()
