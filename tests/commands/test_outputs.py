"""Every output of every command against every input: a plugin's code is an input too, a FIFO nobody
reads is an error (never a wait), ``-o /dev/stdout`` writes stdout whatever it is (a pipe, a file, a
terminal), and a path is printed on one line whatever characters it holds."""

from __future__ import annotations

import json
import os
import pty
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # each starts rbt in another process: seconds (make test-fast leaves them out)

ROOT = Path(__file__).resolve().parents[2]
CASE1 = str(ROOT / "scenarios/case1.json")
PLUGIN = "def register(registry):\n    pass\n"


def _rbt(*args: str, cwd: Path = ROOT, **kw: object) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "rbt_cli", *args], capture_output=True, text=True, cwd=cwd, timeout=120, **kw
    )  # type: ignore[call-overload, no-any-return]


# -- a plugin's code is an input ------------------------------------------------------------------------


@pytest.fixture
def plugins(tmp_path: Path) -> Path:
    """``tmp_path`` with a plugin file ``p.py``, a plugin module ``mod.py`` and a plugin package
    ``lib/pkg`` (importable by its name: ``lib`` is on PYTHONPATH)."""
    (tmp_path / "p.py").write_text(PLUGIN)
    (tmp_path / "mod.py").write_text(PLUGIN)
    (tmp_path / "lib" / "pkg").mkdir(parents=True)
    (tmp_path / "lib" / "pkg" / "__init__.py").write_text(PLUGIN)
    return tmp_path


def _sources(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*.py"))}


@pytest.mark.parametrize(
    ("args", "said"),
    [
        (
            ["run", CASE1, "-m", "instant", "--plugin", "p.py", "--trace", "p.py"],
            "p.py: --trace would overwrite the code of plugin 'p.py' ({d}/p.py), an input",
        ),
        (  # a module name is resolved to its file
            ["run", CASE1, "-m", "instant", "--plugin", "mod", "--trace", "mod.py"],
            "mod.py: --trace would overwrite the code of plugin 'mod' ({d}/mod.py), an input",
        ),
        (  # through a symbolic link
            ["run", CASE1, "-m", "instant", "--plugin", "p.py", "--trace", "link.jsonl"],
            "link.jsonl: --trace would overwrite the code of plugin 'p.py' ({d}/p.py), an input",
        ),
        (  # a hard link
            ["show", "rbt_root", "--plugin", "p.py", "-o", "hard.txt"],
            "hard.txt: --output would overwrite the code of plugin 'p.py' ({d}/p.py), an input; nothing was "
            "written",
        ),
        (  # any file of a package's folder
            ["show", "rbt_root", "--plugin", "pkg", "-f", "json", "-o", "lib/pkg/tree.json"],
            "lib/pkg/tree.json: --output would write into the package folder of plugin 'pkg' ({d}/lib/pkg), "
            "an input; nothing was written",
        ),
        (
            ["sweep", CASE1, "-m", "instant", "--seeds", "1", "--plugin", "p.py", "--out", "p.py"],
            "p.py: --out would overwrite the code of plugin 'p.py' ({d}/p.py), an input; nothing was written",
        ),
        (
            [
                "sweep",
                CASE1,
                "-m",
                "instant",
                "--seeds",
                "1",
                "--plugin",
                "pkg",
                "--plot",
                "lib/pkg/plot.png",
            ],
            "lib/pkg/plot.png: --plot would write into the package folder of plugin 'pkg' ({d}/lib/pkg), "
            "an input; nothing was written",
        ),
    ],
)
def test_no_output_is_written_over_a_plugin_s_code(plugins: Path, args: list[str], said: str) -> None:
    (plugins / "link.jsonl").symlink_to("p.py")
    os.link(plugins / "p.py", plugins / "hard.txt")
    before = _sources(plugins)
    r = _rbt(*args, cwd=plugins, env={**os.environ, "PYTHONPATH": str(plugins / "lib")})
    assert r.returncode in (1, 2), r.stderr
    assert r.stderr.splitlines()[0] == "error: " + said.format(d=plugins)
    assert _sources(plugins) == before
    assert not (plugins / "lib" / "pkg" / "tree.json").exists() and not (plugins / "s.sweep.sqlite").exists()


def test_an_output_beside_a_plugin_is_written(plugins: Path) -> None:
    r = _rbt("run", CASE1, "-m", "instant", "--plugin", "p.py", "--trace", "p.jsonl", cwd=plugins)
    assert r.returncode == 0, r.stderr
    assert (plugins / "p.jsonl").read_text().startswith('{"record":"header"')


def test_ltm_commands_never_write_over_their_input(tmp_path: Path) -> None:
    ltm = tmp_path / "ltm"
    shutil.copytree(ROOT / "ltm", ltm)
    before = (ltm / "rbt.json").read_bytes()
    r = _rbt("ltm", "import", str(ltm), str(ltm / "rbt.json"))
    assert r.returncode == 2
    assert r.stderr.splitlines()[0] == (
        f"error: {ltm}/rbt.json: DATABASE would overwrite a file of the LTM folder {ltm}, an input; "
        "nothing was written"
    )
    assert (ltm / "rbt.json").read_bytes() == before
    xml = tmp_path / "out" / "sort_box_root.json"  # an XML file named like the file its import writes
    xml.parent.mkdir()
    assert _rbt("show", "sort_box_root", "-b", "box=b", "-f", "btcpp", "-o", str(xml)).returncode == 0
    text = xml.read_bytes()
    r = _rbt("ltm", "import-btcpp", str(xml), str(xml.parent), "--force")
    assert r.returncode == 2
    assert (
        r.stderr.splitlines()[0]
        == f"error: {xml}: OUT_DIR would overwrite an input ({xml}); nothing was written"
    )
    assert xml.read_bytes() == text


# -- a FIFO nobody reads ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("args", "said"),
    [
        (
            ["run", CASE1, "-m", "instant", "--trace", "ff"],
            "error: ff: cannot write the trace: is a FIFO that nobody reads",
        ),
        (["show", "rbt_root", "-o", "ff"], "error: ff: cannot be written: is a FIFO that nobody reads"),
        (["report", "t.jsonl", "-o", "ff"], "error: ff: cannot be written: is a FIFO that nobody reads"),
    ],
)
def test_a_fifo_that_nobody_reads_is_an_error_not_a_wait(tmp_path: Path, args: list[str], said: str) -> None:
    assert _rbt("run", CASE1, "-m", "instant", "--trace", str(tmp_path / "t.jsonl")).returncode == 0
    os.mkfifo(tmp_path / "ff")
    r = _rbt(*args, cwd=tmp_path)  # (a wait would end in the timeout's error)
    assert r.returncode == 1, r.stderr
    assert r.stderr.splitlines()[0] == said
    assert sorted(os.listdir(tmp_path)) == ["ff", "t.jsonl"]


