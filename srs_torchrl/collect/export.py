"""From the database to the project's subgoal CSV schema, the file the trainer reads.

One row per subgoal, one series per submission (its id is the ``series`` label)::

    four-rooms:   series,order,state,row,col      (as srs_torchrl/data/fourrooms/human_subgoals.csv)
    pinball:      series,order,x,y,radius         (as srs_torchrl/data/pinball/human_subgoals.csv)
    pick-place:   series,submitted_at,answer      (the answers, for a person to turn into box subgoals)

A four-rooms or pinball file is read back with
:func:`~srs_torchrl.shaping.sources.read_subgoal_csv` before it replaces the output, so a file
this writes is one ``python -m srs_torchrl.train shaping.subgoals=<file>`` accepts. The export
reads only the database file: it needs no server and no network.

The export never harms the study: :func:`check_out_path` refuses an ``--out`` that is the
database itself (by any spelling, link or hard link), one of SQLite's side files (``-wal``,
``-shm``, ``-journal``), another SQLite database or a folder, before anything is written; the
file is written beside ``--out`` and renamed over it only when complete, and a failed export
leaves nothing behind. Free-text answers are made safe for spreadsheets
(:func:`~srs_torchrl.collect.safe_text.spreadsheet_cell`); the database keeps them as written.
"""
from __future__ import annotations

import csv
import os
from dataclasses import dataclass
from pathlib import Path

from srs_torchrl.collect.safe_text import spreadsheet_cell
from srs_torchrl.collect.store import SubmissionStore

__all__ = ["COLUMNS", "ExportResult", "check_out_path", "export_csv", "select_group", "train_command"]

#: The CSV header of each domain.
COLUMNS = {
    "fourrooms": ("series", "order", "state", "row", "col"),
    "pinball": ("series", "order", "x", "y", "radius"),
    "pickplace": ("series", "submitted_at", "answer"),
}


@dataclass
class ExportResult:
    """What :func:`export_csv` wrote.

    Examples:
        >>> ExportResult(Path("s.csv"), "fourrooms", "fourrooms", 3, 6).series
        3
    """

    path: Path
    domain: str
    map: str
    series: int
    rows: int


def select_group(store: SubmissionStore, domain: str | None = None, map: str | None = None) -> dict:
    """The one (domain, map) whose submissions to use; a clear error if none or several match.

    Series of different maps (or domains) cannot share one subgoal file: a four-rooms state id
    means a cell only for the layout it was clicked on.

    Examples:
        >>> import tempfile
        >>> store = SubmissionStore(Path(tempfile.mkdtemp()) / "db.sqlite")
        >>> select_group(store)
        Traceback (most recent call last):
        ...
        ValueError: ...: no submissions yet
    """
    groups = [g for g in store.groups() if g["submitted"]
              and (domain is None or g["domain"] == domain) and (map is None or g["map"] == map)]
    if not groups:
        which = " and ".join(f"{k} {v!r}" for k, v in (("domain", domain), ("map", map)) if v is not None)
        raise ValueError(f"{store.path}: no submissions yet" + (f" for {which}" if which else ""))
    if len({(g["domain"], g["map"], g["map_digest"]) for g in groups}) > 1:
        listed = ", ".join(f"--domain {g['domain']} --map {g['map']} ({g['submitted']} submitted)" for g in groups)
        raise ValueError(f"{store.path} holds submissions for several maps; choose one: {listed}")
    return groups[0]


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def check_out_path(db: str | os.PathLike, out: str | os.PathLike, option: str = "--out") -> Path:
    """``out`` if an export (or ``summary --plot``) may write it; else a ``ValueError`` saying why.

    ``option`` is the command-line option named in the message. Nothing is written.

    Examples:
        >>> import tempfile
        >>> tmp = Path(tempfile.mkdtemp()); db = SubmissionStore(tmp / "s.sqlite").path
        >>> check_out_path(db, tmp / "mine.csv").name
        'mine.csv'
        >>> check_out_path(db, tmp / "." / "s.sqlite")
        Traceback (most recent call last):
        ...
        ValueError: --out ...: that is the database itself (--db ...): choose another file name, e.g. ....csv
    """
    db, out = Path(db), Path(out)
    suffix = ".png" if option == "--plot" else ".csv"
    if _same_file(db, out) or out.resolve() == db.resolve():
        raise ValueError(f"{option} {str(out)!r}: that is the database itself (--db {str(db)!r}): choose another file "
                         f"name, e.g. {db.with_suffix(suffix).name}")
    for side in ("-wal", "-shm", "-journal"):
        twin = db.with_name(db.name + side)
        if _same_file(twin, out) or out.resolve() == twin.resolve():
            raise ValueError(f"{option} {str(out)!r}: that is SQLite's {side[1:]} file of the database {str(db)!r}; "
                             f"writing it would corrupt the database: choose another file name")
    if out.is_dir():
        raise ValueError(f"{option} {str(out)!r} is a folder: expected a file name, e.g. "
                         f"{str(out / ('subgoals' + suffix))!r}")
    if out.is_file():
        with out.open("rb") as f:
            if f.read(16) == b"SQLite format 3\x00":
                raise ValueError(f"{option} {str(out)!r} is a SQLite database: an export does not overwrite a "
                                 f"database, choose a {suffix} file name")
    if not out.parent.is_dir():
        raise ValueError(f"{option} {str(out)!r}: the folder {str(out.parent)!r} does not exist")
    return out


