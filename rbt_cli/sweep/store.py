"""The results file of a sweep: SQLite, one row per finished run, committed as it finishes.

Why SQLite (and not Parquet): it is in the standard library; each row is its own transaction, so a
sweep stopped by Ctrl-C, a crash or a killed machine leaves a consistent file holding every run that
finished; ``--resume`` reads which seeds are done; and the file can be queried as it grows
(``sqlite3 results.sqlite 'select outcome, count(*) from runs group by 1'``, pandas ``read_sql``).
Parquet would need pyarrow and rewriting the file for every row.

A file holds one sweep: its ``meta`` table names the scenario, the world kind, the rbt version and
the sweep's inputs (the sha256 of the scenario, of every LTM file and of every plugin file); a second
writer is refused while one holds the file.

A results file is untrusted input (it may come from someone else, or another tool may have changed
it): :func:`read_results`, the one reader, opens it read-only and checks all of it (its tables and
columns, no triggers or views, every row's types and bounds, every summary's JSON) before anything
is written to it, and says where a problem is (file, table, seed, column).
"""

from __future__ import annotations

import fcntl
import functools
import json
import math
import sqlite3
import urllib.parse
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from rbt_cli.errors import Problem, RbtError
from rbt_cli.events import FailureReason, Outcome
from rbt_cli.files import not_regular, unwritable
from rbt_cli.ltm.jsontext import parse_document
from rbt_cli.text import short_value

FORMAT = "rbt-sweep"
#: 2: ``meta.inputs`` holds the sha256 of every input file (version 1 fingerprinted the LTMs' names only)
FORMAT_VERSION = 2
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


def _columns(db: sqlite3.Connection, table: str) -> dict[str, tuple[str, bool]]:
    """(declared type, NULL allowed) of every column of ``table``, as SQLite reports them."""
    return {_text(r[1]): (_text(r[2]).upper(), not r[3]) for r in db.execute(f"PRAGMA table_info({table})")}


@functools.cache
def _tables() -> dict[str, dict[str, tuple[str, bool]]]:
    """Every table's columns as _SCHEMA makes them (read from SQLite, not written out a second time)."""
    db = sqlite3.connect(":memory:")
    try:
        db.executescript(_SCHEMA)
        return {t: _columns(db, t) for t in ("meta", "runs")}
    finally:
        db.close()


#: the CREATE TABLE statements of _SCHEMA as SQLite keeps them, whitespace collapsed
_DEFINITIONS = {
    sql.split("(")[0].split()[-1]: " ".join(sql.replace("IF NOT EXISTS ", "").split())
    for sql in _SCHEMA.strip().split(";")
    if sql.strip()
}
_META_KEYS = ("format", "format_version", "scenario", "kind", "fingerprint", "inputs", "rbt_version")
_OUTCOMES = frozenset(o.value for o in Outcome if o is not Outcome.INTERRUPTED) | {"error"}
_REASONS = frozenset(r.value for r in FailureReason)
#: the largest seed: what a scenario's ``world.seed`` and ``rbt run --seed`` take (a row's seed must
#: reproduce with rbt run), well inside what SQLite stores (signed 64-bit)
MAX_SEED = 2**32 - 1
#: the largest count (ticks, preemptions) or measure (seconds, milliseconds) a row may hold: far above
#: any run, small enough that sums and medians of a whole file stay finite
MAX_MEASURE = 10**12
#: the largest text (a message, a summary) a row may hold: what an LTM file may hold
MAX_TEXT_BYTES = 10 * 1024 * 1024
#: problems said at most, one per line; then how many more there are
MAX_PROBLEMS = 20
_HEADER = b"SQLite format 3\x00"


class StoreError(RbtError):
    """The results file cannot be used for this sweep."""


@dataclass(frozen=True)
class Results:
    """What a checked results file holds: its ``meta`` and its rows by seed (every column of
    :data:`COLUMNS` but ``summary``, which is checked, not kept: a summary of a sweep needs none)."""

    meta: dict[str, str]
    rows: list[dict[str, Any]]


def _ro_uri(path: Path) -> str:
    return "file:" + urllib.parse.quote(str(path.resolve())) + "?mode=ro"


