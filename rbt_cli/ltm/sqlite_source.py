"""An LTM in an SQLite database: the embedded default store behind :class:`~rbt_cli.ltm.source.LtmSource`.

The loader hands any ``--ltm`` path ending in ``.sqlite`` or ``.db`` to :func:`open_source`, so every
command that reads an LTM reads a database too; the documents go through the same checks
(:func:`rbt_cli.ltm.loader.build_index`) as a folder's files.

Schema (version :data:`SCHEMA_VERSION`)::

    CREATE TABLE documents (name TEXT PRIMARY KEY, body BLOB NOT NULL);  -- one LTM file each
    CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);       -- schema_version, source, ...

A document keeps its original file name (``rbt.json``) and its exact bytes, so an export gives the
files back unchanged. Readers open the database read-only (``file:...?mode=ro``), so any number can
read at once (in a read-only folder, where SQLite cannot make the WAL's -shm file, as an immutable
file); an import checks the schema before it changes anything (another application's database is
refused untouched), then writes in WAL mode (readers that start meanwhile read the content before
it), in one transaction that replaces the whole content, and leaves the file with a rollback journal
(in WAL mode every read-only reader would leave -wal and -shm files beside it): a failed or
interrupted import leaves the database as it was (and removes a database it had created). An import
waits for the readers of a database in rollback mode (up to the busy timeout).
A server database would be one more class with a ``documents()`` method: nothing else changes.
"""

from __future__ import annotations

import contextlib
import os
import sqlite3
import time
import urllib.parse
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from rbt_cli.errors import LtmError, Problem
from rbt_cli.ltm.source import MAX_FILE_BYTES, Document, FolderSource, display_folder
from rbt_cli.text import short_value

SCHEMA_VERSION = 1
_BUSY_TIMEOUT_S = 10.0
_SCHEMA = (
    "CREATE TABLE IF NOT EXISTS documents (name TEXT PRIMARY KEY, body BLOB NOT NULL)",
    "CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)",
)


def _ro_uri(path: Path) -> str:
    return "file:" + urllib.parse.quote(str(path.resolve())) + "?mode=ro"


def _is_document_name(name: str) -> bool:
    """A plain LTM file name: ``*.json``, no folders, not hidden (what a folder LTM would read)."""
    return (
        name.endswith(".json")
        and not name.startswith(".")
        and "/" not in name
        and "\\" not in name
        and "\x00" not in name
        and name not in (".json",)
    )


