"""``rbt plugins``: every world, pattern, stimulus and priority function, with its provider."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from rbt_cli.cli import app

ROOT = Path(__file__).resolve().parents[2]
RAIL = ROOT / "tests" / "plugins" / "rail_world.py"
runner = CliRunner()


def test_plugins_json_lists_everything_with_its_provider() -> None:
    result = runner.invoke(app, ["plugins", "--plugin", str(RAIL), "--format", "json"])
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert doc["format_version"] == 1 and doc["plugins"] == [str(RAIL)]
    assert [(w["name"], w["provider"], w["settings"]) for w in doc["worlds"]] == [
        ("sim", "built-in", ["physics_hz", "skill_timeout_s"]),
        ("instant", "built-in", []),
        ("mujoco", "built-in", ["physics_hz", "skill_timeout_s"]),
        ("rail", str(RAIL), ["rail_speed"]),
    ]
    by_pattern = {(p["kind"], p["pattern"]): p for p in doc["patterns"]}
    assert by_pattern[("action", "pick {a}")] | {"description": ""} == {
        "kind": "action", "pattern": "pick {a}", "params": ["a"], "provider": "built-in",
        "origin": "skill", "worlds": ["sim", "instant", "mujoco"], "description": "",
    }  # fmt: skip
    assert by_pattern[("action", "slide {tok}")]["provider"] == str(RAIL)
    assert by_pattern[("condition", "{tok} home")]["worlds"] == ["rail"]
    assert by_pattern[("condition", "d({a}) <= d({b})")]["params"] == ["a", "b"]
    assert by_pattern[("value", "distance {a}")]["worlds"] == ["sim", "instant", "mujoco"]
    assert {s["name"] for s in doc["stimuli"]} == {"gripper_distance", "goal_distance", "none", "value"}
    assert doc["priority_functions"] == [{"name": "eps", "provider": "built-in"}]


def test_plugins_text_shows_tables() -> None:
    result = runner.invoke(app, ["plugins"])
    assert result.exit_code == 0, result.output
    for title in ("Worlds (--mode)", "Actions: A(...)", "Conditions", "Sensed values", "Priority functions"):
        assert title in result.stdout
    assert "skill of sim, instant" in result.stdout
