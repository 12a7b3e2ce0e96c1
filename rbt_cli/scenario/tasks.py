"""What the subtasks ask of the world, checked against its objects before any physics: the action
labels each subtask's compiled plan uses (its template, bound), matched against the tabletop skills
of SPEC §5, and its postconditions.

- ``pick {a}`` of an object too wide or too tall for the hand;
- ``place {a}`` of an object without a target; ``place {a} on {b}`` on itself, or on an object whose
  top is smaller than ``a`` (also ``{a} on {b}`` postconditions); ``push {a} into {c}`` of a container;
- more objects bound for a container or region (``{a} in {c}`` postconditions, ``place {a} in {c}``,
  ``push {a} into {r}``) than fit: packed as the worlds find free spots (:func:`geometry.pack`);
- conditions inside the plan that name an object on itself, or ``{a} placed`` without a target.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence

from rbt_cli.errors import InstantiationError, Problem
from rbt_cli.ltm.model import LtmIndex
from rbt_cli.ltm.template import compile_pattern
from rbt_cli.scenario.subtasks import condition_problem, listed
from rbt_cli.scenario.world import within
from rbt_cli.tree.instantiate import Instantiator, PlanNode
from rbt_cli.tree.spec import SubtaskSpec
from rbt_cli.worlds import geometry, tabletop
from rbt_cli.worlds.base import WALL, ObjectConfig, Region, SkillPattern, WorldConfig

GRASP_WIDTH, GRASP_HEIGHT = tabletop.GRASP_WIDTH, tabletop.GRASP_HEIGHT
REGION_ROOM = geometry.REGION_ROOM
EPS = 1e-6


def _leaves(node: PlanNode) -> Iterator[PlanNode]:
    stack = [node]
    while stack:
        n = stack.pop()
        if n.kind in ("action", "condition"):
            yield n
        stack.extend(reversed(n.children))


def skill_of(label: str, world: WorldConfig) -> tuple[SkillPattern, dict[str, str]] | None:
    """The tabletop skill action ``label`` asks for, with its parameters (objects naming objects,
    places naming containers or regions); None for any other label."""
    names, places = set(world.names), set(world.places)
    for skill in tabletop.SKILLS:
        m = compile_pattern(skill.pattern).match(label)
        if m is None:
            continue
        params = m.groupdict()
        if all(params[k] in names for k in skill.objects) and all(
            params[k] in places for k in (*skill.places, *skill.regions)
        ):
            return skill, params
    return None


def _dims(o: ObjectConfig) -> str:
    if o.shape == "cylinder":
        return f"{o.dims[0]:.3f} m across"
    return f"{o.dims[0]:.3f} x {o.dims[1]:.3f} m"


def fits_on(a: ObjectConfig, b: ObjectConfig) -> bool:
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
    def __init__(self, shown: str, world: WorldConfig) -> None:
        self.shown, self.world = shown, world
        self.errors: list[Problem] = []
        #: place -> the objects bound for it, in the order the subtasks name them
        self.bound: dict[str, dict[str, None]] = {c: {} for c in world.places}

    def err(self, node: str, where: str, message: str) -> None:
        self.errors.append(Problem(self.shown, node, where, message))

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
            message = self.action(skill, params, stacks, spec.pre)
            if message is not None and message not in said:
                said.add(message)
                self.err(spec.name, where, message)
        names = set(world.names)
        for label in spec.post:
            m = compile_pattern(tabletop.ON).match(label)
            # (an object on itself is the postcondition's own error)
            if m is not None and m.group("a") != m.group("b") and {m.group("a"), m.group("b")} <= names:
                stacks.setdefault((m.group("a"), m.group("b")))
            m = compile_pattern(tabletop.IN).match(label)
            if m is not None and m.group("a") in names and m.group("c") in self.bound:
                self.bound[m.group("c")].setdefault(m.group("a"))
        for a, b in stacks:
            oa, ob = world.object(a), world.object(b)
            if not fits_on(oa, ob):
                message = f"puts '{a}' ({_dims(oa)}) on '{b}', whose top ({_dims(ob)}) is smaller"
                self.err(spec.name, where, message)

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
                give = f"world.objects[{world.names.index(a)}].target"
                return f"places '{a}' on its target, but it has none (give {give})"
            below = _target_below(world, a)
            if below is not None and tabletop.placed(below) not in pre:
                return (
                    f"places '{a}' on its target, which rests on '{below}''s target: '{below}' must be "
                    f'placed first (add "pre": ["{below} placed"])'
                )
        elif skill.verb == "place_on":
            b = params["b"]
            if a == b:
                return f"places '{a}' on itself"
            stacks.setdefault((a, b))
        elif skill.verb == "place_in":
            self.bound[params["c"]].setdefault(a)
        elif skill.verb == "push":
            r = params["r"]
            if world.container(r) is not None:
                return f"pushes '{a}' into container '{r}': push goes into a region (place '{a}' in it)"
            self.bound[r].setdefault(a)
        return None

    def capacity(self) -> None:
        """More objects bound for a container or region than fit on its floor: an error at the place."""
        world = self.world
        for place, names in self.bound.items():
            if not names:
                continue
            container = world.container(place)
            if container is not None:
                area: Region = geometry.container_inner(container)
                room = geometry.FINGER_ROOM
                where = f"world.containers[{world.containers.index(container)}]"
            else:
                area, room, where = world.regions[place], REGION_ROOM, f"world.regions.{place}"
            occupied = [
                geometry.footprint(o)
                for o in world.objects
                if o.present and o.name not in names and within(geometry.footprint(o), area)
            ]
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
            radii = [world.object(n).radius for n in names]
            fit = geometry.pack(area, radii, occupied, wall_room=room, room=room)
            if len(fit) < len(radii):
                bound = "1 object is" if len(radii) == 1 else f"{len(radii)} objects are"
                said = "fits" if len(fit) == 1 else "fit"
                message = f"{bound} bound for it ({listed(list(names))}), but only {len(fit)} {said}"
                self.err(place, where, message)


def _target_below(world: WorldConfig, a: str) -> str | None:
    """The object whose target ``a``'s target rests on (a stack of targets), if any."""
    oa = world.object(a)
    t = oa.target
    if t is None:
        return None
    for ob in world.objects:
        tb = ob.target
        if ob.name == a or tb is None:
            continue
        touching = abs((t[2] - oa.height / 2) - (tb[2] + ob.height / 2)) <= tabletop.HEIGHT_TOLERANCE
        if touching and geometry.over_top(ob, tb, ob.yaw, (t[0], t[1])):
            return ob.name
    return None


def check_tasks(
    shown: str, world: WorldConfig, subtasks: Sequence[SubtaskSpec], index: LtmIndex | None
) -> list[Problem]:
    """Every problem of what the subtasks ask of ``world`` (see the module's text), located at the
    subtask (``subtasks[i]``) or at the container or region. A subtask whose template does not
    compile is skipped here (building the RBT reports it)."""
    checker = _Tasks(shown, world)
    inst = Instantiator(index) if index is not None else None
    for i, spec in enumerate(subtasks):
        plan = None
        if inst is not None and spec.template in inst.index.nodes:
            try:
                plan = inst.compile(spec.template, dict(spec.bindings)).root
            except InstantiationError:
                plan = None
        checker.subtask(i, spec, plan)
    checker.capacity()
    return checker.errors
