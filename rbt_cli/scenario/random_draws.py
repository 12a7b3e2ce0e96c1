"""Seeded draws for a scenario's disturbances: ``{"uniform": [low, high]}`` sim seconds for ``at`` and
``delay``, and ``"random"`` points on the table for ``to``.

The disturbances draw from streams of their own, independent of the layout's
(``numpy.random.default_rng(seed)``, :mod:`rbt_cli.tabletop.layout`): disturbance ``i`` draws from
``SeedSequence(seed, spawn_key=(1, i))``, which is ``SeedSequence(seed).spawn(2)[1].spawn(i + 1)[i]``
(numpy's way of spawning independent streams). So adding, removing or changing a disturbance changes
neither the layout nor the draws of any other disturbance. Within a disturbance the draws are made in a
fixed order: ``at``, then ``delay``, then ``to``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from rbt_cli.worlds.base import Region, Vec3

#: The child of the seed's SeedSequence that the disturbances draw from (the layout draws from the seed).
DISTURBANCES = 1
#: How close (m, centre to centre, in the plane) a random ``to`` may come to an object's initial position
#: or to a target.
MIN_SEPARATION = 0.1
#: Points drawn for one random ``to`` before giving up.
MAX_TRIES = 10_000


def disturbance_rng(seed: int, i: int) -> np.random.Generator:
    """The stream disturbance ``i`` draws from. Raises ValueError for a negative seed."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(DISTURBANCES, i)))


def region_of(world: Mapping[str, Any]) -> Region | None:
    """The ``region`` of a schema-valid ``world`` object, if it has one."""
    r = world.get("region")
    if r is None:
        return None
    return Region((float(r["low"][0]), float(r["low"][1])), (float(r["high"][0]), float(r["high"][1])))


def is_uniform(spec: Any) -> bool:
    return isinstance(spec, Mapping) and "uniform" in spec


def uniform_problem(spec: Mapping[str, Any]) -> str | None:
    """What is wrong with a schema-valid ``{"uniform": [low, high]}`` of sim seconds, if anything."""
    low, high = (float(v) for v in spec["uniform"])
    if not (math.isfinite(low) and math.isfinite(high)):
        return f"uniform bounds must be finite numbers, got [{low:g}, {high:g}]"
    if low < 0:
        return f"uniform low must be >= 0 s, got {low:g}"
    if low > high:
        return f"uniform low ({low:g}) must not exceed high ({high:g})"
    return None


def draw_seconds(rng: np.random.Generator, spec: Mapping[str, Any]) -> float:
    """A time drawn uniformly from a valid ``{"uniform": [low, high]}`` (``low`` when they are equal)."""
    low, high = (float(v) for v in spec["uniform"])
    return low if low == high else float(rng.uniform(low, high))


def draw_point(
    rng: np.random.Generator,
    region: Region,
    z: float,
    avoid: Sequence[tuple[float, float]],
    accept: Callable[[Vec3], bool] | None = None,
    *,
    min_separation: float = MIN_SEPARATION,
    max_tries: int = MAX_TRIES,
) -> Vec3:
    """A point ``(x, y, z)`` drawn uniformly in ``region``, at least ``min_separation`` (in the plane)
    from every point of ``avoid`` and passing ``accept``. Raises ValueError when the region is empty or
    no point is found in ``max_tries`` draws."""
    (x0, y0), (x1, y1) = region.low, region.high
    if not all(math.isfinite(v) for v in (x0, y0, x1, y1)) or x1 < x0 or y1 < y0:
        raise ValueError(f"world.region {list(region.low)}..{list(region.high)} is empty or not finite")
    for _ in range(max_tries):
        x, y = float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1))
        if all(math.dist((x, y), p) >= min_separation for p in avoid) and (
            accept is None or accept((x, y, z))
        ):
            return (x, y, z)
    where = " that the world accepts (e.g. within the arm's reach)" if accept is not None else ""
    raise ValueError(
        f"no point of world.region {list(region.low)}..{list(region.high)}{where} is {min_separation:g} m "
        f"from every object's initial position and every target (after {max_tries} tries)"
    )
