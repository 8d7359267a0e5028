"""Subgoal predicates for MiniGrid's DoorKey, and its random subgoal series (RSRS).

The human-obvious series of DoorKey is "pick up the key, open the door, reach the goal": none
of them is a region of the observation (the agent's egocentric view), so they are predicates
over the env's state, ``predicate(env, obs, info) -> bool``, named in a subgoal file as
``srs_torchrl.envs.minigrid_predicates:has_key`` (``data/doorkey/human_subgoals.yaml``).
RSRS draws random cells instead: :func:`agent_at` with the cell as arguments, drawn as
:func:`~srs_torchrl.shaping.sources.random_series` draws random states elsewhere.

``minigrid`` is imported only where a layout is built (``pip install "srs_torchrl[minigrid]"``);
the predicates read plain attributes of ``env.unwrapped`` (``carrying``, ``grid``, ``agent_pos``).
"""
from __future__ import annotations

import torch

from srs_torchrl.shaping.sources import random_series

__all__ = ["agent_at", "at_goal", "door_open", "doorkey_cells", "has_key", "random_doorkey_subgoals"]

PREDICATES = "srs_torchrl.envs.minigrid_predicates"


def _objects(env, kind: str):
    grid = env.unwrapped.grid
    return [o for o in grid.grid if o is not None and o.type == kind]


def has_key(env, obs=None, info=None) -> bool:
    """The agent carries a key (``env.unwrapped.carrying`` is a ``Key``)."""
    carrying = env.unwrapped.carrying
    return carrying is not None and carrying.type == "key"


def door_open(env, obs=None, info=None) -> bool:
    """A door of the grid is open (DoorKey has one)."""
    return any(door.is_open for door in _objects(env, "door"))


def at_goal(env, obs=None, info=None) -> bool:
    """The agent stands on a goal cell."""
    cell = env.unwrapped.grid.get(*env.unwrapped.agent_pos)
    return cell is not None and cell.type == "goal"


def agent_at(env, obs=None, info=None, *, x: int, y: int) -> bool:
    """The agent stands on cell ``(x, y)`` (column, row; MiniGrid's ``agent_pos``)."""
    pos = env.unwrapped.agent_pos
    return int(pos[0]) == x and int(pos[1]) == y


def doorkey_cells(env_id: str = "MiniGrid-DoorKey-5x5-v0", layouts: int = 200) -> torch.Tensor:
    """``[M, 2]`` the cells ``(x, y)`` the agent can stand on in some DoorKey layout, but the goal.

    DoorKey draws its wall column, door and key anew on every reset; a cell counts when it is
    not a wall in at least one of the layouts of seeds ``0..layouts-1`` (the door's cells
    included: the agent stands there once it is open). The goal cell is left out (it ends the
    episode), as four-rooms' RSRS leaves out the start and the goal.
    """
    import gymnasium as gym
    import minigrid  # noqa: F401 - registers the MiniGrid envs

    env = gym.make(env_id)
    free, goal = set(), None
    for seed in range(layouts):
        env.reset(seed=seed)
        grid = env.unwrapped.grid
        for x in range(grid.width):
            for y in range(grid.height):
                cell = grid.get(x, y)
                if cell is not None and cell.type == "goal":
                    goal = (x, y)
                if cell is None or cell.type != "wall":
                    free.add((x, y))
    env.close()
    free.discard(goal)
    return torch.tensor(sorted(free))


def random_doorkey_subgoals(n_series: int = 10, length: int = 3, seed: int = 0,
                            env_id: str = "MiniGrid-DoorKey-5x5-v0", cells: torch.Tensor | None = None) -> dict:
    """RSRS for DoorKey: ``n_series`` series of ``length`` distinct random cells, as a subgoal document.

    The cells are drawn by :func:`~srs_torchrl.shaping.sources.random_series` (its own seeded
    generator: the same seed gives the same series) from :func:`doorkey_cells` (or ``cells``),
    each subgoal an :func:`agent_at` predicate. ``length`` 3 matches the human series (key,
    door, goal). The result is the dict a subgoal file holds: give it to
    :func:`~srs_torchrl.shaping.subgoal_file.parse_subgoal_doc`, or write it with
    ``yaml.safe_dump`` to keep the draw beside a run.

    Examples:
        >>> cells = torch.tensor([[1, 1], [1, 2], [2, 1], [3, 3]])
        >>> doc = random_doorkey_subgoals(n_series=2, length=2, seed=0, cells=cells)
        >>> [[sg["args"] for sg in s["subgoals"]] for s in doc["series"]]
        [[{'x': 1, 'y': 1}, {'x': 1, 'y': 2}], [{'x': 1, 'y': 1}, {'x': 2, 'y': 1}]]
    """
    cells = doorkey_cells(env_id) if cells is None else torch.as_tensor(cells)
    series = random_series(cells, n_series, length, seed)
    doc = {"description": f"RSRS for {env_id}: {n_series} series of {length} random cells (seed {seed})",
           "series": []}
    for n in range(series.num_series):
        subgoals = []
        for k, (x, y) in enumerate(series.centres[n].round().long().tolist()):
            subgoals.append({"name": f"cell{k + 1}_{x}_{y}", "kind": "predicate",
                             "predicate": f"{PREDICATES}:agent_at", "args": {"x": x, "y": y}})
        doc["series"].append({"label": n, "subgoals": subgoals})
    return doc
