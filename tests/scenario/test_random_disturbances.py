"""Randomized disturbances: ``{"uniform": [low, high]}`` times and ``"to": "random"`` points, drawn from
the seed in streams of their own (the layout's draws stay as they are), every problem located."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from rbt_cli.builtin import builtin_registry
from rbt_cli.cli import app
from rbt_cli.errors import Problem
from rbt_cli.scenario import ScenarioReport, check_scenario
from rbt_cli.tabletop.workspace import accept as sim_accept
from rbt_cli.worlds.base import Disturbance, WorldConfig

ROOT = Path(__file__).resolve().parents[2]
BASE: dict[str, Any] = json.loads((ROOT / "scenarios/disturbance.json").read_text())
BASE["ltm"] = str(ROOT / "ltm")

MOVE_R = {"at": {"uniform": [0.5, 3.0]}, "move": "r_box", "to": "random"}
KNOCK_G = {"when": "b_box placed", "delay": {"uniform": [0.1, 0.4]}, "knock": "g_box", "to": "random"}


def scenario(tmp_path: Path, disturbances: list[dict[str, Any]], name: str = "s", **world: Any) -> Path:
    """scenarios/disturbance.json with these disturbances and world fields (None removes a field)."""
    doc = copy.deepcopy(BASE)
    doc["disturbances"] = disturbances
    for k, v in world.items():
        if v is None:
            doc["world"].pop(k, None)
        else:
            doc["world"][k] = v
    path = tmp_path / f"{name}.json"
    path.write_text(json.dumps(doc))
    return path


def check(path: Path, kind: str = "sim", seed: int | None = None) -> ScenarioReport:
    return check_scenario(path, builtin_registry(), kind=kind, seed=seed)


def checked(path: Path, kind: str = "sim", seed: int | None = None) -> tuple[WorldConfig, list[Disturbance]]:
    report = check(path, kind, seed)
    assert report.errors == [] and report.scenario is not None, report.errors
    return report.scenario.world, list(report.scenario.disturbances)


def located(report: ScenarioReport) -> list[tuple[str, str]]:
    return [(p.path, p.message) for p in report.errors]


def test_the_same_seed_gives_the_same_draws(tmp_path: Path) -> None:
    path = scenario(tmp_path, [MOVE_R, KNOCK_G])
    assert checked(path) == checked(path)
    # rbt run --seed S draws what a scenario with world.seed S draws
    assert checked(path, seed=11) == checked(scenario(tmp_path, [MOVE_R, KNOCK_G], "s11", seed=11))


def test_different_seeds_give_different_draws(tmp_path: Path) -> None:
    path = scenario(tmp_path, [MOVE_R, KNOCK_G])
    draws = {seed: checked(path, seed=seed)[1] for seed in range(5)}
    for a in range(5):
        for b in range(a):
            for da, db in zip(draws[a], draws[b], strict=True):
                assert da.to != db.to and (da.at, da.delay) != (db.at, db.delay)


def test_adding_a_disturbance_leaves_the_layout_and_the_earlier_draws(tmp_path: Path) -> None:
    world0, _ = checked(scenario(tmp_path, [], "none"))
    world1, one = checked(scenario(tmp_path, [MOVE_R], "one"))
    world2, two = checked(scenario(tmp_path, [MOVE_R, KNOCK_G], "two"))
    assert world0.objects == world1.objects == world2.objects  # the "random" boxes lie where they lay
    assert two[0] == one[0]


def test_changing_a_disturbance_leaves_the_others_draws(tmp_path: Path) -> None:
    _, before = checked(scenario(tmp_path, [MOVE_R, KNOCK_G], "before"))
    fixed = {"at": 1.0, "move": "r_box", "to": [0.4, 0.3, 0.025]}
    _, after = checked(scenario(tmp_path, [fixed, KNOCK_G], "after"))
    assert after[0].at == 1.0 and after[0].to == (0.4, 0.3, 0.025)
    assert after[1] == before[1]  # each disturbance draws from a stream of its own


@pytest.mark.parametrize("kind", ["sim", "instant"])
def test_drawn_values_lie_in_their_bounds_and_away_from_objects_and_targets(
    tmp_path: Path, kind: str
) -> None:
    region = {"low": [0.3, -0.2], "high": [0.65, 0.35]}
    objects = [{**o, "target": o["target"][:2]} for o in BASE["world"]["objects"]]  # on the raised table
    path = scenario(tmp_path, [MOVE_R, KNOCK_G], table_height=0.1, region=region, objects=objects)
    for seed in range(20):
        world, (move, knock) = checked(path, kind, seed)
        assert move.at is not None and 0.5 <= move.at <= 3.0 and move.delay == 0.0
        assert knock.at is None and knock.when == "b_box placed" and 0.1 <= knock.delay <= 0.4
        for d in (move, knock):
            assert d.to is not None
            x, y, z = d.to
            assert 0.3 <= x <= 0.65 and -0.2 <= y <= 0.35
            assert z == pytest.approx(0.1 + world.object(d.object).size / 2)
            for o in world.objects:
                assert math.dist((x, y), o.position[:2]) >= 0.1
                assert math.dist((x, y), o.target[:2]) >= 0.1
            assert kind != "sim" or sim_accept(world, d.to)


def test_a_random_point_rests_on_the_table_by_the_objects_size(tmp_path: Path) -> None:
    path = scenario(tmp_path, [MOVE_R])
    doc = json.loads(path.read_text())
    doc["world"]["objects"][2]["size"] = 0.07
    path.write_text(json.dumps(doc))
    _, (move,) = checked(path)
    assert move.to is not None and move.to[2] == pytest.approx(0.035)


def test_an_equal_low_and_high_is_that_time(tmp_path: Path) -> None:
    path = scenario(tmp_path, [{"at": {"uniform": [1.5, 1.5]}, "move": "r_box", "to": [0.4, 0.3, 0.025]}])
    assert checked(path)[1][0].at == 1.5


def test_low_above_high_is_a_located_error(tmp_path: Path) -> None:
    at = {"at": {"uniform": [3, 1]}, "move": "r_box", "to": "random"}
    delay = {"when": "b_box placed", "delay": {"uniform": [0.5, 0.2]}, "knock": "g_box"}
    path = scenario(tmp_path, [at, delay])
    report = check(path)
    assert report.scenario is None
    assert report.errors == [
        Problem(str(path), "", "disturbances[0].at", "uniform low (3) must not exceed high (1)"),
        Problem(str(path), "", "disturbances[1].delay", "uniform low (0.5) must not exceed high (0.2)"),
    ]


@pytest.mark.parametrize(
    ("field", "value", "where", "message"),
    [
        ("at", {"uniform": [1]}, "disturbances[0].at.uniform", "[1] is too short"),
        ("at", {"uniform": [1, 2, 3]}, "disturbances[0].at.uniform", "[1, 2, 3] is too long"),
        ("at", {"uniform": [-1, 2]}, "disturbances[0].at.uniform[0]", "-1 is less than the minimum of 0"),
        ("at", {"uniform": ["a", 2]}, "disturbances[0].at.uniform[0]", "\"a\" is not of type 'number'"),
        ("at", {}, "disturbances[0].at", "'uniform' is required"),
        ("at", "soon", "disturbances[0].at", "\"soon\" is not of type 'number', 'object'"),
        (
            "delay",
            {"normal": [1, 2]},
            "disturbances[0].delay",
            "unknown field 'normal' (did you mean 'uniform'?)",
        ),
        ("to", "rand", "disturbances[0].to", "'random' was expected"),
        ("to", [0.4, 0.3], "disturbances[0].to", "must be [x, y, z] (three numbers, metres)"),
    ],
)
def test_malformed_random_forms_are_located_schema_errors(
    tmp_path: Path, field: str, value: Any, where: str, message: str
) -> None:
    d = {"when": "b_box placed", "knock": "g_box", field: value}
    path = scenario(tmp_path, [d])
    report = check(path)
    assert report.scenario is None and report.errors
    assert all(p.file == str(path) for p in report.errors)
    assert (where, message) in located(report)


def test_a_random_point_needs_a_region(tmp_path: Path) -> None:
    world, _ = checked(scenario(tmp_path, [], "layout"))
    path = scenario(tmp_path, [MOVE_R], region=None)
    doc = json.loads(path.read_text())
    for raw, o in zip(doc["world"]["objects"], world.objects, strict=True):
        raw["position"] = list(o.position)  # no "random" objects: the region is only the disturbance's
    path.write_text(json.dumps(doc))
    report = check(path)
    assert located(report) == [
        ("disturbances[0].to", '"to": "random" needs a world.region to draw the point in')
    ]
    assert report.errors[0].file == str(path)


def test_no_point_to_draw_is_a_located_error_naming_the_disturbance(tmp_path: Path) -> None:
    world, _ = checked(scenario(tmp_path, [], "layout"))
    x, y, _z = world.object("b_box").position
    region = {"low": [x - 0.02, y - 0.02], "high": [x + 0.02, y + 0.02]}  # all within 0.1 m of b_box
    objects = [
        {**raw, "position": list(o.position)}
        for raw, o in zip(BASE["world"]["objects"], world.objects, strict=True)
    ]
    path = scenario(tmp_path, [{"at": 1, "knock": "r_box"}, MOVE_R], region=region, objects=objects)
    report = check(path)
    assert [p.path for p in report.errors] == ["disturbances[1].to"]
    message = report.errors[0].message
    assert message.startswith("cannot draw a random point for move 'r_box': no point of world.region")
    assert "0.1 m from every object's initial position and every target" in message
    assert "after 10000 tries" in message


def test_a_knock_may_go_to_a_random_point(tmp_path: Path) -> None:
    _, (knock,) = checked(scenario(tmp_path, [{"at": 2, "knock": "b_box", "to": "random"}]))
    assert knock.kind == "knock" and knock.to is not None and knock.at == 2.0


def test_an_instant_run_fires_the_drawn_disturbance(tmp_path: Path) -> None:
    # the instant world sorts the three boxes in 0.2 s: the disturbance is drawn within that time
    moved = {"at": {"uniform": [0.0, 0.1]}, "move": "r_box", "to": "random", "label": "drawn"}
    path = scenario(tmp_path, [moved])
    _, (drawn,) = checked(path, "instant")
    trace = tmp_path / "trace.jsonl"
    result = CliRunner().invoke(
        app, ["run", str(path), "-m", "instant", "--trace", str(trace), "--format", "json"]
    )
    assert result.exit_code == 0, result.output
    assert json.loads(result.output)["goal_reached"] is True
    lines = [json.loads(line) for line in trace.read_text().splitlines()]
    records = [r for r in lines if r["record"] == "tick"]  # trace format 2: header, ticks, summary
    fired = [(r["time"], e) for r in records for e in r["events"] if e["kind"] == "disturbance"]
    assert len(fired) == 1
    time, event = fired[0]
    assert drawn.at is not None and time + 1e-6 >= drawn.at
    assert event["action"] == "move" and event["object"] == "r_box" and event["label"] == "drawn"
    assert drawn.to is not None and event["to"] == pytest.approx(list(drawn.to))
