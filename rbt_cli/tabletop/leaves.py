"""What the tabletop adds to the registry besides its worlds: the ``gripper_distance`` stimulus (SPEC
§5: the gripper's distance to the subtask's object, ``distance {a}``) and the baselines' value guard
``d({a}) <= d({b})`` (object ``a`` is at most as far from the gripper as ``b``)."""

from __future__ import annotations

from collections.abc import Callable

from rbt_cli.tabletop.vocabulary import distance
from rbt_cli.tree.blackboard import Blackboard
from rbt_cli.tree.context import RunContext
from rbt_cli.tree.leaves import ValueAtMost
from rbt_cli.tree.registry import Registry
from rbt_cli.tree.spec import Stimulus


def _gripper_distance(spec: Stimulus) -> Callable[[Blackboard], float]:
    key = distance(spec.object)
    return lambda bb: bb.values[key]


def _nearer_check(ctx: RunContext, a: str, b: str) -> str | None:
    names = ctx.vocabulary.objects
    for obj in (a, b):
        if distance(obj) not in ctx.vocabulary.values:
            return f"no object '{obj}' in the world (objects: {', '.join(names)})"
    return None


def register(reg: Registry) -> None:
    """Add the tabletop's stimulus and value guard to ``reg``."""
    reg.stimulus("gripper_distance", _gripper_distance, reads=lambda spec: distance(spec.object))
    reg.condition(
        "d({a}) <= d({b})",
        lambda ctx, label, a, b: ValueAtMost(label, ctx.bb.values, distance(a), distance(b)),
        _nearer_check,
    )
