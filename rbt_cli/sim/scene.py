"""Building the tabletop scene in a pybullet client, and rendering it headless.

The scene is sized from the configuration rather than fixed: the table top (at ``table_height``) covers
the robot base, every object, target, container and region with a margin. Objects are boxes (cuboids at
any yaw) or upright cylinders with their own mass; containers are fixed open bins (a floor and four
walls, :data:`~rbt_cli.worlds.base.WALL` thick, in their colour); regions are drawn as visual-only thin
rectangles in a light tint. Only primitive shapes and ``pybullet_data`` assets are used; nothing is
downloaded.

Objects with targets get a white storage plate under their targets and a marker on each: the plate's
top is the lowest target's bottom (``target.z - height / 2``); when that is (about) the table top
itself, the plate is a visual-only sheet and the objects rest on the table. No targets: no plate.
An object with ``present: false`` has no body until :func:`make_object` creates it (a spawn).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from rbt_cli.sim import panda
from rbt_cli.tabletop import geometry
from rbt_cli.tabletop.config import WALL, ContainerConfig, TabletopConfig, TabletopObject
from rbt_cli.worlds.base import Region

OBJECT_FRICTION = 1.0
#: An object sleeps (Bullet stops integrating it, until something awake touches it or it is woken) once
#: its speed² + spin² has stayed below this (1 cm/s, the world's "at rest") for :data:`ASLEEP_AFTER_S`,
#: so a resting crowd costs the physics next to nothing.
SLEEP_THRESHOLD = 1e-4
#: Sim seconds an object is still (speed² + spin² below :data:`SLEEP_THRESHOLD`, read each tick) before
#: the world puts it to sleep in Bullet and stops reading it each tick. Bullet's own wait is 2 s
#: (``btMultiBody``'s sleep timeout, which pybullet does not expose): objects put down at rest would cost
#: their full physics for the first 2 s of every run. Its island still decides: Bullet stops an object
#: only when every body of its island sleeps (``buildIslands``), so nothing that touches something awake
#: is frozen. What falls or tips is past the threshold within a tick of 1/30 s: a fall after 1 ms, a 5 cm
#: cube whose centre is 0.1 mm past its support's edge after 17 ms (g·0.1 mm / (2/3 · (5 cm)²) · t).
ASLEEP_AFTER_S = 0.1
TABLE_THICKNESS = 0.04
TABLE_MARGIN = 0.2
LEG_LENGTH = 0.72
STORAGE_MARGIN = 0.05  # beyond each target's edge
MARKER_SCALE = 1.4  # a marker is this much wider than its object, so it still shows around a placed one

TABLE_RGBA = (0.62, 0.46, 0.32, 1.0)
LEG_RGBA = (0.40, 0.30, 0.22, 1.0)
STORAGE_RGBA = (0.97, 0.97, 0.97, 1.0)
#: Regions are tinted in turn with these light colours (visual only).
REGION_RGBA = ((0.80, 0.88, 1.0, 1.0), (1.0, 0.92, 0.75, 1.0), (0.82, 1.0, 0.82, 1.0), (1.0, 0.85, 0.9, 1.0))


@dataclass(frozen=True)
class Footprint:
    """An axis-aligned rectangle in the plane, with the height of its top surface."""

    low: tuple[float, float]
    high: tuple[float, float]
    top: float

    def contains(self, x: float, y: float) -> bool:
        return self.low[0] <= x <= self.high[0] and self.low[1] <= y <= self.high[1]


@dataclass
class Scene:
    """Body ids of one built scene, and the surfaces objects can rest on. ``bodies``: the objects in
    the scene now (the world adds and removes entries as objects spawn and leave). ``containers``:
    each container's bodies (floor, then walls). ``storage_area``: None without targets."""

    plane: int
    table: int
    storage: int | None
    robot: int
    bodies: dict[str, int]
    markers: dict[str, int]
    table_area: Footprint
    storage_area: Footprint | None
    containers: dict[str, tuple[int, ...]] = field(default_factory=dict)
    regions: dict[str, int] = field(default_factory=dict)


