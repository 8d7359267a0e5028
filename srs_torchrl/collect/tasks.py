"""What a participant is asked, and which answers are valid: one task per domain.

A task holds the map (drawn from the env's own data: :func:`~srs_torchrl.envs.fourrooms.parse_layout`
for four-rooms, :class:`~srs_torchrl.envs.pinball_map.PinballMap` for pinball), the limits of a
submission, and :meth:`Task.parse`, the one place that turns a request's JSON into stored subgoals
or refuses it with a :class:`SubmissionError` whose message the page shows as it is. The web app,
the ``/api/check`` call the page makes on every click and the final submission all go through it,
so the page and the API can never disagree on what is valid.
"""
from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

from srs_torchrl.envs.fourrooms import FOURROOMS_LAYOUT, parse_layout
from srs_torchrl.envs.pinball_map import STANDARD_MAPS, PinballMap

__all__ = ["DOMAINS", "FourRoomsTask", "LongNumber", "PickPlaceTask", "PinballTask", "SubmissionError", "Task",
           "json_kind", "limits_text", "make_task"]

#: The domains a server can ask about.
DOMAINS = ("fourrooms", "pinball", "pickplace")

#: The paper's question for pick-and-place (its user study, section "Pick and Place Task"): a
#: question on how a person would teach the behaviour, with the sentence the authors added after
#: a preliminary study in which people did not know how to teach a robot.
PICKPLACE_QUESTION = (
    "How would you teach the robot to pick up the block and put it on the target? "
    "Please teach behavior like you would teach your child."
)

PRIVACY = (
    "We store only your answer, a random participant id, the time and the map. We do not ask for "
    "or store your name or e-mail address. Taking part is voluntary: close the page at any time to stop."
)

FOURROOMS_INSTRUCTIONS = """\
A robot starts in the red cell (S) and has to reach the blue cell (G). It moves one cell at a \
time, up, down, left or right, and cannot pass through the dark walls. It does not know the map: \
it learns by trial and error, and that is slow.

You can help it learn faster. Mark the subgoals you would pass through, in order, on a good way \
from S to G. A subgoal is a place the robot should reach on its way; you do not need to draw the \
whole path, only the few places that matter.

Click a white cell to place the next subgoal; its number shows the order. Without a mouse, press \
Tab to reach the map, move the dashed frame with the arrow keys and press Enter. The start and the \
goal are not subgoals, and each cell can be chosen once. Undo removes the last subgoal and Clear \
removes them all. Press Submit when you are done."""

PINBALL_INSTRUCTIONS = """\
A ball starts at the red cross and has to reach the blue circle. It can be pushed up, down, left \
or right, keeps rolling, and bounces off the grey obstacles. It does not know the map: it learns \
by trial and error, and that is slow.

You can help it learn faster. Mark the subgoals you would pass through, in order, on a good way \
from the red cross to the blue circle. A subgoal is a place the ball should pass on its way; the \
green circle around it shows how close the ball's centre has to come.

Click a point in the white free space to place the next subgoal; its number shows the order. The \
whole circle has to lie in the white free space: a circle that touches a grey obstacle, leaves the \
map, covers the start or touches the target is drawn red and not placed, with the reason. Without \
a mouse, press Tab to reach the map, move the dashed circle with the arrow keys and press Enter. \
Undo removes the last subgoal and Clear removes them all. Press Submit when you are done."""

PICKPLACE_INSTRUCTIONS = """\
A robot arm stands at a table. On the table lies a block, and above the table floats a target \
(a small red ball). The robot has to pick the block up with its gripper (two fingers that open \
and close) and hold it at the target. It does not know how: it learns by trial and error, and \
that is slow. Robots that are still learning push the block away, close the gripper too early or \
lift nothing.

Glossary. Gripper: the robot's hand, two fingers that open and close. Grasp: close the gripper \
around the block so that it is held. Target: the place where the block has to end up.

On the next page you will see the scene and be asked how you would teach the robot. Write what it \
should achieve, and in which order, rather than how to move each joint."""

