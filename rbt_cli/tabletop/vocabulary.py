"""The manipulation vocabulary of tabletop worlds (SPEC §5), and how it is sensed.

One home for the decided names that the tree, the scenarios and the worlds all spell, and for what
they mean: the instant world and the simulator both sense through :class:`Senses`, from the state
each keeps of its objects (poses, what is held, what rests, what touches what). Placeholders: ``{a}``
and ``{b}`` name objects, ``{c}`` a container or a region, ``{r}`` a region.

Conditions (sensed, never set by actions). *Released*: out of the grasp and at rest; a finger brushing
past a released object does not take it back (the hand leaving a bin full of objects must not make them
"not in" it for a tick: the tree would go back for them).

- ``{a} picked``: held between the fingers, off its support (the world decides "off": the simulator
  needs 3 cm of clearance).
- ``{a} placed``: at rest on its ``target`` (within ``place_tolerance`` in the plane, its centre within
  :data:`HEIGHT_TOLERANCE` of the target's height), upright, released and touching no part of the robot.
- ``{a} on {b}``: at rest on top of object ``b`` (touching it where the world knows contacts, its
  bottom within :data:`HEIGHT_TOLERANCE` of ``b``'s top, its centre over ``b``'s top face), released.
- ``{a} in {c}``: a container: at rest, its centre inside the inner footprint and below the wall top;
  a region: its whole footprint inside the rectangle, at rest. Released in both cases.
- ``{a} present``: in the scene. ``gripper empty``: nothing is held.

Values (metres; an object not in the scene is :data:`FAR` away):

- ``distance {a}``: the gripper's grasp point to ``a``'s centre (the default stimulus theta).
- ``height {a}``: ``a``'s lowest point above the table top.
- ``distance {a} to target``: ``a``'s centre to its target.
- ``distance {a} to {b}``: ``a``'s centre to where ``{a} on {b}`` / ``{a} in {b}`` would have it: on
  top of object ``b``, on the floor of container ``b`` at its centre, at the centre of region ``b``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Mapping
from collections.abc import Set as AbstractSet
from dataclasses import dataclass

from rbt_cli.ltm.template import compile_pattern
from rbt_cli.tabletop import geometry
from rbt_cli.tabletop.config import WALL, ContainerConfig, TabletopConfig, TabletopObject, tabletop_config
from rbt_cli.worlds.base import Quat, Region, SkillPattern, Vec3, Vocabulary, WorldConfig

PICKED = "{a} picked"
PLACED = "{a} placed"
ON = "{a} on {b}"
IN = "{a} in {c}"
PRESENT = "{a} present"
GRIPPER_EMPTY = "gripper empty"
CONDITIONS = (PICKED, PLACED, ON, IN, PRESENT, GRIPPER_EMPTY)

DISTANCE = "distance {a}"
HEIGHT = "height {a}"
TARGET_DISTANCE = "distance {a} to target"
DISTANCE_TO = "distance {a} to {b}"
VALUES = (DISTANCE, HEIGHT, TARGET_DISTANCE, DISTANCE_TO)

#: The widest object (its narrowest horizontal side, m) the Panda hand grasps: it opens 0.08 m.
GRASP_WIDTH = 0.07
#: The tallest object (m) the hand grasps.
GRASP_HEIGHT = 0.12
#: metres between a resting object's centre and where a condition wants it, vertically
HEIGHT_TOLERANCE = 0.01
#: a value's distance to an object that is not in the scene
FAR = 100.0
#: an object tilted more than this (cosine of 10 degrees) is not resting upright
UPRIGHT_COS = math.cos(math.radians(10.0))


# The labels of one object or pair, spelled by the patterns above (one spelling for each).


def picked(a: str) -> str:
    return PICKED.format(a=a)


def placed(a: str) -> str:
    return PLACED.format(a=a)


def on(a: str, b: str) -> str:
    return ON.format(a=a, b=b)


def in_(a: str, c: str) -> str:
    return IN.format(a=a, c=c)


def present(a: str) -> str:
    return PRESENT.format(a=a)


def distance(a: str) -> str:
    return DISTANCE.format(a=a)


def height(a: str) -> str:
    return HEIGHT.format(a=a)


def target_distance(a: str) -> str:
    return TARGET_DISTANCE.format(a=a)


def distance_to(a: str, b: str) -> str:
    return DISTANCE_TO.format(a=a, b=b)


@dataclass(frozen=True)
class Skill(SkillPattern):
    """A tabletop skill: parameters in ``places`` name a container or a region, those in ``regions`` a
    region (``push {a} into {r}``), those in ``containers`` a container (``drop {a} into {c}``); those
    in ``objects`` an object, as for every world's skills."""

    places: tuple[str, ...] = ()
    regions: tuple[str, ...] = ()
    containers: tuple[str, ...] = ()


