"""A tabletop scenario's ``world`` -> :class:`~rbt_cli.worlds.base.TabletopConfig`: objects (their shapes,
and positions drawn from the seed where ``"random"``), containers, regions, rates and tolerances, and
the settings of the chosen world kind; then the checks of a tabletop scene (finite numbers, one use of
each name, objects that overlap, lie inside the table or a wall, or float; targets likewise, and
shared) and the kind's own (e.g. reach)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from typing import Any

import numpy as np

from rbt_cli.errors import Problem
from rbt_cli.tabletop import geometry
from rbt_cli.tabletop.bounds import OBJECT
from rbt_cli.tabletop.config import GRIPPER_START, WALL, ContainerConfig, TabletopConfig, TabletopObject
from rbt_cli.tabletop.geometry import fmt
from rbt_cli.tabletop.layout import random_layout, scatter
from rbt_cli.tabletop.vocabulary import COLORS, HEIGHT_TOLERANCE
from rbt_cli.worlds.base import Disturbance, Region, Vec3, WorldKind

#: The narrowest horizontal side an object may have at most (m): wider ones cannot be pushed stably.
MAX_WIDTH = OBJECT.max_narrow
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


def region_rect(r: Region) -> geometry.Footprint:
    c = geometry.centre_of(r)
    return geometry.Footprint(c, ((r.high[0] - r.low[0]) / 2, (r.high[1] - r.low[1]) / 2))


def floor_under(
    o: TabletopObject, xy: Sequence[float], yaw: float, containers: Sequence[ContainerConfig]
) -> ContainerConfig | None:
    """The container whose inner floor holds ``o``'s footprint at ``xy``, if any."""
    f = geometry.footprint(o, xy, yaw)
    return next((c for c in containers if geometry.within(f, geometry.container_inner(c))), None)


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

    def rest(self, o: TabletopObject, xy: Sequence[float], containers: Sequence[ContainerConfig]) -> Vec3:
        """Where ``[x, y]`` puts ``o``: resting on the table, or on the floor of a container that holds it."""
        floor = self.table + (WALL if floor_under(o, xy, o.yaw, containers) is not None else 0.0)
        return (float(xy[0]), float(xy[1]), floor + o.height / 2)


