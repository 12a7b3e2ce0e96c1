"""The SPEC §5 vocabulary in the simulated world, in each engine (pybullet and MuJoCo): shapes and sizes,
bins, towers, pushes, objects that come and go, full bins, per-verb timeouts. Outcomes are checked from
the world's poses and sensed conditions, not from the skills' word."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import pytest

from rbt_cli.events import FailureReason
from rbt_cli.tabletop import geometry, places
from rbt_cli.tabletop.config import WALL, ContainerConfig, TabletopConfig, TabletopObject
from rbt_cli.tabletop.vocabulary import COLORS
from rbt_cli.worlds.base import Disturbance, Region, SkillState

# every test in each engine (tests/sim/conftest.py: ENGINES)
pytestmark = [pytest.mark.sim, pytest.mark.parametrize("mode", ["sim", "mujoco"], indirect=True)]

SUCCEEDED, FAILED = SkillState.SUCCEEDED, SkillState.FAILED
BIN = ContainerConfig("bin", (0.5, -0.3), (0.2, 0.2, 0.08), COLORS["gray"])
TARGET_XY = (0.45, -0.3)


def thing(
    name: str = "a",
    *,
    shape: str = "box",
    dims: tuple[float, float, float] = (0.05, 0.05, 0.05),
    mass: float = 0.1,
    at: tuple[float, float] = (0.45, 0.12),
    target: tuple[float, float] | None = TARGET_XY,
    yaw: float = 0.0,
    present: bool = True,
    color: str = "red",
) -> TabletopObject:
    """An object resting on the table at ``at`` (its target, if any, on the table too)."""
    z = dims[2] / 2
    return TabletopObject(
        name,
        (at[0], at[1], z),
        None if target is None else (target[0], target[1], z),
        yaw=yaw,
        size=dims[0],
        shape=shape,
        extent=dims,
        mass=mass,
        present=present,
        color=COLORS[color],
    )


def scene(*objects: TabletopObject, **kw: Any) -> TabletopConfig:
    return TabletopConfig(objects=objects, **kw)


def run(world: Any, drive: Any, verb: str, **params: str) -> Any:
    status, observations = drive(world, world.skill(verb, params), 1200)
    return status, observations


SIZES: dict[str, dict[str, Any]] = {
    "cube 0.03": {"dims": (0.03, 0.03, 0.03)},
    "cube 0.05": {},
    "cube 0.07": {"dims": (0.07, 0.07, 0.07)},
    "cuboid 0.04x0.06x0.10": {"dims": (0.04, 0.06, 0.10)},
    "cuboid turned": {"dims": (0.04, 0.06, 0.10), "yaw": 0.6},
    "cylinder r0.015 h0.05": {"shape": "cylinder", "dims": (0.03, 0.03, 0.05)},
    "cylinder r0.035 h0.12": {"shape": "cylinder", "dims": (0.07, 0.07, 0.12)},
    "mass 0.05": {"mass": 0.05},
    "mass 0.5": {"mass": 0.5},
}


@pytest.mark.parametrize("case", list(SIZES))
def test_pick_and_place_on_the_target(make_world: Any, drive: Any, case: str) -> None:
    o = thing(**SIZES[case])
    world = make_world(scene(o))
    status, picking = run(world, drive, "pick", a="a")
    assert status.state is SUCCEEDED, status.reason
    assert picking[-1].conditions["a picked"] and not any(obs.conditions["a picked"] for obs in picking[:-1])
    status, placing = run(world, drive, "place", a="a")
    assert status.state is SUCCEEDED, status.reason
    # a memoryless tree never sees the object neither picked nor placed
    assert all(obs.conditions["a picked"] or obs.conditions["a placed"] for obs in placing)
    obs = world.sense()
    assert obs.conditions["a placed"] and obs.holding is None
    x, y, z = world.positions()["a"]
    assert o.target is not None
    assert math.hypot(x - o.target[0], y - o.target[1]) <= world.config.place_tolerance
    assert z == pytest.approx(o.target[2], abs=0.004)


def bin_for(o: TabletopObject) -> ContainerConfig:
    """A 20 cm bin as deep as ``o`` needs: its centre below the walls' top, the palm above them."""
    return replace(BIN, size=(0.2, 0.2, round(o.height / 2 + 0.03, 3)))


