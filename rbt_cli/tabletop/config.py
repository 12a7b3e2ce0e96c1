"""The tabletop's scene: :class:`TabletopConfig`, a :class:`~rbt_cli.worlds.base.WorldConfig` with the
table, the robot on it, the bins fixed to it (:class:`ContainerConfig`) and its named regions. Every
tabletop world and check reads it; a world kind's functions receive a ``WorldConfig`` and take the
tabletop's with :func:`tabletop_config`."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

from rbt_cli.errors import RunError
from rbt_cli.worlds.base import ObjectConfig, Region, Vec3, WorldConfig

Rgba = tuple[float, float, float, float]

#: Object shapes (SPEC §5): a box (a cube or a cuboid) or an upright cylinder.
SHAPES = ("box", "cylinder")

#: Where the gripper starts unless a scenario says otherwise: 30 cm in front of the robot, 45 cm above
#: the table top (z is relative to the table in scenarios).
GRIPPER_START: Vec3 = (0.3, 0.0, 0.45)


@dataclass(frozen=True)
class TabletopObject(ObjectConfig):
    """An object on the table (``ObjectConfig``: name, position, target, present). ``extent`` is its
    full size ``(sx, sy, sz)`` in metres (a cylinder's is ``(2 r, 2 r, h)``); without it, a cube of
    edge ``size`` (the paper's boxes). ``target``: where ``place {a}`` puts it and ``{a} placed`` wants
    it. ``yaw``: its turn about the vertical (radians); ``mass`` in kg."""

    color: Rgba = field(default=(1.0, 1.0, 1.0, 1.0), kw_only=True)
    yaw: float = field(default=0.0, kw_only=True)
    size: float = field(default=0.05, kw_only=True)
    shape: str = field(default="box", kw_only=True)
    extent: Vec3 | None = field(default=None, kw_only=True)
    mass: float = field(default=0.1, kw_only=True)

    @property
    def dims(self) -> Vec3:
        """``(sx, sy, sz)``: the full extent along the object's own axes."""
        return self.extent if self.extent is not None else (self.size, self.size, self.size)

    @property
    def height(self) -> float:
        return self.dims[2]

    @property
    def width(self) -> float:
        """The narrowest horizontal dimension: what the fingers must close on."""
        d = self.dims
        return min(d[0], d[1])

    @property
    def radius(self) -> float:
        """The radius of the circle that holds the object's footprint, whatever its yaw."""
        d = self.dims
        return d[0] / 2 if self.shape == "cylinder" else math.hypot(d[0], d[1]) / 2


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

    objects: tuple[TabletopObject, ...]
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

    def object(self, name: str) -> TabletopObject:
        return self.objects[self.indices[name]]

    def container(self, name: str) -> ContainerConfig | None:
        return next((c for c in self.containers if c.name == name), None)


def tabletop_config(config: WorldConfig) -> TabletopConfig:
    """``config`` as a tabletop scene (what the tabletop kinds read from a scenario always is); any
    other world configuration has the tabletop's defaults: no containers or regions, the table at 0."""
    if isinstance(config, TabletopConfig):
        return config
    if type(config) is not WorldConfig:
        raise RunError(f"a tabletop world needs a tabletop scene, not a {type(config).__name__}")
    objects = tuple(
        o if isinstance(o, TabletopObject) else TabletopObject(o.name, o.position, o.target, o.present)
        for o in config.objects
    )
    return TabletopConfig(objects, config.tick_hz, config.seed, config.settings)
