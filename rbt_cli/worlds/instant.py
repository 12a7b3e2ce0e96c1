"""The instant world: the paper's timing protocol. Every action succeeds at once, and no physics runs.

It is still a world, not a script: it keeps object and gripper positions, and conditions are sensed
from them exactly as in the simulator. A pick moves the gripper to the object and holds it; a place
moves object and gripper to the object's target (SPEC §3), so case study 2's closest-first order means
the same here as in the simulator.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from rbt_cli.events import FailureReason
from rbt_cli.worlds import tabletop
from rbt_cli.worlds.base import (
    SUCCEEDED,
    Disturbance,
    Observation,
    Poses,
    SkillStatus,
    Vec3,
    WorldConfig,
    WorldKind,
    failed,
)


class _InstantSkill:
    """Acts at ``start`` and reports at the first ``poll``: SUCCEEDED, or FAILED for a place of an
    object that is not held (as in the simulator)."""

    def __init__(self, world: InstantWorld, verb: str, obj: str) -> None:
        self.world, self.verb, self.obj = world, verb, obj
        self.status = SUCCEEDED

    def start(self) -> None:
        w = self.world
        if self.verb == "pick":
            w.holding = self.obj
            w.gripper = w.boxes[self.obj]
        elif w.holding != self.obj:
            self.status = failed(f"not holding {self.obj}", FailureReason.NOT_HOLDING)
        else:
            target = w.targets[self.obj]
            w.boxes[self.obj] = target
            w.gripper = target
            w.holding = None

    def poll(self) -> SkillStatus:
        return self.status

    def cancel(self) -> None:
        pass


class InstantWorld:
    """A kinematic world: actions complete in zero time; ``step`` only advances the nominal clock."""

    def __init__(self, config: WorldConfig) -> None:
        self.config = config
        self.boxes: dict[str, Vec3] = {o.name: o.position for o in config.objects}
        self.targets: dict[str, Vec3] = {o.name: o.target for o in config.objects}
        self.gripper: Vec3 = config.gripper_start
        self.holding: str | None = None
        self._ticks = 0
        self._period = 1.0 / config.tick_hz
        self._tol = config.place_tolerance
        # condition and value names are formatted once, not per tick
        self._keys = [(o, tabletop.picked(o), tabletop.placed(o), tabletop.distance(o)) for o in config.names]

    @property
    def time(self) -> float:
        return self._ticks * self._period

    @property
    def tick_period(self) -> float:
        return self._period

    def sense(self) -> Observation:
        g, held, tol, boxes = self.gripper, self.holding, self._tol, self.boxes
        conditions: dict[str, bool] = {}
        values: dict[str, float] = {}
        for name, k_picked, k_placed, k_distance in self._keys:
            pos = boxes[name]
            values[k_distance] = 0.0 if name == held else math.dist(g, pos)
            conditions[k_picked] = name == held
            conditions[k_placed] = name != held and math.dist(pos, self.targets[name]) <= tol
        return Observation(self.time, conditions, values, held, Poses(dict(boxes)), None, g)

    def step(self) -> None:
        self._ticks += 1

    def skill(self, verb: str, params: Mapping[str, str]) -> _InstantSkill:
        return _InstantSkill(self, verb, params["obj"])

    def disturb(self, disturbance: Disturbance) -> None:
        name = disturbance.object
        if self.holding == name:
            self.holding = None
        self.boxes[name] = disturbance.to or self.config.object(name).position

    def halt(self) -> None:
        pass

    def close(self) -> None:
        pass

    def __enter__(self) -> InstantWorld:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


KIND = WorldKind(
    name="instant",
    description="every action succeeds at once, no physics (the paper's timing protocol)",
    open=InstantWorld,
    conditions=tabletop.CONDITIONS,
    values=tabletop.VALUES,
    skills=tabletop.SKILLS,
)
