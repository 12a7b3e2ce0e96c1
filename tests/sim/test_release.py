"""The release (issue 23): no skill's rise starts while the fingers are still opening off an object
they let go of (:meth:`rbt_cli.sim.world.PandaWorld.letting_go`), so the hand never lifts what it put
down; and the hand yaw it lets go at keeps the wrist clear of its limit. Pure Python: no pybullet."""

from __future__ import annotations

import math
from typing import Any

import pytest

from rbt_cli.sim.skills import RetreatSkill, _Move


class _Arm:
    waypoint = (0.5, 0.0, 0.05)
    came_down = None

    def __init__(self) -> None:
        self.goals: list[Any] = []

    def move_to(self, goal: Any, yaw: Any = None, speed: float = 0.0, posture: Any = None) -> None:
        self.goals.append(goal)

    def waypoint_at_goal(self) -> bool:
        return False


class _World:
    """As much of a PandaWorld as a rise reads."""

    holding = None
    time = 0.0

    def __init__(self) -> None:
        self.arm = _Arm()
        self.opening = True

    def letting_go(self) -> bool:
        return self.opening

    def tallest(self, exclude: str | None = None) -> float:
        return 0.0


def test_a_rise_waits_while_the_fingers_open_off_what_they_let_go_of() -> None:
    world = _World()
    skill = RetreatSkill(world, "")  # type: ignore[arg-type]
    assert skill._rise() is _Move.MOVING
    assert world.arm.goals == []  # the hand holds where it let go
    world.opening = False
    assert skill._rise() is _Move.MOVING
    assert world.arm.goals == [(0.5, 0.0, 0.1)]  # then straight up to the travel height


def test_the_release_yaw_is_the_nearer_equivalent_unless_the_wrist_nears_its_limit() -> None:
    from rbt_cli.tabletop import kinematics, reach

    base = (0.0, 0.0, 0.0)
    # in front of the robot, the nearer of two hand yaws a half turn apart
    assert reach.wrist_yaw((0.5, 0.0, 0.03), base, -1.5, 1.5) == pytest.approx(-1.5 + math.pi)
    assert reach.wrist_yaw((0.5, 0.0, 0.03), base, 0.2, 0.0) == pytest.approx(0.2)
    # bins seed 14: over a bin to the left (joint 1 at 0.75 rad), yaw -1.5 would take joint 7 (about
    # joint 1 + pi/4 - yaw) to 3.03 rad, past its 2.97 rad limit; the same yaw a half turn on is mid-range
    point = (0.34, 0.315, 0.065)
    yaw = reach.wrist_yaw(point, base, -1.5, -1.2)
    assert yaw == pytest.approx(-1.5 + math.pi)
    assert reach.reachable(point, base, yaw) and not reach.reachable(point, base, -1.5)
    joint7 = math.atan2(point[1], point[0]) + math.pi / 4 - yaw
    assert abs(joint7) < kinematics.UPPER[6] - reach.FLANGE_ROOM