def test_a_fifo_someone_reads_gets_the_trace(tmp_path: Path) -> None:
    fifo = tmp_path / "ff"
    os.mkfifo(fifo)
    reader = subprocess.Popen(["cat", str(fifo)], stdout=subprocess.PIPE)
    try:
        r = _rbt("run", CASE1, "-m", "instant", "--trace", str(fifo))
        out, _ = reader.communicate(timeout=60)
    finally:
        reader.kill()
    assert r.returncode == 0, r.stderr
    assert out.startswith(b'{"record":"header"') and out.count(b"\n") > 3


def test_a_snapshots_folder_that_is_a_fifo_is_named_so(tmp_path: Path) -> None:
    os.mkfifo(tmp_path / "shots")
    r = _rbt("run", CASE1, "--snapshots", "shots", cwd=tmp_path)
    assert r.returncode == 2
    assert r.stderr.splitlines()[0] == (
        "error: --snapshots: 'shots' is a FIFO, not a folder: give a folder (or a new name)"
    )


# -- -o /dev/stdout ---------------------------------------------------------------------------------------


@pytest.fixture
def trace(tmp_path: Path) -> Path:
    path = tmp_path / "t.jsonl"
    assert _rbt("run", CASE1, "-m", "instant", "--trace", str(path)).returncode == 0
    return path


def _tree() -> str:
    r = _rbt("show", "rbt_root")
    assert r.returncode == 0
    return r.stdout


@pytest.mark.parametrize("name", ["/dev/stdout", "/proc/self/fd/1", "/dev/fd/1"])
def test_show_and_report_write_dev_stdout_into_a_pipe(trace: Path, name: str) -> None:
    r = _rbt("show", "rbt_root", "-o", name)
    assert r.returncode == 0, r.stderr
    assert r.stdout == _tree() and r.stderr == ""
    r = _rbt("report", str(trace), "-o", name)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("<!DOCTYPE html>") and r.stdout.rstrip().endswith("</html>")  # the page only
    assert r.stderr.startswith(f"wrote {name} (")  # the summary is not in the page


