"""Scenarios that validate must refuse (or warn about) before any physics, because the run would fail
for a reason a check can see: where disturbances put objects, the Panda's reach round its base, goals
that cannot all be reached, targets on other objects' start positions, disturbances of a held object,
a task that is no scenario task, and files of many objects (one line per object). Every problem is
one located line: the file, the node, the JSON path and a message saying what to do."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from rbt_cli.builtin import builtin_registry
from rbt_cli.scenario import ScenarioReport, check_scenario
from rbt_cli.tabletop.reach import reach_problem, reachable

ROOT = Path(__file__).resolve().parents[2]
CUBE: dict[str, Any] = {"name": "cube", "position": [0.4, 0.0], "target": [0.4, -0.3]}
BIN: dict[str, Any] = {"name": "bin", "position": [0.6, 0.0], "size": [0.2, 0.2, 0.08]}


def sort(name: str, box: str, **more: Any) -> dict[str, Any]:
    return {"name": name, "template": "sort_box_root", "bind": {"box": box}, **more}


def task(name: str, template: str, **bind: str) -> dict[str, Any]:
    return {"name": name, "template": template, "bind": bind}


def write(tmp_path: Path, objects: list[dict[str, Any]], subtasks: list[dict[str, Any]], **more: Any) -> Path:
    world = {"objects": objects, **more.pop("world", {})}
    doc = {"ltm": str(ROOT / "ltm"), "world": world, "subtasks": subtasks, **more}
    path = tmp_path / "s.json"
    path.write_text(json.dumps(doc))
    return path


def check(path: Path, kind: str = "sim") -> ScenarioReport:
    return check_scenario(path, builtin_registry(), kind=kind)


def errors(report: ScenarioReport) -> list[tuple[str, str, str, str]]:
    return [(p.file, p.node, p.path, p.message) for p in report.errors]


def warnings(report: ScenarioReport) -> list[tuple[str, str, str, str]]:
    return [
        (p.file, p.node, p.path, p.message) for p in report.warnings if "no subtask binds" not in p.message
    ]


# -- 3: where disturbances put objects ---------------------------------------------------------------------


def test_disturbance_destinations_get_the_checks_of_a_start_position(tmp_path: Path) -> None:
    other = {"name": "other", "position": [0.5, 0.2], "target": [0.5, -0.3]}
    late = {"name": "late", "position": [0.3, 0.3], "present": False, "target": [0.3, -0.3]}
    disturbances = [
        {"at": 1.0, "move": "other", "to": [0.4, 0.3, -0.1]},  # inside the table
        {"at": 1.0, "knock": "other", "to": [3.0, 3.0, 0.025]},  # beyond reach
        {"at": 1.0, "move": "other", "to": [0.0, 0.0, 0.3]},  # inside the robot
        {"at": 2.0, "spawn": "late", "to": [0.4, 0.0, 0.025]},  # onto the cube's start
        {"at": 2.0, "move": "other", "to": [0.42, 0.0, 0.025]},  # onto the cube's start: it may have left
        {"at": 2.0, "move": "other", "to": [0.4, 0.3, 0.3]},  # airborne
    ]
    subtasks = [sort("sort cube", "cube"), sort("sort other", "other"), sort("sort late", "late")]
    path = write(tmp_path, [CUBE, other, late], subtasks, disturbances=disturbances)
    s = str(path)
    report = check(path)
    assert errors(report) == [
        (s, "other", "disturbances[0].to",
         "move other: [0.400, 0.300, -0.100] is inside the table: z must be at least 0.025 (table_height + "
         "half its height)"),
        (s, "other", "disturbances[1].to",
         "knock other: [3.000, 3.000, 0.025] is beyond the Panda's reach from its base at [0.000, 0.000, "
         "0.000]: 4.243 m from the base's axis and 0.025 m above the base: farther than the arm reaches "
         "pointing down (the map stops at 0.90 m out and 0.70 m up)"),
        (s, "other", "disturbances[2].to",
         "move other: [0.000, 0.000, 0.300] is beyond the Panda's reach from its base at [0.000, 0.000, "
         "0.000]: 0.000 m from the base's axis and 0.300 m above the base: a top-down grasp there puts "
         "joint 2 (the shoulder) at its lower limit (-1.83 rad)"),
        (s, "other", "disturbances[2].to",
         "move other: [0.000, 0.000, 0.300] is inside the robot's base (a column 0.10 m round "
         "[0.000, 0.000])"),
        (s, "other", "disturbances[5].to",
         "move other: [0.400, 0.300, 0.300] is airborne: at z 0.300 it rests on nothing (on the table z is "
         "0.025)"),
    ]  # fmt: skip
    assert warnings(report) == [
        (s, "other", "disturbances[4].to",
         "move other: [0.420, 0.000, 0.025] overlaps 'cube' at [0.400, 0.000, 0.025] at its start: unless "
         "that has left by then, the two collide"),
        # 'sort cube' moves the cube away: a warning, as for a move (item 7)
        (s, "late", "disturbances[3].to",
         "spawn late: [0.400, 0.000, 0.025] overlaps 'cube' at [0.400, 0.000, 0.025] at its start: 'cube' "
         "must leave first ('sort cube' moves it); unless it has left by then, the two collide"),
    ]  # fmt: skip
    # the reach is the simulator's: the instant world checks the rest only
    instant = [(node, where) for _, node, where, _ in errors(check(path, "instant"))]
    assert instant == [
        ("other", "disturbances[0].to"),
        ("other", "disturbances[2].to"),
        ("other", "disturbances[5].to"),
    ]


def test_a_spawn_at_its_own_position_onto_another_objects_start_is_an_error(tmp_path: Path) -> None:
    late = {"name": "late", "position": [0.41, 0.0], "present": False, "target": [0.3, -0.3]}
    path = write(tmp_path, [CUBE, late], [sort("b", "late")], disturbances=[{"at": 1, "spawn": "late"}])
    assert errors(check(path)) == [
        (str(path), "late", "disturbances[0].spawn",
         "spawn late: [0.410, 0.000, 0.025] overlaps 'cube' at [0.400, 0.000, 0.025] at its start, and no "
         "subtask moves 'cube': spawn it on a free spot"),
    ]  # fmt: skip
    # a subtask moves the cube away first: only a warning, as for a move or knock (the run checks the spot)
    path = write(
        tmp_path,
        [CUBE, late],
        [sort("a", "cube"), sort("b", "late")],
        disturbances=[{"at": 1, "spawn": "late"}],
    )
    report = check(path)
    assert errors(report) == []
    assert warnings(report) == [
        (str(path), "late", "disturbances[0].spawn",
         "spawn late: [0.410, 0.000, 0.025] overlaps 'cube' at [0.400, 0.000, 0.025] at its start: 'cube' "
         "must leave first ('a' moves it); unless it has left by then, the two collide"),
    ]  # fmt: skip


# -- 4: the reach round the base ---------------------------------------------------------------------------


def test_the_reach_model_goes_round_behind_the_robot() -> None:
    # the base joint turns 170 degrees either side of +x; the rest of the arm makes up the last 10
    assert reachable((-0.29, 0.078, 0.025)) and reachable((-0.29, -0.078, 0.025))  # 165 degrees
    assert reachable((0.0, 0.5, 0.025)) and reachable((-0.3, 0.3, 0.025))  # beside, and behind at 135
    assert reachable((-0.45, 0.0, 0.025)) and reachable((-0.5, 0.06, 0.025))  # 180 and 173 degrees
    assert reach_problem((-0.2, 0.0, 0.025)) == (
        "0.200 m from the base's axis and 0.025 m above the base: a top-down grasp there (180 degrees "
        "round the base from +x) needs joint 1 (the base) to turn 4.40 rad, past its limit of 2.97 rad"
    )


def test_positions_targets_and_regions_behind_the_robot(tmp_path: Path) -> None:
    behind = {"name": "cube", "position": [-0.45, 0.0], "target": [-0.85, 0.0]}
    path = write(tmp_path, [behind], [sort("sort cube", "cube")])
    assert errors(check(path)) == [
        (str(path), "cube", "world.objects[0].target",
         "[-0.850, 0.000, 0.025] is beyond the Panda's reach from its base at [0.000, 0.000, 0.000]: "
         "0.850 m from the base's axis and 0.025 m above the base: a top-down grasp there has no arm pose "
         "that reaches it with the hand pointing down"),
    ]  # fmt: skip
    assert check(path, "instant").errors == []  # the instant world has no arm


# -- 7: goals that can never all be reached ----------------------------------------------------------------


def test_a_cycle_of_preconditions_is_an_error_naming_the_cycle(tmp_path: Path) -> None:
    objects = [CUBE, {"name": "b", "position": [0.5, 0.2], "target": [0.5, -0.3]},
               {"name": "c", "position": [0.3, 0.2], "target": [0.3, -0.3]}]  # fmt: skip
    subtasks = [
        sort("sort cube", "cube"),
        sort("sort b", "b", pre=["c placed"]),
        sort("sort c", "c", pre=["cube placed", "b placed"]),
    ]
    path = write(tmp_path, objects, subtasks)
    assert errors(check(path)) == [
        (str(path), "sort b", "subtasks[1].pre[0]",
         "the preconditions form a cycle, so none of these can ever start: 'sort b' needs 'c placed' (only "
         "'sort c' makes it true); 'sort c' needs 'b placed' (only 'sort b' makes it true) (drop one of "
         "these preconditions)"),
    ]  # fmt: skip
    path = write(tmp_path, [CUBE], [sort("sort cube", "cube", pre=["cube placed"])])
    assert errors(check(path)) == [
        (str(path), "sort cube", "subtasks[0].pre[0]",
         "needs its own postcondition 'cube placed' to start: it can never start (drop it from pre)"),
    ]  # fmt: skip


def test_a_precondition_nothing_makes_true_is_a_warning(tmp_path: Path) -> None:
    objects = [CUBE, {"name": "b", "position": [0.5, 0.2], "target": [0.5, -0.3]}]
    subtasks = [sort("sort cube", "cube", post=["gripper empty"]), sort("sort b", "b", pre=["cube placed"])]
    path = write(tmp_path, objects, subtasks)
    report = check(path)
    assert report.errors == []
    assert warnings(report) == [
        (str(path), "sort b", "subtasks[1].pre[0]",
         "'cube placed' may never hold: no subtask's post makes it true, no disturbance touches its objects "
         "and it does not hold at the start (add a subtask whose post is it)"),
    ]  # fmt: skip
    # a disturbance of the object may make it true: no warning
    path = write(
        tmp_path, objects, subtasks, disturbances=[{"at": 1, "move": "cube", "to": [0.4, -0.3, 0.025]}]
    )
    assert warnings(check(path)) == []


def test_an_object_bound_to_two_goals_that_cannot_both_hold(tmp_path: Path) -> None:
    other_bin = {"name": "bin2", "position": [0.5, -0.3], "size": [0.16, 0.16, 0.08]}
    b = {"name": "b", "position": [0.3, 0.2]}
    subtasks = [
        task("cube in bin", "put_in_root", a="cube", c="bin"),
        task("cube in bin2", "put_in_root", a="cube", c="bin2"),
        task("b on cube", "stack_root", a="b", b="cube"),
        task("cube on b", "stack_root", a="cube", b="b"),
    ]
    path = write(tmp_path, [CUBE, b], subtasks, world={"containers": [BIN, other_bin]})
    s = str(path)
    got = [e for e in errors(check(path, "instant")) if "cannot hold" in e[3]]
    assert got == [
        (s, "b on cube", "subtasks[2].post[0]",
         "'b on cube' cannot hold with 'cube on b': two objects cannot each be on the other"),
        (s, "cube in bin2", "subtasks[1].post[0]",
         "'cube in bin2' cannot hold with 'cube in bin' (subtasks[0].post[0]): 'cube' can be in one place at "
         "a time"),
    ]  # fmt: skip


def test_a_subtask_of_an_object_that_never_appears_and_a_disturbance_after_the_budget(tmp_path: Path) -> None:
    late = {"name": "late", "position": [0.3, 0.2], "present": False, "target": [0.3, -0.3]}
    path = write(tmp_path, [CUBE, late], [sort("sort cube", "cube"), sort("sort late", "late")])
    assert errors(check(path)) == [
        (str(path), "sort late", "subtasks[1].bind.box",
         "'late' never appears: it is \"present\": false and no disturbance spawns it (add a spawn "
         "disturbance, or drop \"present\": false)"),
    ]  # fmt: skip
    path = write(
        tmp_path, [CUBE, late], [sort("sort cube", "cube"), sort("sort late", "late")],
        disturbances=[{"at": 100, "spawn": "late"}], budget={"sim_time_s": 50},
    )  # fmt: skip
    report = check(path)
    assert report.errors == []
    assert warnings(report) == [
        (str(path), "late", "disturbances[0].at",
         "fires at 100 s of sim time, after the budget's 50 s: it never happens (fire it earlier, or raise "
         "budget.sim_time_s)"),
    ]  # fmt: skip


# -- 9: targets on other objects' start positions ----------------------------------------------------------


def test_a_target_on_another_objects_start_position(tmp_path: Path) -> None:
    fixed = {"name": "fixed", "position": [0.5, -0.3]}
    moved = {"name": "moved", "position": [0.3, -0.3], "target": [0.5, 0.2]}
    a = {"name": "a", "position": [0.4, 0.0], "target": [0.5, -0.3]}  # onto fixed: nothing moves it
    b = {"name": "b", "position": [0.4, 0.2], "target": [0.3, -0.3]}  # onto moved: it must leave first
    moved2 = {"name": "moved2", "position": [0.3, 0.35], "target": [0.6, 0.2]}
    c = {"name": "c", "position": [0.3, 0.1], "target": [0.3, 0.35, 0.075]}  # on top of moved2
    subtasks = [sort("sort a", "a"), sort("sort b", "b"), sort("sort c", "c"), sort("sort moved", "moved")]
    subtasks.append(sort("sort moved2", "moved2"))
    path = write(tmp_path, [fixed, moved, a, b, c, moved2], subtasks)
    s = str(path)
    report = check(path)
    assert [e for e in errors(report) if e[1] != "c" or "rests on" in e[3]] == [
        (s, "a", "world.objects[2].target",
         "[0.500, -0.300, 0.025] overlaps 'fixed' at its start [0.500, -0.300, 0.025], and no subtask moves "
         "'fixed': give 'a' another target"),
        (s, "c", "world.objects[4].target",
         "[0.300, 0.350, 0.075] rests on 'moved2' at its start, which 'sort moved2' moves away: then the "
         "target is in the air (give 'c' a target on the table)"),
    ]  # fmt: skip
    assert warnings(report) == [
        (s, "b", "world.objects[3].target",
         "[0.300, -0.300, 0.025] overlaps 'moved' at its start [0.300, -0.300, 0.025]: 'moved' must leave "
         "first ('sort moved' moves it; make placing 'b' wait for that)"),
    ]  # fmt: skip


# -- 10, 18: disturbances that would not do what they say --------------------------------------------------


def test_a_move_or_knock_of_a_held_object_and_at_with_when(tmp_path: Path) -> None:
    disturbances = [
        {"when": "cube picked", "knock": "cube"},
        {"when": "cube picked", "delay": 0, "move": "cube", "to": [0.3, 0.2, 0.025]},
        {"at": 0.8, "when": "cube placed", "move": "cube", "to": [0.3, 0.2, 0.025]},
        {"at": 0.8, "delay": 0.5, "move": "cube", "to": [0.3, 0.2, 0.025]},
    ]
    path = write(tmp_path, [CUBE], [sort("sort cube", "cube")], disturbances=disturbances)
    s = str(path)
    held = (
        "while it is held ('cube picked'): a person cannot take an object out of the hand here, and the "
        "instant world never senses it picked; disturb it at rest instead (e.g. 'when': 'cube placed' or an "
        "object 'in' a place, 'at' a time, or a 'delay' after the grasp)"
    )
    for kind in ("sim", "instant"):  # both worlds refuse it alike
        assert errors(check(path, kind)) == [
            (s, "cube", "disturbances[0].when", f"knocks 'cube' {held}"),
            (s, "cube", "disturbances[1].when", f"moves 'cube' {held}"),
            (s, "cube", "disturbances[2].when",
             "give 'at' (a sim time) or 'when' (a condition, with an optional 'delay'), not both: the "
             "disturbance would fire at 'at' whatever 'when' says"),
            (s, "cube", "disturbances[3].delay",
             "'delay' counts from when 'when' first holds: with 'at', add it to 'at' instead"),
        ]  # fmt: skip


def test_a_knock_some_time_after_the_grasp_is_accepted_with_a_word_on_instant_mode(tmp_path: Path) -> None:
    disturbances = [{"when": "cube picked", "delay": 5.0, "knock": "cube"}]  # placed again by then
    path = write(tmp_path, [CUBE], [sort("sort cube", "cube")], disturbances=disturbances)
    for kind in ("sim", "instant"):
        report = check(path, kind)
        assert errors(report) == []
        assert warnings(report) == [
            (str(path), "cube", "disturbances[0].when",
             "fires 5 s after 'cube picked' first holds: the simulator senses 'cube' picked while the hand "
             "holds it, but the instant world's pick and place finish within one tick, so it never senses it "
             "picked and in --mode instant this never fires (key it on a condition at rest, e.g. 'cube "
             "placed', for both worlds to agree)"),
        ]  # fmt: skip


# -- 11: true messages about room --------------------------------------------------------------------------


def test_room_messages_are_true_and_a_goal_that_holds_at_start_is_not_refused(tmp_path: Path) -> None:
    slab = {"name": "slab", "size": [0.12, 0.12, 0.04], "position": [0.47, 0.23]}
    cubes = [{"name": "cube_a", "position": [0.4, -0.18]}, {"name": "cube_b", "position": [0.35, -0.3]}]
    dock = {"dock": {"low": [0.36, 0.12], "high": [0.58, 0.34]}}
    bin_ = {"name": "bin", "position": [0.6, -0.15], "size": [0.2, 0.2, 0.08]}
    subtasks = [
        task("push slab", "push_into_root", a="slab", r="dock"),
        task("a in bin", "put_in_root", a="cube_a", c="bin"),
        task("b in bin", "put_in_root", a="cube_b", c="bin"),
    ]
    world = {"regions": dock, "containers": [bin_]}
    path = write(tmp_path, [slab, *cubes], subtasks, world=world)
    assert check(path).errors == []  # the slab is in the dock already: nothing more needs a spot there
    subtasks[0] = task("slab in bin", "put_in_root", a="slab", c="bin")
    path = write(tmp_path, [slab, *cubes], subtasks, world=world)
    room = [e for e in errors(check(path)) if e[2] == "world.containers[0]"]
    # 0.190: the cubes are let go over the slab or the walls where the hand cannot come down
    assert room == [
        (str(path), "bin", "world.containers[0]",
         "3 objects are bound for it (slab, cube_a, cube_b), but only 1 fits: no room left for cube_a, "
         "cube_b (its inner floor is 0.180 x 0.180 m and would have to be at least 0.190 x 0.190 m, a "
         "container of size [0.210, 0.210, 0.080], with room for the fingers and the palm)"),
    ]  # fmt: skip


# -- 16: the scenario's task -------------------------------------------------------------------------------


def test_a_task_that_is_no_scenario_task_says_what_a_task_must_be(tmp_path: Path) -> None:
    kinds = (
        "a scenario task is a root of the LTM without placeholders: rbt_root (with the slot subtasks are "
        "loaded into), or a standard BT: bt_case1_root, bt_case2_root"
    )
    for name, message in (
        ("sort_box_sequence",
         f"'sort_box_sequence' is not a root of the LTM but a step inside another node; {kinds}"),
        ("stack_root",
         f"'stack_root' has placeholders ({{a}}, {{b}}) and no 'A(execute subtree)' slot: nothing binds a "
         f"scenario's task; {kinds} (use 'stack_root' as a subtask's template, with \"bind\")"),
        ("sort_box_root",
         f"'sort_box_root' has placeholders ({{box}}) and no 'A(execute subtree)' slot: nothing binds a "
         f"scenario's task; {kinds} (use 'sort_box_root' as a subtask's template, with \"bind\")"),
    ):  # fmt: skip
        path = write(tmp_path, [CUBE], [sort("sort cube", "cube")], task=name)
        assert errors(check(path)) == [(str(path), name, "task", message)], name
    path = write(tmp_path, [CUBE], [sort("sort cube", "cube")], task="bt_case1_root")
    assert all(e[2] != "task" for e in errors(check(path)))  # a baseline runs as a standard BT


# -- 15: many objects --------------------------------------------------------------------------------------


@pytest.mark.slow
def test_many_overlapping_objects_give_one_line_each(tmp_path: Path) -> None:
    objects = [{"name": f"o{i}", "position": [0.4 + 0.0001 * i, 0.1]} for i in range(5000)]
    path = write(tmp_path, objects, [sort("sort o0", "o0")], world={})
    report = check(path, "instant")  # how long it takes is measured by bench/crowd-validate.json
    overlaps = [p for p in report.errors if p.path.endswith(".position")]
    assert len(overlaps) == 4999  # one line per object, not one per pair
    assert overlaps[0].message == "overlaps 'o0' at [0.400, 0.100, 0.025]"
    assert overlaps[-1].node == "o4999" and overlaps[-1].message == (
        "overlaps 499 objects: 'o4500' at [0.850, 0.100, 0.025], 'o4501' at [0.850, 0.100, 0.025], "
        "'o4502' at [0.850, 0.100, 0.025] and 496 more"
    )


# -- scenarios2 4: stack goals that cannot hold ------------------------------------------------------------


def boxes(*names: str) -> list[dict[str, Any]]:
    return [{"name": n, "position": [0.35 + 0.1 * k, 0.15]} for k, n in enumerate(names)]


def test_two_objects_on_one_top_and_on_cycles_of_any_length(tmp_path: Path) -> None:
    a = {"name": "a", "size": 0.06, "position": [0.45, -0.1]}
    subtasks = [task("b on a", "stack_root", a="b", b="a"), task("c on a", "stack_root", a="c", b="a")]
    path = write(tmp_path, [a, *boxes("b", "c")], subtasks)
    assert errors(check(path)) == [
        (str(path), "c on a", "subtasks[1].post[0]",
         "'c on a' cannot hold with 'b on a' (subtasks[0].post[0]): 'a''s top holds one object ('place A on "
         "B' centres each on it, so 'c' and 'b' would take the same spot)"),
    ]  # fmt: skip
    subtasks = [
        task("c on a", "stack_root", a="c", b="a"),
        task("a on b", "stack_root", a="a", b="b"),
        task("b on c", "stack_root", a="b", b="c"),
    ]
    path = write(tmp_path, boxes("a", "b", "c"), subtasks)
    assert errors(check(path)) == [
        (str(path), "a on b", "subtasks[1].post[0]",
         "'a on b' cannot hold with 'b on c' and 'c on a': the 'on' goals form a cycle (a on b on c on a), "
         "and no object can rest on one that rests on it"),
    ]  # fmt: skip


def test_placed_on_the_table_against_on_another_object(tmp_path: Path) -> None:
    objects = [
        {"name": "a", "position": [0.45, -0.1]},
        {"name": "b", "position": [0.5, 0.15], "target": [0.4, -0.3]},
    ]
    subtasks = [task("b on a", "stack_root", a="b", b="a"), sort("sort b", "b")]
    path = write(tmp_path, objects, subtasks)
    assert errors(check(path)) == [
        (str(path), "sort b", "subtasks[1].post[0]",
         "'b placed' cannot hold with 'b on a' (subtasks[0].post[0]): 'b''s target [0.400, -0.300, 0.025] "
         "rests on the table, not on 'a''s top"),
    ]  # fmt: skip


def test_picking_an_object_that_a_precondition_keeps_something_on(tmp_path: Path) -> None:
    subtasks = [
        task("c on b", "stack_root", a="c", b="b"),
        {**task("b on a", "stack_root", a="b", b="a"), "pre": ["c on b"]},
    ]
    path = write(
        tmp_path, [{"name": "a", "size": 0.06, "position": [0.45, -0.1]}, *boxes("b", "c")], subtasks
    )
    assert errors(check(path)) == [
        (str(path), "b on a", "subtasks[1].pre[0]",
         "'pick b' moves 'b' while its precondition 'c on b' keeps 'c' on it: that would carry 'c' along or "
         "knock it off (put 'b' in place before 'c' goes on it, or drop the precondition)"),
    ]  # fmt: skip


# -- scenarios2 5, 2, 3: removes, own preconditions, spawns that wait on themselves ----------------------


def test_a_remove_of_what_a_remaining_precondition_needs_is_a_warning(tmp_path: Path) -> None:
    other = {"name": "other", "position": [0.5, 0.2], "target": [0.5, -0.3]}
    subtasks = [sort("sort cube", "cube"), sort("sort other", "other", pre=["cube placed"])]
    path = write(tmp_path, [CUBE, other], subtasks, disturbances=[{"at": 0.5, "remove": "cube"}])
    report = check(path, "instant")
    assert errors(report) == []
    assert warnings(report) == [
        (str(path), "cube", "disturbances[0].remove",
         "removes 'cube': 'cube placed', which 'sort other' needs (subtasks[1].pre[0]), can then never hold; "
         "unless 'sort other' is done by then, it never starts or its subtree fails (remove 'cube' later, or "
         "drop the precondition)"),
    ]  # fmt: skip
    # a remove does not count as making a precondition true
    subtasks = [sort("sort other", "other", pre=["cube in bin"])]
    path = write(
        tmp_path,
        [CUBE, other],
        subtasks,
        disturbances=[{"at": 0.5, "remove": "cube"}],
        world={"containers": [BIN]},
    )
    assert [w[3] for w in warnings(check(path, "instant"))] == [
        "'cube in bin' may never hold: no subtask's post makes it true, no disturbance touches its objects "
        "and it does not hold at the start (add a subtask whose post is it)",
        "removes 'cube': 'cube in bin', which 'sort other' needs (subtasks[0].pre[0]), can then never hold; "
        "unless 'sort other' is done by then, it never starts or its subtree fails (remove 'cube' later, or "
        "drop the precondition)",
    ]


def test_a_precondition_the_subtasks_own_pick_makes_false_is_a_warning(tmp_path: Path) -> None:
    path = write(tmp_path, [CUBE], [sort("sort cube", "cube", pre=["gripper empty"])])
    report = check(path, "instant")
    assert errors(report) == []
    assert warnings(report) == [
        (str(path), "sort cube", "subtasks[0].pre[0]",
         "'gripper empty' is made false by its own 'pick cube': the preconditions are checked at every tick "
         "while the subtask runs, so its subtree fails as soon as it picks (drop it from pre)"),
    ]  # fmt: skip


def test_a_spawn_that_waits_on_its_own_object_is_an_error(tmp_path: Path) -> None:
    late = {"name": "late", "position": [0.5, 0.2], "present": False, "target": [0.5, -0.3]}
    disturbances = [{"when": "late placed", "spawn": "late"}]
    path = write(
        tmp_path,
        [CUBE, late],
        [sort("sort cube", "cube"), sort("sort late", "late")],
        disturbances=disturbances,
    )
    assert errors(check(path, "instant")) == [
        (str(path), "late", "disturbances[0].when",
         "spawns 'late' when 'late placed' first holds, but 'late' is not in the scene until this spawn: "
         "'late placed' can never hold, and the run would idle until its budget runs out (give 'at' a time, "
         "or a 'when' about other objects)"),
    ]  # fmt: skip
