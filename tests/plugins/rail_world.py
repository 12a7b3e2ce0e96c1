"""A whole world in a plugin: tokens on a rail, pushed home by a carriage. Nothing in rbt knows it.

The world is kinematic and one-dimensional: each token sits at an x on the rail and has a home x (its
``target``). The skill ``slide {tok}`` moves the carriage to the token and then token and carriage
towards home by ``rail_speed`` metres per tick (the kind's own setting, checked by the kind). It
senses ``{tok} home`` (within 1 mm of home) and the value ``distance {tok}`` (carriage to token).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from rbt_cli.plugin import (
    RUNNING,
    SUCCEEDED,
    Disturbance,
    ObjectState,
    Observation,
    Problem,
    Registry,
    SkillInfo,
    SkillPattern,
    SkillStatus,
    WorldConfig,
    WorldKind,
)

RBT_PLUGIN_API = 1
TOLERANCE = 0.001


def home(tok: str) -> str:
    return f"{tok} home"


class Slide:
    def __init__(self, world: RailWorld, tok: str) -> None:
        self.world, self.tok, self.phase = world, tok, "new"

    def start(self) -> None:
        self.world.carriage = self.world.x[self.tok]  # the carriage couples to the token
        self.world.busy = self
        self.phase = "pushing"

    def poll(self) -> SkillStatus:
        w = self.world
        goal = w.home[self.tok]
        if abs(w.x[self.tok] - goal) <= TOLERANCE:
            w.busy = None
            return SUCCEEDED
        return RUNNING

    def cancel(self) -> None:
        self.world.busy = None

    def advance(self) -> None:
        w = self.world
        x, goal = w.x[self.tok], w.home[self.tok]
        step = max(-w.speed, min(w.speed, goal - x))
        w.x[self.tok] = w.carriage = x + step


class RailWorld:
    def __init__(self, config: WorldConfig) -> None:
        self.config = config
        self.x = {o.name: o.position[0] for o in config.objects}
        self.home = {o.name: o.target[0] for o in config.objects}
        self.speed = float(config.settings.get("rail_speed", 0.05))
        self.carriage = 0.0
        self.busy: Slide | None = None
        self.ticks = 0

    @property
    def time(self) -> float:
        return self.ticks / self.config.tick_hz

    @property
    def tick_period(self) -> float:
        return 1.0 / self.config.tick_hz

    def sense(self) -> Observation:
        conditions = {home(t): abs(x - self.home[t]) <= TOLERANCE for t, x in self.x.items()}
        values = {f"distance {t}": abs(x - self.carriage) for t, x in self.x.items()}
        objects = {t: ObjectState((x, 0.0, 0.0)) for t, x in self.x.items()}
        skill = SkillInfo("slide", (("tok", self.busy.tok),), self.busy.phase) if self.busy else None
        return Observation(self.time, conditions, values, None, objects, skill)

    def step(self) -> None:
        if self.busy is not None:
            self.busy.advance()
        self.ticks += 1

    def skill(self, verb: str, params: Mapping[str, str]) -> Slide:
        return Slide(self, params["tok"])

    def disturb(self, disturbance: Disturbance) -> None:
        if disturbance.to is not None:
            self.x[disturbance.object] = disturbance.to[0]

    def halt(self) -> None:
        self.busy = None

    def close(self) -> None:
        pass


def check(config: WorldConfig) -> list[Problem]:
    speed: Any = config.settings.get("rail_speed", 0.05)
    if not 0 < float(speed) <= 0.5:
        return [Problem("", "", "rail_speed", f"must be in (0, 0.5] m per tick, got {speed}")]
    return []


KIND = WorldKind(
    name="rail",
    description="tokens on a rail, pushed home (a test plugin)",
    open=RailWorld,
    conditions=("{tok} home",),
    values=("distance {tok}",),
    skills=(SkillPattern("slide {tok}", "slide", ("tok",), "push the token home along the rail"),),
    check=check,
    settings={"rail_speed": {"type": "number"}},
)


def register(registry: Registry) -> None:
    registry.world(KIND)
