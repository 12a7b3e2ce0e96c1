"""The registry: built-ins, plugins by module or file, API versions, errors in register(), provenance,
and plugins replacing built-ins (the Emphasizer's leaf, a priority function)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from rbt_cli.builtin import builtin_registry, make_registry
from rbt_cli.cli import app
from rbt_cli.errors import RunError
from rbt_cli.host import API_VERSION

ROOT = Path(__file__).resolve().parents[2]
runner = CliRunner()


def plugin(tmp_path: Path, body: str, name: str = "my_plugin.py") -> Path:
    path = tmp_path / name
    path.write_text("from rbt_cli.plugin import *  # noqa: F403\n" + body)
    return path


def test_the_built_ins_are_credited_to_rbt() -> None:
    reg = builtin_registry()
    assert sorted(reg.worlds) == ["instant", "mujoco", "sim"]
    assert {e.provider for kind in ("action", "condition") for e in reg.entries(kind)} == {"built-in"}
    assert reg.priorities["eps"].provider == "built-in"
    assert sorted(reg.stimuli) == ["goal_distance", "gripper_distance", "none", "value"]


def test_a_plugin_by_path_is_credited_with_what_it_registers(tmp_path: Path) -> None:
    path = plugin(tmp_path, "def register(r):\n    r.priority('half', lambda t, lo, hi: 0.5)\n")
    reg = make_registry([str(path)], entry_points=False)
    assert reg.priorities["half"].provider == str(path)
    assert reg.plugins == [str(path)]


def test_a_plugin_for_a_newer_api_is_refused_by_name(tmp_path: Path) -> None:
    path = plugin(tmp_path, f"RBT_PLUGIN_API = {API_VERSION + 1}\ndef register(r):\n    pass\n")
    with pytest.raises(RunError) as e:
        make_registry([str(path)], entry_points=False)
    assert str(e.value) == (
        f"plugin '{path}' needs plugin API {API_VERSION + 1}; this rbt provides API {API_VERSION} "
        f"(upgrade rbt, or use a release of the plugin made for API {API_VERSION})"
    )


def test_an_error_in_register_names_the_plugin(tmp_path: Path) -> None:
    path = plugin(tmp_path, "def register(r):\n    raise KeyError('height')\n")
    result = runner.invoke(
        app, ["run", str(ROOT / "scenarios/case1.json"), "-m", "instant", "--plugin", str(path)]
    )
    assert result.exit_code == 1, result.output
    assert result.stderr.strip() == f"error: plugin '{path}' failed in register(): KeyError: 'height'"
    assert "internal error" not in result.output


def test_a_missing_plugin_file_is_a_clear_error(tmp_path: Path) -> None:
    result = runner.invoke(app, ["validate", str(ROOT / "scenarios/case1.json"), "--plugin", "nowhere/p.py"])
    assert result.exit_code == 1, result.output
    assert result.stderr.strip() == (
        "error: plugin 'nowhere/p.py' could not be loaded: FileNotFoundError: no plugin file 'nowhere/p.py'"
    )


def test_a_plugin_module_in_the_current_folder_is_found(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    plugin(
        tmp_path, "def register(r):\n    r.priority('flat', lambda t, lo, hi: 1.0)\n", name="here_plugin.py"
    )
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "path", [p for p in sys.path if p not in ("", str(tmp_path))])  # restored after
    reg = make_registry(["here_plugin"], entry_points=False)
    assert "flat" in reg.priorities


def test_a_plugin_can_replace_the_emphasizer(tmp_path: Path) -> None:
    # a 'handle priority' that always loads the last declared subtask, whatever the distances
    body = """
class LastFirst(LeanBehaviour):
    def __init__(self, name, ctx):
        super().__init__(name)
        self.ctx = ctx
    def update(self):
        return Status.RUNNING

def register(r):
    r.action("handle priority", lambda ctx, label: LastFirst(label, ctx))
"""
    path = plugin(tmp_path, body)
    args = ["run", str(ROOT / "scenarios/case2.json"), "-m", "instant", "--max-ticks", "5", "-f", "json"]
    result = runner.invoke(app, [*args, "--plugin", str(path)])
    assert result.exit_code == 1, result.output
    doc = json.loads(result.stdout)
    # the replacement never raises 'priority changed': nothing is ever loaded, the budget ends the run
    assert doc["outcome"] == "budget" and doc["order"] == [] and doc["reason"] == "budget"