#: The pick-and-place task page, under the picture of the scene and above the question.
PICKPLACE_SCENE = """The scene, as the robot's simulator draws it: the robot arm with its gripper (the two fingers at \
the end of the arm), the block (the small black cube on the table) and the target (the small red \
ball above the table), where the block has to end up.

Write what the robot should achieve, and in which order, rather than how to move each joint."""

#: The picture of the scene: a MuJoCo render of the task (``python -m srs_torchrl.collect.scene`` remakes it).
PICKPLACE_PICTURE = {"src": "/static/pickplace-scene.png", "width": 640, "height": 400,
                     "alt": "The Fetch robot arm at a white table; a small black block lies on the table and a "
                            "small red ball, the target, floats above it."}


class SubmissionError(ValueError):
    """A request the app refuses; ``str(error)`` is the message shown to the participant.

    Args:
        message: what was wrong and what is expected, in words a participant understands.
        status: the HTTP status the API answers with (422 by default).

    Examples:
        >>> err = SubmissionError("empty submission: place at least one subgoal")
        >>> str(err), err.status
        ('empty submission: place at least one subgoal', 422)
    """

    def __init__(self, message: str, status: int = 422):
        super().__init__(message)
        self.status = status


class LongNumber:
    """An integer of a request too long to convert (see :mod:`~srs_torchrl.collect.jsonbody`): no field takes it.

    Examples:
        >>> LongNumber(5000)
        a 5000-digit number
    """

    def __init__(self, digits: int):
        self.digits = digits

    def __repr__(self) -> str:
        return f"a {self.digits}-digit number"


def json_kind(value) -> str:
    """What a JSON value is, in words: ``null``, ``true``, a number, text, a list, an object.

    Examples:
        >>> json_kind(None), json_kind([1]), json_kind("x")
        ('null', 'a list', "text ('x')")
    """
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return f"the number {_show(value)}"
    if isinstance(value, LongNumber):
        return repr(value)
    if isinstance(value, str):
        return f"text ({_show(value)})"
    return "a list" if isinstance(value, list) else "an object"


def _show(value, limit: int = 40) -> str:
    """``repr(value)`` cut to ``limit`` characters: a message never echoes a long input back.

    ``repr`` writes control, format (bidi) and separator characters as escapes, so a message
    cannot carry them to a page's reader or a log.
    """
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _integer(value, what: str) -> int:
    # JSON true/false arrive as Python bools, which are ints: refuse them explicitly.
    if isinstance(value, bool) or not isinstance(value, int):
        raise SubmissionError(f"{what} must be a whole number, got {json_kind(value)}")
    return value


def _number(value, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SubmissionError(f"{what} must be a number, got {json_kind(value)}")
    if not math.isfinite(value):
        raise SubmissionError(f"{what} must be a finite number, got {_show(value)}")
    return float(value)


#: Page data that is not the map: limits and display aids (the fingerprint of a map must not
#: change when the page does, or an earlier study's database no longer matches its map).
_NOT_IN_DIGEST = ("max_subgoals", "min_subgoals", "limits", "scene")


def limits_text(min_subgoals: int, max_subgoals: int) -> str:
    """How many subgoals a participant may place, in words.

    Examples:
        >>> limits_text(1, 5), limits_text(2, 2), limits_text(2, 4)
        ('at most 5', 'exactly 2', '2 to 4')
    """
    if min_subgoals == max_subgoals:
        return f"exactly {max_subgoals}"
    return f"at most {max_subgoals}" if min_subgoals == 1 else f"{min_subgoals} to {max_subgoals}"


def _digest(data) -> str:
    """A short fingerprint of a map's geometry: two servers with the same one showed the same map."""
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]


