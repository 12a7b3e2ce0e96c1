"""One typed vocabulary of what happens in a run: event kinds, run outcomes and failure reasons.

The tree's leaves, the tick loop, the trace, the summary and sweeps all speak it. Every member is a
``str`` enum whose value is what the trace and the JSON summary print, so the file formats read the
same as before the vocabulary was typed.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Any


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


def describe(e: dict[str, Any], markup: bool = False) -> str:
    """One trace event (``Event.as_dict()`` or a trace line's event) in words, e.g. ``load sort b_box
    (19 nodes)``. With ``markup``: rich colour markup around the verb, names escaped."""
    from rbt_cli.errors import escape, markup_escape

    def paint(text: str, style: str) -> str:
        return f"[{style}]{text}[/]" if markup else text

    def name(text: object) -> str:
        if not markup:
            return str(text)
        return markup_escape(escape(str(text)))  # a name is never read as markup

    kind = str(e.get("kind", "?"))
    sub = name(e.get("subtask", ""))
    if kind == EventKind.LOADED:
        return f"{paint('load', 'green')} {sub} ({e.get('nodes', '?')} nodes)"
    if kind == EventKind.PREEMPTED:
        return f"{paint('preempt', 'yellow')} {sub} for {name(e.get('by', '?'))}"
    if kind == EventKind.POSTCONDITION:
        value = paint("true", "green") if e.get("value") else paint("false", "red")
        return f"{name(e.get('condition', '?'))} -> {value}"
    if kind == EventKind.DISTURBANCE:
        to, action = e.get("to"), e.get("action", "?")
        if to:
            where = f" to [{', '.join(f'{v:.3f}' for v in to)}]"
        else:  # where the object's own configuration says: a knock's initial pose, a spawn's position
            where = {"knock": " back to the table", "spawn": " at its position"}.get(action, "")
        dropped = e.get("dropped")
        if dropped:
            where += f" (no longer counted: {', '.join(name(d) for d in dropped)})"
        return f"{paint('disturbance', 'magenta')}: {action} {name(e.get('object', ''))}{where}"
    if kind == EventKind.DEADLOCK:
        return paint("deadlock", "red")
    if kind == EventKind.FAILED:
        return f"{paint('failed', 'red')} {sub}: {name(e.get('reason', ''))}"
    if kind == EventKind.RETRY:
        left = e.get("retries_left", "?")
        return f"{paint('retry', 'yellow')} {sub} ({left} left): {name(e.get('reason', ''))}"
    if kind == EventKind.GOAL:
        return paint("goal reached", "bold green")
    return kind
