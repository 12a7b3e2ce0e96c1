"""Observers of a run: they receive tick records, never the tree. The snapshot writer lives here, the
trace writer in ``rbt_cli.runtime.trace``; the CLI's live output is one more observer
(``rbt_cli.commands.run``).

The loop calls :meth:`Observer.started` once, :meth:`Observer.ticked` after every tick,
:meth:`Observer.ending` when the outcome is known (the world still open) and :meth:`Observer.finished`
with the result.
"""

from __future__ import annotations

import time
from pathlib import Path

from rbt_cli.events import EventKind, Outcome
from rbt_cli.runtime.records import RunResult, TickRecord
from rbt_cli.scenario.model import Scenario
from rbt_cli.worlds.base import Renders, Retreats, SkillState, World


class Observer:
    """Watches a run. Override what you need; every method does nothing by default.

    ``seconds``: wall time this observer spent that is not the run's own (pictures, videos, pacing):
    the run's wall time and real-time factor leave it out.
    """

    seconds: float = 0.0

    def started(self, scenario: Scenario) -> None:
        """Before the first tick."""

    def ticked(self, record: TickRecord) -> None:
        """After every tick, with its record."""

    def ending(self, outcome: Outcome) -> None:
        """Once the outcome is known, while the world is still open."""

    def finished(self, result: RunResult) -> None:
        """With the result."""

    def close(self) -> None:
        """Always, last (also after an error)."""


#: Events after which the snapshot writer takes a picture.
SNAPSHOT_EVENTS = frozenset({EventKind.LOADED, EventKind.PREEMPTED, EventKind.DISTURBANCE})


class SnapshotWriter(Observer):
    """``--snapshots DIR``: PNGs of the scene, initial, final, and after every load, preemption and
    disturbance, if the world :class:`~rbt_cli.worlds.base.Renders`. Before the final picture the hand
    is lifted off the last object (if the world :class:`~rbt_cli.worlds.base.Retreats`, at most
    ``retreat_ticks``), so the picture shows every object. ``seconds``: wall time spent here (left
    out of the run's wall time and real-time factor)."""

    def __init__(self, world: World, folder: Path, retreat_ticks: int = 90) -> None:
        self.world, self.folder, self.retreat_ticks = world, folder, retreat_ticks
        self.seconds = 0.0

    def _shoot(self, label: str) -> None:
        world = self.world
        if not isinstance(world, Renders):
            return
        t = time.perf_counter()
        if label == "final" and isinstance(world, Retreats):
            skill = world.retreat()
            skill.start()
            for _ in range(self.retreat_ticks):
                if skill.poll().state is not SkillState.RUNNING:
                    break
                world.step()
        world.render(self.folder / f"{label}.png")
        self.seconds += time.perf_counter() - t

    def started(self, scenario: Scenario) -> None:
        self._shoot("initial")

    def ticked(self, record: TickRecord) -> None:
        if any(e.kind in SNAPSHOT_EVENTS for e in record.events):
            self._shoot(f"tick{record.tick:05d}")

    def ending(self, outcome: Outcome) -> None:
        if outcome is not Outcome.INTERRUPTED:  # after Ctrl-C: no more motion, no more rendering
            self._shoot("final")