@pytest.mark.parametrize("case", list(SIZES))
def test_pick_and_place_into_a_bin(make_world: Any, drive: Any, case: str) -> None:
    o = replace(thing(**SIZES[case]), target=None)
    bin_ = bin_for(o)
    world = make_world(scene(o, containers=(bin_,)))
    status, _ = run(world, drive, "pick", a="a")
    assert status.state is SUCCEEDED, status.reason
    status, placing = run(world, drive, "place_in", a="a", c="bin")
    assert status.state is SUCCEEDED, status.reason
    assert all(obs.conditions["a picked"] or obs.conditions["a in bin"] for obs in placing)
    obs = world.sense()
    assert obs.conditions["a in bin"] and obs.holding is None
    x, y, z = world.positions()["a"]
    assert geometry.inside(geometry.container_inner(bin_), (x, y), inset=o.width / 2)
    assert z == pytest.approx(WALL + o.height / 2, abs=0.004)  # upright on the floor
    assert geometry.upright(world.state("a").orientation, math.cos(math.radians(5))) == 2


def test_a_deep_bin_takes_a_short_object_dropped_from_above_its_walls(make_world: Any, drive: Any) -> None:
    # the palm (3.5 cm above the grasp point, 21 cm long) must stay above the 8 cm walls: the 5 cm cube
    # is let go about 1 cm above the floor, and is in the bin once it has settled
    world = make_world(scene(thing(target=None), containers=(BIN,)))
    status, _ = run(world, drive, "pick", a="a")
    assert status.state is SUCCEEDED, status.reason
    status, placing = run(world, drive, "place_in", a="a", c="bin")
    assert status.state is SUCCEEDED, status.reason
    gap = [obs for obs in placing if not (obs.conditions["a picked"] or obs.conditions["a in bin"])]
    assert 0 < len(gap) <= 10
    assert world.sense().conditions["a in bin"]
    assert world.positions()["a"][2] == pytest.approx(WALL + 0.025, abs=0.003)


def test_a_tower_of_three(make_world: Any, drive: Any) -> None:
    objects = (
        thing("a", at=(0.40, 0.15), target=None),
        thing("b", at=(0.50, 0.15), target=None, color="green"),
        thing("c", at=(0.55, -0.10), target=None, color="blue"),
    )
    world = make_world(scene(*objects))
    for top, below in (("b", "c"), ("a", "b")):
        status, _ = run(world, drive, "pick", a=top)
        assert status.state is SUCCEEDED, status.reason
        status, _ = run(world, drive, "place_on", a=top, b=below)
        assert status.state is SUCCEEDED, status.reason
    obs = world.sense()
    assert obs.conditions["b on c"] and obs.conditions["a on b"]
    assert not obs.conditions["a on c"] and not obs.conditions["c on b"]
    assert {"b"} <= world.contacts("a") and {"a", "c"} <= world.contacts("b")  # from contacts
    p = world.positions()
    for upper, lower in (("b", "c"), ("a", "b")):
        assert math.dist(p[upper][:2], p[lower][:2]) < 0.01
        assert p[upper][2] - p[lower][2] == pytest.approx(0.05, abs=0.003)


