"""A trace is data, never a set of instructions: ``rbt report`` and ``rbt show --trace`` read the trace
and what its header names inside the trace's own folder, regular files only, each bounded in size. A
header field naming anything else is one located warning and the page is made without it; nothing the
trace names makes them read elsewhere, wait on a FIFO or read without end."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from rbt_cli.cli import app
from rbt_cli.webreport.tracefile import MAX_FILE

ROOT = Path(__file__).resolve().parents[2]
PNG = (ROOT / "docs" / "rbt-tick.png").read_bytes()
runner = CliRunner()


@pytest.fixture(scope="module")
def good(tmp_path_factory: pytest.TempPathFactory) -> Path:
    trace = tmp_path_factory.mktemp("good") / "run.jsonl"
    result = runner.invoke(
        app, ["run", str(ROOT / "scenarios/case1.json"), "-m", "instant", "--trace", str(trace)]
    )
    assert result.exit_code == 0, result.output
    return trace


def with_header(good: Path, folder: Path, **fields: Any) -> Path:
    """A copy of the good trace in ``folder`` with ``fields`` set in (or, None, taken from) its header."""
    lines = good.read_text(encoding="utf-8").splitlines()
    header = json.loads(lines[0])
    for k, v in fields.items():
        if v is None:
            header.pop(k, None)
        else:
            header[k] = v
    trace = folder / "run.jsonl"
    trace.write_text("\n".join([json.dumps(header), *lines[1:]]) + "\n", encoding="utf-8")
    return trace


def page_frames(out: Path) -> list[Any]:
    text = out.read_text(encoding="utf-8")
    start = text.index('id="rbt-data">') + len('id="rbt-data">')
    frames: list[Any] = json.loads(text[start : text.index("</script>", start)])["frames"]
    return frames


def gif(path: Path, frames: int = 3) -> Path:
    from PIL import Image

    images = [Image.new("RGB", (64, 48), (40 * i, 90, 200)) for i in range(frames)]
    images[0].save(path, save_all=True, append_images=images[1:], duration=100)
    return path


def outside(tmp: Path) -> Path:
    """A folder beside the trace's, holding a 'private' GIF and PNG the report must never embed."""
    there = tmp / "elsewhere"
    there.mkdir(exist_ok=True)
    gif(there / "private.gif")
    (there / "private.png").write_bytes(PNG)
    (there / "snaps").mkdir(exist_ok=True)
    (there / "snaps" / "initial.png").write_bytes(PNG)
    return there


# Each case: (header field, what to put in the trace's folder -> the value, what the warning says).
Setup = Callable[[Path, Path], str]


def _symlink(name: str, target: Callable[[Path], Path]) -> Setup:
    def make(folder: Path, there: Path) -> str:
        (folder / name).symlink_to(target(there))
        return name

    return make


def _fifo(name: str) -> Setup:
    def make(folder: Path, there: Path) -> str:
        os.mkfifo(folder / name)
        return name

    return make


def _hard_link(folder: Path, there: Path) -> str:
    os.link(there / "private.gif", folder / "v.gif")
    return "v.gif"


def _folder(name: str) -> Setup:
    def make(folder: Path, there: Path) -> str:
        (folder / name).mkdir()
        return name

    return make


def _file(name: str, data: bytes = PNG) -> Setup:
    def make(folder: Path, there: Path) -> str:
        (folder / name).write_bytes(data)
        return name

    return make


def _huge(folder: Path, there: Path) -> str:
    with open(folder / "big.gif", "wb") as f:  # sparse: no disk is filled
        f.truncate(MAX_FILE + 1)
    return "big.gif"


def _value(value: str) -> Setup:
    return lambda folder, there: value


