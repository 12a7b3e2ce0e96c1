"""Conditions and values a plugin senses: as goals, preconditions, `when`, and the `value` stimulus."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from typer.testing import CliRunner

from rbt_cli.cli import app

ROOT = Path(__file__).resolve().parents[2]
runner = CliRunner()

PLUGIN = """
from rbt_cli.plugin import Registry

def register(registry: Registry) -> None:
    registry.sensed_condition("{obj} stored", lambda obs, obj: obs.objects[obj].position[1] < -0.25)
    registry.sensed_value("reach {obj}", lambda obs, obj: obs.values["distance " + obj] * 2)
    registry.sensed_value("broken {obj}", lambda obs, obj: 1 / 0)
"""


def files(tmp_path: Path, **change: Any) -> tuple[Path, Path]:
    plugin = tmp_path / "sensors.py"
    plugin.write_text(PLUGIN)
    doc = json.loads((ROOT / "scenarios/case2.json").read_text())
    doc["ltm"] = str(ROOT / "ltm")
    for st in doc["subtasks"]:
        st["post"] = [f"{st['bind']['box']} stored"]
        st["stimulus"] = {
            "kind": "value",
            "key": f"reach {st['bind']['box']}",
            "theta_min": 0.1,
            "theta_max": 2.0,
        }
    doc.update(change)
    path = tmp_path / "s.json"
    path.write_text(json.dumps(doc))
    return path, plugin


def run(path: Path, plugin: Path, *extra: str) -> Any:
    return runner.invoke(
        app, ["run", str(path), "-m", "instant", "--plugin", str(plugin), "-f", "json", *extra]
    )


def test_a_plugin_condition_is_a_goal_and_a_plugin_value_drives_priorities(tmp_path: Path) -> None:
    path, plugin = files(tmp_path)
    result = run(path, plugin)
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert doc["outcome"] == "goal" and doc["ticks"] == 7
    # theta = twice the gripper distance: the closest box still wins, as with gripper_distance
    plain = runner.invoke(app, ["run", str(ROOT / "scenarios/case2.json"), "-m", "instant", "-f", "json"])
    assert doc["order"] == json.loads(plain.stdout)["order"]


def test_a_plugin_condition_can_trigger_a_disturbance(tmp_path: Path) -> None:
    knock = [{"when": "g_box stored", "knock": "g_box", "label": "put back"}]
    path, plugin = files(tmp_path, disturbances=knock)
    result = run(path, plugin, "--trace", str(tmp_path / "t.jsonl"))
    assert result.exit_code == 0, result.output
    lines = [json.loads(line) for line in (tmp_path / "t.jsonl").read_text().splitlines()]
    records = [r for r in lines if r["record"] == "tick"]  # trace format 2: header, ticks, summary
    fired = [(r["tick"], e["label"]) for r in records for e in r["events"] if e["kind"] == "disturbance"]
    # g_box is placed during tick 4; tick 5 senses 'g_box stored' (the plugin's condition), the knock fires
    # and sort g_box, still loaded, places it again; its postcondition then holds from tick 6
    assert fired == [(5, "put back")]
    flips = [
        (r["tick"], e["condition"]) for r in records for e in r["events"] if e["kind"] == "postcondition"
    ]
    assert (6, "g_box stored") in flips and json.loads(result.stdout)["outcome"] == "goal"


def test_unknown_sensed_names_are_located_errors(tmp_path: Path) -> None:
    path, plugin = files(tmp_path)
    doc = json.loads(path.read_text())
    doc["subtasks"][0]["post"] = ["b_box stord"]
    doc["subtasks"][1]["stimulus"]["key"] = "reach nobody"
    path.write_text(json.dumps(doc))
    result = runner.invoke(app, ["validate", str(path), "--plugin", str(plugin), "-m", "instant"])
    assert result.exit_code == 1, result.output
    lines = result.stdout.splitlines()
    assert lines[0].startswith(
        f"{path}: node 'sort b_box': subtasks[0].post[0]: 'b_box stord' is not a sensed condition"
    )
    assert lines[1].startswith(
        f"{path}: node 'sort g_box': subtasks[1].stimulus.key: 'reach nobody' is not a sensed value"
    )


def test_a_failing_plugin_sensor_is_named(tmp_path: Path) -> None:
    path, plugin = files(tmp_path)
    doc = json.loads(path.read_text())
    doc["subtasks"][0]["stimulus"]["key"] = "broken b_box"
    path.write_text(json.dumps(doc))
    result = run(path, plugin)
    assert result.exit_code == 1, result.output
    # a plugin's fault ends the run cleanly, as failed, with the summary: not an error of rbt
    assert result.stderr == ""
    summary = json.loads(result.stdout)
    assert (summary["outcome"], summary["reason"]) == ("failed", "plugin")
    assert summary["message"] == (
        f"plugin '{plugin}' failed in a lambda (line 7) sensing 'broken b_box' at tick 1: "
        "ZeroDivisionError: division by zero"
    )