def _box(
    p: Any,
    half: tuple[float, float, float],
    center: tuple[float, float, float],
    rgba: tuple[float, float, float, float],
    *,
    mass: float = 0.0,
    collide: bool = True,
    yaw: float = 0.0,
) -> int:
    visual = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=rgba)
    collision = p.createCollisionShape(p.GEOM_BOX, halfExtents=half) if collide else -1
    orientation = p.getQuaternionFromEuler((0.0, 0.0, yaw))
    return int(
        p.createMultiBody(
            baseMass=mass,
            baseCollisionShapeIndex=collision,
            baseVisualShapeIndex=visual,
            basePosition=center,
            baseOrientation=orientation,
        )
    )


#: The table's, the storage plate's and the bins' contact with what rests on them.
SURFACE = {"lateralFriction": OBJECT_FRICTION, "restitution": 0.0}


def _fixed(p: Any, body: int, **dynamics: float) -> int:
    """``body``, fixed, with ``dynamics`` set, asleep from the start. pybullet makes bodies that may not
    sleep (URDF2Bullet.cpp: ``canSleep`` only with ``URDF_ENABLE_SLEEPING``), and an awake fixed body
    makes Bullet compute its contacts with every sleeping object on it, every step: it skips a pair only
    when neither is active (``btCollisionDispatcher::needsCollision``), and a fixed body that sleeps is
    not (``FIXED_BASE_MULTI_BODY``). It never moves, so it never wakes; an object awake on it is
    simulated as before."""
    p.changeDynamics(body, -1, activationState=p.ACTIVATION_STATE_ENABLE_SLEEPING, **dynamics)
    p.changeDynamics(body, -1, activationState=p.ACTIVATION_STATE_SLEEP)
    return body


_Rect = tuple[tuple[float, float], tuple[float, float]]


def _bounds(points: list[tuple[float, float]], margin: float) -> _Rect:
    xs, ys = [q[0] for q in points], [q[1] for q in points]
    return (min(xs) - margin, min(ys) - margin), (max(xs) + margin, max(ys) + margin)


def _corners(region: Region) -> list[tuple[float, float]]:
    return [region.low, region.high]


def content_points(config: TabletopConfig) -> list[tuple[float, float]]:
    """Points of the plane the table and the pictures must cover: the base, every object (its footprint's
    corners), target, container and region."""
    base = config.robot_base
    points = [(base[0], base[1])]
    for o in config.objects:
        r = o.radius
        for point in (o.position, o.target):
            if point is not None:
                points += [(point[0] - r, point[1] - r), (point[0] + r, point[1] + r)]
    for c in config.containers:
        f = geometry.container_rect(c)
        points += f.corners()
    for region in config.regions.values():
        points += _corners(region)
    return points


def table_rect(config: TabletopConfig) -> _Rect:
    """The table top's rectangle (x, y): every :func:`content_points` with :data:`TABLE_MARGIN` around."""
    return _bounds(content_points(config), TABLE_MARGIN)


def storage_plate(config: TabletopConfig) -> tuple[Footprint, float] | None:
    """The storage plate under the targets: its footprint (its top where the lowest target's object
    rests) and its thickness; a thickness under 2 mm is a visual-only sheet on the table. None: no
    object has a target."""
    top = config.table_height
    targeted = [o for o in config.objects if o.target is not None]
    if not targeted:
        return None
    margin = max(o.radius for o in targeted) + STORAGE_MARGIN
    low, high = _bounds([(o.target[0], o.target[1]) for o in targeted if o.target is not None], margin)
    surface = min(o.target[2] - o.height / 2 for o in targeted if o.target is not None)
    thickness = surface - top
    if thickness >= 0.002:
        return Footprint(low, high, surface), thickness
    return Footprint(low, high, max(surface, top)), thickness


