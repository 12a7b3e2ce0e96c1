"""Scripted disturbances: each fires once, at its sim time, or ``delay`` s after its condition first
holds."""

from __future__ import annotations

from collections.abc import Mapping

from rbt_cli.worlds.base import TIME_EPS, Disturbance


class Disturber:
    def __init__(self, disturbances: tuple[Disturbance, ...]) -> None:
        self.pending = list(disturbances)
        self.armed: dict[int, float] = {}

    @property
    def spawn_pending(self) -> bool:
        """A ``spawn`` is still to fire: the scene will change, whatever the tree does."""
        return any(d.kind == "spawn" for d in self.pending)

    def due(self, now: float, conditions: Mapping[str, bool]) -> list[Disturbance]:
        """The disturbances due at sim time ``now`` (each returned once)."""
        fired = []
        for i, d in enumerate(self.pending):
            if d.at is not None:
                if now + TIME_EPS >= d.at:
                    fired.append(d)
                continue
            if i not in self.armed and d.when is not None and conditions.get(d.when):
                self.armed[i] = now  # the condition first holds: the delay runs from here
            if i in self.armed and now + TIME_EPS >= self.armed[i] + d.delay:
                fired.append(d)
        if fired:
            keep = [(i, d) for i, d in enumerate(self.pending) if d not in fired]
            self.armed = {j: self.armed[i] for j, (i, _) in enumerate(keep) if i in self.armed}
            self.pending = [d for _, d in keep]
        return fired