@dataclass
class Task:
    """The base of the domain tasks: the submission limits and the checks every domain shares.

    Subclasses set ``domain``, ``name`` (the map's name, stored with every participant),
    ``instructions`` and implement :meth:`parse` and :meth:`page_data`.

    Args:
        max_subgoals: most subgoals a submission may have.
        min_subgoals: fewest subgoals a submission must have (at least 1: an empty one is refused).
        instructions: the consent and instructions text, paragraphs separated by blank lines.

    Examples:
        >>> task = make_task("fourrooms", max_subgoals=2)
        >>> task.parse({"subgoals": [{"row": 6, "col": 2}]})
        ([{'row': 6, 'col': 2, 'state': 51}], None)
    """

    max_subgoals: int = 5
    min_subgoals: int = 1
    instructions: str = ""
    domain: str = field(default="", init=False)
    name: str = field(default="", init=False)
    _example = ""  # one subgoal as JSON fields, for messages

    def __post_init__(self):
        if self.min_subgoals < 1:
            raise ValueError(f"min_subgoals={self.min_subgoals}: expected at least 1 (an empty submission is "
                             f"always refused)")
        if self.max_subgoals < self.min_subgoals:
            raise ValueError(f"max_subgoals={self.max_subgoals} is below min_subgoals={self.min_subgoals}")

    @property
    def digest(self) -> str:
        """A fingerprint of the map (and question) the participant saw."""
        return _digest({k: v for k, v in self.page_data().items() if k not in _NOT_IN_DIGEST})

    def page_data(self) -> dict:
        """What the page needs to draw the task, as JSON-able data."""
        raise NotImplementedError

    def parse(self, payload: dict, final: bool = True) -> tuple[list[dict], str | None]:
        """Checks a request's JSON object and returns ``(subgoals, answer)`` to store.

        ``final=False`` is the check made on every click: it skips the minimum count (a
        participant placing the first of two subgoals is not wrong yet).
        Raises :class:`SubmissionError` with the reason otherwise.
        """
        raise NotImplementedError

    def _items(self, payload: dict, final: bool) -> list:
        """The ``subgoals`` list of a map task's request, with its count checked."""
        unknown = sorted(set(payload) - {"participant", "subgoals"})
        if unknown:
            raise SubmissionError(f"unknown field(s) {_show(unknown, 80)}: expected only 'participant' and 'subgoals'")
        if "subgoals" not in payload:
            raise SubmissionError("missing field 'subgoals': expected a list of the subgoals, in order")
        items = payload["subgoals"]
        if not isinstance(items, list):
            raise SubmissionError(f"'subgoals' must be a list of subgoals, got {json_kind(items)}")
        if final and not items:
            raise SubmissionError("empty submission: place at least one subgoal on the map before you submit")
        if len(items) > self.max_subgoals:
            raise SubmissionError(f"too many subgoals: {len(items)} given, at most {self.max_subgoals} are allowed "
                                  f"(undo one to place another)")
        if final and len(items) < self.min_subgoals:
            raise SubmissionError(f"too few subgoals: {len(items)} given, at least {self.min_subgoals} are needed")
        for k, item in enumerate(items, start=1):
            if not isinstance(item, dict):
                raise SubmissionError(f"subgoal {k} must be an object ({{{self._example}}}), got {json_kind(item)}")
        return items

    @staticmethod
    def _fields(item: dict, k: int, names: tuple[str, ...]) -> None:
        unknown = sorted(set(item) - set(names))
        missing = [n for n in names if n not in item]
        if unknown or missing:
            raise SubmissionError(f"subgoal {k} must have exactly the fields {list(names)}, "
                                  f"got {_show(sorted(item), 80)}")


