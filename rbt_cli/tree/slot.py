"""The dynamic branch: the ``execute subtree`` slot and the Instantiator (``A(load subtree)``) that
fills it. Reloading happens only when the winner changes (the decided reading of "dynamically
allocated at each tick"; see README "How the RBT runs")."""

from __future__ import annotations

import time

import py_trees
from py_trees.common import Status

from rbt_cli.errors import InstantiationError
from rbt_cli.events import Event, EventKind
from rbt_cli.tree.context import RunContext
from rbt_cli.tree.leaves import LeanBehaviour
from rbt_cli.tree.spec import SLOT_LABEL

__all__ = ["SLOT_LABEL", "EmptySlot", "LoadSubtree"]


class EmptySlot(LeanBehaviour):
    """``execute subtree`` before anything is loaded: RUNNING (waiting for the Instantiator)."""

    def update(self) -> Status:
        return Status.RUNNING


class LoadSubtree(LeanBehaviour):
    """``load subtree`` (the Instantiator): preempts the running subtree (its running leaves get
    ``terminate``, so a moving arm is halted), deallocates it, builds the winner from its compiled plan
    into the ``execute subtree`` slot, clears ``bb.priority_changed``. SUCCESS; FAILURE if no winner.
    Emits ``preempted`` (when the old subtask was still active) and ``loaded``."""

    def __init__(self, name: str, ctx: RunContext) -> None:
        super().__init__(name)
        self.ctx = ctx

    def update(self) -> Status:
        ctx = self.ctx
        winner = ctx.winner
        if winner is None or ctx.slot is None:
            return Status.FAILURE
        t0 = time.perf_counter_ns()
        old, previous = ctx.slot, ctx.loaded
        reload = ctx.reload_requested
        if previous is not None and ctx.bb.priorities.get(previous.name) is not None and not reload:
            ctx.events.append(Event(EventKind.PREEMPTED, previous.name, {"by": winner.name}))
        if old.status == Status.RUNNING:
            old.stop(Status.INVALID)
        new = winner.plan.build()
        parent = old.parent
        if not isinstance(parent, py_trees.composites.Composite):
            raise InstantiationError("the execute-subtree slot has no parent; is it the task's root?")
        parent.replace_child(old, new)
        ctx.slot, ctx.loaded = new, winner
        ctx.nodes = ctx.static_nodes + winner.nodes
        ctx.bb.priority_changed = False
        ctx.reload_requested = False
        ctx.instantiation_ns += time.perf_counter_ns() - t0
        ctx.events.append(
            Event(EventKind.LOADED, winner.name, {"object": winner.spec.bound_object, "nodes": ctx.nodes})
        )
        return Status.SUCCESS