class SqliteSource:
    """The LTM documents stored in the SQLite database at ``path`` (opened read-only)."""

    def __init__(self, path: str | os.PathLike[str], *, max_bytes: int = MAX_FILE_BYTES) -> None:
        self.path = Path(path)
        self._name = os.fspath(path)
        self.max_bytes = max_bytes

    @property
    def name(self) -> str:
        return self._name

    def _problem(self, message: str) -> LtmError:
        return LtmError(Problem(self._name, message=message))

    def documents(self) -> list[Document]:
        """Every stored document as ``Document("<db>/<name>", bytes)``, sorted by name."""
        rows = self._rows()
        if not rows:
            raise self._problem(
                "holds no LTM documents (import a folder with: rbt ltm import DIR FILE.sqlite)"
            )
        out: list[Document] = []
        for name, body in rows:
            shown = f"{self._name}/{name}"
            if not isinstance(body, bytes):  # what it is stored as, instead
                message = f"is stored as {body}, not as bytes"
                out.append(Document(shown, None, Problem(shown, message=message)))
            elif len(body) > self.max_bytes:
                out.append(
                    Document(
                        shown,
                        None,
                        Problem(
                            shown, message=f"is {len(body):,} bytes, over the 10 MiB limit for an LTM file"
                        ),
                    )
                )
            else:
                out.append(Document(shown, body))
        return out

    def raw(self) -> dict[str, bytes]:
        """``{original file name: bytes}`` of every stored document (for ``rbt ltm export``): the
        same checks as :meth:`documents` but for the JSON in them, every problem at once."""
        out: dict[str, bytes] = {}
        problems = []
        for doc in self.documents():
            if doc.data is None:
                problems.append(doc.problem or Problem(doc.name, message="cannot be read"))
            else:
                out[doc.name[len(self._name) + 1 :]] = doc.data
        if problems:
            raise LtmError(problems, hint="nothing was exported")
        return out

    def _read(self, uri: str) -> list[tuple[object, object]]:
        """(name, body) of every row: a name is text (invalid UTF-8 stays bytes, for the caller to
        name), a body is bytes (a BLOB), or else what it is stored as ("text", "an integer")."""
        try:
            conn = sqlite3.connect(uri, uri=True, timeout=_BUSY_TIMEOUT_S)
        except sqlite3.Error as e:
            raise self._problem(f"cannot be opened: {e}") from None
        conn.text_factory = bytes  # decoded here: invalid UTF-8 is a located problem, not an exception
        try:
            conn.execute("PRAGMA trusted_schema = OFF")
            check_schema(conn, self._name)
            query = "SELECT typeof(name), name, typeof(body), body FROM documents ORDER BY name"
            rows = [(_decoded(n) if kn == b"text" else n, b if kb == b"blob" else _STORED_AS.get(kb, kb))
                    for kn, n, kb, b in conn.execute(query)]  # fmt: skip
        except sqlite3.OperationalError:
            raise
        except sqlite3.DatabaseError as e:
            raise self._problem(f"is not a readable SQLite database: {e}") from None
        finally:
            conn.close()
        return rows

    def _rows(self) -> list[tuple[str, object]]:
        if not self.path.exists():
            raise self._problem("does not exist")
        if not self.path.is_file():
            raise self._problem("is not a file: an SQLite LTM is one .sqlite file")
        try:
            try:
                rows = self._read(_ro_uri(self.path))
            except sqlite3.OperationalError:
                if os.access(self.path.parent, os.W_OK):
                    raise
                # a WAL database in a folder we cannot write: SQLite cannot create its -shm file there,
                # and nobody can be writing it from here; read it as the immutable file it is to us
                rows = self._read(_ro_uri(self.path) + "&immutable=1")
        except sqlite3.OperationalError as e:
            raise self._problem(f"cannot be read: {e}") from None
        for name, _ in rows:
            if not isinstance(name, str) or not _is_document_name(name):
                shown = short_value(name)
                raise self._problem(f"holds a document named {shown}, which is not a plain *.json file name")
        return [(str(n), b) for n, b in rows]


def _decoded(name: bytes) -> str | bytes:
    try:
        return name.decode("utf-8")
    except UnicodeDecodeError:
        return name


#: what a document stored as another SQLite type than a BLOB is, for a message
_STORED_AS = {b"text": "text", b"integer": "an integer", b"real": "a number", b"null": "NULL"}
#: the columns of the rbt schema's tables (what a reader and an import use)
_COLUMNS = {"documents": ("name", "body"), "meta": ("key", "value")}


def check_schema(conn: sqlite3.Connection, shown: str) -> bool:
    """True when ``conn`` holds the rbt schema; False when it is an empty database. Raises
    :class:`LtmError` for a database of something else or of another schema version, with a
    table's column missing, or with a trigger or view (an rbt LTM has none; a trigger would run on
    an import's writes)."""
    objects = [(_text(t), _text(n)) for t, n in conn.execute("SELECT type, name FROM sqlite_master")]
    tables = {n for t, n in objects if t == "table"}
    if not objects:
        return False
    if not {"documents", "meta"} <= tables:
        raise LtmError(
            Problem(
                shown,
                message=f"is an SQLite database but not an rbt LTM (tables: {', '.join(sorted(tables))})",
            )
        )
    problems = [
        Problem(shown, path=f"{kind} {short_value(name)}", message=f"an rbt LTM holds no {kind}: refused")
        for kind, name in sorted(objects)
        if kind in ("trigger", "view")
    ]
    for table, columns in _COLUMNS.items():
        have = {_text(r[1]) for r in conn.execute(f"PRAGMA table_info({table})")}
        problems += [
            Problem(shown, path=f"table {table}, column {c}", message="is missing: this is not an rbt LTM")
            for c in columns
            if c not in have
        ]
    if problems:
        raise LtmError(problems)
    row = conn.execute("SELECT typeof(value), value FROM meta WHERE key = 'schema_version'").fetchone()
    if row is None or _text(row[0]) != "text" or _text(row[1]) != str(SCHEMA_VERSION):
        found = (
            "none"
            if row is None
            else _text(row[1])
            if _text(row[0]) == "text"
            else f"of type {_text(row[0])}"
        )
        raise LtmError(
            Problem(shown, message=f"has LTM schema version {found}; this rbt reads version {SCHEMA_VERSION}")
        )
    return True


