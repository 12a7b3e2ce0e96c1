"""The ``mujoco`` world kind: the simulator's world (:class:`~rbt_cli.sim.world.PandaWorld`, its
checks, settings, skills and sensing) in MuJoCo (:class:`~rbt_cli.mujoco.engine.MujocoEngine`).
MuJoCo is an optional extra: without it, opening a world is a usage error naming the install."""

from __future__ import annotations

import importlib.util

from rbt_cli.errors import Problem, UsageError
from rbt_cli.sim import kind as sim_kind
from rbt_cli.sim import settings as sim_settings
from rbt_cli.tabletop import workspace
from rbt_cli.tabletop.kind import boxes, tabletop_kind
from rbt_cli.worlds.base import World, WorldConfig

HINT = "pip install 'rbt-cli[mujoco]'"


def require() -> None:
    """Raise a :class:`~rbt_cli.errors.UsageError` with the install hint unless MuJoCo is installed."""
    if importlib.util.find_spec("mujoco") is None:
        raise UsageError(Problem("", message="--mode mujoco needs MuJoCo, which is not installed"), hint=HINT)


def open_world(config: WorldConfig) -> World:
    """The simulated world in MuJoCo, headless, of a configuration the scenario checks passed (it
    trusts them, as the ``sim`` kind does)."""
    require()
    from rbt_cli.mujoco.engine import MujocoEngine
    from rbt_cli.sim.world import PandaWorld

    return PandaWorld(config, checked=True, engine=MujocoEngine)


KIND = tabletop_kind(
    "mujoco",
    "MuJoCo physics: the same Franka Panda, table, skills and sensing as sim, headless",
    open_world,
    check=sim_kind.check,
    settings=sim_settings.SCHEMA,
    accept=workspace.accept,
    summary=boxes,
    requires=require,
)
