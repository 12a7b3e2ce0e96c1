"""A scenario's ``world`` -> :class:`~rbt_cli.worlds.base.WorldConfig`: objects (their shapes, and
positions drawn from the seed where ``"random"``), containers, regions, rates and tolerances, and the
settings of the chosen world kind; then the checks every kind shares (finite numbers, one use of each
name, objects that overlap, lie inside the table or a wall, or float; targets likewise, and shared)
and the kind's own (e.g. reach)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

from rbt_cli.errors import Problem
from rbt_cli.worlds import geometry
from rbt_cli.worlds.base import (
    GRIPPER_START,
    WALL,
    ContainerConfig,
    ObjectConfig,
    Region,
    Vec3,
    WorldConfig,
    WorldKind,
)
from rbt_cli.worlds.layout import random_layout, scatter
from rbt_cli.worlds.tabletop import COLORS, HEIGHT_TOLERANCE

#: The narrowest horizontal side an object may have at most (m): wider ones cannot be pushed stably.
MAX_WIDTH = 0.15
#: Slack (m) for the geometric checks: touching is not overlapping, floats are floats.
EPS = 1e-6

Rgba = tuple[float, float, float, float]


def _vec3(v: Any) -> Vec3:
    return (float(v[0]), float(v[1]), float(v[2]))


def _rgba(v: Any) -> Rgba:
    return (float(v[0]), float(v[1]), float(v[2]), float(v[3]) if len(v) > 3 else 1.0)


def _color(v: Any, default: str) -> Rgba:
    v = default if v is None else v
    return COLORS[v] if isinstance(v, str) else _rgba(v)


def fmt(p: tuple[float, ...]) -> str:
    return "[" + ", ".join(f"{v:.3f}" for v in p) + "]"


def draw_positions(
    region: Region,
    names: Sequence[str],
    seed: int,
    *,
    table_height: float = 0.0,
    accept: Callable[[Vec3], bool] | None = None,
) -> list[Vec3]:
    """Centres of the paper's 0.05 m cubes for ``"position": "random"``, drawn from ``seed``: 10 cm
    apart, resting on the table, each passing ``accept`` (the world kind's, e.g. the Panda's reach).
    The draws :func:`parse_world` makes for such cubes when nothing else is in the scene."""
    poses = random_layout(region, names, seed, table_height=table_height, accept=accept)
    return [poses[n].position for n in names]


def within(f: geometry.Footprint, area: Region) -> bool:
    """Whether footprint ``f`` lies wholly inside ``area``."""
    if f.radius > 0:
        return geometry.inside(area, f.centre, f.radius - EPS)
    return all(geometry.inside(area, p, -EPS) for p in f.corners())


def region_rect(r: Region) -> geometry.Footprint:
    c = geometry.centre_of(r)
    return geometry.Footprint(c, ((r.high[0] - r.low[0]) / 2, (r.high[1] - r.low[1]) / 2))


def floor_under(
    o: ObjectConfig, xy: Sequence[float], yaw: float, containers: Sequence[ContainerConfig]
) -> ContainerConfig | None:
    """The container whose inner floor holds ``o``'s footprint at ``xy``, if any."""
    f = geometry.footprint(o, xy, yaw)
    return next((c for c in containers if within(f, geometry.container_inner(c))), None)