def test_push_a_wide_box_into_a_region(make_world: Any, drive: Any) -> None:
    region = Region((0.45, -0.25), (0.65, -0.05))
    box = thing("wide", dims=(0.12, 0.10, 0.04), at=(0.45, 0.15), target=None)
    world = make_world(scene(box, regions={"r": region}))
    status, observations = drive(world, world.skill("push", {"a": "wide", "r": "r"}), 1500)
    assert status.state is SUCCEEDED, status.reason
    obs = world.sense()
    assert obs.conditions["wide in r"] and obs.holding is None
    assert geometry.inside(region, world.positions()["wide"])
    assert world.positions()["wide"][2] == pytest.approx(0.02, abs=0.003)  # still flat on the table
    assert not any(o.holding for o in observations)  # pushing never grasps
    assert world.time < 20.0


def test_a_push_into_a_region_too_small_is_full(make_world: Any, drive: Any) -> None:
    box = thing("wide", dims=(0.12, 0.10, 0.04), target=None)
    world = make_world(scene(box, regions={"r": Region((0.45, -0.25), (0.55, -0.15))}))
    status, _ = drive(world, world.skill("push", {"a": "wide", "r": "r"}))
    assert (status.state, status.code, status.reason) == (
        FAILED,
        FailureReason.FULL,
        "no free spot for wide in r",
    )


def test_spawn_and_remove(make_world: Any, drive: Any) -> None:
    later = thing("later", at=(0.40, 0.20), target=None, present=False, color="green")
    world = make_world(scene(thing("a", target=None), later))
    obs = world.sense()
    assert not obs.conditions["later present"] and not obs.objects["later"].present
    assert "later" not in world.scene.bodies
    status, _ = run(world, drive, "pick", a="later")
    assert (status.state, status.code) == (FAILED, FailureReason.ABSENT)

    world.disturb(Disturbance("spawn", "later", to=(0.5, 0.2, 0.025)))
    obs = world.sense()
    assert obs.conditions["later present"] and obs.objects["later"].position == pytest.approx(
        (0.5, 0.2, 0.025)
    )
    for _ in range(10):
        world.step()
    assert world.state("later").at_rest and world.positions()["later"] == pytest.approx(
        (0.5, 0.2, 0.025), abs=1e-3
    )
    status, _ = run(world, drive, "pick", a="later")
    assert status.state is SUCCEEDED, status.reason

    world.disturb(Disturbance("remove", "later"))  # a held object is released first
    obs = world.sense()
    assert obs.holding is None and not obs.conditions["later present"] and obs.conditions["gripper empty"]
    assert not obs.conditions["later picked"] and obs.values["distance later"] == 100.0
    assert "later" not in world.scene.bodies
    world.step()
    world.disturb(Disturbance("spawn", "later"))  # back at its configured position
    assert world.positions()["later"] == pytest.approx(later.position, abs=1e-6)
    world.disturb(Disturbance("remove", "a"))
    world.step()
    assert set(world.sense().objects) == {"a", "later"} and not world.sense().objects["a"].present


def test_a_full_bin_fails_with_full(make_world: Any, drive: Any) -> None:
    small = ContainerConfig("bin", (0.5, -0.3), (0.11, 0.16, 0.055))  # room for one 5 cm box and fingers
    world = make_world(
        scene(thing("a", target=None), thing("b", at=(0.55, 0.1), target=None), containers=(small,))
    )
    for name in ("a", "b"):
        status, _ = run(world, drive, "pick", a=name)
        assert status.state is SUCCEEDED, status.reason
        status, _ = run(world, drive, "place_in", a=name, c="bin")
        if name == "a":
            assert status.state is SUCCEEDED, status.reason
    assert (status.state, status.code, status.reason) == (
        FAILED,
        FailureReason.FULL,
        "no free spot for b in bin",
    )
    obs = world.sense()
    assert obs.conditions["a in bin"] and obs.holding == "b" and obs.conditions["b picked"]


def test_retreat_goes_back_to_the_start(make_world: Any, drive: Any) -> None:
    world = make_world(scene(thing(target=None)))
    status, _ = run(world, drive, "pick", a="a")
    assert status.state is SUCCEEDED
    status, _ = drive(world, world.skill("retreat", {}))
    assert status.state is SUCCEEDED, status.reason
    assert math.dist(world.gripper_position(), world.config.gripper_start) < 0.01
    assert world.sense().holding == "a"