SKILLS: tuple[Skill, ...] = (
    Skill("pick {a}", "pick", ("a",), "grasp the object and lift it off its support"),
    Skill("place {a}", "place", ("a",), "put the held object down on its target"),
    Skill("place {a} on {b}", "place_on", ("a", "b"), "put the held object on top of object b"),
    Skill(
        "place {a} in {c}",
        "place_in",
        ("a",),
        "put the held object on a free spot in a container or region",
        places=("c",),
    ),
    Skill(
        "drop {a} into {c}",
        "drop",
        ("a",),
        "let the held object fall onto a free spot of a container, released above its rim",
        containers=("c",),
    ),
    Skill(
        "push {a} into {r}", "push", ("a",), "slide the object along the table into a region", regions=("r",)
    ),
    Skill("retreat", "retreat", (), "raise the hand clear of everything, back to gripper_start"),
)

COLORS: dict[str, tuple[float, float, float, float]] = {
    "red": (0.85, 0.1, 0.1, 1.0),
    "green": (0.1, 0.7, 0.15, 1.0),
    "blue": (0.1, 0.25, 0.9, 1.0),
    "yellow": (0.95, 0.85, 0.1, 1.0),
    "orange": (1.0, 0.5, 0.0, 1.0),
    "purple": (0.55, 0.2, 0.75, 1.0),
    "cyan": (0.0, 0.75, 0.8, 1.0),
    "magenta": (0.9, 0.1, 0.7, 1.0),
    "white": (0.95, 0.95, 0.95, 1.0),
    "black": (0.1, 0.1, 0.1, 1.0),
    "gray": (0.55, 0.55, 0.6, 1.0),
}

_GOALS = tuple((compile_pattern(p), p) for p in (PLACED, ON, IN))


def goal_value(label: str, obj: str) -> str | None:
    """The value that says how far ``obj`` is from postcondition ``label``: ``distance a to target``
    for ``a placed``, ``distance a to b`` for ``a on b`` and ``a in b``; None for other labels."""
    for regex, pattern in _GOALS:
        m = regex.match(label)
        if m is None or m.group("a") != obj:
            continue
        if pattern == PLACED:
            return target_distance(obj)
        return distance_to(obj, m.groupdict().get("b") or m.group("c"))
    return None


def pair_of(label: str) -> tuple[str, str, str] | None:
    """``(a, relation, b)`` of a pair label: ``a on b``, ``a in b``, ``distance a to b`` (relation
    ``"to"``, ``b`` may be the word ``target``); None for any other label. Names are identifiers, so a
    label's words are its parts."""
    w = label.split(" ")
    if len(w) == 3 and w[1] in ("on", "in"):
        return w[0], w[1], w[2]
    if len(w) == 4 and w[0] == "distance" and w[2] == "to":
        return w[1], "to", w[3]
    return None


