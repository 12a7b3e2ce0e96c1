"""The agreement benchmark (SPEC §6, issue 25): do the checks and the simulator agree?
``python -m rbt_cli.bench.agreement -o FILE [--seeds N] [--refusals M] [--jobs J]``.

Protocol:

- :func:`generate` makes one random, valid-looking tabletop task per seed (0..N-1), of the kind
  :data:`KINDS` gives it in turn: objects of mixed shapes and sizes (boxes, bricks, cylinders) into
  bins (``put_in_root``, some dropped in late by a ``spawn``, some taken away by a ``remove``),
  towers (``stack_root``), a slab pushed into a region (``push_into_root``), objects onto targets
  (``sort_box_root``) or into a region, a mix of these; and two kinds made to sit on the checks'
  edges: ``reach`` (a target, a bin or an object's start just past the reach model's boundary, or just
  inside it) and ``room`` (a bin or region that may be too small for what it must hold).
- Each is checked as ``rbt validate`` checks it (:func:`rbt_cli.scenario.check_scenario`, the sim kind).
- Every task validate accepts runs in the simulator; :func:`judge` decides from the objects' final
  poses alone (the run's ``objects``, read from the world at the end), evaluating each counted
  subtask's postconditions with the tabletop's one definition of the conditions
  (:class:`rbt_cli.tabletop.vocabulary.Senses`), not with the tree's own success. A subtask whose
  object a ``remove`` takes away does not count (SPEC §5).
- Of the tasks refused for room or reach alone (every error is one of those), the first ``M`` by
  seed run again with those checks switched off (:func:`rbt_cli.tabletop.unchecked.off`: validate
  then accepts them, the skills try anyway): a refusal is true when the judge finds the goal missed.
- Every run is watched by the contacts audit's watch (:func:`rbt_cli.bench.audit.run_watched`): a run
  is clean when it reached its goal and the robot touched no object it did not hold on the way (what
  the room check is for: issue 24's rule). Each figure is given by both definitions
  (:data:`DEFINITIONS`), side by side.

Figures: the share of accepted tasks that reach their goal (wanted at least 98 %) and the share of
the sampled refusals that also fail (wanted at least 90 %), each failure and exception named, by
the goal alone and by the goal reached cleanly.
"""

from __future__ import annotations

import argparse
import json
import math
import random
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rbt_cli import provenance
from rbt_cli.bench import audit
from rbt_cli.builtin import builtin_registry
from rbt_cli.ltm.loader import check_ltms
from rbt_cli.ltm.model import LtmIndex
from rbt_cli.scenario import check_scenario
from rbt_cli.scenario.model import Scenario
from rbt_cli.sweep.executors import run_tasks
from rbt_cli.tabletop import reach, unchecked
from rbt_cli.tabletop.config import tabletop_config
from rbt_cli.tabletop.vocabulary import BodyState, Senses

FORMAT_VERSION = 1
ROOT = Path(__file__).resolve().parents[2]
LTM = ROOT / "ltm"
#: The task kinds, one per seed in turn.
KINDS = ("bins", "stack", "push", "targets", "region", "mixed", "reach", "room")
#: Where objects start: in front of the robot, between the bins on either side.
START = ((0.34, -0.13), (0.60, 0.13))
COLOURS = ("red", "green", "blue", "yellow", "orange", "purple", "cyan", "magenta", "white", "gray")
WANT_ACCEPTED, WANT_REFUSED = 0.98, 0.90
#: What a run in the simulator is judged by, both reported side by side: ``goal``, the goal reached
#: (from the final poses); ``goal_and_clean``, that and the robot touching nothing it did not hold on
#: the way (the rule of issue 24 that the room check exists for).
DEFINITIONS = {
    "goal": "the goal reached, judged from the final poses",
    "goal_and_clean": "the goal reached, and the robot touched no object it did not hold (holding from the "
    "first finger contact of a pick to the release; a push at what it pushes aside): the contacts audit's "
    "watch, rbt_cli.bench.audit.ContactWatch",
}


