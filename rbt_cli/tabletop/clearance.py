"""The arm clear of what stands on the table, without a physics engine: a sphere model of the Panda's
links fitted to the collision meshes of ``pybullet_data/franka_panda`` (:data:`BODY_SPHERES`, written
by ``python -m rbt_cli.tabletop.clearance MESH_DIR``), its clearance from the objects and walls on the
table (:func:`gaps`), and the arm's posture for coming straight down to a top-down grasp with every
link clear of them (:func:`clear_posture`).

A top-down grasp fixes the hand; the Panda's seventh joint leaves one freedom: the angle of joint 7
(the flange) turns the wrist round the hand's axis, and with it the forearm and the elbow. Coming down
beside a tall object (a tower), the forearm of the usual posture sweeps over whatever stands between
the hand and the base; another angle of joint 7 brings it down clear. The skills of every engine ask
:func:`clear_posture`, and their arm holds joint 7 at its answer (:func:`track`).

Frames as :mod:`rbt_cli.tabletop.kinematics`'s: the robot's base at the origin of the arguments that say
so, world coordinates (metres) elsewhere.
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from rbt_cli.tabletop import geometry, kinematics, reach

Array = NDArray[np.float64]

#: Spheres ``(frame, centre in that frame, radius)`` covering each moving link's collision mesh: frame
#: 0-6 ``panda_link1``-``panda_link7``, 7 ``panda_hand``, as :func:`rbt_cli.tabletop.kinematics.links`
#: numbers them; 3 cm slices along each mesh's longest side, each the smallest sphere about the slice's
#: middle holding its surface (:func:`fit`).
BODY_SPHERES: tuple[tuple[int, tuple[float, float, float], float], ...] = (
    (0, (0.0, 0.0, -0.178), 0.059),  # link1
    (0, (0.0, -0.006, -0.151), 0.064),  # link1
    (0, (0.0, -0.012, -0.123), 0.07),  # link1
    (0, (0.0, -0.022, -0.096), 0.071),  # link1
    (0, (0.0, -0.033, -0.069), 0.077),  # link1
    (0, (0.0, -0.043, -0.041), 0.08),  # link1
    (0, (0.0, -0.056, -0.014), 0.086),  # link1
    (0, (0.0, -0.06, 0.014), 0.084),  # link1
    (0, (0.0, -0.061, 0.041), 0.079),  # link1
    (1, (0.0, -0.18, 0.0), 0.059),  # link2
    (1, (0.0, -0.152, 0.006), 0.064),  # link2
    (1, (0.0, -0.125, 0.012), 0.07),  # link2
    (1, (0.0, -0.097, 0.023), 0.072),  # link2
    (1, (0.0, -0.069, 0.033), 0.077),  # link2
    (1, (0.0, -0.042, 0.044), 0.081),  # link2
    (1, (0.0, -0.014, 0.056), 0.085),  # link2
    (1, (0.0, 0.014, 0.06), 0.084),  # link2
    (1, (0.0, 0.041, 0.061), 0.08),  # link2
    (2, (-0.041, -0.001, -0.074), 0.069),  # link3
    (2, (-0.013, 0.005, -0.062), 0.087),  # link3
    (2, (0.014, 0.015, -0.05), 0.102),  # link3
    (2, (0.041, 0.029, -0.037), 0.115),  # link3
    (2, (0.069, 0.038, -0.026), 0.107),  # link3
    (2, (0.096, 0.044, -0.011), 0.093),  # link3
    (2, (0.124, 0.048, 0.001), 0.073),  # link3
    (3, (-0.124, 0.075, 0.0), 0.071),  # link4
    (3, (-0.096, 0.063, 0.005), 0.088),  # link4
    (3, (-0.069, 0.051, 0.015), 0.103),  # link4
    (3, (-0.041, 0.038, 0.028), 0.117),  # link4
    (3, (-0.014, 0.027, 0.038), 0.107),  # link4
    (3, (0.014, 0.012, 0.044), 0.092),  # link4
    (3, (0.041, 0.0, 0.048), 0.073),  # link4
    (4, (0.0, 0.005, -0.25), 0.064),  # link5
    (4, (0.0, 0.013, -0.221), 0.071),  # link5
    (4, (0.0, 0.025, -0.193), 0.071),  # link5
    (4, (0.0, 0.028, -0.164), 0.073),  # link5
    (4, (0.0, 0.037, -0.135), 0.074),  # link5
    (4, (0.0, 0.046, -0.106), 0.074),  # link5
    (4, (0.0, 0.049, -0.077), 0.073),  # link5
    (4, (0.0, 0.058, -0.049), 0.076),  # link5
    (4, (0.0, 0.067, -0.02), 0.079),  # link5
    (4, (0.0, 0.067, 0.009), 0.072),  # link5
    (4, (0.0, 0.071, 0.038), 0.072),  # link5
    (5, (-0.035, 0.0, 0.018), 0.057),  # link6
    (5, (-0.009, 0.001, 0.02), 0.063),  # link6
    (5, (0.016, 0.007, 0.021), 0.067),  # link6
    (5, (0.042, 0.014, 0.013), 0.08),  # link6
    (5, (0.068, 0.015, 0.003), 0.083),  # link6
    (5, (0.094, 0.014, 0.0), 0.081),  # link6
    (5, (0.119, 0.012, 0.0), 0.076),  # link6
    (6, (-0.032, -0.002, 0.079), 0.052),  # link7
    (6, (-0.006, 0.007, 0.079), 0.06),  # link7
    (6, (0.019, 0.015, 0.079), 0.067),  # link7
    (6, (0.044, 0.025, 0.079), 0.065),  # link7
    (6, (0.069, 0.036, 0.082), 0.039),  # link7
    (7, (0.0, -0.089, 0.02), 0.049),  # hand
    (7, (0.0, -0.06, 0.02), 0.05),  # hand
    (7, (0.0, -0.031, 0.02), 0.05),  # hand
    (7, (0.0, -0.002, 0.023), 0.048),  # hand
    (7, (0.0, 0.027, 0.025), 0.047),  # hand
    (7, (0.0, 0.057, 0.028), 0.048),  # hand
    (7, (0.0, 0.086, 0.029), 0.047),  # hand
)
#: The frames whose spheres count for the arm's clearance: ``panda_link2``-``panda_link7`` (the hand's
#: own, which no posture moves, is the placement planner's: :func:`rbt_cli.tabletop.places.hand_floor`).
ARM_FRAMES = (1, 2, 3, 4, 5, 6)
#: m the arm keeps from what stands on the table, where a posture allows.
MARGIN = 0.01
#: Turns (rad) of joint 7 from the usual posture's that :func:`clear_posture` tries, nearest first.
TURNS = tuple(sorted((math.radians(d) for d in range(-120, 121, 10)), key=abs))
#: rad joint 7's turn may change from one height of the descent to the next (:data:`STEPS`), where
#: no one turn keeps the arm clear all the way down.
TURN_STEP = math.radians(30)
#: Heights (m) above the grasp point, up to the way's top, at which the descent is checked.
STEPS = (0.0, 0.03, 0.06, 0.1, 0.15, 0.2)
#: A posture holds when the inverse kinematics puts the grasp point this close (m, rad) to the goal,
#: and no joint closer than this (rad) to its limit.
POSITION_TOLERANCE = 0.002
ORIENTATION_TOLERANCE = 0.01
JOINT_MARGIN = 0.05
#: rad any joint of a posture may differ from the usual one's: the arm turned round the hand, not
#: folded another way (which the way there would not keep).
MAX_SWING = 2.0
#: Damped-least-squares steps per tick when tracking a waypoint toward a posture (:func:`track`), and
#: how much of the way to the posture each tick's seed moves.
TRACK_ITERATIONS = 4
PULL = 0.3


@dataclass(frozen=True)
class Solid:
    """Something standing on the table: its footprint, from ``bottom`` up to ``top`` (world metres)."""

    footprint: geometry.Footprint
    bottom: float
    top: float


@dataclass(frozen=True)
class Posture:
    """The arm's posture for a descent: its joints (rad) at the grasp, the arm's least clearance (m)
    from the solids on the way down (negative: a link would meet one), and the joints at heights
    (world m) on the way, lowest first."""

    joints: tuple[float, ...]
    gap: float
    way: tuple[tuple[float, tuple[float, ...]], ...] = ()

    def at(self, z: float) -> tuple[float, ...]:
        """The joints for the grasp point at height ``z``: between the two nearest of the way's."""
        if not self.way or z <= self.way[0][0]:
            return self.joints
        for (z0, q0), (z1, q1) in itertools.pairwise(self.way):
            if z <= z1:
                f = (z - z0) / (z1 - z0)
                return tuple(a + f * (b - a) for a, b in zip(q0, q1, strict=True))
        return self.way[-1][1]


