"""A custom ``--map`` file, checked before any participant sees it.

Four-rooms: the file must be a grid of the layout characters of
:func:`~srs_torchrl.envs.fourrooms.parse_layout` (``w`` or ``#`` a wall, a space a free cell),
every row as long as the first, with at least two free cells, and the goal (the last free cell,
as :class:`~srs_torchrl.envs.fourrooms.FourRoomsEnv` has it) reachable from the start (the first
free cell) in moves up, down, left and right. Pinball: the file must parse as the map format of
:class:`~srs_torchrl.envs.pinball_map.PinballMap` (the error names the line), with the target's
centre in free space. Anything else (a pinball ``.cfg`` given as a four-rooms map, ``/etc/passwd``,
a binary file) is refused with the reason.
"""
from __future__ import annotations

from collections import deque
from pathlib import Path

from srs_torchrl.envs.pinball_map import PinballMap

__all__ = ["LAYOUT_CHARACTERS", "check_layout", "read_layout_file", "read_pinball_file"]

#: The characters a four-rooms layout file may hold (besides line breaks).
LAYOUT_CHARACTERS = ("w", "#", " ")


def _text(path: Path, what: str) -> str:
    if not path.is_file():
        raise ValueError(f"--map {str(path)!r}: no such {what} file")
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError as e:
        raise ValueError(f"--map {str(path)!r}: not a text file (byte {e.object[e.start]:#04x} at position "
                         f"{e.start} is not UTF-8): expected a {what}") from None


def check_layout(text: str, source: str = "<layout>") -> str:
    """Returns ``text`` if it is a valid four-rooms layout; else a ``ValueError`` naming the line and column.

    Examples:
        >>> print(check_layout("wwwww\\nw   w\\nwwwww"))
        wwwww
        w   w
        wwwww
        >>> check_layout("root:x:0:0:root:/root:/bin/bash")
        Traceback (most recent call last):
        ...
        ValueError: <layout>: line 1, column 1: character 'r' is not a layout character: expected 'w' or '#' ...
        >>> check_layout("wwwww\\nw w w\\nwwwww")
        Traceback (most recent call last):
        ...
        ValueError: <layout>: the goal (line 2, column 4; the last free cell) cannot be reached from the start ...
    """
    rows = text.strip("\n").split("\n")
    rows = [r[:-1] if r.endswith("\r") else r for r in rows]  # Windows line ends
    if not any(rows):
        raise ValueError(f"{source}: the layout is empty: expected rows of 'w' (a wall) and ' ' (a free cell)")
    for i, row in enumerate(rows, start=1):
        for j, ch in enumerate(row, start=1):
            if ch not in LAYOUT_CHARACTERS:
                shown = repr(ch) if ch.isprintable() else f"U+{ord(ch):04X}"
                raise ValueError(f"{source}: line {i}, column {j}: character {shown} is not a layout character: "
                                 f"expected 'w' or '#' (a wall) or a space (a free cell)")
        if len(row) != len(rows[0]):
            raise ValueError(f"{source}: line {i} has {len(row)} characters, line 1 has {len(rows[0])}: expected a "
                             f"rectangular grid, every line as long as the first (an editor may have removed "
                             f"trailing spaces)")
    free = [(i, j) for i, row in enumerate(rows) for j, ch in enumerate(row) if ch == " "]
    if len(free) < 2:
        raise ValueError(f"{source}: the layout has {len(free)} free cell(s): expected at least two (the start is "
                         f"the first free cell, the goal the last)")
    start, goal = free[0], free[-1]
    seen, todo = {start}, deque([start])
    while todo:
        i, j = todo.popleft()
        for n in ((i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)):
            if n not in seen and 0 <= n[0] < len(rows) and 0 <= n[1] < len(rows[0]) and rows[n[0]][n[1]] == " ":
                seen.add(n)
                todo.append(n)
    if goal not in seen:
        raise ValueError(f"{source}: the goal (line {goal[0] + 1}, column {goal[1] + 1}; the last free cell) cannot "
                         f"be reached from the start (line {start[0] + 1}, column {start[1] + 1}; the first free "
                         f"cell) in moves up, down, left and right: expected a path of free cells between them")
    return text


def read_layout_file(path: str | Path) -> str:
    """The text of a four-rooms ``--map`` file, checked with :func:`check_layout`."""
    path = Path(path)
    text = _text(path, "four-rooms layout (a text grid, 'w' = wall, ' ' = free)")
    try:
        return check_layout(text, source=f"--map {str(path)!r}")
    except ValueError as e:
        raise ValueError(f"{e} (a four-rooms map is a text grid of 'w' and spaces)") from None


def read_pinball_file(path: str | Path) -> PinballMap:
    """A pinball ``--map`` file parsed as the map format, with the target's centre in free space."""
    path = Path(path)
    text = _text(path, "pinball map (lines 'ball R', 'target X Y R', 'start X Y', 'polygon X1 Y1 ...')")
    try:
        pmap = PinballMap.from_text(text, source=str(path))
    except ValueError as e:
        raise ValueError(f"--map {str(path)!r}: not a pinball map file: {e}") from None
    import torch

    if not bool(pmap.is_free(torch.tensor([pmap.target], dtype=torch.float64))[0]):
        raise ValueError(f"--map {str(path)!r}: the target's centre {pmap.target} is inside an obstacle or a wall: "
                         f"expected it in free space")
    return pmap