@dataclass
class FourRoomsTask(Task):
    """Four-rooms: the participant clicks cells of the grid; a subgoal is a free cell.

    The grid, its state ids (row-major over free cells), the start (state 0) and the goal (the
    last free cell) are those of :class:`~srs_torchrl.envs.fourrooms.FourRoomsEnv`, so an
    exported ``state`` is the id the trainer uses.

    Args:
        layout: the map as text (``w`` = wall), the paper's by default.
        map_name: the name stored with every submission (``fourrooms`` or the layout file's name).

    Examples:
        >>> task = FourRoomsTask()
        >>> task.parse({"subgoals": [{"row": 3, "col": 6}, {"row": 10, "col": 6}]})[0]
        [{'row': 3, 'col': 6, 'state': 25}, {'row': 10, 'col': 6, 'state': 88}]
        >>> task.parse({"subgoals": [{"row": 0, "col": 0}]})
        Traceback (most recent call last):
        ...
        srs_torchrl.collect.tasks.SubmissionError: subgoal 1: cell (row 0, col 0) is a wall: choose a free (white) cell
    """

    layout: str = FOURROOMS_LAYOUT
    map_name: str = "fourrooms"
    _example = '"row": 6, "col": 2'

    def __post_init__(self):
        super().__post_init__()
        self.domain, self.name = "fourrooms", self.map_name
        self.instructions = self.instructions or FOURROOMS_INSTRUCTIONS
        cells, _, grid = parse_layout(self.layout)
        self._grid = grid.tolist()
        self._cells = cells.tolist()
        self.start, self.goal = 0, len(self._cells) - 1  # the env's defaults (start=0, goal=None)

    @property
    def shape(self) -> tuple[int, int]:
        return len(self._grid), len(self._grid[0])

    def page_data(self) -> dict:
        return {
            "domain": self.domain, "map": self.name, "rows": self.shape[0], "cols": self.shape[1],
            "free": [[int(s >= 0) for s in row] for row in self._grid],
            "start": self._cells[self.start], "goal": self._cells[self.goal],
            "max_subgoals": self.max_subgoals, "min_subgoals": self.min_subgoals,
        }

    def parse(self, payload: dict, final: bool = True) -> tuple[list[dict], str | None]:
        out = []
        height, width = self.shape
        for k, item in enumerate(self._items(payload, final), start=1):
            self._fields(item, k, ("row", "col"))
            r = _integer(item["row"], f"subgoal {k}: 'row'")
            c = _integer(item["col"], f"subgoal {k}: 'col'")
            if not (0 <= r < height and 0 <= c < width):
                raise SubmissionError(f"subgoal {k}: cell (row {r}, col {c}) is outside the map ({height} rows x "
                                      f"{width} columns, counted from 0)")
            state = self._grid[r][c]
            if state < 0:
                raise SubmissionError(f"subgoal {k}: cell (row {r}, col {c}) is a wall: choose a free (white) cell")
            if state in (self.start, self.goal):
                which = "the start (S)" if state == self.start else "the goal (G)"
                raise SubmissionError(f"subgoal {k}: cell (row {r}, col {c}) is {which}: a subgoal is a place on the "
                                      f"way between them, choose another cell")
            earlier = [j for j, g in enumerate(out, start=1) if g["state"] == state]
            if earlier:
                raise SubmissionError(f"subgoal {k}: cell (row {r}, col {c}) is subgoal {earlier[0]} already: each "
                                      f"cell can be a subgoal once")
            out.append({"row": r, "col": c, "state": state})
        return out, None


