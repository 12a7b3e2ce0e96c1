"""Watching for runs that go round in circles: a subtask tried again and again while its goal comes no
closer ends the run with a "no progress" failure, long before the budget.

An *attempt* is a skill the subtask's subtree starts (``pick b_box`` again after a drop, a place that
ended without the goal, a reload after a preemption). A subtask makes *progress* when one more of its
postconditions holds than ever before, or its goal value (``distance a to target``, ``distance a to
bin``; :attr:`~rbt_cli.tree.context.SubtaskState.goal_value`) comes :data:`CLOSER` nearer than ever
before. When one skill of a subtask has been started :data:`ATTEMPTS` times since its last progress,
the run has stalled. A disturbance of one of the subtask's objects starts the count afresh: a person
who knocks a box off its target legitimately undoes the goal.

A subtree can also stall without starting anything: it succeeds (its own goal holds) while the
subtask's postconditions do not (a ``post`` that names what the template does not do). Its subtask
stays the most urgent, nothing is left to start, and the run would wait for the budget: after
:data:`IDLE_S` sim seconds of that it has stalled too.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from rbt_cli.tree.context import SubtaskState

#: starts of one skill, since the subtask's last progress, that make a stall
ATTEMPTS = 5
#: metres the goal value must improve on its best to count as progress
CLOSER = 0.01
#: sim seconds a subtree may succeed while its subtask's postconditions do not hold (the world may
#: still be settling: a box coming to rest makes "placed" true a few ticks after the skill ended)
IDLE_S = 2.0


@dataclass
class _Watch:
    best_done: int = -1
    best_distance: float = float("inf")
    starts: Counter[str] = field(default_factory=Counter)
    failures: Counter[str] = field(default_factory=Counter)
    idle_since: float | None = None  # sim time its subtree began to succeed without its goal


@dataclass(frozen=True)
class Stall:
    subtask: str
    objects: tuple[str, ...]
    skill: str
    attempts: int
    failures: tuple[tuple[str, int], ...]
    #: postconditions that do not hold while its subtree succeeds (an idle stall), else ()
    missing: tuple[str, ...] = ()
    idle_s: float = 0.0  # how long (sim seconds) it has been so

    @property
    def message(self) -> str:
        if self.missing:
            return (
                f"no progress: the subtree of subtask '{self.subtask}' succeeds but its postcondition "
                + ", ".join(f"'{k}'" for k in self.missing)
                + f" does not hold, and nothing is left to start ({self.idle_s:g} s); does its 'post' "
                "name what its template does?"
            )
        what = ", ".join(self.objects) or "its goal"
        kept = "; ".join(f"{text} (x{n})" for text, n in self.failures)
        return (
            f"no progress: subtask '{self.subtask}' started '{self.skill}' {self.attempts} times without "
            f"{what} coming closer to its goal" + (f"; what kept failing: {kept}" if kept else "")
        )


class ProgressWatch:
    """One run's watch over its subtasks (see the module docstring). Pure: fed once per tick."""

    def __init__(self, subtasks: Sequence[SubtaskState], attempts: int = ATTEMPTS) -> None:
        self.subtasks = {st.name: st for st in subtasks}
        self.attempts = attempts
        self.watches = {st.name: _Watch() for st in subtasks}

    def disturbed(self, obj: str) -> None:
        """A person acted on ``obj``: every subtask about it starts its count afresh."""
        for name, st in self.subtasks.items():
            if obj in st.objects:
                self.watches[name] = _Watch()

    def update(
        self,
        loaded: str | None,
        starts: Sequence[str],
        failure: str,
        conditions: Mapping[str, bool],
        values: Mapping[str, float],
        time: float = 0.0,
        succeeded: bool = False,
    ) -> Stall | None:
        """Account one tick at sim ``time``: the loaded subtask, the skills it started, a new failure
        text (or '') and whether its subtree returned SUCCESS. Returns the stall, if this tick makes
        one."""
        if loaded is None or loaded not in self.subtasks:
            return None
        st, w = self.subtasks[loaded], self.watches[loaded]
        done = sum(1 for k in st.post if conditions.get(k, False))
        if not succeeded or starts or done == len(st.post):
            w.idle_since = None
        elif w.idle_since is None:
            w.idle_since = time
        elif time - w.idle_since >= IDLE_S:
            missing = tuple(k for k in st.post if not conditions.get(k, False))
            return Stall(loaded, st.objects, "", 0, (), missing, round(time - w.idle_since, 3))
        distance = values.get(st.goal_value, float("inf")) if st.goal_value else float("inf")
        if done > w.best_done or distance < w.best_distance - CLOSER:
            w.best_done = max(w.best_done, done)
            w.best_distance = min(w.best_distance, distance)
            w.starts.clear()
            w.failures.clear()
        if failure:
            w.failures[failure] += 1
        for label in starts:
            w.starts[label] += 1
            if w.starts[label] >= self.attempts:
                return Stall(loaded, st.objects, label, w.starts[label], tuple(w.failures.most_common(3)))
        return None
