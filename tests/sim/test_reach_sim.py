"""The engine-independent kinematics agree with pybullet's Panda; the skills reach behind the robot, at
the yaw the reach model chooses, and move round the base rather than through it."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from rbt_cli.sim import panda
from rbt_cli.sim.kind import default_config
from rbt_cli.tabletop import kinematics as k
from rbt_cli.tabletop import reach
from rbt_cli.tabletop.reachmap import check_urdf
from rbt_cli.worlds.base import SkillState

pytestmark = pytest.mark.sim


def _urdf() -> Path:
    import pybullet_data

    return Path(pybullet_data.getDataPath()) / "franka_panda" / "panda.urdf"


def test_the_kinematics_constants_are_the_urdfs() -> None:
    assert check_urdf(_urdf()) == []


def test_forward_kinematics_agree_with_pybullet() -> None:
    import pybullet as p

    client = p.connect(p.DIRECT)
    try:
        body = p.loadURDF(str(_urdf()), useFixedBase=True, physicsClientId=client)
        rng = np.random.default_rng(1)
        for q in [np.array(k.READY), *rng.uniform(k.LOWER, k.UPPER, (5, 7))]:
            for j in range(7):
                p.resetJointState(body, j, q[j], physicsClientId=client)
            frames = k.links(q[None])[0]
            for ours, link in ((6, 6), (7, panda.HAND_LINK), (8, panda.GRASP_LINK)):
                state = p.getLinkState(body, link, computeForwardKinematics=1, physicsClientId=client)
                rotation = np.array(p.getMatrixFromQuaternion(state[5])).reshape(3, 3)
                assert np.allclose(frames[ours][:3, 3], state[4], atol=1e-6)
                assert np.allclose(frames[ours][:3, :3], rotation, atol=1e-6)
    finally:
        p.disconnect(client)


def test_a_straight_line_past_the_base_goes_round_it() -> None:
    assert panda._passes_near((0.3, 0.0, 0.4), (-0.3, 0.05, 0.2), (0.0, 0.0), panda.ARC_NEAR)
    assert not panda._passes_near((0.3, -0.2, 0.4), (0.6, 0.2, 0.2), (0.0, 0.0), panda.ARC_NEAR)
    assert not panda._passes_near((0.1, 0.0, 0.4), (0.1, 0.0, 0.1), (0.0, 0.0), panda.ARC_NEAR)  # up, down
    # to a point close to the base behind it: over the shoulder, unless round it
    assert panda._passes_near((0.3, 0.0, 0.45), (-0.215, -0.047, 0.4), (0.0, 0.0), panda.ARC_NEAR)
    assert not panda._passes_near((0.4, 0.0, 0.45), (0.2, 0.0, 0.4), (0.0, 0.0), panda.ARC_NEAR)  # heading in


def _one_box(position: tuple[float, float, float], target: tuple[float, float, float] | None = None) -> Any:
    config = default_config()
    box = replace(config.objects[0], position=position, target=target)
    return replace(config, objects=(box,))


@pytest.mark.parametrize("position", [(-0.25, -0.15, 0.025), (0.74, 0.05, 0.025)])
def test_pick_and_place_behind_the_robot_and_at_its_stretch(
    make_world: Any, drive: Any, position: tuple[float, float, float]
) -> None:
    """The issue's targets: behind the robot (the old model accepted it and the wrist hit its limit),
    and 0.74 m out (the old model refused it)."""
    world = make_world(_one_box((0.45, 0.1, 0.025), target=(position[0], position[1], 0.035)))
    for verb in ("pick", "place"):
        status, _ = drive(world, world.skill(verb, {"a": "r_box"}), max_ticks=1200)
        assert status.state is SkillState.SUCCEEDED, status.reason
    joints = world.arm.joint_positions()
    assert all(min(q - lo, hi - q) > 0.02 for q, lo, hi in zip(joints, k.LOWER, k.UPPER, strict=True))
    # and back: pick it there and put it down in front
    world2 = make_world(_one_box(position, target=(0.45, 0.1, 0.035)))
    for verb in ("pick", "place"):
        status, _ = drive(world2, world2.skill(verb, {"a": "r_box"}), max_ticks=1200)
        assert status.state is SkillState.SUCCEEDED, status.reason
    assert math.dist(world2.state("r_box").position[:2], (0.45, 0.1)) < 0.02


def test_the_arm_follows_the_models_ik_not_pybullets(
    make_world: Any, drive: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    """One IK: the simulated arm never asks pybullet's, and ends a move in the reach model's pose
    (:func:`rbt_cli.tabletop.reach.search`) for its goal: close to the base, the elbow folded and swung
    out, where pybullet's IK had come to another pose than the model's."""
    import pybullet

    def refuse(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError("pybullet's calculateInverseKinematics was called")

    monkeypatch.setattr(pybullet, "calculateInverseKinematics", refuse)
    world = make_world(_one_box((0.45, 0.1, 0.025)))
    arm = world.arm
    goal, yaw = (0.05, 0.25, 0.2), 0.3
    arm.move_to(goal, yaw, panda.TRAVEL_SPEED)
    for _ in range(150):
        world.step()
    _, pose = reach.search(np.array([goal]), np.array([reach.arm_yaw(goal, (0.0, 0.0), yaw)]))
    assert arm.error_to_goal() < 1e-3
    assert np.allclose(arm.joint_positions(), pose[0], atol=0.03)
