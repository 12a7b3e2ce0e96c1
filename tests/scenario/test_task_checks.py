"""What the subtasks ask of the world (SPEC §5), checked before physics from the action labels of each
subtask's compiled plan and its postconditions; disturbances that spawn and remove; the stimuli's
defaults and goal_distance's key. Every problem is one located line."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from rbt_cli.builtin import builtin_registry
from rbt_cli.errors import Problem
from rbt_cli.ltm.loader import check_ltms
from rbt_cli.scenario import ScenarioReport, check_scenario
from rbt_cli.tabletop.checks import TABLETOP
from rbt_cli.tabletop.scene import parse_world
from rbt_cli.tabletop.tasks import check_tasks
from rbt_cli.tree.instantiate import Plan
from rbt_cli.tree.rbt import compile_subtasks
from rbt_cli.tree.spec import Stimulus, SubtaskSpec
from rbt_cli.worlds.base import Disturbance

ROOT = Path(__file__).resolve().parents[2]
CUBE: dict[str, Any] = {"name": "cube", "position": [0.4, 0.0], "target": [0.4, -0.3]}
BIN: dict[str, Any] = {"name": "bin", "position": [0.6, 0.0], "size": [0.2, 0.2, 0.08]}
ZONE = {"zone": {"low": [0.15, 0.3], "high": [0.35, 0.45]}}


def task(name: str, template: str, **bind: str) -> dict[str, Any]:
    return {"name": name, "template": template, "bind": bind}


def write(tmp_path: Path, objects: list[dict[str, Any]], subtasks: list[dict[str, Any]], **more: Any) -> Path:
    disturbances = more.pop("disturbances", [])
    doc = {
        "ltm": str(ROOT / "ltm"),
        "world": {"objects": objects, "containers": [BIN], "regions": ZONE, **more},
        "subtasks": subtasks,
        "disturbances": disturbances,
    }
    path = tmp_path / "s.json"
    path.write_text(json.dumps(doc))
    return path


def check(path: Path, kind: str = "instant") -> ScenarioReport:
    return check_scenario(path, builtin_registry(), kind=kind)


def parsed(path: Path) -> tuple[tuple[SubtaskSpec, ...], list[Problem]]:
    """The subtasks and every problem up to (not including) building the RBT: what these checks are
    about. (check_scenario then builds the RBT; the registry's resolution of 'place {a} in {c}'
    labels is another module's.)"""
    registry = builtin_registry()
    kind = registry.world_kind("instant")
    data = json.loads(path.read_text())
    index = check_ltms([ROOT / "ltm"]).index
    world, errors = parse_world(str(path), data["world"], kind, None)
    vocabulary = kind.vocabulary_for(world)
    specs, more = TABLETOP.parse_subtasks(
        str(path), data["subtasks"], index, vocabulary,
        lambda k, label: registry.senses(k, label, vocabulary), world=world,
    )  # fmt: skip
    plans = [p.root if isinstance(p, Plan) else None for p in compile_subtasks(index, specs)]
    return specs, errors + more + check_tasks(str(path), world, specs, plans)


def lines(report: ScenarioReport) -> list[tuple[str, str, str, str]]:
    return [(p.file, p.node, p.path, p.message) for p in report.errors]


def test_a_pick_of_an_object_too_wide_or_too_tall_is_an_error_at_the_subtask(tmp_path: Path) -> None:
    objects = [
        CUBE,
        {"name": "wide", "size": [0.1, 0.08, 0.05], "position": [0.3, 0.2], "target": [0.3, -0.3]},
        {"name": "tall", "shape": "cylinder", "radius": 0.02, "height": 0.14, "position": [0.5, 0.25],
         "target": [0.5, -0.3]},
        {"name": "slab", "size": [0.1, 0.08, 0.05], "position": [0.18, 0.25]},  # its push clear of wide
    ]  # fmt: skip
    subtasks = [
        task("sort cube", "sort_box_root", box="cube"),
        task("sort wide", "sort_box_root", box="wide"),
        task("sort tall", "sort_box_root", box="tall"),
        task("push slab", "push_into_root", a="slab", r="zone"),  # pushing a wide one is fine
    ]
    path = write(tmp_path, objects, subtasks)
    s = str(path)
    assert lines(check(path)) == [
        (s, "sort tall", "subtasks[2]",
         "picks 'tall', 0.140 m tall: the hand grasps objects at most 0.12 m tall"),
        (s, "sort wide", "subtasks[1]",
         "picks 'wide', 0.080 m wide: the hand grasps at most 0.07 m (push it instead)"),
    ]  # fmt: skip


def test_a_stack_on_a_smaller_top_or_on_itself_is_an_error(tmp_path: Path) -> None:
    objects = [
        CUBE,
        {"name": "big", "size": 0.07, "position": [0.3, 0.2]},
        {"name": "can", "shape": "cylinder", "radius": 0.03, "height": 0.05, "position": [0.3, -0.2]},
        {"name": "plate", "size": [0.09, 0.06, 0.02], "position": [0.5, 0.25]},
    ]
    subtasks = [
        task("big on cube", "stack_root", a="big", b="cube"),
        task("cube on cube", "stack_root", a="cube", b="cube"),
        task("cube on can", "stack_root", a="cube", b="can"),  # a 7.1 cm diagonal on a 6 cm disc
        task("can on plate", "stack_root", a="can", b="plate"),  # 6 cm across on 6 cm: fits
        task("cube on plate", "stack_root", a="cube", b="plate"),
    ]
    path = write(tmp_path, objects, subtasks)
    s = str(path)
    assert lines(check(path)) == [
        (s, "big on cube", "subtasks[0]",
         "puts 'big' (0.070 x 0.070 m) on 'cube', whose top (0.050 x 0.050 m) is smaller"),
        (s, "cube on can", "subtasks[2]",
         "puts 'cube' (0.050 x 0.050 m) on 'can', whose top (0.060 m across) is smaller"),
        (s, "cube on cube", "subtasks[1]", "places 'cube' on itself"),
        (s, "cube on cube", "subtasks[1].post[0]", "'cube on cube': an object cannot be on itself"),
        (s, "cube on plate", "subtasks[4].post[0]",
         "'cube on plate' cannot hold with 'can on plate' (subtasks[3].post[0]): 'plate''s top holds one "
         "object ('place A on B' centres each on it, so 'cube' and 'can' would take the same spot)"),
    ]  # fmt: skip


def test_a_push_goes_into_a_region_not_a_container(tmp_path: Path) -> None:
    path = write(tmp_path, [CUBE], [task("push cube", "push_into_root", a="cube", r="bin")])
    assert lines(check(path)) == [
        (str(path), "push cube", "subtasks[0]",
         "pushes 'cube' into container 'bin': push goes into a region (place 'cube' in it)"),
    ]  # fmt: skip


def test_placing_an_object_without_a_target_is_an_error_twice_located(tmp_path: Path) -> None:
    objects = [CUBE, {"name": "loose", "position": [0.3, 0.2]}]
    path = write(tmp_path, objects, [task("sort loose", "sort_box_root", box="loose")])
    s = str(path)
    assert lines(check(path)) == [
        (s, "sort loose", "subtasks[0]",
         "places 'loose' on its target, but it has none (give world.objects[1].target)"),
        (s, "sort loose", "subtasks[0].post[0]",
         "'loose placed': 'loose' has no target (give world.objects[1].target)"),
    ]  # fmt: skip


def test_more_objects_bound_for_a_container_or_region_than_fit(tmp_path: Path) -> None:
    objects = [
        {"name": f"c{i}", "position": [0.3 + 0.07 * i, 0.2], "target": [0.3 + 0.07 * i, -0.3]}
        for i in range(8)
    ]
    subtasks = [task(f"bin c{i}", "put_in_root", a=f"c{i}", c="bin") for i in range(5)]
    subtasks += [
        {"name": "zone c5", "template": "sort_box_root", "bind": {"box": "c5"}, "post": ["c5 in zone"]}
    ]
    subtasks += [
        {
            "name": f"zone c{i}",
            "template": "sort_box_root",
            "bind": {"box": f"c{i}"},
            "post": [f"c{i} in zone"],
        }
        for i in (6, 7)
    ]
    path = write(tmp_path, objects, subtasks)
    s = str(path)
    assert lines(check(path)) == [
        (
            s,
            "bin",
            "world.containers[0]",
            "5 objects are bound for it (c0, c1, c2, c3, c4), but only 4 fit: no room left for c4 (its "
            "inner floor is 0.180 x 0.180 m and would have to be at least 0.210 x 0.210 m, a container of "
            "size [0.230, 0.230, 0.080], with room for the fingers and the palm)",
        ),
    ]  # the 0.20 x 0.15 m zone takes its three: nothing is lowered between walls there
    # four fit the bin: the fourth let go over its neighbours as a drop (the simulator fits four too:
    # bench/capacity.json); before, the fingers had to come down between them and only three fitted
    path = write(tmp_path, objects, subtasks[:4])
    assert lines(check(path)) == []
    # two fit the bin, two the zone
    path = write(tmp_path, objects, subtasks[:2] + subtasks[5:7])
    assert parsed(path)[1] == []


def test_an_unknown_condition_among_many_lists_the_patterns_and_the_names(tmp_path: Path) -> None:
    objects = [CUBE, {"name": "other", "position": [0.3, 0.2]}, {"name": "third", "position": [0.2, -0.2]}]
    subtasks = [
        {"name": "sort cube", "template": "sort_box_root", "bind": {"box": "cube"}, "post": ["xyzzy"]}
    ]
    path = write(tmp_path, objects, subtasks)
    (problem,) = check(path).errors
    assert (problem.node, problem.path) == ("sort cube", "subtasks[0].post[0]")
    assert problem.message == (
        "'xyzzy' is not a sensed condition (sensed: {a} picked, {a} placed, {a} on {b}, {a} in {c}, "
        "{a} present, gripper empty; objects: cube, other, third; containers: bin; regions: zone)"
    )


def test_disturbances_that_spawn_remove_and_move_are_checked(tmp_path: Path) -> None:
    objects = [
        CUBE,
        {"name": "late", "position": [0.3, 0.2], "present": False},
        {"name": "never", "position": [0.3, -0.2], "present": False},
    ]
    disturbances = [
        {"at": 1.0, "spawn": "late", "to": [0.3, 0.25, 0.025]},
        {"at": 1.0, "spawn": "cube"},
        {"at": 2.0, "remove": "never"},
        {"at": 2.0, "move": "late"},
        {"at": 3.0, "remove": "late", "to": [0.3, 0.2, 0.025]},
        {"at": 3.0, "knock": "never"},
        {"at": 3.0, "move": "cube", "remove": "cube"},
    ]
    path = write(
        tmp_path, objects, [task("sort cube", "sort_box_root", box="cube")], disturbances=disturbances
    )
    s = str(path)
    # exactly one of move, knock, spawn, remove (the schema's); the checks beyond it run on the rest
    assert (s, "", "disturbances[6]", "needs exactly one of move, knock, spawn, remove") in lines(check(path))
    path = write(
        tmp_path, objects, [task("sort cube", "sort_box_root", box="cube")], disturbances=disturbances[:6]
    )
    assert lines(check(path)) == [
        (s, "cube", "disturbances[1].spawn",
         "'cube' is in the scene from the start (a spawned object has \"present\": false)"),
        (s, "late", "disturbances[3].move", "a move needs a 'to': where the object goes"),
        (s, "late", "disturbances[4].to", "a remove takes no 'to': the object leaves the scene"),
        (s, "never", "disturbances[2].remove",
         "'never' never appears: it is not present and no disturbance spawns it"),
        (s, "never", "disturbances[5].knock",
         "'never' never appears: it is not present and no disturbance spawns it"),
    ]  # fmt: skip
    path = write(tmp_path, objects[:2], [task("sort cube", "sort_box_root", box="cube")],
                 disturbances=[disturbances[0], {"at": 3.0, "remove": "late"}])  # fmt: skip
    report = check(path)
    assert report.errors == [] and report.scenario is not None
    assert report.scenario.disturbances == (
        Disturbance("spawn", "late", (0.3, 0.25, 0.025), at=1.0),
        Disturbance("remove", "late", None, at=3.0),
    )


def test_the_default_stimulus_object_is_the_first_bound_object(tmp_path: Path) -> None:
    objects = [CUBE, {"name": "base", "position": [0.3, 0.2]}]
    subtasks = [
        task("stack", "stack_root", a="cube", b="base"),
        task("bin", "put_in_root", c="bin", a="cube"),  # the first binding that names an object
    ]
    specs, errors = parsed(write(tmp_path, objects, subtasks))
    assert errors == []
    assert [st.stimulus for st in specs] == [
        Stimulus("gripper_distance", "cube"),
        Stimulus("gripper_distance", "cube"),
    ]


def test_goal_distance_reads_the_value_of_the_first_goal_about_its_object(tmp_path: Path) -> None:
    objects = [CUBE, {"name": "base", "position": [0.3, 0.2]}]
    goal = {"kind": "goal_distance"}
    subtasks = [
        {**task("sort", "sort_box_root", box="cube"), "stimulus": goal},
        {**task("stack", "stack_root", a="cube", b="base"), "stimulus": goal},
        {**task("bin", "put_in_root", c="bin", a="cube"), "stimulus": {**goal, "theta_max": 0.5}},
        {**task("base", "put_in_root", a="base", c="zone"), "post": ["base in zone", "cube in bin"],
         "stimulus": {"kind": "goal_distance", "object": "cube"}},
    ]  # fmt: skip
    specs, errors = parsed(write(tmp_path, objects, subtasks))
    assert errors == []
    assert [st.stimulus for st in specs] == [
        Stimulus("goal_distance", "cube", key="distance cube to target"),
        Stimulus("goal_distance", "cube", key="distance cube to base"),
        Stimulus("goal_distance", "cube", theta_max=0.5, key="distance cube to bin"),
        Stimulus("goal_distance", "cube", key="distance cube to bin"),
    ]


def test_goal_distance_without_a_goal_about_its_object_is_an_error(tmp_path: Path) -> None:
    objects = [CUBE, {"name": "base", "position": [0.3, 0.2]}]
    goal = {"kind": "goal_distance"}
    subtasks = [
        {**task("sort", "sort_box_root", box="cube"), "stimulus": {**goal, "object": "base"}},
        {**task("odd", "sort_box_root", box="cube"), "stimulus": {**goal, "object": "nobody"}},
        {**task("keyed", "sort_box_root", box="cube"), "stimulus": {**goal, "key": "distance cube"}},
    ]
    path = write(tmp_path, objects, subtasks)
    s = str(path)
    assert lines(check(path)) == [
        (s, "keyed", "subtasks[2].stimulus.key",
         "only the 'value' stimulus reads a key, not 'goal_distance'"),
        (s, "odd", "subtasks[1].stimulus.object", "no object 'nobody' in the world"),
        (s, "sort", "subtasks[0].stimulus",
         "goal_distance needs a postcondition about 'base': 'base placed', 'base on B' or 'base in C'"),
    ]  # fmt: skip


def test_an_object_a_subtask_takes_out_frees_its_room_and_one_that_stays_is_named(tmp_path: Path) -> None:
    small = {"name": "small", "position": [0.4, -0.36], "size": [0.16, 0.16, 0.06]}  # one cube's room
    other = {"name": "other", "position": [0.4, 0.36], "size": [0.28, 0.28, 0.06]}
    x = {"name": "x", "position": [0.4, -0.36]}
    p = {"name": "p", "position": [0.5, 0.1]}
    leaves = [
        task("x in other", "put_in_root", a="x", c="other"),
        {**task("p in small", "put_in_root", a="p", c="small"), "pre": ["x in other"]},
    ]
    path = write(tmp_path, [x, p], leaves, containers=[small, other])
    assert lines(check(path)) == []
    stays = [task("p in small", "put_in_root", a="p", c="small")]  # nothing takes x out
    path = write(tmp_path, [x, p], stays, containers=[small, other])
    assert lines(check(path)) == [
        (str(path), "small", "world.containers[0]",
         "1 object is bound for it (p), but only 0 fit beside x, which starts there and no subtask takes "
         "out: no room left for p (its inner floor is 0.140 x 0.140 m and would have to be at least 0.160 x "
         "0.160 m, a container of size [0.180, 0.180, 0.060], with room for the fingers and the palm)"),
    ]  # fmt: skip


def test_a_bin_partly_beyond_reach_names_the_limit_not_its_size(tmp_path: Path) -> None:
    cubes = [{"name": f"c{i}", "position": [0.35 + 0.07 * i, 0.2]} for i in range(3)]
    # 2 cm farther than it was: at [0.36, -0.74] the third cube now fits, let go over its neighbours
    far_bin = {"name": "bin", "position": [0.36, -0.76], "size": [0.2, 0.2, 0.06]}
    subtasks = [task(f"bin c{i}", "put_in_root", a=f"c{i}", c="bin") for i in range(3)]
    path = write(tmp_path, cubes, subtasks, containers=[far_bin])
    room = [line for line in lines(check(path, "sim")) if line[2] == "world.containers[0]"]
    assert room == [
        (str(path), "bin", "world.containers[0]",
         "3 objects are bound for it (c0, c1, c2), but only 2 fit within the robot's reach: no room left for "
         "c2 (where c2 would go, [0.390, -0.780, 0.035], is 0.872 m from the base's axis and 0.035 m above "
         "the base: a top-down grasp there at yaw 0 degrees has no arm pose that reaches it with the hand "
         "pointing down)"),
    ]  # fmt: skip
    assert lines(check(path, "instant")) == []  # the instant world has no reach: room for all three


def test_a_push_needs_a_centimetre_more_from_the_edges_than_a_place(tmp_path: Path) -> None:
    dock = {"dock": {"low": [0.40, 0.15], "high": [0.55, 0.30]}}  # 15 cm square
    push = [task("push", "push_into_root", a="box", r="dock")]
    box = {"name": "box", "size": [0.1, 0.1, 0.04], "position": [0.35, -0.2]}
    no_bin: list[dict[str, Any]] = []  # the palm, 21.6 cm across the push, would sweep over BIN's wall
    assert lines(check(write(tmp_path, [box], push, regions=dock, containers=no_bin), "sim")) == []
    slab = {**box, "size": [0.12, 0.12, 0.04]}  # 1.5 cm a side: a push stops within a centimetre
    path = write(tmp_path, [slab], push, regions=dock, containers=no_bin)
    assert lines(check(path, "sim")) == [
        (str(path), "dock", "world.regions.dock",
         "1 object is bound for it (box), but only 0 fit: no room left for box (it is 0.150 x 0.150 m and "
         "would have to be at least 0.160 x 0.160 m)"),
    ]  # fmt: skip


# -- a push that would carry something along (issue 25) ----------------------------------------------

SLAB: dict[str, Any] = {"name": "slab", "size": [0.1, 0.08, 0.04], "position": [0.25, 0.1]}
CAN: dict[str, Any] = {
    "name": "can",
    "shape": "cylinder",
    "radius": 0.02,
    "height": 0.08,
    "position": [0.25, 0.22],
}


def test_a_push_whose_every_straight_line_meets_another_object_is_an_error_naming_it(tmp_path: Path) -> None:
    """zone is 20 cm wide, the palm 21.6 cm across the push: every push into it meets the can."""
    path = write(tmp_path, [SLAB, CAN], [task("push slab", "push_into_root", a="slab", r="zone")])
    assert lines(check(path)) == [
        (str(path), "push slab", "subtasks[0]", PUSH_MEETS + "(move can out of the way, or start 'slab' "
         "where its push is clear)"),
    ]  # fmt: skip


def test_a_push_meeting_an_object_another_subtask_moves_must_wait_for_it(tmp_path: Path) -> None:
    push = task("push slab", "push_into_root", a="slab", r="zone")
    subtasks = [push, task("can into bin", "put_in_root", a="can", c="bin")]
    path = write(tmp_path, [SLAB, CAN], subtasks)
    assert lines(check(path)) == [
        (str(path), "push slab", "subtasks[0]", PUSH_MEETS + "(make it wait until can has been moved "
         "('can into bin' moves can: add its postcondition to \"pre\"))"),
    ]  # fmt: skip
    push["pre"] = ["can in bin"]
    assert lines(check(write(tmp_path, [SLAB, CAN], subtasks))) == []


PUSH_MEETS = (
    "pushes 'slab' from [0.250, 0.100, 0.020] into 'zone', but no free spot there is clear of what stands on "
    "the table along a straight push: toward the nearest, [0.250, 0.370, 0.020], 'slab' or the hand would "
    "meet 'can' "
)


def test_a_push_whose_hand_would_come_down_on_an_object_is_an_error_naming_it(tmp_path: Path) -> None:
    """The hand comes down 3 cm behind the slab (the agreement benchmark's seed 50 knocked a can off the
    table there): a tall can 13 cm behind the slab's centre is under the palm then, though clear of it
    once the fingers touch the slab. 2 cm farther back it is clear all the way."""
    behind = {**CAN, "position": [0.25, -0.03]}
    push = [task("push slab", "push_into_root", a="slab", r="zone")]
    path = write(tmp_path, [SLAB, behind], push)
    assert lines(check(path)) == [
        (str(path), "push slab", "subtasks[0]", PUSH_MEETS + "(move can out of the way, or start 'slab' "
         "where its push is clear)"),
    ]  # fmt: skip
    farther = {**CAN, "position": [0.25, -0.05]}
    assert lines(check(write(tmp_path, [SLAB, farther], push))) == []
