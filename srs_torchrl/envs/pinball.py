"""Batched Pinball (Konidaris & Barto 2009) written in torch, faithful to the original physics.

Every independent run is one element of the env's batch; each physics substep is a handful
of tensor operations over all envs and all polygon edges at once (DESIGN decision 1). The
rules, including the original's quirks, follow ``reference/PINBALL.md``.
"""
from __future__ import annotations

import math
import os

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from srs_torchrl.envs.pinball_map import STANDARD_MAPS, PinballMap

__all__ = ["ACTION_EFFECTS", "PinballEnv", "REWARD_MODES"]

#: Force of actions 0-4: +x, -y, -x, +y, none (the original's numbering).
ACTION_EFFECTS = ((1.0, 0.0), (0.0, -1.0), (-1.0, 0.0), (0.0, 1.0), (0.0, 0.0))
ACC_NONE = 4
REWARD_MODES = ("paper", "goal_only")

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
    ):
        super().__init__(device=device, batch_size=torch.Size(batch_size))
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
        bbox = (
            torch.tensor([[p[:, 0].min(), p[:, 0].max(), p[:, 1].min(), p[:, 1].max()] for p in polys], dtype=f64)
            if polys
            else torch.zeros(0, 4, dtype=f64)
        )
        self.register_buffer("edge_start", start)  # [P, E, 2]
        self.register_buffer("edge_vector", vector)  # [P, E, 2]
        self.register_buffer("edge_dot", (vector * vector).sum(-1))  # [P, E]
        self.register_buffer("edge_mask", mask)  # [P, E]
        self.register_buffer("edge_theta", intercept_theta)  # [P, E]: angle((-1, 0), e)
        self.register_buffer("edge_atan", torch.atan2(oriented[..., 0], oriented[..., 1]))  # [P, E]: oriented e
        self.register_buffer("bbox", bbox.to(dev))  # [P, 4]: min_x, max_x, min_y, max_y
        self.register_buffer("effects", torch.tensor(ACTION_EFFECTS, dtype=f64, device=dev))
        self.register_buffer("target", torch.tensor(self.map.target, dtype=f64, device=dev))
        self.register_buffer("starts", self.map.start.to(dtype=f64, device=dev))
        self.register_buffer("state", torch.zeros((*self.batch_size, 4), dtype=f64, device=dev))
        self.state[..., :2] = self.starts[0]
        self.rng = torch.Generator(device=self.device)
        self.rng.manual_seed(0 if seed is None else int(seed))
        self._make_specs()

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
    def _executed_action(self, action: torch.Tensor) -> torch.Tensor:
        """The intended action, or with probability ``noise`` a uniformly random one."""
        if self.noise == 0.0:
            return action
        u = torch.rand(self.batch_size, generator=self.rng, device=self.device)
        random = torch.randint(0, self.n_actions, self.batch_size, generator=self.rng, device=self.device)
        return torch.where(u < self.noise, random, action)

    def physics_step(self, state: torch.Tensor, action: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """One env step of the original physics for a flat batch (no noise, no env state).

        Args:
            state: ``[N, 4]`` float64 states.
            action: ``[N]`` executed actions in 0-4.

        Returns:
            next_state: ``[N, 4]`` float64.
            reached: ``[N]`` bool, True where the ball reached the target (in some substep).
        """
        r = self.ball_radius
        x, y = state[:, 0].clone(), state[:, 1].clone()
        vx, vy = state[:, 2].clone(), state[:, 3].clone()
        n = x.shape[0]
        active = torch.ones(n, dtype=torch.bool, device=state.device)

        # Edge data broadcast against [N, 1, 1].
        sx, sy = self.edge_start[..., 0], self.edge_start[..., 1]
        ex, ey = self.edge_vector[..., 0], self.edge_vector[..., 1]
        min_x, max_x, min_y, max_y = self.bbox.unbind(-1)  # [P]
        rr = r * r

        effect = self.effects[action]  # [N, 2]
        for i in range(N_SUBSTEPS):
            if i == 0:
                vx = (vx + effect[:, 0] / 5.0).clamp(-MAX_SPEED, MAX_SPEED)
                vy = (vy + effect[:, 1] / 5.0).clamp(-MAX_SPEED, MAX_SPEED)
            x = torch.where(active, x + vx * r / 20.0, x)
            y = torch.where(active, y + vy * r / 20.0, y)

            # Bounding-box early-out per polygon: [N, P].
            xc, yc = x[:, None], y[:, None]
            near = ~((xc - r > max_x) | (xc + r < min_x) | (yc - r > max_y) | (yc + r < min_y))
            # Closest point of every edge: [N, P, E].
            x3, y3 = x[:, None, None], y[:, None, None]
            dx, dy = x3 - sx, y3 - sy
            proj = (dx * ex + dy * ey) / self.edge_dot
            proj = torch.where(proj > 1.0, 1.0, torch.where(proj < 0.0, 0.0, proj))
            cx, cy = sx + ex * proj, sy + ey * proj
            bx, by = x3 - cx, y3 - cy  # obstacle -> ball
            close = (bx * bx + by * by) <= rr
            # Moving towards the edge: angle(closest - pos, v), folded, <= pi / 1.99.
            vx3, vy3 = vx[:, None, None], vy[:, None, None]
            ang = _angle(cx - x3, cy - y3, vx3, vy3)
            ang = torch.where(ang > math.pi, TWO_PI - ang, ang)
            hit = close & ~(ang > MOVING_AWAY) & self.edge_mask & near[..., None]  # [N, P, E]

            n_edges = hit.sum(-1)  # [N, P]
            n_obstacles = (n_edges > 0).sum(-1)  # [N]
            single = active & (n_obstacles == 1)
            multi = active & (n_obstacles > 1)
            corner = single & (n_edges.sum(-1) > 1)  # two edges of the one hit polygon
            edge = single & ~corner
            # The one hit edge (exact: a sum with a single non-zero term).
            hf = hit.to(torch.float64)
            h_theta = (hf * self.edge_theta).sum((-1, -2))
            h_atan = (hf * self.edge_atan).sum((-1, -2))
            theta = torch.atan2(vx, vy) - h_atan
            theta = torch.where(theta < 0, theta + TWO_PI, theta) - math.pi
            theta = torch.where(theta < 0, theta + TWO_PI, theta)
            theta = theta + h_theta
            theta = torch.where(theta > TWO_PI, theta - TWO_PI, theta)
            speed = torch.sqrt(vx * vx + vy * vy)
            refl_x, refl_y = speed * torch.cos(theta), speed * torch.sin(theta)
            new_vx = torch.where(edge, refl_x, -vx)
            new_vy = torch.where(edge, refl_y, -vy)
            new_vx = torch.where(single, new_vx.clamp(-MAX_SPEED, MAX_SPEED), new_vx)
            new_vy = torch.where(single, new_vy.clamp(-MAX_SPEED, MAX_SPEED), new_vy)
            bounced = single | multi
            vx = torch.where(bounced, new_vx, vx)
            vy = torch.where(bounced, new_vy, vy)
            if i == N_SUBSTEPS - 1:
                x = torch.where(single, x + vx * r / 20.0, x)
                y = torch.where(single, y + vy * r / 20.0, y)

            tx, ty = x - self.target[0], y - self.target[1]
            reached_now = active & (torch.sqrt(tx * tx + ty * ty) < self.target_radius)
            active = active & ~reached_now

        reached = ~active
        # Drag once per env step, skipped on an early target end.
        vx = torch.where(active, vx * DRAG, vx)
        vy = torch.where(active, vy * DRAG, vy)
        # Bounds check (teleport, velocity kept), also after an early end.
        x = torch.where(x > 1.0, 0.95, torch.where(x < 0.0, 0.05, x))
        y = torch.where(y > 1.0, 0.95, torch.where(y < 0.0, 0.05, y))
        return torch.stack((x, y, vx, vy), -1), reached

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get("action").reshape(self.batch_size).long()
        executed = self._executed_action(action)
        flat_state = self.state.reshape(-1, 4)
        next_state, reached = self.physics_step(flat_state, executed.reshape(-1))
        self.state = next_state.reshape(*self.batch_size, 4)
        reached = reached.reshape(*self.batch_size, 1)
        if self.reward_mode == "paper":
            penalty = torch.where(executed == ACC_NONE, STEP_PENALTY, THRUST_PENALTY).unsqueeze(-1)
        else:
            penalty = torch.zeros((*self.batch_size, 1), dtype=torch.float64, device=self.device)
        reward = torch.where(reached, END_EPISODE, penalty).to(torch.float32)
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
