"""What the subtasks ask of the world, checked against its objects before any physics: the action
labels each subtask's compiled plan uses (its template, bound), matched against the tabletop skills
of SPEC §5, and its postconditions.

- ``pick {a}`` of an object too wide or too tall for the hand;
- ``place {a}`` of an object without a target; ``place {a} on {b}`` on itself, or on an object whose
  top is smaller than ``a`` (also ``{a} on {b}`` postconditions); ``push {a} into {c}`` of a container;
- more objects bound for a container or region (``{a} in {c}`` postconditions, ``place {a} in {c}``,
  ``push {a} into {r}``) than fit, where the world kind reaches: packed as the worlds find free spots
  (:func:`geometry.free_spot`); an object that starts there takes its room and needs no spot, unless a
  subtask takes it out (bound for another place, placed on a target outside, or on another object);
- a ``push {a} into {r}`` none of whose straight pushes to a free spot of ``r`` is clear of what
  stands on the table (:func:`places.in_the_way`: the object or the hand would carry it along or knock
  it over): an error at the subtask naming what is in the way, unless its preconditions wait for that
  to be moved;
- a target overlapping another object's start position: an error when no subtask picks or pushes
  that object, a warning when one does (it must leave first);
- conditions inside the plan that name an object on itself, or ``{a} placed`` without a target.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Iterator, Sequence
from collections.abc import Set as AbstractSet

from rbt_cli.errors import Problem
from rbt_cli.ltm.template import compile_pattern
from rbt_cli.scenario.subtasks import listed
from rbt_cli.tabletop import geometry, places, vocabulary
from rbt_cli.tabletop.config import WALL, TabletopConfig, TabletopObject
from rbt_cli.tabletop.geometry import fmt
from rbt_cli.tabletop.scene import MAX_NAMED, Near, resting_problem
from rbt_cli.tabletop.subtasks import condition_problem
from rbt_cli.tree.instantiate import PlanNode
from rbt_cli.tree.spec import SubtaskSpec
from rbt_cli.worlds.base import Region, SkillPattern, Vec3

GRASP_WIDTH, GRASP_HEIGHT = vocabulary.GRASP_WIDTH, vocabulary.GRASP_HEIGHT
EPS = 1e-6


def _leaves(node: PlanNode) -> Iterator[PlanNode]:
    stack = [node]
    while stack:
        n = stack.pop()
        if n.kind in ("action", "condition"):
            yield n
        stack.extend(reversed(n.children))


def skill_of(label: str, world: TabletopConfig) -> tuple[SkillPattern, dict[str, str]] | None:
    """The tabletop skill action ``label`` asks for, with its parameters (objects naming objects,
    places naming containers or regions); None for any other label."""
    names, places = world.indices, set(world.places)
    for skill in vocabulary.SKILLS:
        m = compile_pattern(skill.pattern).match(label)
        if m is None:
            continue
        params = m.groupdict()
        if all(params[k] in names for k in skill.objects) and all(
            params[k] in places for k in (*skill.places, *skill.regions, *skill.containers)
        ):
            return skill, params
    return None


def fits_on(a: TabletopObject, b: TabletopObject) -> bool:
    """Whether ``a``'s footprint fits on ``b``'s top face (some turn of ``a`` will do)."""
    if b.shape == "cylinder":
        reach = a.dims[0] if a.shape == "cylinder" else math.hypot(a.dims[0], a.dims[1])
        return reach <= b.dims[0] + EPS
    if a.shape == "cylinder":
        return a.dims[0] <= b.width + EPS
    lo_a, hi_a = sorted(a.dims[:2])
    lo_b, hi_b = sorted(b.dims[:2])
    return lo_a <= lo_b + EPS and hi_a <= hi_b + EPS


class _Tasks:
    def __init__(self, shown: str, world: TabletopConfig) -> None:
        self.shown, self.world = shown, world
        self.errors: list[Problem] = []
        #: place -> the objects bound for it, in the order the subtasks name them
        self.bound: dict[str, dict[str, None]] = {c: {} for c in world.places}
        #: object -> the first subtask whose plan picks or pushes it
        self.moved: dict[str, str] = {}
        #: the objects some subtask's postcondition wants on their targets
        self.placed: set[str] = set()
        #: (a, b): some subtask puts a on b
        self.stacked: set[tuple[str, str]] = set()
        #: place -> the objects a subtask drops into it (let go above the rim: no room for the hand)
        self.dropped: dict[str, set[str]] = {c: set() for c in world.places}
        #: region -> the objects a subtask pushes into it (slid in: no room for the hand, more from the edges)
        self.pushed: dict[str, set[str]] = {c: set() for c in world.places}
        #: (i, subtask, a, r): subtask i's plan pushes a into region r
        self.pushes: list[tuple[int, SubtaskSpec, str, str]] = []

    def err(self, node: str, where: str, message: str) -> None:
        self.errors.append(Problem(self.shown, node, where, message))

    @functools.cached_property
    def below(self) -> dict[str, list[tuple[int, TabletopObject, Vec3]]]:
        """Object -> the targets whose tops may hold its target (:meth:`Near.tops_of`, all asked
        together): what :func:`_target_below` decides on."""
        aimed = [
            (i, o, o.target)
            for i, o in enumerate(self.world.objects)
            if o.target is not None and all(math.isfinite(v) for v in o.target)
        ]
        tops = Near(aimed).tops_of(
            [(-1, t[2] - o.height / 2, t) for _, o, t in aimed], vocabulary.HEIGHT_TOLERANCE
        )
        out: dict[str, list[tuple[int, TabletopObject, Vec3]]] = {}
        for (_, o, _), found in zip(aimed, tops, strict=True):
            out.setdefault(o.name, found)
        return out

    def subtask(self, i: int, spec: SubtaskSpec, plan: PlanNode | None) -> None:
        world, where = self.world, f"subtasks[{i}]"
        stacks: dict[tuple[str, str], None] = {}
        said: set[str] = set()
        for node in _leaves(plan) if plan is not None else ():
            if node.kind == "condition":
                if node.name in spec.post or node.name in spec.pre:
                    continue  # reported at its place in "pre" or "post"
                problem = condition_problem(node.name, world)
                if problem is not None and problem not in said:
                    said.add(problem)
                    self.err(spec.name, where, f"{problem} (in template '{spec.template}')")
                continue
            found = skill_of(node.name, world)
            if found is None:
                continue
            skill, params = found
            if skill.verb in ("pick", "push"):
                self.moved.setdefault(params["a"], spec.name)
                self.own_pre(i, spec, node.name, skill.verb, params["a"], said)
            if skill.verb == "push" and world.container(params["r"]) is None:
                self.pushes.append((i, spec, params["a"], params["r"]))
            message = self.action(skill, params, stacks, spec.pre)
            if message is not None and message not in said:
                said.add(message)
                self.err(spec.name, where, message)
        names = world.indices
        for label in spec.post:
            m = compile_pattern(vocabulary.ON).match(label)
            # (an object on itself is the postcondition's own error)
            if (
                m is not None
                and m.group("a") != m.group("b")
                and m.group("a") in names
                and m.group("b") in names
            ):
                stacks.setdefault((m.group("a"), m.group("b")))
            m = compile_pattern(vocabulary.IN).match(label)
            if m is not None and m.group("a") in names and m.group("c") in self.bound:
                self.bound[m.group("c")].setdefault(m.group("a"))
            m = compile_pattern(vocabulary.PLACED).match(label)
            if m is not None and m.group("a") in names:
                self.placed.add(m.group("a"))
        self.stacked.update(stacks)
        for a, b in stacks:
            oa, ob = world.object(a), world.object(b)
            if not fits_on(oa, ob):
                top = geometry.outline(ob)
                message = f"puts '{a}' ({geometry.outline(oa)}) on '{b}', whose top ({top}) is smaller"
                self.err(spec.name, where, message)

    def own_pre(self, i: int, spec: SubtaskSpec, action: str, verb: str, x: str, said: set[str]) -> None:
        """A precondition of the subtask that its own ``pick``/``push`` of ``x`` makes false: ``Y on x``
        (the pick carries Y: an error), ``gripper empty`` for a pick, or ``x placed``/``x on B``/``x in
        C`` (x is lifted: warnings). The preconditions are checked at every tick of its subtree."""
        for j, lbl in enumerate(spec.pre):
            where = f"subtasks[{i}].pre[{j}]"
            m = compile_pattern(vocabulary.ON).match(lbl)
            if m is not None and m.group("b") == x and m.group("a") != x:
                y = m.group("a")
                message = (
                    f"'{action}' moves '{x}' while its precondition '{lbl}' keeps '{y}' on it: that would "
                    f"carry '{y}' along or knock it off (put '{x}' in place before '{y}' goes on it, or drop "
                    "the precondition)"
                )
                if message not in said:
                    said.add(message)
                    self.err(spec.name, where, message)
                continue
            if verb != "pick":
                continue
            about_x = any(
                (m := compile_pattern(p).match(lbl)) is not None and m.group("a") == x
                for p in (vocabulary.PLACED, vocabulary.ON, vocabulary.IN)
            )
            if lbl == vocabulary.GRIPPER_EMPTY or about_x:
                message = (
                    f"'{lbl}' is made false by its own '{action}': the preconditions are checked at every "
                    "tick while the subtask runs, so its subtree fails as soon as it picks (drop it from pre)"
                )
                if message not in said:
                    said.add(message)
                    self.errors.append(Problem(self.shown, spec.name, where, message, severity="warning"))

    def action(
        self,
        skill: SkillPattern,
        params: dict[str, str],
        stacks: dict[tuple[str, str], None],
        pre: Sequence[str],
    ) -> str | None:
        """What is wrong with one skill a subtask uses (``pre``: the subtask's preconditions), if anything."""
        world = self.world
        a = params.get("a", "")
        if skill.verb == "pick":
            o = world.object(a)
            if o.width > GRASP_WIDTH + EPS:
                limit = f"the hand grasps at most {GRASP_WIDTH} m (push it instead)"
                return f"picks '{a}', {o.width:.3f} m wide: {limit}"
            if o.height > GRASP_HEIGHT + EPS:
                limit = f"the hand grasps objects at most {GRASP_HEIGHT} m tall"
                return f"picks '{a}', {o.height:.3f} m tall: {limit}"
        elif skill.verb == "place":
            if world.object(a).target is None:
                give = f"world.objects[{world.indices[a]}].target"
                return f"places '{a}' on its target, but it has none (give {give})"
            below = _target_below(world, self.below.get(a, []), a)
            if below is not None and vocabulary.placed(below) not in pre:
                return (
                    f"places '{a}' on its target, which rests on '{below}''s target: '{below}' must be "
                    f'placed first (add "pre": ["{below} placed"])'
                )
        elif skill.verb == "place_on":
            b = params["b"]
            if a == b:
                return f"places '{a}' on itself"
            stacks.setdefault((a, b))
        elif skill.verb in ("place_in", "drop"):
            self.bound[params["c"]].setdefault(a)
            if skill.verb == "drop":
                self.dropped[params["c"]].add(a)
        elif skill.verb == "push":
            r = params["r"]
            if world.container(r) is not None:
                return f"pushes '{a}' into container '{r}': push goes into a region (place '{a}' in it)"
            self.bound[r].setdefault(a)
            self.pushed[r].add(a)
        return None

    def capacity(self, accept: Callable[[TabletopConfig, Vec3], bool] | None = None) -> None:
        """More objects bound for a container or region than fit on its floor (where ``accept``, the
        world kind's reach, holds): an error at the place. An object that starts there counts as
        taking its room, not as needing a spot: its goal holds already."""
        world = self.world
        for place, names in self.bound.items():
            if not names:
                continue
            container = world.container(place)
            area = places.area(world, place)[0]
            if container is not None:
                where = f"world.containers[{world.containers.index(container)}]"
            else:
                where = f"world.regions.{place}"
            inside = [o for o in world.objects if o.present and geometry.within(geometry.footprint(o), area)]
            there = {o.name for o in inside}
            stays = [
                o for o in inside if o.name in names or not self.leaves(o, place, area, there | set(names))
            ]
            occupied = [places.resting(o, o.position, o.yaw) for o in stays]
            if container is not None:  # '{a} in {c}' wants the centre below the wall top
                for n in names:
                    o = world.object(n)
                    wall = container.size[2]
                    if WALL + o.height / 2 >= wall:
                        message = (
                            f"'{n}' ({o.height:.3f} m tall) resting on its floor has its centre "
                            f"{WALL + o.height / 2:.3f} m up, not below the {wall:.3f} m wall top: it can "
                            f"never be 'in {place}' (the walls must be over {WALL + o.height / 2:.3f} m)"
                        )
                        self.err(place, f"{where}.size", message)
            to_go = [n for n in names if n not in there]
            objects = [world.object(n) for n in to_go]
            kind_reach = None if accept is None else functools.partial(accept, world)
            # as the worlds find spots, one after another; one that does not fit is skipped
            dropped, pushed, slack = self.dropped[place], self.pushed[place], places.SETTLE_ERROR
            found = places.pack(
                world,
                objects,
                place,
                occupied,
                reach=False,
                accept=kind_reach,
                dropped=dropped,
                pushed=pushed,
                slack=slack,
            )
            left = [n for n, f in zip(to_go, found, strict=True) if f is None]
            if left:
                fit = len(to_go) - len(left)
                bound = "1 object is" if len(to_go) == 1 else f"{len(to_go)} objects are"
                said = "fits" if fit == 1 else "fit"
                already = (
                    f" besides {listed(sorted(there & set(names)))}, there already"
                    if there & set(names)
                    else ""
                )
                others = [o.name for o in stays if o.name not in names]
                beside = (
                    f" beside {listed(others)}, which {'starts' if len(others) == 1 else 'start'} there and "
                    "no subtask takes out"
                    if others
                    else ""
                )
                free = places.pack(
                    world, objects, place, occupied, reach=False, dropped=dropped, pushed=pushed, slack=slack
                )
                if all(f is not None for f in free):  # room enough: the reach is what leaves them out
                    spot = free[to_go.index(left[0])]
                    assert spot is not None
                    yaw = None if left[0] in pushed else spot.yaw  # a push chooses its own yaw
                    why = places.reach_problem(world, spot.centre, yaw) or "outside the world's reach"
                    reason = (
                        f" within the robot's reach{beside}: no room left for {listed(left)} (where "
                        f"{left[0]} would go, {fmt(spot.centre)}, is {why})"
                    )
                else:
                    size = _too_small(world, place, objects, occupied, dropped, pushed)
                    reason = f"{beside}: no room left for {listed(left)} ({size})"
                message = f"{bound} bound for it ({listed(to_go)}){already}, but only {fit} {said}{reason}"
                self.err(place, where, message)

    def sweeps(self) -> None:
        """A push whose straight line from the object's start to every free spot of its region meets
        something standing (:func:`places.in_the_way`: the object or the hand would carry it along or
        knock it over): an error at the subtask, naming what is in the way of the nearest spot. What the
        subtask waits for (its preconditions put it in a place, on another or on its target) is gone by
        then; walls are named by their container."""
        world = self.world
        for i, spec, a, r in self.pushes:
            o = world.object(a)
            waited = {
                m.group("a")
                for lbl in spec.pre
                for p in (vocabulary.PLACED, vocabulary.ON, vocabulary.IN)
                if (m := compile_pattern(p).match(lbl)) is not None
            }
            stay = [q for q in world.objects if q.present and q.name != a and q.name not in waited]
            bodies = [(q.name, places.resting(q, q.position, q.yaw)) for q in stay]
            around = places.standing(world, ()) + bodies
            region = world.regions[r]
            occupied = [
                ob
                for q, (_, ob) in zip(stay, bodies, strict=True)
                if geometry.inside(region, q.position) or places.overlaps(region, ob.footprint)
            ]
            args = (world, o, r, occupied, o.position, o.yaw)
            if places.push_spot(*args, reach=False, around=around) is not None:
                continue
            nearest = places.push_spot(*args, reach=False)
            if nearest is None:
                continue  # no room at all: the capacity check says so
            names = list(
                dict.fromkeys(places.in_the_way(world, o, o.position, o.yaw, nearest.centre, around))
            )
            moved = [n for n in names if n in self.moved]
            hint = (
                f"make it wait until {listed(moved)} {'has' if len(moved) == 1 else 'have'} been moved "
                f"('{self.moved[moved[0]]}' moves {moved[0]}: add its postcondition to \"pre\")"
                if moved
                else f"move {listed(names)} out of the way, or start '{a}' where its push is clear"
            )
            message = (
                f"pushes '{a}' from {fmt(o.position)} into '{r}', but no free spot there is clear of what "
                f"stands on the table along a straight push: toward the nearest, {fmt(nearest.centre)}, "
                f"'{a}' or the hand would meet {listed([repr(n) for n in names])} ({hint})"
            )
            self.err(spec.name, f"subtasks[{i}]", message)

    def leaves(self, o: TabletopObject, place: str, area: Region, here: set[str]) -> bool:
        """Whether a subtask takes ``o`` (starting in ``place``) out of it: bound for another place, on
        its target outside ``area``, or on an object not in ``place`` (``here``: those starting in it or
        bound for it)."""
        if any(o.name in names for other, names in self.bound.items() if other != place):
            return True
        if o.name in self.placed and o.target is not None and not geometry.inside(area, o.target):
            return True
        return any(b not in here for a, b in self.stacked if a == o.name)

    def blocked_targets(self) -> None:
        """A target that overlaps another object's start position: an error when no subtask moves that
        object, a warning when one does (it must leave first)."""
        world = self.world
        starts = Near([(i, o, o.position) for i, o in enumerate(world.objects) if o.present])
        aimed = [(i, o, o.target) for i, o in enumerate(world.objects) if o.target is not None]
        overlaps = dict(
            zip([i for i, _, _ in aimed], starts.overlaps_of(aimed, limit=MAX_NAMED), strict=True)
        )
        lifted = [(i, o, t) for i, o, t in aimed if resting_problem(world, o, t, ()) is not None]
        queries = [(i, t[2] - o.height / 2, t) for i, o, t in lifted]
        tops = dict(
            zip(
                [i for i, _, _ in lifted],
                starts.tops_of(queries, vocabulary.HEIGHT_TOLERANCE + EPS),
                strict=True,
            )
        )
        for i, o in enumerate(world.objects):
            if o.target is None:
                continue
            t = o.target
            if i in tops:  # not on the table or a floor: on objects?
                under = [
                    q.name
                    for _, q, at in tops[i]
                    if abs(t[2] - o.height / 2 - at[2] - q.height / 2) <= vocabulary.HEIGHT_TOLERANCE + EPS
                    and geometry.over_top(q, at, q.yaw, (t[0], t[1]))
                ]
                if under and all(n in self.moved for n in under):
                    message = (
                        f"{fmt(t)} rests on '{under[0]}' at its start, which '{self.moved[under[0]]}' moves "
                        f"away: then the target is in the air (give '{o.name}' a target on the table)"
                    )
                    self.err(o.name, f"world.objects[{i}].target", message)
            count, found = overlaps[i]
            if not count:
                continue
            _, q, at = found[0]
            where = f"world.objects[{i}].target"
            if q.name not in self.moved:
                message = (
                    f"{fmt(o.target)} overlaps '{q.name}' at its start {fmt(at)}, and no subtask moves "
                    f"'{q.name}': give '{o.name}' another target"
                )
                self.err(o.name, where, message)
            else:
                message = (
                    f"{fmt(o.target)} overlaps '{q.name}' at its start {fmt(at)}: '{q.name}' must leave "
                    f"first ('{self.moved[q.name]}' moves it; make placing '{o.name}' wait for that)"
                )
                self.errors.append(Problem(self.shown, o.name, where, message, severity="warning"))


def _too_small(
    world: TabletopConfig,
    place: str,
    objects: Sequence[TabletopObject],
    occupied: Sequence[places.Obstacle],
    dropped: AbstractSet[str],
    pushed: AbstractSet[str],
) -> str:
    """How big ``place`` would have to be for ``objects`` to fit beside ``occupied``, in words."""
    area = places.area(world, place)[0]
    w, h = area.high[0] - area.low[0], area.high[1] - area.low[1]
    container = world.container(place)
    what = "its inner floor" if container is not None else "it"
    size = places.needed(world, objects, place, occupied, dropped, pushed)
    if size is None:
        return f"{what} is {w:.3f} x {h:.3f} m; {places.GROW_LIMIT:.0f} m more each way would not do"
    need = f"{what} is {w:.3f} x {h:.3f} m and would have to be at least {size[0]:.3f} x {size[1]:.3f} m"
    if container is None:
        return need
    outer = (size[0] + 2 * WALL, size[1] + 2 * WALL, container.size[2])
    return f"{need}, a container of size {fmt(outer)}, with room for the fingers and the palm"


def _target_below(
    world: TabletopConfig, candidates: Sequence[tuple[int, TabletopObject, Vec3]], a: str
) -> str | None:
    """The first object whose target ``a``'s target rests on (a stack of targets), if any, of the
    ``candidates`` (:attr:`_Tasks.below`: the targets around it, by index)."""
    oa = world.object(a)
    t = oa.target
    if t is None or not all(math.isfinite(v) for v in t):
        return None
    for _, ob, tb in candidates:
        if ob.name == a:
            continue
        touching = abs((t[2] - oa.height / 2) - (tb[2] + ob.height / 2)) <= vocabulary.HEIGHT_TOLERANCE
        if touching and geometry.over_top(ob, tb, ob.yaw, (t[0], t[1])):
            return ob.name
    return None


def check_tasks(
    shown: str,
    world: TabletopConfig,
    subtasks: Sequence[SubtaskSpec],
    plans: Sequence[PlanNode | None],
    accept: Callable[[TabletopConfig, Vec3], bool] | None = None,
) -> list[Problem]:
    """Every problem of what the subtasks ask of ``world`` (see the module's text), located at the
    subtask (``subtasks[i]``) or at the container or region; warnings have severity "warning".
    ``plans``: each subtask's compiled plan, None where its template does not compile (building the
    RBT reports it: it is skipped here). ``accept``: the world kind's reach (free spots only where it
    holds)."""
    checker = _Tasks(shown, world)
    for i, (spec, plan) in enumerate(zip(subtasks, plans, strict=True)):
        checker.subtask(i, spec, plan)
    checker.capacity(accept)
    checker.sweeps()
    checker.blocked_targets()
    return checker.errors
