"""``rbt_cli.files``: output files whole or not at all, through links, and never a file over a device."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from rbt_cli.files import default_mode, write_atomic


def test_a_file_is_replaced_whole_with_normal_permissions(tmp_path: Path) -> None:
    target = tmp_path / "out.txt"
    target.write_bytes(b"old")
    write_atomic(target, b"new")
    assert target.read_bytes() == b"new" and target.stat().st_mode & 0o777 == default_mode()
    assert os.listdir(tmp_path) == ["out.txt"]  # no temporary file left


def test_through_a_symbolic_link_the_file_it_points_to_is_replaced(tmp_path: Path) -> None:
    (tmp_path / "real").mkdir()
    real = tmp_path / "real" / "page.html"
    real.write_bytes(b"old")
    link = tmp_path / "page.html"
    link.symlink_to(real)
    write_atomic(link, b"new")
    assert link.is_symlink() and real.read_bytes() == b"new"


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
def test_a_fifo_is_written_in_place_not_renamed_over(tmp_path: Path) -> None:
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    reader = os.open(fifo, os.O_RDONLY | os.O_NONBLOCK)  # someone reads it (as `cat pipe` would)
    try:
        write_atomic(fifo, b"through the pipe")
        assert os.read(reader, 100) == b"through the pipe"
    finally:
        os.close(reader)
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)  # still the FIFO, not a file in its place
    assert os.listdir(tmp_path) == ["pipe"]


def test_a_failed_write_leaves_the_old_file_and_no_temporary(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    target = tmp_path / "out.txt"
    target.write_bytes(b"old")

    def refuse(src: str, dst: str) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", refuse)
    with pytest.raises(OSError, match="No space"):
        write_atomic(target, b"new")
    assert target.read_bytes() == b"old" and os.listdir(tmp_path) == ["out.txt"]


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
def test_a_fifo_nobody_reads_is_an_error_not_a_wait(tmp_path: Path) -> None:
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    with pytest.raises(OSError, match="is a FIFO that nobody reads"):
        write_atomic(fifo, b"x")
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)


def test_a_long_name_the_file_system_allows_is_written(tmp_path: Path) -> None:
    target = tmp_path / ("z" * 250)  # 255 bytes is the usual limit; the temporary name must fit too
    write_atomic(target, b"x")
    assert target.read_bytes() == b"x" and os.listdir(tmp_path) == [target.name]


def test_an_output_that_would_harm_an_input_is_named(tmp_path: Path) -> None:
    from rbt_cli.files import overwrites

    ltm = tmp_path / "ltm"
    ltm.mkdir()
    (ltm / "rbt.json").write_text("[]")
    scenario = tmp_path / "s.json"
    scenario.write_text("{}")
    os.link(ltm / "rbt.json", tmp_path / "hard.json")
    (tmp_path / "alias.json").symlink_to(scenario)
    inputs = [scenario, ltm]
    said = {
        name: overwrites(tmp_path / name, inputs)
        for name in ("s.json", "alias.json", "hard.json", "ltm/rbt.json", "ltm/new.json", "out.jsonl")
    }
    assert said == {
        "s.json": f"would overwrite an input ({scenario})",
        "alias.json": f"would overwrite an input ({scenario})",
        "hard.json": f"would overwrite a file of the LTM folder {ltm}, an input (it is a hard link to it)",
        "ltm/rbt.json": f"would overwrite a file of the LTM folder {ltm}, an input",
        "ltm/new.json": f"would add a file to the LTM folder {ltm}, an input",
        "out.jsonl": None,
    }
    assert overwrites(Path(os.devnull), inputs) is None  # a device harms nothing


def test_a_plugin_s_module_and_every_file_of_its_package_are_inputs(tmp_path: Path) -> None:
    from rbt_cli.files import Code, overwrites

    (tmp_path / "p.py").write_text("")
    (tmp_path / "pkg" / "sub").mkdir(parents=True)
    code = [Code("p", str(tmp_path / "p.py")), Code("pkg", str(tmp_path / "pkg"))]
    assert (
        overwrites(tmp_path / "p.py", code)
        == f"would overwrite the code of plugin 'p' ({tmp_path}/p.py), an input"
    )
    for inside in ("pkg/__init__.py", "pkg/sub/new.txt"):
        assert overwrites(tmp_path / inside, code) == (
            f"would write into the package folder of plugin 'pkg' ({tmp_path}/pkg), an input"
        )
    assert overwrites(tmp_path / "beside.py", code) is None


def test_dev_stdout_is_written_in_place_as_the_descriptor_it_names(tmp_path: Path) -> None:
    from rbt_cli.files import destination, is_descriptor

    assert destination(Path("/dev/stdout")) == Path("/proc/self/fd/1")
    assert is_descriptor(Path("/proc/self/fd/1")) and is_descriptor(Path("/dev/fd/2"))
    assert is_descriptor(Path(f"/proc/{os.getpid()}/fd/1"))
    assert not is_descriptor(tmp_path / "1") and not is_descriptor(Path("/proc/self/fdinfo/1"))


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
def test_a_fifo_that_nobody_reads_is_refused_at_once(tmp_path: Path) -> None:
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    with pytest.raises(OSError, match="is a FIFO that nobody reads"):
        write_atomic(fifo, b"lost")
    assert os.listdir(tmp_path) == ["pipe"]
