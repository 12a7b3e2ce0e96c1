"""The LTM folder: which files are LTM files, and file-system safety (FIFOs, huge files, symlinks)."""

from __future__ import annotations

import os
import threading
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pytest

from rbt_cli.errors import LtmError
from rbt_cli.ltm import source as source_module
from rbt_cli.ltm.loader import build_index, check_ltm, load_ltm, open_source
from rbt_cli.ltm.source import MAX_FILE_BYTES, Document, FolderSource

if TYPE_CHECKING:
    from conftest import Ltm

ROOT = [{"name": "t_root", "type": "sequence", "children": ["A(x)"]}]


def rows(report: Any) -> list[tuple[str, str, str, str]]:
    return [(p.file, p.node, p.path, p.message) for p in report.errors]


def test_shipped_ltm_is_valid(ltm: Ltm) -> None:
    report = check_ltm(ltm.shipped)
    assert report.errors == [] and report.warnings == []
    assert {"rbt_root", "sort_box_root"} <= set(report.tasks)
    index = load_ltm(ltm.shipped)
    assert {
        "rbt_root",
        "sequence_1",
        "parallel_1",
        "fallback_1",
        "sort_box_root",
        "sort_box_sequence",
    } <= set(index.nodes)
    assert {Path(n.location.file).name for n in index.nodes.values()} >= {"rbt.json", "sort_box.json"}


