"""What a run records: one :class:`TickRecord` per tick, and the :class:`RunResult` with its JSON
summary (README "Output formats"; keep it stable). Plain data: rendering lives in ``rbt_cli.report``."""

from __future__ import annotations

import statistics
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from rbt_cli.events import FailureReason, Outcome
from rbt_cli.worlds.base import Observation

FORMAT_VERSION = 1


@dataclass(frozen=True)
class TickRecord:
    """What one tick did. ``tick_ns`` is the only timing field (the tree tick alone, sensing and physics
    excluded). ``observation`` is what the world sensed at the start of the tick: observers get it;
    the records a run keeps do not (not written to the trace yet)."""

    tick: int
    time: float
    status: str
    loaded: str | None
    priorities: dict[str, float | None]
    events: list[dict[str, Any]]
    nodes: int
    tick_ns: int
    # {dotted child-index path: status} of every node the tick visited that is not INVALID (--trace-statuses)
    statuses: dict[str, str] | None = None
    observation: Observation | None = field(default=None, compare=False)

    def as_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "tick": self.tick,
            "time": self.time,
            "status": self.status,
            "loaded": self.loaded,
            "priorities": self.priorities,
            "events": self.events,
            "nodes": self.nodes,
            "tick_ns": self.tick_ns,
        }
        if self.statuses is not None:
            out["statuses"] = self.statuses
        return out


@dataclass
class SubtaskSummary:
    name: str
    object: str
    loads: int = 0
    start: float | None = None
    end: float | None = None
    preemptions: int = 0
    ends: int = field(default=0, repr=False)
    #: its postconditions, as the world senses them at the end of the run
    goal: dict[str, bool] = field(default_factory=dict)


def _round(t: float | None) -> float | None:
    return None if t is None else round(t, 6)


@dataclass
class RunResult:
    """A finished run. ``step_s``: wall seconds in ``world.step()`` (physics, IK and sensing in the
    simulator); ``world_stats``: the world's own breakdown, when it keeps one."""

    scenario: str
    mode: str
    outcome: Outcome
    message: str
    ticks: int
    records: list[TickRecord]
    order: list[str]
    preemptions: int
    nodes_min: int
    nodes_max: int
    tick_ns: list[int]
    instantiation_ns: int
    sim_time_s: float
    wall_time_s: float
    step_s: float
    observers_s: float  # wall seconds observers spent on their own (pictures, videos, pacing)
    subtasks: list[SubtaskSummary]
    reason: FailureReason | None = None
    #: what the world kind adds to the summary from the last observation (the simulator: ``boxes``)
    extra: dict[str, Any] = field(default_factory=dict)
    #: every object at the end: {name: {"position", "orientation", "present"}} (SPEC §5)
    objects: dict[str, dict[str, Any]] = field(default_factory=dict)
    #: the stop signal that came during the run (SIGINT for Ctrl-C): it interrupted it, or came in its
    #: last tick (the run ended on its own; a bench or a sweep still stops)
    signal: int | None = None
    #: disturbances that never fired (the run ended first): {"action", "object", "label"} each
    unfired: list[dict[str, str]] = field(default_factory=list)
    world_stats: dict[str, float] = field(default_factory=dict)

    @property
    def goal_reached(self) -> bool:
        return self.outcome is Outcome.GOAL

    @property
    def tick_time_ms(self) -> float:
        return sum(self.tick_ns) / 1e6

    def summary(self) -> dict[str, Any]:
        """The ``--format json`` summary (documented in README "Output formats"; keep it stable)."""
        ns = sorted(self.tick_ns) or [0]
        p99 = ns[min(len(ns) - 1, round(0.99 * (len(ns) - 1)))]
        out: dict[str, Any] = {
            "format_version": FORMAT_VERSION,
            "scenario": self.scenario,
            "mode": self.mode,
            "goal_reached": self.goal_reached,
            "outcome": self.outcome.value,
            "reason": self.reason.value if self.reason is not None else None,
            "message": self.message,
            "ticks": self.ticks,
            "order": self.order,
            "preemptions": self.preemptions,
            "tick_time_ms": round(self.tick_time_ms, 6),
            "tick_ms": {"median": statistics.median(ns) / 1e6, "p99": p99 / 1e6},
            "instantiation_ms": self.instantiation_ns / 1e6,
            "nodes": {"min": self.nodes_min, "max": self.nodes_max},
            "subtasks": [
                {
                    "name": s.name,
                    "object": s.object,
                    "loads": s.loads,
                    "start": _round(s.start),
                    "end": _round(s.end),
                    "preemptions": s.preemptions,
                    "goal": s.goal,
                }
                for s in self.subtasks
            ],
            "objects": self.objects,
            "unfired": self.unfired,
        }
        for key, value in self.extra.items():  # the kind's own fields: never in place of these
            out.setdefault(key, value)
        if self.world_stats:  # a world that keeps a time breakdown: the simulator
            out.update(
                {
                    "sim_time_s": round(self.sim_time_s, 6),
                    "wall_time_s": round(self.wall_time_s, 6),
                    "physics_time_s": round(self.world_stats.get("physics_s", self.step_s), 6),
                    "step_time_s": round(self.step_s, 6),  # all of world.step(): physics, IK, sensing
                    "realtime_factor": round(self.sim_time_s / self.wall_time_s, 3)
                    if self.wall_time_s
                    else None,
                    "world_time_s": self.world_stats,
                }
            )
        return out


def goals_by_object(subtasks: Iterable[tuple[Any, Any]]) -> dict[str, list[tuple[str, bool]]]:
    """Each object's goals at the end, from ``(object, goal)`` of every subtask (``goal``: its
    postconditions and whether each held, as the summary's ``subtasks[].goal``): what the CLI's
    Objects table and the report page show. An object no subtask is bound to has none."""
    out: dict[str, list[tuple[str, bool]]] = {}
    for obj, goal in subtasks:
        if isinstance(obj, str) and isinstance(goal, Mapping):
            out.setdefault(obj, []).extend((str(label), holds is True) for label, holds in goal.items())
    return out
