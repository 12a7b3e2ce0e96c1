"""When a run ends, and why: a pure function of one tick's result (no tree, no world).

Order of the checks, per tick: the tree succeeded (goal); the tree failed (retry the loaded subtask
while it has retries left, else the run failed); the Emphasizer reported a deadlock; the loaded
subtask stalled (no progress, :mod:`rbt_cli.runtime.progress`); the tick or
sim-time budget is spent. Otherwise the run goes on.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from py_trees.common import Status

from rbt_cli.events import Event, EventKind, FailureReason, Outcome


@dataclass(frozen=True)
class TickResult:
    """What the loop knows after ticking: the root's status and the tick's events so far."""

    tick: int
    time: float
    status: Status
    events: tuple[Event, ...]
    loaded: str | None  # the loaded subtask, if any
    retries_left: int  # of the loaded subtask
    failure: str = ""  # the last leaf failure's text, e.g. "pick b_box: grasp slipped"
    failure_code: FailureReason | None = None
    stall: str = ""  # a "no progress" message (rbt_cli.runtime.progress), if this tick stalled


@dataclass(frozen=True)
class Budget:
    ticks: int
    sim_time_s: float


@dataclass(frozen=True)
class Verdict:
    """``outcome`` None: the run goes on. ``events``: to add to this tick's record. ``retry``: load the
    failed subtask afresh."""

    outcome: Outcome | None = None
    message: str = ""
    reason: FailureReason | None = None
    events: tuple[Event, ...] = field(default=())
    retry: bool = False


GO_ON = Verdict()


def decide(t: TickResult, budget: Budget) -> Verdict:
    """The verdict on tick ``t`` (see the module docstring for the order of the checks)."""
    if t.status == Status.SUCCESS:
        return Verdict(Outcome.GOAL, f"goal reached after {t.tick} ticks", None, (Event(EventKind.GOAL),))
    retry: tuple[Event, ...] = ()
    if t.status == Status.FAILURE and t.loaded is not None and t.retries_left > 0:
        retry = (Event(EventKind.RETRY, t.loaded, {"reason": t.failure, "retries_left": t.retries_left - 1}),)
    elif t.status == Status.FAILURE:
        name = t.loaded or "the tree"
        message = f"subtask '{name}' failed: {t.failure or 'a subtree returned FAILURE'}"
        event = Event(EventKind.FAILED, t.loaded or "", {"reason": t.failure})
        return Verdict(Outcome.FAILED, message, t.failure_code or FailureReason.OTHER, (event,))
    deadlock = next((e for e in t.events if e.kind is EventKind.DEADLOCK), None)
    if deadlock is not None:
        unmet = deadlock.detail["unmet"]
        parts = [f"'{n}' needs {', '.join(repr(u) for u in us)}" for n, us in unmet.items() if us]
        message = "deadlock: no subtask is active and the goal is not reached" + (
            "; " + "; ".join(parts) if parts else ""
        )
        return Verdict(Outcome.DEADLOCK, message, FailureReason.DEADLOCK, retry, retry=bool(retry))
    if t.stall:
        event = Event(EventKind.FAILED, t.loaded or "", {"reason": t.stall})
        return Verdict(Outcome.FAILED, t.stall, FailureReason.NO_PROGRESS, (event,))
    if t.tick >= budget.ticks or t.time >= budget.sim_time_s:
        message = (
            f"budget exhausted after {t.tick} ticks ({t.time:.1f} s of sim time) without reaching the goal"
        )
        return Verdict(Outcome.BUDGET, message, FailureReason.BUDGET, retry, retry=bool(retry))
    return Verdict(events=retry, retry=True) if retry else GO_ON