def build(p: Any, data_path: str, config: TabletopConfig) -> Scene:
    """Create the plane, table, storage plate, target markers, containers, regions, Panda and the
    present objects of ``config`` in ``p``."""
    top = config.table_height
    p.setAdditionalSearchPath(data_path)
    plane = _fixed(p, int(p.loadURDF("plane.urdf", (0.0, 0.0, top - TABLE_THICKNESS - LEG_LENGTH))))

    base = config.robot_base
    (x0, y0), (x1, y1) = table_rect(config)
    half = ((x1 - x0) / 2, (y1 - y0) / 2, TABLE_THICKNESS / 2)
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    table = _fixed(p, _box(p, half, (cx, cy, top - TABLE_THICKNESS / 2), TABLE_RGBA), **SURFACE)
    leg_half = (0.03, 0.03, LEG_LENGTH / 2)
    leg_z = top - TABLE_THICKNESS - LEG_LENGTH / 2
    for lx in (x0 + 0.06, x1 - 0.06):
        for ly in (y0 + 0.06, y1 - 0.06):
            _box(p, leg_half, (lx, ly, leg_z), LEG_RGBA, collide=False)

    regions = {
        name: _region(p, r, top, REGION_RGBA[i % len(REGION_RGBA)])
        for i, (name, r) in enumerate(config.regions.items())
    }
    storage_area, storage = _storage(p, config)
    markers = {
        o.name: _marker(p, o, storage_area.top if storage_area is not None else top)
        for o in config.objects
        if o.target is not None
    }
    containers = {c.name: _container(p, c, top) for c in config.containers}

    robot = int(
        p.loadURDF(
            panda.URDF,
            base,
            useFixedBase=True,
            flags=p.URDF_ENABLE_CACHED_GRAPHICS_SHAPES,
        )
    )
    bodies = {o.name: make_object(p, o, o.position, o.yaw) for o in config.objects if o.present}
    return Scene(
        plane=plane,
        table=table,
        storage=storage,
        robot=robot,
        bodies=bodies,
        markers=markers,
        table_area=Footprint((x0, y0), (x1, y1), top),
        storage_area=storage_area,
        containers=containers,
        regions=regions,
    )


def make_object(p: Any, o: TabletopObject, position: tuple[float, float, float], yaw: float) -> int:
    """A dynamic body for object ``o`` (a box or an upright cylinder, its mass and friction) at
    ``position``, turned by ``yaw``, at rest; it may sleep (:data:`SLEEP_THRESHOLD`)."""
    if o.shape == "cylinder":
        radius, height = o.dims[0] / 2, o.dims[2]
        visual = p.createVisualShape(p.GEOM_CYLINDER, radius=radius, length=height, rgbaColor=o.color)
        collision = p.createCollisionShape(p.GEOM_CYLINDER, radius=radius, height=height)
        body = int(
            p.createMultiBody(
                baseMass=o.mass,
                baseCollisionShapeIndex=collision,
                baseVisualShapeIndex=visual,
                basePosition=position,
                baseOrientation=p.getQuaternionFromEuler((0.0, 0.0, yaw)),
            )
        )
    else:
        sx, sy, sz = o.dims
        body = _box(p, (sx / 2, sy / 2, sz / 2), position, o.color, mass=o.mass, yaw=yaw)
    p.changeDynamics(
        body,
        -1,
        lateralFriction=OBJECT_FRICTION,
        spinningFriction=0.001,
        rollingFriction=0.0,
        restitution=0.0,
        activationState=p.ACTIVATION_STATE_ENABLE_SLEEPING,
        sleepThreshold=SLEEP_THRESHOLD,
    )
    return body


_Part = tuple[tuple[float, float, float], tuple[float, float, float]]


def container_parts(c: ContainerConfig, top: float) -> list[_Part]:
    """A container's floor and four walls, :data:`~rbt_cli.tabletop.config.WALL` thick, as (half
    extents, centre) boxes on a table top at ``top``."""
    (x, y), (sx, sy, sz) = c.position, c.size
    wall = WALL
    return [
        ((sx / 2, sy / 2, wall / 2), (x, y, top + wall / 2)),  # floor
        ((wall / 2, sy / 2, sz / 2), (x - sx / 2 + wall / 2, y, top + sz / 2)),
        ((wall / 2, sy / 2, sz / 2), (x + sx / 2 - wall / 2, y, top + sz / 2)),
        ((sx / 2 - wall, wall / 2, sz / 2), (x, y - sy / 2 + wall / 2, top + sz / 2)),
        ((sx / 2 - wall, wall / 2, sz / 2), (x, y + sy / 2 - wall / 2, top + sz / 2)),
    ]


