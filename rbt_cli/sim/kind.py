"""The ``sim`` world kind: the physics rate and what the Panda reaches of the scene
(:mod:`rbt_cli.tabletop.workspace`), checked before anything is opened;
:class:`~rbt_cli.sim.world.PandaWorld` (and pybullet) imported only when a world is opened."""

from __future__ import annotations

from typing import Any

from rbt_cli.errors import Problem, RunError
from rbt_cli.sim import settings as sim_settings
from rbt_cli.tabletop import workspace
from rbt_cli.tabletop.config import TabletopConfig
from rbt_cli.tabletop.kind import boxes, tabletop_kind
from rbt_cli.tabletop.layout import DEFAULT_OBJECTS
from rbt_cli.worlds.base import World, WorldConfig


def default_config(**overrides: Any) -> TabletopConfig:
    """The shipped three-box scene; keyword arguments override :class:`TabletopConfig` fields (and the
    simulator's own settings, e.g. ``skill_timeout_s``)."""
    settings = {k: overrides.pop(k) for k in list(overrides) if k in sim_settings.SCHEMA}
    overrides.setdefault("objects", DEFAULT_OBJECTS)
    return TabletopConfig(**overrides, settings=settings)


def check(config: WorldConfig) -> list[Problem]:
    """The physics rate, and what the Panda reaches of the scene (:func:`rbt_cli.tabletop.workspace.problems`:
    ``gripper_start``, the objects and targets, the room in containers and regions); paths relative to
    the scenario's ``world``."""
    problems: list[Problem] = []
    s = sim_settings.SimSettings.of(config.settings)
    message = sim_settings.ratio_problem(s.physics_hz, config.tick_hz)
    if message:
        problems.append(Problem("", "", "tick_hz", f"{message} ({s.physics_hz:g} / {config.tick_hz:g} Hz)"))
    return problems + workspace.problems(config)


def open_window(config: WorldConfig) -> World:
    """The simulated world in pybullet's own window (``rbt run --gui``): the same physics as headless."""
    import os

    if not os.environ.get("DISPLAY"):
        raise RunError("--gui needs a display (DISPLAY is not set); without one: xvfb-run rbt run ... --gui")
    try:
        from rbt_cli.sim.world import PandaWorld
    except ImportError as e:
        raise RunError(f"the simulator is not available: {e}") from None
    return PandaWorld(config, gui=True, checked=True)


def open_world(config: WorldConfig) -> World:
    """The simulated world, headless, of a configuration the scenario checks passed (it trusts them)."""
    try:
        from rbt_cli.sim.world import PandaWorld
    except ImportError as e:
        raise RunError(f"the simulator is not available: {e}") from None
    return PandaWorld(config, checked=True)


KIND = tabletop_kind(
    "sim",
    "pybullet physics: a Franka Panda on a table, headless",
    open_world,
    check=check,
    settings=sim_settings.SCHEMA,
    accept=workspace.accept,
    open_window=open_window,
    summary=boxes,
)
