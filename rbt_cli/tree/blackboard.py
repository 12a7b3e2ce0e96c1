"""The RBT's blackboard: conditions, sensed values and priorities, owned by one run.

Deliberately not py_trees' process-global blackboard: each run owns its own, tests need no clearing,
and a read is a dict lookup instead of a client's access check (that check dominates a cheap tick).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from rbt_cli.world import Observation


@dataclass(eq=False)
class Blackboard:
    """``conditions``: logical pre/postconditions by label (``"b_box placed"``), sensed every tick.
    ``sensed``: continuous values by key (``"distance b_box"``, metres). ``priorities``: subtask name ->
    priority in [0, 1], or None while the subtask is not active."""

    conditions: dict[str, bool] = field(default_factory=dict)
    sensed: dict[str, float] = field(default_factory=dict)
    priorities: dict[str, float | None] = field(default_factory=dict)
    initialized: bool = False
    priority_changed: bool = False
    holding: str | None = None
    time: float = 0.0


def picked_key(obj: str) -> str:
    return f"{obj} picked"


def placed_key(obj: str) -> str:
    return f"{obj} placed"


def distance_key(obj: str) -> str:
    return f"distance {obj}"


class Sensors:
    """Writes one world :class:`Observation` into the blackboard. Keys are formatted once, not per tick."""

    def __init__(self, objects: tuple[str, ...]) -> None:
        self.keys = [(o, picked_key(o), placed_key(o), distance_key(o)) for o in objects]

    @property
    def condition_keys(self) -> frozenset[str]:
        return frozenset(k for _, p, pl, _ in self.keys for k in (p, pl))

    def write(self, bb: Blackboard, obs: Observation) -> None:
        cond, sensed = bb.conditions, bb.sensed
        picked, placed, dist = obs.picked, obs.placed, obs.distances
        for o, kp, kpl, kd in self.keys:
            cond[kp] = picked[o]
            cond[kpl] = placed[o]
            sensed[kd] = dist[o]
        bb.holding = obs.holding
        bb.time = obs.time