# -- the generator -----------------------------------------------------------------------------------


def _object(rng: random.Random, name: str) -> dict[str, Any]:
    """A graspable object: a cube, a brick or a cylinder, 3.5-6 cm across (a brick up to 7 cm tall,
    a cylinder 4-9 cm)."""
    shape = rng.choice(("cube", "brick", "cylinder"))
    o: dict[str, Any] = {"name": name, "color": rng.choice(COLOURS)}
    if shape == "cylinder":
        o.update(shape="cylinder", radius=_r(rng, 0.018, 0.03), height=_r(rng, 0.04, 0.09))
    elif shape == "brick":
        o["size"] = [_r(rng, 0.035, 0.06), _r(rng, 0.035, 0.06), _r(rng, 0.035, 0.07)]
    else:
        o["size"] = _r(rng, 0.035, 0.06)
    return o


def _r(rng: random.Random, low: float, high: float) -> float:
    return round(rng.uniform(low, high), 3)


def footprint_radius(o: dict[str, Any]) -> float:
    """The radius of the circle round ``o``'s footprint (a generated object's dict)."""
    if o.get("shape") == "cylinder":
        return float(o["radius"])
    size = o.get("size", 0.05)
    sx, sy = (size, size) if isinstance(size, float) else (size[0], size[1])
    return math.hypot(sx, sy) / 2


def height_of(o: dict[str, Any]) -> float:
    if o.get("shape") == "cylinder":
        return float(o["height"])
    size = o.get("size", 0.05)
    return float(size if isinstance(size, float) else size[2])


def _scatter(rng: random.Random, objects: Sequence[dict[str, Any]], area: tuple[Any, Any] = START) -> None:
    """Give ``objects`` start positions in ``area``, apart (2 cm between their circles) and turned; one
    that finds no such place in 400 draws keeps the last (validate then refuses the overlap)."""
    (x0, y0), (x1, y1) = area
    placed: list[tuple[float, float, float]] = []
    for o in objects:
        rad = footprint_radius(o)
        for _ in range(400):
            x, y = rng.uniform(x0 + rad, x1 - rad), rng.uniform(y0 + rad, y1 - rad)
            if all(math.hypot(x - px, y - py) >= rad + pr + 0.02 for px, py, pr in placed):
                break
        placed.append((x, y, rad))
        o["position"] = [round(x, 3), round(y, 3)]
        o["yaw"] = round(rng.uniform(-0.6, 0.6), 3)


def _bin(
    rng: random.Random, name: str, side: int, inner: tuple[float, float] | None = None
) -> dict[str, Any]:
    """A bin on the robot's right (``side`` -1) or left (+1), its inner floor ``inner`` (default 22-28 cm)."""
    sx, sy = inner if inner is not None else (_r(rng, 0.22, 0.28), _r(rng, 0.22, 0.28))
    x = _r(rng, 0.38, 0.46)
    y = side * round(0.16 + 0.01 + sy / 2 + 0.01 + rng.uniform(0.0, 0.04), 3)
    return {
        "name": name,
        "color": rng.choice(COLOURS),
        "position": [x, y],
        "size": [round(sx + 0.02, 3), round(sy + 0.02, 3), _r(rng, 0.06, 0.08)],
    }


def _region(rng: random.Random, side: int, size: tuple[float, float] | None = None) -> dict[str, Any]:
    sx, sy = size if size is not None else (_r(rng, 0.2, 0.26), _r(rng, 0.2, 0.26))
    x0 = _r(rng, 0.34, 0.40)
    y_near = 0.17 + rng.uniform(0.0, 0.03)
    ys = (y_near, y_near + sy) if side > 0 else (-y_near - sy, -y_near)
    return {"low": [x0, round(ys[0], 3)], "high": [round(x0 + sx, 3), round(ys[1], 3)]}


