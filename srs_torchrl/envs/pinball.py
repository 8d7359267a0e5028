"""Batched Pinball (Konidaris & Barto 2009) written in torch, faithful to the original physics.

Every independent run is one element of the env's batch; each physics substep is a handful
of tensor operations over all envs and all polygon edges at once (DESIGN decision 1). The
rules, including the original's quirks, follow ``reference/PINBALL.md``.
"""
from __future__ import annotations

import math
import os

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from srs_torchrl.envs.pinball_map import STANDARD_MAPS, PinballMap
from srs_torchrl.jit import njit

__all__ = ["ACTION_EFFECTS", "PinballEnv", "REWARD_MODES", "BACKENDS"]

#: Force of actions 0-4: +x, -y, -x, +y, none (the original's numbering).
ACTION_EFFECTS = ((1.0, 0.0), (0.0, -1.0), (-1.0, 0.0), (0.0, 1.0), (0.0, 0.0))
ACC_NONE = 4
REWARD_MODES = ("paper", "goal_only")
#: Physics backends: ``numba`` (a compiled per-ball loop, CPU), ``torch`` (batched tensor ops, any
#: device), ``auto`` (numba on CPU when installed, else torch).
BACKENDS = ("auto", "numba", "torch")

N_SUBSTEPS = 20
DRAG = 0.995
MAX_SPEED = 2.0
STEP_PENALTY = -1.0  # action 4 (no force)
THRUST_PENALTY = -5.0  # any force
END_EPISODE = 10000.0
TWO_PI = 2.0 * math.pi
MOVING_AWAY = math.pi / 1.99  # the original's "slightly more than 90 degrees"


def _angle(ax: torch.Tensor, ay: torch.Tensor, bx: torch.Tensor, by: torch.Tensor) -> torch.Tensor:
    """The original's angle helper: ``atan2(a.x, a.y) - atan2(b.x, b.y)``, + 2 pi if negative."""
    diff = torch.atan2(ax, ay) - torch.atan2(bx, by)
    return torch.where(diff < 0, diff + TWO_PI, diff)


def executed_action(action: torch.Tensor, noise: float, u: torch.Tensor | None, random: torch.Tensor | None):
    """The action noise as a pure function: ``random`` where ``u < noise``, else ``action``."""
    if noise == 0.0:
        return action
    return torch.where(u < noise, random, action)


def pinball_reward(executed: torch.Tensor, reached: torch.Tensor, reward_mode: str) -> torch.Tensor:
    """-1 without force, -5 with one (``paper``; 0 under ``goal_only``), +10000 at the target; float32."""
    if reward_mode == "paper":
        penalty = torch.where(executed == ACC_NONE, STEP_PENALTY, THRUST_PENALTY)
    else:
        penalty = torch.zeros(executed.shape, dtype=torch.float64, device=executed.device)
    return torch.where(reached, END_EPISODE, penalty).to(torch.float32)


@njit
def executed_action_one(action, noise, u, random):  # pragma: no cover - compiled
    """:func:`executed_action` for one run (its numba twin)."""
    return random if noise > 0.0 and u < noise else action


@njit
def pinball_reward_one(executed, reached, paper):  # pragma: no cover - compiled
    """:func:`pinball_reward` for one run (its numba twin; ``paper``: ``reward_mode == "paper"``)."""
    if reached:
        return np.float32(END_EPISODE)
    if paper:
        return np.float32(STEP_PENALTY) if executed == ACC_NONE else np.float32(THRUST_PENALTY)
    return np.float32(0.0)


def _as_map(map) -> PinballMap:
    if isinstance(map, PinballMap):
        return map
    if isinstance(map, (str, os.PathLike)):
        if isinstance(map, str) and map in STANDARD_MAPS:
            return PinballMap.standard(map)
        if os.path.exists(map):
            return PinballMap.from_file(map)
        raise ValueError(f"map={map!r}: expected a PinballMap, one of {STANDARD_MAPS} or an existing .cfg path")
    raise TypeError(f"map must be a PinballMap, a standard map name or a path, got {type(map).__name__}")


