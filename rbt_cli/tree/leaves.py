"""The RBT's leaf behaviours (conditions, the blackboard initialiser, skills) and their lean base.

Each docstring says what the leaf returns and which blackboard keys it reads and writes.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from typing import Protocol

from py_trees.behaviour import Behaviour
from py_trees.common import Status

from rbt_cli.events import FailureReason
from rbt_cli.tree.blackboard import Blackboard
from rbt_cli.tree.context import RunContext
from rbt_cli.tree.nodes import init_behaviour
from rbt_cli.worlds.base import Skill, SkillState


class LeanBehaviour(Behaviour):
    """A py_trees leaf with the same tick/stop semantics as ``Behaviour``, minus per-tick overhead that
    a leaf of ours never needs: debug-log f-strings formatted on every tick and stop (even with logging
    off), ``list(Status)`` rebuilt on every tick to validate ``update()``'s result, and a fresh
    generator allocated on every stop. Measured: about a third of a cheap leaf's tick. It is also built
    without py_trees' per-node ``uuid4`` (see :func:`rbt_cli.tree.nodes.init_behaviour`)."""

    def __init__(self, name: str) -> None:
        init_behaviour(self, name)

    def tick(self) -> Iterator[Behaviour]:
        if self.status != Status.RUNNING:
            self.initialise()
        new_status = self.update()
        if new_status != Status.RUNNING:
            self.terminate(new_status)
        self.status = new_status
        yield self

    def stop(self, new_status: Status = Status.INVALID) -> None:
        self.terminate(new_status)
        self.status = new_status


class BlackboardCondition(LeanBehaviour):
    """SUCCESS when ``bb.conditions[key]`` is true, else FAILURE. Reads one key; writes nothing."""

    def __init__(self, key: str, conditions: Mapping[str, bool]) -> None:
        super().__init__(key)
        self.key = key
        self.conditions = conditions

    def update(self) -> Status:
        return Status.SUCCESS if self.conditions.get(self.key) else Status.FAILURE


class FlagCondition(LeanBehaviour):
    """SUCCESS when ``getattr(bb, attr)`` is true. Reads ``bb.<attr>``."""

    def __init__(self, name: str, bb: Blackboard, attr: str) -> None:
        super().__init__(name)
        self.bb = bb
        self.attr = attr

    def update(self) -> Status:
        return Status.SUCCESS if getattr(self.bb, self.attr) else Status.FAILURE


class ValueAtMost(LeanBehaviour):
    """SUCCESS when sensed value ``a`` <= sensed value ``b`` (the baselines' ``d(a) <= d(b)`` guards).
    Reads ``bb.values[a]`` and ``bb.values[b]``."""

    def __init__(self, name: str, values: Mapping[str, float], a: str, b: str) -> None:
        super().__init__(name)
        self.values = values
        self.ka, self.kb = a, b

    def update(self) -> Status:
        s = self.values
        return Status.SUCCESS if s[self.ka] <= s[self.kb] else Status.FAILURE


class GoalReached(LeanBehaviour):
    """``goal reached``: SUCCESS when every subtask's postconditions hold (but those of dropped subtasks,
    whose object was removed). Reads ``bb.conditions``."""

    def __init__(self, name: str, ctx: RunContext) -> None:
        super().__init__(name)
        self.ctx = ctx
        self.conditions = ctx.bb.conditions
        self.keys = tuple(dict.fromkeys(k for st in ctx.subtasks for k in st.post))

    def update(self) -> Status:
        cond = self.conditions
        if self.ctx.dropped:  # objects were removed: their subtasks no longer count (SPEC §5)
            return Status.SUCCESS if self.ctx.goal_holds() else Status.FAILURE
        for k in self.keys:
            if not cond.get(k):
                return Status.FAILURE
        return Status.SUCCESS


class InitializeBlackboard(LeanBehaviour):
    """``initialize blackboard``: clears priorities and flags, sets ``bb.initialized``. SUCCESS."""

    def __init__(self, name: str, ctx: RunContext) -> None:
        super().__init__(name)
        self.ctx = ctx

    def update(self) -> Status:
        bb = self.ctx.bb
        bb.priorities.clear()
        bb.priorities.update({st.name: None for st in self.ctx.subtasks})
        bb.priority_changed = False
        bb.initialized = True
        return Status.SUCCESS


class FailureSink(Protocol):
    def note_failure(self, reason: str, code: FailureReason | None = None) -> None: ...
    def note_start(self, label: str) -> None: ...


class SkillAction(LeanBehaviour):
    """An action driving a world :class:`~rbt_cli.worlds.base.Skill`: ``start`` on initialise, ``poll``
    every tick (RUNNING / SUCCESS / FAILURE), ``cancel`` when interrupted. The failure reason goes to
    ``feedback_message`` and to ``ctx.note_failure`` (the run's summary names it)."""

    def __init__(self, name: str, ctx: FailureSink, make: Callable[[], Skill]) -> None:
        super().__init__(name)
        self.ctx = ctx
        self.make = make
        self.skill: Skill | None = None

    def initialise(self) -> None:
        self.skill = self.make()
        self.ctx.note_start(self.name)
        self.skill.start()

    def update(self) -> Status:
        skill = self.skill
        if skill is None:  # only if update() is called without initialise(), which py_trees never does
            return Status.FAILURE
        status = skill.poll()
        if status.state is SkillState.RUNNING:
            return Status.RUNNING
        if status.state is SkillState.SUCCEEDED:
            return Status.SUCCESS
        self.feedback_message = status.reason
        self.ctx.note_failure(f"{self.name}: {status.reason}", status.code)
        return Status.FAILURE

    def terminate(self, new_status: Status) -> None:
        if new_status == Status.INVALID and self.skill is not None and self.status == Status.RUNNING:
            self.skill.cancel()