class Labels(AbstractSet[str]):
    """Every label of the tabletop patterns over one scene, known without listing them: a label is
    parsed by its words (names are identifiers), so membership costs the same for 3 objects or 1,000
    (whose pairs alone are a million labels). Iterating lists them all, in a stable order."""

    def __init__(self, config: TabletopConfig, kind: str) -> None:
        self.kind = kind
        self.names = config.names
        self.objects = frozenset(self.names)
        self.targets = frozenset(o.name for o in config.objects if o.target is not None)
        self.places = config.places
        self.place_set = frozenset(self.places)

    def __contains__(self, label: object) -> bool:
        if not isinstance(label, str):
            return False
        w = label.split(" ")
        objects = self.objects
        if len(w) == 2:
            if self.kind == "condition":
                return label == GRIPPER_EMPTY or (w[0] in objects and (
                    w[1] in ("picked", "present") or (w[1] == "placed" and w[0] in self.targets)
                ))  # fmt: skip
            return w[0] in ("distance", "height") and w[1] in objects
        if label == target_distance(w[1] if len(w) == 4 else ""):
            return self.kind == "value" and w[1] in self.targets
        found = pair_of(label)
        if found is None or found[0] not in objects or (found[1] == "to") != (self.kind == "value"):
            return False
        a, relation, b = found
        if relation == "on":
            return b in objects and b != a
        if relation == "in":
            return b in self.place_set
        return (b in objects and b != a) or b in self.place_set

    def __iter__(self) -> Iterator[str]:
        names, places = self.names, self.places
        if self.kind == "condition":
            yield GRIPPER_EMPTY
        for a in names:
            if self.kind == "condition":
                yield from (picked(a), present(a))
                if a in self.targets:
                    yield placed(a)
                yield from (on(a, b) for b in names if b != a)
                yield from (in_(a, c) for c in places)
            else:
                yield from (distance(a), height(a))
                if a in self.targets:
                    yield target_distance(a)
                yield from (distance_to(a, b) for b in names if b != a)
                yield from (distance_to(a, c) for c in places)

    def __len__(self) -> int:
        n = len(self.names)
        per_object = 2 + (n - 1) + len(self.places)
        return (1 if self.kind == "condition" else 0) + n * per_object + len(self.targets)


def vocabulary(world: WorldConfig) -> Vocabulary:
    """What a tabletop world of ``world`` senses and serves: every label of the patterns above, each
    placeholder bound to what it may name (``{a} placed`` only for objects with a target), as
    :class:`Labels` (not listed: a scene of N objects has N² pair labels); an object's presence is
    ``{a} present``, its goal's distance :func:`goal_value`, and a skill's ``{c}`` / ``{r}`` must name
    a container or region / a region of the scene."""
    config = tabletop_config(world)
    places, regions = config.places, tuple(config.regions)
    containers = tuple(c.name for c in config.containers)

    def skill_problem(skill: SkillPattern, params: Mapping[str, str]) -> str:
        if not isinstance(skill, Skill):
            return ""
        for p in skill.places:
            if params.get(p) not in places:
                known = ", ".join(places) or "none"
                return (
                    f"no container or region '{params.get(p)}' in the world (containers and regions: {known})"
                )
        for p in skill.containers:
            if params.get(p) not in containers:
                known = ", ".join(containers) or "none"
                kind = "a region, not a container" if params.get(p) in places else "not a container"
                return f"'{params.get(p)}' is {kind} of the world (containers: {known})"
        for p in skill.regions:
            if params.get(p) not in regions:
                known = ", ".join(regions) or "none"
                kind = "a container, not a region" if params.get(p) in places else "not a region"
                return f"'{params.get(p)}' is {kind} of the world (regions: {known})"
        return ""

    return Vocabulary(
        Labels(config, "condition"),
        Labels(config, "value"),
        SKILLS,
        config.names,
        presence=present,
        goal_value=goal_value,
        skill_problem=skill_problem,
        names={
            "objects": config.names,
            "containers": containers,
            "regions": regions,
        },
    )


# -- sensing ---------------------------------------------------------------------------------------------


