"""Every number of a scenario has bounds chosen from physics: out of them is a located error, never a
false success, a hang or an internal error (issue: place_tolerance 5 'placed' boxes 50 cm away,
tick_hz 1e-6 stepped 2.4e8 physics steps, 10**400 raised OverflowError)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from rbt_cli.builtin import builtin_registry
from rbt_cli.scenario import check_scenario

ROOT = Path(__file__).resolve().parents[2]


def _errors(tmp_path: Path, change: Any) -> list[str]:
    doc = json.loads((ROOT / "scenarios/case1.json").read_text())
    doc["ltm"] = str(ROOT / "ltm")
    change(doc)
    path = tmp_path / "s.json"
    path.write_text(json.dumps(doc))
    return [p.render()[len(str(path)) + 2 :] for p in check_scenario(path, builtin_registry()).errors]


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("place_tolerance", 5, "world.place_tolerance: 5 is greater than the maximum of 0.05"),
        ("tick_hz", 1e-6, "world.tick_hz: 1e-06 is less than the minimum of 5"),
        ("table_height", 1e300, "world.table_height: 1e+300 is greater than the maximum of 1"),
        ("seed", 10**400, "world.seed: " + str(10**400)[:20]),
    ],
)
def test_world_numbers_out_of_bounds_are_located_errors(
    tmp_path: Path, field: str, value: Any, message: str
) -> None:
    errors = _errors(tmp_path, lambda d: d["world"].__setitem__(field, value))
    assert len(errors) == 1 and errors[0].startswith(message)


def test_a_position_beyond_ten_metres_is_an_error_not_an_overflow(tmp_path: Path) -> None:
    def far(doc: dict[str, Any]) -> None:
        doc["world"]["objects"][0]["position"] = [10**400, 0, 0.025]

    (error,) = _errors(tmp_path, far)
    assert error == (
        "node 'b_box': world.objects[0].position: "
        'must be [x, y, z], [x, y] (resting on the table) or "random" ([0]: 10000000000000000000… '
        "(351 more characters) …000000000000000000000000000000 is greater than the maximum of 10)"
    )


def test_an_object_no_subtask_mentions_is_a_warning(tmp_path: Path) -> None:
    doc = json.loads((ROOT / "scenarios/case1.json").read_text())
    doc["ltm"] = str(ROOT / "ltm")
    doc["subtasks"] = doc["subtasks"][:1]
    doc["subtasks"][0].pop("pre", None)
    path = tmp_path / "s.json"
    path.write_text(json.dumps(doc))
    report = check_scenario(path, builtin_registry())
    assert report.valid
    assert [w.render() for w in report.warnings] == [
        f"{path}: node '{o}': world.objects[{i}]: no subtask binds or names it: nothing moves it, the goal "
        "leaves it where it is"
        for i, o in ((1, "g_box"), (2, "r_box"))
    ]


def test_an_object_too_tall_for_its_bins_walls_can_never_be_in_it(tmp_path: Path) -> None:
    doc = json.loads((ROOT / "scenarios/clear-table.json").read_text())
    doc["ltm"] = str(ROOT / "ltm")
    doc["world"]["containers"][0]["size"][2] = 0.04  # the can is 0.08 m tall: centre 0.05 m up
    path = tmp_path / "s.json"
    path.write_text(json.dumps(doc))
    errors = [p.render() for p in check_scenario(path, builtin_registry()).errors]
    assert errors == [
        f"{path}: node 'bin': world.containers[0].size: 'can' (0.080 m tall) resting on its floor has its "
        "centre 0.050 m up, not below the 0.040 m wall top: it can never be 'in bin' (the walls must be "
        "over 0.050 m)"
    ]


def test_every_unknown_action_of_a_template_is_named_not_only_the_first(tmp_path: Path) -> None:
    (tmp_path / "ltm").mkdir()
    (tmp_path / "ltm" / "t.json").write_text(
        json.dumps(
            [
                {
                    "name": "bad_root",
                    "type": "sequence",
                    "children": ["A(grab {box})", "A(drop {box})"],
                    "params": ["G_11", "{box} placed"],
                }
            ]
        )
    )
    doc = json.loads((ROOT / "scenarios/case1.json").read_text())
    doc["ltm"] = ["rbt:shipped", "ltm"]
    doc["subtasks"] = [{"name": "s", "template": "bad_root", "bind": {"box": "b_box"}}]
    path = tmp_path / "s.json"
    path.write_text(json.dumps(doc))
    lines = [p.render() for p in check_scenario(path, builtin_registry()).errors]
    where = f"{tmp_path / 'ltm' / 't.json'}: node 'bad_root'"
    assert lines == [
        f"{where}: children[0]: unknown action 'grab b_box' in mode 'sim'",
        f"{where}: children[1]: unknown action 'drop b_box' in mode 'sim'",
    ]


def test_a_target_on_another_objects_target_needs_that_object_placed_first(tmp_path: Path) -> None:
    def stack_targets(doc: dict[str, Any]) -> None:
        doc["subtasks"] = [{"name": f"sort {o}", "template": "sort_box_root", "bind": {"box": o}}
                           for o in ("b_box", "g_box", "r_box")]  # fmt: skip
        doc["world"]["objects"][1]["target"] = [0.4, -0.38, 0.085]  # g_box's target on b_box's

    (error,) = _errors(tmp_path, stack_targets)
    assert error == (
        "node 'sort g_box': subtasks[1]: places 'g_box' on its target, which rests on 'b_box''s target: "
        '\'b_box\' must be placed first (add "pre": ["b_box placed"])'
    )

    def ordered(doc: dict[str, Any]) -> None:
        stack_targets(doc)
        doc["subtasks"][1]["pre"] = ["b_box placed"]

    assert _errors(tmp_path, ordered) == []


def _schema_leaves(node: Any, path: str = "") -> list[tuple[str, dict[str, Any]]]:
    out: list[tuple[str, dict[str, Any]]] = []
    if isinstance(node, dict):
        out.append((path, node))
        for k, v in node.items():
            out += _schema_leaves(v, f"{path}/{k}")
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += _schema_leaves(v, f"{path}[{i}]")
    return out


def test_every_number_and_string_of_the_scenario_schema_is_bounded() -> None:
    """No number a run would read can be astronomically large or small, and no name megabytes long (a
    5 MB subtask name was printed on every line of a run)."""
    from rbt_cli.scenario.document import scenario_schema as schema

    unbounded = []
    for path, node in _schema_leaves(schema(builtin_registry().worlds)):
        types = node.get("type") if isinstance(node.get("type"), list) else [node.get("type")]
        if {"number", "integer"} & set(types):
            low = "minimum" in node or "exclusiveMinimum" in node
            high = "maximum" in node or "exclusiveMaximum" in node
            if not (low and high):
                unbounded.append(f"{path}: number")
        if (
            "string" in types
            and not ({"maxLength", "enum", "const"} & set(node))
            and not path.endswith("/if")
        ):
            unbounded.append(f"{path}: string")
    assert unbounded == []


def test_a_megabyte_name_is_a_located_error(tmp_path: Path) -> None:
    errors = _errors(tmp_path, lambda d: d["subtasks"][0].__setitem__("name", "s" * 1_000_000))
    assert len(errors) == 1 and errors[0].startswith("node 'ssss") and len(errors[0]) < 400
    assert errors[0].endswith("is longer than 100 characters") or "is too long" in errors[0]
