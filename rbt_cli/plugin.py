"""The plugin API of rbt: everything a plugin imports, from one module, stable across releases of the
same :data:`API_VERSION`.

A plugin is a module (or a ``.py`` file) with a ``register`` function, named with ``--plugin`` or
declared under the ``rbt.plugins`` entry point::

    from rbt_cli.plugin import LeanBehaviour, Registry, Status

    RBT_PLUGIN_API = 1          # the API this plugin was written for (optional; checked)

    class Wave(LeanBehaviour):
        def update(self) -> Status:
            return Status.SUCCESS

    def register(registry: Registry) -> None:
        registry.action("wave {hand}", lambda ctx, label, hand: Wave(label))

What a plugin can register: ``registry.action`` / ``registry.condition`` (label patterns with
``{placeholders}``; the builder gets a read-only :class:`LeafContext`, the label and the
placeholders), ``registry.priority`` (a priority function), ``registry.stimulus`` (what theta is),
and ``registry.world`` (a :class:`WorldKind`: a whole world, selected with ``--mode NAME``). A later
registration of the same pattern or name replaces an earlier one, built-ins included (so a plugin can
replace ``handle priority``, the Emphasizer's leaf). README "Plugins" walks through a whole world.
"""

from py_trees.common import Status

from rbt_cli.errors import Problem
from rbt_cli.events import FailureReason
from rbt_cli.host import API_VERSION
from rbt_cli.tree.blackboard import Blackboard
from rbt_cli.tree.context import LeafContext, PriorityFunction
from rbt_cli.tree.emphasizer import eps
from rbt_cli.tree.leaves import LeanBehaviour, SkillAction
from rbt_cli.tree.registry import Registry
from rbt_cli.tree.spec import Stimulus
from rbt_cli.worlds.base import (
    RUNNING,
    SUCCEEDED,
    Disturbance,
    Films,
    ObjectConfig,
    ObjectState,
    Observation,
    Poses,
    Renders,
    ReportsTimes,
    Retreats,
    Skill,
    SkillInfo,
    SkillPattern,
    SkillState,
    SkillStatus,
    Vocabulary,
    World,
    WorldConfig,
    WorldKind,
    failed,
)

__all__ = [
    "API_VERSION",
    "RUNNING",
    "SUCCEEDED",
    "Blackboard",
    "Disturbance",
    "FailureReason",
    "Films",
    "LeafContext",
    "LeanBehaviour",
    "ObjectConfig",
    "ObjectState",
    "Observation",
    "Poses",
    "PriorityFunction",
    "Problem",
    "Registry",
    "Renders",
    "ReportsTimes",
    "Retreats",
    "Skill",
    "SkillAction",
    "SkillInfo",
    "SkillPattern",
    "SkillState",
    "SkillStatus",
    "Status",
    "Stimulus",
    "Vocabulary",
    "World",
    "WorldConfig",
    "WorldKind",
    "eps",
    "failed",
]
