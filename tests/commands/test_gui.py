"""rbt run --gui: pybullet's own window, the same run as headless; a smoke test under Xvfb."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # each starts rbt in another process: seconds (make test-fast leaves them out)

ROOT = Path(__file__).resolve().parents[2]


def _rbt(
    *args: str, env: dict[str, str] | None = None, wrap: list[str] | None = None
) -> subprocess.CompletedProcess[str]:
    cmd = [*(wrap or []), sys.executable, "-m", "rbt_cli", *args]
    return subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, env=env, timeout=300)


@pytest.mark.sim
@pytest.mark.skipif(
    shutil.which("xvfb-run") is None, reason="xvfb-run is not installed (apt-get install xvfb)"
)
def test_the_window_runs_the_same_run_as_headless() -> None:
    scenario = str(ROOT / "scenarios/case1.json")
    headless = _rbt("run", scenario, "-f", "json")
    shown = _rbt("run", scenario, "--gui", "--speed", "0", "-f", "json", wrap=["xvfb-run", "-a"])
    assert headless.returncode == shown.returncode == 0, shown.stderr
    a, b = json.loads(headless.stdout), json.loads(shown.stdout)  # only JSON on stdout, no GL chatter
    for key in ("outcome", "ticks", "order", "preemptions", "objects", "subtasks"):
        assert a[key] == b[key], key


def test_without_a_display_the_window_is_a_clear_error() -> None:
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    result = _rbt("run", str(ROOT / "scenarios/case1.json"), "--gui", env=env)
    assert result.returncode == 1
    assert result.stderr.strip() == (
        "error: --gui needs a display (DISPLAY is not set); without one: xvfb-run rbt run ... --gui"
    )


def test_a_world_without_a_window_says_so() -> None:
    result = _rbt("run", str(ROOT / "scenarios/case1.json"), "--gui", "-m", "instant")
    assert result.returncode == 1
    assert result.stderr.strip() == "error: the instant world has no window (--gui): run it with --mode sim"
