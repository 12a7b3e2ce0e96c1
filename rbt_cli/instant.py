"""The instant world: the paper's timing protocol. Every action succeeds at once, and no physics runs.

It is still a world, not a script: it keeps box and gripper positions, and conditions are sensed
from them exactly as in the simulator. A pick moves the gripper to the box and holds it; a place moves
box and gripper to the box's target (SPEC §3), so case study 2's closest-first order means the same
here as in the simulator.
"""

from __future__ import annotations

import math
from typing import Literal

from rbt_cli.world import SUCCEEDED, Disturbance, Observation, SkillState, SkillStatus, Vec3, WorldConfig


class _InstantSkill:
    """Acts at ``start`` and reports at the first ``poll``: SUCCEEDED, or FAILED for a place of a box
    that is not held (as in the simulator)."""

    def __init__(self, world: InstantWorld, verb: Literal["pick", "place"], obj: str) -> None:
        self.world, self.verb, self.obj = world, verb, obj
        self.status = SUCCEEDED

    def start(self) -> None:
        w = self.world
        if self.verb == "pick":
            w.holding = self.obj
            w.gripper = w.boxes[self.obj]
        elif w.holding != self.obj:
            self.status = SkillStatus(SkillState.FAILED, f"not holding {self.obj}")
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

    @property
    def time(self) -> float:
        return self._ticks * self._period

    @property
    def tick_period(self) -> float:
        return self._period

    def sense(self) -> Observation:
        g, held, tol = self.gripper, self.holding, self._tol
        distances, picked, placed = {}, {}, {}
        for name, pos in self.boxes.items():
            distances[name] = 0.0 if name == held else math.dist(g, pos)
            picked[name] = name == held
            placed[name] = name != held and math.dist(pos, self.targets[name]) <= tol
        return Observation(self.time, distances, picked, placed, held)

    def step(self) -> None:
        self._ticks += 1

    def skill(self, verb: Literal["pick", "place"], obj: str) -> _InstantSkill:
        return _InstantSkill(self, verb, obj)

    def disturb(self, disturbance: Disturbance) -> None:
        name = disturbance.object
        if self.holding == name:
            self.holding = None
        self.boxes[name] = disturbance.to or self.config.object(name).position

    def halt(self) -> None:
        pass

    def positions(self) -> dict[str, Vec3]:
        return dict(self.boxes)

    def close(self) -> None:
        pass

    def __enter__(self) -> InstantWorld:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