@dataclass
class PinballTask(Task):
    """Pinball: the participant clicks points; a subgoal is a circle that lies wholly in free space.

    The test is :func:`~srs_torchrl.envs.pinball_subgoals.subgoal_fit`, the one the trainer makes
    of a subgoal file's centres, here on the whole circle: a circle that overlaps an obstacle or a
    wall, or reaches past the map's edge, is refused (the trainer, which must keep reading the
    paper's data, tests centres only). A circle may not cover a start point or touch the target
    (those are not places on the way), nor repeat an earlier subgoal. The circle's radius is the
    target's unless ``radius`` is given; it is exported as the ``radius`` column.

    Args:
        map: a :class:`PinballMap` (the paper's ``simple`` map by default).
        map_name: the name stored with every submission.
        radius: the subgoal circle radius (default: the map's target radius, as in the paper).

    Examples:
        >>> task = PinballTask()
        >>> task.parse({"subgoals": [{"x": 0.3, "y": 0.75}]})[0]
        [{'x': 0.3, 'y': 0.75, 'radius': 0.04}]
        >>> task.parse({"subgoals": [{"x": 1.5, "y": 0.5}]})
        Traceback (most recent call last):
        ...
        srs_torchrl.collect.tasks.SubmissionError: subgoal 1: point (1.500, 0.500) is outside the map: ...
        >>> task.parse({"subgoals": [{"x": 0.33, "y": 0.9}]})
        Traceback (most recent call last):
        ...
        srs_torchrl.collect.tasks.SubmissionError: subgoal 1: point (0.330, 0.900): its circle (radius 0.04) ...
    """

    map: PinballMap | None = None
    map_name: str = "simple"
    radius: float | None = None
    _example = '"x": 0.3, "y": 0.75'

    def __post_init__(self):
        super().__post_init__()
        self.domain, self.name = "pinball", self.map_name
        self.instructions = self.instructions or PINBALL_INSTRUCTIONS
        if self.map is None:
            self.map = PinballMap.standard("simple")
        if self.radius is None:
            self.radius = self.map.target_radius
        if not (self.radius > 0):
            raise ValueError(f"radius={self.radius}: expected a subgoal radius > 0")

    def page_data(self) -> dict:
        m = self.map
        walls = [bool(((p.amin(0) <= 0.0) & (p.amax(0) >= 1.0)).any()) for p in m.polygons]
        return {
            "domain": self.domain, "map": self.name, "polygons": [p.tolist() for p in m.polygons], "walls": walls,
            "start": m.start.tolist(), "target": list(m.target), "target_radius": m.target_radius,
            "ball_radius": m.ball_radius, "radius": self.radius,
            "max_subgoals": self.max_subgoals, "min_subgoals": self.min_subgoals,
        }

    def _refusal(self, k: int, x: float, y: float) -> str | None:
        """Why the circle around ``(x, y)`` cannot be subgoal ``k`` (the trainer's test, whole circle), or None."""
        import torch

        from srs_torchrl.envs.pinball_subgoals import FIT_REASONS, subgoal_fit

        at, r = f"subgoal {k}: point ({x:.3f}, {y:.3f})", f"{self.radius:g}"
        fit = FIT_REASONS[int(subgoal_fit(self.map, torch.tensor([[x, y]], dtype=torch.float64), self.radius)[0])]
        if fit == "outside":
            return f"{at} is outside the map: x and y must lie in [0, 1]"
        if fit == "inside":
            return f"{at} is inside an obstacle or a wall: choose a point in the white free space"
        if fit == "leaves":
            return (f"{at}: its circle (radius {r}) reaches past the edge of the map: place it at least {r} from "
                    f"the edge")
        if fit == "overlaps":
            return (f"{at}: its circle (radius {r}) overlaps an obstacle or a wall: the whole circle must lie in the "
                    f"white free space, move it at least {r} away from the grey shapes")
        m = self.map
        starts = [s for s in m.start.tolist() if math.dist(s, (x, y)) < self.radius]
        if starts:
            return f"{at}: its circle covers the start (the red cross): a subgoal is a place on the way, move it away"
        if math.dist(m.target, (x, y)) < self.radius + m.target_radius:
            return (f"{at}: its circle touches the target (the blue circle): the target is the goal, not a subgoal; "
                    f"place subgoals on the way to it")
        return None

    def parse(self, payload: dict, final: bool = True) -> tuple[list[dict], str | None]:
        out = []
        for k, item in enumerate(self._items(payload, final), start=1):
            self._fields(item, k, ("x", "y"))
            x = _number(item["x"], f"subgoal {k}: 'x'")
            y = _number(item["y"], f"subgoal {k}: 'y'")
            reason = self._refusal(k, x, y)
            if reason:
                raise SubmissionError(reason)
            earlier = [j for j, g in enumerate(out, start=1) if (g["x"], g["y"]) == (x, y)]
            if earlier:
                raise SubmissionError(f"subgoal {k}: point ({x:.3f}, {y:.3f}) is subgoal {earlier[0]} already: each "
                                      f"point can be a subgoal once")
            out.append({"x": x, "y": y, "radius": self.radius})
        return out, None