def export_csv(store: SubmissionStore, out: str | os.PathLike, domain: str | None = None,
               map: str | None = None) -> ExportResult:
    """Writes the submissions of one domain and map to ``out`` in the subgoal CSV schema.

    Examples:
        >>> import tempfile
        >>> from srs_torchrl.collect.tasks import make_task
        >>> tmp = Path(tempfile.mkdtemp())
        >>> store, task = SubmissionStore(tmp / "db.sqlite"), make_task("fourrooms")
        >>> pid = store.add_participant(task.domain, task.name, task.digest)
        >>> _ = store.add_submission(pid, task.parse({"subgoals": [{"row": 6, "col": 2}, {"row": 10, "col": 6}]})[0])
        >>> result = export_csv(store, tmp / "mine.csv")
        >>> print(result.path.read_text().strip())
        series,order,state,row,col
        1,1,51,6,2
        1,2,88,10,6
    """
    group = select_group(store, domain, map)
    subs = store.submissions(domain=group["domain"], map=group["map"])
    subs = [s for s in subs if s["map_digest"] == group["map_digest"]]
    columns = COLUMNS[group["domain"]]
    rows = []
    for s in subs:
        if group["domain"] == "pickplace":
            rows.append({"series": s["id"], "submitted_at": s["submitted_at"],
                         "answer": spreadsheet_cell(s["answer"] or "")})  # no formula when a spreadsheet opens it
            continue
        for k, g in enumerate(s["subgoals"], start=1):
            rows.append({"series": s["id"], "order": k, **{c: g[c] for c in columns[2:]}})
    out = check_out_path(store.path, out)
    tmp = out.with_name(f".{out.name}.tmp")
    if tmp.is_symlink() or tmp.is_file():
        tmp.unlink()  # left by an export that was killed
    try:
        with tmp.open("x", newline="", encoding="utf-8") as f:  # "x": never through a link someone left there
            writer = csv.DictWriter(f, fieldnames=columns)
            writer.writeheader()
            writer.writerows(rows)  # floats are written with repr(): they read back exactly
        if group["domain"] != "pickplace":
            from srs_torchrl.shaping.sources import STATE_COLUMNS, read_subgoal_csv

            try:  # the trainer's own reader: what this writes is what it accepts
                read_subgoal_csv(tmp, STATE_COLUMNS[group["domain"]],
                                 ("radius",) if group["domain"] == "pinball" else ())
            except ValueError as e:
                raise ValueError(f"the exported file does not read back as a subgoal file: {e}") from None
        os.replace(tmp, out)  # a reader of ``out`` never sees half a file
    finally:
        if tmp.is_file() or tmp.is_symlink():
            tmp.unlink()  # a failed export leaves nothing behind
    return ExportResult(out, group["domain"], group["map"], len(subs), len(rows))


def train_command(result: ExportResult) -> str:
    """The training command for an exported file (the env options its map needs).

    Examples:
        >>> train_command(ExportResult(Path("mine.csv"), "pinball", "hard", 3, 6))
        'python -m srs_torchrl.train env=pinball env.map=hard shaping.subgoals=mine.csv'
    """
    from srs_torchrl.envs.pinball_map import STANDARD_MAPS

    env = ""
    if result.domain == "fourrooms" and result.map != "fourrooms":
        env = " env.layout=<the layout file>"  # state ids count the free cells of that layout
    elif result.domain == "pinball":
        env = " env=pinball" + ("" if result.map == "simple" else
                                f" env.map={result.map if result.map in STANDARD_MAPS else '<the map file>'}")
    return f"python -m srs_torchrl.train{env} shaping.subgoals={result.path}"
