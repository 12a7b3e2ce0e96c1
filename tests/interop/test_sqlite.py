"""SQLite LTM: import, export, the loader hook, atomic imports and concurrent readers."""

from __future__ import annotations

import json
import os
import shutil
import sqlite3
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from rbt_cli.cli import app
from rbt_cli.commands.show import plan_json
from rbt_cli.errors import LtmError
from rbt_cli.ltm import sqlite_source
from rbt_cli.ltm.loader import check_ltm, load_ltm
from rbt_cli.ltm.sqlite_source import SqliteSource, import_folder
from rbt_cli.tree.instantiate import Instantiator

ROOT = Path(__file__).resolve().parents[2]
LTM = ROOT / "ltm"
runner = CliRunner()


def trees(index: Any) -> dict[str, Any]:
    inst = Instantiator(index, partial=True)
    return {task: plan_json(inst.compile(task).root) for task in index.roots}


def contents(db: Path) -> list[tuple[str, bytes]]:
    with sqlite3.connect(db) as conn:
        return conn.execute("SELECT name, body FROM documents ORDER BY name").fetchall()


def test_import_export_validate_same_trees(tmp_path: Path) -> None:
    db = tmp_path / "ltm.sqlite"
    result = runner.invoke(app, ["ltm", "import", str(LTM), str(db)])
    assert result.exit_code == 0, result.output
    assert "imported" in result.stdout and "rbt_root" in result.stdout
    assert [n for n, _ in contents(db)] == sorted(p.name for p in LTM.glob("*.json"))
    assert check_ltm(db).valid  # every --ltm takes the database, through the loader hook
    assert trees(load_ltm(db)) == trees(load_ltm(LTM))
    out = tmp_path / "back"
    result = runner.invoke(app, ["ltm", "export", str(db), str(out)])
    assert result.exit_code == 0, result.output
    for path in LTM.glob("*.json"):
        assert (out / path.name).read_bytes() == path.read_bytes()
    assert runner.invoke(app, ["validate", str(out)]).exit_code == 0
    assert trees(load_ltm(out)) == trees(load_ltm(LTM))
    shown = runner.invoke(app, ["show", "sort_box_root", "--ltm", str(db), "-b", "box=b_box"])
    assert shown.exit_code == 0 and shown.stdout.splitlines()[-1] == "7 nodes"
    # the database is left with a rollback journal: its readers leave no -wal nor -shm beside it
    assert sorted(os.listdir(tmp_path)) == ["back", "ltm.sqlite"]
    with sqlite3.connect(f"{db.as_uri()}?mode=ro", uri=True) as conn:
        assert conn.execute("PRAGMA journal_mode").fetchone() == ("delete",)


def test_export_refuses_to_overwrite(tmp_path: Path) -> None:
    db = tmp_path / "ltm.sqlite"
    import_folder(LTM, db)
    out = tmp_path / "out"
    out.mkdir()
    (out / "rbt.json").write_text("mine")
    result = runner.invoke(app, ["ltm", "export", str(db), str(out)])
    assert result.exit_code == 1 and "already holds rbt.json; nothing was written" in result.stderr
    assert sorted(p.name for p in out.iterdir()) == ["rbt.json"] and (out / "rbt.json").read_text() == "mine"
    assert runner.invoke(app, ["ltm", "export", str(db), str(out), "--force"]).exit_code == 0
    assert (out / "rbt.json").read_bytes() == (LTM / "rbt.json").read_bytes()


def test_reimport_replaces_content(tmp_path: Path) -> None:
    db = tmp_path / "ltm.sqlite"
    import_folder(LTM, db)
    small = tmp_path / "small"
    small.mkdir()
    shutil.copy(LTM / "sort_box.json", small)
    summary = import_folder(small, db)
    assert summary.replaced >= 2 and summary.documents == 1
    assert [n for n, _ in contents(db)] == ["sort_box.json"]
    assert load_ltm(db).roots == ("sort_box_root",)


def test_bad_ltm_is_refused_and_nothing_written(tmp_path: Path) -> None:
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "t.json").write_text(json.dumps({"name": "t_root", "type": "sequence", "children": ["ghost"]}))
    db = tmp_path / "new.sqlite"
    result = runner.invoke(app, ["ltm", "import", str(bad), str(db)])
    assert result.exit_code == 1 and "'ghost' is not defined" in result.stderr
    assert not db.exists()
    good = tmp_path / "good.sqlite"
    import_folder(LTM, good)
    before = contents(good)
    assert runner.invoke(app, ["ltm", "import", str(bad), str(good)]).exit_code == 1
    assert contents(good) == before


def test_failure_inside_the_transaction_changes_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    db = tmp_path / "ltm.sqlite"
    import_folder(LTM, db)
    before = contents(db)
    small = tmp_path / "small"
    small.mkdir()
    shutil.copy(LTM / "sort_box.json", small)

    real = sqlite3.Connection.executemany

    class Boom(sqlite3.OperationalError):
        pass

    def failing(self: sqlite3.Connection, sql: str, rows: Any) -> Any:
        if sql.startswith("INSERT INTO meta"):  # documents already deleted and re-inserted by now
            raise Boom("disk I/O error (simulated)")
        return real(self, sql, rows)

    class Conn(sqlite3.Connection):
        executemany = failing  # type: ignore[assignment]

    original = sqlite3.connect
    monkeypatch.setattr(sqlite_source.sqlite3, "connect", lambda *a, **k: original(*a, factory=Conn, **k))
    with pytest.raises(LtmError, match="cannot be written: disk I/O error"):
        import_folder(small, db)
    monkeypatch.undo()
    assert contents(db) == before
    new = tmp_path / "fresh.sqlite"
    monkeypatch.setattr(sqlite_source.sqlite3, "connect", lambda *a, **k: original(*a, factory=Conn, **k))
    with pytest.raises(LtmError):
        import_folder(small, new)
    monkeypatch.undo()
    assert not new.exists() and not Path(str(new) + "-wal").exists()