def _put(a: str, c: str) -> dict[str, Any]:
    return {"name": f"{a} into {c}", "template": "put_in_root", "bind": {"a": a, "c": c}}


def _ends(rng: random.Random, doc: dict[str, Any], movable: list[str]) -> None:
    """Now and then a spawn (an object put on the table later, bound for the first bin) or a remove
    (one of ``movable`` taken away early: its subtask no longer counts)."""
    world = doc["world"]
    if world.get("containers") and rng.random() < 0.35:
        late = _object(rng, "late")
        _scatter(rng, [late], ((0.62, -0.05), (0.68, 0.05)))
        late["present"] = False
        world["objects"].append(late)
        doc["subtasks"].append(_put("late", world["containers"][0]["name"]))
        at = _r(rng, 3.0, 8.0)
        doc["disturbances"].append({"at": at, "spawn": "late", "label": "a person puts an object down"})
    if movable and rng.random() < 0.25:
        gone = rng.choice(movable)
        at = _r(rng, 0.5, 4.0)
        doc["disturbances"].append({"at": at, "remove": gone, "label": f"a person takes {gone} away"})


def _doc(seed: int, kind: str) -> dict[str, Any]:
    return {
        "format_version": 1,
        "name": f"agree{seed}-{kind}",
        "description": f"Agreement benchmark task of seed {seed} ({kind}).",
        "ltm": str(LTM),
        "task": "rbt_root",
        "world": {
            "seed": seed, "physics_hz": 240, "tick_hz": 30, "gripper_start": [0.3, 0.0, 0.45],
            "objects": [],
        },
        "subtasks": [],
        "disturbances": [],
    }  # fmt: skip


def _bins(rng: random.Random, doc: dict[str, Any]) -> None:
    world = doc["world"]
    n_bins = rng.choice((1, 2))
    world["containers"] = [_bin(rng, f"bin{i}", side) for i, side in enumerate((-1, 1)[:n_bins])]
    objects = [_object(rng, f"o{i}") for i in range(rng.randint(2, 4))]
    _scatter(rng, objects)
    world["objects"] = objects
    doc["subtasks"] = [_put(o["name"], rng.choice(world["containers"])["name"]) for o in objects]
    _ends(rng, doc, [o["name"] for o in objects])


def _stack(rng: random.Random, doc: dict[str, Any]) -> None:
    n = rng.randint(2, 3)
    edges = sorted((_r(rng, 0.04, 0.065) for _ in range(n)), reverse=True)
    objects: list[dict[str, Any]] = []
    for i, edge in enumerate(edges):
        o: dict[str, Any] = {"name": f"s{i}", "color": rng.choice(COLOURS), "size": edge}
        if i == n - 1 and rng.random() < 0.4:  # the top one may be a can
            radius, height = round(edge / 2 - 0.003, 3), _r(rng, 0.04, 0.07)
            o = {
                "name": f"s{i}",
                "color": o["color"],
                "shape": "cylinder",
                "radius": radius,
                "height": height,
            }
        if i == 0:
            o["mass"] = 0.3
        objects.append(o)
    _scatter(rng, objects, ((0.34, -0.2), (0.6, 0.2)))
    doc["world"]["objects"] = objects
    for i in range(1, n):
        a, b = objects[i]["name"], objects[i - 1]["name"]
        sub: dict[str, Any] = {"name": f"{a} on {b}", "template": "stack_root", "bind": {"a": a, "b": b}}
        if i > 1:
            sub["pre"] = [f"{b} on {objects[i - 2]['name']}"]
        doc["subtasks"].append(sub)


