"""`rbt run` in a real pseudo-terminal: event lines and the progress spinner never share a line.

The command runs under :mod:`pty` (stdout and stderr on one terminal, as in an interactive shell); its
raw bytes are replayed on a small screen model that does what a terminal does with them (carriage
return, newline, erase-line, cursor-up; colours and other control sequences ignored). On the final
screen every event line must start at column 0, whole, with no spinner text before it, and the event
lines must be exactly those of the same run piped (no TTY).
"""

from __future__ import annotations

import contextlib
import itertools
import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[2]
RBT = Path(sys.executable).with_name("rbt")

pytestmark = pytest.mark.skipif(sys.platform == "win32" or not RBT.exists(), reason="needs a POSIX pty")

SPINNER = set("⠋⠙⠹⠸⠼⠴⠦⠧⠇⠏")
EVENT = re.compile(r"^tick +\d+  t= *\d+\.\d\ds  (RUNNING|SUCCESS|FAILURE|INVALID) \S")
CSI = re.compile(r"\x1b\[([0-9;?]*)([A-Za-z])")


def _read_some(fd: int, wait_s: float) -> bytes | None:
    """What the pty has for us within ``wait_s`` seconds (b"" for nothing yet), or None once the child
    has closed it."""
    import select

    if not select.select([fd], [], [], wait_s)[0]:
        return b""
    try:
        return os.read(fd, 65536) or None
    except OSError:  # EIO: the child closed the pty
        return None


def run_in_pty(args: list[str], env: dict[str, str], timeout: float = 120.0, cwd: Path = ROOT) -> bytes:
    """The raw bytes a terminal receives from ``rbt ARGS`` run in ``cwd`` (stdout and stderr on one
    pty)."""
    import pty
    import time

    pid, fd = pty.fork()
    if pid == 0:  # the child: the command, on the pty
        try:
            os.chdir(cwd)
            os.execve(str(RBT), [str(RBT), *args], env)
        finally:
            os._exit(127)
    out = bytearray()
    deadline = time.monotonic() + timeout
    try:
        while time.monotonic() < deadline:
            chunk = _read_some(fd, 1.0)
            if chunk is None:
                break
            out += chunk
    finally:
        os.close(fd)
        _, status = os.waitpid(pid, 0)
    assert os.WIFEXITED(status), f"rbt did not exit: {status}"
    return bytes(out)


def ctrl_c_in_pty(
    args: list[str], env: dict[str, str], cwd: Path, ready: Callable[[], bool], *, again_s: float = 0.0
) -> tuple[int, str, set[int]]:
    """Type Ctrl-C on the terminal of ``rbt ARGS`` once ``ready()`` holds (the terminal sends SIGINT to
    its whole foreground process group: rbt and its workers); with ``again_s``, again every
    ``again_s`` seconds while it runs, as an impatient user does (at most 3 more). Returns the exit
    status (-N: killed by signal N), the screen's text and every child process seen."""
    import pty
    import time

    psutil = pytest.importorskip("psutil")
    pid, fd = pty.fork()
    if pid == 0:
        try:
            os.chdir(cwd)
            for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
                signal.signal(sig, signal.SIG_DFL)
            os.execve(str(RBT), [str(RBT), *args], env)
        finally:
            os._exit(127)
    out, seen, presses, last = bytearray(), set(), 0, 0.0
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline:
            with contextlib.suppress(psutil.Error):
                seen.update(c.pid for c in psutil.Process(pid).children(recursive=True))
            now = time.monotonic()
            if (presses == 0 and ready()) or (presses and again_s and presses < 4 and now - last >= again_s):
                os.write(fd, b"\x03")
                presses, last = presses + 1, now
            chunk = _read_some(fd, 0.05)
            if chunk is None:
                break
            out += chunk
    finally:
        os.close(fd)
        _, status = os.waitpid(pid, 0)
    code = os.WEXITSTATUS(status) if os.WIFEXITED(status) else -os.WTERMSIG(status)
    return code, "\n".join(screen(bytes(out))), seen