_FRAMES = np.array([f for f, _, _ in BODY_SPHERES])
_CENTRES = np.array([c for _, c, _ in BODY_SPHERES])
_RADII = np.array([r for _, _, r in BODY_SPHERES])
_ARM = np.isin(_FRAMES, ARM_FRAMES)


def spheres(q: Array, frames: Sequence[int] = ARM_FRAMES) -> tuple[Array, Array]:
    """``(centres (n, k, 3), radii (k,))`` of the spheres of ``frames`` for joint vectors ``(n, 7)``, the
    base at the origin."""
    t = kinematics.links(q)
    mask = np.isin(_FRAMES, frames)
    chosen = t[:, _FRAMES[mask]]
    centres = np.einsum("nkij,kj->nki", chosen[:, :, :3, :3], _CENTRES[mask]) + chosen[:, :, :3, 3]
    return centres, _RADII[mask]


def _distance(points: Array, solid: Solid) -> Array:
    """Distances ``(...)`` from ``points`` ``(..., 3)`` (world) to ``solid`` (0 inside)."""
    f = solid.footprint
    dx, dy = points[..., 0] - f.centre[0], points[..., 1] - f.centre[1]
    if f.radius > 0:
        flat = np.maximum(np.hypot(dx, dy) - f.radius, 0.0)
    else:
        c, s = math.cos(f.yaw), math.sin(f.yaw)
        u, v = c * dx + s * dy, -s * dx + c * dy
        flat = np.hypot(np.maximum(np.abs(u) - f.half[0], 0.0), np.maximum(np.abs(v) - f.half[1], 0.0))
    z = points[..., 2]
    up = np.maximum(np.maximum(solid.bottom - z, z - solid.top), 0.0)
    return np.asarray(np.hypot(flat, up), dtype=float)


