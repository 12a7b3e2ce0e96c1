"""The reach model from the Panda's kinematics: the kinematics, the shipped map, the messages, the yaw."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from rbt_cli.tabletop import kinematics as k
from rbt_cli.tabletop import reach
from rbt_cli.tabletop.reach import arm_yaw, choose_yaw, reach_problem, reachable

ORIGIN = (0.0, 0.0, 0.0)


def test_the_ready_pose_holds_the_hand_down_in_front_of_the_robot() -> None:
    frame = k.grasp_frame(np.array([k.READY]))[0]
    # the ready pose's grasp point, as pybullet puts it for panda.urdf (tests/sim/test_reach_sim.py)
    assert np.allclose(frame[:3, 3], (0.3070, 0.0, 0.4853), atol=1e-3)
    assert np.allclose(frame[:3, 2], (0.0, 0.0, -1.0), atol=1e-3)  # pointing down


def test_inverse_kinematics_finds_a_top_down_grasp_at_the_yaw() -> None:
    points = np.array([[0.5, 0.0, 0.025], [0.3, 0.3, 0.2]])
    yaws = np.array([0.0, 0.5])
    q, position, orientation = k.solve(points, yaws, np.tile(k.READY, (2, 1)))
    assert position.max() < 1e-6 and orientation.max() < 1e-6
    frames = k.grasp_frame(q)
    assert np.allclose(frames[:, :3, 3], points, atol=1e-6)
    assert np.allclose(frames[:, :3, :3], k.down(yaws), atol=1e-6)
    assert ((q >= np.array(k.LOWER)) & (q <= np.array(k.UPPER))).all()


def test_the_map_is_what_the_kinematics_say_at_its_cells() -> None:
    """The map's code at a cell is :func:`reach.search`'s there; where it holds, the pose is within the
    joint limits and clear of the table and the robot, with the wrist's angle the map keeps."""
    code, _, _, q7 = reach._map()
    rng = np.random.default_rng(0)
    picks = np.array([rng.integers(0, n, 60) for n in code.shape]).T
    points = np.array([[reach.GRID_R[i], 0.0, reach.GRID_Z[j]] for i, j, _ in picks])
    got, q = reach.search(points, reach.GRID_PSI[picks[:, 2]])
    assert got.tolist() == code[tuple(picks.T)].tolist()
    held = got == 0
    assert held.sum() > 20
    gap, low = k.clearances(q[held])
    assert gap.min() > 0 and low.min() > 0
    assert np.allclose(q[held, 6], q7[tuple(picks[held].T)], atol=1e-3)


def test_reach_in_front_out_to_the_arms_stretch() -> None:
    # the target: refused by the old sphere model, reached in the simulator
    assert reachable((0.74, 0.05, 0.025), ORIGIN)
    assert reachable((0.78, 0.0, 0.025), ORIGIN)
    assert reachable((0.3, 0.0, 0.45), ORIGIN)  # the shipped gripper_start
    assert reachable((-0.25, -0.15, 0.045), ORIGIN)  # behind the robot, with the right yaw
    assert reachable((1.5, 0.0, 0.025), (1.0, 0.0, 0.0))  # relative to the base
    assert not reachable((0.5, 0.0, 0.025), (1.5, 0.0, 0.0))


def test_the_messages_name_the_limit_broken() -> None:
    assert reach_problem((0.97, 0.0, 0.025)) == (
        "0.970 m from the base's axis and 0.025 m above the base: farther than the arm reaches pointing "
        "down (the map stops at 0.90 m out and 0.70 m up)"
    )
    assert reach_problem((0.1, 0.0, 0.025)) == (
        "0.100 m from the base's axis and 0.025 m above the base: a top-down grasp there puts joint 2 "
        "(the shoulder) at its lower limit (-1.83 rad)"
    )
    assert reach_problem((0.5, 0.0, -0.1)) is None  # inside the table: the table's check says so
    assert reach_problem((math.nan, 0.0, 0.0)) == "not a finite point"
    assert reach_problem((0.5, 0.0, 0.1), ORIGIN, math.inf) == "not a finite yaw"


def test_a_yaw_the_wrist_cannot_turn_to_names_joint_7_and_its_half_turn_is_chosen() -> None:
    behind = (-0.354, 0.354, 0.045)  # 135 degrees round the base
    assert reach_problem(behind, ORIGIN, 0.0) == (
        "0.501 m from the base's axis and 0.045 m above the base: a top-down grasp there at yaw 0 degrees "
        "puts joint 7 (the flange) at its upper limit (2.97 rad)"
    )
    assert reachable(behind, ORIGIN, math.pi)
    assert choose_yaw(behind, ORIGIN, [0.0]) == pytest.approx(math.pi)
    # the place behind the robot: yaw 0 would need the base joint past its limit there
    assert choose_yaw((-0.25, 0.15, 0.045), ORIGIN, [0.0]) == pytest.approx(math.pi)
    # in front, the yaw given stays (its half turn would do as well)
    assert choose_yaw((0.5, 0.0, 0.025), ORIGIN, [0.3]) == 0.3
    # none within reach: the first, unchanged (reach_problem says why)
    assert choose_yaw((0.97, 0.0, 0.025), ORIGIN, [0.2, 1.0]) == 0.2