def gone(pids: set[int], within_s: float = 5.0) -> set[int]:
    """The processes of ``pids`` still alive after ``within_s`` seconds (killed ones may take a moment)."""
    import time

    psutil = pytest.importorskip("psutil")
    end = time.monotonic() + within_s
    while time.monotonic() < end and any(_alive(psutil, p) for p in pids):
        time.sleep(0.05)
    return {p for p in pids if _alive(psutil, p)}


def _alive(psutil: Any, pid: int) -> bool:
    try:
        return psutil.Process(pid).status() != psutil.STATUS_ZOMBIE
    except psutil.Error:
        return False


def screen(raw: bytes) -> list[str]:
    """The lines left on a terminal after ``raw``: \\r, \\n, ESC[K/2K, ESC[nA handled as a terminal would."""
    text = raw.decode("utf-8", errors="replace")
    lines: list[list[str]] = [[]]
    row = col = 0
    i = 0
    while i < len(text):
        ch = text[i]
        if ch == "\x1b":
            m = CSI.match(text, i)
            if m is None:  # a lone ESC or an OSC/other sequence: skip the ESC
                i += 1
                continue
            arg, op = m.group(1), m.group(2)
            if op == "K":  # erase in line: 2 = all, 0/none = to the end
                if arg == "2":
                    lines[row] = []
                else:
                    del lines[row][col:]
            elif op == "A":
                row = max(0, row - int(arg or 1))
            elif op == "G":
                col = int(arg or 1) - 1
            i = m.end()
            continue
        if ch == "\r":
            col = 0
        elif ch == "\n":
            row += 1
            col = 0
            if row == len(lines):
                lines.append([])
        elif ch >= " ":
            line = lines[row]
            line.extend(" " * (col - len(line)))
            if col < len(line):
                line[col] = ch
            else:
                line.append(ch)
            col += 1
        i += 1
    return ["".join(line).rstrip() for line in lines]


def event_lines(lines: list[str]) -> list[str]:
    return [line for line in lines if "tick " in line and " t=" in line]


def base_env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("NO_COLOR", "FORCE_COLOR", "COLUMNS", "LINES")}
    env.setdefault("TERM", "xterm-256color")
    env.update(extra)
    return env


def piped_events(args: list[str], env: dict[str, str]) -> list[str]:
    done = subprocess.run(
        [str(RBT), *args], cwd=ROOT, env=env, capture_output=True, text=True, timeout=120, check=False
    )
    return [line.rstrip() for line in done.stdout.splitlines() if EVENT.match(line)]


def check_clean(args: list[str], env: dict[str, str]) -> list[str]:
    raw = run_in_pty(args, env)
    shown = screen(raw)
    events = event_lines(shown)
    assert events, f"no event line on the screen:\n{chr(10).join(shown)}"
    for line in events:
        assert EVENT.match(line), f"an event line glued to something, or cut: {line!r}"
        assert not SPINNER & set(line), f"spinner text on an event line: {line!r}"
    for line in shown:  # a spinner line never carries an event, nor is an event cut by one
        if SPINNER & set(line):
            assert "tick " not in line, f"spinner and event on one line: {line!r}"
    assert events == piped_events(args, env), "the terminal shows other event lines than the pipe"
    return events


VARIANTS = {
    "colour": {},
    "no_color": {"NO_COLOR": "1"},
    "dumb": {"TERM": "dumb"},
}


@pytest.mark.slow
@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_instant_run_is_clean_in_a_pty(variant: str) -> None:
    events = check_clean(["run", "scenarios/case1.json", "-m", "instant"], base_env(**VARIANTS[variant]))
    assert len(events) == 4 and "goal reached" in events[-1]


@pytest.mark.sim
@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_sim_run_with_spinner_is_clean_in_a_pty(variant: str) -> None:
    args = ["run", "scenarios/case2.json", "--max-ticks", "200"]
    raw = run_in_pty(args, base_env(**VARIANTS[variant]))
    if variant != "dumb":  # the spinner was really drawn: the test would catch the glue
        assert any(ch in raw.decode("utf-8", errors="replace") for ch in SPINNER)
    events = check_clean(args, base_env(**VARIANTS[variant]))
    assert any(line.startswith("tick   108") for line in events)