def _text(value: object) -> str:
    """A value of a connection whose text comes as bytes (or not), as text."""
    return value.decode("utf-8", "replace") if isinstance(value, bytes) else str(value)


def open_source(path: str | os.PathLike[str]) -> SqliteSource:
    """The loader's hook: the :class:`~rbt_cli.ltm.source.LtmSource` of a ``.sqlite``/``.db`` path."""
    return SqliteSource(path)


@dataclass(frozen=True)
class ImportSummary:
    """What an import stored: documents, nodes and tasks, and whether it replaced earlier content."""

    documents: int
    nodes: int
    tasks: tuple[str, ...]
    replaced: int


def import_folder(folder: str | os.PathLike[str], database: str | os.PathLike[str]) -> ImportSummary:
    """Check the LTM folder like ``rbt validate`` does, then store its files in ``database``.

    One transaction replaces the whole content; on any error nothing changes (a database file this
    call created is removed again). Raises :class:`LtmError` with every problem of an invalid LTM.
    """
    from rbt_cli.ltm.loader import build_index

    source = FolderSource(folder)
    docs = source.documents()
    report = build_index(source.name, docs)
    if report.index is None:
        raise LtmError(report.errors, hint="nothing was imported; fix the LTM and import again")
    prefix = display_folder(folder)
    stored = {d.name[len(prefix) :]: d.data for d in docs if d.data is not None}
    meta = {
        "schema_version": str(SCHEMA_VERSION),
        "source": os.fspath(folder),
        "imported_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    replaced = store(database, stored, meta)
    return ImportSummary(len(stored), report.nodes, tuple(report.tasks), replaced)


def store(database: str | os.PathLike[str], documents: Mapping[str, bytes], meta: Mapping[str, str]) -> int:
    """Replace the content of ``database`` with ``documents`` in one transaction; returns how many
    documents it held before. On error the database is as it was (and a new file is removed)."""
    path = Path(database)
    shown = os.fspath(database)
    existed = path.exists()
    if existed and not path.is_file():
        raise LtmError(Problem(shown, message="is not a file"))
    try:
        conn = sqlite3.connect(path, timeout=_BUSY_TIMEOUT_S, isolation_level=None)
    except sqlite3.Error as e:
        raise LtmError(Problem(shown, message=f"cannot be opened for writing: {e}")) from None
    ok = False
    try:
        try:
            # the schema first: another application's database is refused before anything is changed,
            # not even its journal mode; WAL only while writing (open readers do not block the import)
            conn.execute("PRAGMA trusted_schema = OFF")
            check_schema(conn, shown)
            conn.execute("PRAGMA journal_mode=WAL")
            conn.execute("BEGIN IMMEDIATE")
            has_schema = check_schema(conn, shown)
            before = conn.execute("SELECT count(*) FROM documents").fetchone()[0] if has_schema else 0
            for statement in _SCHEMA:
                conn.execute(statement)
            conn.execute("DELETE FROM documents")
            conn.executemany("INSERT INTO documents (name, body) VALUES (?, ?)", sorted(documents.items()))
            conn.execute("DELETE FROM meta")
            conn.executemany("INSERT INTO meta (key, value) VALUES (?, ?)", sorted(meta.items()))
            conn.execute("COMMIT")
            ok = True
            # back to a rollback journal: WAL mode stays with the file, and then every reader (rbt
            # validate, rbt ltm export: read-only) leaves -wal and -shm files beside it. A reader that
            # started meanwhile keeps it in WAL mode: the import is done all the same
            with contextlib.suppress(sqlite3.OperationalError):
                conn.execute("PRAGMA journal_mode=DELETE")
            return int(before)
        except sqlite3.DatabaseError as e:
            raise LtmError(Problem(shown, message=f"cannot be written: {e}")) from None
        finally:
            if not ok and conn.in_transaction:
                conn.execute("ROLLBACK")
    finally:
        conn.close()
        if not ok and not existed:
            for suffix in ("", "-wal", "-shm", "-journal"):
                Path(shown + suffix).unlink(missing_ok=True)
