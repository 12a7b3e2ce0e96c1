"""How a scenario is read for a world kind that names no reading of its own (``WorldKind.scenario`` None:
a plugin's rail, say): :data:`GENERIC`. The world is its objects (``name``, ``position`` and ``target``
as ``[x, y, z]``, ``present``), ``seed``, ``tick_hz`` and the kind's own settings; the subtasks and
disturbances get the generic checks (:mod:`rbt_cli.scenario.subtasks`), then the kind's ``check``.
Nothing of the tabletop: the fields the scenario schema has for tabletop worlds (shapes, colours,
containers, regions, the table, the robot) are refused, naming the field.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from types import MappingProxyType
from typing import Any

from rbt_cli.errors import Problem
from rbt_cli.scenario import subtasks as generic
from rbt_cli.scenario.random_draws import region_of
from rbt_cli.tree.instantiate import PlanNode
from rbt_cli.tree.spec import SubtaskSpec
from rbt_cli.worlds.base import Disturbance, ObjectConfig, Vec3, WorldConfig, WorldKind

#: what the scenario schema's ``world`` and its objects have for tabletop worlds: no other world reads it
TABLETOP_WORLD = (
    "table_height", "place_tolerance", "robot", "gripper_start", "region", "containers", "regions",
)  # fmt: skip
TABLETOP_OBJECT = ("shape", "size", "radius", "height", "mass", "color", "yaw")


def _point(p: Any) -> Vec3 | None:
    """``[x, y, z]`` of finite numbers, or None."""
    if not (isinstance(p, list) and len(p) == 3):
        return None
    v = (float(p[0]), float(p[1]), float(p[2]))
    return v if all(math.isfinite(c) for c in v) else None


def parse_world(
    shown: str, w: dict[str, Any], kind: WorldKind, seed_override: int | None
) -> tuple[WorldConfig, list[Problem]]:
    """The world configuration of a schema-valid ``world`` object for ``kind``, and every problem found."""
    errors: list[Problem] = []

    def err(node: str, where: str, message: str) -> None:
        errors.append(Problem(shown, node, where, message))

    for key in TABLETOP_WORLD:
        if key in w:
            err("", f"world.{key}", f"the '{kind.name}' world has no {key} (a tabletop world's field)")
    objects: list[ObjectConfig] = []
    seen: dict[str, int] = {}
    for i, o in enumerate(w.get("objects", [])):
        name, where = o["name"], f"world.objects[{i}]"
        if name in seen:
            err(name, f"{where}.name", f"the name '{name}' is already used by world.objects[{seen[name]}]")
        seen.setdefault(name, i)
        for key in TABLETOP_OBJECT:
            if key in o:
                message = f"an object of the '{kind.name}' world has no {key} (a tabletop field)"
                err(name, f"{where}.{key}", message)
        position = _point(o["position"])
        target = _point(o["target"]) if "target" in o else None
        if position is None:
            message = f"must be a finite [x, y, z] (the '{kind.name}' world has no table to rest it on)"
            err(name, f"{where}.position", message)
        if "target" in o and target is None:
            err(name, f"{where}.target", "must be a finite [x, y, z]")
        here = position or (0.0, 0.0, 0.0)
        objects.append(ObjectConfig(name, here, target, bool(o.get("present", True))))
    cfg = WorldConfig(
        objects=tuple(objects),
        tick_hz=float(w.get("tick_hz", 30.0)),
        seed=seed_override if seed_override is not None else int(w.get("seed", 0)),
        settings={k: w[k] for k in kind.settings if k in w},
    )
    for problem in kind.check(cfg):  # the kind's own checks, located under "world"
        path = f"world.{problem.path}" if problem.path else "world"
        errors.append(Problem(problem.file or shown, problem.node, path, problem.message))
    return cfg, errors


class GenericChecks:
    """The reading above (:class:`rbt_cli.scenario.model.ScenarioChecks`): the world, then the generic
    checks of the subtasks and disturbances; nothing about what the subtasks ask of the objects, where
    disturbances put them, or which goals can hold together (a kind says that in its own ``scenario``)."""

    COLORS: Mapping[str, tuple[float, float, float, float]] = MappingProxyType({})
    parse_world = staticmethod(parse_world)
    parse_subtasks = staticmethod(generic.parse_subtasks)
    region_of = staticmethod(region_of)
    parse_disturbances = staticmethod(generic.parse_disturbances)

    @staticmethod
    def check_tasks(
        shown: str,
        world: WorldConfig,
        subtasks: Sequence[SubtaskSpec],
        plans: Sequence[PlanNode | None],
        accept: Callable[[WorldConfig, Vec3], bool] | None = None,
    ) -> list[Problem]:
        return []

    @staticmethod
    def check_destinations(
        shown: str, cfg: WorldConfig, disturbances: Sequence[Disturbance], kind: WorldKind
    ) -> tuple[list[Problem], list[Problem]]:
        return [], []

    @staticmethod
    def goal_problems(
        shown: str,
        subtasks: Sequence[SubtaskSpec],
        disturbances: Sequence[Disturbance],
        world: WorldConfig,
        sim_time_s: float,
    ) -> tuple[list[Problem], list[Problem]]:
        return [], []


GENERIC = GenericChecks()