def test_the_fingers_open_to_the_object(make_world: Any, drive: Any) -> None:

    world = make_world(scene(thing(dims=(0.03, 0.03, 0.03))))
    pick = world.skill("pick", {"a": "a"})
    pick.start()
    while pick.phase != "descend":
        world.sense()
        pick.poll()
        world.step()
    assert max(world.arm.finger_positions()) == pytest.approx(0.015 + places.PAD_MARGIN, abs=0.003)


def test_timeouts_fit_the_verb(make_world: Any, drive: Any) -> None:
    from rbt_cli.sim.skills import TIMEOUTS

    world = make_world(
        scene(thing(), thing("b", at=(0.55, 0.0)), containers=(BIN,), regions={"r": BIN_REGION})
    )
    params = {"pick": {"a": "a"}, "place": {"a": "a"}, "place_on": {"a": "a", "b": "b"}}
    params |= {"place_in": {"a": "a", "c": "bin"}, "drop": {"a": "a", "c": "bin"}}
    params |= {"push": {"a": "a", "r": "r"}, "retreat": {}}
    timeouts = {verb: world.skill(verb, p).timeout for verb, p in params.items()}
    assert timeouts == TIMEOUTS
    assert timeouts["push"] > timeouts["place_on"] > timeouts["pick"]
    given = make_world(scene(thing(), settings={"skill_timeout_s": 0.5}))
    assert {given.skill(v, {"a": "a"}).timeout for v in ("pick", "place")} == {0.5}
    status, _ = drive(given, given.skill("pick", {"a": "a"}))
    assert (status.state, status.code, status.reason) == (
        FAILED,
        FailureReason.TIMEOUT,
        "timeout after 0.5 s",
    )


BIN_REGION = Region((0.3, 0.25), (0.5, 0.4))


def test_pictures_show_bins_and_regions(make_world: Any) -> None:
    import numpy as np

    plain = make_world(scene(thing()))
    tinted = make_world(
        scene(
            thing(),
            containers=(replace(BIN, position=(0.55, 0.35)),),
            regions={"r": Region((0.3, -0.6), (0.5, -0.45))},
        )
    )
    a, b = plain.frame(160, 120), tinted.frame(160, 120)
    assert a.shape == b.shape == (120, 160, 3)
    assert np.abs(a.astype(int) - b.astype(int)).sum() > 0


def test_unbuildable_objects_are_refused(engine: Any) -> None:
    from rbt_cli.sim.world import PandaWorld, SimError

    with pytest.raises(SimError, match=r"objects\[0\]\.size"):
        PandaWorld(scene(thing(dims=(0.01, 0.05, 0.05))), engine=engine)
    with pytest.raises(SimError, match=r"objects\[0\]\.mass"):
        PandaWorld(scene(thing(mass=2.0)), engine=engine)


def test_same_config_same_observations_for_bins_and_pushes(make_world: Any, drive: Any) -> None:
    config = scene(
        thing(target=None),
        thing("wide", dims=(0.12, 0.10, 0.04), at=(0.6, 0.2), target=None),
        containers=(bin_for(thing()),),
        regions={"r": Region((0.55, -0.05), (0.75, 0.1))},
    )

    def once() -> list[Any]:
        world = make_world(config)
        seen = []
        for verb, params in (("pick", {"a": "a"}), ("place_in", {"a": "a", "c": "bin"})):
            status, observations = drive(world, world.skill(verb, params))
            assert status.state is SUCCEEDED, status.reason
            seen += observations
        push = world.skill("push", {"a": "wide", "r": "r"})
        push.start()
        for _ in range(120):
            seen.append(world.sense())
            push.poll()
            world.step()
        return seen

    assert once() == once()