def gaps(q: Array, solids: Sequence[Solid], base: Sequence[float] | Array = (0.0, 0.0, 0.0)) -> Array:
    """The arm's least clearance (m, negative: a sphere reaches into a solid) from ``solids`` per joint
    vector ``(n, 7)`` of the robot standing at ``base``; ``inf`` when there are none."""
    centres, radii = spheres(q)
    centres = centres + np.asarray(base, dtype=float)
    out = np.full(q.shape[0], np.inf)
    for solid in solids:
        out = np.minimum(out, (_distance(centres, solid) - radii).min(axis=1))
    return out


def _holds(q: Array, position: Array, orientation: Array) -> NDArray[np.bool_]:
    lo, hi = np.array(kinematics.LOWER) + JOINT_MARGIN, np.array(kinematics.UPPER) - JOINT_MARGIN
    return np.asarray(
        (position <= POSITION_TOLERANCE)
        & (orientation <= ORIENTATION_TOLERANCE)
        & np.all((q >= lo) & (q <= hi), axis=1)
    )


def clear_posture(
    point: Sequence[float],
    yaw: float,
    joints: Sequence[float],
    solids: Sequence[Solid],
    base: Sequence[float] = (0.0, 0.0, 0.0),
    top: float | None = None,
) -> Posture | None:
    """The posture for coming straight down to a top-down grasp at ``point`` (world) at ``yaw`` from
    ``top`` (its height; the point's when None), from the arm's ``joints`` now: None when the usual
    posture (the reach model's pose at the grasp, :func:`rbt_cli.tabletop.reach.search`, which the arm
    is drawn to without a posture; the IK from ``joints`` where the model has none) keeps every link
    :data:`MARGIN` clear of
    ``solids`` all the way down; else the turn of joint 7 (:data:`TURNS`, nearest first) that does, or,
    when none does, the way down that keeps the arm clearest, its turn changing on the way
    (:func:`_clearest_way`), if it is clearer than the usual one."""
    if not solids:
        return None
    b = np.asarray(base, dtype=float)
    x, y, z = (float(v) - float(o) for v, o in zip(point, b, strict=True))
    rise = (top if top is not None else point[2]) - point[2]
    heights = [h for h in STEPS if h <= rise] + ([rise] if rise > STEPS[-1] else [])
    goals = np.array([(x, y, z + h) for h in heights])
    yaws = np.full(len(heights), yaw)
    # the arm's usual posture: the reach model's pose at the grasp, which the arm is drawn to on its way
    # there (rbt_cli.sim.panda.PandaArm), else as the inverse kinematics has it from ``joints``
    code, model = reach.search(goals[:1], yaws[:1])
    start = model[0] if code[0] == 0 else np.asarray(joints, dtype=float)
    seed = np.repeat(start[None], len(heights), axis=0)
    usual, position, orientation = kinematics.solve(goals, yaws, seed)
    if not _holds(usual[:1], position[:1], orientation[:1])[0]:
        return None  # the reach model's business, not this one's
    before = float(gaps(usual, solids, b).min())
    if before >= MARGIN:
        return None
    # every turn at every height, from the usual posture at the grasp with joint 7 turned
    seeds = np.repeat(usual[:1], len(TURNS) * len(heights), axis=0)
    seeds[:, 6] += np.repeat(np.array(TURNS), len(heights))
    q, position, orientation = kinematics.solve(
        np.tile(goals, (len(TURNS), 1)), np.tile(yaws, len(TURNS)), seeds, iterations=60, pinned=(6,)
    )
    near = np.abs(q - usual[:1]).max(axis=1) <= MAX_SWING
    ok = (_holds(q, position, orientation) & near).reshape(len(TURNS), len(heights))
    clear = np.where(ok, gaps(q, solids, b).reshape(len(TURNS), len(heights)), -np.inf)
    whole = [i for i in range(len(TURNS)) if ok[i].all()]
    enough = [i for i in whole if clear[i].min() >= MARGIN]
    if enough:  # one turn all the way down: the nearest
        path = [enough[0]] * len(heights)
    else:  # the turn may change on the way down (the clearest way, TURN_STEP at a time)
        way_down = _clearest_way(clear)
        if way_down is None:
            return None
        path = way_down
    gap = float(min(clear[i, h] for h, i in enumerate(path)))
    if gap <= before:
        return None
    rows = [q[i * len(heights) + h] for h, i in enumerate(path)]
    way = tuple(
        (float(point[2]) + h, tuple(float(v) for v in row)) for h, row in zip(heights, rows, strict=True)
    )
    return Posture(way[0][1], gap, way)


