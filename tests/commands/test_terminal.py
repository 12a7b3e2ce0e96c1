"""`rbt run` in a real pseudo-terminal: event lines and the progress spinner never share a line.

The command runs under :mod:`pty` (stdout and stderr on one terminal, as in an interactive shell); its
raw bytes are replayed on a small screen model that does what a terminal does with them (carriage
return, newline, erase-line, cursor-up; colours and other control sequences ignored). On the final
screen every event line must start at column 0, whole, with no spinner text before it, and the event
lines must be exactly those of the same run piped (no TTY).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
RBT = Path(sys.executable).with_name("rbt")

pytestmark = pytest.mark.skipif(sys.platform == "win32" or not RBT.exists(), reason="needs a POSIX pty")

SPINNER = set("⠋⠙⠹⠸⠼⠴⠦⠧⠇⠏")
EVENT = re.compile(r"^tick +\d+  t= *\d+\.\d\ds  (RUNNING|SUCCESS|FAILURE|INVALID) \S")
CSI = re.compile(r"\x1b\[([0-9;?]*)([A-Za-z])")


def run_in_pty(args: list[str], env: dict[str, str], timeout: float = 120.0) -> bytes:
    """The raw bytes a terminal receives from ``rbt ARGS`` (stdout and stderr on one pty)."""
    import pty
    import select
    import time

    pid, fd = pty.fork()
    if pid == 0:  # the child: the command, on the pty
        try:
            os.chdir(ROOT)
            os.execve(str(RBT), [str(RBT), *args], env)
        finally:
            os._exit(127)
    out = bytearray()
    deadline = time.monotonic() + timeout
    try:
        while time.monotonic() < deadline:
            ready, _, _ = select.select([fd], [], [], 1.0)
            if not ready:
                continue
            try:
                chunk = os.read(fd, 65536)
            except OSError:  # EIO: the child closed the pty
                break
            if not chunk:
                break
            out += chunk
    finally:
        os.close(fd)
        _, status = os.waitpid(pid, 0)
    assert os.WIFEXITED(status), f"rbt did not exit: {status}"
    return bytes(out)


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
    assert any(line.startswith("tick   109") for line in events)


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
