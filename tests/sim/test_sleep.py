"""Resting objects sleep (Bullet stops integrating them; the world stops reading them each tick), and
whatever touches, pushes or knocks one still moves it: the hand, another object, a person.

A sleeping body in Bullet stays where it is, even in the air, and ignores a velocity set on it, until
it is woken: the world wakes what a disturbance takes away from or puts down near.
"""

from __future__ import annotations

import math
from typing import Any

import pytest

from rbt_cli.tabletop.config import TabletopConfig, TabletopObject
from rbt_cli.worlds.base import Disturbance, SkillState

pytestmark = pytest.mark.sim


def _bullet_pose(world: Any, name: str) -> tuple[float, ...]:
    return tuple(world.physics.getBasePositionAndOrientation(world._bodies[name].body)[0])


def _asleep_in_bullet(world: Any, name: str) -> bool:
    """Bullet zeroes a sleeping body's velocities every step (``integrateMultiBodyTransforms``); one it
    simulates, even at rest on the table, keeps a residue."""
    return bool(world.physics.getBaseVelocity(world._bodies[name].body) == ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))


def _ticks(world: Any, n: int) -> None:
    for _ in range(n):
        world.step()
        world.sense()


def _sensed_is_bullets(world: Any) -> None:
    """What the world senses of every object is where Bullet has it, to the micrometre."""
    for name in world._bodies:
        assert math.dist(world.state(name).position, _bullet_pose(world, name)) < 1e-6, name


def test_objects_fall_asleep_once_still_and_the_hand_still_picks_one(make_world: Any, drive: Any) -> None:
    world = make_world()
    assert not any(b.asleep for b in world._bodies.values())
    _ticks(world, 90)  # 3 s: still since they were put down
    assert all(b.asleep for b in world._bodies.values())
    status, _ = drive(world, world.skill("pick", {"a": "g_box"}))
    assert status.state is SkillState.SUCCEEDED
    assert world.state("g_box").position[2] > 0.05  # lifted
    _sensed_is_bullets(world)


def _stack(make_world: Any) -> Any:
    """A world with ``top`` put down on ``base``, its centre 1 cm past ``base``'s edge."""
    base = TabletopObject("base", (0.45, 0.1, 0.025))
    top = TabletopObject("top", (0.485, 0.1, 0.075))
    return make_world(TabletopConfig((base, top)))


def test_a_stack_sleeps_once_still_and_falls_when_a_person_takes_its_base(make_world: Any) -> None:
    world = _stack(make_world)
    _ticks(world, 100)  # over 3 s: still, so asleep
    assert world._bodies["top"].asleep and world._bodies["base"].asleep
    world.disturb(Disturbance("move", "base", (0.45, 0.3, 0.025)))
    _ticks(world, 30)
    assert world.state("top").position[2] == pytest.approx(0.025, abs=0.003)  # fell onto the table
    _sensed_is_bullets(world)


def _knocked(make_world: Any) -> tuple[float, ...]:
    """Where ``a`` (asleep, when it sleeps) and ``b``, let go over ``a``'s edge, end."""
    a = TabletopObject("a", (0.45, 0.1, 0.025))
    b = TabletopObject("b", (0.45, 0.25, 0.025))
    world = make_world(TabletopConfig((a, b)))
    _ticks(world, 90)
    world.disturb(Disturbance("move", "b", (0.485, 0.1, 0.14)))  # let go over a's edge
    _ticks(world, 45)
    _sensed_is_bullets(world)
    return (*world.state("a").position, *world.state("b").position)


