"""A batched grid world (Sutton, Precup & Singh's four-rooms by default) written in torch.

Every independent run of an experiment is one element of the env's batch, so all runs step in
one tensor operation (DESIGN decision 1).
"""
from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from srs_torchrl.jit import njit

__all__ = ["FOURROOMS_LAYOUT", "FourRoomsEnv", "parse_layout", "resolve_goal", "fourrooms_move", "fourrooms_move_one", "sutton_slip_draws"]

#: The paper's 13 x 13 layout (``w`` = wall); free cells are numbered row-major from 0.
FOURROOMS_LAYOUT = """\
wwwwwwwwwwwww
w     w     w
w     w     w
w           w
w     w     w
w     w     w
ww wwww     w
w     www www
w     w     w
w     w     w
w           w
w     w     w
wwwwwwwwwwwww"""

#: (row, col) offsets of actions 0-3: down, right, up, left (the authors' numbering).
ACTION_OFFSETS = ((1, 0), (0, 1), (-1, 0), (0, -1))

SLIP_MODES = ("sutton", "uniform_neighbour")


def resolve_goal(n_states: int, goal: int | None) -> int:
    """The goal cell of a layout with ``n_states`` free cells: ``goal``, or the last free cell when None."""
    return n_states - 1 if goal is None else int(goal)


