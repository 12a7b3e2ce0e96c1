"""The headless pybullet world: the Panda, a tabletop scene (boxes, cylinders, bins, regions), the SPEC §5
skills (pick, place, place on, place in, push, retreat) and sensing.

This package is the only place pybullet is imported, and only by :mod:`rbt_cli.sim.world` and the
modules it uses, so ``rbt_cli.sim.kind`` (the kind's checks) stays cheap to import. ``PandaWorld`` is
loaded lazily on first access.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from rbt_cli.sim.world import PandaWorld, SimError

__all__ = ["PandaWorld", "SimError"]


def __getattr__(name: str) -> Any:
    if name in __all__:
        from rbt_cli.sim import world

        return getattr(world, name)
    raise AttributeError(f"module 'rbt_cli.sim' has no attribute {name!r}")