@dataclass
class PickPlaceTask(Task):
    """Pick-and-place: a free-text answer to the paper's question (no map: the paper found a GUI hard).

    The answer is stored as written and escaped wherever it is shown. Turning answers into box
    subgoals (``srs_torchrl/data/pickplace/human_subgoals.json``) is a person's work, as it was in
    the paper: every participant named the same two, reach a graspable pose, then grasp.

    Args:
        question: the question shown above the answer box.
        max_chars: the longest answer accepted.

    Examples:
        >>> task = PickPlaceTask()
        >>> task.parse({"answer": "  First open the hand above the block.  "})
        ([], 'First open the hand above the block.')
        >>> task.parse({"answer": "   "})
        Traceback (most recent call last):
        ...
        srs_torchrl.collect.tasks.SubmissionError: empty submission: write your answer in the box before you submit
    """

    question: str = PICKPLACE_QUESTION
    max_chars: int = 5000
    map_name: str = "FetchPickAndPlace"

    def __post_init__(self):
        super().__post_init__()
        self.domain, self.name = "pickplace", self.map_name
        self.instructions = self.instructions or PICKPLACE_INSTRUCTIONS

    def page_data(self) -> dict:
        return {"domain": self.domain, "map": self.name, "question": self.question, "max_chars": self.max_chars,
                "scene": PICKPLACE_PICTURE}

    def parse(self, payload: dict, final: bool = True) -> tuple[list[dict], str | None]:
        unknown = sorted(set(payload) - {"participant", "answer"})
        if unknown:
            raise SubmissionError(f"unknown field(s) {_show(unknown, 80)}: expected only 'participant' and 'answer'")
        answer = payload.get("answer")
        if not isinstance(answer, str):
            what = "nothing (the field is missing)" if "answer" not in payload else json_kind(answer)
            raise SubmissionError(f"'answer' must be text (your answer to the question), got {what}")
        answer = answer.strip()
        if final and not answer:
            raise SubmissionError("empty submission: write your answer in the box before you submit")
        if len(answer) > self.max_chars:
            raise SubmissionError(f"the answer is too long: {len(answer)} characters, at most {self.max_chars}")
        return [], answer


def make_task(domain: str = "fourrooms", map: str | None = None, max_subgoals: int = 5, min_subgoals: int = 1,
              radius: float | None = None, instructions: str | None = None) -> Task:
    """The task a server asks about, from its command-line options.

    Args:
        domain: ``fourrooms``, ``pinball`` or ``pickplace``.
        map: four-rooms: a layout text file (``w`` = wall; default the paper's map), checked by
            :func:`~srs_torchrl.collect.maps.check_layout`; pinball: a standard map name (``simple``,
            ``hard``, ...) or a map file in the map format; pickplace: unused.
        max_subgoals, min_subgoals: the limits of a submission.
        radius: pinball subgoal radius (default the target's).
        instructions: the consent/instructions text (default: the domain's own).

    Examples:
        >>> make_task("pinball", "hard").name
        'hard'
        >>> make_task("maze")
        Traceback (most recent call last):
        ...
        ValueError: domain='maze': expected one of ('fourrooms', 'pinball', 'pickplace')
    """
    common = dict(max_subgoals=max_subgoals, min_subgoals=min_subgoals, instructions=instructions or "")
    if domain == "fourrooms":
        if map in (None, "fourrooms"):
            return FourRoomsTask(**common)
        from srs_torchrl.collect.maps import read_layout_file

        return FourRoomsTask(layout=read_layout_file(map), map_name=Path(map).name, **common)
    if domain == "pinball":
        from srs_torchrl.collect.maps import read_pinball_file

        name = map or "simple"
        if name in STANDARD_MAPS:
            return PinballTask(map=PinballMap.standard(name), map_name=name, radius=radius, **common)
        if not Path(name).is_file():
            raise ValueError(f"--map {name!r}: neither a standard pinball map {list(STANDARD_MAPS)} nor a map file")
        return PinballTask(map=read_pinball_file(name), map_name=Path(name).name, radius=radius, **common)
    if domain == "pickplace":
        return PickPlaceTask(**common)
    raise ValueError(f"domain={domain!r}: expected one of {DOMAINS}")