class _World:
    """Parses one schema-valid ``world`` object; ``errors`` collects every problem, located."""

    def __init__(self, shown: str, w: dict[str, Any]) -> None:
        self.shown, self.w = shown, w
        self.errors: list[Problem] = []
        self.table = float(w.get("table_height", 0.0))

    def err(self, node: str, where: str, message: str) -> None:
        self.errors.append(Problem(self.shown, node, where, message))

    def containers(self) -> list[ContainerConfig]:
        out = []
        for c in self.w.get("containers", []):
            position = (float(c["position"][0]), float(c["position"][1]))
            out.append(ContainerConfig(c["name"], position, _vec3(c["size"]), _color(c.get("color"), "gray")))
        return out

    def regions(self) -> dict[str, Region]:
        return {
            n: Region((float(r["low"][0]), float(r["low"][1])), (float(r["high"][0]), float(r["high"][1])))
            for n, r in self.w.get("regions", {}).items()
        }

    def names(self) -> None:
        """Names are unique across objects, containers and regions."""
        seen: dict[str, str] = {}
        places = [(o["name"], f"world.objects[{i}]", "name") for i, o in enumerate(self.w.get("objects", []))]
        places += [
            (c["name"], f"world.containers[{i}]", "name") for i, c in enumerate(self.w.get("containers", []))
        ]
        places += [(n, f"world.regions.{n}", "") for n in self.w.get("regions", {})]
        for name, where, field_name in places:
            if name in seen:
                path = f"{where}.{field_name}" if field_name else where
                self.err(name, path, f"the name '{name}' is already used by {seen[name]}")
            seen.setdefault(name, where)

    def shape(self, i: int, o: dict[str, Any]) -> tuple[str, float, Vec3 | None]:
        """``(shape, size, extent)`` of object ``i``: a plain cube keeps ``extent`` None (the paper's)."""
        name, where = o["name"], f"world.objects[{i}]"
        shape = o.get("shape", "box")
        if shape == "cylinder":
            if "size" in o:
                self.err(name, f"{where}.size", "a cylinder has no size (give radius and height)")
            r, h = float(o.get("radius", 0.025)), float(o.get("height", 0.07))
            return shape, h, (2 * r, 2 * r, h)
        for field_name in ("radius", "height"):
            if field_name in o:
                self.err(
                    name,
                    f"{where}.{field_name}",
                    f"a box has no {field_name} (give size: an edge or [sx, sy, sz])",
                )
        size = o.get("size", 0.05)
        if not isinstance(size, list):
            return shape, float(size), None
        sx, sy, sz = _vec3(size)
        if min(sx, sy) > MAX_WIDTH:
            message = (
                f"is {min(sx, sy):.3f} m at its narrowest: at most {MAX_WIDTH} m (wider cannot be pushed)"
            )
            self.err(name, f"{where}.size", message)
        if sx == sy == sz:
            return shape, sx, None
        return shape, sz, (sx, sy, sz)

    def rest(self, o: ObjectConfig, xy: Sequence[float], containers: Sequence[ContainerConfig]) -> Vec3:
        """Where ``[x, y]`` puts ``o``: resting on the table, or on the floor of a container that holds it."""
        floor = self.table + (WALL if floor_under(o, xy, o.yaw, containers) is not None else 0.0)
        return (float(xy[0]), float(xy[1]), floor + o.height / 2)


def parse_world(
    shown: str, w: dict[str, Any], kind: WorldKind, seed_override: int | None
) -> tuple[WorldConfig, list[Problem]]:
    """The world configuration of a schema-valid ``world`` object, and every problem found."""
    p = _World(shown, w)
    seed = seed_override if seed_override is not None else int(w.get("seed", 0))
    base = _vec3(w.get("robot", {}).get("base", [0.0, 0.0, 0.0]))
    table_h = p.table
    containers, regions = p.containers(), p.regions()
    p.names()
    raw = w.get("objects", [])
    objects: list[ObjectConfig] = []
    for i, o in enumerate(raw):
        shape, size, extent = p.shape(i, o)
        obj = ObjectConfig(
            o["name"], _color(o.get("color"), "white"), (0.0, 0.0, 0.0), None, float(o.get("yaw", 0.0)), size,
            shape, extent, float(o.get("mass", 0.1)), bool(o.get("present", True)),
        )  # fmt: skip
        pos, target = o["position"], o.get("target")
        position = (0.0, 0.0, table_h + obj.height / 2) if pos == "random" else (
            p.rest(obj, pos, containers) if len(pos) == 2 else _vec3(pos)
        )  # fmt: skip
        goal = (
            None
            if target is None
            else (p.rest(obj, target, containers) if len(target) == 2 else _vec3(target))
        )
        objects.append(_replace(obj, position, goal))
    randoms = [i for i, o in enumerate(raw) if o["position"] == "random"]
    drawn: list[tuple[Vec3, float]] = []
    if randoms:
        region = w.get("region")
        if region is None:
            p.err("", "world.region", 'objects with "position": "random" need a world.region')
        else:
            reg = Region((region["low"][0], region["low"][1]), (region["high"][0], region["high"][1]))
            fixed = [o for i, o in enumerate(objects) if i not in randoms]
            avoid = [geometry.footprint(o) for o in fixed]
            avoid += [geometry.container_rect(c) for c in containers]
            avoid += [geometry.footprint(o, o.target) for o in objects if o.target is not None]
            where = WorldConfig(objects=(), robot_base=base, table_height=table_h)
            accept = kind.accept
            try:
                drawn = scatter(
                    reg, [objects[i] for i in randoms], seed, table_height=table_h, avoid=avoid,
                    keep_out=[region_rect(r) for r in regions.values()],
                    accept=(lambda q: accept(where, q)) if accept is not None else None,
                )  # fmt: skip
            except ValueError as e:
                p.err("", "world.region", f"cannot place {len(randoms)} objects in the region: {e}")
            for i, (centre, _) in zip(randoms, drawn, strict=False):
                objects[i] = _replace(objects[i], centre, objects[i].target)
    cfg = WorldConfig(
        objects=tuple(objects),
        robot_base=base,
        gripper_start=_vec3(
            w.get("gripper_start", [GRIPPER_START[0], GRIPPER_START[1], table_h + GRIPPER_START[2]])
        ),
        tick_hz=float(w.get("tick_hz", 30.0)),
        seed=seed,
        table_height=table_h,
        place_tolerance=float(w.get("place_tolerance", 0.02)),
        settings={k: w[k] for k in kind.settings if k in w},
        containers=tuple(containers),
        regions=regions,
    )
    errors = p.errors
    if randoms and not drawn:  # no layout: the objects' stand-in poses would only add follow-on errors
        return cfg, errors
    errors.extend(check_world(shown, cfg, resting=kind.tabletop))
    for problem in kind.check(cfg):  # the kind's own checks, located under "world"
        errors.append(
            Problem(
                problem.file or shown,
                problem.node,
                f"world.{problem.path}" if problem.path else "world",
                problem.message,
            )
        )
    return cfg, errors


