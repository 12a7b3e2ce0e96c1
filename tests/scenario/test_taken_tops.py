"""A top another object rests on from the start is taken: ``b on a`` is refused by validation when
nothing moves that object away, and the instant world's ``place b on a`` fails, as the simulator's
does (it would set ``b`` down on that object, not on ``a``)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from rbt_cli.builtin import builtin_registry
from rbt_cli.scenario import check_scenario
from rbt_cli.tabletop.instant import InstantWorld
from rbt_cli.worlds.base import SkillState

ROOT = Path(__file__).resolve().parents[2]
A = {"name": "a", "size": 0.06, "position": [0.45, -0.1, 0.03]}
C = {"name": "c", "size": 0.04, "position": [0.45, -0.1, 0.08]}  # on a's top from the start
B = {"name": "b", "size": 0.04, "position": [0.45, 0.15]}
B_ON_A = {"name": "b on a", "template": "stack_root", "bind": {"a": "b", "b": "a"}}


def write(tmp_path: Path, objects: list[dict[str, Any]], subtasks: list[dict[str, Any]]) -> Path:
    path = tmp_path / "s.json"
    path.write_text(
        json.dumps({"ltm": str(ROOT / "ltm"), "world": {"objects": objects}, "subtasks": subtasks})
    )
    return path


def test_stacking_onto_a_top_taken_from_the_start_is_refused(tmp_path: Path) -> None:
    path = write(tmp_path, [A, C, B], [B_ON_A])
    for kind in ("instant", "sim"):
        report = check_scenario(path, builtin_registry(), kind=kind)
        assert [(p.file, p.node, p.path, p.message) for p in report.errors] == [
            (str(path), "b on a", "subtasks[0].post[0]",
             "'b on a' cannot hold: 'c' rests on 'a''s top from the start and no subtask moves it ('a''s "
             "top holds one object, so 'b' and 'c' would take the same spot)"),
        ]  # fmt: skip


def test_a_top_that_a_subtask_clears_first_is_not_refused(tmp_path: Path) -> None:
    c = {**C, "target": [0.4, 0.25, 0.02]}
    clear = {"name": "c placed", "template": "sort_box_root", "bind": {"box": "c"}}
    report = check_scenario(write(tmp_path, [A, c, B], [B_ON_A, clear]), builtin_registry(), kind="instant")
    assert report.errors == []


def test_the_instant_world_does_not_place_onto_a_taken_top(tmp_path: Path) -> None:
    c = {**C, "target": [0.4, 0.25, 0.02]}
    clear = {"name": "c placed", "template": "sort_box_root", "bind": {"box": "c"}}
    report = check_scenario(write(tmp_path, [A, c, B], [B_ON_A, clear]), builtin_registry(), kind="instant")
    assert report.scenario is not None
    world = InstantWorld(report.scenario.world)
    assert world.act("pick", {"a": "b"}).state is SkillState.SUCCEEDED
    status = world.act("place_on", {"a": "b", "b": "a"})
    assert status.state is SkillState.FAILED and status.reason == "a's top is taken by c"
    assert world.holding == "b" and world.states["b"].position[:2] == (0.45, 0.15)  # not in c's space
    assert world.act("pick", {"a": "c"}).state is SkillState.SUCCEEDED
    assert world.act("place", {"a": "c"}).state is SkillState.SUCCEEDED  # a's top is clear now
    assert world.act("pick", {"a": "b"}).state is SkillState.SUCCEEDED
    assert world.act("place_on", {"a": "b", "b": "a"}).state is SkillState.SUCCEEDED