def test_screen_model_catches_the_glue() -> None:
    """The bytes of the old bug (spinner left without a newline, then an event line) fail the check."""
    glued = (
        "tick     1  t=   0.00s  RUNNING load sort r_box (19 nodes)\r\n"
        "\x1b[32m⠋\x1b[0m t=   2.5 s  goals 0/3\x1b[2mtick   115  t=   3.80s\x1b[0m  RUNNING r_box placed\r\n"
        "\r\x1b[2K\x1b[32m⠙\x1b[0m t=   6.0 s"
    ).encode()
    lines = screen(glued)
    assert not all(EVENT.match(line) for line in event_lines(lines))
    fixed = (
        "\x1b[32m⠋\x1b[0m t=   2.5 s  goals 0/3\r\x1b[2K\x1b[2mtick   115  t=   3.80s\x1b[0m  RUNNING r_box "
        "placed\r\n\x1b[32m⠋\x1b[0m t=   2.5 s"
    ).encode()
    assert event_lines(screen(fixed)) == ["tick   115  t=   3.80s  RUNNING r_box placed"]


# -- rbt bench fits 80 columns ------------------------------------------------------------------------------


@pytest.mark.parametrize("mode", ["instant", "sim"])
def test_bench_table_fits_80_columns_with_a_legend(mode: str) -> None:
    import io

    from rich.console import Console

    from rbt_cli.bench.results import BenchReport, Row, Stats
    from rbt_cli.commands.bench import render

    rows = []
    for method in ("RBT", "BT"):
        for case in (1, 2):
            row = Row(method, case, 3, mode, nodes_min=19, nodes_max=22, ticks=12345, repeat=5)  # type: ignore[arg-type]
            row.time_ms, row.tick_us = Stats(123.457, 120.1, 130.9), Stats(88.1, 80.0, 90.0)
            if mode == "sim":
                row.success_rate, row.sim_time_s = 1.0, 41.3
                row.seeds = {"success_rate": 0.95, "count": 20, "failures": []}
            rows.append(row)
    console = Console(width=80, record=True, file=io.StringIO())
    render(BenchReport(machine={}, rows=rows), console)
    text = console.export_text()
    assert max(len(line) for line in text.splitlines()) <= 80, text
    assert "120.1–130.9" in text  # the quartiles, whole, on the line under the median
    assert "µs/tick: median cost of one tick" in " ".join(text.split())
    if mode == "sim":
        assert "95%/20" in text and "Goal: share of repeats reaching the goal" in " ".join(text.split())


# -- Ctrl-C in a terminal ------------------------------------------------------------------------------------


def _takes_sigterm(pid: int) -> bool:
    """Whether process ``pid`` has a handler for SIGTERM (its ``SigCgt`` mask): rbt's entry installs one
    first thing; CPython itself installs none (its SIGINT handler is there from the start)."""
    try:
        with open(f"/proc/{pid}/status", encoding="ascii") as f:
            mask = next(line for line in f if line.startswith("SigCgt:")).split()[1]
    except (OSError, StopIteration):
        return False
    return bool(int(mask, 16) >> (signal.SIGTERM - 1) & 1)


@pytest.mark.serial
@pytest.mark.sim
@pytest.mark.parametrize("delay", [0.0, 0.1, 0.3, 0.5, 0.8, 1.1, 1.5, 2.0])
def test_ctrl_c_at_any_moment_of_a_run_in_a_terminal_is_130_without_a_traceback(delay: float) -> None:
    """Whenever the key comes once rbt's entry holds the signals (the CLI importing, the world opening,
    the run): 130, "interrupted", never a traceback nor a process killed by SIGINT (CPython ends so
    after a KeyboardInterrupt passed through code made by exec, as dataclasses are, even once handled).
    The delays count from that moment, not from the start: before it, in CPython's own start and the
    console script's import line, no rbt code has run (a loaded machine stretches that to 0.2 s and
    more)."""
    psutil = pytest.importorskip("psutil")
    held_at: list[float] = []

    def ready() -> bool:
        if not held_at and any(_takes_sigterm(c.pid) for c in psutil.Process().children()):
            held_at.append(time.monotonic())
        return bool(held_at) and time.monotonic() - held_at[0] >= delay

    code, shown, _ = ctrl_c_in_pty(
        # paced to real time (12 s of sim time): every delay lands before the run's own end
        ["run", "scenarios/case1.json", "--speed", "1"], base_env(), ROOT, ready
    )  # fmt: skip
    assert code == 130, shown
    assert "interrupted" in shown and "Traceback" not in shown and "warning" not in shown, shown


