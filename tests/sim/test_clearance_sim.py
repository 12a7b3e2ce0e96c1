"""The arm clear of what stands on the table (issue 24), measured from pybullet's contact points tick
by tick: a pick beside a standing tower keeps every link of the arm off it (the forearm of the usual
posture came down over it), a pick between two neighbours no hand yaw clears at the usual height
grasps higher and touches neither; and the sphere model of the arm
(:mod:`rbt_cli.tabletop.clearance`) never says clear where pybullet's links touch."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from rbt_cli.tabletop import clearance, geometry, kinematics
from rbt_cli.tabletop.config import TabletopObject
from rbt_cli.worlds.base import SkillState

pytestmark = pytest.mark.sim

RED = (1.0, 0.0, 0.0, 1.0)


def _touching(world: Any, names: list[str]) -> list[tuple[str, int]]:
    """``(object, robot link)`` of every contact between the robot and ``names`` after this tick."""
    p, robot = world.physics, world.arm.body
    return sorted(
        {
            (n, c[3])
            for n in names
            for c in p.getContactPoints(bodyA=robot, bodyB=world.scene.bodies[n])
            if c[8] <= 0.0
        }
    )


def _pick_watched(world: Any, name: str, others: list[str], max_ticks: int = 600) -> list[Any]:
    """Run ``pick name`` tick by tick; returns every contact of the robot with ``others`` on the way."""
    from rbt_cli.sim.skills import PickSkill

    skill = PickSkill(world, name)
    skill.start()
    touched: list[Any] = []
    for _ in range(max_ticks):
        world.sense()
        status = skill.poll()
        if status.state is not SkillState.RUNNING:
            assert status.state is SkillState.SUCCEEDED, status.reason
            return touched
        world.step()
        touched += [(round(world.time, 3), skill.phase, *t) for t in _touching(world, others)]
    raise AssertionError(f"{skill!r} still running after {max_ticks} ticks")


def test_a_pick_beside_a_tower_keeps_every_link_of_the_arm_off_it(make_world: Any) -> None:
    # tower5 seed 0: four cubes stand 14 cm from the fifth, between it and the robot's base; the usual
    # posture's forearm (panda_link5) came down onto the top cube
    tower = [TabletopObject(f"t{i}", (0.509, -0.114, 0.025 + 0.05 * i), color=RED) for i in range(4)]
    cube = TabletopObject("c", (0.554, -0.248, 0.025), color=RED)
    world = make_world(objects=(*tower, cube), gripper_start=(0.509, -0.114, 0.3))
    for _ in range(15):  # the tower settles
        world.step()
    assert _pick_watched(world, "c", [o.name for o in tower]) == []
    assert world.holding == "c"
    assert all(abs(world.state(o.name).position[0] - 0.509) < 0.003 for o in tower)


def test_a_grasp_no_yaw_clears_rises_over_the_neighbours(make_world: Any) -> None:
    # bins seed 1: a 4 x 6 cm brick between a 9 cm can and a 6 cm can; across its narrow side the palm
    # (21 cm along the closing axis) comes down onto the short can, across its wide side onto the tall
    # one: the hand grasps 3 mm higher, the palm over the short can
    brick = TabletopObject("brick", (0.539, -0.025, 0.025), extent=(0.04, 0.06, 0.05), color=RED)
    tall = TabletopObject(
        "tall", (0.575, 0.077, 0.045), shape="cylinder", extent=(0.04, 0.04, 0.09), color=RED
    )
    short = TabletopObject("short", (0.64, 0.0, 0.03), shape="cylinder", extent=(0.05, 0.05, 0.06), color=RED)
    world = make_world(objects=(brick, tall, short))
    assert _pick_watched(world, "brick", ["tall", "short"]) == []
    assert world.holding == "brick"


def test_the_sphere_model_is_never_clear_where_the_links_touch(make_world: Any) -> None:
    world = make_world()
    p, robot = world.physics, world.arm.body
    half = (0.025, 0.025, 0.1)
    box = p.createMultiBody(0.0, p.createCollisionShape(p.GEOM_BOX, halfExtents=half), -1, (2.0, 2.0, 0.1))
    rng = np.random.default_rng(7)
    errors = []
    for _ in range(60):
        point = np.array([rng.uniform(0.3, 0.7), rng.uniform(-0.3, 0.3), rng.uniform(0.03, 0.2)])
        seed = np.array(kinematics.READY) + np.array(
            [0, 0, rng.uniform(-0.8, 0.8), 0, 0, 0, rng.uniform(-1, 1)]
        )
        q, position, _ = kinematics.solve(point[None], np.array([rng.uniform(-1.5, 1.5)]), seed[None])
        if position[0] > 0.005:
            continue
        for j, v in enumerate(q[0]):
            p.resetJointState(robot, j, float(v))
        x, y = point[:2] + rng.uniform(-0.2, 0.2, 2)
        top = float(rng.uniform(0.05, 0.35))
        p.resetBasePositionAndOrientation(box, (x, y, top - half[2]), (0.0, 0.0, 0.0, 1.0))
        links = range(1, 7)  # panda_link2 - panda_link7, the frames the model's clearance counts
        bullet = min(c[8] for link in links for c in p.getClosestPoints(robot, box, 0.6, linkIndexA=link))
        solid = clearance.Solid(geometry.Footprint((x, y), half[:2]), top - 2 * half[2], top)
        errors.append(float(clearance.gaps(q, [solid], world.config.robot_base)[0]) - bullet)
    assert len(errors) > 40
    # the model errs on the safe side: never more than 6 mm clearer than pybullet's links (their collision
    # margin, and the hull between a slice's samples), on average some 3 cm less clear
    assert max(errors) <= 0.006
    assert float(np.mean(errors)) > -0.04  # and not by much
    assert math.isfinite(max(errors))
