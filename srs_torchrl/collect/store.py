"""The submissions database: SQLite through the standard library, with a versioned schema.

What is stored, and nothing else: a random participant id, the time, the domain and map
(its name and a fingerprint of its geometry), and the subgoals (or the free-text answer). No name
or e-mail is ever asked for.

Every write is one transaction (``BEGIN IMMEDIATE`` ... ``COMMIT``) in WAL mode with
``synchronous=FULL``: a submission the server has answered "saved" survives a crash of the
server or of the machine. Each call opens its own connection, so concurrent requests on the
server's thread pool never share one, and SQLite serialises the writers. A participant submits
once: a second submission, even one racing the first, fails on the ``UNIQUE`` constraint.

The schema version is SQLite's ``user_version``. :data:`MIGRATIONS` lists the statements that
take a database from one version to the next; opening a database applies the missing ones, and
a database written by a newer version of this package is refused rather than guessed at.
"""
from __future__ import annotations

import os
import secrets
import sqlite3
from collections.abc import Iterator
from contextlib import contextmanager
from datetime import datetime, timezone
from pathlib import Path

__all__ = ["AlreadySubmitted", "MIGRATIONS", "SCHEMA_VERSION", "SubmissionStore", "UnknownParticipant"]

#: ``MIGRATIONS[v]`` takes a database from version ``v - 1`` to ``v``.
MIGRATIONS: dict[int, tuple[str, ...]] = {
    1: (
        """CREATE TABLE participants (
               id TEXT PRIMARY KEY,            -- random, 128 bits: not guessable, says nothing of the person
               created_at TEXT NOT NULL,       -- UTC, ISO 8601
               domain TEXT NOT NULL,
               map TEXT NOT NULL,
               map_digest TEXT NOT NULL
           )""",
        """CREATE TABLE submissions (
               id INTEGER PRIMARY KEY AUTOINCREMENT,   -- the exported series label
               participant_id TEXT NOT NULL UNIQUE REFERENCES participants(id),
               submitted_at TEXT NOT NULL,
               domain TEXT NOT NULL,
               map TEXT NOT NULL,
               map_digest TEXT NOT NULL,
               answer TEXT                             -- pick-and-place: the free-text answer
           )""",
        """CREATE TABLE subgoals (
               submission_id INTEGER NOT NULL REFERENCES submissions(id),
               ord INTEGER NOT NULL,                   -- 1, 2, ... the order the participant gave
               state INTEGER, row INTEGER, col INTEGER,  -- four-rooms
               x REAL, y REAL, radius REAL,              -- pinball
               PRIMARY KEY (submission_id, ord)
           )""",
    ),
}

#: The version this package writes.
SCHEMA_VERSION = max(MIGRATIONS)

_SUBGOAL_COLUMNS = ("state", "row", "col", "x", "y", "radius")


class UnknownParticipant(LookupError):
    """The participant id is not in the database (a mistyped link, or another database)."""


class AlreadySubmitted(RuntimeError):
    """The participant has submitted already: a participant submits once."""


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="milliseconds")