def _push(rng: random.Random, doc: dict[str, Any]) -> None:
    world = doc["world"]
    side = rng.choice((-1, 1))
    world["regions"] = {"dock": _region(rng, side)}
    slab = {
        "name": "slab", "color": rng.choice(COLOURS), "mass": 0.3,
        "size": [_r(rng, 0.08, 0.12), _r(rng, 0.08, 0.12), _r(rng, 0.03, 0.05)],
    }  # fmt: skip
    objects: list[dict[str, Any]] = [slab]
    doc["subtasks"].append(
        {"name": "push slab", "template": "push_into_root", "bind": {"a": "slab", "r": "dock"}}
    )
    if rng.random() < 0.6:
        world["containers"] = [_bin(rng, "bin", -side)]
        extra = [_object(rng, f"o{i}") for i in range(rng.randint(1, 2))]
        objects += extra
        doc["subtasks"] += [_put(o["name"], "bin") for o in extra]
    _scatter(rng, objects, ((0.34, -0.14), (0.62, 0.14)))
    slab["yaw"] = 0.0
    world["objects"] = objects


def _targets(rng: random.Random, doc: dict[str, Any]) -> None:
    world = doc["world"]
    side = rng.choice((-1, 1))
    objects = [_object(rng, f"t{i}") for i in range(rng.randint(2, 3))]
    _scatter(rng, objects)
    x = _r(rng, 0.36, 0.42)
    y = side * _r(rng, 0.3, 0.4)
    for i, o in enumerate(objects):
        o["target"] = [round(x + 0.1 * i, 3), y, round(height_of(o) / 2, 4)]
    world["objects"] = objects
    doc["subtasks"] = [
        {"name": f"sort {o['name']}", "template": "sort_box_root", "bind": {"box": o["name"]}}
        for o in objects
    ]
    _ends(rng, doc, [o["name"] for o in objects])


def _in_region(rng: random.Random, doc: dict[str, Any]) -> None:
    world = doc["world"]
    world["regions"] = {"area": _region(rng, rng.choice((-1, 1)))}
    objects = [_object(rng, f"o{i}") for i in range(rng.randint(2, 3))]
    _scatter(rng, objects)
    world["objects"] = objects
    doc["subtasks"] = [_put(o["name"], "area") for o in objects]
    _ends(rng, doc, [o["name"] for o in objects])


def _mixed(rng: random.Random, doc: dict[str, Any]) -> None:
    """A tower of two boxes, and one or two other objects into a bin."""
    world = doc["world"]
    world["containers"] = [_bin(rng, "bin", rng.choice((-1, 1)))]
    base = {"name": "base", "color": rng.choice(COLOURS), "size": _r(rng, 0.055, 0.065), "mass": 0.3}
    top = {"name": "top", "color": rng.choice(COLOURS), "size": _r(rng, 0.035, 0.05)}
    others = [_object(rng, f"o{i}") for i in range(rng.randint(1, 2))]
    objects = [base, top, *others]
    _scatter(rng, objects)
    world["objects"] = objects
    doc["subtasks"] = [
        {"name": "top on base", "template": "stack_root", "bind": {"a": "top", "b": "base"}},
        *(_put(o["name"], "bin") for o in others),
    ]
    _ends(rng, doc, [o["name"] for o in others])


def boundary(angle: float, z: float, base: Sequence[float] = (0.0, 0.0, 0.0)) -> float:
    """The radius (m, from the base's axis, at ``angle`` round it and grasp height ``z``) where the
    reach model stops accepting a top-down grasp at some yaw, to 1 mm."""
    lo, hi = 0.4, 1.2
    for _ in range(12):
        mid = (lo + hi) / 2
        p = (base[0] + mid * math.cos(angle), base[1] + mid * math.sin(angle), z)
        lo, hi = (mid, hi) if reach.reachable(p, base) else (lo, mid)
    return lo


