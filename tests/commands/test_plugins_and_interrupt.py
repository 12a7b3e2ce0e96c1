"""Plugins add actions; Ctrl-C halts the tree, flushes the trace, prints the summary and exits 130."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from rbt_cli.cli import app

ROOT = Path(__file__).resolve().parents[2]
PLUGINS = ROOT / "tests" / "plugins"


def env() -> dict[str, str]:
    e = dict(os.environ)
    e["PYTHONPATH"] = os.pathsep.join([str(PLUGINS), e.get("PYTHONPATH", "")])
    return e


def test_a_plugin_replaces_an_action(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    monkeypatch.syspath_prepend(str(PLUGINS))
    result = CliRunner().invoke(
        app,
        [
            "run",
            str(ROOT / "scenarios/case1.json"),
            "-m",
            "instant",
            "--plugin",
            "forever_plugin",
            "--max-ticks",
            "50",
            "-f",
            "json",
        ],
    )
    assert result.exit_code == 1, result.output
    doc = json.loads(result.stdout)
    assert doc["outcome"] == "budget" and doc["ticks"] == 50
    assert doc["order"] == ["b_box"]  # pick b_box never finishes


def test_a_missing_plugin_is_a_clear_error() -> None:
    result = CliRunner().invoke(
        app, ["run", str(ROOT / "scenarios/case1.json"), "-m", "instant", "--plugin", "no_such_plugin_xyz"]
    )
    assert result.exit_code == 1
    assert result.stderr.strip() == (
        "error: plugin 'no_such_plugin_xyz' could not be loaded: "
        "ModuleNotFoundError: No module named 'no_such_plugin_xyz'"
    )


@pytest.mark.parametrize(
    ("sig", "code", "said"),
    [(signal.SIGINT, 130, "interrupted at tick "), (signal.SIGTERM, 143, "interrupted by SIGTERM at tick "),
     (signal.SIGHUP, 129, "interrupted by SIGHUP at tick ")],
)  # fmt: skip
def test_a_signal_halts_flushes_and_exits_128_plus_its_number(
    tmp_path: Path, sig: signal.Signals, code: int, said: str, default_signals: Any
) -> None:
    """Ctrl-C, SIGTERM and SIGHUP all end a run at a tick boundary: summary printed, trace whole."""
    trace = tmp_path / "t.jsonl"
    cmd = [
        sys.executable,
        "-m",
        "rbt_cli",
        "run",
        str(ROOT / "scenarios/case1.json"),
        "-m",
        "instant",
        "--plugin",
        "forever_plugin",
        "--max-ticks",
        "100000000",
        "--trace",
        str(trace),
    ]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env(), cwd=ROOT,
        preexec_fn=default_signals,
    )  # fmt: skip
    deadline = time.monotonic() + 60
    while (not trace.exists() or trace.stat().st_size < 10_000) and time.monotonic() < deadline:
        time.sleep(0.05)
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == code, (out, err)
    assert "Traceback" not in out + err
    lines = trace.read_text().splitlines()
    # every record written whole; trace format 2: a header, the ticks, the summary
    assert lines and json.loads(lines[-1])["record"] == "summary"
    assert json.loads(lines[-2])["tick"] == json.loads(lines[-1])["ticks"] == len(lines) - 2
    assert "Subtasks" in out and "Timing" in out
    assert out.strip().splitlines()[-1].startswith(f"interrupted: {said}")


def test_a_reader_that_leaves_is_not_a_failed_task() -> None:
    """`rbt run ... | head -1`: 141 (128 + SIGPIPE), quietly; rich's own answer would be exit 1."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "rbt_cli", "run", str(ROOT / "scenarios/case2.json"), "-m", "instant"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env(), cwd=ROOT,
    )  # fmt: skip
    assert proc.stdout is not None and proc.stderr is not None
    first = proc.stdout.readline()
    proc.stdout.close()
    err = proc.stderr.read()
    proc.stderr.close()
    assert proc.wait(timeout=60) == 141
    assert first.startswith(b"tick     1") and err == b""


def test_a_plugin_adds_a_priority_function_for_validate_and_run(monkeypatch, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    monkeypatch.syspath_prepend(str(PLUGINS))
    doc = json.loads((ROOT / "scenarios/case2.json").read_text())
    doc["ltm"] = str(ROOT / "ltm")
    doc["priority"] = {"function": "step"}
    path = tmp_path / "step.json"
    path.write_text(json.dumps(doc))
    runner = CliRunner()
    result = runner.invoke(app, ["validate", str(path)])
    assert result.exit_code == 1
    assert "priority.function: unknown priority function 'step' (known: eps" in result.stdout
    result = runner.invoke(app, ["validate", str(path), "--plugin", "step_plugin"])
    assert result.exit_code == 0, result.output
    result = runner.invoke(app, ["run", str(path), "-m", "instant", "--plugin", "step_plugin", "-f", "json"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["goal_reached"] is True
