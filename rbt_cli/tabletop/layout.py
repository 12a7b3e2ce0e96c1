"""Layouts of the table: the shipped three-box scene (:data:`DEFAULT_OBJECTS`, the boxes drawn from
:data:`DEFAULT_REGION`), and seeded random layouts, object poses drawn in a region of the table in pure
Python (numpy): for the paper's cubes (:func:`random_layout`) and for objects of any shape, clear of
what a scene already holds (:func:`scatter`, what a scenario's ``"position": "random"`` uses).

Which points are allowed (e.g. within the Panda's reach, :func:`rbt_cli.tabletop.reach.reachable`) is
the world kind's ``accept``. Coordinates are world coordinates in metres: the robot stands at the
origin on the table top (``z = 0``), ``+x`` points away from it over the table; a pose's position is
the object's centre, so a 5 cm box resting on the table has ``z = 0.025`` and one resting on the 1 cm
storage plate ``z = 0.035``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from rbt_cli.tabletop import geometry
from rbt_cli.tabletop.config import TabletopObject
from rbt_cli.tabletop.vocabulary import COLORS
from rbt_cli.worlds.base import Region, Vec3

BOX_SIZE = 0.05
TABLE_HEIGHT = 0.0
# The storage area is a white plate this thick on the table, so the targets sit on a visibly distinct surface.
STORAGE_THICKNESS = 0.01

# Boxes are drawn from this region of the table in front of the robot; the storage area is to its
# right (-y), out of the region, so a random box never lands on a target.
DEFAULT_REGION = Region(low=(0.35, -0.10), high=(0.60, 0.30))

_ON_TABLE = TABLE_HEIGHT + BOX_SIZE / 2
_ON_STORAGE = TABLE_HEIGHT + STORAGE_THICKNESS + BOX_SIZE / 2

#: The shipped three-box scene (``scenarios/case2.json``'s boxes and targets).
DEFAULT_OBJECTS: tuple[TabletopObject, ...] = (
    TabletopObject("r_box", (0.55, 0.22, _ON_TABLE), (0.60, -0.38, _ON_STORAGE), color=COLORS["red"]),
    TabletopObject("g_box", (0.42, -0.02, _ON_TABLE), (0.50, -0.38, _ON_STORAGE), color=COLORS["green"]),
    TabletopObject("b_box", (0.58, 0.06, _ON_TABLE), (0.40, -0.38, _ON_STORAGE), color=COLORS["blue"]),
)


@dataclass(frozen=True)
class Pose:
    """An object pose on the table: its centre and its rotation about the vertical axis (radians)."""

    position: Vec3
    yaw: float = 0.0


def random_layout(
    region: Region,
    names: Sequence[str],
    seed: int,
    min_separation: float = 0.1,
    table_height: float = 0.0,
    size: float = 0.05,
    max_yaw: float = 0.0,
    max_tries: int = 10_000,
    accept: Callable[[Vec3], bool] | None = None,
) -> dict[str, Pose]:
    """One resting pose per name for cubes of edge ``size``: :func:`scatter` with nothing to avoid,
    centres ``min_separation`` apart (no footprint room beyond that), as the paper's layouts are drawn.
    ``max_yaw`` > 0 also draws a yaw in ``[-max_yaw, max_yaw]``.

    Raises ValueError when the region is empty or the cubes do not fit after ``max_tries`` draws.
    """
    if len(set(names)) != len(names):
        raise ValueError("box names must be unique")
    cubes = [TabletopObject(n, (0.0, 0.0, 0.0), size=size, color=(1.0, 1.0, 1.0, 1.0)) for n in names]
    drawn = scatter(
        region, cubes, seed, table_height=table_height, min_separation=min_separation, room=-math.inf,
        max_tries=max_tries, accept=accept, max_yaw=max_yaw, noun="boxes",
    )  # fmt: skip
    return {n: Pose(position, yaw) for n, (position, yaw) in zip(names, drawn, strict=True)}


def scatter(
    region: Region,
    objects: Sequence[TabletopObject],
    seed: int,
    *,
    table_height: float = 0.0,
    avoid: Sequence[geometry.Footprint] = (),
    keep_out: Sequence[geometry.Footprint] = (),
    min_separation: float = 0.1,
    room: float = geometry.FINGER_ROOM,
    max_tries: int = 10_000,
    accept: Callable[[Vec3], bool] | None = None,
    max_yaw: float = 0.0,
    noun: str = "objects",
) -> list[tuple[Vec3, float]]:
    """Resting centres for ``objects`` (at their own yaw; ``max_yaw`` > 0 also draws a yaw in
    ``[-max_yaw, max_yaw]`` after each centre), drawn uniformly in ``region`` in their order
    with ``numpy.random.default_rng(seed)``, deterministic for a given seed.

    Each drawn object is ``min_separation`` (centre to centre, in the plane) and ``room`` (footprint to
    footprint, :func:`geometry.gap`) from every one drawn before it, ``room`` from every footprint of
    ``avoid`` (fixed objects, containers, targets), outside every footprint of ``keep_out`` (named
    regions), and passes ``accept``. Returns ``(centre, yaw)`` per object (yaw 0 unless drawn). With
    nothing to avoid and unturned 0.05 m cubes, the footprint room adds nothing to the 0.1 m spacing
    (two such cubes 0.1 m apart are 0.0207 m apart): the paper's layouts (:func:`random_layout`).

    Raises ValueError when the region is empty or the objects do not fit after ``max_tries`` draws.
    """
    (x0, y0), (x1, y1) = region.low, region.high
    if not all(math.isfinite(v) for v in (x0, y0, x1, y1)) or x1 < x0 or y1 < y0:
        raise ValueError(f"region {region.low}..{region.high} is empty or not finite")
    rng = np.random.default_rng(seed)
    drawn: list[geometry.Footprint] = []
    out: list[tuple[Vec3, float]] = []
    tries = 0
    for o in objects:
        z = table_height + o.height / 2
        while True:
            tries += 1
            if tries > max_tries:
                raise ValueError(
                    f"cannot fit {len(objects)} {noun} {min_separation} m apart in region "
                    f"{region.low}..{region.high} within reach"
                )
            x, y = float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1))
            yaw = float(rng.uniform(-max_yaw, max_yaw)) if max_yaw > 0 else 0.0
            if accept is not None and not accept((x, y, z)):
                continue
            here = geometry.footprint(o, (x, y))
            if (
                all(
                    math.dist((x, y), f.centre) >= min_separation and geometry.gap(here, f) >= room
                    for f in drawn
                )
                and all(geometry.gap(here, f) >= room for f in avoid)
                and all(geometry.gap(here, f) >= 0 for f in keep_out)
            ):
                drawn.append(here)
                out.append(((x, y, z), yaw))
                break
    return out
