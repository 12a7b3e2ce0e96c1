"""The sim kind's checks before any physics: reach (naming the limit), room in containers and regions,
the physics rate. Pure Python: no pybullet."""

from __future__ import annotations

import subprocess
import sys

import pytest

from rbt_cli.sim.kind import check, default_config
from rbt_cli.tabletop.config import ContainerConfig, TabletopObject
from rbt_cli.tabletop.reach import reach_problem
from rbt_cli.tabletop.vocabulary import COLORS
from rbt_cli.worlds.base import Region


def cube(name: str, x: float, y: float, size: float = 0.05) -> TabletopObject:
    return TabletopObject(name, (x, y, size / 2), size=size, color=COLORS["red"])


def problems(**kw: object) -> list[tuple[str, str]]:
    return [(p.path, p.message) for p in check(default_config(**kw))]


def test_the_default_scene_passes() -> None:
    assert problems() == []


def test_reach_problems_name_the_limit() -> None:
    assert reach_problem((0.5, 0.0, 0.025)) is None
    assert reach_problem((0.95, 0.0, 0.025)) == (
        "0.950 m from the base's axis and 0.025 m above the base: farther than the arm reaches pointing "
        "down (the map stops at 0.90 m out and 0.70 m up)"
    )
    assert reach_problem((0.1, 0.0, 0.025)) == (
        "0.100 m from the base's axis and 0.025 m above the base: a top-down grasp there puts joint 2 "
        "(the shoulder) at its lower limit (-1.83 rad)"
    )


def test_objects_and_targets_out_of_reach() -> None:
    far = TabletopObject("far", (0.9, 0.0, 0.025), (0.1, 0.0, 0.025), color=COLORS["red"])
    assert problems(objects=(far,)) == [
        (
            "objects[0].position",
            "[0.900, 0.000, 0.025] is beyond the Panda's reach from its base at [0.000, 0.000, 0.000]: "
            "0.900 m from the base's axis and 0.025 m above the base: a top-down grasp there has no arm "
            "pose that reaches it with the hand pointing down",
        ),
        (
            "objects[0].target",
            "[0.100, 0.000, 0.025] is beyond the Panda's reach from its base at [0.000, 0.000, 0.000]: "
            "0.100 m from the base's axis and 0.025 m above the base: a top-down grasp there puts joint 2 "
            "(the shoulder) at its lower limit (-1.83 rad)",
        ),
    ]


def test_a_container_out_of_reach_and_one_without_room() -> None:
    objects = (cube("a", 0.45, 0.1),)
    far = ContainerConfig("far", (0.95, 0.0), (0.2, 0.2, 0.06))
    tiny = ContainerConfig("tiny", (0.5, -0.3), (0.07, 0.07, 0.05))  # 5 cm inside: no room even to drop
    got = problems(objects=objects, containers=(far, tiny))
    assert [path for path, _ in got] == ["containers[0].position", "containers[1]"]
    assert got[0][1] == (
        "no spot for a (the smallest object) in this container within the Panda's reach, even empty: the "
        "nearest, [0.890, -0.060, 0.035], is 0.892 m from the base's axis and 0.035 m above the base: a "
        "top-down grasp there at yaw 0 degrees has no arm pose that reaches it with the hand pointing down"
    )
    assert got[1][1] == (
        "no room for a (0.050 x 0.050 m, the smallest object) in this container, even empty: its inner floor "
        "is 0.050 x 0.050 m and would have to be at least 0.060 x 0.060 m"
    )


def test_a_container_whose_centre_is_beyond_reach_but_its_near_side_is_not() -> None:
    # the skills put objects on free spots within reach (the nearest first): the centre's reach is
    # not the question (the agreement benchmark's bins past the boundary reached their goal)
    objects = (cube("a", 0.45, 0.1),)
    edge = ContainerConfig("edge", (0.0, 0.86), (0.2, 0.2, 0.06))
    assert reach_problem((0.0, 0.86, 0.035)) is not None
    assert problems(objects=objects, containers=(edge,)) == []