def test_the_arm_takes_a_yaw_at_the_turn_its_wrist_can_make() -> None:
    assert arm_yaw((0.5, 0.0, 0.1), ORIGIN, 0.0) == pytest.approx(0.0)
    assert arm_yaw((0.5, 0.0, 0.1), ORIGIN, 2 * math.pi) == pytest.approx(0.0)
    # 150 degrees round the base, yaw 0 would turn the wrist past its limit: the full turn does not
    theta = math.radians(150.0)
    point = (0.5 * math.cos(theta), 0.5 * math.sin(theta), 0.1)
    assert arm_yaw(point, ORIGIN, 0.0) == pytest.approx(2 * math.pi)
    assert reachable(point, ORIGIN, 0.0) is reachable(point, ORIGIN, 2 * math.pi)


def test_the_reach_model_imports_no_physics_engine() -> None:
    code = "import sys; from rbt_cli.tabletop.reach import reachable; reachable((0.5, 0.0, 0.025)); "
    code += "print(sorted(m for m in ('pybullet', 'pybullet_data') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_the_search_finds_the_elbow_folded_and_swung_close_to_the_base() -> None:
    """Close to the base the elbow folds tight and swings out, the base joint turned against it: the
    poses pybullet's IK came to there (bench/reach.json at 19fba56), which the first five seeds miss."""
    # (radius, height, yaw relative to the direction from the base), on +x
    cells = np.array([[0.239, 0.0, 0.2044], [0.242, 0.0, 0.2069], [0.214, 0.0, 0.2331], [0.246, 0.0, 0.061]])
    yaws = np.array([-1.4, 1.33, -1.31, 0.0])
    code, q = reach.search(cells, yaws)
    assert code.tolist() == [0, 0, 0, 0]
    assert (q[:, 3] < -3.0).all()  # the elbow folded beyond the first seeds' -2.9
    assert (reach.search(cells, yaws, seeds=5)[0] != 0).all()


def test_search_turns_the_seeds_round_the_base_to_the_point() -> None:
    """The same grasp round the base is the same pose with the base joint turned (and the yaw with it), up
    to the arm's redundant turn (the IK's steps are clipped per world axis)."""
    on_x, yaw = np.array([[0.5, 0.0, 0.1]]), 0.3
    turn = 1.2
    turned = np.array([[0.5 * math.cos(turn), 0.5 * math.sin(turn), 0.1]])
    (c0, q0), (c1, q1) = reach.search(on_x, np.array([yaw])), reach.search(turned, np.array([yaw + turn]))
    assert c0[0] == c1[0] == 0
    assert np.allclose(q1[0] - q0[0], [turn, 0, 0, 0, 0, 0, 0], atol=0.05)


def test_the_null_space_draws_the_arm_toward_a_pose_the_hand_unmoved() -> None:
    point, yaw = np.array([[0.45, 0.1, 0.15]]), np.array([0.2])
    q, _, _ = k.solve(point, yaw, np.array([k.READY]))
    # another pose of the same grasp: the elbow swung round by the first solution's redundant turn
    other, position, orientation = k.solve(point, yaw, q, 300, rest=q + np.array([[0.4, 0, 0.6, 0, 0, 0, 0]]))
    # the hand stays at the grasp (the damped null space leaks a little while the rest pose is not one)
    assert position[0] < 1e-3 and orientation[0] < 1e-3
    assert abs(other[0, 2] - q[0, 2]) > 0.05  # the elbow has turned toward the rest pose
    back, position, _ = k.solve(point, yaw, other, 300, rest=q)
    assert position[0] < 1e-6 and np.allclose(back, q, atol=1e-3)  # at a pose of the grasp: no leak


def test_search_behind_the_robot_holds_the_base_joint_inside_its_limit() -> None:
    """A point round past the base joint's limit (175 degrees; the limit is 170): the joint is held just
    inside it and the rest of the arm makes up for it, as the map has it (bench/reach.json at c468452:
    the arm ended with joint 1 at its limit there, though the model accepted the point)."""
    angle = math.radians(175)
    point = np.array([[0.6 * math.cos(angle), 0.6 * math.sin(angle), 0.15]])
    assert reachable(point[0], ORIGIN, angle)
    code, q = reach.search(point, np.array([angle]))
    assert code[0] == 0
    assert k.UPPER[0] - q[0, 0] >= reach.JOINT_MARGIN


#: Close to the base and low, where the map holds at the grasp but not above it (bench/reach.json at
#: b91a188: the simulator came down from the travel height with joints 2 and 4 at their limits, 32 cm
#: short, though the model accepted the points; the first 1.25 cm inside the boundary).
NEAR_BASE_LOW = (((0.1972, -0.0476, 0.0214), 2.3084), ((-0.2191, -0.0205, 0.0383), -2.5425))


def test_close_to_the_base_a_grasp_needs_the_way_down_to_it_within_reach() -> None:
    (point, yaw), _ = NEAR_BASE_LOW
    assert reach_problem(point, ORIGIN, yaw) == (
        "0.203 m from the base's axis and 0.021 m above the base: a top-down grasp there at yaw 132 degrees "
        "holds, but the arm comes down to it from 0.10 m above, close to the base, where a top-down grasp "
        "puts joint 2 (the shoulder) at its lower limit (-1.83 rad)"
    )
    for p, y in NEAR_BASE_LOW:
        code, _ = reach.search(np.array([p]), np.array([y]))
        assert code[0] == 0  # the grasp itself holds
        assert not reachable(p, ORIGIN, y)
    # farther out the arm stretches one way only: a point whose way down starts out of reach is in reach
    far = (0.79, 0.0, 0.26)
    assert not reachable((far[0], far[1], far[2] + reach.APPROACH), ORIGIN, 0.0)
    assert reachable(far, ORIGIN, 0.0)