def _reach(rng: random.Random, doc: dict[str, Any]) -> None:
    """A targets or bins task with one target, bin or start a few centimetres from the reach boundary:
    mostly just past it (0.5-6 cm), sometimes just inside (1-3 cm: validate should accept those)."""
    what = rng.choice(("target", "bin", "start"))
    past = rng.random() < 0.8
    delta = _r(rng, 0.005, 0.06) if past else -_r(rng, 0.01, 0.03)
    where = "past" if delta > 0 else "inside"
    if what == "bin":
        _bins(rng, doc)
        doc["disturbances"] = [d for d in doc["disturbances"] if "spawn" not in d]
        doc["subtasks"] = [s for s in doc["subtasks"] if s["bind"].get("a") != "late"]
        doc["world"]["objects"] = [o for o in doc["world"]["objects"] if o["name"] != "late"]
        c = doc["world"]["containers"][-1]
        z = 0.01 + min(height_of(o) for o in doc["world"]["objects"]) / 2
        angle = math.atan2(c["position"][1], c["position"][0])
        # the bin's inner edge nearest the robot that far from the boundary
        r = boundary(angle, z) + delta + (min(c["size"][:2]) - 0.02) / 2
        c["position"] = [round(r * math.cos(angle), 3), round(r * math.sin(angle), 3)]
        doc["description"] += (
            f" The inner edge of {c['name']} nearest the robot {abs(delta) * 100:.1f} cm {where}"
        )
        doc["description"] += " the reach boundary."
        return
    _targets(rng, doc)
    objects = doc["world"]["objects"]
    o = rng.choice(objects)
    if what == "target":
        z = o["target"][2]
        angle = math.atan2(o["target"][1], o["target"][0]) + rng.uniform(-0.15, 0.15)
        r = boundary(angle, z) + delta
        o["target"] = [round(r * math.cos(angle), 3), round(r * math.sin(angle), 3), z]
    else:
        angle = rng.uniform(-0.5, 0.5)
        r = boundary(angle, height_of(o) / 2) + delta
        o["position"] = [round(r * math.cos(angle), 3), round(r * math.sin(angle), 3)]
    doc["description"] += f" The {what} of {o['name']} {abs(delta) * 100:.1f} cm {where} the reach boundary."


def _room(rng: random.Random, doc: dict[str, Any]) -> None:
    """3-5 objects into one bin or region whose floor may hold them all or not: its side drawn around
    what their footprints need side by side."""
    world = doc["world"]
    objects = [_object(rng, f"o{i}") for i in range(rng.randint(3, 5))]
    _scatter(rng, objects)
    world["objects"] = objects
    need = math.sqrt(sum((2 * footprint_radius(o) + 0.025) ** 2 for o in objects))
    side = round(need * rng.uniform(0.7, 1.15), 3)
    other = round(side * rng.uniform(0.8, 1.0), 3)
    if rng.random() < 0.7:
        world["containers"] = [_bin(rng, "bin", rng.choice((-1, 1)), (side, other))]
        place = "bin"
    else:
        world["regions"] = {"area": _region(rng, rng.choice((-1, 1)), (side, other))}
        place = "area"
    doc["subtasks"] = [_put(o["name"], place) for o in objects]


_MAKERS = {
    "bins": _bins, "stack": _stack, "push": _push, "targets": _targets, "region": _in_region,
    "mixed": _mixed, "reach": _reach, "room": _room,
}  # fmt: skip


def kind_of(seed: int) -> str:
    return KINDS[seed % len(KINDS)]


def generate(seed: int) -> dict[str, Any]:
    """The task of ``seed``: a scenario document (the same for the same seed), its kind :func:`kind_of`."""
    kind = kind_of(seed)
    rng = random.Random(f"agreement-{seed}")
    doc = _doc(seed, kind)
    _MAKERS[kind](rng, doc)
    n = len(doc["subtasks"])
    doc["budget"] = {"sim_time_s": 30.0 + 25.0 * n}
    if not doc["disturbances"]:
        del doc["disturbances"]
    return doc


# -- validate and the judge --------------------------------------------------------------------------


def refusal_kind(message: str) -> str:
    """``"reach"``, ``"room"`` or ``"other"``: what a problem's message refuses a task for."""
    if "reach" in message:
        return "reach"
    if "no room" in message:
        return "room"
    return "other"


