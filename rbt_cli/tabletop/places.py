"""Where things go: the one placement planner of the tabletop (SPEC §6), in pure Python (no pybullet).

``place {a} in {c}``, ``drop {a} into {c}`` and ``push {a} into {r}`` put an object on a free spot of a
container's floor or a region. :func:`spot` chooses that spot *and* the hand's yaw there, together:
the object's real footprint (a box its rectangle at the yaw the hand turns it to, a cylinder its
circle) clear of the walls and the neighbours, the two finger pads on the grasp axis, opened as they
open at the release (:func:`opening`), clear of them too, and the palm (21 cm along the closing
axis) clear of whatever stands higher than its bottom there (:func:`hand_floor`), within the Panda's
reach; in a container where no spot has room for the hand to come down, the first where it lets go
over the walls or the neighbours no higher than ``drop`` would (:func:`release_ceiling`). A box's
grasps repeat every 90 degrees, so the hand may set it down turned by quarter turns; a cylinder may
be set down at any yaw. The checks (:mod:`rbt_cli.tabletop.tasks`,
:mod:`rbt_cli.tabletop.workspace`), the instant world and the simulator's skills all ask :func:`spot`
(or :func:`pack`, its answer for several objects one after another), so what validate promises is
what the worlds do.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Iterable, Sequence, Set
from dataclasses import dataclass

from rbt_cli.tabletop import geometry, unchecked
from rbt_cli.tabletop import reach as reach_model
from rbt_cli.tabletop.config import WALL, ContainerConfig, TabletopConfig, TabletopObject
from rbt_cli.worlds.base import Quat, Region, Vec3

# The Panda hand of pybullet_data, measured (pybullet's link AABBs of panda_hand, panda_leftfinger and
# panda_rightfinger, collision margin included, with the hand pointing down, relative to the grasp
# point): each finger's outline reaches FINGER_INSET inside its opening and FINGER_THICK from there
# outwards along the closing axis, FINGER_WIDE across it, its tip FINGER_BELOW below the grasp point;
# the palm's bottom is PALM_LOW above the grasp point, PALM_HALF across and along the closing axis.
FINGER_INSET = 0.0041
FINGER_THICK = 0.0345
FINGER_WIDE = 0.029
FINGER_BELOW = 0.0112
PALM_LOW = 0.035
PALM_HALF = (0.0356, 0.108)
HAND_GAP = 0.003  # m the hand keeps from walls and other objects
#: m between an object's footprint and the walls or its neighbours where it is set down (the hand sets
#: it down within a few millimetres of the spot)
OBJECT_GAP = 0.005
#: m between a footprint and a region's edge: the whole object inside, with a little to spare
REGION_ROOM = geometry.REGION_ROOM
#: m an object put on a spot may come to rest from it in the simulator (a few millimetres, measured:
#: cans packed into a 28 cm bin); the checks' packing allows for it, so validate never promises more
#: than the simulator does
SETTLE_ERROR = 0.003
#: m the hand may have to let go above an object's rest (over a low wall or neighbour under the palm)
MAX_LIFT = 0.02
#: The hand's widest opening (m from the middle, per finger) and the room it leaves a side (SPEC §6).
MAX_OPENING = 0.04
PAD_MARGIN = 0.01
GRASP_DEPTH = 0.025  # m at most between an object's top and the grasp point (the palm is 3.5 cm up)
TIP_CLEARANCE = 0.013  # m at least between the grasp point and the support (the fingertips reach 1.1 cm)
#: yaws a cylinder may be set down at, over a half turn (the hand is symmetric under a half turn)
CYLINDER_TURNS = 12


def opening(width: float) -> float:
    """How far each finger opens from the middle for an object ``width`` across the fingers: its side
    plus min(1 cm, (8 cm - width) / 2) (SPEC §6; the hand opens 8 cm at most)."""
    return min(MAX_OPENING, width / 2 + PAD_MARGIN)


def grasp_height(centre: float, half: float) -> float:
    """The grasp point's height for an object whose centre is at ``centre`` and ``half`` its vertical
    extent: its centre, or higher for a tall one (at most :data:`GRASP_DEPTH` below its top, so the palm
    stays clear of it), never closer than :data:`TIP_CLEARANCE` to what it stands on."""
    return max(centre, centre + half - GRASP_DEPTH, centre - half + TIP_CLEARANCE)


@dataclass(frozen=True)
class Grip:
    """How the hand holds an object: ``across``, its width between the fingers, and ``turn``, the
    object's yaw minus the hand's (a box held on two opposite faces: a multiple of a quarter turn)."""

    across: float
    turn: float = 0.0


def grip_of(o: TabletopObject) -> Grip:
    """How ``pick`` grasps ``o`` as it stands: a cylinder anywhere, a box across its narrow side (the
    fingers close along the hand's yaw + 90 degrees)."""
    sx, sy, _ = o.dims
    if o.shape == "cylinder" or sy <= sx:
        return Grip(sy if o.shape != "cylinder" else sx, 0.0)
    return Grip(sx, math.pi / 2)


@dataclass(frozen=True)
class Hand:
    """The hand as it comes down at a spot: its yaw (fingers closing along yaw + 90 degrees) and how far
    each finger is open from the middle."""

    yaw: float
    opening: float

    def fingers(self, xy: Sequence[float]) -> list[geometry.Footprint]:
        """The two fingers' footprints with the grasp point at ``xy``."""
        ax, ay = -math.sin(self.yaw), math.cos(self.yaw)
        d = self.opening - FINGER_INSET + FINGER_THICK / 2
        half = (FINGER_WIDE / 2, FINGER_THICK / 2)
        return [geometry.Footprint((xy[0] + k * ax * d, xy[1] + k * ay * d), half, self.yaw) for k in (1, -1)]

    def palm(self, xy: Sequence[float]) -> geometry.Footprint:
        return geometry.Footprint((xy[0], xy[1]), PALM_HALF, self.yaw)


@dataclass(frozen=True)
class Obstacle:
    """Something standing on the table or a floor: its footprint and the height of its top."""

    footprint: geometry.Footprint
    top: float


@dataclass(frozen=True)
class Placement:
    """Where :func:`spot` puts an object: its centre at rest, the hand's yaw at the release and the
    object's yaw it rests at."""

    centre: Vec3
    yaw: float
    object_yaw: float


def walls(c: ContainerConfig) -> list[geometry.Footprint]:
    """A container's four walls, as footprints."""
    (x, y), (sx, sy, _) = c.position, c.size
    return [
        geometry.Footprint((x - sx / 2 + WALL / 2, y), (WALL / 2, sy / 2)),
        geometry.Footprint((x + sx / 2 - WALL / 2, y), (WALL / 2, sy / 2)),
        geometry.Footprint((x, y - sy / 2 + WALL / 2), (sx / 2, WALL / 2)),
        geometry.Footprint((x, y + sy / 2 - WALL / 2), (sx / 2, WALL / 2)),
    ]


def wall_obstacles(config: TabletopConfig) -> list[Obstacle]:
    """Every container's walls, as obstacles."""
    return [o for c in config.containers for o in container_walls(config, c)]


def _walls_around(config: TabletopConfig, place: str, region: Region) -> list[Obstacle]:
    """Every container's walls but ``place``'s own, and, when ``place`` is a container, walls around
    ``region`` (its inner floor, or a bigger one tried by :func:`needed`) as high as its own."""
    out = [o for c in config.containers if c.name != place for o in container_walls(config, c)]
    container = config.container(place)
    if container is not None:
        (x0, y0), (x1, y1) = region.low, region.high
        size = (x1 - x0 + 2 * WALL, y1 - y0 + 2 * WALL, container.size[2])
        around = ContainerConfig(place, ((x0 + x1) / 2, (y0 + y1) / 2), size)
        out += container_walls(config, around)
    return out


def container_walls(config: TabletopConfig, c: ContainerConfig) -> list[Obstacle]:
    """``c``'s four walls, as obstacles."""
    return [Obstacle(w, config.table_height + c.size[2]) for w in walls(c)]


def area(config: TabletopConfig, place: str) -> tuple[Region, float, float]:
    """``(area, floor, room)`` of container or region ``place``: where spots are searched, the height of
    the surface there, and the room a footprint keeps from its edges (:data:`OBJECT_GAP` from a bin's
    walls, :data:`REGION_ROOM` from a region's edges)."""
    container = config.container(place)
    if container is not None:
        return geometry.container_inner(container), config.table_height + WALL, OBJECT_GAP
    return config.regions[place], config.table_height, REGION_ROOM


def resting(o: TabletopObject, position: Sequence[float], yaw: float) -> Obstacle:
    """Upright object ``o`` resting with its centre at ``position`` and turned by ``yaw``, as an obstacle."""
    return Obstacle(geometry.footprint(o, position, yaw), position[2] + o.height / 2)


def occupants(
    config: TabletopConfig, place: str, bodies: Iterable[tuple[TabletopObject, Vec3, Quat]]
) -> list[Obstacle]:
    """Those of ``bodies`` (an object, its centre and orientation, as sensed) that reach into container or
    region ``place``, as obstacles."""
    region = area(config, place)[0]
    out = []
    for o, position, q in bodies:
        f = geometry.footprint(o, position, geometry.yaw_of(q))
        if geometry.inside(region, position) or overlaps(region, f):
            out.append(Obstacle(f, position[2] + geometry.vertical_half(o, q)))
    return out


def standing(
    config: TabletopConfig, bodies: Iterable[tuple[TabletopObject, Vec3, Quat]]
) -> list[tuple[str, Obstacle]]:
    """What a push may meet (:func:`in_the_way`), named: each container's walls (by the container's
    name), then ``bodies`` (an object, its centre and orientation, as sensed)."""
    out = [(c.name, w) for c in config.containers for w in container_walls(config, c)]
    for o, position, q in bodies:
        f = geometry.footprint(o, position, geometry.yaw_of(q))
        out.append((o.name, Obstacle(f, position[2] + geometry.vertical_half(o, q))))
    return out


def reach_problem(config: TabletopConfig, point: Vec3, yaw: float | None) -> str | None:
    """Why the Panda does not reach a top-down grasp at ``point`` with the hand at ``yaw`` or its half
    turn (the turn :func:`rbt_cli.tabletop.reach.choose_yaw` takes; None: at any yaw), or None."""
    base = config.robot_base
    turn = None if yaw is None else reach_model.choose_yaw(point, base, [yaw])
    return reach_model.reach_problem(point, base, turn)


def _extent(f: geometry.Footprint) -> tuple[float, float]:
    """Half the sides of ``f``'s axis-aligned bounding box."""
    if f.radius > 0:
        return (f.radius, f.radius)
    c, s = abs(math.cos(f.yaw)), abs(math.sin(f.yaw))
    hx, hy = f.half
    return (c * hx + s * hy, s * hx + c * hy)


def _square(f: geometry.Footprint) -> bool:
    """Whether ``f`` is a rectangle with sides along the axes."""
    return f.radius == 0 and abs(math.sin(2 * f.yaw)) < 1e-9


def _gap(a: geometry.Footprint, b: geometry.Footprint) -> float:
    """:func:`geometry.gap`, with a quick answer for two rectangles with sides along the axes."""
    if _square(a) and _square(b):
        (ax, ay), (bx, by) = _extent(a), _extent(b)
        dx = abs(a.centre[0] - b.centre[0]) - ax - bx
        dy = abs(a.centre[1] - b.centre[1]) - ay - by
        return max(dx, dy) if dx < 0 or dy < 0 else math.hypot(dx, dy)
    return geometry.gap(a, b)


def _bound(f: geometry.Footprint) -> float:
    return f.radius if f.radius > 0 else math.hypot(*f.half)


def hand_floor(
    xy: Sequence[float], hand: Hand, obstacles: Iterable[Obstacle], limit: float = math.inf
) -> float:
    """The lowest the grasp point of ``hand`` may go at ``xy``: the palm :data:`HAND_GAP` above every
    obstacle under it, the fingertips above those under the fingers (-inf when nothing is under it;
    the first height found above ``limit`` once there is one: the caller only asks whether it is)."""
    z = -math.inf
    palm, fingers = hand.palm(xy), hand.fingers(xy)
    reach = math.hypot(*PALM_HALF) + HAND_GAP  # nothing farther than this from the grasp point is under it
    for ob in obstacles:
        f = ob.footprint
        if _square(f):
            ex, ey = _extent(f)
            far = math.hypot(max(abs(f.centre[0] - xy[0]) - ex, 0.0), max(abs(f.centre[1] - xy[1]) - ey, 0.0))
        else:
            far = math.dist(f.centre, xy) - _bound(f)
        if far > reach:
            continue
        if ob.top - PALM_LOW + HAND_GAP > z and _gap(palm, f) < HAND_GAP:
            z = ob.top - PALM_LOW + HAND_GAP
        if ob.top + FINGER_BELOW + HAND_GAP > z and any(_gap(g, f) < HAND_GAP for g in fingers):
            z = ob.top + FINGER_BELOW + HAND_GAP
        if z > limit:
            return z
    return z


def _hand_clear(
    xy: Sequence[float], hand: Hand, obstacles: Iterable[Obstacle], low: float, high: float | None = None
) -> bool:
    """Whether ``hand``, letting go with its grasp point at ``low`` over ``xy``, has its fingers clear of
    every obstacle whose top is above their tips, and its palm clear of those above its bottom, or
    over them if it may let go at most :data:`MAX_LIFT` higher (the fingers never stand on anything:
    a tall cuboid let go a centimetre up by a wall leans on the finger). Given ``high``: whether the
    hand, standing on whatever is under it, lets go no higher than that (the object falls the rest,
    as a drop's does: :func:`release_ceiling`)."""
    if high is not None:
        return hand_floor(xy, hand, obstacles, high) <= high
    tips = low - FINGER_BELOW
    pads = hand.fingers(xy)
    for ob in obstacles:
        f = ob.footprint
        if ob.top > tips - HAND_GAP and any(_near(g, f) and _gap(g, f) < HAND_GAP for g in pads):
            return False
    return hand_floor(xy, hand, obstacles, low + MAX_LIFT) <= low + MAX_LIFT


def release_ceiling(
    config: TabletopConfig, o: TabletopObject, place: str, low: float, rest: float
) -> float | None:
    """The highest the grasp point of a hand putting ``o`` into container ``place`` may let go at where
    it cannot come down beside it (``low``: with ``o`` at ``rest``, its centre's height there): as
    high as ``drop {a} into {c}`` lets go (:func:`drop_point`: its bottom :data:`DROP_CLEARANCE` over
    the rim), where the checks already trust a drop to land. None for a region (nothing there keeps
    a fallen object from rolling off: the hand comes down within :data:`MAX_LIFT`)."""
    container = config.container(place)
    if container is None:
        return None
    return drop_point(config, o, container, (0.0, 0.0, rest))[2] - (rest - low)


def _near(a: geometry.Footprint, b: geometry.Footprint) -> bool:
    """Whether ``a`` and ``b`` may be within :data:`HAND_GAP` (a cheap test by bounding boxes)."""
    (ax, ay), (bx, by) = _extent(a), _extent(b)
    return (
        abs(a.centre[0] - b.centre[0]) <= ax + bx + HAND_GAP
        and abs(a.centre[1] - b.centre[1]) <= ay + by + HAND_GAP
    )


def _yaws(o: TabletopObject, grip: Grip, prefer: float) -> list[float]:
    """The hand yaws a spot may be tried at: those that set a box down with its sides along the axes
    (the bins and regions are), any of :data:`CYLINDER_TURNS` for a cylinder; nearest ``prefer`` first."""
    if o.shape == "cylinder":
        options = [geometry.half_turn(k * math.pi / CYLINDER_TURNS) for k in range(CYLINDER_TURNS)]
    else:
        options = [geometry.half_turn(-grip.turn), geometry.half_turn(math.pi / 2 - grip.turn)]
    return sorted(options, key=lambda a: (round(abs(geometry.half_turn(a - prefer)), 9), a))


def spot(
    config: TabletopConfig,
    o: TabletopObject,
    place: str,
    occupied: Iterable[Obstacle],
    grip: Grip | None = None,
    *,
    prefer: float = 0.0,
    room: float | None = None,
    hand: bool = True,
    also: Callable[[tuple[float, float]], bool] | None = None,
    reach: bool = True,
    inside: Region | None = None,
    near: tuple[float, float] | None = None,
    keep_yaw: bool = False,
) -> Placement | None:
    """Where ``o``'s centre goes in container or region ``place`` (upright, resting on its floor) and
    the hand's yaw there, or None when there is no such spot: the first point of a
    :data:`~rbt_cli.tabletop.geometry.SPOT_STEP` grid (from the corner nearest the robot at the origin:
    increasing x, then y) where, at one of :func:`_yaws` (nearest ``prefer`` first), its footprint
    keeps ``room`` from the place's edges (default: :func:`area`'s) and :data:`OBJECT_GAP` from every
    ``occupied`` footprint, the hand (``hand``; held with ``grip``, default :func:`grip_of`) comes
    down to let it go at most :data:`MAX_LIFT` above its rest, the centre is within reach (``reach``)
    and passes ``also``; in a container with no such spot, the first where the hand, stopped by the
    walls or the neighbours under it, lets go no higher than a drop would (:func:`release_ceiling`).
    ``inside``: search this area instead of the place's; ``near``: the grid's points nearest this one
    first (a push's least travel); ``keep_yaw``: the object keeps its yaw
    (``grip.turn``, a pushed one). Deterministic: the same scene gives the same spot."""
    region, floor, edge = area(config, place)
    region = inside or region
    edge = edge if room is None else room
    grip = grip or grip_of(o)
    z = floor + o.height / 2
    low = grasp_height(z, o.height / 2)
    high = release_ceiling(config, o, place, low, z) if hand else None
    width = opening(grip.across)
    taken = list(occupied)
    obstacles = taken + _walls_around(config, place, region) if hand else []
    (x0, y0), (x1, y1) = region.low, region.high
    step = geometry.SPOT_STEP
    yaws = [0.0] if keep_yaw else _yaws(o, grip, prefer)
    shapes = [(yaw, _extent(geometry.footprint(o, (0.0, 0.0), yaw + grip.turn))) for yaw in yaws]
    lo_x = x0 + edge + min(e[0] for _, e in shapes)
    lo_y = y0 + edge + min(e[1] for _, e in shapes)
    nx = int((x1 - edge - lo_x) / step + 1e-9) + 1
    ny = int((y1 - edge - lo_y) / step + 1e-9) + 1
    points = [(lo_x + i * step, lo_y + j * step) for i in range(max(nx, 0)) for j in range(max(ny, 0))]
    if near is not None:
        points.sort(key=lambda q: round(math.dist(q, near), 9))  # stable: grid order among equals
    dropped: Placement | None = None  # the first spot where the hand lets go above its rest, as a drop
    for x, y in points:
        for yaw, (ex, ey) in shapes:
            if x - ex < x0 + edge - 1e-9 or x + ex > x1 - edge + 1e-9:
                continue
            if y - ey < y0 + edge - 1e-9 or y + ey > y1 - edge + 1e-9:
                continue
            here = geometry.footprint(o, (x, y), yaw + grip.turn)
            bound = _bound(here) + OBJECT_GAP
            if any(
                math.dist(here.centre, ob.footprint.centre) < bound + _bound(ob.footprint)
                and _gap(here, ob.footprint) < OBJECT_GAP
                for ob in taken
            ):
                continue
            gentle = not hand or _hand_clear((x, y), Hand(yaw, width), obstacles, low)
            if not gentle and (
                dropped is not None
                or high is None
                or not _hand_clear((x, y), Hand(yaw, width), obstacles, low, high)
            ):
                continue
            # a pushed object's spot has no hand yaw: the push chooses its own
            if reach and reach_problem(config, (x, y, z), None if keep_yaw else yaw) is not None:
                continue
            if also is not None and not also((x, y)):
                continue
            if gentle:
                return Placement((x, y, z), yaw, yaw + grip.turn)
            dropped = Placement((x, y, z), yaw, yaw + grip.turn)
    if dropped is not None:
        return dropped
    if not unchecked.CHECKS.room:  # the agreement benchmark's refusals, tried anyway
        return _anyway(points, shapes, region, edge, z, grip, o, taken)
    return None


def _anyway(
    points: Sequence[tuple[float, float]],
    shapes: Sequence[tuple[float, tuple[float, float]]],
    region: Region,
    edge: float,
    z: float,
    grip: Grip,
    o: TabletopObject,
    taken: Sequence[Obstacle],
) -> Placement:
    """With the room check off (:mod:`rbt_cli.tabletop.unchecked`): the best spot :func:`spot` can give
    without its room tests, of ``points`` and ``shapes`` whose footprint keeps ``edge`` from the
    place's edges, the one whose footprint keeps the most room from the nearest of ``taken`` (the
    least overlap, where every spot overlaps one: what a careful hand would choose), the first in
    ``points``' order among equals; else the place's centre."""
    (x0, y0), (x1, y1) = region.low, region.high
    best: tuple[float, Placement] | None = None
    for x, y in points:
        for yaw, (ex, ey) in shapes:
            inside_x = x0 + edge - 1e-9 <= x - ex and x + ex <= x1 - edge + 1e-9
            if inside_x and y0 + edge - 1e-9 <= y - ey and y + ey <= y1 - edge + 1e-9:
                here = geometry.footprint(o, (x, y), yaw + grip.turn)
                room = min((geometry.gap(here, ob.footprint) for ob in taken), default=math.inf)
                if best is None or room > best[0] + 1e-9:
                    best = (room, Placement((x, y, z), yaw, yaw + grip.turn))
    if best is not None:
        return best[1]
    yaw = shapes[0][0]
    return Placement(((x0 + x1) / 2, (y0 + y1) / 2, z), yaw, yaw + grip.turn)


def pack(
    config: TabletopConfig,
    objects: Sequence[TabletopObject],
    place: str,
    occupied: Iterable[Obstacle] = (),
    *,
    reach: bool = True,
    accept: Callable[[Vec3], bool] | None = None,
    inside: Region | None = None,
    dropped: Set[str] = frozenset(),
    pushed: Set[str] = frozenset(),
    slack: float = 0.0,
) -> list[Placement | None]:
    """Spots for ``objects`` put into ``place`` one after another, as the worlds find them at run time
    (each :func:`spot` beside those before it, its centre passing ``accept`` too, if given); None for
    one that does not fit (it is skipped). Those named in ``dropped`` are let go above the rim, with
    no room for the hand; those in ``pushed`` are slid in, keeping their yaw, and need
    :data:`PUSH_ROOM` from the edges (a push stops within a centimetre of its spot). ``slack``: how
    far (m) each put object may come to rest from its spot, all round (what the checks allow for:
    :data:`SETTLE_ERROR`)."""
    taken = list(occupied)
    out: list[Placement | None] = []
    floor = area(config, place)[1]
    full: set[tuple[object, ...]] = set()  # objects alike that found no spot: nothing has changed since
    for o in objects:
        alike = (o.shape, o.dims, o.name in dropped, o.name in pushed, o.yaw)
        if alike in full:
            out.append(None)
            continue
        also = None
        if accept is not None:
            z = floor + o.height / 2
            also = functools.partial(_accept_at, accept, z)
        if o.name in pushed:
            grip, room, hand, keep = Grip(0.0, o.yaw), PUSH_ROOM, False, True
        else:
            grip, room, hand, keep = None, None, o.name not in dropped, False
        found = spot(
            config,
            o,
            place,
            taken,
            grip,
            room=room,
            hand=hand,
            reach=reach,
            also=also,
            inside=inside,
            keep_yaw=keep,
        )
        out.append(found)
        if found is None:
            full.add(alike)
        else:
            taken.append(_grown(resting(o, found.centre, found.object_yaw), slack))
    return out


def _grown(ob: Obstacle, by: float) -> Obstacle:
    """``ob`` with its footprint grown by ``by`` all round."""
    if by <= 0:
        return ob
    f = ob.footprint
    if f.radius > 0:
        return Obstacle(geometry.Footprint(f.centre, radius=f.radius + by), ob.top)
    return Obstacle(geometry.Footprint(f.centre, (f.half[0] + by, f.half[1] + by), f.yaw), ob.top)


def _accept_at(accept: Callable[[Vec3], bool], z: float, q: tuple[float, float]) -> bool:
    return accept((q[0], q[1], z))


#: m further from a region's edges than :data:`REGION_ROOM` that a push aims, where there is room (a
#: pushed object may slide on a little once the hand stops), tried in turn
PUSH_MARGINS = (0.03, 0.02, 0.01, 0.0)
#: m from a region's edges the checks want for a pushed object's footprint: :data:`REGION_ROOM` and
#: the centimetre a push may stop short of its spot, so validate never promises a push that ends
#: with the object over the edge
PUSH_ROOM = REGION_ROOM + 0.01


#: m of the grasp point above the table while pushing (the fingertips about 1 cm up, the palm's bottom
#: :data:`PALM_LOW` higher: 5.5 cm)
PUSH_HEIGHT = 0.02
#: m between the fingers and the object where a push comes down behind it
PUSH_GAP = 0.03
#: m: half the closed fingers' thickness along the push
FINGER_HALF = 0.015
#: m between the points of a push's path where :func:`in_the_way` looks at the object's footprint
#: (under half the smallest object's side: nothing slips between two of them)
SWEEP_STEP = 0.01


def support(o: TabletopObject, yaw: float, direction: Sequence[float]) -> float:
    """How far ``o``'s footprint, turned by ``yaw``, reaches from its centre along unit ``direction``."""
    if o.shape == "cylinder":
        return o.dims[0] / 2
    c, s = math.cos(yaw), math.sin(yaw)
    ux, uy = direction
    return abs(ux * c + uy * s) * o.dims[0] / 2 + abs(-ux * s + uy * c) * o.dims[1] / 2


def in_the_way(
    config: TabletopConfig,
    o: TabletopObject,
    at: Sequence[float],
    yaw: float,
    goal: Sequence[float],
    around: Iterable[tuple[str, Obstacle]],
    first: bool = False,
) -> list[str]:
    """The names of ``around`` that a push of ``o`` (centre at ``at``, turned by ``yaw``, as it stays)
    straight to ``goal`` meets, in their order: the volume it sweeps is the object's footprint along
    the line, and the hand's behind it (the closed fingers, their tips :data:`FINGER_BELOW` below the
    grasp point :data:`PUSH_HEIGHT` up, and the palm, :data:`PALM_HALF` across the push and its bottom
    :data:`PALM_LOW` higher), from where it comes down (:data:`PUSH_GAP` behind the object, straight
    down through every height) to where the object reaches ``goal``. An obstacle is met when the
    object's footprint comes within :data:`HAND_GAP` of its footprint, or the fingers or the palm do
    and it stands above their bottom. The push skill aims clear of them where it can
    (:func:`push_spot`); validate refuses a push that cannot (:mod:`rbt_cli.tabletop.tasks`).
    ``first``: only the first met, if any (whether the push is clear)."""
    dx, dy = goal[0] - at[0], goal[1] - at[1]
    length = math.hypot(dx, dy)
    if length < 1e-9:
        return []
    u = (dx / length, dy / length)
    hand = Hand(math.atan2(u[1], u[0]), 0.0)  # the closed fingers side by side across the push
    behind = support(o, yaw, u) + FINGER_HALF
    tips = config.table_height + PUSH_HEIGHT - FINGER_BELOW - HAND_GAP
    palm_low = config.table_height + PUSH_HEIGHT + PALM_LOW - HAND_GAP
    # how far the object has gone: where its footprint is looked at
    along = [min(k * SWEEP_STEP, length) for k in range(1, int(length / SWEEP_STEP) + 2)]
    swept = [geometry.footprint(o, (at[0] + u[0] * t, at[1] + u[1] * t), yaw) for t in along]
    # the hand keeps its yaw along the push, so the palm and each finger sweep a rectangle: from the
    # descent, PUSH_GAP short of touching the object, to where the object reaches the goal
    travel = length + PUSH_GAP
    mid = (length - PUSH_GAP) / 2 - behind  # the sweep's middle, from the object's start along u
    g = (at[0] + u[0] * mid, at[1] + u[1] * mid)
    hand_swept = [
        geometry.Footprint(f.centre, (f.half[0] + travel / 2, f.half[1]), f.yaw)
        for f in (hand.palm(g), *hand.fingers(g))
    ]
    far = math.hypot(*PALM_HALF) + behind + PUSH_GAP + length + HAND_GAP  # nothing farther is met

    # everything swept lies within this of the line from the hand's start to the goal
    start = (at[0] - u[0] * (behind + PUSH_GAP), at[1] - u[1] * (behind + PUSH_GAP))
    span = length + behind + PUSH_GAP
    wide = HAND_GAP + max(
        _bound(geometry.footprint(o, (0.0, 0.0), yaw)),
        math.hypot(*PALM_HALF),
        *(math.dist(f.centre, (0.0, 0.0)) + _bound(f) for f in hand.fingers((0.0, 0.0))),
    )

    def meets(ob: Obstacle) -> bool:
        f = ob.footprint
        if math.dist(f.centre, at[:2]) > far + _bound(f):
            return False
        ox, oy = f.centre[0] - start[0], f.centre[1] - start[1]
        t = min(max(ox * u[0] + oy * u[1], 0.0), span)
        if math.hypot(ox - u[0] * t, oy - u[1] * t) > wide + _bound(f):
            return False
        near = wide + _bound(f)  # a footprint farther from the obstacle than this is clear of it
        if any(math.dist(here.centre, f.centre) <= near and _gap(here, f) < HAND_GAP for here in swept):
            return True
        if ob.top <= tips:
            return False
        palm, *fingers = hand_swept
        if ob.top > palm_low and _gap(palm, f) < HAND_GAP:
            return True
        return any(_gap(p, f) < HAND_GAP for p in fingers)

    if first:
        return next(([name] for name, ob in around if meets(ob)), [])
    return [name for name, ob in around if meets(ob)]


def push_spot(
    config: TabletopConfig,
    o: TabletopObject,
    region: str,
    occupied: Iterable[Obstacle],
    at: Sequence[float],
    yaw: float,
    also: Callable[[tuple[float, float]], bool] | None = None,
    reach: bool = True,
    around: Sequence[tuple[str, Obstacle]] = (),
) -> Placement | None:
    """Where ``push {a} into {r}`` slides ``o`` (now at ``at``, turned by ``yaw``, as it stays): the spot
    of ``region`` nearest it whose footprint keeps the most of :data:`PUSH_MARGINS` from the edges,
    passing ``also`` where one does (the hand can push toward it from behind), else any; no fingers
    open around a pushed object. The push goes straight: a spot whose push meets one of ``around``
    (:func:`in_the_way`) is never chosen."""
    taken = list(occupied)
    grip = Grip(0.0, yaw)  # the object keeps its yaw: a push slides it, never turns it on purpose
    tests: list[Callable[[tuple[float, float]], bool] | None] = [also, None] if also is not None else [None]
    (x0, y0), (x1, y1) = config.regions[region].low, config.regions[region].high
    farthest = max(math.dist(at[:2], c) for c in ((x0, y0), (x0, y1), (x1, y0), (x1, y1)))
    far = (
        farthest
        + math.hypot(*PALM_HALF)
        + _bound(geometry.footprint(o, (0.0, 0.0), yaw))
        + FINGER_HALF
        + PUSH_GAP
        + HAND_GAP
    )
    around = [
        (n, ob) for n, ob in around if math.dist(ob.footprint.centre, at[:2]) <= far + _bound(ob.footprint)
    ]
    if around:
        tests = [_clear_of(config, o, at, yaw, around, test) for test in tests]
    for test in tests:
        for margin in PUSH_MARGINS:
            room = REGION_ROOM + margin
            near = (at[0], at[1])
            found = spot(
                config,
                o,
                region,
                taken,
                grip,
                room=room,
                hand=False,
                also=test,
                reach=reach,
                near=near,
                keep_yaw=True,
            )
            if found is not None:
                return found
    return None


def _clear_of(
    config: TabletopConfig,
    o: TabletopObject,
    at: Sequence[float],
    yaw: float,
    around: Sequence[tuple[str, Obstacle]],
    also: Callable[[tuple[float, float]], bool] | None,
) -> Callable[[tuple[float, float]], bool]:
    """A spot test: a push of ``o`` from ``at`` to the spot meets none of ``around``, and ``also`` holds."""

    met: dict[tuple[float, float], bool] = {}  # a spot's answer, the same for every margin tried

    def clear(q: tuple[float, float]) -> bool:
        if also is not None and not also(q):
            return False
        if q not in met:
            met[q] = bool(in_the_way(config, o, at, yaw, q, around, first=True))
        return not met[q]

    return clear


#: m an area is grown by, each way, while finding how big it would have to be
GROW_STEP = 0.01
GROW_LIMIT = 1.0


def needed(
    config: TabletopConfig,
    objects: Sequence[TabletopObject],
    place: str,
    occupied: Iterable[Obstacle] = (),
    dropped: Set[str] = frozenset(),
    pushed: Set[str] = frozenset(),
) -> tuple[float, float] | None:
    """How big ``place``'s area (its inner floor, for a container) would have to be, its sides grown
    alike in steps of :data:`GROW_STEP` about its low corner, for all of ``objects`` to fit one after
    another, beside ``occupied``, reach aside; None beyond :data:`GROW_LIMIT`."""
    region = area(config, place)[0]
    (x0, y0), (x1, y1) = region.low, region.high
    taken = list(occupied)
    grow = GROW_STEP
    while grow <= GROW_LIMIT + 1e-9:
        bigger = Region((x0, y0), (x1 + grow, y1 + grow))
        packed = pack(
            config,
            objects,
            place,
            taken,
            reach=False,
            inside=bigger,
            dropped=dropped,
            pushed=pushed,
            slack=SETTLE_ERROR,
        )
        if all(p is not None for p in packed):
            return (x1 - x0 + grow, y1 - y0 + grow)
        grow += GROW_STEP
    return None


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