class _Problems:
    """The problems of one file, in the order found, at most :data:`MAX_PROBLEMS` of them said."""

    def __init__(self, path: Path) -> None:
        self.shown = str(path)
        self.found: list[Problem] = []
        self.more = 0

    def add(self, where: str, message: str) -> None:
        if len(self.found) < MAX_PROBLEMS:
            self.found.append(Problem(self.shown, path=where, message=message))
        else:
            self.more += 1

    def raise_any(self, hint: str | None = None) -> None:
        if not self.found:
            return
        found = list(self.found)
        if self.more:
            found.append(Problem(self.shown, path="~", message=f"and {self.more} more problems like these"))
        raise StoreError(found, hint=hint or "this file cannot be resumed or read: choose another --out")


def _refuse(path: Path, message: str, where: str = "") -> StoreError:
    return StoreError(Problem(str(path), path=where, message=message))


def check_path(path: Path) -> None:
    """A results file at ``path`` is a regular SQLite file (or empty, or not there yet), refused
    unread otherwise: a folder, a FIFO (never waited on), a device, a file of something else."""
    kind = not_regular(path) or ("a folder" if path.is_dir() else "")
    if kind:  # not a results file: neither "already exists, add --resume" nor a wait on a FIFO
        raise _refuse(path, f"is {kind}, not a results file: choose another --out FILE.sqlite")
    try:
        with open(path, "rb") as f:
            head = f.read(len(_HEADER))
    except FileNotFoundError:
        return
    except OSError as e:
        raise _refuse(path, f"cannot be read: {e.strerror}") from None
    if head and head != _HEADER:
        raise _refuse(path, "is not an SQLite file, so not an rbt sweep results file: choose another --out")


def read_results(path: Path) -> Results:
    """The whole results file at ``path``, checked (see the module): raises :class:`StoreError`
    naming every problem (file, table, seed, column). Opens it read-only; writes nothing."""
    check_path(path)
    if not path.exists():
        raise _refuse(path, "does not exist")
    try:
        db = sqlite3.connect(_ro_uri(path), uri=True, isolation_level=None)
    except sqlite3.Error as e:
        raise _refuse(path, f"cannot be opened: {e}") from None
    db.text_factory = bytes  # text is decoded here, so that invalid UTF-8 is a located problem
    try:
        db.execute("PRAGMA trusted_schema = OFF")  # no function with side effects from the file's schema
        db.execute("PRAGMA query_only = ON")
        _check_schema(db, path)
        meta = _read_meta(db, path)
        rows = _read_rows(db, path)
    except sqlite3.DatabaseError as e:
        raise _refuse(path, f"is not a readable SQLite database ({e}): choose another --out") from None
    finally:
        db.close()
    return Results(meta, rows)


def _text(value: object) -> str:
    return value.decode("utf-8", "replace") if isinstance(value, bytes) else str(value)


def _check_schema(db: sqlite3.Connection, path: Path) -> None:
    """Exactly the tables ``meta`` and ``runs`` of :data:`_SCHEMA`; no trigger (it would run on every
    write), no index of its own (a UNIQUE or an expression one can refuse a write mid-sweep), no view,
    no virtual or other table."""
    problems = _Problems(path)
    objects = db.execute("SELECT type, name, tbl_name, sql FROM sqlite_master ORDER BY type, name").fetchall()
    tables: dict[str, str] = {}
    for kind, name, table, sql in objects:
        kind, name, table, sql = _text(kind), _text(name), _text(table), _text(sql or b"")
        where = f"{kind} {short_value(name)}"
        if kind == "table" and name in _tables() and sql.upper().startswith("CREATE TABLE"):
            tables[name] = " ".join(sql.split())
        elif (kind == "index" and not sql) or (kind == "table" and name.startswith("sqlite_")):
            continue  # SQLite's own: a primary key's index, sqlite_stat1 of ANALYZE
        elif kind == "index":
            problems.add(where, "a results file holds no index of its own (a UNIQUE one would refuse writes)")
        elif kind == "trigger":
            problems.add(where, "a results file holds no trigger (it would run on every write): refused")
        elif kind == "view":
            problems.add(where, "a results file holds no view: refused")
        else:
            problems.add(where, "is not part of a results file (it holds the tables meta and runs only)")
    for table, columns in _tables().items():
        if table not in tables:
            problems.add(f"table {table}", "is missing: this is not an rbt sweep results file")
            continue
        found = _columns(db, table)
        for column, (kind, nullable) in columns.items():
            where = f"table {table}, column {column}"
            if column not in found:
                problems.add(where, "is missing")
            elif found[column][0] != kind:
                problems.add(where, f"is declared {found[column][0] or 'without a type'}, not {kind}")
            elif found[column][1] and not nullable:
                problems.add(where, "allows NULL (a results file's is NOT NULL)")
        for column in sorted(set(found) - set(columns)):
            problems.add(f"table {table}, column {short_value(column)}", "is not a column of a results file")
        if not problems.found and tables[table] != _DEFINITIONS[table]:  # a CHECK, a default, STRICT...
            problems.add(f"table {table}", "is not defined as a results file's (its constraints differ)")
    problems.raise_any()


