"""The ``sim`` world kind: the Panda's reach and the physics rate checked before anything is opened;
:class:`~rbt_cli.sim.world.PandaWorld` (and pybullet) imported only when a world is opened."""

from __future__ import annotations

import math

from rbt_cli.errors import Problem, RunError
from rbt_cli.sim import settings as sim_settings
from rbt_cli.sim.layout import reachable
from rbt_cli.worlds import tabletop
from rbt_cli.worlds.base import Vec3, World, WorldConfig, WorldKind


def _fmt(p: tuple[float, ...]) -> str:
    return "[" + ", ".join(f"{v:.3f}" for v in p) + "]"


def check(config: WorldConfig) -> list[Problem]:
    """The physics rate and the Panda's reach (paths relative to the scenario's ``world``)."""
    problems: list[Problem] = []
    s = sim_settings.SimSettings.of(config.settings)
    message = sim_settings.ratio_problem(s.physics_hz, config.tick_hz)
    if message:
        problems.append(Problem("", "", "tick_hz", f"{message} ({s.physics_hz:g} / {config.tick_hz:g} Hz)"))
    base = config.robot_base
    if not reachable(config.gripper_start, base):
        where = f"from its base at {_fmt(base)}"
        message = f"{_fmt(config.gripper_start)} is beyond the Panda's reach {where}"
        problems.append(Problem("", "", "gripper_start", message))
    for i, o in enumerate(config.objects):
        for field_name, p in (("position", o.position), ("target", o.target)):
            if all(math.isfinite(v) for v in p) and not reachable(p, base):
                message = f"{_fmt(p)} is beyond the Panda's reach from its base at {_fmt(base)}"
                problems.append(Problem("", o.name, f"objects[{i}].{field_name}", message))
    return problems


def accept(config: WorldConfig, point: Vec3) -> bool:
    """Random layouts stay within the Panda's reach."""
    return reachable(point, config.robot_base)


def open_world(config: WorldConfig) -> World:
    try:
        from rbt_cli.sim.world import PandaWorld
    except ImportError as e:
        raise RunError(f"the simulator is not available: {e}") from None
    return PandaWorld(config)


KIND = WorldKind(
    name="sim",
    description="pybullet physics: a Franka Panda on a table, headless",
    open=open_world,
    conditions=tabletop.CONDITIONS,
    values=tabletop.VALUES,
    skills=tabletop.SKILLS,
    vocabulary=tabletop.vocabulary,
    check=check,
    settings=sim_settings.SCHEMA,
    accept=accept,
)
