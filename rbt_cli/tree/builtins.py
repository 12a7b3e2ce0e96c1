"""The built-in leaves: the generic RBT of Listing 1 (goal, blackboard, Emphasizer, Instantiator, slot),
how a world's skills and sensed conditions become leaves, the ``eps``
priority function and the built-in stimuli. Plugins add to (or replace) these; see ``rbt_cli.plugin``.
"""

from __future__ import annotations

from collections.abc import Callable

from py_trees.behaviour import Behaviour

from rbt_cli.tree.blackboard import Blackboard
from rbt_cli.tree.context import RunContext
from rbt_cli.tree.emphasizer import Emphasizer, eps
from rbt_cli.tree.leaves import (
    BlackboardCondition,
    FlagCondition,
    GoalReached,
    InitializeBlackboard,
    SkillAction,
)
from rbt_cli.tree.registry import Registry
from rbt_cli.tree.slot import SLOT_LABEL, EmptySlot, LoadSubtree
from rbt_cli.tree.spec import Stimulus
from rbt_cli.worlds.base import SkillPattern


def _value(spec: Stimulus) -> Callable[[Blackboard], float]:
    """``value`` reads the sensed value ``key``; so does ``goal_distance``, whose key the scenario
    resolves from the subtask's postcondition (``distance a to target``, ``distance a to c``)."""
    key = spec.key
    return lambda bb: bb.values[key]


def _constant(spec: Stimulus) -> Callable[[Blackboard], float]:
    return lambda bb: spec.theta_max


def _slot(ctx: RunContext, label: str) -> Behaviour:
    slot = EmptySlot(label)
    ctx.slot = slot
    return slot


def _skill(ctx: RunContext, label: str, skill: SkillPattern, params: dict[str, str]) -> Behaviour:
    return SkillAction(label, ctx, lambda: ctx.skill(skill.verb, params))


def _sensed(ctx: RunContext, label: str) -> Behaviour:
    return BlackboardCondition(label, ctx.bb.conditions)


def register(reg: Registry) -> None:
    """Add the built-ins to ``reg``."""
    reg.priority("eps", eps)
    reg.stimulus("none", _constant)
    reg.stimulus("value", _value)
    reg.stimulus("goal_distance", _value)  # the scenario resolves its key: the value of the object's goal
    reg.condition("goal reached", lambda ctx, label: GoalReached(label, ctx))
    reg.condition("blackboard initialized", lambda ctx, label: FlagCondition(label, ctx.bb, "initialized"))
    reg.condition("priority changed", lambda ctx, label: FlagCondition(label, ctx.bb, "priority_changed"))
    reg.action("initialize blackboard", lambda ctx, label: InitializeBlackboard(label, ctx))
    reg.action("handle priority", lambda ctx, label: Emphasizer(label, ctx, ctx.preemption, ctx.priority))
    reg.action("load subtree", lambda ctx, label: LoadSubtree(label, ctx))
    reg.action(SLOT_LABEL, _slot)
    reg.world_leaves(_skill, _sensed)
