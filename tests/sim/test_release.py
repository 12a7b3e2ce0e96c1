"""The release (issue 23): no skill's rise starts while the fingers are still opening off an object
they let go of (:meth:`rbt_cli.sim.world.PandaWorld.letting_go`), so the hand never lifts what it put
down. The rule, with a stand-in world: no pybullet."""

from __future__ import annotations

from typing import Any

from rbt_cli.sim.skills import RetreatSkill, _Move


class _Arm:
    waypoint = (0.5, 0.0, 0.05)

    def __init__(self) -> None:
        self.goals: list[Any] = []

    def move_to(self, goal: Any, yaw: Any = None, speed: float = 0.0) -> None:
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
