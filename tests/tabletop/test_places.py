"""The one placement planner (:mod:`rbt_cli.tabletop.places`, SPEC §6), in pure Python: the finger
pads where they open, a spot and a hand yaw chosen together, what the bins of the README take, and
the instant world putting things where validate's packing says."""

from __future__ import annotations

import math

import pytest

from rbt_cli.tabletop import geometry, places, reach, vocabulary
from rbt_cli.tabletop.config import ContainerConfig, TabletopConfig, TabletopObject
from rbt_cli.tabletop.instant import InstantWorld
from rbt_cli.worlds.base import Region

BIN_AT = (0.45, -0.3)


def _scene(side: float, n: int, can: bool = False) -> tuple[TabletopConfig, tuple[TabletopObject, ...]]:
    """A bin ``side`` square (walls 6 cm) and ``n`` 5 cm cubes (``can``: cylinders 5 cm across, 7 cm tall)."""
    shape, extent = ("cylinder", (0.05, 0.05, 0.07)) if can else ("box", (0.05, 0.05, 0.05))
    objects = tuple(
        TabletopObject(
            f"o{i}", (0.35 + 0.06 * (i % 4), 0.05 + 0.07 * (i // 4), 0.025), shape=shape, extent=extent
        )
        for i in range(n)
    )
    return TabletopConfig(objects, containers=(ContainerConfig("bin", BIN_AT, (side, side, 0.06)),)), objects


def test_the_fingers_open_to_the_width_plus_a_centimetre_a_side_within_8_cm() -> None:
    assert places.opening(0.05) == pytest.approx(0.035)
    assert places.opening(0.03) == pytest.approx(0.025)
    assert places.opening(0.07) == pytest.approx(0.04)  # (0.08 - 0.07) / 2 a side: the hand's 8 cm


@pytest.mark.slow
@pytest.mark.parametrize(("size", "cubes", "cans"), [(0.20, 4, 6), (0.28, 10, 12)])
def test_what_the_readme_bins_take(size: float, cubes: int, cans: int) -> None:
    """validate's figures, allowing each put object to settle a few millimetres off its spot (the
    simulator's, measured: the same)."""
    for can, count in ((False, cubes), (True, cans)):
        config, objects = _scene(size, 16, can=can)
        packed = places.pack(config, objects, "bin", slack=places.SETTLE_ERROR)
        assert sum(p is not None for p in packed) == count


def test_a_spot_by_a_wall_closes_the_fingers_along_it_and_keeps_them_inside() -> None:
    config, objects = _scene(0.20, 1)
    (p,) = places.pack(config, objects, "bin")
    assert p is not None
    inner = geometry.container_inner(config.containers[0])
    x0 = inner.low[0]
    assert p.centre[0] - 0.025 - x0 == pytest.approx(places.OBJECT_GAP)  # as near the wall as it may be
    assert p.yaw == pytest.approx(0.0)  # fingers close along y: along the near wall, not into it
    for finger in places.Hand(p.yaw, places.opening(0.05)).fingers(p.centre):
        lo_x, lo_y = (c - e for c, e in zip(finger.centre, places._extent(finger), strict=True))
        assert lo_x >= x0 and lo_y >= inner.low[1] + places.HAND_GAP - 1e-9


def test_a_cuboid_is_set_down_at_a_quarter_turn_of_its_grasp() -> None:
    brick = TabletopObject("brick", (0.4, 0.1, 0.025), extent=(0.04, 0.06, 0.05))
    config = TabletopConfig((brick,), containers=(ContainerConfig("bin", BIN_AT, (0.2, 0.2, 0.06)),))
    grip = places.grip_of(brick)
    assert grip == places.Grip(0.04, math.pi / 2)  # across its narrow side
    p = places.spot(config, brick, "bin", ())
    assert p is not None
    assert abs(math.sin(2 * p.object_yaw)) < 1e-9  # its sides along the bin's
    assert p.object_yaw == pytest.approx(p.yaw + grip.turn)


def test_an_area_too_small_says_how_big_it_would_have_to_be() -> None:
    config, objects = _scene(0.20, 5)
    assert places.needed(config, objects, "bin") == pytest.approx((0.21, 0.21))  # inner: the bin 0.23 m


def test_the_instant_world_puts_things_where_validate_packs_them() -> None:
    config, objects = _scene(0.28, 6)
    promised = places.pack(config, objects, "bin", reach=False)
    world = InstantWorld(config)
    for o in objects:
        assert world.act("pick", {"a": o.name}).state.value == "succeeded"
        assert world.act("place_in", {"a": o.name, "c": "bin"}).state.value == "succeeded"
    for o, p in zip(objects, promised, strict=True):
        assert p is not None
        assert world.states[o.name].position == pytest.approx(p.centre)


def test_a_region_holds_an_object_only_with_its_whole_footprint_inside() -> None:
    box = TabletopObject("box", (0.475, 0.17, 0.02), extent=(0.1, 0.1, 0.04))
    config = TabletopConfig((box,), regions={"dock": Region((0.4, 0.15), (0.55, 0.30))})
    world = InstantWorld(config)
    label = vocabulary.in_("box", "dock")
    world.focus({label}, set())
    assert world.sense().conditions[label] is False  # its centre inside, 3 cm of it out
    world.states["box"].position = (0.475, 0.205, 0.02)
    assert world.sense().conditions[label] is True


def test_a_spot_is_within_reach_at_the_hand_yaw_chosen_with_it() -> None:
    """Close beside the base the arm reaches a top-down grasp at some yaws only: a cube's spot there,
    whose two hand yaws (0 and 90 degrees, each with its half turn) the wrist cannot make, is refused,
    and the message names the yaw."""
    cube = TabletopObject("c", (0.45, 0.1, 0.025))
    # room for one spot: its centre (0.22, -0.1) (not (0.18, -0.15): the way down to it is out of reach
    # at every yaw, rbt_cli.tabletop.reach.APPROACH)
    region = Region((0.185, -0.135), (0.255, -0.065))
    config = TabletopConfig((cube,), regions={"r": region})
    free = places.spot(config, cube, "r", (), hand=False, reach=False)
    assert free is not None and free.centre[:2] == pytest.approx((0.22, -0.1))
    assert reach.reachable(free.centre, config.robot_base)  # at some yaw: not at the cube's
    assert places.spot(config, cube, "r", (), hand=False) is None
    assert places.reach_problem(config, free.centre, free.yaw) == (
        "0.242 m from the base's axis and 0.025 m above the base: a top-down grasp there at yaw 0 degrees "
        "(-24 degrees round the base from +x) needs joint 1 (the base) to turn 3.05 rad, past its limit "
        "of 2.97 rad"
    )
    assert places.reach_problem(config, free.centre, None) is None
    # behind the robot, yaw 0 puts the flange past its limit, its half turn (the same hand) does not
    behind = (-0.25, 0.15, 0.045)
    assert reach.reach_problem(behind, config.robot_base, 0.0) is not None
    assert places.reach_problem(config, behind, 0.0) is None


# -- what a push sweeps (issue 25: the agreement benchmark's pushes that carried others along) -------

SLAB = TabletopObject("slab", (0.45, 0.0, 0.02), extent=(0.1, 0.08, 0.04))


def _standing(*objects: TabletopObject) -> list[tuple[str, places.Obstacle]]:
    return [(o.name, places.resting(o, o.position, o.yaw)) for o in objects]


def _can(name: str, x: float, y: float, height: float) -> TabletopObject:
    return TabletopObject(name, (x, y, height / 2), shape="cylinder", extent=(0.04, 0.04, height))


def test_a_push_meets_what_stands_in_the_objects_path_or_under_the_palm_beside_it() -> None:
    """Pushed 25 cm along +y: a can ahead on the line; a tall can 9 cm beside it (the object passes
    it, the palm, 21.6 cm across the push and 5.5 cm up, does not); a 3 cm can there (under the
    palm); a tall can behind the start, 15 cm beside the line, 30 cm ahead (past the spot)."""
    config = TabletopConfig((SLAB,))
    ahead, beside = _can("ahead", 0.45, 0.15, 0.08), _can("beside", 0.54, 0.12, 0.08)
    low, behind, past = (
        _can("low", 0.54, 0.12, 0.03),
        _can("behind", 0.45, -0.15, 0.08),
        _can("past", 0.45, 0.36, 0.08),
    )
    around = _standing(ahead, beside, low, behind, past)
    assert places.in_the_way(config, SLAB, SLAB.position, 0.0, (0.45, 0.25), around) == ["ahead", "beside"]
    assert (
        places.in_the_way(config, SLAB, SLAB.position, 0.0, (0.45, 0.25), _standing(low, behind, past)) == []
    )


def test_a_push_aims_at_a_spot_whose_straight_push_is_clear_where_there_is_one() -> None:
    """The nearest spot of a wide region lies past a tall can; the push aims beside it instead (as
    the push skill and the instant push do), and finds none when the region is no wider than the can's
    shadow."""
    wide = Region((0.2, 0.2), (0.95, 0.4))
    config = TabletopConfig((SLAB,), regions={"dock": wide, "narrow": Region((0.35, 0.2), (0.55, 0.4))})
    around = _standing(_can("can", 0.45, 0.17, 0.08))
    nearest = places.push_spot(config, SLAB, "dock", [], SLAB.position, 0.0, reach=False)
    clear = places.push_spot(config, SLAB, "dock", [], SLAB.position, 0.0, reach=False, around=around)
    assert nearest is not None and clear is not None
    assert places.in_the_way(config, SLAB, SLAB.position, 0.0, nearest.centre, around) == ["can"]
    assert places.in_the_way(config, SLAB, SLAB.position, 0.0, clear.centre, around) == []
    assert (
        places.push_spot(config, SLAB, "narrow", [], SLAB.position, 0.0, reach=False, around=around) is None
    )


def test_the_instant_push_goes_round_what_stands_in_the_way() -> None:
    can = _can("can", 0.45, 0.17, 0.08)
    config = TabletopConfig((SLAB, can), regions={"dock": Region((0.2, 0.2), (0.95, 0.4))})
    world = InstantWorld(config)
    assert world.act("push", {"a": "slab", "r": "dock"}).state.value == "succeeded"
    s = world.states["slab"]
    assert places.in_the_way(config, SLAB, SLAB.position, 0.0, s.position, _standing(can)) == []
    assert geometry.within(geometry.footprint(SLAB, s.position, 0.0), config.regions["dock"])


def test_the_hand_comes_down_behind_the_object_and_that_descent_is_swept_too() -> None:
    """The agreement benchmark's seed 50: a can beside where the hand came down, 3 cm behind the slab,
    was knocked off the table. A tall can 8.5 cm behind the slab's centre is under the palm at the
    descent (it reaches 12 cm back) though clear of it once the fingers touch the slab (9 cm back)."""
    config = TabletopConfig((SLAB,))
    behind = _can("behind", 0.45, -0.125, 0.08)
    assert places.in_the_way(config, SLAB, SLAB.position, 0.0, (0.45, 0.25), _standing(behind)) == ["behind"]
    farther = _can("farther", 0.45, -0.15, 0.08)  # the palm at the descent reaches 12.1 cm back
    assert places.in_the_way(config, SLAB, SLAB.position, 0.0, (0.45, 0.25), _standing(farther)) == []


def test_where_the_fingers_cannot_come_down_in_a_bin_the_hand_lets_go_over_the_walls_as_a_drop() -> None:
    """A 4 cm cube and a bin 10 cm inside: the open fingers span 12.1 cm, so no spot lets the hand come
    down between the walls; the spot is the first where it lets go over them no higher than a drop (its
    bottom 2 cm over the rim). A region has no walls to catch a fallen object: no such spot there."""
    cube = TabletopObject("c", (0.35, 0.1, 0.02), extent=(0.04, 0.04, 0.04))
    narrow = ContainerConfig("bin", BIN_AT, (0.12, 0.12, 0.06))
    config = TabletopConfig((cube,), containers=(narrow,), regions={"zone": Region((0.3, 0.2), (0.4, 0.3))})
    found = places.spot(config, cube, "bin", [])
    assert found is not None
    low = places.grasp_height(found.centre[2], 0.02)
    hand = places.Hand(found.yaw, places.opening(0.04))
    let_go = places.hand_floor(found.centre[:2], hand, places.wall_obstacles(config))
    ceiling = places.release_ceiling(config, cube, "bin", low, found.centre[2])
    assert ceiling == pytest.approx(config.table_height + 0.06 + places.DROP_CLEARANCE + 0.02)
    assert low + places.MAX_LIFT < let_go <= ceiling
    assert places.release_ceiling(config, cube, "zone", low, found.centre[2]) is None


def test_asked_only_whether_a_push_is_clear_the_sweep_names_the_first_it_meets() -> None:
    config = TabletopConfig((SLAB,))
    ahead, beside = _can("ahead", 0.45, 0.15, 0.08), _can("beside", 0.54, 0.12, 0.08)
    around = _standing(beside, ahead)
    assert places.in_the_way(config, SLAB, SLAB.position, 0.0, (0.45, 0.25), around) == ["beside", "ahead"]
    assert places.in_the_way(config, SLAB, SLAB.position, 0.0, (0.45, 0.25), around, first=True) == ["beside"]
    assert places.in_the_way(config, SLAB, SLAB.position, 0.0, (0.45, 0.25), [], first=True) == []
