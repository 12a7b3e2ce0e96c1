"""A scenario's ``world`` -> :class:`~rbt_cli.worlds.base.WorldConfig`: objects (positions drawn from
the seed where ``"random"``), rates and tolerances, and the settings of the chosen world kind; then the
checks every kind shares (finite numbers, overlaps, shared targets) and the kind's own (e.g. reach)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

from rbt_cli.errors import Problem
from rbt_cli.worlds.base import GRIPPER_START, ObjectConfig, Region, Vec3, WorldConfig, WorldKind
from rbt_cli.worlds.layout import random_layout
from rbt_cli.worlds.tabletop import COLORS


def _vec3(v: Any) -> Vec3:
    return (float(v[0]), float(v[1]), float(v[2]))


def _rgba(v: Any) -> tuple[float, float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]), float(v[3]) if len(v) > 3 else 1.0)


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
    """Object centres for ``"position": "random"``, drawn from ``seed``: objects 10 cm apart, resting
    on the table, each passing ``accept`` (the world kind's, e.g. the Panda's reach)."""
    poses = random_layout(region, names, seed, table_height=table_height, accept=accept)
    return [poses[n].position for n in names]


def parse_world(
    shown: str, w: dict[str, Any], kind: WorldKind, seed_override: int | None
) -> tuple[WorldConfig, list[Problem]]:
    """The world configuration of a schema-valid ``world`` object, and every problem found."""
    errors: list[Problem] = []

    def err(node: str, where: str, message: str) -> None:
        errors.append(Problem(shown, node, where, message))

    seed = seed_override if seed_override is not None else int(w.get("seed", 0))
    base = _vec3(w.get("robot", {}).get("base", [0.0, 0.0, 0.0]))
    table_h = float(w.get("table_height", 0.0))
    raw = w.get("objects", [])
    randoms = [i for i, o in enumerate(raw) if o.get("position") == "random"]
    drawn: list[Vec3] = []
    if randoms:
        region = w.get("region")
        if region is None:
            err("", "world.region", 'objects with "position": "random" need a world.region')
        else:
            reg = Region((region["low"][0], region["low"][1]), (region["high"][0], region["high"][1]))
            names = [raw[i]["name"] for i in randoms]
            where = WorldConfig(objects=(), robot_base=base, table_height=table_h)
            accept = kind.accept
            try:
                drawn = draw_positions(
                    reg, names, seed, table_height=table_h,
                    accept=(lambda p: accept(where, p)) if accept is not None else None,
                )  # fmt: skip
            except ValueError as e:
                err("", "world.region", f"cannot place {len(names)} boxes in the region: {e}")
    objects: list[ObjectConfig] = []
    names_seen: dict[str, int] = {}
    for i, o in enumerate(raw):
        name = o["name"]
        where_o = f"world.objects[{i}]"
        if name in names_seen:
            message = f"object name '{name}' is already used by world.objects[{names_seen[name]}]"
            err(name, f"{where_o}.name", message)
        names_seen.setdefault(name, i)
        size = float(o.get("size", 0.05))
        pos = drawn[randoms.index(i)] if i in randoms and drawn else o["position"]
        if pos == "random":
            pos = (0.0, 0.0, table_h + size / 2)
        color = o.get("color", "white")
        rgba = COLORS[color] if isinstance(color, str) else _rgba(color)
        objects.append(
            ObjectConfig(name, rgba, _vec3(pos), _vec3(o["target"]), float(o.get("yaw", 0.0)), size)
        )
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
    )
    if randoms and not drawn:  # no layout: the objects' stand-in poses would only add follow-on errors
        return cfg, errors
    errors.extend(_check(shown, cfg))
    for p in kind.check(cfg):  # the kind's own checks, located under "world"
        errors.append(Problem(p.file or shown, p.node, f"world.{p.path}" if p.path else "world", p.message))
    return cfg, errors


def _check(shown: str, cfg: WorldConfig) -> list[Problem]:
    """What every kind of world needs: finite positions, no overlapping objects, a spot per object."""
    errors: list[Problem] = []
    objs = cfg.objects
    for i, o in enumerate(objs):
        for field_name, p in (("position", o.position), ("target", o.target)):
            if not all(math.isfinite(v) for v in p):
                errors.append(
                    Problem(shown, o.name, f"world.objects[{i}].{field_name}", "is not a finite [x, y, z]")
                )
        for j in range(i):
            q = objs[j]
            gap = (o.size + q.size) / 2 * math.sqrt(2)
            if (
                math.dist(o.position[:2], q.position[:2]) < gap
                and abs(o.position[2] - q.position[2]) < (o.size + q.size) / 2
            ):
                message = f"overlaps '{q.name}' at {fmt(q.position)}"
                errors.append(Problem(shown, o.name, f"world.objects[{i}].position", message))
            if math.dist(o.target, q.target) < (o.size + q.size) / 2:
                message = f"shares its target with '{q.name}' ({fmt(q.target)}); each box needs its own spot"
                errors.append(Problem(shown, o.name, f"world.objects[{i}].target", message))
    return errors