def _read_meta(db: sqlite3.Connection, path: Path) -> dict[str, str]:
    problems = _Problems(path)
    meta: dict[str, str] = {}
    for kind, key, value in db.execute("SELECT typeof(value), key, value FROM meta"):
        if not isinstance(key, bytes):
            problems.add(f"table meta, key {'NULL' if key is None else short_value(key)}", "a key is text")
            continue
        where = f"table meta, key {short_value(_text(key))}"
        if _text(kind) != "text":
            problems.add(where, f"the value is {_text(kind)}, not text")
            continue
        if len(value) > MAX_TEXT_BYTES:
            problems.add(where, f"the value is {len(value):,} bytes, over the {MAX_TEXT_BYTES // 2**20} MiB")
            continue
        try:
            meta[key.decode()] = value.decode()
        except UnicodeDecodeError:
            problems.add(where, "is not valid UTF-8")
    problems.raise_any()
    if meta.get("format") != FORMAT:
        raise _refuse(path, "is not an rbt sweep results file (table meta has no format 'rbt-sweep')")
    version = meta.get("format_version")
    if version == "1":
        raise _refuse(
            path,
            "was made by an older rbt (its fingerprint covers the names of the LTMs and plugins, not "
            "their contents): start a new --out file",
        )
    if version != str(FORMAT_VERSION):
        raise _refuse(
            path,
            f"has results format version {short_value(version)}; this rbt reads version {FORMAT_VERSION}",
            "table meta, key 'format_version'",
        )
    for key in _META_KEYS:
        if key not in meta:
            problems.add(f"table meta, key '{key}'", "is missing")
    if "inputs" in meta and _inputs(meta["inputs"]) is None:
        problems.add("table meta, key 'inputs'", "is not a JSON list of [what, key, shown, sha256] texts")
    problems.raise_any()
    return meta


def _inputs(text: str) -> list[tuple[str, str, str, str]] | None:
    """``meta.inputs`` as (what, key, shown, sha256) tuples, or None when it is not that."""
    try:
        value = json.loads(text)
    except (ValueError, RecursionError):  # not JSON, or nested too deeply to read
        return None
    if not isinstance(value, list) or not all(
        isinstance(e, list) and len(e) == 4 and all(isinstance(x, str) for x in e) for e in value
    ):
        return None
    return [(e[0], e[1], e[2], e[3]) for e in value]


_INTEGERS = ("goal_reached", "ticks", "preemptions")
_REALS = ("sim_time_s", "tick_time_ms", "wall_time_s")


def _read_rows(db: sqlite3.Connection, path: Path) -> list[dict[str, Any]]:
    problems = _Problems(path)
    names = (*COLUMNS, "finished_at")
    query = ", ".join(f"typeof({c}), {c}" for c in names)
    out = []
    for values in db.execute(f"SELECT {query} FROM runs ORDER BY seed"):
        kinds = {c: _text(values[2 * i]) for i, c in enumerate(names)}
        raw = {c: values[2 * i + 1] for i, c in enumerate(names)}
        seed = raw["seed"]
        row_at = f"table runs, seed {seed}"
        if not isinstance(seed, int) or not 0 <= seed <= MAX_SEED:
            problems.add(row_at, f"a seed is an integer from 0 to {MAX_SEED}")
            continue
        row, ok = {"seed": seed}, True
        for column, message in _row_problems(kinds, raw, row):
            problems.add(f"{row_at}, column {column}", message)
            ok = False
        if ok:
            out.append(row)
    problems.raise_any()
    return out


def _no_constant(token: str) -> Any:
    raise ValueError(f"{token} is not JSON")


