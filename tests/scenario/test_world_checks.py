"""SPEC §5 scenes checked before physics: shapes, containers and regions parsed into the world
configuration; objects and targets that overlap, lie inside the table or a wall, or float; names used
twice. Every problem is one located line (file, node, JSON path, message), and every one is reported."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from rbt_cli.builtin import builtin_registry
from rbt_cli.scenario import ScenarioReport, check_scenario
from rbt_cli.tabletop import geometry
from rbt_cli.tabletop.config import ContainerConfig, TabletopObject
from rbt_cli.tabletop.vocabulary import COLORS
from rbt_cli.worlds.base import Region

ROOT = Path(__file__).resolve().parents[2]
A: dict[str, Any] = {"name": "a", "position": [0.4, 0.0], "target": [0.4, -0.3]}
BIN: dict[str, Any] = {"name": "bin", "position": [0.6, 0.0], "size": [0.2, 0.2, 0.08]}
SORT_A: dict[str, Any] = {"name": "sort a", "template": "sort_box_root", "bind": {"box": "a"}}


def write(tmp_path: Path, objects: list[dict[str, Any]], **world: Any) -> Path:
    """A scenario of these objects (and world fields) whose one subtask sorts object 'a'."""
    subtasks = world.pop("subtasks", [SORT_A])
    disturbances = world.pop("disturbances", [])
    doc = {
        "ltm": str(ROOT / "ltm"),
        "world": {"objects": objects, **world},
        "subtasks": subtasks,
        "disturbances": disturbances,
    }
    path = tmp_path / "s.json"
    path.write_text(json.dumps(doc))
    return path


def check(path: Path, kind: str = "instant") -> ScenarioReport:
    return check_scenario(path, builtin_registry(), kind=kind)


def lines(report: ScenarioReport) -> list[tuple[str, str, str, str]]:
    return [(p.file, p.node, p.path, p.message) for p in report.errors]


def test_the_paper_scenarios_draw_the_layouts_they_drew_before() -> None:
    """Recorded before shapes, containers and the new avoidance landed: the same seed, the same boxes."""
    report = check(ROOT / "scenarios/case2.json", "sim")
    assert report.scenario is not None, report.errors
    blue, green, red = (0.1, 0.25, 0.9, 1.0), (0.1, 0.7, 0.15, 1.0), (0.85, 0.1, 0.1, 1.0)
    assert report.scenario.world.objects == (
        TabletopObject(
            "b_box", (0.551250730936345, 0.2231763158945975, 0.025), (0.4, -0.38, 0.035), color=blue
        ),
        TabletopObject(
            "g_box", (0.47883139026053545, 0.014320552035256645, 0.025), (0.5, -0.38, 0.035), color=green
        ),
        TabletopObject(
            "r_box", (0.3634826755954141, 0.05334755231420729, 0.025), (0.6, -0.38, 0.035), color=red
        ),
    )
    case1 = check(ROOT / "scenarios/case1.json", "sim").scenario
    assert case1 is not None
    assert [(o.position, o.size, o.extent, o.shape, o.mass, o.present) for o in case1.world.objects] == [
        ((0.58, 0.06, 0.025), 0.05, None, "box", 0.1, True),
        ((0.42, -0.02, 0.025), 0.05, None, "box", 0.1, True),
        ((0.55, 0.22, 0.025), 0.05, None, "box", 0.1, True),
    ]
    assert case1.world.containers == () and dict(case1.world.regions) == {}


def test_shapes_containers_and_regions_reach_the_world_config(tmp_path: Path) -> None:
    objects = [
        A,
        {"name": "can", "shape": "cylinder", "radius": 0.03, "height": 0.1, "position": [0.3, 0.2],
         "mass": 0.2, "color": "gray", "present": False},
        {"name": "brick", "size": [0.06, 0.04, 0.03], "position": [0.6, 0.0], "yaw": 0.5},
        {"name": "cube", "size": [0.04, 0.04, 0.04], "position": [0.3, -0.1, 0.02]},
    ]  # fmt: skip
    regions = {
        "zone": {"low": [0.2, 0.3], "high": [0.35, 0.45]},
        "dock": {"low": [0.0, 0.3], "high": [0.1, 0.4]},
    }
    report = check(write(tmp_path, objects, containers=[BIN], regions=regions))
    assert report.errors == [] and report.scenario is not None
    world = report.scenario.world
    a, can, brick, cube = world.objects
    assert a.position == (0.4, 0.0, 0.025) and a.target == (0.4, -0.3, 0.025)  # [x, y]: on the table
    assert (can.shape, can.extent, can.mass, can.present, can.color) == (
        "cylinder", (0.06, 0.06, 0.1), 0.2, False, COLORS["gray"],
    )  # fmt: skip
    assert can.position == (0.3, 0.2, 0.05)
    assert brick.extent == (0.06, 0.04, 0.03) and brick.yaw == 0.5
    assert brick.position == (0.6, 0.0, 0.01 + 0.015)  # [x, y] inside the bin: on its floor
    assert cube.extent is None and cube.size == 0.04  # [s, s, s] is a plain cube
    assert world.containers == (ContainerConfig("bin", (0.6, 0.0), (0.2, 0.2, 0.08), COLORS["gray"]),)
    assert list(world.regions) == ["zone", "dock"]  # declaration order
    assert world.regions["zone"] == Region((0.2, 0.3), (0.35, 0.45))


def test_objects_that_overlap_lie_in_the_table_or_a_wall_or_float_are_each_an_error(tmp_path: Path) -> None:
    objects = [
        A,
        {"name": "b", "position": [0.43, 0.0]},  # 3 cm from a: 2 cm into it
        {"name": "c", "position": [0.5, 0.0]},  # across the bin's wall
        {"name": "d", "position": [0.3, 0.2, 0.01]},
        {"name": "e", "position": [0.3, -0.2, 0.1]},
        {"name": "f", "position": [0.4, 0.0, 0.075]},  # on top of a: fine
        {"name": "g", "position": [0.6, 0.0, 0.025]},  # in the bin, through its floor
    ]
    path = write(tmp_path, objects, containers=[BIN])
    s = str(path)
    assert lines(check(path)) == [
        (s, "b", "world.objects[1].position", "overlaps 'a' at [0.400, 0.000, 0.025]"),
        (s, "c", "world.objects[2].position", "is inside the wall of container 'bin'"),
        (s, "d", "world.objects[3].position",
         "is inside the table: z must be at least 0.025 (table_height + half its height)"),
        (s, "e", "world.objects[4].position",
         "is airborne: at z 0.100 it rests on nothing (on the table z is 0.025)"),
        (s, "g", "world.objects[6].position",
         "is inside the floor of container 'bin': z must be at least 0.035"),
    ]  # fmt: skip


def test_the_table_height_counts(tmp_path: Path) -> None:
    path = write(tmp_path, [{**A, "position": [0.4, 0.0, 0.525]}, {"name": "b", "position": [0.3, 0.2, 0.5]}],
                 table_height=0.5, gripper_start=[0.3, 0.0, 0.9])  # fmt: skip
    assert lines(check(path)) == [
        (str(path), "b", "world.objects[1].position",
         "is inside the table: z must be at least 0.525 (table_height + half its height)"),
    ]  # fmt: skip


def test_bad_targets_are_located_errors(tmp_path: Path) -> None:
    objects = [
        A,
        {"name": "b", "position": [0.3, 0.2], "target": [0.4, -0.3, 0.025]},  # a's target
        {"name": "c", "position": [0.3, -0.2], "target": [0.5, 0.05]},  # in the bin's wall
        {"name": "d", "position": [0.2, 0.2], "target": [0.2, -0.3, 0.2]},
        {"name": "e", "position": [0.2, -0.1], "target": [0.4, -0.3, 0.075]},  # on a's target: fine
    ]
    path = write(tmp_path, objects, containers=[BIN])
    s = str(path)
    assert lines(check(path)) == [
        (s, "b", "world.objects[1].target",
         "shares its target with 'a' ([0.400, -0.300, 0.025]); each box needs its own spot"),
        (s, "c", "world.objects[2].target", "is inside the wall of container 'bin'"),
        (s, "d", "world.objects[3].target",
         "is airborne: at z 0.200 it rests on nothing (on the table z is 0.025)"),
    ]  # fmt: skip


def test_names_are_unique_across_objects_containers_and_regions(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        [A],
        containers=[{**BIN, "name": "a"}],
        regions={"a": {"low": [0.0, 0.3], "high": [0.1, 0.4]}},
    )
    s = str(path)
    assert lines(check(path)) == [
        (s, "a", "world.containers[0].name", "the name 'a' is already used by world.objects[0]"),
        (s, "a", "world.regions.a", "the name 'a' is already used by world.objects[0]"),
    ]


def test_containers_apart_and_regions_the_right_way_round(tmp_path: Path) -> None:
    path = write(
        tmp_path, [A], containers=[BIN, {**BIN, "name": "bin2", "position": [0.7, 0.1]}],
        regions={"zone": {"low": [0.3, 0.4], "high": [0.2, 0.5]}},
    )  # fmt: skip
    s = str(path)
    assert lines(check(path)) == [
        (s, "bin2", "world.containers[1].position", "overlaps container 'bin' at [0.600, 0.000]"),
        (s, "zone", "world.regions.zone", "low [0.300, 0.400] must be below high [0.200, 0.500] in x and y"),
    ]


def test_a_shape_reads_only_its_own_fields(tmp_path: Path) -> None:
    objects = [
        A,
        {"name": "can", "shape": "cylinder", "size": 0.05, "position": [0.3, 0.2]},
        {"name": "box", "radius": 0.02, "height": 0.05, "position": [0.3, -0.2]},
        {"name": "slab", "size": [0.2, 0.16, 0.03], "position": [0.6, 0.2]},
    ]
    path = write(tmp_path, objects)
    s = str(path)
    assert lines(check(path)) == [
        (s, "box", "world.objects[2].height", "a box has no height (give size: an edge or [sx, sy, sz])"),
        (s, "box", "world.objects[2].radius", "a box has no radius (give size: an edge or [sx, sy, sz])"),
        (s, "can", "world.objects[1].size", "a cylinder has no size (give radius and height)"),
        (s, "slab", "world.objects[3].size",
         "is 0.160 m at its narrowest: at most 0.15 m (wider cannot be pushed)"),
    ]  # fmt: skip


def test_schema_bounds_and_colours_say_what_is_allowed(tmp_path: Path) -> None:
    objects = [
        {**A, "color": "pinkish"},
        {"name": "b", "position": [0.3, 0.2], "size": 0.2, "mass": 2},
        {"name": "c", "position": [0.3]},
    ]
    path = write(tmp_path, objects, containers=[{**BIN, "color": "blu"}])
    s, names = str(path), ", ".join(COLORS)
    assert lines(check(path)) == [
        (s, "bin", "world.containers[0].color", f'"blu" is not one of {names} (did you mean \'blue\'?)'),
        (s, "a", "world.objects[0].color", f'"pinkish" is not one of {names}'),
        (s, "b", "world.objects[1].mass", "2 is greater than the maximum of 0.5"),
        (s, "b", "world.objects[1].size",
         "must be an edge from 0.02 to 0.15 m, or [sx, sy, sz] "
         "(sides from 0.02 to 0.3 m, the height at most 0.15 m) (0.2 is greater than the maximum of 0.15)"),
        (s, "c", "world.objects[2].position", 'must be [x, y, z], [x, y] (resting on the table) or "random"'),
    ]  # fmt: skip


def test_random_positions_keep_clear_of_everything_fixed_with_their_own_footprints(tmp_path: Path) -> None:
    cans = [
        {"name": f"can{i}", "shape": "cylinder", "radius": 0.06, "height": 0.1, "position": "random"}
        for i in range(3)
    ]
    fixed = {"name": "a", "position": [0.45, 0.1], "target": [0.5, 0.2]}
    regions = {"zone": {"low": [0.35, -0.1], "high": [0.45, 0.0]}}
    bin_ = {"name": "bin", "position": [0.56, -0.06], "size": [0.18, 0.18, 0.05]}
    region = {"low": [0.3, -0.15], "high": [0.65, 0.35]}
    for seed in range(8):
        path = write(tmp_path, [fixed, *cans], region=region, regions=regions, containers=[bin_], seed=seed)
        report = check(path, "sim")
        assert report.errors == [] and report.scenario is not None, report.errors
        world = report.scenario.world
        a, *drawn = world.objects
        for o in drawn:
            f = geometry.footprint(o)
            assert o.position[2] == 0.05
            assert geometry.gap(f, geometry.footprint(a)) >= geometry.FINGER_ROOM
            assert geometry.gap(f, geometry.footprint(a, a.target)) >= geometry.FINGER_ROOM
            assert geometry.gap(f, geometry.container_rect(world.containers[0])) >= geometry.FINGER_ROOM
            zone = world.regions["zone"]
            assert geometry.gap(f, geometry.Footprint(geometry.centre_of(zone), (0.05, 0.05))) >= 0
            for q in drawn:
                if q is not o:  # 12 cm across: more than the paper's 10 cm between centres
                    assert math.dist(o.position[:2], q.position[:2]) >= 0.12 + geometry.FINGER_ROOM - 1e-9


def test_a_random_scene_that_does_not_fit_is_one_error(tmp_path: Path) -> None:
    cans = [{"name": f"can{i}", "shape": "cylinder", "radius": 0.07, "height": 0.1, "position": "random"}
            for i in range(3)]  # fmt: skip
    path = write(tmp_path, [A, *cans], region={"low": [0.3, 0.1], "high": [0.5, 0.3]})
    assert [(p.path, p.message.split(":")[0]) for p in check(path).errors] == [
        ("world.region", "cannot place 3 objects in the region")
    ]