def _replace(o: ObjectConfig, position: Vec3, target: Vec3 | None) -> ObjectConfig:
    return ObjectConfig(
        o.name, o.color, position, target, o.yaw, o.size, o.shape, o.extent, o.mass, o.present
    )


# -- the checks every kind shares ------------------------------------------------------------------------


def _finite(p: Sequence[float]) -> bool:
    return all(math.isfinite(v) for v in p)


def _overlap(a: ObjectConfig, pa: Vec3, b: ObjectConfig, pb: Vec3) -> bool:
    """Whether ``a`` at ``pa`` and ``b`` at ``pb`` (upright, at their yaws) share some volume."""
    if abs(pa[2] - pb[2]) >= (a.height + b.height) / 2 - EPS:
        return False
    if math.dist(pa[:2], pb[:2]) >= a.radius + b.radius:  # their bounding circles apart: cheap
        return False
    return geometry.gap(geometry.footprint(a, pa), geometry.footprint(b, pb)) < -EPS


def resting_problem(
    cfg: WorldConfig, o: ObjectConfig, p: Vec3, stands: Sequence[tuple[ObjectConfig, Vec3]]
) -> str | None:
    """What is wrong with ``o`` at ``p`` at rest, if anything: inside the table, a container's wall or
    floor, or resting on nothing (not the table, a container floor, or the top of one of ``stands``)."""
    table, half = cfg.table_height, o.height / 2
    bottom = p[2] - half
    f = geometry.footprint(o, p)
    floors = []
    for c in cfg.containers:
        if bottom >= table + c.size[2] - EPS or geometry.gap(f, geometry.container_rect(c)) >= -EPS:
            continue  # above its walls, or beside it
        if not within(f, geometry.container_inner(c)):
            return f"is inside the wall of container '{c.name}'"
        if bottom < table + WALL - EPS:
            return (
                f"is inside the floor of container '{c.name}': z must be at least {table + WALL + half:.3f}"
            )
        floors.append(table + WALL)
    if bottom < table - EPS:
        return f"is inside the table: z must be at least {table + half:.3f} (table_height + half its height)"
    tolerance = HEIGHT_TOLERANCE + EPS
    if any(abs(bottom - s) <= tolerance for s in floors or [table]):
        return None
    for b, q in stands:
        if abs(bottom - q[2] - b.height / 2) <= tolerance and geometry.over_top(b, q, b.yaw, (p[0], p[1])):
            return None
    return f"is airborne: at z {p[2]:.3f} it rests on nothing (on the table z is {table + half:.3f})"