class SubmissionStore:
    """A SQLite file of participants and their submissions.

    Args:
        path: the database file (created, with its schema, if missing).
        timeout: seconds a writer waits for another one's transaction.

    Examples:
        >>> import tempfile
        >>> store = SubmissionStore(Path(tempfile.mkdtemp()) / "subgoals.sqlite")
        >>> pid = store.add_participant("fourrooms", "fourrooms", "abc")
        >>> store.add_submission(pid, [{"row": 6, "col": 2, "state": 51}])
        1
        >>> [s["subgoals"][0]["state"] for s in store.submissions()]
        [51]
        >>> store.add_submission(pid, [{"row": 3, "col": 6, "state": 25}])
        Traceback (most recent call last):
        ...
        srs_torchrl.collect.store.AlreadySubmitted: participant ... has submitted already
    """

    def __init__(self, path: str | os.PathLike, timeout: float = 30.0):
        self.path = Path(path)
        self.timeout = timeout
        if self.path.parent and not self.path.parent.exists():
            raise ValueError(f"--db {str(self.path)!r}: the folder {str(self.path.parent)!r} does not exist")
        self._migrate()

    # -- connections and the schema -------------------------------------------------------------
    def _connect(self) -> sqlite3.Connection:
        # isolation_level=None: no implicit transactions, each write opens its own explicitly.
        con = sqlite3.connect(self.path, timeout=self.timeout, isolation_level=None)
        con.row_factory = sqlite3.Row
        con.execute("PRAGMA foreign_keys = ON")
        con.execute("PRAGMA synchronous = FULL")  # a committed submission is on disk before "saved"
        return con

    @contextmanager
    def _write(self) -> Iterator[sqlite3.Connection]:
        """One write transaction: everything in the block is stored, or (on an exception) nothing."""
        con = self._connect()
        try:
            con.execute("BEGIN IMMEDIATE")  # take the write lock now: no upgrade deadlock between writers
            try:
                yield con
            except BaseException:
                con.execute("ROLLBACK")
                raise
            con.execute("COMMIT")
        finally:
            con.close()

    @contextmanager
    def _read(self) -> Iterator[sqlite3.Connection]:
        con = self._connect()
        try:
            yield con
        finally:
            con.close()

    def _migrate(self) -> None:
        try:
            with self._read() as con:
                con.execute("PRAGMA journal_mode = WAL")  # readers do not block the writer (persistent)
            with self._write() as con:
                version = con.execute("PRAGMA user_version").fetchone()[0]
                if version > SCHEMA_VERSION:
                    raise ValueError(f"{self.path}: schema version {version} was written by a newer srs_torchrl "
                                     f"(this one reads up to {SCHEMA_VERSION}); upgrade srs_torchrl to read it")
                for v in range(version + 1, SCHEMA_VERSION + 1):
                    for statement in MIGRATIONS[v]:
                        con.execute(statement)
                    con.execute(f"PRAGMA user_version = {v}")  # in the same transaction as the tables
        except sqlite3.DatabaseError as e:
            raise ValueError(f"{self.path}: not a subgoal database ({e})") from None

    @property
    def version(self) -> int:
        """The schema version of the file."""
        with self._read() as con:
            return con.execute("PRAGMA user_version").fetchone()[0]

    # -- writes -----------------------------------------------------------------------------------
    def add_participant(self, domain: str, map: str, map_digest: str) -> str:
        """Registers a participant who agreed to take part; returns their random id."""
        pid = secrets.token_hex(16)
        with self._write() as con:
            con.execute("INSERT INTO participants (id, created_at, domain, map, map_digest) VALUES (?, ?, ?, ?, ?)",
                        (pid, _now(), domain, map, map_digest))
        return pid

    def add_submission(self, participant: str, subgoals: list[dict], answer: str | None = None) -> int:
        """Stores a participant's subgoals (each a dict of :data:`_SUBGOAL_COLUMNS`) or answer.

        Returns the submission id (the exported series label). Raises :class:`UnknownParticipant`
        or :class:`AlreadySubmitted`; then nothing is stored.
        """
        try:
            with self._write() as con:
                p = con.execute("SELECT domain, map, map_digest FROM participants WHERE id = ?",
                                (participant,)).fetchone()
                if p is None:
                    raise UnknownParticipant(f"unknown participant {participant!r}")
                cur = con.execute(
                    "INSERT INTO submissions (participant_id, submitted_at, domain, map, map_digest, answer) "
                    "VALUES (?, ?, ?, ?, ?, ?)", (participant, _now(), p["domain"], p["map"], p["map_digest"], answer))
                sid = cur.lastrowid
                con.executemany(
                    f"INSERT INTO subgoals (submission_id, ord, {', '.join(_SUBGOAL_COLUMNS)}) "
                    f"VALUES (?, ?, {', '.join('?' * len(_SUBGOAL_COLUMNS))})",
                    [(sid, k, *(g.get(c) for c in _SUBGOAL_COLUMNS)) for k, g in enumerate(subgoals, start=1)])
        except sqlite3.IntegrityError as e:
            if "participant_id" in str(e):  # the UNIQUE constraint: this participant submitted already
                raise AlreadySubmitted(f"participant {participant} has submitted already") from None
            raise
        return sid

    # -- reads ------------------------------------------------------------------------------------
    def participant(self, participant: str) -> dict | None:
        """The participant's row (``id``, ``created_at``, ``domain``, ``map``, ``map_digest``), or None."""
        with self._read() as con:
            row = con.execute("SELECT * FROM participants WHERE id = ?", (participant,)).fetchone()
        return None if row is None else dict(row)

    def submission(self, participant: str) -> dict | None:
        """The participant's submission with its subgoals, or None if they have not submitted."""
        found = self.submissions(participant=participant)
        return found[0] if found else None

    def submissions(self, domain: str | None = None, map: str | None = None,
                    participant: str | None = None) -> list[dict]:
        """All submissions (optionally of one domain, map or participant), oldest first.

        Each is a dict: ``id``, ``participant_id``, ``submitted_at``, ``domain``, ``map``,
        ``map_digest``, ``answer`` and ``subgoals`` (a list of dicts in order, the columns the
        domain uses).
        """
        where, args = [], []
        for column, value in (("domain", domain), ("map", map), ("participant_id", participant)):
            if value is not None:
                where.append(f"{column} = ?")
                args.append(value)
        sql = "SELECT * FROM submissions" + (" WHERE " + " AND ".join(where) if where else "") + " ORDER BY id"
        with self._read() as con:
            subs = [dict(r) for r in con.execute(sql, args)]
            for s in subs:
                rows = con.execute("SELECT * FROM subgoals WHERE submission_id = ? ORDER BY ord", (s["id"],))
                s["subgoals"] = [{c: r[c] for c in _SUBGOAL_COLUMNS if r[c] is not None} for r in rows]
        return subs

    def groups(self) -> list[dict]:
        """One entry per (domain, map, map_digest) seen: how many started and how many submitted."""
        with self._read() as con:
            rows = con.execute(
                "SELECT p.domain, p.map, p.map_digest, COUNT(*) AS started, COUNT(s.id) AS submitted "
                "FROM participants p LEFT JOIN submissions s ON s.participant_id = p.id "
                "GROUP BY p.domain, p.map, p.map_digest ORDER BY MIN(p.created_at)").fetchall()
        return [dict(r) for r in rows]
