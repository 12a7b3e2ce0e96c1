"""What the tree sees of the world, and what it commands: the seam between the RBT and a robot.

A :class:`World` is sensed once per tick (:meth:`World.sense`), stepped once per tick
(:meth:`World.step`) and commanded through :class:`Skill` objects shaped like a ROS 2 action
(start / poll / cancel). The instant world (``rbt_cli.instant``) and the pybullet world
(``rbt_cli.sim``) both implement it, so a real robot can later replace either without touching the tree.
No pybullet here.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Literal, Protocol

Vec3 = tuple[float, float, float]


class SkillState(str, enum.Enum):
    RUNNING = "running"
    SUCCEEDED = "succeeded"
    FAILED = "failed"


@dataclass(frozen=True)
class SkillStatus:
    state: SkillState
    reason: str = ""  # why it failed: "unreachable", "grasp slipped", "timeout after 20.0 s", ...


RUNNING = SkillStatus(SkillState.RUNNING)
SUCCEEDED = SkillStatus(SkillState.SUCCEEDED)


class Skill(Protocol):
    """A long-running robot skill, the shape of a ROS 2 action goal.

    ``start`` sends the goal, ``poll`` is called once per tick and reports progress (it must not block),
    ``cancel`` stops it and halts the arm. A skill object is used for one goal only.
    """

    def start(self) -> None: ...
    def poll(self) -> SkillStatus: ...
    def cancel(self) -> None: ...


@dataclass(frozen=True)
class Observation:
    """One tick's sensing. Conditions are read from the world, never set by the actions.

    distances: gripper-to-object distance in metres (the Emphasizer's stimulus theta).
    picked: held between the fingers and off the table. placed: at rest on its target and released.
    """

    time: float
    distances: dict[str, float]
    picked: dict[str, bool]
    placed: dict[str, bool]
    holding: str | None = None


@dataclass(frozen=True)
class ObjectConfig:
    name: str
    color: tuple[float, float, float, float]
    position: Vec3
    target: Vec3
    yaw: float = 0.0
    size: float = 0.05


@dataclass(frozen=True)
class Region:
    """An axis-aligned box region on the table, for seeded random poses (z is the table top + half size)."""

    low: tuple[float, float]
    high: tuple[float, float]


@dataclass(frozen=True)
class WorldConfig:
    objects: tuple[ObjectConfig, ...]
    robot_base: Vec3 = (0.0, 0.0, 0.0)
    gripper_start: Vec3 = (0.3, 0.0, 0.5)
    physics_hz: float = 240.0
    tick_hz: float = 30.0
    seed: int = 0
    table_height: float = 0.0
    place_tolerance: float = 0.02
    skill_timeout_s: float = 20.0

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(o.name for o in self.objects)

    def object(self, name: str) -> ObjectConfig:
        for o in self.objects:
            if o.name == name:
                return o
        raise KeyError(name)


@dataclass(frozen=True)
class Disturbance:
    """Something a person does to the scene: move a box (on the table or off its target).

    Fired once, at sim time ``at`` or on the first tick that condition label ``when`` holds
    (after ``delay`` seconds of sim time).
    """

    kind: Literal["move", "knock"]
    object: str
    to: Vec3 | None = None  # knock with no "to": back to its initial pose on the table
    at: float | None = None
    when: str | None = None
    delay: float = 0.0
    label: str = field(default="")


class World(Protocol):
    """A robot and its scene. Every call is cheap except :meth:`step` in simulation."""

    config: WorldConfig

    @property
    def time(self) -> float: ...
    @property
    def tick_period(self) -> float: ...
    def sense(self) -> Observation: ...
    def step(self) -> None: ...
    def skill(self, verb: Literal["pick", "place"], obj: str) -> Skill: ...
    def disturb(self, disturbance: Disturbance) -> None: ...
    def halt(self) -> None: ...
    def positions(self) -> dict[str, Vec3]: ...
    def close(self) -> None: ...
