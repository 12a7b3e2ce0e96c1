"""Free spots in containers and regions for the simulator, in pure Python (no pybullet).

``place {a} in {c}`` and ``push {a} into {r}`` put an object on a free spot of a container's floor or a
region, chosen by :func:`rbt_cli.tabletop.geometry.free_spot` as the instant world chooses it, and only
where the Panda reaches (:func:`rbt_cli.tabletop.reach.reachable` of the object's centre resting there).
The kind's checks ask the same question of the initial scene, so a scene whose bin has no reachable
spot is refused before any physics starts.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

from rbt_cli.tabletop import geometry
from rbt_cli.tabletop.config import WALL, ContainerConfig, TabletopConfig, TabletopObject
from rbt_cli.tabletop.reach import reachable
from rbt_cli.worlds.base import Region, Vec3

# The Panda hand of pybullet_data (its collision meshes, measured), relative to the grasp point with the
# hand pointing down: each finger is FINGER_THICK thick outwards from its inner face and FINGER_WIDE
# wide, its tip FINGER_BELOW below the grasp point; the palm's bottom is PALM_LOW above it, PALM_HALF
# across and along the fingers' closing axis.
FINGER_THICK = 0.025
FINGER_WIDE = 0.022
FINGER_BELOW = 0.012
PALM_LOW = 0.035
PALM_HALF = (0.036, 0.105)
HAND_GAP = 0.003  # m the fingers keep from walls and other objects at a spot


@dataclass(frozen=True)
class Hand:
    """The hand as it will come down at a spot: its yaw (fingers closing along yaw + 90 degrees) and
    how far each finger is open from the middle."""

    yaw: float
    opening: float

    def fingers(self, xy: Sequence[float]) -> list[geometry.Footprint]:
        """The two fingers' footprints with the grasp point at ``xy``."""
        ax, ay = -math.sin(self.yaw), math.cos(self.yaw)
        d = self.opening + FINGER_THICK / 2
        half = (FINGER_WIDE / 2, FINGER_THICK / 2)
        return [geometry.Footprint((xy[0] + k * ax * d, xy[1] + k * ay * d), half, self.yaw) for k in (1, -1)]

    def palm(self, xy: Sequence[float]) -> geometry.Footprint:
        return geometry.Footprint((xy[0], xy[1]), PALM_HALF, self.yaw)


def walls(c: ContainerConfig) -> list[geometry.Footprint]:
    """A container's four walls, as footprints."""
    (x, y), (sx, sy, _) = c.position, c.size
    return [
        geometry.Footprint((x - sx / 2 + WALL / 2, y), (WALL / 2, sy / 2)),
        geometry.Footprint((x + sx / 2 - WALL / 2, y), (WALL / 2, sy / 2)),
        geometry.Footprint((x, y - sy / 2 + WALL / 2), (sx / 2, WALL / 2)),
        geometry.Footprint((x, y + sy / 2 - WALL / 2), (sx / 2, WALL / 2)),
    ]


def area(config: TabletopConfig, place: str) -> tuple[Region, float, float]:
    """``(area, floor, room)`` of container or region ``place``: where spots are searched, the height of
    the surface there, and the room a spot keeps from edges and objects (a bin's
    :data:`~rbt_cli.tabletop.geometry.FINGER_ROOM`, a region's
    :data:`~rbt_cli.tabletop.geometry.REGION_ROOM`)."""
    container = config.container(place)
    if container is not None:
        return geometry.container_inner(container), config.table_height + WALL, geometry.FINGER_ROOM
    return config.regions[place], config.table_height, geometry.REGION_ROOM


def spot(
    config: TabletopConfig,
    o: TabletopObject,
    place: str,
    occupied: Iterable[geometry.Footprint],
    hand: Hand | None = None,
    wall_room: float | None = None,
    also: Callable[[tuple[float, float]], bool] | None = None,
) -> Vec3 | None:
    """Where ``o``'s centre goes in ``place`` (resting on its floor), clear of ``occupied`` and within the
    Panda's reach, and with room for the fingers of ``hand`` (when given) clear of every wall and
    object; None when there is no such spot. ``wall_room``: the room from the edges, if not the usual;
    ``also``: a further test a spot must pass."""
    region, floor, room = area(config, place)
    z = floor + o.height / 2
    base = config.robot_base
    taken = list(occupied)
    obstacles = taken + [w for c in config.containers for w in walls(c)]

    def accept(q: tuple[float, float]) -> bool:
        if not reachable((q[0], q[1], z), base) or (also is not None and not also(q)):
            return False
        return hand is None or all(geometry.gap(f, b) >= HAND_GAP for f in hand.fingers(q) for b in obstacles)

    edge = room if wall_room is None else wall_room
    xy = geometry.free_spot(region, o.radius, taken, wall_room=edge, room=room, accept=accept)
    return None if xy is None else (xy[0], xy[1], z)


#: m between a dropped object's bottom and the container's rim when it is let go (``drop {a} into {c}``)
DROP_CLEARANCE = 0.02


def drop_point(config: TabletopConfig, o: TabletopObject, container: ContainerConfig, spot: Vec3) -> Vec3:
    """Where ``drop {a} into {c}`` lets ``o`` go over ``spot`` on ``container``'s floor: its centre
    above the spot, its bottom :data:`DROP_CLEARANCE` over the rim (upright)."""
    return (spot[0], spot[1], config.table_height + container.size[2] + DROP_CLEARANCE + o.height / 2)


def overlaps(region: Region, f: geometry.Footprint) -> bool:
    """Whether footprint ``f`` reaches into ``region``."""
    (x0, y0), (x1, y1) = region.low, region.high
    rect = geometry.Footprint(((x0 + x1) / 2, (y0 + y1) / 2), ((x1 - x0) / 2, (y1 - y0) / 2))
    return geometry.gap(rect, f) < 0