def parse_layout(layout: str) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Parses a text grid into cell coordinates and the deterministic next-state table.

    ``w`` (or ``#``) is a wall, any other character a free cell. Rows may be ragged; missing
    cells at the end of a row are walls.

    Returns:
        cells: ``[S, 2]`` long, the (row, col) of each free cell, row-major.
        table: ``[S, 4]`` long, the next state for each action with no slip (a move into a
            wall or off the grid leaves the state unchanged).
        grid: ``[H, W]`` long, the state id of each cell, -1 for walls.

    Examples:
        >>> cells, table, grid = parse_layout("www\\nw w\\nwww")
        >>> cells.tolist(), table.tolist()
        ([[1, 1]], [[0, 0, 0, 0]])
    """
    rows = [line.rstrip("\n") for line in layout.strip("\n").splitlines()]
    if not rows:
        raise ValueError("layout is empty: expected rows of 'w' (wall) and ' ' (free) characters")
    height, width = len(rows), max(len(r) for r in rows)
    grid = torch.full((height, width), -1, dtype=torch.long)
    cells = []
    for i, row in enumerate(rows):
        for j, ch in enumerate(row):
            if ch not in "w#":
                grid[i, j] = len(cells)
                cells.append((i, j))
    if not cells:
        raise ValueError("layout has no free cell: every character is a wall ('w' or '#')")
    table = torch.empty(len(cells), len(ACTION_OFFSETS), dtype=torch.long)
    for s, (i, j) in enumerate(cells):
        for a, (di, dj) in enumerate(ACTION_OFFSETS):
            ni, nj = i + di, j + dj
            inside = 0 <= ni < height and 0 <= nj < width
            table[s, a] = grid[ni, nj] if inside and grid[ni, nj] >= 0 else s
    return torch.tensor(cells, dtype=torch.long), table, grid


def sutton_slip_draws(generator: torch.Generator, n: int, device=None, steps: int | None = None
                      ) -> tuple[torch.Tensor, torch.Tensor]:
    """The random numbers of one ``"sutton"`` slip step of ``n`` envs (or of ``steps`` steps):
    ``u`` ``[n]`` uniform in [0, 1) and ``shift`` ``[n]`` in 1..3, both from one ``[n, 2]`` draw
    (``shift = 1 + floor(3 u')``), so that ``steps`` steps drawn at once (``[steps, n]`` each)
    are the numbers of ``steps`` single steps drawn one after the other.

    Examples:
        >>> g = torch.Generator().manual_seed(0)
        >>> u, shift = sutton_slip_draws(g, 3)
        >>> u.shape, sorted(set(shift.tolist()) - {1, 2, 3})
        (torch.Size([3]), [])
    """
    draw = torch.rand(*(() if steps is None else (steps,)), n, 2, generator=generator, device=device)
    shift = 1 + (draw[..., 1] * (len(ACTION_OFFSETS) - 1)).long()  # (1 - 2^-24) * 3 rounds below 3
    return draw[..., 0], shift


def fourrooms_move(table: torch.Tensor, state: torch.Tensor, action: torch.Tensor, slip: float,
                   u: torch.Tensor | None = None, shift: torch.Tensor | None = None) -> torch.Tensor:
    """The four-rooms dynamics (``"sutton"`` slip) as a pure function of tensors.

    With probability ``slip`` (``u < slip``) the executed action is one of the other three,
    ``(action + shift) % 4``; the next state is ``table[state, executed]`` (a move into a wall
    stays). ``FourRoomsEnv._step`` and the fused training engine both call this.

    Examples:
        >>> _, table, _ = parse_layout(FOURROOMS_LAYOUT)
        >>> fourrooms_move(table, torch.tensor([0, 0]), torch.tensor([1, 1]), 0.0).tolist()
        [1, 1]
    """
    executed = action
    if slip != 0.0:
        executed = torch.where(u < slip, (action + shift) % table.shape[1], action)
    return table[state, executed]


@njit
def fourrooms_move_one(table, state, action, slip, u, shift):  # pragma: no cover - compiled
    """:func:`fourrooms_move` for one run (its numba twin): ``u``, ``shift`` as scalars."""
    executed = action
    if slip > 0.0 and u < slip:
        executed = (action + shift) % table.shape[1]
    return table[state, executed]


class FourRoomsEnv(EnvBase):
    """Batched four-rooms grid world: one independent run per batch element.

    The observation is the state id (``int64``, one scalar per env), the action an index in
    0-3 (down, right, up, left). With probability ``slip`` the intended action fails: in the
    ``"sutton"`` mode (Sutton, Precup & Singh 1999) one of the other three actions is taken,
    1/9 each for slip 1/3; in the ``"uniform_neighbour"`` mode (the authors' older env class)
    the agent moves to a uniformly chosen free neighbour. A move into a wall leaves the agent in
    place. Reaching the goal gives +1 and terminates; every other step gives 0. The time limit
    is not part of the env: wrap it in ``StepCounter(max_steps)`` (a truncation).

    Args:
        batch_size: number of independent envs, e.g. ``[100]``.
        layout: the grid as text (``w`` = wall), the paper's layout by default.
        start: start state id (0 = cell (1, 1)).
        goal: goal state id (default: the last free cell, 103 = cell (11, 11)).
        slip: probability that the intended action fails.
        slip_mode: ``"sutton"`` or ``"uniform_neighbour"``.
        goal_reward: reward on reaching the goal.
        device: torch device.
        seed: optional seed of the env's own generator.

    Examples:
        >>> env = FourRoomsEnv(batch_size=[3], seed=0)
        >>> td = env.reset()
        >>> td["observation"]
        tensor([0, 0, 0])
        >>> td = env.rand_step(td)
        >>> td["next", "observation"].shape
        torch.Size([3])
    """

    batch_locked = True

    def __init__(
        self,
        batch_size=(1,),
        layout: str = FOURROOMS_LAYOUT,
        start: int = 0,
        goal: int | None = None,
        slip: float = 1.0 / 3.0,
        slip_mode: str = "sutton",
        goal_reward: float = 1.0,
        device=None,
        seed: int | None = None,
    ):
        super().__init__(device=device, batch_size=torch.Size(batch_size))
        cells, table, grid = parse_layout(layout)
        n_states = cells.shape[0]
        goal = resolve_goal(n_states, goal)
        for name, value in (("start", start), ("goal", goal)):
            if not 0 <= value < n_states:
                raise ValueError(
                    f"{name}={value} is not a free cell of the layout: expected 0..{n_states - 1}"
                )
        if not 0.0 <= slip <= 1.0:
            raise ValueError(f"slip={slip} must be a probability in [0, 1]")
        if slip_mode not in SLIP_MODES:
            raise ValueError(f"slip_mode={slip_mode!r}: expected one of {SLIP_MODES}")
        self.n_states, self.n_actions = n_states, len(ACTION_OFFSETS)
        self.start, self.goal = int(start), int(goal)
        self.slip, self.slip_mode, self.goal_reward = float(slip), slip_mode, float(goal_reward)
        self.layout = layout
        self.register_buffer("cells", cells.to(self.device))
        self.register_buffer("grid", grid.to(self.device))
        self.register_buffer("table", table.to(self.device))
        # Free neighbours (distinct moves) per state, for the uniform-neighbour slip.
        moved = table != torch.arange(n_states).unsqueeze(-1)
        self.register_buffer("neighbour_mask", moved.to(self.device))
        self.register_buffer("state", torch.full(self.batch_size, self.start, dtype=torch.long, device=self.device))
        self.rng = torch.Generator(device=self.device)
        self.rng.manual_seed(0 if seed is None else int(seed))
        self._make_specs()

    def _make_specs(self) -> None:
        bs = self.batch_size
        self.observation_spec = Composite(
            observation=Categorical(self.n_states, shape=bs, dtype=torch.int64, device=self.device),
            shape=bs,
        )
        self.action_spec = Categorical(self.n_actions, shape=bs, dtype=torch.int64, device=self.device)
        self.reward_spec = Unbounded(shape=(*bs, 1), dtype=torch.float32, device=self.device)
        self.done_spec = Composite(
            done=Categorical(2, shape=(*bs, 1), dtype=torch.bool, device=self.device),
            terminated=Categorical(2, shape=(*bs, 1), dtype=torch.bool, device=self.device),
            shape=bs,
        )

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        reset = None if tensordict is None else tensordict.get("_reset", None)
        if reset is None:
            self.state = torch.full_like(self.state, self.start)
        else:
            self.state = torch.where(reset.reshape(self.batch_size), self.start, self.state)
        zeros = torch.zeros((*self.batch_size, 1), dtype=torch.bool, device=self.device)
        return TensorDict(
            {"observation": self.state.clone(), "done": zeros, "terminated": zeros.clone()},
            batch_size=self.batch_size,
            device=self.device,
        )

    def slip_draws(self, steps: int | None = None) -> tuple[torch.Tensor, torch.Tensor] | tuple[None, None]:
        """The random numbers of the next ``"sutton"`` step of every env (none without slip);
        ``steps``: of that many steps at once, ``[steps, n]`` (the same numbers)."""
        if self.slip == 0.0:
            return None, None
        u, shift = sutton_slip_draws(self.rng, self.batch_size.numel(), self.device, steps)
        if steps is not None:
            return u, shift
        return u.reshape(self.batch_size), shift.reshape(self.batch_size)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get("action").reshape(self.batch_size).long()
        if self.slip_mode == "sutton":
            next_state = fourrooms_move(self.table, self.state, action, self.slip, *self.slip_draws())
        else:
            next_state = self.table[self.state, action]
            if self.slip > 0.0:
                u = torch.rand(self.batch_size, generator=self.rng, device=self.device)
                # A uniformly chosen free neighbour (the state itself if it has none).
                weights = self.neighbour_mask[self.state].float() + 1e-12
                pick = torch.multinomial(weights, 1, generator=self.rng).squeeze(-1)
                neighbour = self.table[self.state, pick]
                next_state = torch.where(u < self.slip, neighbour, next_state)
        self.state = next_state
        at_goal = (next_state == self.goal).unsqueeze(-1)
        reward = at_goal.to(torch.float32) * self.goal_reward
        return TensorDict(
            {
                "observation": next_state.clone(),
                "reward": reward,
                "done": at_goal.clone(),
                "terminated": at_goal,
            },
            batch_size=self.batch_size,
            device=self.device,
        )

    def _set_seed(self, seed: int | None) -> None:
        self.rng.manual_seed(0 if seed is None else int(seed))

    # -- helpers for planning (value iteration) and tests -------------------------------
    def transition_matrix(self) -> torch.Tensor:
        """``P[s, a, s']``: the env's exact transition probabilities (float64)."""
        n, na = self.n_states, self.n_actions
        P = torch.zeros(n, na, n, dtype=torch.float64)
        s = torch.arange(n)
        for a in range(na):
            if self.slip_mode == "sutton":
                P[s, a, self.table[:, a].cpu()] += 1.0 - self.slip
                for other in range(na):
                    if other != a:
                        P[s, a, self.table[:, other].cpu()] += self.slip / (na - 1)
            else:
                P[s, a, self.table[:, a].cpu()] += 1.0 - self.slip
                mask = self.neighbour_mask.cpu().double()
                count = mask.sum(-1, keepdim=True)
                for b in range(na):
                    w = torch.where(count > 0, mask[:, b : b + 1] / count.clamp(min=1), torch.zeros_like(count))
                    P[s, a, self.table[:, b].cpu()] += self.slip * w.squeeze(-1)
                none = (count.squeeze(-1) == 0)
                P[s[none], a, s[none]] += self.slip
        return P