def test_show_and_report_write_dev_stdout_into_a_redirected_file(trace: Path, tmp_path: Path) -> None:
    out = tmp_path / "out.txt"
    out.write_text("kept\n")
    with open(out, "a") as f:  # >> out.txt: appended, not written over from its start
        r = subprocess.run(
            [sys.executable, "-m", "rbt_cli", "show", "rbt_root", "-o", "/dev/stdout"],
            stdout=f, stderr=subprocess.PIPE, text=True, cwd=ROOT, timeout=120,
        )  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert out.read_text() == "kept\n" + _tree()
    page = tmp_path / "page.html"
    with open(page, "w") as f:
        r = subprocess.run(
            [sys.executable, "-m", "rbt_cli", "report", str(trace), "-o", "/dev/stdout"],
            stdout=f, stderr=subprocess.PIPE, text=True, cwd=ROOT, timeout=120,
        )  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert page.read_text().startswith("<!DOCTYPE html>") and page.read_text().rstrip().endswith("</html>")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.txt", "page.html", "t.jsonl"]  # no temporary


def test_a_trace_into_dev_stdout_appended_to_a_file_keeps_what_was_there(tmp_path: Path) -> None:
    out = tmp_path / "out.txt"
    out.write_text("kept\n")
    with open(out, "a") as f:
        r = subprocess.run(
            [sys.executable, "-m", "rbt_cli", "run", CASE1, "-m", "instant", "--trace", "/dev/stdout", "-f",
             "json"], stdout=f, stderr=subprocess.PIPE, text=True, cwd=ROOT, timeout=120,
        )  # fmt: skip
    assert r.returncode == 0, r.stderr
    lines = out.read_text().splitlines()
    assert lines[0] == "kept" and lines[1].startswith('{"record":"header"')


def test_show_writes_dev_stdout_into_a_terminal() -> None:
    controller, terminal = pty.openpty()
    try:
        r = subprocess.run(
            [sys.executable, "-m", "rbt_cli", "show", "rbt_root", "-o", "/dev/stdout"],
            stdout=terminal, stderr=subprocess.PIPE, text=True, cwd=ROOT, timeout=120,
        )  # fmt: skip
        os.close(terminal)
        seen = b""
        while True:
            try:
                chunk = os.read(controller, 65536)
            except OSError:  # EIO: the terminal's other side is closed, all was read
                break
            if not chunk:
                break
            seen += chunk
    finally:
        os.close(controller)
    assert r.returncode == 0, r.stderr
    assert seen.decode().replace("\r\n", "\n") == _tree()


def test_a_report_into_stdout_redirected_to_its_trace_is_refused(trace: Path) -> None:
    before = trace.read_bytes()
    with open(trace, "a") as f:
        r = subprocess.run(
            [sys.executable, "-m", "rbt_cli", "report", str(trace), "-o", "/dev/stdout"],
            stdout=f, stderr=subprocess.PIPE, text=True, cwd=ROOT, timeout=120,
        )  # fmt: skip
    assert r.returncode == 2
    assert f"would overwrite an input ({trace})" in r.stderr
    assert trace.read_bytes() == before


# -- names with control characters -------------------------------------------------------------------------


def test_an_output_name_with_a_newline_is_printed_on_one_line(tmp_path: Path, trace: Path) -> None:
    name = tmp_path / "a\nb.html"
    r = _rbt("report", str(trace), "-o", str(name))
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith(f"wrote {tmp_path}/a\\x0ab.html (") and r.stdout.count("\n") == 1
    r = _rbt("report", str(trace), "-o", str(tmp_path / "p\nage.txt"))
    assert r.returncode == 0, r.stderr
    assert (
        r.stderr
        == f"note: {tmp_path}/p\\x0aage.txt does not end in .html: a browser may not open it as a page\n"
    )
    db = tmp_path / "d\nb.sqlite"
    r = _rbt("ltm", "import", str(ROOT / "ltm"), str(db))
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith(f"{tmp_path}/d\\x0ab.sqlite: imported ") and r.stdout.count("\n") == 1
    folder = tmp_path / "o\nut"
    r = _rbt("ltm", "export", str(db), str(folder))
    assert r.returncode == 0, r.stderr
    assert r.stdout == f"{tmp_path}/o\\x0aut: wrote 4 file(s) from {tmp_path}/d\\x0ab.sqlite\n"