def removed_objects(doc: dict[str, Any]) -> set[str]:
    return {d["remove"] for d in doc.get("disturbances", []) if "remove" in d}


def judge(scenario: Scenario, objects: dict[str, dict[str, Any]], removed: set[str]) -> list[str]:
    """The postconditions of ``scenario``'s counted subtasks (those binding no object in ``removed``)
    that do not hold with the objects at ``objects`` (``{name: {"position", "orientation",
    "present"}}``, a run's final ``objects``), evaluated by :class:`Senses` from those poses alone:
    released, at rest, contacts unknown (geometry decides). Empty: the goal is reached."""
    config = tabletop_config(scenario.world)
    states: dict[str, BodyState] = {}
    for name in config.names:
        seen = objects.get(name) or {}
        position = seen.get("position")
        orientation = seen.get("orientation") or (0.0, 0.0, 0.0, 1.0)
        present = bool(seen.get("present")) and position is not None
        states[name] = BodyState(
            tuple(position) if position is not None else (0.0, 0.0, -1.0),
            tuple(orientation),
            present=present,
        )
    counted = [s for s in scenario.subtasks if not removed & {v for _, v in s.bindings}]
    wanted = list(dict.fromkeys(label for s in counted for label in s.post))
    senses = Senses(config)
    senses.focus(set(wanted), set())
    conditions, _ = senses.sense(states, config.gripper_start, None)
    return [label for label in wanted if not conditions.get(label, False)]


# -- the runs ----------------------------------------------------------------------------------------

_INDEX: dict[str, LtmIndex] = {}


def _index() -> LtmIndex:
    if "ltm" not in _INDEX:
        report = check_ltms([LTM])
        _INDEX["ltm"] = report.index  # type: ignore[assignment]
    return _INDEX["ltm"]


def check(seed: int, folder: Path, *, checks_off: bool = False) -> tuple[dict[str, Any], Any]:
    """Write the task of ``seed`` into ``folder`` and check it as ``rbt validate --mode sim`` does
    (with the room and reach checks off when ``checks_off``): ``(doc, report)``."""
    doc = generate(seed)
    path = folder / f"agree{seed}.json"
    path.write_text(json.dumps(doc))
    with unchecked.off(reach=checks_off, room=checks_off):
        report = check_scenario(path, builtin_registry(), kind="sim", index=_index())
    return doc, report


def run_task(task: dict[str, Any]) -> dict[str, Any]:
    """Run the task of ``task["seed"]`` in the simulator (``task["checks_off"]``: room and reach off)
    and judge it; plain data in and out (a worker-process entry point)."""
    seed, off = int(task["seed"]), bool(task["checks_off"])
    with tempfile.TemporaryDirectory() as folder:
        doc, report = check(seed, Path(folder), checks_off=off)
        row: dict[str, Any] = {"seed": seed, "kind": kind_of(seed), "checks_off": off}
        if report.errors:
            row.update(outcome="refused", goal=False, unmet=[], message=report.errors[0].message)
            return row
        scenario, index = report.loaded()
        started = time.perf_counter()
        with unchecked.off(reach=off, room=off):
            result, contacts = audit.run_watched(scenario, index, builtin_registry())
        unmet = judge(scenario, result.objects, removed_objects(doc))
    touched = touches(contacts)
    row.update(
        outcome=result.outcome.value,
        tree_goal=result.goal_reached,
        goal=not unmet,
        unmet=unmet,
        touched=touched,
        clean=not unmet and not touched,
        message=result.message,
        sim_time_s=round(result.sim_time_s, 2),
        wall_time_s=round(time.perf_counter() - started, 2),
    )
    return row


