"""The system's refusals are said plainly, never as "a bug in rbt": a name too long, a full disk, a
closed stdout, a FIFO where a folder should be; and a bench that measures nothing does not succeed."""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[2]
CASE1 = str(ROOT / "scenarios/case1.json")


def _rbt(*args: str, **kw: object) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "rbt_cli", *args], capture_output=True, text=True, cwd=ROOT, timeout=120, **kw
    )  # type: ignore[call-overload, no-any-return]


@pytest.mark.slow
def test_a_name_too_long_for_the_system_is_an_error_not_a_bug() -> None:
    name = "a" * 300
    r = _rbt("validate", name)
    assert r.returncode == 1 and "internal error" not in r.stderr
    assert r.stderr.startswith("error: aaaa") and r.stderr.strip().endswith("aaaa: File name too long")
    assert len(r.stderr.strip()) < 300


@pytest.mark.slow
@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="no /dev/full")
def test_a_full_disk_on_stdout_is_said() -> None:
    with open("/dev/full", "w") as full:
        r = subprocess.run(
            [sys.executable, "-m", "rbt_cli", "run", CASE1, "-m", "instant"],
            stdout=full, stderr=subprocess.PIPE, text=True, cwd=ROOT, timeout=120,
        )  # fmt: skip
    assert r.returncode == 1
    assert r.stderr.strip() == "error: cannot write the output: No space left on device"


@pytest.mark.slow
@pytest.mark.parametrize("args", ["run {case1} -m instant", "--version", "scenarios"])
def test_a_closed_stdout_is_an_error_not_a_silent_success(args: str) -> None:
    r = subprocess.run(
        f"{sys.executable} -m rbt_cli {args.format(case1=CASE1)} >&-", shell=True, capture_output=True,
        text=True, cwd=ROOT, timeout=120,
    )  # fmt: skip
    assert r.returncode == 1
    assert (
        r.stderr == "error: stdout is closed: the output would be lost (redirect it: > FILE or > /dev/null)\n"
    )


@pytest.mark.slow
def test_a_fifo_is_named_for_what_it_is(tmp_path: Path) -> None:
    fifo = tmp_path / "ff"
    os.mkfifo(fifo)
    r = _rbt("validate", str(fifo))
    assert r.returncode == 1
    assert r.stdout.splitlines()[0] == (
        f"{fifo}: is a FIFO, not a folder: an LTM is a folder of *.json files (or one .sqlite file)"
    )


@pytest.mark.slow
def test_a_bench_that_measures_nothing_fails() -> None:
    r = _rbt("bench", "case1", "--boxes", "100000")
    assert r.returncode == 1
    assert "Not run:" in r.stdout and "RBT case 1, 100000 boxes" in r.stdout


@pytest.mark.slow
def test_no_output_option_writes_over_an_input(tmp_path: Path) -> None:
    import shutil

    ltm = tmp_path / "ltm"
    shutil.copytree(ROOT / "ltm", ltm)
    before = {p.name: p.read_bytes() for p in ltm.iterdir()}
    trace = tmp_path / "t.jsonl"
    assert _rbt("run", CASE1, "-m", "instant", "--trace", str(trace)).returncode == 0
    cases = {
        ("show", "rbt_root", "--ltm", str(ltm), "-f", "json", "-o", str(ltm / "rbt.json")): (
            f"{ltm / 'rbt.json'}: --output would overwrite a file of the LTM folder {ltm}, an input"
        ),
        ("show", "rbt_root", "--ltm", str(ltm), "-o", str(ltm / "tree.json")): (
            f"{ltm / 'tree.json'}: --output would add a file to the LTM folder {ltm}, an input"
        ),
    }
    for args, said in cases.items():
        r = _rbt(*args)
        assert r.returncode == 2, r.stderr
        assert r.stderr.splitlines() == [f"error: {said}; nothing was written", "hint: choose another file"]
    assert {p.name: p.read_bytes() for p in ltm.iterdir()} == before
    assert trace.read_text().startswith('{"record":"header"')