@pytest.mark.sim
@pytest.mark.parametrize("name", ["v.gif", "v.mp4"])
def test_a_video_into_a_fifo_nobody_reads_is_an_error_not_a_wait(tmp_path: Path, name: str) -> None:
    if name.endswith(".mp4"):
        pytest.importorskip("imageio_ffmpeg")
    os.mkfifo(tmp_path / name)
    r = _rbt("run", CASE1, "--max-ticks", "2", "--video", name, cwd=tmp_path)
    assert r.returncode == 1, r.stderr
    assert r.stderr.splitlines()[0] == f"error: {name}: cannot write the video: is a FIFO that nobody reads"
    assert os.listdir(tmp_path) == [name]


@pytest.mark.sim
def test_an_mp4_into_a_fifo_someone_reads_is_a_playable_stream(tmp_path: Path) -> None:
    pytest.importorskip("imageio_ffmpeg")
    fifo = tmp_path / "v.mp4"
    os.mkfifo(fifo)
    reader = subprocess.Popen(["cat", str(fifo)], stdout=subprocess.PIPE)
    try:
        r = _rbt("run", CASE1, "--max-ticks", "3", "--video", str(fifo))
        out, _ = reader.communicate(timeout=60)
    finally:
        reader.kill()
    assert r.returncode == 1, r.stderr  # the tick budget: the goal is not reached in 3 ticks
    assert "video" not in r.stderr
    assert out[4:8] == b"ftyp" and len(out) > 1000  # a fragmented MP4: no seeking back into a pipe


@pytest.mark.sim
def test_a_snapshot_whose_name_is_a_fifo_nobody_reads_is_an_error_not_a_wait(tmp_path: Path) -> None:
    (tmp_path / "shots").mkdir()
    os.mkfifo(tmp_path / "shots" / "initial.png")
    r = _rbt("run", CASE1, "--max-ticks", "2", "--snapshots", "shots", cwd=tmp_path)
    assert r.returncode == 1, r.stderr
    assert r.stderr.splitlines()[0] == "error: shots/initial.png: is a FIFO that nobody reads"


# -- an output that cannot carry every character ------------------------------------------------------------


def test_an_ascii_output_gets_ascii_text_and_json_that_is_still_equal(tmp_path: Path) -> None:
    """PYTHONIOENCODING=ascii (or a C locale): rbt's glyphs become ASCII of their width, a JSON document
    JSON's own escapes (valid, and equal to the UTF-8 one), never an error after a run that succeeded."""
    scenario = tmp_path / "tâche.json"  # its path is in the summary: a character ASCII has not
    doc = json.loads(Path(CASE1).read_text(encoding="utf-8"))
    scenario.write_text(json.dumps({**doc, "ltm": "rbt:shipped"}), encoding="utf-8")
    ascii_env = {**os.environ, "PYTHONIOENCODING": "ascii"}
    r = subprocess.run(
        [sys.executable, "-m", "rbt_cli", "run", str(scenario), "-m", "instant"],
        capture_output=True, env=ascii_env, timeout=120, cwd=ROOT,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    text = r.stdout.decode("ascii")  # nothing else was written
    assert "| b_box  | [0.400, -0.380, 0.035] | + b_box placed  |" in text  # ✓ as +, the columns kept
    assert r.stderr == b""
    docs = []
    for env in (ascii_env, {**os.environ, "PYTHONIOENCODING": "utf-8"}):
        r = subprocess.run(
            [sys.executable, "-m", "rbt_cli", "run", str(scenario), "-m", "instant", "-f", "json"],
            capture_output=True, env=env, timeout=120, cwd=ROOT,
        )  # fmt: skip
        assert r.returncode == 0, r.stderr
        docs.append(json.loads(r.stdout))
    assert docs[0]["scenario"] == str(scenario) == docs[1]["scenario"]
    timing = ("tick_time_ms", "tick_ms", "instantiation_ms")
    assert {k: v for k, v in docs[0].items() if k not in timing} == {
        k: v for k, v in docs[1].items() if k not in timing
    }
    r = subprocess.run(
        [sys.executable, "-m", "rbt_cli", "schema", "scenario"],
        capture_output=True,
        env=ascii_env,
        timeout=60,
    )
    assert r.returncode == 0 and json.loads(r.stdout.decode("ascii"))
