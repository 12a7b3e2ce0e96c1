"""Building the sorting scene in a pybullet client, and rendering it headless.

The scene is sized from the configuration rather than fixed: the table top (at ``table_height``) covers
the robot base, every box and every target with a margin, and the white storage plate covers the
targets. Only primitive shapes and ``pybullet_data`` assets are used; nothing is downloaded.

The storage plate's top is the lowest target's bottom (``target.z - size / 2``). When that is (about)
the table top itself, the plate is a visual-only sheet and the boxes rest on the table.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from rbt_cli.sim import panda
from rbt_cli.worlds.base import ObjectConfig, WorldConfig

BOX_MASS = 0.1  # kg
BOX_FRICTION = 1.0
TABLE_THICKNESS = 0.04
TABLE_MARGIN = 0.2
LEG_LENGTH = 0.72
STORAGE_MARGIN = 0.05  # beyond each target's edge
MARKER_SCALE = 1.4  # a marker is this much wider than its box, so it still shows around a placed box

TABLE_RGBA = (0.62, 0.46, 0.32, 1.0)
LEG_RGBA = (0.40, 0.30, 0.22, 1.0)
STORAGE_RGBA = (0.97, 0.97, 0.97, 1.0)


@dataclass(frozen=True)
class Footprint:
    """An axis-aligned rectangle in the plane, with the height of its top surface."""

    low: tuple[float, float]
    high: tuple[float, float]
    top: float

    def contains(self, x: float, y: float) -> bool:
        return self.low[0] <= x <= self.high[0] and self.low[1] <= y <= self.high[1]


@dataclass(frozen=True)
class Scene:
    """Body ids of one built scene, and the surfaces the boxes can rest on."""

    plane: int
    table: int
    storage: int
    robot: int
    boxes: dict[str, int]
    markers: dict[str, int]
    table_area: Footprint
    storage_area: Footprint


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


_Rect = tuple[tuple[float, float], tuple[float, float]]


def _bounds(points: list[tuple[float, float]], margin: float) -> _Rect:
    xs, ys = [q[0] for q in points], [q[1] for q in points]
    return (min(xs) - margin, min(ys) - margin), (max(xs) + margin, max(ys) + margin)


def build(p: Any, data_path: str, config: WorldConfig) -> Scene:
    """Create the plane, table, storage plate, target markers, Panda and boxes of ``config`` in ``p``."""
    top = config.table_height
    p.setAdditionalSearchPath(data_path)
    plane = int(p.loadURDF("plane.urdf", (0.0, 0.0, top - TABLE_THICKNESS - LEG_LENGTH)))

    base = config.robot_base
    objects = config.objects
    points = [(base[0], base[1])] + [(o.position[0], o.position[1]) for o in objects]
    points += [(o.target[0], o.target[1]) for o in objects]
    (x0, y0), (x1, y1) = _bounds(points, TABLE_MARGIN)
    half = ((x1 - x0) / 2, (y1 - y0) / 2, TABLE_THICKNESS / 2)
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    table = _box(p, half, (cx, cy, top - TABLE_THICKNESS / 2), TABLE_RGBA)
    leg_half = (0.03, 0.03, LEG_LENGTH / 2)
    leg_z = top - TABLE_THICKNESS - LEG_LENGTH / 2
    for lx in (x0 + 0.06, x1 - 0.06):
        for ly in (y0 + 0.06, y1 - 0.06):
            _box(p, leg_half, (lx, ly, leg_z), LEG_RGBA, collide=False)

    storage_area, storage = _storage(p, config)
    markers = {o.name: _marker(p, o, storage_area.top) for o in objects}

    robot = int(
        p.loadURDF(
            panda.URDF,
            base,
            useFixedBase=True,
            flags=p.URDF_ENABLE_CACHED_GRAPHICS_SHAPES,
        )
    )
    boxes: dict[str, int] = {}
    for o in objects:
        h = o.size / 2
        body = _box(p, (h, h, h), o.position, o.color, mass=BOX_MASS, yaw=o.yaw)
        p.changeDynamics(
            body,
            -1,
            lateralFriction=BOX_FRICTION,
            spinningFriction=0.001,
            rollingFriction=0.0,
            restitution=0.0,
        )
        boxes[o.name] = body
    return Scene(
        plane=plane,
        table=table,
        storage=storage,
        robot=robot,
        boxes=boxes,
        markers=markers,
        table_area=Footprint((x0, y0), (x1, y1), top),
        storage_area=storage_area,
    )


def _storage(p: Any, config: WorldConfig) -> tuple[Footprint, int]:
    top = config.table_height
    objects = config.objects
    margin = max(o.size for o in objects) / 2 + STORAGE_MARGIN
    low, high = _bounds([(o.target[0], o.target[1]) for o in objects], margin)
    surface = min(o.target[2] - o.size / 2 for o in objects)
    thickness = surface - top
    center_xy = ((low[0] + high[0]) / 2, (low[1] + high[1]) / 2)
    half_xy = ((high[0] - low[0]) / 2, (high[1] - low[1]) / 2)
    if thickness >= 0.002:
        body = _box(p, (*half_xy, thickness / 2), (*center_xy, top + thickness / 2), STORAGE_RGBA)
        p.changeDynamics(body, -1, lateralFriction=BOX_FRICTION, restitution=0.0)
        return Footprint(low, high, surface), body
    # Targets on the table itself: a paper-thin white sheet for the eye only.
    body = _box(p, (*half_xy, 0.0005), (*center_xy, top + 0.0005), STORAGE_RGBA, collide=False)
    return Footprint(low, high, max(surface, top)), body


def _marker(p: Any, o: ObjectConfig, surface: float) -> int:
    h = o.size * MARKER_SCALE / 2
    tx, ty, tz = o.target
    # Visual only, a hair above the plate so the renderer does not z-fight with it.
    z = min(surface, tz - o.size / 2) + 0.0008
    return _box(p, (h, h, 0.0006), (tx, ty, z), o.color, collide=False)


def camera_matrices(
    p: Any, config: WorldConfig, width: int, height: int
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """View and projection matrices of a camera on the storage side of the table, looking down at it.

    Placed relative to the robot base so that the whole arm (up to ~1 m), the boxes and the storage area
    are in view for the default layouts. It looks across the row of targets rather than along it, so
    the hand over one target (where the tree leaves it once the last box is placed) hides no other box.
    """
    bx, by, _ = config.robot_base
    top = config.table_height
    target = (bx + 0.36, by - 0.06, top + 0.24)
    eye = (bx + 0.72, by - 1.32, top + 1.05)
    view = p.computeViewMatrix(cameraEyePosition=eye, cameraTargetPosition=target, cameraUpVector=(0, 0, 1))
    projection = p.computeProjectionMatrixFOV(fov=45.0, aspect=width / height, nearVal=0.05, farVal=6.0)
    return tuple(view), tuple(projection)


def render(p: Any, config: WorldConfig, width: int, height: int) -> npt.NDArray[np.uint8]:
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