class _Near:
    """Objects at points, found by the neighbourhood of a point (a grid of the widest one's size), so
    that checking many objects against each other is not quadratic."""

    def __init__(self, items: Sequence[tuple[int, ObjectConfig, Vec3]]) -> None:
        self.items = list(items)
        self.cell = max([2 * o.radius for _, o, _ in self.items] + [0.05])
        self.grid: dict[tuple[int, int], list[tuple[int, ObjectConfig, Vec3]]] = {}
        for item in self.items:
            self.grid.setdefault(self._key(item[2]), []).append(item)

    def _key(self, p: Sequence[float]) -> tuple[int, int]:
        return (math.floor(p[0] / self.cell), math.floor(p[1] / self.cell))

    def around(self, p: Sequence[float]) -> list[tuple[int, ObjectConfig, Vec3]]:
        """Every item whose bounding circle may meet that of an object at ``p`` (sorted by index)."""
        kx, ky = self._key(p)
        found = [it for dx in (-1, 0, 1) for dy in (-1, 0, 1) for it in self.grid.get((kx + dx, ky + dy), ())]
        return sorted(found, key=lambda it: it[0])


def check_world(shown: str, cfg: WorldConfig, *, resting: bool = True) -> list[Problem]:
    """What every kind of world needs: finite numbers; objects that neither overlap each other nor lie
    inside the table or a container, and rest on something; targets likewise, one spot per object;
    containers apart; regions with ``low`` below ``high``. An object not present (until a spawn) is
    not checked against the other objects' initial positions. ``resting`` False (a world kind that is
    not a tabletop, e.g. a plugin's rail): no check that objects rest on the table or on each other."""
    errors: list[Problem] = []

    def err(node: str, where: str, message: str) -> None:
        errors.append(Problem(shown, node, where, message))

    objs = cfg.objects
    ok_pos = [_finite(o.position) for o in objs]
    ok_target = [o.target is not None and _finite(o.target) for o in objs]
    for i, o in enumerate(objs):
        for field_name, v, ok in (("position", o.position, ok_pos[i]), ("target", o.target, ok_target[i])):
            if v is not None and not ok:
                err(o.name, f"world.objects[{i}].{field_name}", "is not a finite [x, y, z]")
    for k, c in enumerate(cfg.containers):
        if not _finite(c.position):
            err(c.name, f"world.containers[{k}].position", "is not a finite [x, y]")
            continue
        for d in cfg.containers[:k]:
            if (
                _finite(d.position)
                and geometry.gap(geometry.container_rect(c), geometry.container_rect(d)) < -EPS
            ):
                err(
                    c.name,
                    f"world.containers[{k}].position",
                    f"overlaps container '{d.name}' at {fmt(d.position)}",
                )
    for n, r in cfg.regions.items():
        if not (_finite(r.low) and _finite(r.high)):
            err(n, f"world.regions.{n}", "low and high must be finite [x, y]")
        elif not (r.low[0] < r.high[0] and r.low[1] < r.high[1]):
            err(n, f"world.regions.{n}", f"low {fmt(r.low)} must be below high {fmt(r.high)} in x and y")
    present = _Near([(i, o, o.position) for i, o in enumerate(objs) if ok_pos[i] and o.present])
    targets = _Near([(i, o, o.target) for i, o in enumerate(objs) if ok_target[i] and o.target is not None])
    for i, o in enumerate(objs):
        where = f"world.objects[{i}]"
        if ok_pos[i]:
            near = present.around(o.position)
            message = resting_problem(cfg, o, o.position, [(b, at) for j, b, at in near if j != i])
            if message is not None and resting:
                err(o.name, f"{where}.position", message)
            for j, q, at in near if o.present else ():
                if j < i and _overlap(o, o.position, q, at):
                    err(o.name, f"{where}.position", f"overlaps '{q.name}' at {fmt(at)}")
        t = o.target
        if ok_target[i] and t is not None:
            near = targets.around(t)
            stands = [(b, at) for j, b, at in (*present.around(t), *near) if j != i]
            message = resting_problem(cfg, o, t, stands)
            if message is not None and resting:
                err(o.name, f"{where}.target", message)
            for j, q, _ in near:
                if j < i and q.target is not None and _overlap(o, t, q, q.target):
                    message = (
                        f"shares its target with '{q.name}' ({fmt(q.target)}); each box needs its own spot"
                    )
                    err(o.name, f"{where}.target", message)
    return errors
