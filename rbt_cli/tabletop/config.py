"""The tabletop's scene: :class:`TabletopConfig`, a :class:`~rbt_cli.worlds.base.WorldConfig` with the
table, the robot on it, the bins fixed to it (:class:`ContainerConfig`) and its named regions. Every
tabletop world and check reads it; a world kind's functions receive a ``WorldConfig`` and take the
tabletop's with :func:`tabletop_config`."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from rbt_cli.errors import RunError
from rbt_cli.worlds.base import Region, Rgba, Vec3, WorldConfig

#: Where the gripper starts unless a scenario says otherwise: 30 cm in front of the robot, 45 cm above
#: the table top (z is relative to the table in scenarios).
GRIPPER_START: Vec3 = (0.3, 0.0, 0.45)


@dataclass(frozen=True)
class ContainerConfig:
    """An open-top bin fixed to the table: outer ``size`` ``(sx, sy, sz)`` (sz: the wall height), its
    centre at ``position`` ``(x, y)`` on the table top. Walls and floor are :data:`WALL` thick."""

    name: str
    position: tuple[float, float]
    size: Vec3
    color: Rgba = (0.55, 0.55, 0.6, 1.0)


#: Wall and floor thickness of a container (m).
WALL = 0.01


@dataclass(frozen=True)
class TabletopConfig(WorldConfig):
    """A tabletop scene: the objects (``WorldConfig``), the robot's base and where its gripper starts,
    the table top's height, how near its target a placed object must rest, the containers, and the
    named regions (SPEC §5 ``regions``, in declaration order)."""

    robot_base: Vec3 = (0.0, 0.0, 0.0)
    gripper_start: Vec3 = GRIPPER_START
    table_height: float = 0.0
    place_tolerance: float = 0.02
    containers: tuple[ContainerConfig, ...] = ()
    regions: Mapping[str, Region] = field(default_factory=dict, compare=False, hash=False)

    @property
    def places(self) -> tuple[str, ...]:
        """Containers, then regions: what ``{a} in {c}`` and ``place {a} in {c}`` may name."""
        return tuple(c.name for c in self.containers) + tuple(self.regions)

    def container(self, name: str) -> ContainerConfig | None:
        return next((c for c in self.containers if c.name == name), None)


def tabletop_config(config: WorldConfig) -> TabletopConfig:
    """``config`` as a tabletop scene (what the tabletop kinds read from a scenario always is); any
    other world configuration has the tabletop's defaults: no containers or regions, the table at 0."""
    if isinstance(config, TabletopConfig):
        return config
    if type(config) is not WorldConfig:
        raise RunError(f"a tabletop world needs a tabletop scene, not a {type(config).__name__}")
    return TabletopConfig(config.objects, config.tick_hz, config.seed, config.settings)