def test_an_object_dropped_onto_a_sleeping_one_ends_as_on_an_awake_one(
    make_world: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    asleep = _knocked(make_world)
    assert asleep[5] > 0.05 or asleep[3] > 0.5  # b landed on a, or slid off its edge
    from rbt_cli.sim import scene

    make = scene.make_object

    def never_asleep(p: Any, *args: Any) -> int:
        body = make(p, *args)
        p.changeDynamics(body, -1, activationState=p.ACTIVATION_STATE_DISABLE_SLEEPING)
        return body

    monkeypatch.setattr(scene, "make_object", never_asleep)
    assert math.dist(asleep, _knocked(make_world)) < 0.001


def test_the_hand_pushes_a_sleeping_object_and_it_pushes_the_next(make_world: Any, drive: Any) -> None:
    from rbt_cli.worlds.base import Region

    first = TabletopObject("first", (0.40, 0.0, 0.025))
    second = TabletopObject("second", (0.40, 0.06, 0.025))
    config = TabletopConfig((first, second), regions={"dock": Region((0.3, 0.2), (0.5, 0.35))})
    world = make_world(config)
    _ticks(world, 90)
    assert world._bodies["second"].asleep
    start = world.state("second").position
    drive(world, world.skill("push", {"a": "first", "r": "dock"}), max_ticks=600)
    assert world.state("first").position[1] > 0.05  # pushed toward the dock
    assert math.dist(world.state("second").position, start) > 0.01  # pushed on by the first
    _sensed_is_bullets(world)


def test_objects_put_down_at_rest_sleep_in_bullet_after_a_tenth_of_a_second(make_world: Any) -> None:
    world = make_world()
    _ticks(world, 2)
    assert not any(_asleep_in_bullet(world, name) for name in world._bodies)
    _ticks(world, 3)  # still for 0.1 s (scene.ASLEEP_AFTER_S), then asleep at the next step
    assert all(_asleep_in_bullet(world, name) and world._bodies[name].asleep for name in world._bodies)
    _sensed_is_bullets(world)


def _tipped(make_world: Any) -> tuple[float, ...]:
    """Where ``top``, put down at rest with its centre 1 cm past ``base``'s edge, ends."""
    world = _stack(make_world)
    _ticks(world, 60)
    _sensed_is_bullets(world)
    return (*world.state("top").position, *world.state("base").position)


def test_an_object_put_down_over_an_edge_tips_off_as_it_would_awake(
    make_world: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    tipped = _tipped(make_world)
    assert tipped[2] < 0.04  # off the base, down on the table
    from rbt_cli.sim import scene

    make = scene.make_object

    def never_asleep(p: Any, *args: Any) -> int:
        body = make(p, *args)
        p.changeDynamics(body, -1, activationState=p.ACTIVATION_STATE_DISABLE_SLEEPING)
        return body

    monkeypatch.setattr(scene, "make_object", never_asleep)
    assert math.dist(tipped, _tipped(make_world)) < 0.001


def test_bullet_computes_no_contacts_between_the_table_and_a_sleeping_object_on_it(make_world: Any) -> None:
    world = make_world(TabletopConfig((TabletopObject("a", (0.45, 0.1, 0.025)),)))
    _ticks(world, 10)
    p, body, table = world.physics, world._bodies["a"].body, world.scene.table
    assert _asleep_in_bullet(world, "a")
    p.resetBasePositionAndOrientation(body, (0.45, 0.1, 0.028), (0.0, 0.0, 0.0, 1.0))  # 3 mm up; still asleep
    p.stepSimulation()
    # the contact points are those from before it was lifted: the pair was not computed
    assert [round(c[8], 4) for c in p.getContactPoints(body, table)] == [0.0] * 4
    assert _asleep_in_bullet(world, "a")


def test_a_crowd_3_cm_apart_sleeps_on_while_the_hand_picks_beside_it(make_world: Any) -> None:
    g = TabletopObject("g", (0.45, 0.0, 0.025))
    rows = [
        [TabletopObject(f"c{i}{j}", (0.29 + 0.08 * i, 0.12 + 0.08 * j, 0.025)) for i in range(5)]
        for j in range(2)
    ]
    world = make_world(TabletopConfig((g, *rows[0], *rows[1])))
    _ticks(world, 10)
    skill = world.skill("pick", {"a": "g"})
    skill.start()
    for _ in range(200):
        world.sense()
        if skill.poll().state is not SkillState.RUNNING:
            break
        world.step()
        # the hand passes within 3 cm of the first row; the second row, 3 cm beyond, is not disturbed
        assert all(_asleep_in_bullet(world, c.name) for c in rows[1])
    assert skill.poll().state is SkillState.SUCCEEDED
    assert world.state("g").position[2] > 0.05  # lifted
    _sensed_is_bullets(world)


def _pushed(make_world: Any, drive: Any) -> tuple[float, ...]:
    """Where ``first`` and ``second`` (3 cm beyond it: an island of its own while both sleep) end when
    the hand pushes ``first`` into it."""
    from rbt_cli.worlds.base import Region

    first = TabletopObject("first", (0.40, 0.0, 0.025))
    second = TabletopObject("second", (0.40, 0.08, 0.025))
    config = TabletopConfig((first, second), regions={"dock": Region((0.3, 0.2), (0.5, 0.35))})
    world = make_world(config)
    _ticks(world, 10)
    drive(world, world.skill("push", {"a": "first", "r": "dock"}), max_ticks=600)
    _sensed_is_bullets(world)
    return (*world.state("first").position, *world.state("second").position)


def test_an_object_pushed_into_a_sleeping_one_3_cm_away_pushes_it_as_an_awake_one(
    make_world: Any, drive: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    from rbt_cli.sim import scene

    asleep = _pushed(make_world, drive)
    make = scene.make_object

    def never_asleep(p: Any, *args: Any) -> int:
        body = make(p, *args)
        p.changeDynamics(body, -1, activationState=p.ACTIVATION_STATE_DISABLE_SLEEPING)
        return body

    monkeypatch.setattr(scene, "make_object", never_asleep)
    awake = _pushed(make_world, drive)
    # A push is chaotic (10 µm at the start moves where they end by 2 cm): compared by outcome. Both end
    # in the dock's band, the second ahead of the first.
    for first_y, second_y in ((asleep[1], asleep[4]), (awake[1], awake[4])):
        assert 0.2 < first_y < second_y < 0.35
