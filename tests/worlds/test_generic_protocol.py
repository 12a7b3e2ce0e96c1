"""The world protocol is generic: the tree, the runtime, the registry and the scenario layer know no
tabletop (the tabletop is rbt's own domain, plugged in by ``rbt_cli.builtin``). What a label means, where
the tree needs it (an object's presence, a goal's distance), and what a run's summary adds, the world
kind says: a plugin kind's own functions for them are guarded like the rest of its code."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from rbt_cli.cli import app

ROOT = Path(__file__).resolve().parents[2]
RAIL = ROOT / "tests" / "plugins"

PLUGIN = """
import dataclasses, sys
sys.path.insert(0, {rail!r})
import rail_world

def summary(obs):
    return {summary}

def vocabulary(config):
    def goal_value(label, obj):
        {goal_value}
    return dataclasses.replace(rail_world.KIND.vocabulary_for(config), goal_value=goal_value)

def register(registry):
    registry.world(dataclasses.replace(rail_world.KIND, summary=summary, vocabulary=vocabulary))
"""


def _plugin(tmp_path: Path, summary: str, goal_value: str) -> Path:
    path = tmp_path / "rail_plus.py"
    path.write_text(PLUGIN.format(rail=str(RAIL), summary=summary, goal_value=goal_value))
    return path


def _run(scenario: Path, plugin: Path) -> tuple[int, str]:
    result = CliRunner().invoke(
        app, ["run", str(scenario), "--mode", "rail", "--plugin", str(plugin), "-f", "json"]
    )
    return result.exit_code, result.output


@pytest.mark.slow
def test_the_generic_layers_load_nothing_of_the_tabletop_or_the_simulator() -> None:
    code = (
        "import sys, rbt_cli.tree.rbt, rbt_cli.tree.builtins, rbt_cli.runtime.loop, rbt_cli.registry, "
        "rbt_cli.scenario.check, rbt_cli.plugin; "
        "domain = ('rbt_cli.tabletop', 'rbt_cli.sim', 'rbt_cli.builtin'); "
        "print(sorted(m for m in sys.modules if m.startswith(domain)))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_a_plugin_kinds_summary_adds_its_fields_and_no_tabletop_ones(
    rail_scenario: Path, tmp_path: Path
) -> None:
    code, out = _run(rail_scenario, _plugin(tmp_path, '{"tokens": len(obs.objects)}', "return None"))
    assert code == 0, out
    doc = json.loads(out)
    assert doc["tokens"] == 2
    assert "boxes" not in doc and doc["outcome"] == "goal"


def test_a_plugin_kinds_summary_that_is_no_json_object_is_its_fault(
    rail_scenario: Path, tmp_path: Path
) -> None:
    code, out = _run(rail_scenario, _plugin(tmp_path, "{1: 2}", "return None"))
    assert code == 1
    doc = json.loads(out)
    assert (doc["outcome"], doc["reason"]) == ("failed", "plugin")
    assert doc["message"] == (
        f"plugin '{tmp_path / 'rail_plus.py'}' failed in summary() summarizing a run of the world 'rail': "
        "returned {1: 2}, not a JSON object of fields (after the run: goal reached after 8 ticks)"
    )


@pytest.mark.parametrize(
    ("body", "said"),
    [
        ('raise ValueError("no goal here")', "ValueError: no goal here"),
        ("return 3", "returned 3, not a text or None"),
    ],
)
def test_a_plugin_vocabularys_goal_value_is_guarded(
    rail_scenario: Path, tmp_path: Path, body: str, said: str
) -> None:
    plugin = _plugin(tmp_path, "{}", body)
    result = CliRunner().invoke(
        app, ["validate", str(rail_scenario), "--mode", "rail", "--plugin", str(plugin)]
    )
    assert result.exit_code == 1
    assert result.output.splitlines()[:2] == [
        f"{rail_scenario}: node 'home {t}': subtasks[{i}]: plugin '{plugin}' failed in goal_value() naming "
        f"the goal value of the world 'rail': {said}"
        for i, t in enumerate(("far", "near"))
    ]


def test_a_plugin_vocabularys_goal_value_names_what_the_tree_reads(
    rail_scenario: Path, tmp_path: Path
) -> None:
    # 'distance {tok}' is the rail's value: the goal_distance stimulus of a subtask reads it
    doc = json.loads(rail_scenario.read_text())
    for st in doc["subtasks"]:
        st["stimulus"] = {"kind": "goal_distance"}
    rail_scenario.write_text(json.dumps(doc))
    code, out = _run(rail_scenario, _plugin(tmp_path, "{}", 'return f"distance {obj}"'))
    assert code == 0, out
    assert json.loads(out)["order"] == ["near", "far"]


def _validate_rail(scenario: Path) -> tuple[int, list[str]]:
    plugin = RAIL / "rail_world.py"
    result = CliRunner().invoke(app, ["validate", str(scenario), "--mode", "rail", "--plugin", str(plugin)])
    return result.exit_code, result.output.splitlines()


def test_a_plugin_world_inherits_no_tabletop_fields(rail_scenario: Path) -> None:
    doc = json.loads(rail_scenario.read_text())
    doc["world"]["containers"] = [{"name": "bin", "position": [0.4, 0.3], "size": [0.2, 0.2, 0.1]}]
    doc["world"]["gripper_start"] = [0.3, 0.0, 0.45]
    doc["world"]["objects"][0].update(shape="cylinder", color="red")
    doc["world"]["objects"][1]["position"] = [0.5, 0.0]  # a tabletop's "resting on the table"
    rail_scenario.write_text(json.dumps(doc))
    code, lines = _validate_rail(rail_scenario)
    assert code == 1
    s = rail_scenario
    no = "an object of the 'rail' world has no"
    assert lines == [
        f"{s}: world.containers: the 'rail' world has no containers (a tabletop world's field)",
        f"{s}: world.gripper_start: the 'rail' world has no gripper_start (a tabletop world's field)",
        f"{s}: node 'far': world.objects[1].position: must be a finite [x, y, z] (the 'rail' world has no "
        "table to rest it on)",
        f"{s}: node 'near': world.objects[0].color: {no} color (a tabletop field)",
        f"{s}: node 'near': world.objects[0].shape: {no} shape (a tabletop field)",
        f"{s}: 5 errors",
    ]


def test_a_plugin_worlds_objects_are_points_not_tabletop_cubes(rail_scenario: Path) -> None:
    # 1 cm apart: two 5 cm cubes of a tabletop would overlap; a rail's tokens are where they are
    doc = json.loads(rail_scenario.read_text())
    doc["world"]["objects"][1]["position"] = [0.21, 0.0, 0.0]
    rail_scenario.write_text(json.dumps(doc))
    code, lines = _validate_rail(rail_scenario)
    assert code == 0, lines