_SUMMARY = json.JSONDecoder(parse_constant=_no_constant)


def _row_problems(
    kinds: dict[str, str], raw: dict[str, Any], row: dict[str, Any]
) -> Iterator[tuple[str, str]]:
    """(column, what is wrong) of one row; fills ``row`` with its checked values."""
    for column in ("outcome", "reason", "message", "summary", "finished_at"):
        kind, value = kinds[column], raw[column]
        if kind == "null" and column in ("reason", "summary"):
            row[column] = None
            continue
        if kind != "text":
            yield column, f"holds {kind}, not text"
            continue
        if len(value) > MAX_TEXT_BYTES:
            limit = MAX_TEXT_BYTES // 2**20
            yield column, f"holds {len(value):,} bytes, over the {limit} MiB of a results text"
            continue
        try:
            row[column] = value.decode("utf-8")
        except UnicodeDecodeError:
            yield column, "is not valid UTF-8"
    if "outcome" in row and row["outcome"] not in _OUTCOMES:
        yield "outcome", f"{short_value(row['outcome'])} is none of {', '.join(sorted(_OUTCOMES))}"
    if row.get("reason") is not None and row["reason"] not in _REASONS:
        yield "reason", f"{short_value(row['reason'])} is not a failure reason"
    if row.get("summary") is not None:
        try:  # the C parser first (a file of 100,000 rows); the strict reader says what is wrong
            value = _SUMMARY.decode(row["summary"])
        except (ValueError, RecursionError):
            parsed = parse_document("", raw["summary"], noun="a run summary", holds="one JSON object")
            value = None
            yield "summary", f"is not JSON: {parsed.problems[0].message if parsed.problems else 'invalid'}"
        else:
            if not isinstance(value, dict):
                yield "summary", "is not a JSON object"
    row.pop("summary", None)
    row.pop("finished_at", None)
    for column in (*_INTEGERS, *_REALS):
        kind, value = kinds[column], raw[column]
        want = "integer" if column in _INTEGERS else "real"
        if kind not in ("integer", "real") or (want == "integer" and kind != "integer"):
            shown = f" ({short_value(_text(value))})" if kind == "text" else ""
            yield column, f"holds {kind}{shown}, not {'an integer' if want == 'integer' else 'a number'}"
        elif not math.isfinite(value) or not 0 <= value <= (1 if column == "goal_reached" else MAX_MEASURE):
            bound = "0 or 1" if column == "goal_reached" else f"a number from 0 to {MAX_MEASURE:.0e}"
            yield column, f"holds {short_value(value)}, not {bound}"
        else:
            row[column] = bool(value) if column == "goal_reached" else value


def check_same_sweep(path: Path, theirs: dict[str, str], ours: dict[str, str]) -> None:
    """Raise :class:`StoreError` when the results in ``theirs`` (a file's checked meta) and a sweep of
    ``ours`` would not mix: another scenario or world kind, or an input file whose contents changed,
    appeared or went since the results were started, or another tick budget (each one said)."""
    shown = str(path)
    if theirs["fingerprint"] == ours["fingerprint"] and theirs["kind"] == ours["kind"]:
        return
    old = {key: (what, seen, digest) for what, key, seen, digest in _inputs(theirs["inputs"]) or []}
    new = {key: (what, seen, digest) for what, key, seen, digest in _inputs(ours["inputs"]) or []}
    scenarios = [{k for k, v in d.items() if v[0] == "scenario"} for d in (old, new)]
    if theirs["kind"] != ours["kind"] or scenarios[0] != scenarios[1]:
        theirs_is = f"{theirs['scenario']}, mode {theirs['kind']}"
        raise _refuse(path, f"holds the results of another sweep ({theirs_is}): choose another --out")
    out = []
    for key in sorted(old.keys() | new.keys()):
        if key in old and key in new and old[key][2] == new[key][2]:
            continue
        what, seen, _ = new.get(key) or old[key]
        if what == "setting":
            then, now = old.get(key, ("", "", "none"))[2], new.get(key, ("", "", "none"))[2]
            message = f"{seen} was {then} when the results were started, and is {now} now"
        elif key not in new:
            message = f"the {what} {seen} was an input when the results were started, and is not now"
        elif key not in old:
            message = f"the {what} {seen} is an input now, and was not when the results were started"
        else:
            then, now = old[key][2], new[key][2]
            message = (
                f"the {what} {seen} changed since the results were started "
                f"(sha256 {then[:12]}… then, {now[:12]}… now)"
            )
        out.append(Problem(shown, message=message))
    raise StoreError(
        out or [Problem(shown, message="holds the results of a sweep of other inputs")],
        hint="runs of other inputs would mix: choose another --out, or restore the inputs as they were",
    )


