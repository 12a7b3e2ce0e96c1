"""The world settings only the simulator reads (``physics_hz``, ``skill_timeout_s``): their defaults,
their JSON Schema, and how they are read from a scenario's ``world``. No pybullet."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

#: JSON Schema ``properties`` of the simulator's own ``world`` settings.
SCHEMA: dict[str, Any] = {
    "physics_hz": {
        "type": "number",
        "minimum": 60,
        "maximum": 10000,
        "description": "Physics steps per sim second, 60-10000 and a whole multiple of tick_hz (the "
        "shipped scenarios are tuned and measured at 240).",
    },
    "skill_timeout_s": {
        "type": "number",
        "exclusiveMinimum": 0,
        "maximum": 600,
        "description": "Sim seconds before any skill gives up, at most 600 (without it: each verb its own).",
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
    """Why ``physics_hz`` cannot step ``tick_hz`` (one tick is a whole number of physics steps), or None."""
    ratio = physics_hz / tick_hz
    if ratio < 1 or abs(ratio - round(ratio)) > 1e-9:
        return f"physics_hz / tick_hz must be a whole number >= 1, got {ratio:g}"
    return None
