"""The world settings only the simulator reads (``physics_hz``, ``skill_timeout_s``): their defaults,
their JSON Schema, and how they are read from a scenario's ``world``. No pybullet."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

#: The rates at which every shipped task reaches its goal in the simulator, measured over the six
#: tasks (case1, case2, stack, bins, push, clear-table; README "Simulator"): physics_hz 120, 240 and
#: 480 at 30 ticks a second, and tick_hz 20 to 240 at 240 Hz physics. Outside them some fail (physics
#: 60: bins; 960: case2 and bins; tick_hz 5-15: up to 3 of the 6), so a scenario may not ask for them.
PHYSICS_HZ = (120, 480)
TICK_HZ = (20, 240)

#: JSON Schema ``properties`` of the simulator's own ``world`` settings.
SCHEMA: dict[str, Any] = {
    "physics_hz": {
        "type": "number",
        "minimum": PHYSICS_HZ[0],
        "maximum": PHYSICS_HZ[1],
        "description": f"Physics steps per sim second, {PHYSICS_HZ[0]}-{PHYSICS_HZ[1]} and a whole "
        "multiple of tick_hz: the rates at which every shipped task reaches its goal (the skills' "
        "gains and the grasp are tuned at 240).",
    },
    "skill_timeout_s": {
        "type": "number",
        "minimum": 5,
        "maximum": 600,
        "description": "Sim seconds before any skill gives up, 5-600 (a skill of the shipped tasks takes "
        "1-4 s; without it: each verb its own, 10-40 s).",
    },
}


@dataclass(frozen=True)
class SimSettings:
    """``physics_hz``: physics steps per simulated second (a whole multiple of ``tick_hz``).
    ``skill_timeout_s``: sim seconds after which any skill gives up; None (not given): each verb's own
    default (``rbt_cli.sim.skills.TIMEOUTS``)."""

    physics_hz: float = 240.0
    skill_timeout_s: float | None = None

    @classmethod
    def of(cls, settings: Mapping[str, Any]) -> SimSettings:
        timeout = settings.get("skill_timeout_s")
        return cls(
            physics_hz=float(settings.get("physics_hz", cls.physics_hz)),
            skill_timeout_s=None if timeout is None else float(timeout),
        )


def ratio_problem(physics_hz: float, tick_hz: float) -> str | None:
    """Why the simulator cannot tick at ``tick_hz`` with ``physics_hz``, or None: one tick is a whole
    number of physics steps, and the tick rate is one the skills were measured at (:data:`TICK_HZ`)."""
    if not TICK_HZ[0] <= tick_hz <= TICK_HZ[1]:
        low, high = TICK_HZ
        measured = "the rates its skills are measured at"
        return f"the simulator ticks at {low}-{high} Hz ({measured}), not {tick_hz:g}"
    ratio = physics_hz / tick_hz
    if ratio < 1 or abs(ratio - round(ratio)) > 1e-9:
        return f"physics_hz / tick_hz must be a whole number >= 1, got {ratio:g}"
    return None
