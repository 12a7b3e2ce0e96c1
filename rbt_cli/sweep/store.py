"""The results file of a sweep: SQLite, one row per finished run, committed as it finishes.

Why SQLite (and not Parquet): it is in the standard library; each row is its own transaction, so a
sweep stopped by Ctrl-C, a crash or a killed machine leaves a consistent file holding every run that
finished; ``--resume`` reads which seeds are done; and the file can be queried as it grows
(``sqlite3 results.sqlite 'select outcome, count(*) from runs group by 1'``, pandas ``read_sql``).
Parquet would need pyarrow and rewriting the file for every row.

A file holds one sweep: its ``meta`` table names the scenario, its fingerprint, the world kind and the
rbt version; a second writer is refused while one holds the file.
"""

from __future__ import annotations

import fcntl
import json
import sqlite3
from collections.abc import Iterable
from pathlib import Path
from typing import IO, Any

from rbt_cli.errors import Problem, RbtError
from rbt_cli.files import not_regular

FORMAT = "rbt-sweep"
FORMAT_VERSION = 1
COLUMNS = (
    "seed",
    "outcome",
    "reason",
    "message",
    "goal_reached",
    "ticks",
    "sim_time_s",
    "preemptions",
    "tick_time_ms",
    "wall_time_s",
    "summary",
)
_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS runs (
  seed INTEGER PRIMARY KEY, outcome TEXT NOT NULL, reason TEXT, message TEXT NOT NULL,
  goal_reached INTEGER NOT NULL, ticks INTEGER NOT NULL, sim_time_s REAL NOT NULL,
  preemptions INTEGER NOT NULL, tick_time_ms REAL NOT NULL, wall_time_s REAL NOT NULL,
  summary TEXT, finished_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
);
"""


class StoreError(RbtError):
    """The results file cannot be used for this sweep."""


class ResultsStore:
    """Open (or create) ``path`` for a sweep with ``meta``; close it with :meth:`close`."""

    def __init__(self, path: Path, meta: dict[str, str], *, resume: bool) -> None:
        self.path = path
        existed = path.exists()
        kind = "a folder" if path.is_dir() else not_regular(path)
        if kind:  # not a results file: neither "already exists, add --resume" nor a wait on a FIFO
            raise StoreError(
                Problem(str(path), message=f"is {kind}, not a results file: choose another --out FILE.sqlite")
            )
        if existed and not resume:
            raise StoreError(
                Problem(
                    str(path),
                    message="already exists: add --resume to finish that sweep, or choose another --out",
                )
            )
        self._lock: IO[bytes] | None = None
        try:
            self._lock = open(path, "ab")  # noqa: SIM115 -- held (and locked) until close()
            fcntl.flock(self._lock.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._close_lock()
            raise StoreError(Problem(str(path), message="another sweep is writing it now")) from None
        except OSError as e:
            self._close_lock()
            raise StoreError(Problem(str(path), message=f"cannot be opened: {e.strerror}")) from None
        try:
            self.db = sqlite3.connect(path, isolation_level=None)
            if existed and path.stat().st_size:
                self._check(meta)
            else:
                self.db.executescript(_SCHEMA)
                rows = [("format", FORMAT), ("format_version", str(FORMAT_VERSION)), *meta.items()]
                self.db.executemany("INSERT INTO meta VALUES (?, ?)", rows)
        except sqlite3.DatabaseError as e:
            self._close_lock()
            raise StoreError(Problem(str(path), message=f"is not an rbt sweep results file ({e})")) from None
        except StoreError:
            self._close_lock()
            raise

    def _check(self, meta: dict[str, str]) -> None:
        try:
            found = dict(self.db.execute("SELECT key, value FROM meta").fetchall())
        except sqlite3.DatabaseError:
            found = {}
        if found.get("format") != FORMAT:
            raise StoreError(Problem(str(self.path), message="is not an rbt sweep results file"))
        if found.get("fingerprint") != meta["fingerprint"]:
            theirs = f"{found.get('scenario', '?')}, mode {found.get('kind', '?')}"
            raise StoreError(
                Problem(
                    str(self.path),
                    message=f"holds the results of another sweep ({theirs}, or the scenario "
                    "file changed since): choose another --out",
                )
            )

    def _close_lock(self) -> None:
        if self._lock is not None:
            self._lock.close()
            self._lock = None

    def done(self) -> set[int]:
        return {row[0] for row in self.db.execute("SELECT seed FROM runs")}

    def add(self, row: dict[str, Any]) -> None:
        """Write one finished run (its own transaction). A seed already there is kept as it is."""
        values = [row[c] for c in COLUMNS]
        values[COLUMNS.index("summary")] = json.dumps(row["summary"]) if row["summary"] is not None else None
        values[COLUMNS.index("goal_reached")] = int(bool(row["goal_reached"]))
        names = ", ".join(COLUMNS)
        self.db.execute(
            f"INSERT OR IGNORE INTO runs ({names}) VALUES ({', '.join('?' * len(COLUMNS))})", values
        )

    def rows(self, seeds: Iterable[int] | None = None) -> list[dict[str, Any]]:
        """The rows (of ``seeds``, if given), by seed."""
        cur = self.db.execute(f"SELECT {', '.join(COLUMNS)} FROM runs ORDER BY seed")
        wanted = set(seeds) if seeds is not None else None
        out = []
        for values in cur:
            row = dict(zip(COLUMNS, values, strict=True))
            if wanted is not None and row["seed"] not in wanted:
                continue
            row["goal_reached"] = bool(row["goal_reached"])
            row["summary"] = json.loads(row["summary"]) if row["summary"] else None
            out.append(row)
        return out

    def close(self) -> None:
        self.db.close()
        self._close_lock()