@dataclass
class BodyState:
    """What a world knows of one object at one instant. ``lifted``: held and off its support (the world's
    own test). ``contacts``: the names of the objects and containers it touches, or None where the
    world does not know contacts (the instant world: geometry alone decides)."""

    position: Vec3
    orientation: Quat = (0.0, 0.0, 0.0, 1.0)
    present: bool = True
    held: bool = False
    lifted: bool = False
    at_rest: bool = True
    touches_robot: bool = False
    contacts: frozenset[str] | None = None


class Senses:
    """The conditions and values of SPEC §5 for one configured scene, from its bodies' states.

    Every label is formatted once, here; :meth:`sense` is plain loops over prepared tuples (it runs on
    every tick)."""

    def __init__(self, config: TabletopConfig) -> None:
        self.config = config
        self.table = config.table_height
        self.tolerance = config.place_tolerance
        objs = config.objects
        self.objects = {o.name: o for o in objs}
        self._per_object = [
            (o, picked(o.name), present(o.name), placed(o.name) if o.target is not None else None,
             distance(o.name), height(o.name), target_distance(o.name) if o.target is not None else None)
            for o in objs
        ]  # fmt: skip
        # the pair entries: those focus() names, or (made at the first sense without a focus) every pair
        self._on: list[tuple[TabletopObject, TabletopObject, str, str]] | None = None
        self._containers: list[
            tuple[TabletopObject, Region, float, float, str, str, tuple[float, float]]
        ] = []
        self._regions: list[tuple[TabletopObject, Region, str, str, tuple[float, float]]] = []

    def _every_pair(self) -> None:
        objs, config = self.config.objects, self.config
        self._pairs(
            [(a, b) for a in objs for b in objs if a is not b],
            [(a, c) for a in objs for c in config.containers],
            [(a, n, r) for a in objs for n, r in config.regions.items()],
        )

    def _pairs(
        self,
        on_pairs: list[tuple[TabletopObject, TabletopObject]],
        in_containers: list[tuple[TabletopObject, ContainerConfig]],
        in_regions: list[tuple[TabletopObject, str, Region]],
    ) -> None:
        """The pair entries :meth:`sense` loops over, labels formatted once."""
        table = self.table
        self._on = [(a, b, on(a.name, b.name), distance_to(a.name, b.name)) for a, b in on_pairs]
        self._containers = [
            (a, geometry.container_inner(c), table + c.size[2], table + WALL, in_(a.name, c.name),
             distance_to(a.name, c.name), geometry.centre_of(geometry.container_inner(c)))
            for a, c in in_containers
        ]  # fmt: skip
        self._regions = [
            (a, r, in_(a.name, n), distance_to(a.name, n), geometry.centre_of(r)) for a, n, r in in_regions
        ]

    def focus(self, conditions: AbstractSet[str], values: AbstractSet[str]) -> None:
        """Sense only these of the pair labels (``{a} on {b}``, ``{a} in {c}``, ``distance {a} to {b}``):
        a scene of N objects has N² of them, and a run reads a few. The per-object labels (``{a}
        picked``, ``{a} placed``, ``{a} present``, ``gripper empty``, ``distance {a}``, ``height {a}``,
        ``distance {a} to target``) are always sensed. Labels are parsed by their words (names are
        identifiers); those that are not pair labels of this scene are ignored."""
        objects, config = self.objects, self.config
        on_pairs: dict[tuple[str, str], None] = {}
        in_pairs: dict[tuple[str, str], None] = {}
        for label in (*conditions, *values):
            found = pair_of(label)
            if found is not None and found[0] in objects and label != target_distance(found[0]):
                a, relation, b = found
                on_object = relation == "on" or (relation == "to" and b in objects)
                (on_pairs if on_object else in_pairs).setdefault((a, b))
        self._pairs(
            [(objects[a], objects[b]) for a, b in on_pairs if b in objects and a != b],
            [(objects[a], c) for a, n in in_pairs if (c := config.container(n)) is not None],
            [(objects[a], n, config.regions[n]) for a, n in in_pairs if n in config.regions],
        )

    def sense(
        self,
        states: Mapping[str, BodyState],
        gripper: Vec3,
        holding: str | None,
        contacts: Callable[[str], frozenset[str]] | None = None,
    ) -> tuple[dict[str, bool], dict[str, float]]:
        """``(conditions, values)`` of one instant. ``contacts(name)``: what an object touches, asked
        only where geometry alone does not decide (a world that knows contacts but reads them lazily);
        otherwise each state's own ``contacts`` (None: geometry alone)."""
        cond: dict[str, bool] = {GRIPPER_EMPTY: holding is None}
        val: dict[str, float] = {}
        table, tol = self.table, self.tolerance
        # released: out of the grasp (a finger brushing past does not take it back), at rest; placed
        # also wants no part of the robot touching it (the paper's condition, kept as it was)
        settled: dict[str, bool] = {}  # in the scene, released, at rest
        rest: dict[str, bool] = {}  # settled and upright: may be on something
        half: dict[str, float] = {}
        for o, k_picked, k_present, k_placed, k_dist, k_height, k_target in self._per_object:
            name = o.name
            s = states[name]
            here = s.present
            cond[k_present] = here
            cond[k_picked] = here and s.lifted
            still = settled[name] = here and not s.held and s.at_rest
            q = s.orientation
            if q[0] * q[0] + q[1] * q[1] < geometry.UNTILTED:  # about the vertical only: most objects, ticks
                h = o.dims[2] / 2
                upright = rest[name] = still
            else:
                h = geometry.vertical_half(o, q)
                upright = rest[name] = still and geometry.upright(q, UPRIGHT_COS) >= 0
            half[name] = h
            p = s.position
            val[k_dist] = math.dist(gripper, p) if here else FAR
            val[k_height] = p[2] - h - table if here else FAR
            if k_placed is not None and k_target is not None and o.target is not None:
                t = o.target
                near = math.hypot(p[0] - t[0], p[1] - t[1]) <= tol and abs(p[2] - t[2]) <= HEIGHT_TOLERANCE
                cond[k_placed] = upright and near and not s.touches_robot
                val[k_target] = math.dist(p, t) if here else FAR
        on_pairs = self._on
        if on_pairs is None:  # nobody said which pairs: all of them (fine for a few objects)
            self._every_pair()
            on_pairs = self._on or []
        for a, b, k_on, k_dist in on_pairs:
            sa, sb = states[a.name], states[b.name]
            if not (sa.present and sb.present):
                cond[k_on], val[k_dist] = False, FAR
                continue
            pa, pb = sa.position, sb.position
            top = pb[2] + half[b.name]
            val[k_dist] = math.dist(pa, (pb[0], pb[1], top + half[a.name]))
            cond[k_on] = (
                rest[a.name]
                and abs(pa[2] - half[a.name] - top) <= HEIGHT_TOLERANCE
                and geometry.over_top(b, pb, geometry.yaw_of(sb.orientation), (pa[0], pa[1]))
                and (
                    b.name in contacts(a.name)
                    if contacts is not None
                    else sa.contacts is None or b.name in sa.contacts
                )
            )
        for a, inner, wall_top, floor, k_in, k_dist, centre in self._containers:
            s = states[a.name]
            if not s.present:
                cond[k_in], val[k_dist] = False, FAR
                continue
            p = s.position
            val[k_dist] = math.dist(p, (centre[0], centre[1], floor + half[a.name]))
            cond[k_in] = settled[a.name] and geometry.inside(inner, p) and floor < p[2] < wall_top
        for a, region, k_in, k_dist, centre in self._regions:
            s = states[a.name]
            if not s.present:
                cond[k_in], val[k_dist] = False, FAR
                continue
            p = s.position
            val[k_dist] = math.dist(p, (centre[0], centre[1], table + half[a.name]))
            whole = geometry.within(geometry.footprint(a, p, geometry.yaw_of(s.orientation)), region)
            cond[k_in] = settled[a.name] and whole
        return cond, val
