"""The RBT's blackboard: conditions, sensed values and priorities, owned by one run.

Deliberately not py_trees' process-global blackboard: each run owns its own, tests need no clearing,
and a read is a dict lookup instead of a client's access check (that check dominates a cheap tick).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from rbt_cli.worlds.base import Observation


@dataclass(eq=False)
class Blackboard:
    """``conditions``: logical pre/postconditions by label (``"b_box placed"``), sensed every tick.
    ``values``: sensed numbers by name (``"distance b_box"``, metres). ``priorities``: subtask name ->
    priority in [0, 1], or None while the subtask is not active."""

    conditions: dict[str, bool] = field(default_factory=dict)
    values: dict[str, float] = field(default_factory=dict)
    priorities: dict[str, float | None] = field(default_factory=dict)
    initialized: bool = False
    priority_changed: bool = False
    holding: str | None = None
    time: float = 0.0

    def write(self, obs: Observation) -> None:
        """Take one tick's observation (every condition and value the world sensed)."""
        self.conditions.update(obs.conditions)
        self.values.update(obs.values)
        self.holding = obs.holding
        self.time = obs.time