class PinballEnv(EnvBase):
    """Batched pinball: a ball pushed through polygon obstacles to a target circle.

    The observation is ``(x, y, xdot, ydot)`` in float64 (``[*B, 4]``), the action an index in
    0-4 (+x, -y, -x, +y, no force). With probability ``noise`` the executed action is drawn
    uniformly from all five; the reward follows the executed action. One env step is 20
    physics substeps (impulse on the first, moves of ``v * r / 20``, elastic collisions with
    the map's polygons, velocity clipped to [-2, 2]) then drag ``v *= 0.995``.

    Rewards (``reward_mode="paper"``): -1 with no force, -5 with a force, +10000 on reaching
    the target, which terminates. ``"goal_only"`` is the authors' runner variant: negative
    rewards are clipped to 0. The time limit is not part of the env: wrap it in
    ``StepCounter(max_steps)`` (a truncation).

    Args:
        batch_size: number of independent envs, e.g. ``[100]``.
        map: a :class:`PinballMap`, a standard map name (``"simple"`` etc.) or a ``.cfg`` path.
        noise: probability that a uniformly random action is executed instead.
        reward_mode: ``"paper"`` or ``"goal_only"``.
        device: torch device.
        backend: the physics implementation, one of :data:`BACKENDS` (the same rules; they agree
            to 1e-14, ``tests/test_pinball_env.py``).
        seed: optional seed of the env's own generator.

    Examples:
        >>> env = PinballEnv(batch_size=[3], seed=0)
        >>> td = env.reset()
        >>> td["observation"][0].tolist()
        [0.2, 0.9, 0.0, 0.0]
        >>> env.noise = 0.0  # deterministic, as in the recorded test vectors
        >>> td["action"] = torch.tensor([0, 4, 1])
        >>> out = env.step(td)
        >>> out["next", "reward"].squeeze(-1).tolist()
        [-5.0, -1.0, -5.0]
        >>> out["next", "observation"].shape
        torch.Size([3, 4])
    """

    batch_locked = True

    def __init__(
        self,
        batch_size=(1,),
        map: PinballMap | str | os.PathLike = "simple",
        noise: float = 0.1,
        reward_mode: str = "paper",
        device=None,
        seed: int | None = None,
        backend: str = "auto",
    ):
        super().__init__(device=device, batch_size=torch.Size(batch_size))
        if backend not in BACKENDS:
            raise ValueError(f"backend={backend!r}: expected one of {BACKENDS}")
        if not 0.0 <= noise <= 1.0:
            raise ValueError(f"noise={noise} must be a probability in [0, 1]")
        if reward_mode not in REWARD_MODES:
            raise ValueError(f"reward_mode={reward_mode!r}: expected one of {REWARD_MODES}")
        self.map = _as_map(map)
        self.noise, self.reward_mode = float(noise), reward_mode
        self.n_actions = len(ACTION_EFFECTS)
        self.ball_radius = float(self.map.ball_radius)
        self.target_radius = float(self.map.target_radius)

        dev = self.device
        f64 = torch.float64
        start, vector, mask = self.map.edges(dtype=f64, device=dev)
        # The reflection orients the hit edge so that its x component is >= 0.
        oriented = torch.where(vector[..., :1] < 0, -vector, vector)
        intercept_theta = _angle(
            torch.full_like(oriented[..., 0], -1.0), torch.zeros_like(oriented[..., 0]), oriented[..., 0], oriented[..., 1]
        )
        polys = self.map.polygons
        bbox_min = torch.stack([p.amin(0) for p in polys]) if polys else torch.zeros(0, 2, dtype=f64)
        bbox_max = torch.stack([p.amax(0) for p in polys]) if polys else torch.zeros(0, 2, dtype=f64)
        # Per edge, packed so one gather fetches everything: start (2), vector (2), |vector|^2,
        # 1 (to count hits), atan2 of the oriented edge, angle((-1, 0), oriented edge).
        # Padding edges sit far away so that they never hit.
        start = torch.where(mask.unsqueeze(-1), start, torch.full_like(start, 1e6))
        edge_data = torch.cat(
            (
                start,
                vector,
                (vector[..., :1] * vector[..., :1] + vector[..., 1:] * vector[..., 1:]),
                torch.ones_like(vector[..., :1]),
                torch.atan2(oriented[..., :1], oriented[..., 1:]),
                intercept_theta.unsqueeze(-1),
            ),
            -1,
        )
        self.register_buffer("edge_data", edge_data[..., :5].contiguous())  # [P, E, 5]
        self.register_buffer("edge_weights", edge_data[..., 5:].transpose(1, 2).contiguous())  # [P, 3, E]
        self.register_buffer("bbox_min", bbox_min.to(dev))  # [P, 2]
        self.register_buffer("bbox_max", bbox_max.to(dev))  # [P, 2]
        self.register_buffer("effects", torch.tensor(ACTION_EFFECTS, dtype=f64, device=dev))
        self.register_buffer("target", torch.tensor(self.map.target, dtype=f64, device=dev))
        self.register_buffer("starts", self.map.start.to(dtype=f64, device=dev))
        self.register_buffer("state", torch.zeros((*self.batch_size, 4), dtype=f64, device=dev))
        self.state[..., :2] = self.starts[0]
        self.rng = torch.Generator(device=self.device)
        self.rng.manual_seed(0 if seed is None else int(seed))
        from srs_torchrl.envs.pinball_numba import PinballKernel, numba_available

        cpu = self.device is None or torch.device(self.device).type == "cpu"
        if backend == "numba" and not (cpu and numba_available()):
            raise ValueError("backend='numba' needs numba and a CPU env; use backend='torch'")
        self.backend = "numba" if backend == "numba" or (backend == "auto" and cpu and numba_available()) else "torch"
        self.kernel = PinballKernel(self.map, ACTION_EFFECTS) if self.backend == "numba" else None
        self._make_specs()

    def physics(self, state: torch.Tensor, action: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """One env step of the physics for a flat batch with this env's backend (numba or torch)."""
        if self.kernel is not None:
            return self.kernel(state, action)
        return self.physics_step(state, action)

    def _make_specs(self) -> None:
        bs = self.batch_size
        low = torch.tensor([0.0, 0.0, -MAX_SPEED, -MAX_SPEED], dtype=torch.float64, device=self.device)
        high = torch.tensor([1.0, 1.0, MAX_SPEED, MAX_SPEED], dtype=torch.float64, device=self.device)
        self.observation_spec = Composite(
            observation=Bounded(
                low=low.expand(*bs, 4).clone(),
                high=high.expand(*bs, 4).clone(),
                shape=(*bs, 4),
                dtype=torch.float64,
                device=self.device,
            ),
            shape=bs,
        )
        self.action_spec = Categorical(self.n_actions, shape=bs, dtype=torch.int64, device=self.device)
        self.reward_spec = Unbounded(shape=(*bs, 1), dtype=torch.float32, device=self.device)
        self.done_spec = Composite(
            done=Categorical(2, shape=(*bs, 1), dtype=torch.bool, device=self.device),
            terminated=Categorical(2, shape=(*bs, 1), dtype=torch.bool, device=self.device),
            shape=bs,
        )

    # -- reset / state ------------------------------------------------------------------
    def _start_states(self) -> torch.Tensor:
        """``[*B, 4]`` start states: a uniformly chosen start point, zero velocity."""
        state = torch.zeros((*self.batch_size, 4), dtype=torch.float64, device=self.device)
        if self.starts.shape[0] == 1:
            state[..., :2] = self.starts[0]
        else:
            pick = torch.randint(
                0, self.starts.shape[0], self.batch_size, generator=self.rng, device=self.device
            )
            state[..., :2] = self.starts[pick]
        return state

    def _observation(self, done: torch.Tensor | None = None) -> TensorDictBase:
        if done is None:
            done = torch.zeros((*self.batch_size, 1), dtype=torch.bool, device=self.device)
        return TensorDict(
            {"observation": self.state.clone(), "done": done, "terminated": done.clone()},
            batch_size=self.batch_size,
            device=self.device,
        )

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        reset = None if tensordict is None else tensordict.get("_reset", None)
        start = self._start_states()
        if reset is None:
            self.state = start
        else:
            self.state = torch.where(reset.reshape(*self.batch_size, 1), start, self.state)
        return self._observation()

    def set_state(self, states: torch.Tensor) -> TensorDictBase:
        """Sets every env's ``(x, y, xdot, ydot)``; returns a reset-like TensorDict to step from.

        Args:
            states: ``[*B, 4]`` (or broadcastable) states.
        """
        states = torch.as_tensor(states, dtype=torch.float64, device=self.device)
        self.state = states.expand(*self.batch_size, 4).clone()
        return self._observation()

    # -- dynamics -----------------------------------------------------------------------
    def noise_draws(self) -> tuple[torch.Tensor, torch.Tensor] | tuple[None, None]:
        """The random numbers of the next step of every env (none without noise), in the env's order."""
        if self.noise == 0.0:
            return None, None
        u = torch.rand(self.batch_size, generator=self.rng, device=self.device)
        random = torch.randint(0, self.n_actions, self.batch_size, generator=self.rng, device=self.device)
        return u, random

    def _executed_action(self, action: torch.Tensor) -> torch.Tensor:
        """The intended action, or with probability ``noise`` a uniformly random one."""
        return executed_action(action, self.noise, *self.noise_draws())

    def physics_step(self, state: torch.Tensor, action: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """One env step of the original physics for a flat batch (no noise, no env state).

        The (env, polygon) pairs that the ball can reach during the step (a bounding box
        grown by the most it can move) are gathered once; every substep then tests all
        their edges together and reduces the per-env outcome (no hit, one edge, a corner,
        several obstacles) with ``index_add``, so a substep is a fixed, small number of
        tensor operations whatever the batch size.

        Args:
            state: ``[N, 4]`` float64 states.
            action: ``[N]`` executed actions in 0-4.

        Returns:
            next_state: ``[N, 4]`` float64.
            reached: ``[N]`` bool, True where the ball reached the target (in some substep).
        """
        r = self.ball_radius
        rr = r * r
        n = state.shape[0]
        dev, f64 = state.device, torch.float64
        pos = state[:, :2]
        # The impulse (substep 0), clipped. From here on every velocity component stays in
        # [-2, 2]: collisions clip or negate it.
        vel = (state[:, 2:] + self.effects[action] / 5.0).clamp(-MAX_SPEED, MAX_SPEED)
        active = torch.ones(n, 1, dtype=torch.bool, device=dev)
        all_active = True  # until some env reaches the target (then masks are needed)

        # Candidate pairs for the whole step: 21 moves of at most 2 r / 20 per component.
        grow = r + (N_SUBSTEPS + 1) * MAX_SPEED * r / 20.0 + 1e-9
        far = ((pos - grow).unsqueeze(1) > self.bbox_max) | ((pos + grow).unsqueeze(1) < self.bbox_min)
        cand_env, cand_poly = (~far.any(-1)).nonzero(as_tuple=True)
        has_pairs = cand_env.numel() > 0
        if has_pairs:
            sx, sy, ex, ey, dot = self.edge_data[cand_poly].unbind(-1)  # [M, E]
            weights = self.edge_weights[cand_poly]  # [M, 3, E]: 1, atan2(e), angle((-1, 0), e)
            box_min, box_max = self.bbox_min[cand_poly], self.bbox_max[cand_poly]  # [M, 2]

        for i in range(N_SUBSTEPS):
            moved = pos + vel * r / 20.0
            pos = moved if all_active else torch.where(active, moved, pos)
            if has_pairs:
                pv = torch.cat((pos, vel), -1).index_select(0, cand_env)  # [M, 4]
                p = pv[:, :2]
                px, py, vx, vy = pv.unsqueeze(-1).unbind(1)  # [M, 1]
                # The original's bounding-box early-out, per substep (and only active envs).
                near = ~(((p - r) > box_max) | ((p + r) < box_min)).any(-1, keepdim=True)
                if not all_active:
                    near = near & active[cand_env]
                # Closest point of each edge: projection clamped to the segment.
                dx, dy = px - sx, py - sy
                proj = ((dx * ex + dy * ey) / dot).clamp(0.0, 1.0)
                tx, ty = sx + ex * proj - px, sy + ey * proj - py  # ball -> closest point
                dist2 = tx * tx + ty * ty
                # Moving towards the edge: angle(closest - pos, v), folded to [0, pi], <= pi / 1.99.
                ang = torch.atan2(tx, ty) - torch.atan2(vx, vy)
                ang = torch.where(ang < 0, ang + TWO_PI, ang)
                ang = torch.minimum(ang, TWO_PI - ang)
                hit = (dist2 <= rr) & (ang <= MOVING_AWAY) & near  # [M, E]
                # Per pair: edges hit, and the angles of the hit edge (exact when one edge is hit:
                # a sum with a single non-zero term).
                per_pair = (hit.unsqueeze(1) * weights).sum(-1)  # [M, 3]
                per_pair = torch.cat(((per_pair[:, :1] > 0).to(f64), per_pair), -1)
                per_env = torch.zeros(n, 4, dtype=f64, device=dev).index_add_(0, cand_env, per_pair)
                n_obstacles, n_edges = per_env[:, :1], per_env[:, 1:2]
                single = n_obstacles == 1
                # One edge hit: the original's reflection through angles, then clipped.
                theta = torch.atan2(vel[:, :1], vel[:, 1:]) - per_env[:, 2:3]
                theta = torch.where(theta < 0, theta + TWO_PI, theta) - math.pi
                theta = torch.where(theta < 0, theta + TWO_PI, theta) + per_env[:, 3:4]
                theta = torch.where(theta > TWO_PI, theta - TWO_PI, theta)
                speed = torch.sqrt(vel[:, :1] * vel[:, :1] + vel[:, 1:] * vel[:, 1:])
                reflected = (speed * torch.cat((torch.cos(theta), torch.sin(theta)), -1)).clamp(-MAX_SPEED, MAX_SPEED)
                # A corner (two edges of the one hit polygon): -v, clipped (a no-op in [-2, 2]);
                # several obstacles: -v, not clipped.
                vel = torch.where(single & (n_edges == 1), reflected, torch.where(n_obstacles > 0, -vel, vel))
                if i == N_SUBSTEPS - 1:
                    # One obstacle hit on the last substep: move once more.
                    pos = torch.where(single, pos + vel * r / 20.0, pos)

            # Target (strict <): the substeps end here for that env.
            to_target = pos - self.target
            dist = torch.sqrt(to_target[:, :1] * to_target[:, :1] + to_target[:, 1:] * to_target[:, 1:])
            reached = dist < self.target_radius
            if reached.any():
                active = active & ~reached
                all_active = False

        # Drag once per env step, skipped on an early target end.
        vel = vel * DRAG if all_active else torch.where(active, vel * DRAG, vel)
        # Bounds check (teleport, velocity kept), also after an early end.
        pos = torch.where(pos > 1.0, 0.95, torch.where(pos < 0.0, 0.05, pos))
        return torch.cat((pos, vel), -1), ~active.squeeze(-1)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get("action").reshape(self.batch_size).long()
        executed = self._executed_action(action)
        flat_state = self.state.reshape(-1, 4)
        next_state, reached = self.physics(flat_state, executed.reshape(-1))
        self.state = next_state.reshape(*self.batch_size, 4)
        reached = reached.reshape(*self.batch_size, 1)
        reward = pinball_reward(executed.reshape(*self.batch_size, 1), reached, self.reward_mode)
        return TensorDict(
            {
                "observation": self.state.clone(),
                "reward": reward,
                "done": reached.clone(),
                "terminated": reached,
            },
            batch_size=self.batch_size,
            device=self.device,
        )

    def _set_seed(self, seed: int | None) -> None:
        self.rng.manual_seed(0 if seed is None else int(seed))
