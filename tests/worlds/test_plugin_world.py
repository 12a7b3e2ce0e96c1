"""The world seam, proved: a world defined entirely in a plugin (tests/plugins/rail_world.py) runs a
scenario through ``rbt run --mode rail``, with its own skills, conditions and settings."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from rbt_cli.cli import app

ROOT = Path(__file__).resolve().parents[2]
PLUGIN = ROOT / "tests" / "plugins" / "rail_world.py"
runner = CliRunner()


@pytest.fixture
def scenario(rail_scenario: Path) -> Path:
    """An LTM of the shipped generic RBT plus one template, and a scenario of two tokens (conftest)."""
    return rail_scenario


def test_a_plugin_world_runs_a_scenario_closest_token_first(scenario: Path) -> None:
    result = runner.invoke(
        app, ["run", str(scenario), "--mode", "rail", "--plugin", str(PLUGIN), "-f", "json"]
    )
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert doc["outcome"] == "goal" and doc["mode"] == "rail"
    assert doc["order"] == ["near", "far"]  # the carriage starts at 0: 'near' is closer
    # near: 2 ticks of pushing (0.2 m at 0.1 m/tick); far: the carriage is at 0 then, 0.3 m to push
    assert [(s["name"], s["loads"]) for s in doc["subtasks"]] == [("home far", 1), ("home near", 1)]
    assert doc["nodes"] == {"min": 15, "max": 15}  # 12 static + Fallback(home, slide) = 3
    assert "boxes" not in doc  # the rail world keeps no time breakdown: no simulator fields


def test_the_plugin_world_checks_its_own_settings(scenario: Path) -> None:
    doc = json.loads(scenario.read_text())
    doc["world"]["rail_speed"] = 2
    doc["world"]["rail_sped"] = 1
    scenario.write_text(json.dumps(doc))
    result = runner.invoke(app, ["validate", str(scenario), "--mode", "rail", "--plugin", str(PLUGIN)])
    assert result.exit_code == 1, result.output
    assert (
        result.stdout.splitlines()[0]
        == f"{scenario}: world: unknown field 'rail_sped' (did you mean 'rail_speed'?)"
    )
    del doc["world"]["rail_sped"]
    scenario.write_text(json.dumps(doc))
    result = runner.invoke(app, ["validate", str(scenario), "--mode", "rail", "--plugin", str(PLUGIN)])
    assert result.exit_code == 1, result.output
    assert (
        result.stdout.splitlines()[0]
        == f"{scenario}: world.rail_speed: must be in (0, 0.5] m per tick, got 2"
    )


def test_the_plugin_worlds_skills_are_its_own(scenario: Path) -> None:
    # the rail world has no 'pick': a template asking for it is an error at load time, naming the mode
    ltm = scenario.parent / "ltm"
    (ltm / "rail.json").write_text((ltm / "rail.json").read_text().replace("slide {tok}", "pick {tok}"))
    result = runner.invoke(app, ["run", str(scenario), "--mode", "rail", "--plugin", str(PLUGIN)])
    assert result.exit_code == 1, result.output
    assert result.stderr.splitlines()[0].endswith("children[0]: unknown action 'pick far' in mode 'rail'")


def test_without_the_plugin_the_mode_is_unknown(scenario: Path) -> None:
    result = runner.invoke(app, ["run", str(scenario), "--mode", "rail"])
    assert result.exit_code == 2, result.output
    assert result.stderr.strip() == "error: --mode: unknown world 'rail' (known: instant, mujoco, sim)"


def test_the_registry_remembers_who_provided_each_world() -> None:
    from rbt_cli.builtin import make_registry

    registry = make_registry([str(PLUGIN)], entry_points=False)
    assert {k: v.provider for k, v in registry.worlds.items()} == {
        "sim": "built-in",
        "instant": "built-in",
        "mujoco": "built-in",
        "rail": str(PLUGIN),
    }
    assert {e.pattern: e.provider for e in registry.entries("action")}["handle priority"] == "built-in"


FORGETFUL = f"""
import importlib.util
from dataclasses import replace
from rbt_cli.plugin import Observation
spec = importlib.util.spec_from_file_location("rail_world_base", {str(PLUGIN)!r})
rail = importlib.util.module_from_spec(spec); spec.loader.exec_module(rail)

class Forgetful(rail.RailWorld):
    def sense(self):  # 'far home' is in the vocabulary, but never sensed
        o = super().sense()
        conditions = {{k: v for k, v in o.conditions.items() if k != "far home"}}
        return replace(o, conditions=conditions)

def register(registry):
    registry.world(replace(rail.KIND, open=Forgetful))
"""


def test_a_condition_the_vocabulary_promises_and_sense_never_reports_is_the_world_s_fault(
    scenario: Path, tmp_path: Path
) -> None:
    (tmp_path / "forgetful.py").write_text(FORGETFUL)
    result = runner.invoke(
        app, ["run", str(scenario), "-m", "rail", "--plugin", str(tmp_path / "forgetful.py"), "-f", "json"]
    )
    assert result.exit_code == 1, result.output
    doc = json.loads(result.stdout)
    assert doc["outcome"] == "failed" and doc["reason"] == "plugin"  # not "no progress" of a subtask
    assert doc["message"] == (
        f"plugin '{tmp_path / 'forgetful.py'}' failed in sense() at tick 1: its vocabulary promises "
        "'far home', but sense() did not report it"
    )
