"""The arm's clearance without a physics engine (:mod:`rbt_cli.tabletop.clearance`): the posture for
coming down beside a tower, and none asked for where nothing stands in the way."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rbt_cli.tabletop import clearance, geometry, kinematics

CUBE = (0.025, 0.025)


def _tower(x: float, y: float, n: int) -> list[clearance.Solid]:
    return [clearance.Solid(geometry.Footprint((x, y), CUBE), 0.05 * i, 0.05 * (i + 1)) for i in range(n)]


def test_nothing_standing_near_asks_for_no_posture() -> None:
    point = (0.554, -0.248, 0.025)
    assert clearance.clear_posture(point, 1.57, kinematics.READY, [], top=0.3) is None
    far = _tower(0.2, 0.4, 2)
    assert clearance.clear_posture(point, 1.57, kinematics.READY, far, top=0.3) is None


@pytest.mark.slow  # a search over the arm's turns: about a second
def test_beside_a_tower_the_arm_turns_round_the_hand_clear_of_it() -> None:
    # tower5 seed 0: four cubes 14 cm from the grasp, between it and the base
    point, yaw, tower = (0.554, -0.248, 0.025), 1.569, _tower(0.509, -0.114, 4)
    joints = (0.04, -0.05, -0.26, -2.2, -0.02, 2.15, 0.58)
    usual, _, _ = kinematics.solve(np.array([point]), np.array([yaw]), np.array([joints]))
    before = clearance.gaps(usual, tower)[0]
    assert before < -0.05  # the usual posture's forearm reaches into the top cube
    found = clearance.clear_posture(point, yaw, joints, tower, top=0.3)
    # the clearest turn: 3 cm clearer (the model errs on the safe side by about 3 cm: clear in pybullet)
    assert found is not None and found.gap > before + 0.025
    q = np.array([found.joints])
    grasp = kinematics.grasp_frame(q)[0]
    assert np.linalg.norm(grasp[:3, 3] - point) < clearance.POSITION_TOLERANCE  # the hand where it was
    assert clearance.gaps(q, tower)[0] >= found.gap  # at the grasp; found.gap: the least on the way down


@pytest.mark.slow
def test_track_draws_the_arm_to_the_posture_with_the_hand_on_its_point() -> None:
    point, yaw, tower = (0.554, -0.248, 0.025), 1.569, _tower(0.509, -0.114, 4)
    joints = (0.04, -0.05, -0.26, -2.2, -0.02, 2.15, 0.58)
    found = clearance.clear_posture(point, yaw, joints, tower, top=0.3)
    assert found is not None
    q = list(kinematics.solve(np.array([point]), np.array([yaw]), np.array([joints]))[0][0])
    for _ in range(40):
        q = clearance.track(point, yaw, q, found.joints, (0.0, 0.0, 0.0))
    assert np.abs(np.array(q) - found.joints).max() < 0.05
    assert np.linalg.norm(kinematics.grasp_frame(np.array([q]))[0][:3, 3] - point) < 0.002


@pytest.mark.slow
def test_the_usual_posture_is_the_reach_models_which_the_arm_is_drawn_to() -> None:
    """Asked again from the clearest posture beside the tower (a second descent there), the usual
    posture is still the reach model's pose, which the arm without a posture is drawn to (not the IK
    from the joints as they are: that said None, and the arm came down on the model's pose, 5 cm into
    the top cube)."""
    point, yaw, tower = (0.554, -0.248, 0.025), 1.569, _tower(0.509, -0.114, 4)
    joints = (0.04, -0.05, -0.26, -2.2, -0.02, 2.15, 0.58)
    found = clearance.clear_posture(point, yaw, joints, tower, top=0.3)
    assert found is not None
    again = clearance.clear_posture(point, yaw, found.joints, tower, top=0.3)
    assert again is not None and again.gap == pytest.approx(found.gap, abs=1e-3)


def test_the_way_down_may_change_the_turn_where_no_one_turn_clears() -> None:
    """No one turn of joint 7 keeps the arm clear all the way down: the usual one is clear low and meets
    the tower higher up, the one 30 degrees round (a step, TURN_STEP) clear higher up only; the way down
    takes each where it is clear. One 40 degrees round is more than a step from the usual one."""

    def turn(degrees: int) -> int:
        return clearance.TURNS.index(min(clearance.TURNS, key=lambda t: abs(t - math.radians(degrees))))

    clear = np.full((len(clearance.TURNS), 3), -np.inf)
    clear[turn(0)] = (0.02, 0.02, -0.05)
    clear[turn(30)] = (-0.05, 0.02, 0.02)
    assert clearance._clearest_way(clear) == [turn(0), turn(0), turn(30)]
    clear[turn(30)] = -np.inf
    clear[turn(40)] = (-np.inf, -np.inf, 0.02)
    assert clearance._clearest_way(clear) == [turn(0)] * 3
    assert clearance._clearest_way(np.full((len(clearance.TURNS), 3), -np.inf)) is None
