"""A plugin's fault is the plugin's: named (plugin, leaf, tick), the run ends cleanly as failed with
its summary, and nothing a plugin raises (an exception, SystemExit, KeyboardInterrupt, a NaN
priority) turns a failed run into exit 0 or into an internal error of rbt."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from rbt_cli.cli import app

ROOT = Path(__file__).resolve().parents[2]
runner = CliRunner()

LEAF = """
import sys
from py_trees.behaviour import Behaviour
from py_trees.common import Status


class Bad(Behaviour):
    def __init__(self, name):
        super().__init__(name)
        self.ticks = 0

    def update(self):
        self.ticks += 1
        if self.ticks < 3:
            return Status.RUNNING
        {raise_}


def register(registry):
    registry.action("pick {{box}}", lambda ctx, label, box: Bad(label))
"""

PRIORITY = """
def register(registry):
    registry.priority("{name}", lambda theta, lo, hi: {value})
"""


def _scenario(tmp_path: Path, **changes: object) -> Path:
    doc = json.loads((ROOT / "scenarios/case1.json").read_text())
    doc["ltm"] = str(ROOT / "ltm")
    doc.update(changes)
    path = tmp_path / "s.json"
    path.write_text(json.dumps(doc))
    return path


def _run(tmp_path: Path, plugin: str, source: str, **changes: object) -> tuple[int, dict[str, object], str]:
    file = tmp_path / f"{plugin}.py"
    file.write_text(source)
    path = _scenario(tmp_path, **changes)
    result = runner.invoke(app, ["run", str(path), "-m", "instant", "--plugin", str(file), "-f", "json"])
    return result.exit_code, json.loads(result.stdout), result.stderr


@pytest.mark.parametrize(
    ("raise_", "said"),
    [
        ("raise ValueError('gripper on fire')", "ValueError: gripper on fire"),
        ("sys.exit(0)", "SystemExit(0): plugin code must not end the process"),
        ("raise KeyboardInterrupt", "KeyboardInterrupt raised by plugin code"),
    ],
)
def test_a_leaf_that_raises_fails_the_run_as_the_plugins_fault(
    tmp_path: Path, raise_: str, said: str
) -> None:
    code, summary, err = _run(tmp_path, "badleaf", LEAF.format(raise_=raise_))
    assert code == 1 and err == ""
    assert (summary["outcome"], summary["reason"], summary["goal_reached"]) == ("failed", "plugin", False)
    # loaded at tick 1; the plugin's pick runs from tick 2 and raises on its third tick
    assert (
        summary["message"]
        == f"plugin '{tmp_path / 'badleaf.py'}' failed in update() of leaf 'pick b_box' at tick 4: {said}"
    )
    assert summary["ticks"] == 3  # the faulty tick left no record


@pytest.mark.parametrize("value", ["float('nan')", "-0.5", "2.0"])
def test_a_priority_out_of_range_is_the_plugins_fault_not_a_deadlock(tmp_path: Path, value: str) -> None:
    code, summary, _ = _run(
        tmp_path, "badprio", PRIORITY.format(name="odd", value=value), priority={"function": "odd"}
    )
    assert code == 1 and (summary["outcome"], summary["reason"]) == ("failed", "plugin")
    message = str(summary["message"])
    assert message.startswith(
        f"plugin '{tmp_path / 'badprio.py'}' failed at tick 1: the priority function gave "
    )
    assert message.endswith("a priority is a number in [0, 1]")
