"""What the Panda reaches of a tabletop scene, checked before anything is opened (the ``sim`` kind's
checks, :func:`problems`, and where its random layouts may put objects, :func:`accept`): its
``gripper_start`` above the table top and within reach, every object's position and target within
reach, and room for the smallest object in every container and region within reach (a container's
centre may lie beyond it, as a region's may: the skills use the spots the arm reaches). The one reach
model is :mod:`rbt_cli.tabletop.reach`; free spots are :func:`rbt_cli.tabletop.places.spot`'s, the one
placement planner."""

from __future__ import annotations

import math

from rbt_cli.errors import Problem
from rbt_cli.tabletop import geometry, places
from rbt_cli.tabletop.config import TabletopConfig, tabletop_config
from rbt_cli.tabletop.geometry import fmt
from rbt_cli.tabletop.reach import reach_problem, reachable
from rbt_cli.worlds.base import Vec3, WorldConfig

#: How far (m) the fingertips reach below the grasp point, with the skills' margin
#: (``skills.TIP_CLEARANCE``): a ``gripper_start`` lower over the table top puts the hand inside the table.
FINGERTIPS = 0.013


def _beyond(point: Vec3, base: Vec3) -> str | None:
    why = reach_problem(point, base)
    if why is None:
        return None
    return f"{fmt(point)} is beyond the Panda's reach from its base at {fmt(base)}: {why}"


def problems(scene: WorldConfig) -> list[Problem]:
    """What the Panda cannot reach of ``scene``, as problems whose paths are relative to the scenario's
    ``world`` (``gripper_start``, ``objects[0].target``, ``containers[1].position``, ``regions.dock``)."""
    config = tabletop_config(scene)
    problems: list[Problem] = []
    message: str | None
    base = config.robot_base
    if not all(math.isfinite(v) for v in base):
        return problems
    start = config.gripper_start
    low = config.table_height + FINGERTIPS
    if all(math.isfinite(v) for v in start) and start[2] < low:
        message = (
            f"{fmt(start)} is inside the table: z must be at least {low:.3f} (table_height + "
            f"{FINGERTIPS:.3f} m: the fingertips reach 1.1 cm below the grasp point)"
        )
        problems.append(Problem("", "", "gripper_start", message))
    elif not reachable(config.gripper_start, base):
        message = f"{fmt(config.gripper_start)} is beyond the Panda's reach from its base at {fmt(base)}"
        why = reach_problem(config.gripper_start, base)
        problems.append(Problem("", "", "gripper_start", f"{message}: {why}"))
    for i, o in enumerate(config.objects):
        for field_name, p in (("position", o.position), ("target", o.target)):
            if p is None or not all(math.isfinite(v) for v in p):
                continue
            message = _beyond(p, base)
            if message:
                problems.append(Problem("", o.name, f"objects[{i}].{field_name}", message))
    # a container is within reach where some spot of it is, as a region is: the skills put objects on
    # free spots within reach, so a bin whose centre lies beyond it may still take them all
    for i, c in enumerate(config.containers):
        problems += _room(config, c.name, f"containers[{i}]")
    for name in config.regions:
        problems += _room(config, name, f"regions.{name}")
    return problems


def _room(config: TabletopConfig, place: str, path: str) -> list[Problem]:
    """A problem when ``place``, empty, has no spot (:func:`places.spot`) for the smallest object, saying
    why: too small (and how big it would have to be) or beyond the Panda's reach (and which limit; at
    ``path.position`` for a container: where it stands is what to change).
    (Whether the objects bound for it fit beside those already in it is the subtasks' question:
    :mod:`rbt_cli.tabletop.tasks`, with this kind's reach.)"""
    if not config.objects:
        return []
    smallest = min(config.objects, key=lambda o: (o.width, max(o.dims[:2]), o.height))
    # the least a place must give: room for the object itself (a drop's hand stays above the rim)
    if places.spot(config, smallest, place, (), hand=False) is not None:
        return []
    what = "container" if config.container(place) is not None else "region"
    free = places.spot(config, smallest, place, (), hand=False, reach=False)
    if free is None:
        region = places.area(config, place)[0]
        w, h = region.high[0] - region.low[0], region.high[1] - region.low[1]
        size = places.needed(config, [smallest], place, dropped={smallest.name})
        floor = "its inner floor" if what == "container" else "it"
        need = "" if size is None else f" and would have to be at least {size[0]:.3f} x {size[1]:.3f} m"
        message = (
            f"no room for {smallest.name} ({geometry.outline(smallest)}, the smallest object) in this {what},"
            f" even empty: {floor} is {w:.3f} x {h:.3f} m{need}"
        )
    else:
        why = places.reach_problem(config, free.centre, free.yaw)
        message = (
            f"no spot for {smallest.name} (the smallest object) in this {what} within the Panda's reach, "
            f"even empty: the nearest, {fmt(free.centre)}, is {why}"
        )
        if what == "container":
            path += ".position"
    return [Problem("", place, path, message)]


def accept(config: WorldConfig, point: Vec3) -> bool:
    """Random layouts stay within the Panda's reach."""
    return reachable(point, tabletop_config(config).robot_base)