def test_a_region_whose_reachable_part_is_too_small() -> None:
    objects = (cube("a", 0.45, 0.1), cube("b", 0.45, -0.3))
    half_out = Region((0.80, -0.05), (1.0, 0.05))  # mostly beyond reach: what is left is too small
    taken = Region((0.40, -0.35), (0.50, -0.25))  # b fills it: only a problem if more is bound for it
    got = problems(
        objects=objects, regions={"out": half_out, "taken": taken, "ok": Region((0.3, 0.2), (0.5, 0.35))}
    )
    assert [path for path, _ in got] == ["regions.out"]
    assert got == [
        (
            "regions.out",
            "no spot for a (the smallest object) in this region within the Panda's reach, even empty: the "
            "nearest, [0.835, -0.015, 0.025], is 0.835 m from the base's axis and 0.025 m above the base: "
            "a top-down grasp there at yaw 0 degrees has no arm pose that reaches it with the hand pointing "
            "down",
        )
    ]  # the limit it breaks, not its size


def test_the_physics_rate_is_still_checked() -> None:
    assert problems(tick_hz=70.0) == [
        ("tick_hz", "physics_hz / tick_hz must be a whole number >= 1, got 3.42857 (240 / 70 Hz)")
    ]


def test_the_simulator_ticks_only_at_the_rates_its_skills_are_measured_at(tmp_path) -> None:  # type: ignore[no-untyped-def]
    import json
    from pathlib import Path

    from rbt_cli.builtin import builtin_registry
    from rbt_cli.scenario import check_scenario

    assert problems(tick_hz=15.0) == [
        (
            "tick_hz",
            "the simulator ticks at 20-240 Hz (the rates its skills are measured at), not 15 (240 / 15 Hz)",
        )
    ]
    root = Path(__file__).resolve().parents[2]
    doc = json.loads((root / "scenarios/case1.json").read_text())
    doc["ltm"] = str(root / "ltm")
    doc["world"].update(physics_hz=960, skill_timeout_s=1, place_tolerance=1e-6)
    path = tmp_path / "s.json"
    path.write_text(json.dumps(doc))
    said = [(p.path, p.message) for p in check_scenario(path, builtin_registry()).errors]
    assert said == [
        ("world.physics_hz", "960 is greater than the maximum of 480"),
        ("world.place_tolerance", "1e-06 is less than the minimum of 0.001"),
        ("world.skill_timeout_s", "1 is less than the minimum of 5"),
    ]
    doc["world"].update(tick_hz=15, physics_hz=240, skill_timeout_s=5, place_tolerance=0.001)
    path.write_text(json.dumps(doc))  # a rate the instant world may tick at
    assert check_scenario(path, builtin_registry(), kind="instant").errors == []


@pytest.mark.slow
def test_the_kind_does_not_import_pybullet() -> None:
    code = "import sys, rbt_cli.sim.kind; rbt_cli.sim.kind.check(rbt_cli.sim.kind.default_config()); "
    code += "print('pybullet' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_a_gripper_start_inside_the_table_or_out_of_reach_is_an_error() -> None:
    inside = (
        "is inside the table: z must be at least {z} (table_height + 0.013 m: the fingertips reach 1.1 cm "
        "below the grasp point)"
    )
    assert problems(gripper_start=(0.3, 0.0, -0.2)) == [
        ("gripper_start", "[0.300, 0.000, -0.200] " + inside.format(z="0.013"))
    ]
    assert problems(gripper_start=(0.3, 0.0, 0.0)) == [
        ("gripper_start", "[0.300, 0.000, 0.000] " + inside.format(z="0.013"))
    ]
    assert problems(gripper_start=(0.3, 0.0, 0.2), table_height=0.2) == [
        ("gripper_start", "[0.300, 0.000, 0.200] " + inside.format(z="0.213"))
    ]
    assert problems(gripper_start=(0.3, 0.0, 0.02)) == []  # just above the table top
    assert problems(gripper_start=(1.5, 0.0, 0.45)) == [
        (
            "gripper_start",
            "[1.500, 0.000, 0.450] is beyond the Panda's reach from its base at [0.000, 0.000, 0.000]: "
            "1.500 m from the base's axis and 0.450 m above the base: farther than the arm reaches "
            "pointing down (the map stops at 0.90 m out and 0.70 m up)",
        )
    ]
