"""The ``sim`` world kind: the Panda's reach, the room in containers and regions, and the physics rate,
checked before anything is opened; :class:`~rbt_cli.sim.world.PandaWorld` (and pybullet) imported only
when a world is opened."""

from __future__ import annotations

import math
from typing import Any

from rbt_cli.errors import Problem, RunError
from rbt_cli.sim import settings as sim_settings
from rbt_cli.tabletop import places
from rbt_cli.tabletop.kind import boxes, tabletop_kind
from rbt_cli.tabletop.layout import DEFAULT_OBJECTS
from rbt_cli.tabletop.reach import reach_problem, reachable
from rbt_cli.worlds.base import WALL, Vec3, World, WorldConfig

#: How far (m) the fingertips reach below the grasp point, with the skills' margin
#: (``skills.TIP_CLEARANCE``): a ``gripper_start`` lower over the table top puts the hand inside the table.
FINGERTIPS = 0.013


def default_config(**overrides: Any) -> WorldConfig:
    """The shipped three-box scene; keyword arguments override :class:`WorldConfig` fields (and the
    simulator's own settings, e.g. ``skill_timeout_s``)."""
    settings = {k: overrides.pop(k) for k in list(overrides) if k in sim_settings.SCHEMA}
    overrides.setdefault("objects", DEFAULT_OBJECTS)
    return WorldConfig(**overrides, settings=settings)


def _fmt(p: tuple[float, ...]) -> str:
    return "[" + ", ".join(f"{v:.3f}" for v in p) + "]"


def _beyond(point: Vec3, base: Vec3) -> str | None:
    why = reach_problem(point, base)
    if why is None:
        return None
    return f"{_fmt(point)} is beyond the Panda's reach from its base at {_fmt(base)}: {why}"


def check(config: WorldConfig) -> list[Problem]:
    """The physics rate, the Panda's reach (also of ``gripper_start``, which must be above the table
    top) and the room in containers and regions (paths relative to the scenario's ``world``)."""
    problems: list[Problem] = []
    s = sim_settings.SimSettings.of(config.settings)
    message = sim_settings.ratio_problem(s.physics_hz, config.tick_hz)
    if message:
        problems.append(Problem("", "", "tick_hz", f"{message} ({s.physics_hz:g} / {config.tick_hz:g} Hz)"))
    base = config.robot_base
    if not all(math.isfinite(v) for v in base):
        return problems
    start = config.gripper_start
    low = config.table_height + FINGERTIPS
    if all(math.isfinite(v) for v in start) and start[2] < low:
        message = (
            f"{_fmt(start)} is inside the table: z must be at least {low:.3f} (table_height + "
            f"{FINGERTIPS:.3f} m: the fingertips reach 1.1 cm below the grasp point)"
        )
        problems.append(Problem("", "", "gripper_start", message))
    elif not reachable(config.gripper_start, base):
        message = f"{_fmt(config.gripper_start)} is beyond the Panda's reach from its base at {_fmt(base)}"
        why = reach_problem(config.gripper_start, base)
        problems.append(Problem("", "", "gripper_start", f"{message}: {why}"))
    for i, o in enumerate(config.objects):
        for field_name, p in (("position", o.position), ("target", o.target)):
            if p is None or not all(math.isfinite(v) for v in p):
                continue
            message = _beyond(p, base)
            if message:
                problems.append(Problem("", o.name, f"objects[{i}].{field_name}", message))
    top = config.table_height
    for i, c in enumerate(config.containers):
        centre = (
            c.position[0],
            c.position[1],
            top + WALL + min((o.height for o in config.objects), default=0.05) / 2,
        )
        message = _beyond(centre, base)
        if message:
            problems.append(Problem("", c.name, f"containers[{i}].position", f"its centre {message}"))
        else:
            problems += _room(config, c.name, f"containers[{i}]")
    for name in config.regions:
        problems += _room(config, name, f"regions.{name}")
    return problems


def _room(config: WorldConfig, place: str, path: str) -> list[Problem]:
    """A problem when the reachable part of ``place``, empty, has no free spot for the smallest object:
    nothing can ever be put there. (Whether the objects bound for it fit beside those already in it is
    the subtasks' question: :mod:`rbt_cli.tabletop.tasks`, with this kind's reach.)"""
    if not config.objects:
        return []
    smallest = min(config.objects, key=lambda o: (o.radius, o.height))
    if places.spot(config, smallest, place, ()) is not None:
        return []
    what = "container" if config.container(place) is not None else "region"
    message = (
        f"no free spot within the Panda's reach for {smallest.name} (radius {smallest.radius:.3f} m) in this "
        f"{what}, even empty ({smallest.name} is the smallest object), keeping "
        f"{places.area(config, place)[2]:.2f} m of room from its edges"
    )
    return [Problem("", place, path, message)]


def accept(config: WorldConfig, point: Vec3) -> bool:
    """Random layouts stay within the Panda's reach."""
    return reachable(point, config.robot_base)


def open_window(config: WorldConfig) -> World:
    """The simulated world in pybullet's own window (``rbt run --gui``): the same physics as headless."""
    import os

    if not os.environ.get("DISPLAY"):
        raise RunError("--gui needs a display (DISPLAY is not set); without one: xvfb-run rbt run ... --gui")
    try:
        from rbt_cli.sim.world import PandaWorld
    except ImportError as e:
        raise RunError(f"the simulator is not available: {e}") from None
    return PandaWorld(config, gui=True)


def open_world(config: WorldConfig) -> World:
    try:
        from rbt_cli.sim.world import PandaWorld
    except ImportError as e:
        raise RunError(f"the simulator is not available: {e}") from None
    return PandaWorld(config)


KIND = tabletop_kind(
    "sim",
    "pybullet physics: a Franka Panda on a table, headless",
    open_world,
    check=check,
    settings=sim_settings.SCHEMA,
    accept=accept,
    open_window=open_window,
    summary=boxes,
)