class ResultsStore:
    """Open (or create) ``path`` for a sweep with ``meta``; close it with :meth:`close`. The rows it
    holds, and those added, are kept in memory for the summary (:meth:`rows`)."""

    def __init__(self, path: Path, meta: dict[str, str], *, resume: bool) -> None:
        self.path = path
        check_path(path)
        existed = path.exists()
        if existed and not resume:
            raise _refuse(path, "already exists: add --resume to finish that sweep, or choose another --out")
        why = unwritable(path)
        if why.endswith("is not writable"):  # SQLite writes a journal beside the file, in its folder
            why += " (SQLite writes its journal beside the results file)"
        if why:
            raise _refuse(path, why)
        self._rows: dict[int, dict[str, Any]] = {}
        self._lock: IO[bytes] | None = None
        try:
            self._lock = open(path, "ab")  # noqa: SIM115 -- held (and locked) until close()
            fcntl.flock(self._lock.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._close_lock()
            raise _refuse(path, "another sweep is writing it now") from None
        except OSError as e:
            self._close_lock()
            raise _refuse(path, f"cannot be opened: {e.strerror}") from None
        try:
            fresh = not (existed and path.stat().st_size)
            if not fresh:  # all of it checked, and this sweep's, before anything is written
                found = read_results(path)
                check_same_sweep(path, found.meta, meta)
                self._rows = {r["seed"]: r for r in found.rows}
            self.db = sqlite3.connect(path, isolation_level=None)
            self.db.execute("PRAGMA trusted_schema = OFF")
            if fresh:  # one transaction: a file is a results file whole, or empty
                rows = [("format", FORMAT), ("format_version", str(FORMAT_VERSION)), *meta.items()]
                self.db.execute("BEGIN IMMEDIATE")
                for statement in _SCHEMA.strip().split(";"):
                    if statement.strip():
                        self.db.execute(statement)
                self.db.executemany("INSERT INTO meta VALUES (?, ?)", rows)
                self.db.execute("COMMIT")
        except BaseException as e:
            self._abandon(made=not existed)
            if isinstance(e, sqlite3.DatabaseError):
                raise _refuse(path, f"cannot be made a results file ({e})") from None
            raise

    def _abandon(self, *, made: bool) -> None:
        """Undo an open that failed (a signal too): the lock let go, a file this call made removed."""
        db = getattr(self, "db", None)
        if db is not None:
            db.close()
        self._close_lock()
        if made:
            for suffix in ("", "-journal"):
                Path(f"{self.path}{suffix}").unlink(missing_ok=True)

    def _close_lock(self) -> None:
        if self._lock is not None:
            self._lock.close()
            self._lock = None

    def done(self) -> set[int]:
        """The seeds the file holds."""
        return set(self._rows)

    def add(self, row: dict[str, Any]) -> None:
        """Write one finished run (its own transaction). A seed already there is kept as it is."""
        values = [row[c] for c in COLUMNS]
        values[COLUMNS.index("summary")] = json.dumps(row["summary"]) if row["summary"] is not None else None
        values[COLUMNS.index("goal_reached")] = int(bool(row["goal_reached"]))
        names = ", ".join(COLUMNS)
        self.db.execute(
            f"INSERT OR IGNORE INTO runs ({names}) VALUES ({', '.join('?' * len(COLUMNS))})", values
        )
        kept = {c: row[c] for c in COLUMNS if c != "summary"}
        self._rows.setdefault(row["seed"], {**kept, "goal_reached": bool(row["goal_reached"])})

    def rows(self, seeds: range | None = None) -> list[dict[str, Any]]:
        """The rows (of ``seeds``, if given), by seed, as :func:`read_results` gives them."""
        return [r for s, r in sorted(self._rows.items()) if seeds is None or seeds.start <= s < seeds.stop]

    def close(self) -> None:
        self.db.close()
        self._close_lock()