def _clearest_way(clear: Array) -> list[int] | None:
    """The turns (indices of :data:`TURNS`), one per height of ``clear`` ``(turns, heights)`` (the
    arm's clearance at each, ``-inf`` where the turn does not hold), whose least clearance is the
    greatest, going from one height to the next by at most :data:`TURN_STEP`; None when every way
    meets a turn that does not hold."""
    turns = np.array(TURNS)
    step = np.abs(turns[:, None] - turns[None, :]) <= TURN_STEP + 1e-9  # [from, to]
    best = clear[:, 0].copy()  # the way's least clearance, ending at each turn
    came: list[NDArray[np.intp]] = []
    for h in range(1, clear.shape[1]):
        options = np.where(step, best[:, None], -np.inf)
        came.append(np.argmax(options, axis=0))
        best = np.minimum(options.max(axis=0), clear[:, h])
    if not np.isfinite(best.max()):
        return None
    # the clearest, and among as clear ones the nearest the usual turn at the top
    end = int(np.flatnonzero(best >= best.max() - 1e-9)[0])
    path = [end]
    for back in reversed(came):
        path.append(int(back[path[-1]]))
    return path[::-1]


def track(
    point: Sequence[float],
    yaw: float,
    joints: Sequence[float],
    posture: Sequence[float],
    base: Sequence[float],
) -> list[float]:
    """Joint targets for a top-down grasp at ``point`` (world) and ``yaw``, drawn toward ``posture``:
    the last targets ``joints`` moved :data:`PULL` of the way to it, then :data:`TRACK_ITERATIONS`
    steps of the inverse kinematics (which take the hand back to the point and leave the arm's turn
    round it: over the ticks the arm comes to the posture's)."""
    last = np.array(joints, dtype=float)
    seed = last + PULL * (np.array(posture, dtype=float) - last)
    goal = np.array([[float(v) - float(o) for v, o in zip(point, base, strict=True)]])
    q, _, _ = kinematics.solve(goal, np.array([yaw]), seed[None], iterations=TRACK_ITERATIONS)
    return [float(v) for v in q[0]]


