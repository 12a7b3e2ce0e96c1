"""The Panda's reach, in pure Python (no pybullet): the one reach model that the kinds' checks, random
layouts, free spots and the skills all ask.

Coordinates are world coordinates in metres. The robot stands at ``base`` on the table top; ``+x``
points away from the robot, over the table.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

# The Panda's shoulder (joint 2) sits 0.333 m above its base; the arm reaches 0.855 m from it. We
# stay a few centimetres short of both the outer limit and the base, where a top-down grasp at
# table height needs awkward elbow configurations.
SHOULDER_HEIGHT = 0.333
REACH = 0.80
MIN_RADIUS = 0.25
# How far round the base the arm works, in degrees either side of +x: its base joint turns +-170
# degrees (the URDF's limit). Measured here (pick and place of a 5 cm cube at 0.3, 0.35, 0.6 and 0.7 m
# from the base axis, `rbt run -f json`): every angle up to +-170 works, 175 and 180 fail; we keep 5
# degrees short of the joint's limit.
BASE_JOINT_LIMIT = 170.0
MAX_ANGLE = 165.0


def reachable(point: Sequence[float], base: Sequence[float] = (0.0, 0.0, 0.0)) -> bool:
    """Whether a top-down grasp at ``point`` is within the Panda's (conservative) workspace.

    Checks the distance from the shoulder (at most :data:`REACH`), the horizontal distance from the
    base axis (at least :data:`MIN_RADIUS`, because closer in the hand would collide with the arm) and
    the angle round the base from +x (at most :data:`MAX_ANGLE` either way: the base joint's limit).
    Non-finite coordinates are never reachable. The one reach model: the checks, random layouts, free
    spots and the skills all ask it.
    """
    return reach_problem(point, base) is None


def reach_problem(point: Sequence[float], base: Sequence[float] = (0.0, 0.0, 0.0)) -> str | None:
    """Why ``point`` is outside :func:`reachable`, naming the limit it breaks (``"0.91 m from the
    shoulder; the Panda reaches 0.80 m"``), or None when it is within reach."""
    if len(point) != 3 or len(base) != 3 or not all(math.isfinite(v) for v in (*point, *base)):
        return "not a finite point"
    dx, dy = point[0] - base[0], point[1] - base[1]
    dz = point[2] - (base[2] + SHOULDER_HEIGHT)
    radius = math.hypot(dx, dy)
    if radius < MIN_RADIUS:
        return f"{radius:.2f} m from the base's axis, closer than {MIN_RADIUS:.2f} m to the base"
    reach = math.sqrt(radius * radius + dz * dz)
    if reach > REACH:
        return f"{reach:.2f} m from the shoulder; the Panda reaches {REACH:.2f} m"
    angle = math.degrees(math.atan2(dy, dx))
    if abs(angle) > MAX_ANGLE:
        return (
            f"{abs(angle):.0f} degrees round the base from +x (behind the robot); the arm works within "
            f"{MAX_ANGLE:.0f} degrees either side (its base joint turns {BASE_JOINT_LIMIT:.0f})"
        )
    return None
