"""The default sorting scene and seeded box layouts, in pure Python (no pybullet).

The scenario loader imports this module to draw box poses and to check reach before any physics
starts, so it must stay cheap: numpy and the standard library only.

Coordinates are world coordinates in metres. The robot stands at the origin on the table top
(``z = 0``); ``+x`` points away from the robot, over the table. A box position is its centre, so a
5 cm box resting on the table has ``z = 0.025`` and one resting on the 1 cm storage plate ``z = 0.035``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from rbt_cli.world import ObjectConfig, Region, Vec3, WorldConfig

BOX_SIZE = 0.05
TABLE_HEIGHT = 0.0
# The storage area is a white plate this thick on the table, so the targets sit on a visibly distinct surface.
STORAGE_THICKNESS = 0.01

# The Panda's shoulder (joint 2) sits 0.333 m above its base; the arm reaches 0.855 m from it. We
# stay a few centimetres short of both the outer limit and the base, where a top-down grasp at
# table height needs awkward elbow configurations.
SHOULDER_HEIGHT = 0.333
REACH = 0.80
MIN_RADIUS = 0.25

# Boxes are drawn from this region of the table in front of the robot; the storage area is to its
# right (-y), out of the region, so a random box never lands on a target.
DEFAULT_REGION = Region(low=(0.35, -0.10), high=(0.60, 0.30))

RED = (0.85, 0.10, 0.10, 1.0)
GREEN = (0.10, 0.70, 0.15, 1.0)
BLUE = (0.10, 0.25, 0.90, 1.0)

_ON_TABLE = TABLE_HEIGHT + BOX_SIZE / 2
_ON_STORAGE = TABLE_HEIGHT + STORAGE_THICKNESS + BOX_SIZE / 2

DEFAULT_OBJECTS: tuple[ObjectConfig, ...] = (
    ObjectConfig("r_box", RED, (0.55, 0.22, _ON_TABLE), (0.60, -0.38, _ON_STORAGE)),
    ObjectConfig("g_box", GREEN, (0.42, -0.02, _ON_TABLE), (0.50, -0.38, _ON_STORAGE)),
    ObjectConfig("b_box", BLUE, (0.58, 0.06, _ON_TABLE), (0.40, -0.38, _ON_STORAGE)),
)


@dataclass(frozen=True)
class Pose:
    """A box pose on the table: its centre and its rotation about the vertical axis (radians)."""

    position: Vec3
    yaw: float = 0.0


def default_config(**overrides: Any) -> WorldConfig:
    """The shipped three-box scene; keyword arguments override :class:`WorldConfig` fields."""
    overrides.setdefault("objects", DEFAULT_OBJECTS)
    return WorldConfig(**overrides)


def reachable(point: Sequence[float], base: Sequence[float] = (0.0, 0.0, 0.0)) -> bool:
    """Whether a top-down grasp at ``point`` is within the Panda's (conservative) workspace.

    Checks the distance from the shoulder (at most :data:`REACH`) and the horizontal distance from the
    base axis (at least :data:`MIN_RADIUS`, because closer in the hand would collide with the arm).
    Non-finite coordinates are never reachable.
    """
    if len(point) != 3 or len(base) != 3 or not all(math.isfinite(v) for v in (*point, *base)):
        return False
    dx, dy = point[0] - base[0], point[1] - base[1]
    dz = point[2] - (base[2] + SHOULDER_HEIGHT)
    radius = math.hypot(dx, dy)
    return radius >= MIN_RADIUS and math.sqrt(radius * radius + dz * dz) <= REACH


def random_layout(
    region: Region,
    names: Sequence[str],
    seed: int,
    min_separation: float = 0.1,
    base: Vec3 = (0.0, 0.0, 0.0),
    table_height: float = TABLE_HEIGHT,
    size: float = BOX_SIZE,
    max_yaw: float = 0.0,
    max_tries: int = 10_000,
) -> dict[str, Pose]:
    """Draw one resting pose per name, uniformly in ``region``, deterministic for a given ``seed``.

    Boxes are at least ``min_separation`` apart (centre to centre, in the plane) and every pose is
    :func:`reachable` from ``base``. ``max_yaw`` > 0 also draws a yaw in ``[-max_yaw, max_yaw]``.
    Poses are drawn in the order of ``names`` with ``numpy.random.default_rng(seed)``.

    Raises ValueError when the region is empty or the boxes do not fit after ``max_tries`` draws.
    """
    (x0, y0), (x1, y1) = region.low, region.high
    if not all(math.isfinite(v) for v in (x0, y0, x1, y1)) or x1 < x0 or y1 < y0:
        raise ValueError(f"region {region.low}..{region.high} is empty or not finite")
    if len(set(names)) != len(names):
        raise ValueError("box names must be unique")
    rng = np.random.default_rng(seed)
    z = table_height + size / 2
    poses: dict[str, Pose] = {}
    tries = 0
    for name in names:
        while True:
            tries += 1
            if tries > max_tries:
                raise ValueError(
                    f"cannot fit {len(names)} boxes {min_separation} m apart in region "
                    f"{region.low}..{region.high} within reach"
                )
            x, y = float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1))
            yaw = float(rng.uniform(-max_yaw, max_yaw)) if max_yaw > 0 else 0.0
            if not reachable((x, y, z), base):
                continue
            if all(math.dist((x, y), p.position[:2]) >= min_separation for p in poses.values()):
                poses[name] = Pose((x, y, z), yaw)
                break
    return poses
