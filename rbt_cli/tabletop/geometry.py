"""Tabletop geometry in pure Python, shared by every tabletop world and by the scenario checks.

Objects are boxes (their own axes turned by a yaw about the vertical) or upright cylinders; containers
are axis-aligned open bins; regions are axis-aligned rectangles. This module answers the questions the
sensing, the skills and the checks all ask, so that each has one answer: where an object's top and
bottom are, whether a point is over a face, whether two footprints overlap, the inner floor of a bin.
Where a free spot for one more object is, is :mod:`rbt_cli.tabletop.places`'s question.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from rbt_cli.tabletop.config import WALL, ContainerConfig, TabletopObject
from rbt_cli.worlds.base import Quat, Region

#: Room random layouts leave between an object and what they avoid (m), so that the hand has room to
#: pick it (where things are *put* is :mod:`rbt_cli.tabletop.places`'s).
FINGER_ROOM = 0.02
#: Room left between a footprint and a region's edge where something is put (m).
REGION_ROOM = 0.01
#: ``x² + y²`` of an orientation quaternion below which it is a turn about the vertical only
UNTILTED = 1e-12
#: The grid a free spot is searched on (m; :func:`rbt_cli.tabletop.places.spot`).
SPOT_STEP = 0.005


def fmt(p: Sequence[float]) -> str:
    """A point as messages spell it: ``[0.550, 0.220, 0.025]`` (mm)."""
    return "[" + ", ".join(f"{v:.3f}" for v in p) + "]"


def outline(o: TabletopObject) -> str:
    """An object's footprint as messages spell it: ``0.050 m across`` (a cylinder), ``0.040 x 0.060 m``."""
    if o.shape == "cylinder":
        return f"{o.dims[0]:.3f} m across"
    return f"{o.dims[0]:.3f} x {o.dims[1]:.3f} m"


def half_turn(yaw: float) -> float:
    """``yaw`` as the same hand yaw in [-pi/2, pi/2) (the hand is symmetric under a half turn)."""
    return (yaw + math.pi / 2) % math.pi - math.pi / 2


def yaw_of(q: Quat) -> float:
    x, y, z, w = q
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def vertical_half(o: TabletopObject, q: Quat = (0.0, 0.0, 0.0, 1.0)) -> float:
    """Half the object's vertical extent at orientation ``q`` (its half height when upright)."""
    x, y, z, w = q
    if x * x + y * y < UNTILTED:  # turned about the vertical only (objects at rest, mostly): half its height
        return o.dims[2] / 2
    # the z components of the object's local axes: the rotation matrix's bottom row
    r20, r21, r22 = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)
    sx, sy, sz = o.dims
    if o.shape == "cylinder":  # an upright disc of radius sx / 2 and height sz
        tilt = math.sqrt(max(0.0, 1.0 - r22 * r22))
        return abs(r22) * sz / 2 + tilt * sx / 2
    return (abs(r20) * sx + abs(r21) * sy + abs(r22) * sz) / 2


def upright(q: Quat, cos_limit: float) -> int:
    """Which local axis points up (0, 1, 2), or -1 when none is within ``acos(cos_limit)`` of vertical."""
    x, y, z, w = q
    r22 = 1 - 2 * (x * x + y * y)
    if r22 >= cos_limit or -r22 >= cos_limit:  # the usual case, decided without the other two
        return 2
    row = (2 * (x * z - w * y), 2 * (y * z + w * x), r22)
    best = max(range(3), key=lambda i: abs(row[i]))
    return best if abs(row[best]) >= cos_limit else -1


def over_top(
    o: TabletopObject, centre: Sequence[float], yaw: float, point: tuple[float, float], inset: float = 0.0
) -> bool:
    """Whether ``point`` (x, y) lies over the top face of upright object ``o`` at ``centre`` and ``yaw``
    (at least ``inset`` inside its edge)."""
    dx, dy = point[0] - centre[0], point[1] - centre[1]
    if o.shape == "cylinder":
        return math.hypot(dx, dy) <= o.dims[0] / 2 - inset
    c, s = math.cos(yaw), math.sin(yaw)
    u, v = c * dx + s * dy, -s * dx + c * dy
    return abs(u) <= o.dims[0] / 2 - inset and abs(v) <= o.dims[1] / 2 - inset


