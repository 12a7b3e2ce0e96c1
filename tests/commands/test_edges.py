"""The system's refusals are said plainly, never as "a bug in rbt": a name too long, a full disk, a
closed stdout, a FIFO where a folder should be; and a bench that measures nothing does not succeed."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CASE1 = str(ROOT / "scenarios/case1.json")


def _rbt(*args: str, **kw: object) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "rbt_cli", *args], capture_output=True, text=True, cwd=ROOT, timeout=120, **kw
    )  # type: ignore[call-overload, no-any-return]


def test_a_name_too_long_for_the_system_is_an_error_not_a_bug() -> None:
    name = "a" * 300
    r = _rbt("validate", name)
    assert r.returncode == 1 and "internal error" not in r.stderr
    assert r.stderr.startswith("error: aaaa") and r.stderr.strip().endswith("aaaa: File name too long")
    assert len(r.stderr.strip()) < 300


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="no /dev/full")
def test_a_full_disk_on_stdout_is_said() -> None:
    with open("/dev/full", "w") as full:
        r = subprocess.run(
            [sys.executable, "-m", "rbt_cli", "run", CASE1, "-m", "instant"],
            stdout=full, stderr=subprocess.PIPE, text=True, cwd=ROOT, timeout=120,
        )  # fmt: skip
    assert r.returncode == 1
    assert r.stderr.strip() == "error: cannot write the output: No space left on device"


def test_a_closed_stdout_does_not_stop_the_run() -> None:
    r = subprocess.run(
        f"{sys.executable} -m rbt_cli run {CASE1} -m instant >&-", shell=True, capture_output=True, text=True,
        cwd=ROOT, timeout=120,
    )  # fmt: skip
    assert r.returncode == 0 and "internal error" not in r.stderr


def test_a_fifo_is_named_for_what_it_is(tmp_path: Path) -> None:
    fifo = tmp_path / "ff"
    os.mkfifo(fifo)
    r = _rbt("validate", str(fifo))
    assert r.returncode == 1
    assert r.stdout.splitlines()[0] == (
        f"{fifo}: is a FIFO, not a folder: an LTM is a folder of *.json files (or one .sqlite file)"
    )


def test_a_bench_that_measures_nothing_fails() -> None:
    r = _rbt("bench", "case1", "--boxes", "100000")
    assert r.returncode == 1
    assert "Not run:" in r.stdout and "RBT case 1, 100000 boxes" in r.stdout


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