def fit(
    vertices: Array, faces: Sequence[Sequence[int]], slice_m: float = 0.03
) -> list[tuple[tuple[float, float, float], float]]:
    """Spheres covering a mesh: its surface sampled (the vertices and points spread over every face),
    cut into slices ``slice_m`` thick along its longest side, each slice's sphere centred on the middle
    of its extent, holding every sample of the slice (rounded up to the millimetre)."""
    samples = [vertices]
    k = 6
    for face in faces:
        for j in range(1, len(face) - 1):
            a, b, c = vertices[face[0]], vertices[face[j]], vertices[face[j + 1]]
            w = np.array([(u / k, v / k) for u in range(k + 1) for v in range(k + 1 - u)])
            samples.append(a + np.outer(w[:, 0], b - a) + np.outer(w[:, 1], c - a))
    s = np.concatenate(samples)
    lo, hi = s.min(axis=0), s.max(axis=0)
    axis = int(np.argmax(hi - lo))
    edges = np.linspace(lo[axis], hi[axis], max(1, math.ceil((hi[axis] - lo[axis]) / slice_m)) + 1)
    out = []
    for a, b in itertools.pairwise(edges):
        part = s[(s[:, axis] >= a) & (s[:, axis] <= b)]
        centre = (part.min(axis=0) + part.max(axis=0)) / 2
        centre[axis] = (a + b) / 2
        radius = math.ceil(float(np.linalg.norm(part - centre, axis=1).max()) * 1000 + 1) / 1000
        x, y, z = (round(float(v), 3) + 0.0 for v in centre)  # + 0.0: no -0.0
        out.append(((x, y, z), radius))

    return out


def _read_obj(path: Path) -> tuple[Array, list[list[int]]]:
    vertices, faces = [], []
    for line in path.read_text().splitlines():
        t = line.split()
        if t and t[0] == "v":
            vertices.append([float(v) for v in t[1:4]])
        elif t and t[0] == "f":
            faces.append([int(v.split("/")[0]) - 1 for v in t[1:]])
    return np.array(vertices), faces


#: The collision mesh of each frame of :data:`BODY_SPHERES`, in ``franka_panda/meshes/collision``.
MESHES = ("link1", "link2", "link3", "link4", "link5", "link6", "link7", "hand")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m rbt_cli.tabletop.clearance", description=__doc__)
    parser.add_argument("meshes", type=Path, help="franka_panda/meshes/collision of pybullet_data")
    args = parser.parse_args(argv)
    for frame, name in enumerate(MESHES):
        for centre, radius in fit(*_read_obj(args.meshes / f"{name}.obj")):
            print(f"    ({frame}, {centre}, {radius}),  # {name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
