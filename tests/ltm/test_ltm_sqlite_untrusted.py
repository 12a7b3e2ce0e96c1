"""An SQLite LTM is untrusted input: a database changed by hand or by another tool is one located
refusal (file, table, column, document) for every reader (rbt validate, rbt ltm export) and for an
import into it, never an internal error; nothing in it runs (no trigger, no view)."""

from __future__ import annotations

import os
import shutil
import sqlite3
from pathlib import Path

import pytest
from typer.testing import CliRunner

from rbt_cli.cli import app

ROOT = Path(__file__).resolve().parents[2]
runner = CliRunner()


@pytest.fixture(scope="module")
def imported(tmp_path_factory: pytest.TempPathFactory) -> Path:
    db = tmp_path_factory.mktemp("ltm") / "base.sqlite"
    result = runner.invoke(app, ["ltm", "import", str(ROOT / "ltm"), str(db)])
    assert result.exit_code == 0, result.output
    return db


@pytest.fixture
def db(imported: Path, tmp_path: Path) -> Path:
    copy = tmp_path / "l.sqlite"
    shutil.copy(imported, copy)
    return copy


def change(db: Path, sql: str) -> None:
    with sqlite3.connect(db) as conn:
        conn.executescript(sql)
    conn.close()


def recreate(table: str, columns: str, select: str) -> str:
    return (f"ALTER TABLE {table} RENAME TO old; CREATE TABLE {table} ({columns}); "
            f"INSERT INTO {table} SELECT {select} FROM old; DROP TABLE old")  # fmt: skip


@pytest.mark.slow
@pytest.mark.parametrize(
    ("sql", "said"),
    [
        (recreate("documents", "name TEXT PRIMARY KEY, other BLOB", "name, body"),
         ["{db}: table documents, column body: is missing: this is not an rbt LTM"]),
        (recreate("meta", "key TEXT PRIMARY KEY, val TEXT", "key, value"),
         ["{db}: table meta, column value: is missing: this is not an rbt LTM"]),
        ("UPDATE documents SET name = CAST(x'ff2e6a736f6e' AS TEXT) WHERE name = 'rbt.json'",
         ["{db}: holds a document named b'\\xff.json', which is not a plain *.json file name"]),
        ("UPDATE documents SET body = 1234 WHERE name = 'rbt.json'",
         ["{db}/rbt.json: is stored as an integer, not as bytes"]),
        ("UPDATE documents SET body = CAST(body AS TEXT) WHERE name = 'rbt.json'",
         ["{db}/rbt.json: is stored as text, not as bytes"]),
        ("UPDATE documents SET body = zeroblob(11000000) WHERE name = 'rbt.json'",
         ["{db}/rbt.json: is 11,000,000 bytes, over the 10 MiB limit for an LTM file"]),
        ("CREATE TRIGGER t AFTER DELETE ON documents BEGIN INSERT INTO meta VALUES ('x', 'y'); END",
         ["{db}: trigger 't': an rbt LTM holds no trigger: refused"]),
        ("CREATE VIEW v AS SELECT 1", ["{db}: view 'v': an rbt LTM holds no view: refused"]),
        ("UPDATE meta SET value = x'31' WHERE key = 'schema_version'",
         ["{db}: has LTM schema version of type blob; this rbt reads version 1"]),
    ],
)  # fmt: skip
def test_a_changed_database_is_a_located_error_for_every_reader(db: Path, sql: str, said: list[str]) -> None:
    change(db, sql)
    expected = [s.format(db=db) for s in said]
    result = runner.invoke(app, ["validate", str(db)])
    assert result.exit_code == 1, result.output
    assert "internal error" not in result.output
    assert result.stdout.splitlines()[: len(expected)] == expected
    out = db.parent / "exported"
    result = runner.invoke(app, ["ltm", "export", str(db), str(out)])
    assert result.exit_code == 1, result.output
    assert result.stderr.splitlines()[: len(expected)] == [f"error: {e}" for e in expected]
    assert not out.exists() or not any(out.iterdir())  # nothing exported from a database it refused


def test_an_import_into_a_database_with_a_trigger_changes_nothing(db: Path) -> None:
    change(db, "CREATE TRIGGER t AFTER DELETE ON documents BEGIN INSERT INTO meta VALUES ('x', 'y'); END")
    before = db.read_bytes()
    result = runner.invoke(app, ["ltm", "import", str(ROOT / "ltm"), str(db)])
    assert result.exit_code == 1
    assert result.stderr.splitlines()[0] == f"error: {db}: trigger 't': an rbt LTM holds no trigger: refused"
    assert db.read_bytes() == before


@pytest.mark.parametrize("kind", ["fifo", "folder", "text"])
def test_what_is_not_a_database_is_refused_unread(tmp_path: Path, kind: str) -> None:
    path = tmp_path / "x.sqlite"
    if kind == "fifo":
        os.mkfifo(path)
        said = "is not a file: an SQLite LTM is one .sqlite file"
    elif kind == "folder":
        path.mkdir()
        said = "is not a file: an SQLite LTM is one .sqlite file"
    else:
        path.write_text('[{"name": "a_root"}]')
        said = "is not a readable SQLite database: file is not a database"
    result = runner.invoke(app, ["validate", str(path)])
    assert result.exit_code == 1
    assert result.stdout.splitlines()[0] == f"{path}: {said}"