CASES: dict[str, tuple[str, Setup, str]] = {
    "video ..": ("video", _value("../elsewhere/private.gif"), "climbs out of the trace's folder ('..')"),
    "video /etc/passwd": ("video", _value("../../etc/passwd"), "climbs out of the trace's folder ('..')"),
    "video absolute": ("video", _value("/etc/passwd"), "is an absolute path, not one in the trace's folder"),
    "video /dev/zero": ("video", _value("/dev/zero"), "is an absolute path, not one in the trace's folder"),
    "video symlink out": (
        "video",
        _symlink("v.gif", lambda there: there / "private.gif"),
        "is outside the trace's folder (through a symbolic link)",
    ),
    "video symlink to /dev/zero": (
        "video",
        _symlink("v.gif", lambda there: Path("/dev/zero")),
        "is outside the trace's folder (through a symbolic link)",
    ),
    "video hard link": (
        "video",
        _hard_link,
        "has other hard links (it may be a file outside the trace's folder)",
    ),
    "video FIFO": ("video", _fifo("v.gif"), "is a FIFO, not a GIF"),
    "video folder": ("video", _folder("v.gif"), "is a folder, not a GIF"),
    "video missing": ("video", _value("v.gif"), "does not exist"),
    "video too big": (
        "video",
        _huge,
        f"is {MAX_FILE + 1:,} bytes, more than rbt writes (256 MiB at most)",
    ),
    "video not a gif name": (
        "video",
        _file("v.mp4"),
        "is not a .gif (the report reads the GIF of rbt run --video FILE.gif)",
    ),
    "video not a gif": ("video", _file("v.gif", b"GIF89a but not really"), "is not an image"),
    "snapshots absolute": (
        "snapshots",
        _value("/srv/snaps"),
        "is an absolute path, not one in the trace's folder",
    ),
    "snapshots ..": ("snapshots", _value("../elsewhere/snaps"), "climbs out of the trace's folder ('..')"),
    "snapshots symlink out": (
        "snapshots",
        _symlink("snap", lambda there: there / "snaps"),
        "is outside the trace's folder (through a symbolic link)",
    ),
    "snapshots a file": ("snapshots", _file("snap"), "is a file, not a folder"),
    "snapshots a FIFO": ("snapshots", _fifo("snap"), "is a FIFO, not a folder"),
    "snapshots /dev": ("snapshots", _value("/dev"), "is an absolute path, not one in the trace's folder"),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", list(CASES))
def test_a_header_path_the_report_may_not_read_is_one_warning(good: Path, tmp_path: Path, case: str) -> None:
    key, setup, said = CASES[case]
    folder = tmp_path / "received"
    folder.mkdir()
    there = outside(tmp_path)
    value = setup(folder, there)
    trace = with_header(good, folder, **{key: value})
    out = tmp_path / "r.html"
    result = runner.invoke(app, ["report", str(trace), "-o", str(out)])
    assert result.exit_code == 0, result.output
    shown = json.dumps(value)
    if case == "video not a gif":  # the reader's own words, located at the header field
        said = f"{folder / value}: is not an image"
        shown = ""
    warning = (
        f"warning: {trace}: line 1: header field '{key}': {shown + ' ' if shown else ''}{said}; left out"
    )
    assert result.stderr == warning + "\n"
    assert page_frames(out) == []  # the page is made, without it


def test_a_header_video_usage_is_never_a_usage_error(good: Path, tmp_path: Path) -> None:
    """It once said "--video takes the GIF of rbt run --video FILE.gif" (exit 2): no --video was given."""
    trace = with_header(good, tmp_path, video="../../etc/passwd")
    result = runner.invoke(app, ["report", str(trace), "-o", str(tmp_path / "r.html")])
    assert result.exit_code == 0, result.output
    assert "--video" not in result.stderr


def test_frames_the_header_names_inside_its_folder_are_read(good: Path, tmp_path: Path) -> None:
    gif(tmp_path / "v.gif")
    (tmp_path / "snap").mkdir()
    (tmp_path / "snap" / "initial.png").write_bytes(PNG)
    trace = with_header(good, tmp_path, video="v.gif", snapshots="snap")
    out = tmp_path / "r.html"
    result = runner.invoke(app, ["report", str(trace), "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert "warning" not in result.stderr
    assert [f["source"] for f in page_frames(out)] == ["snapshots", "video"]


def test_snapshots_of_a_header_folder_that_lead_out_of_it_are_left_out(good: Path, tmp_path: Path) -> None:
    there = outside(tmp_path)
    snap = tmp_path / "run" / "snap"
    snap.mkdir(parents=True)
    (snap / "initial.png").write_bytes(PNG)
    (snap / "tick00001.png").symlink_to(there / "private.png")
    os.link(there / "private.png", snap / "tick00002.png")
    os.mkfifo(snap / "tick00003.png")
    trace = with_header(good, tmp_path / "run", snapshots="snap")
    out = tmp_path / "r.html"
    result = runner.invoke(app, ["report", str(trace), "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert result.stderr.splitlines() == [
        "note: tick00001.png is outside the snapshots' folder (through a symbolic link): left out",
        "note: tick00002.png has other hard links (it may be a file from elsewhere): left out",
        "note: tick00003.png is a FIFO, not a PNG: left out",
    ]
    (frames,) = page_frames(out)
    assert frames["labels"] == ["initial.png: initial scene"]


@pytest.mark.slow
def test_a_fifo_in_a_snapshots_folder_given_on_the_command_line_is_not_waited_on(
    good: Path, tmp_path: Path
) -> None:
    snap = tmp_path / "snap"
    snap.mkdir()
    (snap / "initial.png").write_bytes(PNG)
    os.mkfifo(snap / "tick00001.png")
    result = _rbt("report", str(good), "-o", str(tmp_path / "r.html"), "--snapshots", str(snap))
    assert result.returncode == 0, result.stderr
    assert "note: tick00001.png is a FIFO, not a PNG: left out" in result.stderr


def _rbt(*args: str) -> subprocess.CompletedProcess[str]:
    """rbt in a process of its own, so a wait on a FIFO fails the test instead of hanging it."""
    return subprocess.run(
        [sys.executable, "-m", "rbt_cli", *args], capture_output=True, text=True, timeout=60, check=False
    )


@pytest.mark.slow
@pytest.mark.parametrize("named", ["fifo", "/dev/zero", "folder"])
def test_the_header_scenario_is_never_opened(good: Path, tmp_path: Path, named: str) -> None:
    """/dev/zero was read without end, a FIFO waited on forever: the scenario a header names is only
    compared with the output, never opened."""
    scenario = {"fifo": tmp_path / "s.json", "/dev/zero": Path("/dev/zero"), "folder": tmp_path}[named]
    if named == "fifo":
        os.mkfifo(scenario)
    trace = with_header(good, tmp_path, scenario=str(scenario))
    result = _rbt("report", str(trace), "-o", str(tmp_path / "r.html"))
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""


@pytest.mark.slow
def test_the_run_s_files_are_kept_off_the_output_without_opening_what_the_header_names(
    good: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The report cannot know the run's LTMs without reading the scenario the header names (which a
    received trace may point anywhere): it never opens it, and replaces only a page it wrote."""
    import builtins

    scenario = tmp_path / "elsewhere" / "s.json"
    scenario.parent.mkdir()
    scenario.write_text('{"ltm": "../ltm"}')
    ltm = tmp_path / "ltm"
    ltm.mkdir()
    (ltm / "rbt.json").write_text("{}")
    trace = with_header(good, tmp_path, scenario=str(scenario))
    opened: list[str] = []
    real_open = builtins.open

    def spy(file: object, *args: object, **kwargs: object) -> object:
        opened.append(os.fspath(file) if isinstance(file, (str, os.PathLike)) else repr(file))
        return real_open(file, *args, **kwargs)  # type: ignore[call-overload]

    monkeypatch.setattr(builtins, "open", spy)
    for target in (ltm / "rbt.json", scenario):
        result = runner.invoke(app, ["report", str(trace), "-o", str(target)])
        assert result.exit_code == 2, result.output
    assert (ltm / "rbt.json").read_text() == "{}"
    assert str(scenario) not in opened
    page = tmp_path / "r.html"
    for _ in range(2):  # a page it wrote is replaced
        assert runner.invoke(app, ["report", str(trace), "-o", str(page)]).exit_code == 0
    other = tmp_path / "notes.html"
    other.write_text("<p>mine</p>")
    result = runner.invoke(app, ["report", str(trace), "-o", str(other)])
    assert result.exit_code == 2
    assert "notes.html: exists and is not a page of rbt report: choose another -o FILE.html" in result.output
    assert other.read_text() == "<p>mine</p>"


def test_the_report_is_not_written_over_the_scenario_the_header_names(good: Path, tmp_path: Path) -> None:
    scenario = tmp_path / "s.html"
    scenario.write_text("a scenario")
    trace = with_header(good, tmp_path, scenario=str(scenario))
    result = runner.invoke(app, ["report", str(trace), "-o", str(scenario)])
    assert result.exit_code == 2
    assert scenario.read_text() == "a scenario"


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["fifo", "device", "symlink to a device"])
def test_a_video_on_the_command_line_that_is_not_a_file_is_refused_unread(
    good: Path, tmp_path: Path, kind: str
) -> None:
    video = tmp_path / "v.gif"
    if kind == "fifo":
        os.mkfifo(video)
    else:
        video.symlink_to("/dev/zero")
    said = "a FIFO" if kind == "fifo" else "a device"
    if kind == "device":
        video = tmp_path / "zero.gif"
        video.symlink_to("/dev/zero")
    result = _rbt("report", str(good), "-o", str(tmp_path / "r.html"), "--video", str(video))
    assert result.returncode == 1
    assert result.stderr == f"error: {video}: is {said}, not a GIF; refused unread\n"


def test_a_trace_over_the_bound_is_refused_unread(tmp_path: Path) -> None:
    trace = tmp_path / "huge.jsonl"
    with open(trace, "wb") as f:
        f.truncate(MAX_FILE + 1)
    result = runner.invoke(app, ["report", str(trace), "-o", str(tmp_path / "r.html")])
    assert result.exit_code == 1
    assert result.stderr == (
        f"error: {trace}: is {MAX_FILE + 1:,} bytes, more than rbt writes (256 MiB at most); refused unread\n"
    )


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["fifo", "/dev/zero", "folder"])
def test_show_refuses_a_trace_that_is_not_a_file_unread(tmp_path: Path, kind: str) -> None:
    trace = {"fifo": tmp_path / "t.jsonl", "/dev/zero": Path("/dev/zero"), "folder": tmp_path}[kind]
    if kind == "fifo":
        os.mkfifo(trace)
    said = {
        "fifo": "is a FIFO, not a trace file; refused unread",
        "/dev/zero": "is a device, not a trace file; refused unread",
        "folder": "is a folder, not a trace file",
    }[kind]
    result = _rbt("show", "--trace", str(trace), "--tick", "1", "-f", "dot")
    assert result.returncode == 1
    assert result.stderr == f"error: {trace}: {said}\n"


@pytest.mark.slow
def test_a_gif_claiming_a_frame_of_a_hundred_million_pixels_is_refused_not_decoded(
    good: Path, tmp_path: Path
) -> None:
    """PIL only warns (a Python warning on stderr) up to twice its limit, and decodes: refused instead.
    In a process of its own: pytest makes warnings errors, rbt does not."""
    video = gif(tmp_path / "v.gif", frames=1)
    data = bytearray(video.read_bytes())
    data[6:10] = (10_000).to_bytes(2, "little") * 2  # the logical screen: 10,000 x 10,000
    video.write_bytes(bytes(data))
    result = _rbt("report", str(good), "-o", str(tmp_path / "r.html"), "--video", str(video))
    assert result.returncode == 1
    assert result.stderr == (
        f"error: {video}: cannot be read: Image size (100000000 pixels) exceeds limit of 89478485 pixels, "
        "could be decompression bomb DOS attack.\n"
    )
