"""Checking a scenario for a world kind, and building its RBT without a world."""

from __future__ import annotations

import json
from pathlib import Path

from rbt_cli.builtin import builtin_registry
from rbt_cli.scenario import build_rbt, check_scenario, load_scenario

ROOT = Path(__file__).resolve().parents[2]


def scenario_with(tmp_path: Path, **world: object) -> Path:
    doc = json.loads((ROOT / "scenarios/case1.json").read_text())
    doc["ltm"] = str(ROOT / "ltm")
    doc["world"].update(world)
    path = tmp_path / "s.json"
    path.write_text(json.dumps(doc))
    return path


def test_a_scenarios_rbt_is_built_without_a_world() -> None:
    registry = builtin_registry()
    sc, index = load_scenario(ROOT / "scenarios/case1.json", registry)
    rbt = build_rbt(sc, index, registry)
    assert rbt.reconfigurable and rbt.nodes == 13 and rbt.loaded is None
    assert [(st.name, st.nodes) for st in rbt.subtasks] == [
        ("sort b_box", 7),
        ("sort g_box", 9),
        ("sort r_box", 10),
    ]


def test_the_simulators_settings_are_checked_by_the_simulator_only(tmp_path: Path) -> None:
    path = scenario_with(tmp_path, physics_hz=240, tick_hz=70)
    registry = builtin_registry()
    sim = check_scenario(path, registry, kind="sim")
    assert [(p.path, p.message) for p in sim.errors] == [
        ("world.tick_hz", "physics_hz / tick_hz must be a whole number >= 1, got 3.42857 (240 / 70 Hz)")
    ]
    instant = check_scenario(path, registry, kind="instant")
    assert instant.errors == [] and instant.scenario is not None
    assert instant.scenario.kind == "instant" and instant.scenario.world.settings == {}
    assert sim.scenario is None


def test_a_kinds_settings_reach_its_world_config(tmp_path: Path) -> None:
    path = scenario_with(tmp_path, physics_hz=480, skill_timeout_s=5)
    report = check_scenario(path, builtin_registry(), kind="sim")
    assert report.scenario is not None
    assert dict(report.scenario.world.settings) == {"physics_hz": 480, "skill_timeout_s": 5}


def test_an_unknown_world_field_gets_a_hint_from_every_kinds_settings(tmp_path: Path) -> None:
    path = scenario_with(tmp_path, physic_hz=240)
    report = check_scenario(path, builtin_registry(), kind="instant")
    assert [(p.path, p.message) for p in report.errors] == [
        ("world", "unknown field 'physic_hz' (did you mean 'physics_hz'?)")
    ]


def test_a_layout_that_does_not_fit_is_one_error_not_many(tmp_path: Path) -> None:
    doc = json.loads((ROOT / "scenarios/case2.json").read_text())
    doc["ltm"] = str(ROOT / "ltm")
    doc["world"]["region"] = {"low": [0.4, 0.0], "high": [0.42, 0.02]}  # room for one box, not three
    path = tmp_path / "s.json"
    path.write_text(json.dumps(doc))
    report = check_scenario(path, builtin_registry(), kind="sim")
    assert [(p.path, p.message.split(":")[0]) for p in report.errors] == [
        ("world.region", "cannot place 3 objects in the region")
    ]


def test_a_schema_error_does_not_hide_the_other_problems(tmp_path: Path) -> None:
    doc = json.loads((ROOT / "scenarios/case1.json").read_text())
    doc["ltm"] = str(ROOT / "ltm")
    doc["world"]["tick_hz"] = "30"  # the schema's; the rest are the checks' beyond it
    doc["world"]["unknown"] = 1
    doc["world"]["objects"][1]["position"] = doc["world"]["objects"][0]["position"]
    doc["subtasks"][0]["template"] = "sort_bx_root"
    path = tmp_path / "s.json"
    path.write_text(json.dumps(doc))
    report = check_scenario(path, builtin_registry())
    assert [(p.path, p.message.split(":")[0]) for p in report.errors] == [
        ("world", "unknown field 'unknown'"),
        ("world.tick_hz", "\"30\" is not of type 'number'"),
        ("world.objects[1].position", "overlaps 'b_box' at [0.580, 0.060, 0.025]"),
        ("subtasks[0].template", "no template 'sort_bx_root' in the LTM (did you mean 'sort_box_root'?)"),
    ]
    assert report.scenario is None
    doc["world"]["objects"][0].pop("position")  # a required field gone: nothing valid to check further
    path.write_text(json.dumps(doc))
    assert [p.path for p in check_scenario(path, builtin_registry()).errors] == [
        "world",
        "world.objects[0]",
        "world.tick_hz",
    ]


def test_a_bad_disturbance_is_one_problem_not_a_follow_on_chain(tmp_path: Path) -> None:
    doc = json.loads((ROOT / "scenarios/disturbance.json").read_text())
    doc["ltm"] = str(ROOT / "ltm")
    doc["disturbances"][0]["to"] = [0.45, 0.2]  # positions take [x, y]; a 'to' does not
    path = tmp_path / "s.json"
    path.write_text(json.dumps(doc))
    assert [(p.path, p.message) for p in check_scenario(path, builtin_registry()).errors] == [
        ("disturbances[0].to", "must be [x, y, z] (three numbers, metres)")  # not also "a move needs a 'to'"
    ]