def touches(contacts: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """The first tick at which the robot touched each object it did not hold (the contacts audit's
    ``"other"`` events, :class:`rbt_cli.bench.audit.ContactWatch`), in the order they happened."""
    first: dict[str, dict[str, Any]] = {}
    for c in contacts:
        if c["kind"] == "other" and c["object"] not in first:
            keep = ("time", "object", "links", "hand", "skill", "phase", "a")
            first[c["object"]] = {k: c[k] for k in keep}
    return list(first.values())


def _describe(doc: dict[str, Any]) -> str:
    """The task in a line: its objects (shape, size) and subtasks."""

    def one(o: dict[str, Any]) -> str:
        if o.get("shape") == "cylinder":
            return f"{o['name']} (can r{o['radius']} h{o['height']})"
        return f"{o['name']} (box {o.get('size', 0.05)})"

    objects = ", ".join(one(o) for o in doc["world"]["objects"])
    subtasks = "; ".join(s["name"] for s in doc["subtasks"])
    edge = doc["description"].split(f"({kind_of(doc['world']['seed'])}).", 1)[1].strip()
    return f"{objects}: {subtasks}" + (f" ({edge})" if edge else "")


def agreement(seeds: Sequence[int], refusals: int, jobs: int, progress: bool = True) -> dict[str, Any]:
    """The protocol of the module's text over ``seeds``, at most ``refusals`` refusals (the first by
    seed) run with the checks off, on ``jobs`` processes."""
    started = time.perf_counter()
    checked: dict[int, dict[str, Any]] = {}
    with tempfile.TemporaryDirectory() as folder:
        for seed in seeds:
            doc, report = check(seed, Path(folder))
            kinds = sorted({refusal_kind(p.message) for p in report.errors})
            checked[seed] = {
                "seed": seed, "kind": kind_of(seed), "task": _describe(doc), "accepted": not report.errors,
                "refused_for": kinds, "errors": [f"{p.path}: {p.message}" for p in report.errors],
            }  # fmt: skip
    accepted = [s for s, c in checked.items() if c["accepted"]]
    room_reach = [s for s, c in checked.items() if c["refused_for"] and "other" not in c["refused_for"]]
    sampled = room_reach[:refusals]
    tasks = [{"seed": s, "checks_off": False} for s in accepted]
    tasks += [{"seed": s, "checks_off": True} for s in sampled]
    rows: dict[tuple[int, bool], dict[str, Any]] = {}

    def on_result(task: dict[str, Any], row: dict[str, Any]) -> None:
        rows[(row["seed"], row["checks_off"])] = row
        if progress:
            what = "checks off" if row["checks_off"] else "accepted"
            line = (
                f"{len(rows)}/{len(tasks)} seed {row['seed']} ({what}): goal {row['goal']}, {row['outcome']}"
            )
            print(line, file=sys.stderr)

    run_tasks(run_task, tasks, on_result, jobs=jobs)
    runs = [{**checked[s], **rows[(s, False)]} for s in accepted]
    off_runs = [{**checked[s], **rows[(s, True)]} for s in sampled]
    named = ("seed", "kind", "task", "outcome", "message")
    failures = [{**{k: r[k] for k in named}, "unmet": r["unmet"]} for r in runs if not r["goal"]]
    touching = [
        {**{k: r[k] for k in named}, "touched": r["touched"]} for r in runs if r["goal"] and r["touched"]
    ]
    exceptions = [
        {**{k: r[k] for k in named}, "touched": r["touched"], "refused_for": r["errors"]}
        for r in off_runs
        if r["goal"]
    ]
    figures = {
        definition: {
            "accepted_reached_goal": sum(1 for r in runs if r[field]),
            "accepted": len(runs),
            "accepted_success_rate": _rate(sum(1 for r in runs if r[field]), len(runs)),
            "refusals_failing_with_checks_off": sum(1 for r in off_runs if not r[field]),
            "refusals_sampled": len(off_runs),
            "refusal_true_rate": _rate(sum(1 for r in off_runs if not r[field]), len(off_runs)),
        }
        for definition, field in (("goal", "goal"), ("goal_and_clean", "clean"))
    }
    goal = figures["goal"]
    return {
        **provenance.header(FORMAT_VERSION),
        "figure": "agreement",
        "protocol": __doc__.split("Protocol:", 1)[1].split("Figures:", 1)[0].strip() if __doc__ else "",
        "seeds": _span(seeds),
        "refusals_wanted": refusals,
        "jobs": jobs,
        "wall_time_s": round(time.perf_counter() - started, 1),
        "kinds": {k: sum(1 for c in checked.values() if c["kind"] == k) for k in KINDS},
        "accepted": len(runs),
        "refused": len(checked) - len(runs),
        "refused_for_room_or_reach": len(room_reach),
        "definitions": DEFINITIONS,
        "figures": figures,
        "accepted_reached_goal": goal["accepted_reached_goal"],
        "accepted_success_rate": goal["accepted_success_rate"],
        "accepted_success_wanted": WANT_ACCEPTED,
        "tree_and_judge_disagree": [r["seed"] for r in runs if r["tree_goal"] != r["goal"]],
        "refusals_sampled": len(off_runs),
        "refusals_failing_with_checks_off": goal["refusals_failing_with_checks_off"],
        "refusal_true_rate": goal["refusal_true_rate"],
        "refusal_true_wanted": WANT_REFUSED,
        "failures": failures,
        "accepted_touching": touching,
        "exceptions": exceptions,
        "refused_other": [
            {"seed": c["seed"], "kind": c["kind"], "errors": c["errors"]}
            for c in checked.values()
            if "other" in c["refused_for"]
        ],
        "runs": runs,
        "checks_off_runs": off_runs,
    }


def _rate(part: int, whole: int) -> float | None:
    return round(part / whole, 4) if whole else None


def table(result: dict[str, Any]) -> str:
    """The two figures under both definitions (:data:`DEFINITIONS`), side by side, as text."""
    rows: list[tuple[str, ...]] = [("", "goal", "goal and clean", "wanted")]
    for what, part, whole, rate, wanted in (
        ("accepted tasks reaching their goal", "accepted_reached_goal", "accepted", "accepted_success_rate",
         WANT_ACCEPTED),
        ("refusals failing with the checks off", "refusals_failing_with_checks_off", "refusals_sampled",
         "refusal_true_rate", WANT_REFUSED),
    ):  # fmt: skip
        cells = []
        for definition in ("goal", "goal_and_clean"):
            f = result["figures"][definition]
            share = "-" if f[rate] is None else f"{f[rate] * 100:.1f} %"
            cells.append(f"{f[part]}/{f[whole]} = {share}")
        rows.append((what, *cells, f">= {wanted * 100:.0f} %"))
    widths = [max(len(r[i]) for r in rows) for i in range(4)]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip() for r in rows)


def _span(seeds: Sequence[int]) -> str | list[int]:
    """``"0-199"`` for a run of seeds, else the list."""
    s = list(seeds)
    return f"{s[0]}-{s[-1]}" if s and s == list(range(s[0], s[-1] + 1)) else s


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m rbt_cli.bench.agreement",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("-o", "--output", type=Path, required=True)
    parser.add_argument("--seeds", type=int, default=200, help="tasks of seeds 0..N-1 (default 200)")
    parser.add_argument("--refusals", type=int, default=40, help="refusals run with the checks off")
    parser.add_argument("--jobs", type=int, default=2, help="worker processes")
    args = parser.parse_args(argv)
    result = agreement(range(args.seeds), args.refusals, args.jobs)
    result["command"] = " ".join(
        ["python -m rbt_cli.bench.agreement", *(argv if argv is not None else sys.argv[1:])]
    )
    args.output.write_text(json.dumps(result, indent=1) + "\n")
    summary = {
        k: v
        for k, v in result.items()
        if k not in ("runs", "checks_off_runs", "protocol", "machine", "definitions")
    }
    print(json.dumps(summary, indent=1))
    print(table(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