@pytest.mark.slow
def test_ctrl_c_in_a_terminal_ends_a_parallel_sweep_and_all_its_workers_at_once(tmp_path: Path) -> None:
    """The terminal's Ctrl-C reaches the workers too; pressed again and again while rbt ends, it never
    leaves a worker running (holding the results file's lock), nor says a warning or a traceback."""
    import fcntl
    import sqlite3

    out = tmp_path / "s.sqlite"
    slow = str(ROOT / "tests" / "plugins" / "slow_plugin.py")
    case2 = str(ROOT / "scenarios" / "case2.json")
    # the results file by a relative name (the pty runs in tmp_path): no word longer than the screen
    args = [case2, "-m", "instant", "--plugin", slow, "--max-ticks", "100", "--out", out.name]

    def two_rows() -> bool:
        if not (out.exists() and out.stat().st_size):  # connecting would make it
            return False
        try:
            with contextlib.closing(sqlite3.connect(f"{out.as_uri()}?mode=ro", uri=True)) as db:
                return bool(db.execute("SELECT COUNT(*) FROM runs").fetchone()[0] >= 2)
        except sqlite3.Error:
            return False

    code, shown, children = ctrl_c_in_pty(
        ["sweep", *args, "--seeds", "40", "--jobs", "2"], base_env(), tmp_path, two_rows, again_s=0.5
    )
    assert code == 130, shown
    assert "Traceback" not in shown and "warning" not in shown, shown
    said = rf"interrupted: \d+ of 40 runs are in {re.escape(out.name)}; --resume finishes it"
    assert re.search(said, " ".join(shown.split())), shown  # wrapped between words at 80 columns
    assert children and gone(children) == set()  # the workers ended with the sweep
    with open(out, "ab") as f:  # nothing holds the results file's lock: --resume may take it
        fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    done = subprocess.run(
        [str(RBT), "sweep", *args, "--seeds", "0:2", "--resume"], cwd=tmp_path, env=base_env(),
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr


# -- --help at 80 columns ------------------------------------------------------------------------------------

COMMANDS = ["", "init", "validate", "schema", "show", "scenarios", "run", "report", "sweep", "bench",
            "plugins", "ltm", "ltm import", "ltm export", "ltm import-btcpp"]  # fmt: skip


@pytest.mark.slow
def test_help_at_80_columns_names_values_and_flows_its_paragraphs() -> None:
    """Every command's --help in an 80-column terminal: values named (N, PATH, text|json), never a
    Python type (<list[str]>, <int range>, <bool>); each paragraph flows as one, not broken where the
    source's lines were (a line ends short only where its paragraph does); no line wider than 80."""
    env = {**base_env(), "COLUMNS": "80", "TERM": "dumb"}
    for command in COMMANDS:
        done = subprocess.run(
            [str(RBT), *command.split(), "--help"], capture_output=True, text=True, env=env, timeout=60
        )
        assert done.returncode == 0, done.stderr
        lines = done.stdout.splitlines()
        assert not re.findall(r"<[a-z][^>]*>", done.stdout.replace("<BehaviorTree>", "")), (
            command,
            done.stdout,
        )
        assert max(len(line) for line in lines) <= 80, command
        prose = [line.strip() if re.match(r" \S", line) else "" for line in lines]  # outside the panels
        for line, after in itertools.pairwise(prose):
            if line and after and not line.startswith("Usage:") and not after.startswith(("rbt ", "-")):
                assert len(line) > 50, f"rbt {command} --help breaks a paragraph: {line!r} / {after!r}"


@pytest.mark.slow
def test_trace_lines_wrap_between_words_under_their_events_at_80_columns() -> None:
    """At 80 columns (the pty's default width) a long event line goes on under its events, broken
    between words; piped, it stays one line. Rejoined, the screen says what the pipe says."""
    args = ["run", "bins", "-m", "instant"]
    env = base_env()
    shown = screen(run_in_pty(args, env))
    piped = piped_events(args, env)
    assert any(len(line) > 80 for line in piped)  # the case: lines wider than the terminal
    rejoined: list[str] = []
    for line in shown:
        assert len(line) <= 80, line
        if rejoined and line.startswith(" " * 32) and line.strip():  # a continuation, under the events
            rejoined[-1] += " " + line.strip()
        elif EVENT.match(line):
            rejoined.append(line)
    assert rejoined == piped


@pytest.mark.slow
def test_a_sweeps_summary_wraps_between_words_on_a_terminal(tmp_path: Path) -> None:
    """Its first line names the scenario's whole path: on an 80-column terminal it goes on, broken
    between words; piped, it is one line. Both say the same words."""
    args = ["sweep", "case1", "-m", "instant", "--seeds", "2"]
    shown = [
        line for line in screen(run_in_pty([*args, "--out", str(tmp_path / "t.sqlite")], base_env())) if line
    ]
    assert all(len(line) <= 80 for line in shown), shown
    piped = subprocess.run(
        [str(RBT), *args, "--out", str(tmp_path / "p.sqlite")],
        capture_output=True, text=True, env=base_env(), timeout=120, check=True,
    ).stdout  # fmt: skip
    assert any(len(line) > 80 for line in piped.splitlines())  # the case
    head = " ".join(shown).split("Per run:")[0].split()  # the measures below are timings: they differ
    assert head == piped.split("Per run:")[0].split()


@pytest.mark.slow
def test_errors_on_a_terminal_wrap_between_words(tmp_path: Path) -> None:
    """rbt init's scenario run without its plugin: long located errors and the hint, broken between
    words at 80 columns; the same words as piped."""
    subprocess.run([str(RBT), "init", "t"], capture_output=True, check=True, timeout=60, cwd=tmp_path)
    args = ["run", "t/scenario.json", "-m", "instant"]  # relative: no word longer than the screen
    shown = [line for line in screen(run_in_pty(args, base_env(), cwd=tmp_path)) if line]
    assert shown[0].startswith("error:") and all(len(line) <= 80 for line in shown), shown
    piped = subprocess.run(
        [str(RBT), *args], capture_output=True, text=True, env=base_env(), timeout=60, cwd=tmp_path
    )
    assert any(len(line) > 80 for line in piped.stderr.splitlines())
    assert " ".join(shown).split() == piped.stderr.split()


@pytest.mark.slow
def test_validate_on_a_terminal_wraps_its_problems_between_words(tmp_path: Path) -> None:
    """rbt validate's problem lines (a position, ``[0.520, 0.160, 0.025]``, among them) at 80 columns:
    broken between words, each continuation starting with a word, never inside one; piped, each
    problem is one line. Both say the same words."""
    import json

    subprocess.run([str(RBT), "init", "t"], capture_output=True, check=True, timeout=60, cwd=tmp_path)
    path = tmp_path / "t" / "scenario.json"
    doc = json.loads(path.read_text(encoding="utf-8"))
    red, blue = doc["world"]["objects"]
    blue["position"] = red["position"]  # one long error quotes where they overlap
    path.write_text(json.dumps(doc), encoding="utf-8")
    args = ["validate", "t/scenario.json"]  # relative: no word longer than the screen
    shown = [line for line in screen(run_in_pty(args, base_env(), cwd=tmp_path)) if line]
    assert all(len(line) <= 80 and not line.startswith(" ") for line in shown), shown
    piped = subprocess.run(
        [str(RBT), *args], capture_output=True, text=True, env=base_env(), timeout=60, cwd=tmp_path
    ).stdout
    assert "at [0.520, 0.160, 0.025]" in piped and any(len(line) > 80 for line in piped.splitlines())
    assert " ".join(shown).split() == piped.split()