def test_killed_import_leaves_the_database_as_it_was(tmp_path: Path) -> None:
    """A process killed inside the import transaction: SQLite's journal rolls it back on next open."""
    db = tmp_path / "ltm.sqlite"
    import_folder(LTM, db)
    before = contents(db)
    small = tmp_path / "small"
    small.mkdir()
    shutil.copy(LTM / "rbt.json", small)
    script = f"""
import os, signal, sqlite3
from rbt_cli.ltm import sqlite_source
real = sqlite3.Connection.executemany
class Conn(sqlite3.Connection):
    def executemany(self, sql, rows):
        out = real(self, sql, rows)
        if sql.startswith("INSERT INTO documents"):  # old rows deleted, new ones in: die before COMMIT
            os.kill(os.getpid(), signal.SIGKILL)
        return out
original = sqlite3.connect
sqlite_source.sqlite3.connect = lambda *a, **k: original(*a, factory=Conn, **k)
sqlite_source.import_folder({str(small)!r}, {str(db)!r})
"""
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, timeout=60, check=False)
    assert done.returncode == -9, done.stderr.decode()
    assert contents(db) == before
    assert trees(load_ltm(db)) == trees(load_ltm(LTM))


def test_two_readers_at_once(tmp_path: Path) -> None:
    db = tmp_path / "ltm.sqlite"
    import_folder(LTM, db)
    a = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    a.execute("BEGIN")
    a.execute("SELECT count(*) FROM documents").fetchone()  # holds a read transaction open
    try:
        first, second = SqliteSource(db).documents(), SqliteSource(db).documents()
        assert (
            [d.name for d in first]
            == [d.name for d in second]
            == [f"{db}/{p.name}" for p in sorted(LTM.glob("*.json"))]
        )
        assert load_ltm(db).roots == load_ltm(LTM).roots
    finally:
        a.close()
    import_folder(LTM, db)  # once they are done
    assert sorted(os.listdir(tmp_path)) == ["ltm.sqlite"]


def test_unusable_databases(tmp_path: Path) -> None:
    missing = check_ltm(tmp_path / "none.sqlite")
    assert [p.render() for p in missing.errors] == [f"{tmp_path / 'none.sqlite'}: does not exist"]
    junk = tmp_path / "junk.db"
    junk.write_text("not a database")
    assert "is not a readable SQLite database" in check_ltm(junk).errors[0].message
    other = tmp_path / "other.sqlite"
    with sqlite3.connect(other) as conn:
        conn.execute("CREATE TABLE t (x)")
    assert "not an rbt LTM (tables: t)" in check_ltm(other).errors[0].message
    with pytest.raises(LtmError, match="not an rbt LTM"):
        import_folder(LTM, other)
    empty = tmp_path / "empty.sqlite"
    sqlite_source.store(empty, {}, {"schema_version": "1"})
    assert "holds no LTM documents" in check_ltm(empty).errors[0].message
    result = runner.invoke(app, ["show", "rbt_root", "--ltm", str(junk)])
    assert result.exit_code == 1 and "Traceback" not in result.output


def test_import_into_another_applications_database_changes_nothing(tmp_path: Path) -> None:
    other = tmp_path / "app.sqlite"
    conn = sqlite3.connect(other)
    conn.execute("CREATE TABLE users (id INTEGER PRIMARY KEY)")
    conn.commit()
    conn.close()
    before = other.read_bytes()
    with pytest.raises(LtmError, match="is an SQLite database but not an rbt LTM"):
        import_folder(LTM, other)
    assert other.read_bytes() == before  # not even the journal mode (the header bytes say WAL or not)
    assert not (tmp_path / "app.sqlite-wal").exists()


def test_an_imported_database_reads_from_a_read_only_folder(unprivileged: Any) -> None:
    folder = unprivileged.folder / "ro"
    folder.mkdir()
    db = folder / "ltm.sqlite"
    import_folder(LTM, db)
    folder.chmod(0o555)
    said = unprivileged.call(lambda: str(sorted(load_ltm(db).roots)))
    assert said == str(sorted(load_ltm(LTM).roots))
    assert sorted(p.name for p in folder.iterdir()) == ["ltm.sqlite"]


def test_export_writes_whole_files_with_normal_permissions_and_refuses_a_folder_in_the_way(
    tmp_path: Path,
) -> None:
    from rbt_cli.interop.folder import write_documents

    docs = {"a.json": b"[]", "b.json": b"[]"}
    out = tmp_path / "out"
    write_documents(out, docs)
    mask = os.umask(0)
    os.umask(mask)
    assert {p.name: p.stat().st_mode & 0o777 for p in out.iterdir()} == dict.fromkeys(docs, 0o666 & ~mask)
    (out / "b.json").unlink()
    (out / "b.json").mkdir()
    with pytest.raises(LtmError) as e:
        write_documents(out, docs, force=True)
    assert e.value.problems[0].render() == f"{out / 'b.json'}: is a folder, not a file; nothing was written"
    assert sorted(p.name for p in out.iterdir()) == ["a.json", "b.json"]  # no .tmp files, nothing half done