def parse_world(
    shown: str, w: dict[str, Any], kind: WorldKind, seed_override: int | None
) -> tuple[TabletopConfig, list[Problem]]:
    """The world configuration of a schema-valid ``world`` object, and every problem found."""
    p = _World(shown, w)
    seed = seed_override if seed_override is not None else int(w.get("seed", 0))
    base = _vec3(w.get("robot", {}).get("base", [0.0, 0.0, 0.0]))
    table_h = p.table
    containers, regions = p.containers(), p.regions()
    p.names()
    raw = w.get("objects", [])
    objects: list[TabletopObject] = []
    for i, o in enumerate(raw):
        shape, size, extent = p.shape(i, o)
        obj = TabletopObject(
            o["name"], (0.0, 0.0, 0.0), None, bool(o.get("present", True)),
            color=_color(o.get("color"), "white"), yaw=float(o.get("yaw", 0.0)), size=size, shape=shape,
            extent=extent, mass=float(o.get("mass", 0.1)),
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
            where = TabletopConfig(objects=(), robot_base=base, table_height=table_h)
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
    cfg = TabletopConfig(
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
    errors.extend(check_world(shown, cfg))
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


def _replace(o: TabletopObject, position: Vec3, target: Vec3 | None) -> TabletopObject:
    return dataclasses.replace(o, position=position, target=target)


# -- the checks every kind shares ------------------------------------------------------------------------


def _finite(p: Sequence[float]) -> bool:
    return all(math.isfinite(v) for v in p)


def _overlap(a: TabletopObject, pa: Vec3, b: TabletopObject, pb: Vec3) -> bool:
    """Whether ``a`` at ``pa`` and ``b`` at ``pb`` (upright, at their yaws) share some volume."""
    if abs(pa[2] - pb[2]) >= (a.height + b.height) / 2 - EPS:
        return False
    if math.dist(pa[:2], pb[:2]) >= a.radius + b.radius:  # their bounding circles apart: cheap
        return False
    return geometry.gap(geometry.footprint(a, pa), geometry.footprint(b, pb)) < -EPS


#: Up to this many of an object's overlaps are named; the rest are counted ("and 996 more").
MAX_NAMED = 3
#: Half the width of the robot's base column (m), around ``robot_base``: nothing can stand there.
ROBOT_RADIUS = 0.1


def resting_problem(
    cfg: TabletopConfig,
    o: TabletopObject,
    p: Vec3,
    stands: Sequence[tuple[TabletopObject, Vec3]] | Callable[[], Sequence[tuple[TabletopObject, Vec3]]],
) -> str | None:
    """What is wrong with ``o`` at ``p`` at rest, if anything: inside the robot's base, the table, a
    container's wall or floor, or resting on nothing (not the table, a container floor, or the top of
    one of ``stands``: a sequence, or a function giving it, asked only when needed). The one test of a
    spot that object positions, targets and disturbance destinations all pass."""
    table, half = cfg.table_height, o.height / 2
    bottom = p[2] - half
    f = geometry.footprint(o, p)
    base = cfg.robot_base
    if (
        _finite(base)
        and bottom < base[2] + ROBOT_SHOULDER
        and geometry.gap(f, geometry.Footprint((base[0], base[1]), radius=ROBOT_RADIUS)) < -EPS
    ):
        return f"is inside the robot's base (a column {ROBOT_RADIUS:.2f} m round {fmt(base[:2])})"
    floors = []
    for c in cfg.containers:
        if bottom >= table + c.size[2] - EPS or geometry.gap(f, geometry.container_rect(c)) >= -EPS:
            continue  # above its walls, or beside it
        if not geometry.within(f, geometry.container_inner(c)):
            return f"is inside the wall of container '{c.name}'"
        if bottom < table + WALL - EPS:
            return (
                f"is inside the floor of container '{c.name}': z must be at least {table + WALL + half:.3f}"
            )
        floors.append(table + WALL)
    if bottom < table - EPS:
        return f"is inside the table: z must be at least {table + half:.3f} (table_height + half its height)"
    tolerance = _ON
    if any(abs(bottom - s) <= tolerance for s in floors or [table]):
        return None
    for b, q in stands() if callable(stands) else stands:
        if abs(bottom - q[2] - b.height / 2) <= tolerance and geometry.over_top(b, q, b.yaw, (p[0], p[1])):
            return None
    return f"is airborne: at z {p[2]:.3f} it rests on nothing (on the table z is {table + half:.3f})"


#: How far (m) an object's bottom may be from a top for it to rest there.
_ON = HEIGHT_TOLERANCE + EPS
#: The height (m) over the robot's base up to which its column stands (the shoulder).
ROBOT_SHOULDER = 0.333


#: What the vectorised tests of :class:`Near` allow beyond a bound (m) so that they never leave out what
#: the exact tests, computed otherwise, would find.
_SLACK = 1e-9
#: The most pairs (query, item) :meth:`Near.overlaps_of` tests in one matrix.
_MATRIX = 1 << 20


class Near:
    """Objects at points, found by the neighbourhood of a point (a grid of the widest one's size), so
    that checking many objects against each other is not quadratic; the overlaps of one object with
    those near it are tested together (numpy), exactly only where the bounding circles leave it open."""

    def __init__(self, items: Sequence[tuple[int, TabletopObject, Vec3]]) -> None:
        self.items = list(items)
        self.cell = max([2 * o.radius for _, o, _ in self.items] + [0.05])
        grid: dict[tuple[int, int], list[int]] = {}
        for row, item in enumerate(self.items):
            grid.setdefault(self._key(item[2]), []).append(row)
        self.grid = {k: np.asarray(v, dtype=np.int64) for k, v in grid.items()}
        self.rows: dict[tuple[int, int], np.ndarray] = {}
        self.index = np.asarray([i for i, _, _ in self.items], dtype=np.int64)
        self.at = np.asarray([p for _, _, p in self.items], dtype=float).reshape(-1, 3)
        self.half_h = np.asarray([o.height / 2 for _, o, _ in self.items], dtype=float)
        self.outer = np.asarray([o.radius for _, o, _ in self.items], dtype=float)
        self.inner = np.asarray([_inner(o) for _, o, _ in self.items], dtype=float)
        self.aligned = np.asarray([_aligned(o) for _, o, _ in self.items], dtype=float).reshape(-1, 2)

    def _key(self, p: Sequence[float]) -> tuple[int, int]:
        return (math.floor(p[0] / self.cell), math.floor(p[1] / self.cell))

    def _rows(self, p: Sequence[float]) -> np.ndarray:
        """The rows of the items in the 3 x 3 cells around ``p``, in index order."""
        return self._rows_of(self._key(p))

    def _rows_of(self, key: tuple[int, int]) -> np.ndarray:
        """The rows of the items in the 3 x 3 cells around cell ``key``, in index order (made once)."""
        rows = self.rows.get(key)
        if rows is None:
            kx, ky = key
            found = [
                self.grid[k]
                for dx in (-1, 0, 1)
                for dy in (-1, 0, 1)
                if (k := (kx + dx, ky + dy)) in self.grid
            ]
            rows = np.sort(np.concatenate(found)) if found else np.zeros(0, dtype=np.int64)
            self.rows[key] = rows
        return rows

    def tops_under(
        self, z: float, xy: Sequence[float], tolerance: float, *, skip: int = -1
    ) -> list[tuple[int, TabletopObject, Vec3]]:
        """The items (by index, but item ``skip``) whose top may be at height ``z`` (within ``tolerance``)
        and hold the point ``xy``: every one that does and maybe a few more, for the exact tests
        (:func:`geometry.over_top`) to decide on, so that a crowd around ``xy`` is not tried one by one."""
        return self.tops_of([(skip, z, xy)], tolerance)[0]

    def tops_of(
        self, queries: Sequence[tuple[int, float, Sequence[float]]], tolerance: float
    ) -> list[list[tuple[int, TabletopObject, Vec3]]]:
        """:meth:`tops_under` of each query ``(skip, z, xy)``, in the order given; the queries in one cell
        are tested together, as one matrix."""
        out: list[list[tuple[int, TabletopObject, Vec3]]] = [[] for _ in queries]
        for rows, chunk in self._cells([xy for _, _, xy in queries]):
            skip = np.asarray([queries[k][0] for k in chunk], dtype=np.int64)[:, None]
            z = np.asarray([queries[k][1] for k in chunk], dtype=float)[:, None]
            xy = np.asarray([queries[k][2][:2] for k in chunk], dtype=float).reshape(-1, 2)
            at = self.at[rows]
            dx, dy = np.abs(at[None, :, 0] - xy[:, 0:1]), np.abs(at[None, :, 1] - xy[:, 1:2])
            maybe = (self.index[rows][None, :] != skip) & (
                np.abs(z - at[None, :, 2] - self.half_h[rows][None, :]) <= tolerance + _SLACK
            )
            maybe &= np.hypot(dx, dy) <= self.outer[rows][None, :] + _SLACK  # a top face lies in its circle
            hb = self.aligned[rows][None, :, :]
            boxes = ~np.isnan(hb[..., 0])  # an axis-aligned top: its sides
            with np.errstate(invalid="ignore"):
                maybe &= ~boxes | ((dx <= hb[..., 0] + _SLACK) & (dy <= hb[..., 1] + _SLACK))
            for a, k in enumerate(chunk):
                out[k] = [self.items[int(r)] for r in rows[maybe[a]]]
        return out

    def _cells(self, points: Sequence[Sequence[float]]) -> Iterator[tuple[np.ndarray, list[int]]]:
        """The queries at ``points`` by cell: the rows of its neighbourhood and the queries (their
        positions in ``points``) in that cell, in chunks that keep each matrix bounded."""
        groups: dict[tuple[int, int], list[int]] = {}
        for k, p in enumerate(points):
            groups.setdefault(self._key(p), []).append(k)
        for key, ks in groups.items():
            rows = self._rows_of(key)
            if rows.size == 0:
                continue
            step = max(1, _MATRIX // rows.size)  # however crowded the cell
            for first in range(0, len(ks), step):
                yield rows, ks[first : first + step]

    def overlapping(
        self,
        o: TabletopObject,
        p: Vec3,
        *,
        skip: int = -1,
        before: int | None = None,
        limit: int | None = None,
    ) -> tuple[int, list[tuple[int, TabletopObject, Vec3]]]:
        """How many items ``o`` at ``p`` shares some volume with, and the first ``limit`` of them (all
        by default; by index), but item ``skip``, or only those of index below ``before`` when given."""
        query = [(skip if before is None else before, o, p)]
        return self.overlaps_of(query, before=before is not None, limit=limit)[0]

    def overlaps_of(
        self,
        queries: Sequence[tuple[int, TabletopObject, Vec3]],
        *,
        before: bool = False,
        limit: int | None = None,
    ) -> list[tuple[int, list[tuple[int, TabletopObject, Vec3]]]]:
        """:meth:`overlapping` of each query ``(index, object, point)``, leaving out the item of that
        index (``before``: every item of that index or above), in the order given. The queries in one
        cell are tested against its neighbourhood together, as one matrix."""
        out: list[tuple[int, list[tuple[int, TabletopObject, Vec3]]]] = [(0, []) for _ in queries]
        for rows, chunk in self._cells([p for _, _, p in queries]):
            for k, found in zip(
                chunk, self._overlaps(rows, [queries[k] for k in chunk], before, limit), strict=True
            ):
                out[k] = found
        return out

    def _overlaps(
        self,
        rows: np.ndarray,
        queries: Sequence[tuple[int, TabletopObject, Vec3]],
        before: bool,
        limit: int | None,
    ) -> list[tuple[int, list[tuple[int, TabletopObject, Vec3]]]]:
        """The overlaps of ``queries`` (all in one cell) among the items of ``rows`` (its neighbourhood):
        rows of a matrix, one per query."""
        index = self.index[rows][None, :]
        mine = np.asarray([i for i, _, _ in queries], dtype=np.int64)[:, None]
        keep = index < mine if before else index != mine
        p = np.asarray([q for _, _, q in queries], dtype=float).reshape(-1, 3)
        half = np.asarray([o.height / 2 for _, o, _ in queries], dtype=float)[:, None]
        outer = np.asarray([o.radius for _, o, _ in queries], dtype=float)[:, None]
        inner = np.asarray([_inner(o) for _, o, _ in queries], dtype=float)[:, None]
        ha = np.asarray([_aligned(o) for _, o, _ in queries], dtype=float).reshape(-1, 2)
        at = self.at[rows]
        dx = np.abs(at[None, :, 0] - p[:, 0:1])
        dy = np.abs(at[None, :, 1] - p[:, 1:2])
        dz = np.abs(at[None, :, 2] - p[:, 2:3])
        d = np.hypot(dx, dy)
        maybe = (
            keep & (dz < half + self.half_h[rows][None, :] - EPS) & (d < outer + self.outer[rows][None, :])
        )
        sure = maybe & (d < inner + self.inner[rows][None, :] - EPS)
        hb = self.aligned[rows]
        # axis-aligned boxes against axis-aligned boxes: exact, at once
        boxes = maybe & ~np.isnan(ha[:, 0:1]) & ~np.isnan(hb[None, :, 0])
        with np.errstate(invalid="ignore"):
            apart_x = dx >= ha[:, 0:1] + hb[None, :, 0] - EPS
            apart_y = dy >= ha[:, 1:2] + hb[None, :, 1] - EPS
        sure |= boxes & ~(apart_x | apart_y)
        maybe &= ~boxes | sure
        for a, b in zip(*np.nonzero(maybe & ~sure), strict=True):  # the rest, one by one
            _, o, at_o = queries[int(a)]
            _, q, at_q = self.items[int(rows[b])]
            sure[a, b] = _overlap(o, at_o, q, at_q)
        counts = sure.sum(axis=1)
        found = []
        for a in range(len(queries)):
            hits = rows[sure[a]]  # rows are in index order
            shown = hits if limit is None else hits[:limit]
            found.append((int(counts[a]), [self.items[int(r)] for r in shown]))
        return found


def _aligned(o: TabletopObject) -> tuple[float, float]:
    """A box's half sides along x and y when its yaw is a quarter turn's multiple, else NaN."""
    turns = o.yaw / (math.pi / 2)
    if o.shape == "cylinder" or not math.isfinite(turns) or abs(turns - round(turns)) > 1e-9:
        return (math.nan, math.nan)
    hx, hy = o.dims[0] / 2, o.dims[1] / 2
    return (hy, hx) if round(turns) % 2 else (hx, hy)


def _inner(o: TabletopObject) -> float:
    """The radius of the circle the object's footprint holds, whatever its yaw."""
    return o.dims[0] / 2 if o.shape == "cylinder" else min(o.dims[0], o.dims[1]) / 2


def overlaps_message(count: int, found: Sequence[tuple[int, TabletopObject, Vec3]], what: str = "") -> str:
    """``overlaps 'b' at [...]``, or ``overlaps 999 objects: 'a' at [...], ... and 996 more`` (``count``
    of them, ``found`` the first); ``what`` says what the positions are (e.g. "at its start")."""
    of = f" {what}" if what else ""
    named = [f"'{q.name}' at {fmt(at)}" for _, q, at in found[:MAX_NAMED]]
    if count == 1:
        return f"overlaps {named[0]}{of}"
    more = f" and {count - MAX_NAMED} more" if count > MAX_NAMED else ""
    return f"overlaps {count} objects{of}: {', '.join(named)}{more}"


def check_world(shown: str, cfg: TabletopConfig) -> list[Problem]:
    """What a tabletop scene needs: finite numbers; objects that neither overlap each other nor lie
    inside the table or a container, and rest on something; targets likewise, one spot per object;
    containers apart; regions with ``low`` below ``high``. An object not present (until a spawn) is
    not checked against the other objects' initial positions."""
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
    at_start = [(i, o, o.position) for i, o in enumerate(objs) if ok_pos[i] and o.present]
    at_target = [(i, o, o.target) for i, o in enumerate(objs) if ok_target[i] and o.target is not None]
    present, targets = Near(at_start), Near(at_target)
    overlaps = dict(
        zip(
            [i for i, _, _ in at_start],
            present.overlaps_of(at_start, before=True, limit=MAX_NAMED),
            strict=True,
        )
    )
    shares = dict(
        zip(
            [i for i, _, _ in at_target],
            targets.overlaps_of(at_target, before=True, limit=MAX_NAMED),
            strict=True,
        )
    )

    # what may hold up the objects and targets off the table top, asked together (the rest never ask)
    def off_table(items: Iterable[tuple[int, TabletopObject, Vec3]]) -> list[tuple[int, float, Vec3]]:
        lifted = ((i, p[2] - o.height / 2, p) for i, o, p in items)
        return [q for q in lifted if abs(q[1] - cfg.table_height) > _ON]

    up = off_table((i, o, o.position) for i, o in enumerate(objs) if ok_pos[i])
    tops = dict(zip([i for i, _, _ in up], present.tops_of(up, _ON), strict=True))
    up = off_table(at_target)
    held = zip(present.tops_of(up, _ON), targets.tops_of(up, _ON), strict=True)
    target_tops = dict(zip([i for i, _, _ in up], held, strict=True))
    for i, o in enumerate(objs):
        where = f"world.objects[{i}]"
        if ok_pos[i]:
            at_i = o.position

            def stands(
                p: Vec3 = at_i, i: int = i, o: TabletopObject = o
            ) -> list[tuple[TabletopObject, Vec3]]:
                found = tops.get(i)
                if found is None:
                    found = present.tops_under(p[2] - o.height / 2, p, _ON, skip=i)
                return [(b, at) for _, b, at in found]

            message = resting_problem(cfg, o, o.position, stands)
            if message is not None:
                err(o.name, f"{where}.position", message)
            count, found = overlaps.get(i, (0, []))
            if count:
                err(o.name, f"{where}.position", overlaps_message(count, found))
        t = o.target
        if ok_target[i] and t is not None:
            at_t: Vec3 = t

            def target_stands(
                t: Vec3 = at_t, i: int = i, o: TabletopObject = o
            ) -> list[tuple[TabletopObject, Vec3]]:
                z = t[2] - o.height / 2
                found = target_tops.get(i)
                if found is None:
                    found = (present.tops_under(z, t, _ON, skip=i), targets.tops_under(z, t, _ON, skip=i))
                return [(b, at) for _, b, at in (*found[0], *found[1])]

            message = resting_problem(cfg, o, t, target_stands)
            if message is not None:
                err(o.name, f"{where}.target", message)
            count, shared = shares[i]
            if count == 1:
                q = shared[0][1]
                message = (
                    f"shares its target with '{q.name}' ({fmt(shared[0][2])}); each box needs its own spot"
                )
                err(o.name, f"{where}.target", message)
            elif count:
                named = ", ".join(f"'{q.name}'" for _, q, _ in shared)
                more = f" and {count - MAX_NAMED} more" if count > MAX_NAMED else ""
                message = (
                    f"shares its target with {count} objects ({named}{more}); each box needs its own spot"
                )
                err(o.name, f"{where}.target", message)
    return errors


def _starts(cfg: TabletopConfig) -> tuple[dict[str, tuple[int, TabletopObject]], Near]:
    """The objects by name (with their index), and a :class:`Near` of where the present ones start:
    what a disturbance's destination is checked against."""
    objs = {o.name: (i, o) for i, o in enumerate(cfg.objects)}
    starts = Near(
        [(i, o, o.position) for i, o in enumerate(cfg.objects) if o.present and _finite(o.position)]
    )
    return objs, starts


def check_destinations(
    shown: str,
    cfg: TabletopConfig,
    disturbances: Sequence[Disturbance],
    kind: WorldKind,
) -> tuple[list[Problem], list[Problem]]:
    """``(errors, warnings)`` of where the disturbances put objects: a ``move``'s or ``knock``'s ``to``
    and a ``spawn``'s spot (its ``to``, or its position) get the checks of a start position, by the
    same functions (:func:`resting_problem`; the world kind's own ``check``, e.g. the Panda's reach, of
    the object standing there). A move or knock onto another object's start position is a warning
    (that object may have left by then); a spawn onto one is :func:`spawn_overlaps`'s to say."""
    errors: list[Problem] = []
    warnings: list[Problem] = []
    objs, starts = _starts(cfg)
    for k, d in enumerate(disturbances):
        if d.kind == "remove" or d.object not in objs or (d.to is None and d.kind != "spawn"):
            continue
        i, o = objs[d.object]
        p = d.to if d.to is not None else o.position
        if not _finite(p):
            continue
        where = f"disturbances[{k}].to" if d.to is not None else f"disturbances[{k}].spawn"
        what = f"{d.kind} {d.object}: {fmt(p)}"
        if d.to is not None:  # a spawn's own position is checked as a position

            def stands(p: Vec3 = p, i: int = i, o: TabletopObject = o) -> list[tuple[TabletopObject, Vec3]]:
                return [(b, at) for _, b, at in starts.tops_under(p[2] - o.height / 2, p, _ON, skip=i)]

            message = resting_problem(cfg, o, p, stands)
            if message is not None:
                errors.append(Problem(shown, d.object, where, f"{what} {message}"))
        count, found = (0, []) if d.kind == "spawn" else starts.overlapping(o, p, skip=i, limit=MAX_NAMED)
        if count:  # (a spawn's: spawn_overlaps, which knows what the subtasks move)
            message = (
                f"{what} {overlaps_message(count, found, 'at its start')}: unless that has left by then, "
                "the two collide"
            )
            warnings.append(Problem(shown, d.object, where, message, severity="warning"))
        if d.to is None:
            continue  # the spawn's own position: the kind checked it among the objects
        alone = dataclasses.replace(cfg, objects=(_replace(o, p, None),), containers=(), regions={})
        for problem in kind.check(alone):
            if problem.path == "objects[0].position":
                errors.append(Problem(shown, d.object, where, f"{d.kind} {d.object}: {problem.message}"))
    return errors, warnings


def spawn_overlaps(
    shown: str, cfg: TabletopConfig, disturbances: Sequence[Disturbance], moved: Mapping[str, str]
) -> tuple[list[Problem], list[Problem]]:
    """``(errors, warnings)`` of spawns onto another object's start position (the spawn's ``to``, or its
    own position): an error when nothing moves that object, a warning when a subtask does (``moved``:
    object -> the subtask that moves it away; it must have left by then)."""
    errors: list[Problem] = []
    warnings: list[Problem] = []
    objs, starts = _starts(cfg)
    for k, d in enumerate(disturbances):
        if d.kind != "spawn" or d.object not in objs:
            continue
        i, o = objs[d.object]
        p = d.to if d.to is not None else o.position
        if not _finite(p):
            continue
        count, found = starts.overlapping(o, p, skip=i)
        if not count:
            continue
        where = f"disturbances[{k}].to" if d.to is not None else f"disturbances[{k}].spawn"
        what = f"spawn {d.object}: {fmt(p)} {overlaps_message(count, found[:MAX_NAMED], 'at its start')}"
        staying = [q.name for _, q, _ in found if q.name not in moved]
        if staying:
            message = f"{what}, and no subtask moves '{staying[0]}': spawn it on a free spot"
            errors.append(Problem(shown, d.object, where, message))
        else:
            q = found[0][1].name
            message = (
                f"{what}: '{q}' must leave first ('{moved[q]}' moves it); unless it has left by then, the "
                "two collide"
            )
            warnings.append(Problem(shown, d.object, where, message, severity="warning"))
    return errors, warnings
