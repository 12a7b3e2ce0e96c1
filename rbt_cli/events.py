"""One typed vocabulary of what happens in a run: event kinds, run outcomes and failure reasons.

The tree's leaves, the tick loop, the trace, the summary and sweeps all speak it. Every member is a
``str`` enum whose value is what the trace and the JSON summary print, so the file formats read the
same as before the vocabulary was typed.
"""

from __future__ import annotations

import enum
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal


class EventKind(str, enum.Enum):
    """Something that happened during a tick (the ``kind`` of a trace event)."""

    LOADED = "loaded"  # the Instantiator put a subtask into the slot
    PREEMPTED = "preempted"  # ... replacing one that was still active
    POSTCONDITION = "postcondition"  # a subtask's postcondition changed its value
    DISTURBANCE = "disturbance"  # a scripted person acted on the scene
    DEADLOCK = "deadlock"  # no subtask is active and the goal is not reached
    RETRY = "retry"  # a failed subtask is loaded again
    FAILED = "failed"  # a subtask failed for good
    GOAL = "goal"  # the goal holds: the run ends


class Outcome(str, enum.Enum):
    """How a run ended."""

    GOAL = "goal"
    DEADLOCK = "deadlock"
    FAILED = "failed"
    BUDGET = "budget"
    INTERRUPTED = "interrupted"


class FailureReason(str, enum.Enum):
    """Why a skill, a subtask or a run failed: the category of a human-readable reason text.

    Sweeps group failures by it; the text beside it says exactly what happened.
    """

    NO_PROGRESS = "no progress"
    UNREACHABLE = "unreachable"
    MISSED = "missed"  # a grasp closed on nothing
    SLIPPED = "slipped"
    TAKEN = "taken"  # a person took the object from the gripper
    NOT_HOLDING = "not holding"
    MISPLACED = "misplaced"  # released off its target
    FULL = "full"  # no free spot in a container or region
    ABSENT = "absent"  # the object is not in the scene
    TIMEOUT = "timeout"
    CANCELLED = "cancelled"
    DEADLOCK = "deadlock"
    BUDGET = "budget"
    PLUGIN = "plugin"  # a plugin's leaf or world misbehaved
    OTHER = "other"


@dataclass
class Event:
    """One event of a tick. ``detail`` holds the kind's own fields (see README "Output formats")."""

    kind: EventKind
    subtask: str = ""
    detail: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"kind": self.kind.value}
        if self.subtask:
            out["subtask"] = self.subtask
        out.update(self.detail)
        return out


#: how a part of an event's words is to be shown: plain, a name (user or plugin text), or a tone a
#: renderer colours (``rbt_cli.report.event_markup``); the words themselves never carry markup
Tone = Literal["", "name", "good", "warn", "bad", "note", "done"]


def describe_parts(e: Event | Mapping[str, Any]) -> list[tuple[str, Tone]]:
    """One event (an :class:`Event`, or a trace line's event) in words, as parts with their tones:
    ``load`` (good), `` ``, ``sort b_box`` (name), `` (19 nodes)``."""
    e = e.as_dict() if isinstance(e, Event) else e
    kind = str(e.get("kind", "?"))
    sub: tuple[str, Tone] = (str(e.get("subtask", "")), "name")
    if kind == EventKind.LOADED:
        return [("load", "good"), (" ", ""), sub, (f" ({e.get('nodes', '?')} nodes)", "")]
    if kind == EventKind.PREEMPTED:
        return [("preempt", "warn"), (" ", ""), sub, (" for ", ""), (str(e.get("by", "?")), "name")]
    if kind == EventKind.POSTCONDITION:
        value: tuple[str, Tone] = ("true", "good") if e.get("value") else ("false", "bad")
        return [(str(e.get("condition", "?")), "name"), (" -> ", ""), value]
    if kind == EventKind.DISTURBANCE:
        to, action = e.get("to"), e.get("action", "?")
        if to:
            where = f" to [{', '.join(f'{v:.3f}' for v in to)}]"
        else:  # where the object's own configuration says: a knock's initial pose, a spawn's position
            where = {"knock": " back to the table", "spawn": " at its position"}.get(action, "")
        parts: list[tuple[str, Tone]] = [("disturbance", "note"), (f": {action} ", "")]
        parts += [(str(e.get("object", "")), "name"), (where, "")]
        dropped = e.get("dropped")
        if dropped:
            parts.append((" (no longer counted: ", ""))
            for k, d in enumerate(dropped):
                parts += [(", ", "")] if k else []
                parts.append((str(d), "name"))
            parts.append((")", ""))
        return parts
    if kind == EventKind.DEADLOCK:
        return [("deadlock", "bad")]
    if kind == EventKind.FAILED:
        return [("failed", "bad"), (" ", ""), sub, (": ", ""), (str(e.get("reason", "")), "name")]
    if kind == EventKind.RETRY:
        left = e.get("retries_left", "?")
        return [
            ("retry", "warn"),
            (" ", ""),
            sub,
            (f" ({left} left): ", ""),
            (str(e.get("reason", "")), "name"),
        ]
    if kind == EventKind.GOAL:
        return [("goal reached", "done")]
    return [(kind, "")]


def describe(e: Event | Mapping[str, Any]) -> str:
    """One event in words, e.g. ``load sort b_box (19 nodes)`` (plain text: no markup)."""
    return "".join(text for text, _ in describe_parts(e))
