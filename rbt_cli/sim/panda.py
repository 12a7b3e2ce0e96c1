"""The Franka Panda of ``pybullet_data/franka_panda/panda.urdf``: constants and a Cartesian arm controller.

Joint indices of that URDF: 0-6 the arm's revolute joints, 7 and 8 fixed (flange, hand), 9 and 10 the
prismatic fingers (0-0.04 m each; the URDF's ``mimic`` is ignored by pybullet, so both are driven
alike), 11 the fixed ``panda_grasptarget`` between the fingertips. Link indices equal joint indices.
Indices are looked up by name at load time and checked against these (:mod:`rbt_cli.sim.bullet`).

:class:`PandaArm` moves the grasp point along straight Cartesian segments at a bounded speed (or round
the base's axis, on an arc, where the straight line would pass close to it: :data:`ARC_NEAR`): once
per tick (never per physics step, to keep IK cheap) it advances a waypoint toward the goal, solves IK
for it with a fixed top-down gripper orientation, and sends position targets to the joint motors. The arm
is only ever moved by its motors; joints are reset only once, at construction.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from rbt_cli.tabletop import clearance, geometry, kinematics, places, reach

if TYPE_CHECKING:
    from rbt_cli.sim.engine import Joints

URDF = "franka_panda/panda.urdf"

ARM_JOINTS: tuple[int, ...] = (0, 1, 2, 3, 4, 5, 6)
FINGER_JOINTS: tuple[int, int] = (9, 10)
HAND_LINK_NAME = "panda_hand"
FINGER_LINK_NAMES = ("panda_leftfinger", "panda_rightfinger")
GRASP_LINK_NAME = "panda_grasptarget"
HAND_LINK = 8
GRASP_LINK = 11

# From the URDF (<limit>): radians, N·m, rad/s.
ARM_LOWER, ARM_UPPER = kinematics.LOWER, kinematics.UPPER
ARM_FORCES = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)
FINGER_LOWER, FINGER_UPPER = 0.0, 0.04
FINGER_OPEN = 0.04  # metres per finger: the hand's full 8 cm opening
FINGER_CLOSED = 0.0
FINGER_FORCE = 20.0  # N, the URDF's effort limit

# The usual "ready" configuration: elbow up, hand above the table pointing down.
REST_POSE = kinematics.READY
# Damped-least-squares steps per tick from the last joint targets (the waypoint moves at most 1.7 cm a
# tick), and how much of the way to the goal's arm pose each step turns the arm in the null space.
TRACK_ITERATIONS = 4
REST_GAIN = 0.04
# A goal that moves less than this (m, rad of yaw) from the one its arm pose was found for keeps it
# (a goal tracking a box is re-set every tick).
REPOSE_MOVE = 0.01

TRAVEL_SPEED = 0.5  # m/s of the Cartesian waypoint in free space
# A straight move whose line passes closer than this (m) to the base's axis goes round it instead, on
# an arc about the axis: a straight line behind the robot sweeps the hand through its own shoulder.
ARC_NEAR = 0.25
ARC_DIP = 0.01  # m the line must come closer to the axis than its ends do, for an arc
APPROACH_SPEED = 0.2  # m/s near a box
TOUCH_SPEED = 0.1  # m/s for the last centimetres before a held box touches down
YAW_SPEED = 2.0  # rad/s of the gripper's yaw waypoint
# Stiffer than pybullet's default position gain (0.1), so the hand tracks a moving waypoint within a
# few millimetres; the motors are still force-limited to the URDF's efforts.
POSITION_GAIN = 0.3
FINGER_GAIN = 0.2


def grasp_yaw(box_yaw: float) -> float:
    """The gripper yaw in [-pi/4, pi/4] that closes on two opposite faces of a box at ``box_yaw``."""
    quarter = math.pi / 2
    return (box_yaw + quarter / 2) % quarter - quarter / 2


def finger_opening(width: float) -> float:
    """How far each finger opens (m from the middle) for an object ``width`` across the fingers
    (:func:`rbt_cli.tabletop.places.opening`, SPEC §6)."""
    return places.opening(width)


def closing_yaw(direction: float) -> float:
    """The gripper yaw whose fingers close along ``direction`` (radians in the plane)."""
    return geometry.half_turn(direction - math.pi / 2)


def _passes_near(a: Sequence[float], b: Sequence[float], axis: tuple[float, float], near: float) -> bool:
    """Whether the straight line from ``a`` to ``b`` passes closer than ``near`` (horizontally) to the
    vertical ``axis`` between its ends, and closer than both ends by more than :data:`ARC_DIP` (not a
    move up or down, nor one that only heads in toward the axis)."""
    ax, ay = a[0] - axis[0], a[1] - axis[1]
    dx, dy = b[0] - a[0], b[1] - a[1]
    length2 = dx * dx + dy * dy
    if length2 < 1e-12:
        return False
    t = min(1.0, max(0.0, -(ax * dx + ay * dy) / length2))
    closest = math.hypot(ax + t * dx, ay + t * dy)
    ends = min(math.hypot(ax, ay), math.hypot(ax + dx, ay + dy))
    return closest < near and closest < ends - ARC_DIP


@dataclass
class Timing:
    """Cumulative wall seconds spent in pybullet calls, by kind (see ``PandaWorld.stats``)."""

    physics_s: float = 0.0
    ik_s: float = 0.0
    sense_s: float = 0.0
    render_s: float = 0.0
    physics_steps: int = 0
    ticks: int = 0


class PandaArm:
    """A fixed-base Panda driven through an engine's :class:`~rbt_cli.sim.engine.Joints`: Cartesian
    waypoint motion and finger commands.

    ``move_to`` sets a goal; :meth:`update` (once per tick) advances the waypoint and commands the motors.
    """

    def __init__(self, joints: Joints, tick_period: float, timing: Timing) -> None:
        self._joints = joints
        self.body = joints.robot
        self._dt = tick_period
        self._timing = timing
        self._goal: tuple[float, float, float] | None = None
        self._goal_yaw = 0.0
        self._speed = TRAVEL_SPEED
        self._waypoint = (0.0, 0.0, 0.0)
        self._yaw = 0.0
        self._finger_target = FINGER_OPEN
        self._joint_targets: list[float] = list(REST_POSE)
        position = joints.origin  # the base link's frame: the kinematics' origin
        self._base = (float(position[0]), float(position[1]))
        self._origin = np.array(position, dtype=float)
        self._arc = False  # this move goes round the base's axis
        # the model's arm pose at the goal, and the goal and yaw it was found for
        self._rest: np.ndarray | None = None
        self._rest_for: tuple[float, float, float, float] | None = None
        # the arm's posture this move is drawn toward (rbt_cli.tabletop.clearance), None: as the IK has it
        self._posture: tuple[float, ...] | None = None
        # where (x, y) and on which posture the arm last moved with one, for a rise the same way
        # (rbt_cli.sim.skills): kept across skills, as the arm's own pose is
        self.came_down: tuple[tuple[float, float], clearance.Posture] | None = None

    # -- construction ------------------------------------------------------------------------------

    def reset_to(self, position: Sequence[float], yaw: float = 0.0) -> None:
        """Place the arm (by joint reset, construction only) with its grasp point at ``position``."""
        self._joints.reset_joints(REST_POSE, FINGER_OPEN)
        target = (float(position[0]), float(position[1]), float(position[2]))
        self._repose(target, yaw)
        assert self._rest is not None
        pose = [float(v) for v in self._rest[0]]
        self._joints.reset_joints(pose, FINGER_OPEN)
        self._joint_targets = pose
        self._waypoint = target
        self._yaw = yaw
        self._goal = None
        self._goal_yaw = yaw
        self._finger_target = FINGER_OPEN
        self._command()

    # -- state -------------------------------------------------------------------------------------

    def grasp_pose(self) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
        """World position and orientation of the grasp point between the fingertips."""
        return self._joints.grasp_pose()

    def grasp_position(self) -> tuple[float, float, float]:
        return self.grasp_pose()[0]

    def joint_positions(self) -> list[float]:
        return self._joints.arm_positions()

    def joint_velocities(self) -> list[float]:
        return self._joints.arm_velocities()

    def finger_positions(self) -> tuple[float, float]:
        return self._joints.finger_positions()

    @property
    def goal(self) -> tuple[float, float, float] | None:
        return self._goal

    @property
    def yaw(self) -> float:
        return self._yaw

    @property
    def waypoint(self) -> tuple[float, float, float]:
        return self._waypoint

    def waypoint_at_goal(self) -> bool:
        """The interpolated waypoint (position and yaw) has reached the goal, to within 0.1 mm / 0.001 rad.

        Not exact equality: a goal that tracks a box is re-set every tick, a hair off the last one.
        """
        if self._goal is None:
            return True
        return math.dist(self._waypoint, self._goal) <= 1e-4 and abs(self._yaw - self._goal_yaw) <= 1e-3

    def error_to_goal(self) -> float:
        """Distance (m) from the actual grasp point to the goal (or to the held waypoint)."""
        return math.dist(self.grasp_position(), self._goal if self._goal is not None else self._waypoint)

    # -- commands ----------------------------------------------------------------------------------

    def move_to(
        self,
        goal: Sequence[float],
        yaw: float | None = None,
        speed: float = TRAVEL_SPEED,
        posture: Sequence[float] | None = None,
    ) -> None:
        """Head for ``goal`` along a straight line (or round the base: :data:`ARC_NEAR`) at ``speed``
        m/s, from where the waypoint is now, turning the gripper to ``yaw`` (None: as it is) on the
        way; the yaw is taken at the turn the wrist can make there
        (:func:`rbt_cli.tabletop.reach.arm_yaw`). With ``posture`` (joints), the arm is drawn toward it
        on the way, the hand on its line (:func:`rbt_cli.tabletop.clearance.track`): the posture that
        keeps the arm clear of what stands on the table; else toward the reach model's arm pose at the
        goal (:func:`rbt_cli.tabletop.reach.search`)."""
        self._posture = None if posture is None else tuple(posture)
        goal3 = (float(goal[0]), float(goal[1]), float(goal[2]))
        if goal3 != self._goal:
            self._arc = _passes_near(self._waypoint, goal3, self._base, ARC_NEAR)
        self._goal = goal3
        # the yaw's turn for the goal (the held one's too: a wrist turned for a point behind the robot
        # would be past its limit back in front)
        self._goal_yaw = reach.arm_yaw(goal3, self._base, self._goal_yaw if yaw is None else yaw)
        self._speed = speed
        last = self._rest_for
        # the model's pose at the goal draws the arm only when no posture does (it depends on the goal and
        # yaw alone: a later move without a posture finds it again for its own goal)
        if posture is None and (
            last is None
            or math.dist(last[:3], goal3) > REPOSE_MOVE
            or abs(last[3] - self._goal_yaw) > REPOSE_MOVE
        ):
            self._repose(goal3, self._goal_yaw)

    def rebase(self) -> None:
        """Restart interpolation from the actual grasp point (for a new skill); joints keep their targets."""
        self._waypoint = self.grasp_position()
        self._goal = None
        self._goal_yaw = self._yaw

    def hold(self) -> None:
        """Stop where the arm is now: hold the current joint positions and drop the goal."""
        self._joint_targets = self.joint_positions()
        self._goal = None
        self._waypoint = self.grasp_position()
        self._goal_yaw = self._yaw
        self._command()

    def open_fingers(self, width: float | None = None) -> None:
        """Open to ``width`` plus the room of :func:`finger_opening` on each side, or fully when no width
        is given."""
        self._finger_target = FINGER_OPEN if width is None else finger_opening(width)
        self._command_fingers()

    def close_fingers(self) -> None:
        self._finger_target = FINGER_CLOSED
        self._command_fingers()

    @property
    def fingers_closing(self) -> bool:
        return self._finger_target == FINGER_CLOSED

    def fingers_opened(self, tolerance: float = 0.002) -> bool:
        """Whether both fingers are within ``tolerance`` (m) of the opening they were last commanded to."""
        return all(abs(q - self._finger_target) <= tolerance for q in self.finger_positions())

    def update(self) -> None:
        """Once per tick: advance the waypoint toward the goal, solve IK for it and command the joints."""
        if self._goal is None:
            return
        step = self._speed * self._dt
        yaw_step = YAW_SPEED * self._dt
        dyaw = self._goal_yaw - self._yaw
        if self._arc:
            f = self._arc_step(self._goal, step)
        else:
            delta = [g - w for g, w in zip(self._goal, self._waypoint, strict=True)]
            remaining = math.sqrt(sum(d * d for d in delta))
            f = 1.0 if remaining <= step else step / remaining
            self._waypoint = (
                self._goal
                if f == 1.0
                else (
                    self._waypoint[0] + delta[0] * f,
                    self._waypoint[1] + delta[1] * f,
                    self._waypoint[2] + delta[2] * f,
                )
            )
        if f < 1.0:
            # the yaw keeps pace with the way, so the wrist's turn relative to the arm goes straight from
            # the start's to the goal's as the arm turns round the base, never past either
            yaw_step = min(yaw_step, abs(dyaw) * f)
        self._yaw = self._goal_yaw if abs(dyaw) <= yaw_step else self._yaw + math.copysign(yaw_step, dyaw)
        if self._posture is None:
            self._joint_targets = self._ik(self._waypoint, self._yaw)
        else:
            self._joint_targets = clearance.track(
                self._waypoint, self._yaw, self._joint_targets, self._posture, self._origin.tolist()
            )
        self._command()

    # -- internals ---------------------------------------------------------------------------------

    def _arc_step(self, goal: tuple[float, float, float], step: float) -> float:
        """Advance the waypoint ``step`` m toward the goal on the arc about the base's axis (radius,
        angle and height each linear, the angle never across the back, where the base joint cannot
        turn); returns the fraction of the remaining way it moved (1: arrived)."""
        bx, by = self._base
        (wx, wy, wz), (gx, gy, gz) = self._waypoint, goal
        r0, a0 = math.hypot(wx - bx, wy - by), math.atan2(wy - by, wx - bx)
        r1, a1 = math.hypot(gx - bx, gy - by), math.atan2(gy - by, gx - bx)
        dr, da, dz = r1 - r0, a1 - a0, gz - wz
        length = math.sqrt(dr * dr + (max(r0, r1) * da) ** 2 + dz * dz)
        if length <= step:
            self._waypoint = goal
            return 1.0
        f = step / length
        r, a = r0 + dr * f, a0 + da * f
        self._waypoint = (bx + r * math.cos(a), by + r * math.sin(a), wz + dz * f)
        return f

    def _repose(self, goal: tuple[float, float, float], yaw: float) -> None:
        """Take the model's arm pose for a grasp at ``goal`` and ``yaw``
        (:func:`rbt_cli.tabletop.reach.search`) as the one the arm is drawn toward."""
        start = time.perf_counter()
        point = np.array([goal]) - self._origin
        _, q = reach.search(point, np.array([yaw]))
        self._rest = q
        self._rest_for = (*goal, yaw)
        self._timing.ik_s += time.perf_counter() - start

    def _ik(self, position: Sequence[float], yaw: float) -> list[float]:
        """The joint targets for the grasp point at ``position`` and ``yaw``: :data:`TRACK_ITERATIONS`
        steps of the model's IK from the last targets, drawn toward the goal's arm pose."""
        start = time.perf_counter()
        q, _, _ = kinematics.solve(
            np.array([position]) - self._origin,
            np.array([yaw]),
            np.array([self._joint_targets]),
            TRACK_ITERATIONS,
            rest=self._rest,
            rest_gain=REST_GAIN,
        )
        self._timing.ik_s += time.perf_counter() - start
        return [float(v) for v in q[0]]

    def _command(self) -> None:
        self._joints.drive_arm(self._joint_targets)
        self._command_fingers()

    def _command_fingers(self) -> None:
        self._joints.drive_fingers(self._finger_target)