def _container(p: Any, c: ContainerConfig, top: float) -> tuple[int, ...]:
    """A floor and four walls, fixed, each a body of its own (their ids all name the container)."""
    bodies = []
    for half, centre in container_parts(c, top):
        bodies.append(_fixed(p, _box(p, half, centre, c.color), **SURFACE))
    return tuple(bodies)


def _region(p: Any, r: Region, top: float, rgba: tuple[float, float, float, float]) -> int:
    (x0, y0), (x1, y1) = r.low, r.high
    half = (max((x1 - x0) / 2, 0.0005), max((y1 - y0) / 2, 0.0005), 0.0004)
    # Visual only, a hair above the table so the renderer does not z-fight with it.
    return _box(p, half, ((x0 + x1) / 2, (y0 + y1) / 2, top + 0.0004), rgba, collide=False)


def _storage(p: Any, config: TabletopConfig) -> tuple[Footprint | None, int | None]:
    top = config.table_height
    plate = storage_plate(config)
    if plate is None:
        return None, None
    area, thickness = plate
    low, high = area.low, area.high
    center_xy = ((low[0] + high[0]) / 2, (low[1] + high[1]) / 2)
    half_xy = ((high[0] - low[0]) / 2, (high[1] - low[1]) / 2)
    if thickness >= 0.002:
        body = _fixed(
            p, _box(p, (*half_xy, thickness / 2), (*center_xy, top + thickness / 2), STORAGE_RGBA), **SURFACE
        )
        return area, body
    # Targets on the table itself: a paper-thin white sheet for the eye only.
    body = _box(p, (*half_xy, 0.0005), (*center_xy, top + 0.0005), STORAGE_RGBA, collide=False)
    return area, body


def marker_height(o: TabletopObject, surface: float) -> float:
    """Where the target marker of ``o`` lies: a hair above the plate (``surface``) or its object's
    bottom at the target, so the renderer does not z-fight with them (markers are visual only)."""
    assert o.target is not None
    return min(surface, o.target[2] - o.height / 2) + 0.0008


def _marker(p: Any, o: TabletopObject, surface: float) -> int:
    assert o.target is not None
    tx, ty, _ = o.target
    z = marker_height(o, surface)
    if o.shape == "cylinder":
        visual = p.createVisualShape(
            p.GEOM_CYLINDER, radius=o.dims[0] * MARKER_SCALE / 2, length=0.0012, rgbaColor=o.color
        )
        return int(p.createMultiBody(baseMass=0.0, baseVisualShapeIndex=visual, basePosition=(tx, ty, z)))
    sx, sy, _ = o.dims
    return _box(
        p,
        (sx * MARKER_SCALE / 2, sy * MARKER_SCALE / 2, 0.0006),
        (tx, ty, z),
        o.color,
        collide=False,
        yaw=o.yaw,
    )


# The paper's camera: on the storage side of the table, looking down at it. Scenes whose content lies in
# DEFAULT_VIEW (relative to the base) keep it exactly; wider scenes get the same view direction, aimed at
# their content's centre and backed off until it fits.
_DEFAULT_TARGET = (0.36, -0.06, 0.24)
_DEFAULT_EYE = (0.72, -1.32, 1.05)
DEFAULT_VIEW = Region((-0.25, -0.6), (0.8, 0.45))
FOV = 45.0