@pytest.mark.slow
@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="no /dev/full")
@pytest.mark.parametrize("args", [["--version"], ["--help"], ["run", "--help"]])
def test_typer_s_own_output_on_a_full_disk_is_said_not_a_traceback(args: list[str]) -> None:
    with open("/dev/full", "w") as full:
        r = subprocess.run(
            [sys.executable, "-m", "rbt_cli", *args],
            stdout=full,
            stderr=subprocess.PIPE,
            text=True,
            timeout=60,
        )
    assert r.returncode == 1
    assert r.stderr == "error: cannot write the output: No space left on device\n"


def test_help_into_a_pipe_that_closes_is_141_quietly() -> None:
    r = subprocess.run(
        f"{sys.executable} -m rbt_cli --help | head -c 1 > /dev/null; exit ${{PIPESTATUS[0]}}",
        shell=True, executable="/bin/bash", capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert r.returncode == 141 and r.stderr == ""


@pytest.mark.serial
def test_ctrl_c_while_the_cli_is_still_starting_is_130_without_a_traceback(default_signals: Any) -> None:
    import signal
    import time

    p = subprocess.Popen(
        [sys.executable, "-m", "rbt_cli", "run", CASE1],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=default_signals,
    )  # fmt: skip
    time.sleep(0.15)  # while the CLI imports (about 0.3 s); later moments: test_terminal.py
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130 and "Traceback" not in err


def test_ctrl_c_while_importing_the_cli_is_said_and_130(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import types

    from rbt_cli import entry

    slow = types.ModuleType("rbt_cli.cli")

    def interrupted() -> None:
        raise KeyboardInterrupt  # as a Ctrl-C landing while typer and the commands are imported

    slow.main = interrupted  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "rbt_cli.cli", slow)
    with _signals_kept(), pytest.raises(SystemExit) as e:
        entry.main()
    assert e.value.code == 130 and capsys.readouterr().err == "interrupted\n"


@contextlib.contextmanager
def _signals_kept() -> Iterator[None]:
    """entry.main takes the stop signals for the process's life: the test process gets its own back."""
    import signal

    kept = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    try:
        yield
    finally:
        for sig, handler in kept.items():
            signal.signal(sig, handler)


#: a CLI whose command is interrupted where CPython 3.11 notes it for the exit (code run by ``exec`` of
#: a string: dataclasses and namedtuples are made so), then ends as rbt does, with 130
_NOTED_INTERRUPT = """
import sys, types
from rbt_cli import entry

def main():
    try:
        exec("raise KeyboardInterrupt")
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        raise SystemExit(130) from None

cli = types.ModuleType("rbt_cli.cli")
cli.main = main
sys.modules["rbt_cli.cli"] = cli
entry.main()
"""


def test_an_interrupt_handled_inside_exec_made_code_still_exits_130_not_by_sigint(tmp_path: Path) -> None:
    (tmp_path / "noted.py").write_text(_NOTED_INTERRUPT, encoding="utf-8")
    # run as python -m rbt_cli is: a module (CPython checks its note when a module run so ends)
    r = subprocess.run(
        [sys.executable, "-m", "noted"], capture_output=True, text=True, timeout=60, cwd=tmp_path
    )
    assert (r.returncode, r.stderr) == (130, "interrupted\n")  # not -2: killed by SIGINT at exit


@pytest.mark.slow
def test_outputs_that_cannot_be_written_are_refused_before_the_run_and_leave_nothing(tmp_path: Path) -> None:
    cases = {
        ("--snapshots", "snaps/deep"): (
            "error: --snapshots: the instant world draws no pictures; nothing would be written"
        ),
        (
            "--video",
            "films/v.gif",
        ): "error: --video: the instant world draws no pictures; nothing would be written",
        ("--trace", "t.jsonl", "--snapshots", "t.jsonl"): (
            "error: --trace and --snapshots are the same path 't.jsonl': give each its own"
        ),
    }
    for args, said in cases.items():
        r = subprocess.run(
            [sys.executable, "-m", "rbt_cli", "run", CASE1, "-m", "instant", *args],
            capture_output=True, text=True, cwd=tmp_path, timeout=120,
        )  # fmt: skip
        assert r.returncode == 2, r.stderr
        assert r.stderr.splitlines()[0] == said
        assert os.listdir(tmp_path) == []  # no folder made for a refused run, no trace begun


@pytest.mark.slow
def test_a_snapshots_folder_that_is_a_file_is_said_so(tmp_path: Path) -> None:
    (tmp_path / "taken").write_text("mine")
    r = _rbt("run", CASE1, "--snapshots", str(tmp_path / "taken"))
    assert r.returncode == 2
    assert r.stderr.strip() == (
        f"error: --snapshots: '{tmp_path / 'taken'}' is a file, not a folder: give a folder (or a new name)"
    )
    assert (tmp_path / "taken").read_text() == "mine"


@pytest.mark.serial
@pytest.mark.slow
@pytest.mark.parametrize(
    ("sig", "code", "said"), [("SIGTERM", 143, "by SIGTERM"), ("SIGHUP", 129, "by SIGHUP")]
)
def test_sigterm_outside_a_run_s_ticks_ends_the_command_as_ctrl_c_does(
    tmp_path: Path, default_signals: Any, sig: str, code: int, said: str
) -> None:
    """A bench between its timed runs (or any command while it loads) is not killed silently."""
    import signal
    import time

    p = subprocess.Popen(
        [sys.executable, "-m", "rbt_cli", "bench", "case1", "--repeat", "50", "--boxes", "3", "4", "5"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=default_signals, cwd=tmp_path,
    )  # fmt: skip
    time.sleep(1.5)  # wherever it lands (loading, a timed run, between runs), the answer is the same
    p.send_signal(getattr(signal, sig))
    _, err = p.communicate(timeout=120)
    assert p.returncode == code, err
    assert err.strip().splitlines()[-1] in (
        f"interrupted {said}",
        f"error: interrupted {said}: the bench stopped, no table",
    )


@pytest.mark.slow
def test_inputs_that_are_fifos_and_outputs_that_are_folders_are_refused_at_once(tmp_path: Path) -> None:
    fifo = tmp_path / "ff"
    os.mkfifo(fifo)
    (tmp_path / "p.png").mkdir()
    (tmp_path / "d.gif").mkdir()
    cases = {  # each would have waited forever on the FIFO, or failed only after all the work
        ("report", "ff", "-o", "x.html"): "error: ff: is a FIFO, not a trace file; refused unread",
        (
            "show",
            "--trace",
            "ff",
            "--tick",
            "1",
            "-f",
            "dot",
        ): "error: ff: is a FIFO, not a trace file; refused unread",
        ("sweep", CASE1, "-m", "instant", "--seeds", "1", "--out", "ff", "--resume"): (
            "error: ff: is a FIFO, not a results file: choose another --out FILE.sqlite"
        ),
        ("sweep", CASE1, "-m", "instant", "--seeds", "1", "--out", "s.sqlite", "--plot", "p.png"): (
            "error: --plot: 'p.png' is a folder, not a file"
        ),
        (
            "run",
            CASE1,
            "--max-ticks",
            "3",
            "--video",
            "d.gif",
        ): "error: --video: 'd.gif' is a folder, not a file",
    }
    for args, said in cases.items():
        r = subprocess.run(
            [sys.executable, "-m", "rbt_cli", *args], capture_output=True, text=True, cwd=tmp_path, timeout=60
        )
        assert r.returncode in (1, 2), (args, r.stderr)
        assert r.stderr.strip().splitlines()[0] == said
    assert sorted(os.listdir(tmp_path)) == ["d.gif", "ff", "p.png"]  # no results file begun


@pytest.mark.slow
def test_a_report_is_never_written_over_the_run_s_scenario_or_ltm(tmp_path: Path) -> None:
    import shutil

    shutil.copytree(ROOT / "ltm", tmp_path / "ltm")
    doc = (ROOT / "scenarios/case1.json").read_text().replace('"../ltm"', '"ltm"')
    (tmp_path / "s.json").write_text(doc)
    assert (
        _rbt(
            "run", str(tmp_path / "s.json"), "-m", "instant", "--trace", str(tmp_path / "t.jsonl")
        ).returncode
        == 0
    )
    before = {p: p.read_bytes() for p in [tmp_path / "s.json", *sorted((tmp_path / "ltm").iterdir())]}
    for target in ("s.json", "ltm/rbt.json"):
        r = _rbt("report", str(tmp_path / "t.jsonl"), "-o", str(tmp_path / target))
        assert r.returncode == 2 and "choose another -o FILE.html" in r.stderr, r.stderr
    assert {p: p.read_bytes() for p in before} == before