@dataclass(frozen=True)
class Footprint:
    """What an object covers of the table: a rectangle (half sides, yaw) or a circle (``radius``)."""

    centre: tuple[float, float]
    half: tuple[float, float] = (0.0, 0.0)
    yaw: float = 0.0
    radius: float = 0.0  # > 0: a circle

    def corners(self) -> list[tuple[float, float]]:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        hx, hy = self.half
        return [
            (self.centre[0] + c * u - s * v, self.centre[1] + s * u + c * v)
            for u, v in ((hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy))
        ]


def footprint(
    o: TabletopObject, position: Sequence[float] | None = None, yaw: float | None = None
) -> Footprint:
    p = o.position if position is None else position
    if o.shape == "cylinder":
        return Footprint((p[0], p[1]), radius=o.dims[0] / 2)
    return Footprint((p[0], p[1]), (o.dims[0] / 2, o.dims[1] / 2), o.yaw if yaw is None else yaw)


def _rect_point_distance(f: Footprint, q: tuple[float, float]) -> float:
    c, s = math.cos(f.yaw), math.sin(f.yaw)
    dx, dy = q[0] - f.centre[0], q[1] - f.centre[1]
    u, v = c * dx + s * dy, -s * dx + c * dy
    ex, ey = max(abs(u) - f.half[0], 0.0), max(abs(v) - f.half[1], 0.0)
    return math.hypot(ex, ey)


def gap(a: Footprint, b: Footprint) -> float:
    """A lower bound of the distance between two footprints in the plane (negative: they overlap).
    Exact for circle-circle and circle-rectangle; rectangle pairs use separating axes."""
    if a.radius > 0 and b.radius > 0:
        return math.dist(a.centre, b.centre) - a.radius - b.radius
    if a.radius > 0 or b.radius > 0:
        circle, rect = (a, b) if a.radius > 0 else (b, a)
        return _rect_point_distance(rect, circle.centre) - circle.radius
    best = -math.inf
    for f in (a, b):
        for angle in (f.yaw, f.yaw + math.pi / 2):
            ax = (math.cos(angle), math.sin(angle))
            pa = [p[0] * ax[0] + p[1] * ax[1] for p in a.corners()]
            pb = [p[0] * ax[0] + p[1] * ax[1] for p in b.corners()]
            best = max(best, max(min(pb) - max(pa), min(pa) - max(pb)))
    return best


def container_inner(c: ContainerConfig) -> Region:
    """A container's inner floor, inside its walls."""
    (x, y), (sx, sy, _) = c.position, c.size
    return Region((x - sx / 2 + WALL, y - sy / 2 + WALL), (x + sx / 2 - WALL, y + sy / 2 - WALL))


def container_rect(c: ContainerConfig) -> Footprint:
    return Footprint(c.position, (c.size[0] / 2, c.size[1] / 2))


def inside(region: Region, point: Sequence[float], inset: float = 0.0) -> bool:
    (x0, y0), (x1, y1) = region.low, region.high
    return x0 + inset <= point[0] <= x1 - inset and y0 + inset <= point[1] <= y1 - inset


def within(f: Footprint, area: Region) -> bool:
    """Whether footprint ``f`` lies wholly inside ``area`` (to within a micrometre)."""
    if f.radius > 0:
        return inside(area, f.centre, f.radius - 1e-6)
    return all(inside(area, p, -1e-6) for p in f.corners())


def centre_of(region: Region) -> tuple[float, float]:
    return ((region.low[0] + region.high[0]) / 2, (region.low[1] + region.high[1]) / 2)