def camera_matrices(
    p: Any, config: TabletopConfig, width: int, height: int
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """View and projection matrices of a camera on the storage side of the table, looking down at it.

    Placed relative to the robot base so that the whole arm (up to ~1 m), the objects and the storage
    area are in view for the default layouts. It looks across the row of targets rather than along it,
    so the hand over one target (where the tree leaves it once the last box is placed) hides no other
    box. A scene reaching beyond :data:`DEFAULT_VIEW` (containers, regions, far objects) is framed
    whole: the same direction, aimed at the middle of everything and moved back as far as needed.
    """
    eye, target = camera_pose(config, width / height)
    view = p.computeViewMatrix(cameraEyePosition=eye, cameraTargetPosition=target, cameraUpVector=(0, 0, 1))
    projection = p.computeProjectionMatrixFOV(fov=FOV, aspect=width / height, nearVal=0.05, farVal=8.0)
    return tuple(view), tuple(projection)


def camera_pose(
    config: TabletopConfig, aspect: float = 4 / 3
) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """The eye and target of :func:`camera_matrices`, for a picture of ``aspect`` (width / height)."""
    bx, by, _ = config.robot_base
    top = config.table_height
    points = [(x - bx, y - by) for x, y in content_points(config)]
    target = (bx + _DEFAULT_TARGET[0], by + _DEFAULT_TARGET[1], top + _DEFAULT_TARGET[2])
    eye = (bx + _DEFAULT_EYE[0], by + _DEFAULT_EYE[1], top + _DEFAULT_EYE[2])
    if not all(geometry.inside(DEFAULT_VIEW, q) for q in points):
        eye, target = _framing(points, (bx, by, top), aspect)
    return eye, target


#: how much closer than the snapshots' camera pybullet's window looks (its lens is wider)
WINDOW_ZOOM = 0.55


def aim_window(p: Any, config: TabletopConfig) -> None:
    """Point pybullet's window (``rbt run --gui``) where the snapshots look from."""
    eye, target = camera_pose(config)
    dx, dy, dz = (e - t for e, t in zip(eye, target, strict=True))
    distance = math.sqrt(dx * dx + dy * dy + dz * dz)
    yaw = math.degrees(math.atan2(dy, dx)) + 90.0  # pybullet's yaw 0 looks along +y
    pitch = -math.degrees(math.asin(dz / distance))
    # the window's own lens is wider than the snapshots' 45 degrees: come closer to fill it alike
    p.resetDebugVisualizerCamera(
        cameraDistance=distance * WINDOW_ZOOM, cameraYaw=yaw, cameraPitch=pitch, cameraTargetPosition=target
    )


def _framing(
    points: list[tuple[float, float]], origin: tuple[float, float, float], aspect: float
) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """An eye and a target, in the default camera's direction, that see every point of the table
    (relative to the base at ``origin``) and the arm above the base."""
    bx, by, top = origin
    xs, ys = [q[0] for q in points], [q[1] for q in points]
    target = ((min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2, 0.15)
    direction = [e - t for e, t in zip(_DEFAULT_EYE, _DEFAULT_TARGET, strict=True)]
    norm = math.sqrt(sum(d * d for d in direction))
    unit = [d / norm for d in direction]
    half_v = math.radians(FOV / 2)
    tan_half = math.tan(min(half_v, math.atan(math.tan(half_v) * aspect))) * 0.92  # a little margin
    distance = norm
    for q in [(x, y, 0.0) for x, y in points] + [(0.0, 0.0, 0.9)]:  # the arm's top over the base
        v = [a - t for a, t in zip(q, target, strict=True)]
        along = sum(a * u for a, u in zip(v, unit, strict=True))
        off = math.sqrt(max(sum(a * a for a in v) - along * along, 0.0))
        distance = max(distance, along + off / tan_half)
    eye = [t + u * distance for t, u in zip(target, unit, strict=True)]
    return (eye[0] + bx, eye[1] + by, eye[2] + top), (target[0] + bx, target[1] + by, target[2] + top)


def render(p: Any, config: TabletopConfig, width: int, height: int) -> npt.NDArray[np.uint8]:
    """An ``(height, width, 3)`` RGB image of the scene from :func:`camera_matrices`, CPU-rendered."""
    view, projection = camera_matrices(p, config, width, height)
    _, _, rgba, _, _ = p.getCameraImage(
        width,
        height,
        viewMatrix=view,
        projectionMatrix=projection,
        renderer=p.ER_TINY_RENDERER,
        lightDirection=(0.4, 0.6, 1.0),
        shadow=1,
        flags=p.ER_NO_SEGMENTATION_MASK,
    )
    image = np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)
    return np.ascontiguousarray(image[:, :, :3])
