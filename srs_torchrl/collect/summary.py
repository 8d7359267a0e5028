"""What has been collected: a table of the submissions and a picture of their subgoals.

The four-rooms picture is the report's subgoal heat map (``subgoals_fourrooms.png`` of
``python -m srs_torchrl.report``): how often each cell was chosen, walls dark, on the viridis
scale, here with the counts written in the cells as in the paper's figure. The pinball picture
is :func:`srs_torchrl.plots.pinball.save_pinball_figure` of the series: the map with every
participant's numbered subgoal circles. Pick-and-place has no map; its table shows the answers.

Everything a participant or a map file wrote reaches the terminal through
:func:`~srs_torchrl.collect.safe_text.visible`: an escape sequence, a NUL or a right-to-left
override in an answer is printed as ``\\x1b``, ``\\x00``, ``\\u202e`` and does nothing.
"""
from __future__ import annotations

import os
from pathlib import Path

from srs_torchrl.collect.safe_text import visible
from srs_torchrl.collect.store import SubmissionStore
from srs_torchrl.collect.tasks import FourRoomsTask, PinballTask, Task, make_task

__all__ = ["fourrooms_heatmap", "plot_subgoals", "summary_table", "task_for_group"]


def _one_line(text: str, width: int) -> str:
    """``text`` on one line of at most ``width`` characters, every control character visible.

    Examples:
        >>> _one_line("First reach.\\nThen \\x1b[2Jgrasp.", 60)
        'First reach.\\\\nThen \\\\x1b[2Jgrasp.'
    """
    text = visible((text or "").strip())
    return text if len(text) <= width else text[: width - 3] + "..."


def _title(submissions: list[dict]) -> str:
    n = len(submissions)
    return f"subgoals chosen ({n} participant{'' if n == 1 else 's'})"


def summary_table(store: SubmissionStore, domain: str | None = None) -> str:
    """A plain-text table: per domain and map, how many started and submitted, then one line per submission.

    Examples:
        >>> import tempfile
        >>> store = SubmissionStore(Path(tempfile.mkdtemp()) / "db.sqlite")
        >>> pid = store.add_participant("fourrooms", "fourrooms", "d1")
        >>> _ = store.add_submission(pid, [{"row": 6, "col": 2, "state": 51}])
        >>> print(summary_table(store))  # doctest: +ELLIPSIS
        fourrooms, map fourrooms: 1 started, 1 submitted
          series  submitted (UTC)          participant  subgoals
               1  ...  ...     (6,2)
    """
    lines = []
    groups = [g for g in store.groups() if domain is None or g["domain"] == domain]
    if not groups:
        return f"{store.path}: no participants yet" + (f" for domain {domain!r}" if domain else "")
    for g in groups:
        lines.append(f"{g['domain']}, map {visible(g['map'])}: {g['started']} started, {g['submitted']} submitted")
        subs = [s for s in store.submissions(domain=g["domain"], map=g["map"]) if s["map_digest"] == g["map_digest"]]
        if not subs:
            continue
        what = "answer" if g["domain"] == "pickplace" else "subgoals"
        lines.append(f"  {'series':>6}  {'submitted (UTC)':<23}  {'participant':<11}  {what}")
        for s in subs:
            if g["domain"] == "pickplace":
                shown = _one_line(s["answer"], 60)
            elif g["domain"] == "fourrooms":
                shown = " -> ".join(f"({x['row']},{x['col']})" for x in s["subgoals"])
            else:
                shown = " -> ".join(f"({x['x']:.3f},{x['y']:.3f})" for x in s["subgoals"])
            # The id's first 8 hex digits tell submissions apart; the whole id is in the database.
            when, who = visible(s["submitted_at"][:23]), visible(s["participant_id"][:8])
            lines.append(f"  {s['id']:>6}  {when:<23}  {who:<11}  {shown}")
    return "\n".join(lines)


def task_for_group(group: dict, map: str | None = None) -> Task:
    """The task (and so the map to draw) a database group was collected on.

    A standard map is known by its name; a map from a file needs ``map`` (its path), and the
    file must still be the map that was shown (the same fingerprint).
    """
    task = make_task(group["domain"], map if map is not None else group["map"])
    if task.digest != group["map_digest"]:
        raise ValueError(f"the {group['domain']} map {group['map']!r} of the submissions is not the map "
                         f"{map or group['map']!r} (their fingerprints differ): give --map with the file "
                         f"the server was started with")
    return task


def fourrooms_heatmap(task: FourRoomsTask, submissions: list[dict], path: str | os.PathLike) -> Path:
    """How often each cell was chosen as a subgoal, as the report draws it (walls dark, viridis).

    Examples:
        >>> import tempfile
        >>> subs = [{"subgoals": [{"row": 6, "col": 2, "state": 51}]}]
        >>> out = fourrooms_heatmap(FourRoomsTask(), subs, Path(tempfile.mkdtemp()) / "heat.png")
        >>> out.read_bytes()[:4]
        b'\\x89PNG'
    """
    import numpy as np
    from matplotlib import colormaps
    from matplotlib.figure import Figure

    height, width = task.shape
    free = np.array(task.page_data()["free"], dtype=bool)
    counts = np.zeros((height, width))
    for s in submissions:
        for g in s["subgoals"]:
            counts[g["row"], g["col"]] += 1
    fig = Figure(figsize=(4.4, 3.8), layout="constrained")
    ax = fig.add_subplot()
    cmap = colormaps["viridis"].with_extremes(bad="0.15")  # walls, as in the report
    im = ax.imshow(np.where(free, counts, np.nan), cmap=cmap)
    for (r, c), n in np.ndenumerate(counts):
        if n:
            ax.text(c, r, f"{int(n)}", ha="center", va="center", fontsize=7,
                    color="black" if n > counts.max() / 2 else "white")
    data = task.page_data()
    # Start and goal as a coloured frame with the letter in the corner: a count in the cell stays readable.
    from matplotlib.patches import Rectangle

    for (r, c), label, color in ((data["start"], "S", "tab:red"), (data["goal"], "G", "tab:blue")):
        ax.add_patch(Rectangle((c - 0.45, r - 0.45), 0.9, 0.9, fill=False, edgecolor=color, linewidth=2.5))
        ax.text(c - 0.5, r - 0.5, label, ha="left", va="top", fontsize=6, fontweight="bold", color="white",
                bbox={"boxstyle": "square,pad=0.1", "facecolor": color, "edgecolor": "none"})
    ax.set(title=_title(submissions), xticks=[], yticks=[])
    fig.colorbar(im, ax=ax, fraction=0.046, label="times chosen")
    path = Path(path)
    fig.savefig(path, dpi=120)
    return path


def plot_subgoals(task: Task, submissions: list[dict], path: str | os.PathLike) -> Path:
    """The domain's picture of the submissions: the heat map (four-rooms) or the map with circles (pinball)."""
    if isinstance(task, FourRoomsTask):
        return fourrooms_heatmap(task, submissions, path)
    if isinstance(task, PinballTask):
        from srs_torchrl.plots.pinball import save_pinball_figure

        series = {s["id"]: [[g["x"], g["y"]] for g in s["subgoals"]] for s in submissions}
        radii = [g["radius"] for s in submissions for g in s["subgoals"]]  # as stored (the server's --radius)
        return save_pinball_figure(path, task.map, subgoals=series, radius=radii[0] if radii else task.radius,
                                   title=_title(submissions),
                                   legend=len(series) <= 20)
    raise ValueError(f"domain {task.domain!r} has no map to draw: its answers are in the table")