def test_file_names_are_shown_as_the_folder_was_given(
    ltm: Ltm, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    ltm.write(tmp_path / "ltm", {"t.json": ROOT})
    monkeypatch.chdir(tmp_path)
    for given in ("ltm", "ltm/", Path("ltm")):
        index = load_ltm(given)
        assert index.source == "ltm/" and index.files == ("ltm/t.json",)
        assert index.nodes["t_root"].location.file == "ltm/t.json"


def test_only_json_files_directly_inside_are_read(ltm: Ltm, tmp_path: Path) -> None:
    folder = ltm.write(
        tmp_path / "ltm",
        {
            "t.json": ROOT,
            "notes.txt": b"{",
            "t.json~": b"{",
            "README.md": b"{",
            ".#t.json": b"{",
            "t.JSON": b"{",
        },
    )
    ltm.write(folder / "sub.json", {"x.json": b"{"})  # a folder named *.json: refused, never descended
    (folder / "sub").mkdir()
    (folder / "sub" / "y.json").write_bytes(b"{")
    report = check_ltm(folder)
    assert rows(report) == [(f"{folder}/sub.json", "", "", "is a folder, not a regular file; refused unread")]
    assert report.files == 2 and report.warnings == []


def test_no_json_files_is_an_error(ltm: Ltm, tmp_path: Path) -> None:
    folder = ltm.write(tmp_path / "ltm", {"README.md": b"hi"})
    assert rows(check_ltm(folder)) == [
        (f"{folder}/", "", "", "holds no *.json files: an LTM is a folder of *.json files")
    ]


def test_missing_path_and_file_path(tmp_path: Path) -> None:
    assert rows(check_ltm(tmp_path / "nope")) == [(f"{tmp_path}/nope", "", "", "does not exist")]
    (tmp_path / "f.txt").write_text("x")
    assert rows(check_ltm(tmp_path / "f.txt")) == [
        (
            f"{tmp_path}/f.txt",
            "",
            "",
            "is a file, not a folder: an LTM is a folder of *.json files (or one .sqlite file)",
        )
    ]


def test_load_ltm_raises_ltm_error_with_every_problem(ltm: Ltm, tmp_path: Path) -> None:
    folder = ltm.write(tmp_path / "ltm", {"a.json": b"{", "b.json": [{"name": "x"}]})
    with pytest.raises(LtmError) as caught:
        load_ltm(folder)
    assert [p.file for p in caught.value.problems] == [
        f"{folder}/a.json",
        f"{folder}/b.json",
        f"{folder}/b.json",
    ]
    assert list(caught.value.problems) == sorted(caught.value.problems)


def test_a_fifo_is_refused_without_hanging(ltm: Ltm, tmp_path: Path) -> None:
    folder = ltm.write(tmp_path / "ltm", {"t.json": ROOT})
    fifo = folder / "pipe.json"
    os.mkfifo(fifo)
    result: list[Any] = []
    worker = threading.Thread(target=lambda: result.append(check_ltm(folder)), daemon=True)
    worker.start()
    worker.join(timeout=20)
    if worker.is_alive():  # unblock the reader so the test process can finish, then fail
        fd = os.open(fifo, os.O_WRONLY | os.O_NONBLOCK)
        os.close(fd)
        pytest.fail("check_ltm hung on a FIFO")
    assert rows(result[0]) == [(f"{fifo}", "", "", "is a FIFO, not a regular file; refused unread")]


def test_a_50_mb_file_is_refused_unread(ltm: Ltm, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    folder = ltm.write(tmp_path / "ltm", {"t.json": ROOT})
    big = folder / "big.json"
    with open(big, "wb") as f:
        f.truncate(50 * 1024 * 1024)  # sparse: costs no disk
    opened: list[str] = []
    real_open = os.open

    def spy(path: Any, *args: Any, **kwargs: Any) -> int:
        opened.append(os.fspath(path))
        return real_open(path, *args, **kwargs)

    monkeypatch.setattr(source_module.os, "open", spy)
    report = check_ltm(folder)
    assert rows(report) == [
        (f"{big}", "", "", "is 52,428,800 bytes, over the 10 MiB limit for an LTM file; refused unread")
    ]
    assert str(big) not in opened and str(folder / "t.json") in opened


def test_exactly_10_mib_is_still_read(tmp_path: Path) -> None:
    folder = tmp_path / "ltm"
    folder.mkdir()
    body = b'[{"name": "t_root", "type": "sequence", "children": ["A(x)"]}]'
    (folder / "t.json").write_bytes(body + b" " * (MAX_FILE_BYTES - len(body)))
    assert check_ltm(folder).errors == []


def test_the_limit_is_a_parameter_of_the_folder_source(tmp_path: Path) -> None:
    (tmp_path / "t.json").write_bytes(b"[" + b" " * 200 + b"]")
    docs = FolderSource(tmp_path, max_bytes=100).documents()
    assert docs[0].data is None and docs[0].problem is not None
    assert docs[0].problem.message == "is 202 bytes, over the 100-byte limit for an LTM file; refused unread"


def test_symlinks_are_refused_and_named(ltm: Ltm, tmp_path: Path) -> None:
    folder = ltm.write(tmp_path / "ltm", {"t.json": ROOT})
    (tmp_path / "elsewhere.json").write_text('{"name": "x", "type": "sequence", "children": ["A(x)"]}')
    os.symlink(tmp_path / "elsewhere.json", folder / "link.json")
    os.symlink(tmp_path / "missing.json", folder / "dangling.json")
    assert rows(check_ltm(folder)) == [
        (f"{folder}/dangling.json", "", "", "is a symbolic link; refused (LTM files must be regular files)"),
        (f"{folder}/link.json", "", "", "is a symbolic link; refused (LTM files must be regular files)"),
    ]


def test_the_folder_itself_may_be_a_symlink(ltm: Ltm, tmp_path: Path) -> None:
    folder = ltm.write(tmp_path / "real", {"t.json": ROOT})
    os.symlink(folder, tmp_path / "alias")
    assert check_ltm(tmp_path / "alias").errors == []


def test_unreadable_file(ltm: Ltm, unprivileged: Any) -> None:
    folder = ltm.write(unprivileged.folder / "ltm", {"t.json": ROOT, "u.json": ROOT})
    (folder / "u.json").chmod(0)
    said = unprivileged.call(lambda: "\n".join(p.render() for p in check_ltm(folder).errors))
    assert said.splitlines() == [f"{folder}/u.json: cannot be opened: Permission denied"]


def test_output_order_does_not_depend_on_listing_order(
    ltm: Ltm, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    files = {"b.json": [{"name": "b", "type": "x", "children": ["A(x)"]}], "a.json": b"{", "c.json": ROOT}
    folder = ltm.write(tmp_path / "ltm", files)
    first = check_ltm(folder)
    real_scandir = os.scandir

    class Reversed:
        def __init__(self, path: Any) -> None:
            self.inner = real_scandir(path)

        def __enter__(self) -> list[Any]:
            return list(reversed(list(self.inner)))

        def __exit__(self, *exc: object) -> None:
            self.inner.close()

    monkeypatch.setattr(source_module.os, "scandir", Reversed)
    second = check_ltm(folder)
    assert first.errors == second.errors and first.warnings == second.warnings


def test_build_index_takes_documents_or_pairs_in_any_order() -> None:
    good = b'{"name": "t_root", "type": "sequence", "children": ["sub"]}'
    sub = b'{"name": "sub", "type": "sequence", "children": ["A(x)"]}'
    a = build_index("db", [("db:b", sub), Document("db:a", good)])
    b = build_index("db", [Document("db:a", good), ("db:b", sub)])
    assert a.index == b.index and a.index is not None
    assert a.index.files == ("db:a", "db:b")


def test_sqlite_paths_are_opened_as_databases(tmp_path: Path) -> None:
    for name in ("ltm.sqlite", "ltm.db"):
        assert rows(check_ltm(tmp_path / name)) == [(f"{tmp_path}/{name}", "", "", "does not exist")]
        assert type(open_source(tmp_path / name)).__name__ == "SqliteSource"
