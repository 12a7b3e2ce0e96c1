"""The RBT at run time (SPEC §3): the built-in leaves, the Emphasizer, the Instantiator, and :class:`Rbt`.

The static tree is the LTM task (``rbt_root``); its ``A(execute subtree)`` leaf is the slot into which
the Instantiator puts the winning subtask. Reloading happens only when the winner changes (the decided
reading of "dynamically allocated at each tick": what it must achieve is that ``fallback_1``'s return
state is reset every tick, which a memoryless fallback does by itself).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import py_trees
from py_trees.behaviour import Behaviour
from py_trees.common import Status

from rbt_cli.errors import InstantiationError, Problem
from rbt_cli.ltm.model import LtmIndex
from rbt_cli.scenario_model import Preemption, Stimulus, SubtaskSpec
from rbt_cli.tree.blackboard import Blackboard, Sensors, distance_key
from rbt_cli.tree.instantiate import Instantiator, LeafKind, Plan, PlanNode
from rbt_cli.tree.nodes import init_behaviour
from rbt_cli.tree.registry import LeafRegistry
from rbt_cli.world import SkillState, World

# -- priority functions and stimuli (pluggable) ------------------------------------------------------------


def eps(theta: float, theta_min: float, theta_max: float) -> float:
    """The paper's eq. (1): 1 at or below theta_min, 0 at or above theta_max, linear between."""
    if theta <= theta_min:
        return 1.0
    if theta >= theta_max:
        return 0.0
    return (theta - theta_max) / (theta_min - theta_max)


PriorityFunction = Callable[[float, float, float], float]

#: stimulus kind -> (blackboard, spec) -> theta. Built once per subtask; called every tick.
StimulusFactory = Callable[[Stimulus], Callable[[Blackboard], float]]


def _gripper_distance(spec: Stimulus) -> Callable[[Blackboard], float]:
    key = distance_key(spec.object)
    return lambda bb: bb.sensed[key]


def _constant(spec: Stimulus) -> Callable[[Blackboard], float]:
    return lambda bb: spec.theta_max


def resolve_priority(registry: LeafRegistry, name: str, where: str = "") -> PriorityFunction:
    """The priority function ``name`` registered in ``registry``, or a located error."""
    try:
        return registry.priorities[name]
    except KeyError:
        known = ", ".join(sorted(registry.priorities))
        raise InstantiationError(
            Problem(where, "", "priority.function", f"unknown priority function '{name}' (known: {known})")
        ) from None


# -- run context -------------------------------------------------------------------------------------------


@dataclass
class Event:
    """Something that happened during a tick. ``kind``: loaded, preempted, postcondition, deadlock,
    disturbance, failed, retry, goal."""

    kind: str
    subtask: str = ""
    detail: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"kind": self.kind}
        if self.subtask:
            out["subtask"] = self.subtask
        out.update(self.detail)
        return out


@dataclass(eq=False)
class SubtaskState:
    spec: SubtaskSpec
    index: int
    plan: PlanNode
    nodes: int
    theta: Callable[[Blackboard], float]
    pre: tuple[str, ...]
    post: tuple[str, ...]
    retries_left: int = 0
    theta_min: float = 0.05
    theta_max: float = 1.0

    @property
    def name(self) -> str:
        return self.spec.name

    def done(self, cond: Mapping[str, bool]) -> bool:
        """All its postconditions hold (the Emphasizer inlines this loop in its hot path)."""
        return all(cond.get(k, False) for k in self.post)


@dataclass(eq=False)
class RunContext:
    """Everything the built-in leaves share for one run."""

    bb: Blackboard
    world: World
    mode: str
    source: str
    condition_keys: frozenset[str]
    subtasks: list[SubtaskState] = field(default_factory=list)
    events: list[Event] = field(default_factory=list)
    loaded: SubtaskState | None = None
    winner: SubtaskState | None = None
    slot: Behaviour | None = None
    static_nodes: int = 0
    nodes: int = 0
    instantiation_ns: int = 0
    last_failure: str = ""
    force_reload: bool = False


# -- leaves ------------------------------------------------------------------------------------------------


class LeanBehaviour(Behaviour):
    """A py_trees leaf with the same tick/stop semantics as ``Behaviour``, minus per-tick overhead that
    a leaf of ours never needs: debug-log f-strings formatted on every tick and stop (even with logging
    off), ``list(Status)`` rebuilt on every tick to validate ``update()``'s result, and a fresh
    generator allocated on every stop. Measured: about a third of a cheap leaf's tick. It is also built
    without py_trees' per-node ``uuid4`` (see :func:`rbt_cli.tree.nodes.init_behaviour`)."""

    def __init__(self, name: str) -> None:
        init_behaviour(self, name)

    def tick(self) -> Iterator[Behaviour]:
        if self.status != Status.RUNNING:
            self.initialise()
        new_status = self.update()
        if new_status != Status.RUNNING:
            self.terminate(new_status)
        self.status = new_status
        yield self

    def stop(self, new_status: Status = Status.INVALID) -> None:
        self.terminate(new_status)
        self.status = new_status


class BlackboardCondition(LeanBehaviour):
    """SUCCESS when ``bb.conditions[key]`` is true, else FAILURE. Reads one key; writes nothing."""

    def __init__(self, key: str, bb: Blackboard) -> None:
        super().__init__(key)
        self.key = key
        self.conditions = bb.conditions

    def update(self) -> Status:
        return Status.SUCCESS if self.conditions.get(self.key) else Status.FAILURE


class FlagCondition(LeanBehaviour):
    """SUCCESS when ``getattr(bb, attr)`` is true. Reads ``bb.<attr>``."""

    def __init__(self, name: str, bb: Blackboard, attr: str) -> None:
        super().__init__(name)
        self.bb = bb
        self.attr = attr

    def update(self) -> Status:
        return Status.SUCCESS if getattr(self.bb, self.attr) else Status.FAILURE


class GoalReached(LeanBehaviour):
    """``goal reached``: SUCCESS when every subtask's postconditions hold. Reads ``bb.conditions``."""

    def __init__(self, name: str, ctx: RunContext) -> None:
        super().__init__(name)
        self.conditions = ctx.bb.conditions
        self.keys = tuple(dict.fromkeys(k for st in ctx.subtasks for k in st.post))

    def update(self) -> Status:
        cond = self.conditions
        for k in self.keys:
            if not cond.get(k):
                return Status.FAILURE
        return Status.SUCCESS


class InitializeBlackboard(LeanBehaviour):
    """``initialize blackboard``: clears priorities and flags, sets ``bb.initialized``. SUCCESS."""

    def __init__(self, name: str, ctx: RunContext) -> None:
        super().__init__(name)
        self.ctx = ctx

    def update(self) -> Status:
        bb = self.ctx.bb
        bb.priorities.clear()
        bb.priorities.update({st.name: None for st in self.ctx.subtasks})
        bb.priority_changed = False
        bb.initialized = True
        return Status.SUCCESS


class Emphasizer(LeanBehaviour):
    """``handle priority``: always RUNNING. Each tick: a subtask is active when all its preconditions
    hold and not all its postconditions do; an active subtask's priority is f(theta); the winner is the
    highest priority, ties broken by raw theta (closest first), then by declaration order. Sets
    ``bb.priority_changed`` when the winner should replace the loaded subtree under the preemption
    policy. Writes ``bb.priorities`` (None = inactive) and ``ctx.winner``; emits ``deadlock``."""

    def __init__(self, name: str, ctx: RunContext, policy: Preemption, priority: PriorityFunction) -> None:
        super().__init__(name)
        self.ctx = ctx
        self.policy = policy
        self.priority = priority
        self.deadlocked = False

    def update(self) -> Status:
        ctx, bb = self.ctx, self.ctx.bb
        cond, prios, f = bb.conditions, bb.priorities, self.priority
        best: SubtaskState | None = None
        best_p, best_theta = -1.0, 0.0
        loaded = ctx.loaded
        loaded_active = False
        # Plain loops and scalar comparisons: this runs for every subtask on every tick (measured at
        # 1,000 subtasks: half the cost of generator expressions and tuple keys).
        for st in ctx.subtasks:
            active = True
            for k in st.pre:
                if not cond.get(k, False):
                    active = False
                    break
            if active:
                done = True
                for k in st.post:
                    if not cond.get(k, False):
                        done = False
                        break
                active = not done
            if not active:
                prios[st.name] = None
                continue
            theta = st.theta(bb)
            p = f(theta, st.theta_min, st.theta_max)
            prios[st.name] = p
            # highest priority; ties by raw theta (closest first), then declaration order (first wins)
            if p > best_p or (p == best_p and theta < best_theta):
                best, best_p, best_theta = st, p, theta
            if st is loaded:
                loaded_active = True
        ctx.winner = best
        if best is None:
            bb.priority_changed = False
            if not self.deadlocked and not self._goal(cond):
                self.deadlocked = True
                unmet = {
                    st.name: [k for k in st.pre if not cond.get(k, False)]
                    for st in ctx.subtasks
                    if not st.done(cond)
                }
                ctx.events.append(Event("deadlock", detail={"unmet": unmet}))
            return Status.RUNNING
        self.deadlocked = False
        bb.priority_changed = self._should_switch(best, loaded, loaded_active)
        return Status.RUNNING

    def _goal(self, cond: Mapping[str, bool]) -> bool:
        return all(st.done(cond) for st in self.ctx.subtasks)

    def _should_switch(self, best: SubtaskState, loaded: SubtaskState | None, loaded_active: bool) -> bool:
        if self.ctx.force_reload:
            return True
        if loaded is None or not loaded_active:
            return best is not loaded
        if best is loaded:
            return False
        policy = self.policy
        if policy.policy == "never":
            return False
        if policy.policy == "always":
            return True
        if self.ctx.bb.holding is not None and not policy.while_holding:
            return False
        prios = self.ctx.bb.priorities
        return (prios[best.name] or 0.0) - (prios[loaded.name] or 0.0) > policy.margin


class LoadSubtree(LeanBehaviour):
    """``load subtree`` (the Instantiator): preempts the running subtree (its running leaves get
    ``terminate``, so a moving arm is halted), deallocates it, builds the winner from its compiled plan
    into the ``execute subtree`` slot, clears ``bb.priority_changed``. SUCCESS; FAILURE if no winner."""

    def __init__(self, name: str, ctx: RunContext) -> None:
        super().__init__(name)
        self.ctx = ctx

    def update(self) -> Status:
        import time

        ctx = self.ctx
        winner = ctx.winner
        if winner is None or ctx.slot is None:
            return Status.FAILURE
        t0 = time.perf_counter_ns()
        old, previous = ctx.slot, ctx.loaded
        if previous is not None and ctx.bb.priorities.get(previous.name) is not None and not ctx.force_reload:
            ctx.events.append(Event("preempted", previous.name, {"by": winner.name}))
        if old.status == Status.RUNNING:
            old.stop(Status.INVALID)
        new = winner.plan.build()
        parent = old.parent
        if not isinstance(parent, py_trees.composites.Composite):
            raise InstantiationError("the execute-subtree slot has no parent; is it the task's root?")
        parent.replace_child(old, new)
        ctx.slot, ctx.loaded = new, winner
        ctx.nodes = ctx.static_nodes + winner.nodes
        ctx.bb.priority_changed = False
        ctx.force_reload = False
        ctx.instantiation_ns += time.perf_counter_ns() - t0
        ctx.events.append(
            Event("loaded", winner.name, {"object": winner.spec.bound_object, "nodes": ctx.nodes})
        )
        return Status.SUCCESS


class EmptySlot(LeanBehaviour):
    """``execute subtree`` before anything is loaded: RUNNING (waiting for the Instantiator)."""

    def update(self) -> Status:
        return Status.RUNNING


class SkillAction(LeanBehaviour):
    """A domain action driving a :class:`~rbt_cli.world.Skill`: ``start`` on initialise, ``poll`` every
    tick (RUNNING / SUCCESS / FAILURE), ``cancel`` when interrupted. The failure reason goes to
    ``feedback_message`` and ``ctx.last_failure``."""

    def __init__(self, name: str, ctx: RunContext, make: Callable[[], Any]) -> None:
        super().__init__(name)
        self.ctx = ctx
        self.make = make
        self.skill: Any = None

    def initialise(self) -> None:
        self.skill = self.make()
        self.skill.start()

    def update(self) -> Status:
        status = self.skill.poll()
        if status.state is SkillState.RUNNING:
            return Status.RUNNING
        if status.state is SkillState.SUCCEEDED:
            return Status.SUCCESS
        self.feedback_message = status.reason
        self.ctx.last_failure = f"{self.name}: {status.reason}"
        return Status.FAILURE

    def terminate(self, new_status: Status) -> None:
        if new_status == Status.INVALID and self.skill is not None and self.status == Status.RUNNING:
            self.skill.cancel()


# -- registries --------------------------------------------------------------------------------------------


def make_registry(
    policy: Preemption, priority: str = "eps", plugins: Sequence[str] = (), *, where: str = ""
) -> LeafRegistry:
    """The built-in leaves, then every plugin (entry points, then ``plugins`` modules), with the
    priority function resolved after the plugins, which may add one. ``where``: the scenario file,
    for errors."""
    from rbt_cli.tree.registry import load_plugins

    reg = builtin_registry(policy)
    load_plugins(reg, plugins)
    f = resolve_priority(reg, priority, where)
    reg.action("handle priority", lambda ctx, label: Emphasizer(label, ctx, policy, f))
    return reg


def builtin_registry(policy: Preemption, priority: str = "eps") -> LeafRegistry:
    """The RBT's own leaves (the generic RBT of Listing 1) plus the sorting domain: pick/place skills,
    ``{obj} picked``/``{obj} placed`` (sensed keys) and the baseline's distance guards; the ``eps``
    priority function and the ``gripper_distance`` stimulus. No plugins: see :func:`make_registry`."""
    reg = LeafRegistry()
    reg.priority("eps", eps)
    reg.stimulus("gripper_distance", _gripper_distance)
    reg.stimulus("none", _constant)
    f = resolve_priority(reg, priority)
    reg.condition("goal reached", lambda ctx, label: GoalReached(label, ctx))
    reg.condition("blackboard initialized", lambda ctx, label: FlagCondition(label, ctx.bb, "initialized"))
    reg.condition("priority changed", lambda ctx, label: FlagCondition(label, ctx.bb, "priority_changed"))
    reg.action("initialize blackboard", lambda ctx, label: InitializeBlackboard(label, ctx))
    reg.action("handle priority", lambda ctx, label: Emphasizer(label, ctx, policy, f))
    reg.action("load subtree", lambda ctx, label: LoadSubtree(label, ctx))
    reg.action("execute subtree", _slot)

    def known_object(ctx: RunContext, obj: str, **_: str) -> str | None:
        names = ctx.world.config.names
        return None if obj in names else f"no object '{obj}' in the world (objects: {', '.join(names)})"

    for verb in ("pick", "place"):
        reg.action(
            f"{verb} {{obj}}",
            lambda ctx, label, obj, verb=verb: SkillAction(label, ctx, lambda: ctx.world.skill(verb, obj)),
            known_object,
        )

    def nearer_check(ctx: RunContext, a: str, b: str) -> str | None:
        return known_object(ctx, a) or known_object(ctx, b)

    reg.condition(
        "d({a}) <= d({b})", lambda ctx, label, a, b: DistanceGuard(label, ctx.bb, a, b), nearer_check
    )
    return reg


def _slot(ctx: RunContext, label: str) -> Behaviour:
    slot = EmptySlot(label)
    ctx.slot = slot
    return slot


class DistanceGuard(LeanBehaviour):
    """``d(a) <= d(b)``: SUCCESS when the gripper is at least as close to ``a`` as to ``b`` (sensed)."""

    def __init__(self, name: str, bb: Blackboard, a: str, b: str) -> None:
        super().__init__(name)
        self.sensed = bb.sensed
        self.ka, self.kb = distance_key(a), distance_key(b)

    def update(self) -> Status:
        s = self.sensed
        return Status.SUCCESS if s[self.ka] <= s[self.kb] else Status.FAILURE


# -- the RBT -----------------------------------------------------------------------------------------------


class Rbt:
    """A Reconfigurable Behavior Tree for one scenario and world. Build once, then :meth:`tick`.

    ``task`` is normally ``rbt_root``; a task with no ``A(execute subtree)`` slot runs as a standard BT.

    Every subtask is compiled at construction (unknown actions, unbound placeholders and unknown
    conditions are errors now, not at tick time); a load only builds fresh objects from a plan.
    """

    def __init__(
        self,
        index: LtmIndex,
        task: str,
        subtasks: Sequence[SubtaskSpec],
        world: World,
        *,
        mode: str,
        registry: LeafRegistry | None = None,
        preemption: Preemption = Preemption(),
        priority: str = "eps",
    ) -> None:
        self.world = world
        self.sensors = Sensors(world.config.names)
        self.bb = Blackboard()
        self.ctx = RunContext(self.bb, world, mode, index.source, self.sensors.condition_keys)
        self.registry = registry or make_registry(preemption, priority)
        inst = Instantiator(index, self._resolve, clock=lambda: world.time)
        problems: list[Problem] = []
        for i, spec in enumerate(subtasks):
            try:
                self.ctx.subtasks.append(self._compile_subtask(inst, spec, i))
            except InstantiationError as e:
                problems.extend(
                    Problem(p.file, p.node or spec.name, p.path or f"subtasks[{i}]", p.message)
                    for p in e.problems
                )
        if problems:
            raise InstantiationError(problems)
        try:
            static = inst.compile(task)
        except InstantiationError as e:  # the task itself: point at the scenario's "task" field
            raise InstantiationError(
                [Problem(p.file, p.node, p.path or "task", p.message) for p in e.problems]
            ) from None
        self.root = static.build()
        slot_parent = self.ctx.slot.parent if self.ctx.slot is not None else None
        if self.ctx.slot is not None and not isinstance(slot_parent, py_trees.composites.Composite):
            raise InstantiationError(
                Problem(index.source, task, "task", "the 'A(execute subtree)' slot must be the child of a "
                        "sequence, fallback or parallel, so the Instantiator can replace it")
            )  # fmt: skip
        # A task without an 'A(execute subtree)' slot is a standard BT (the baselines): it runs the same
        # way, with the same leaves and sensing, but nothing is ever loaded into it.
        self.reconfigurable = self.ctx.slot is not None
        self.ctx.static_nodes = static.nodes - 1 if self.reconfigurable else static.nodes
        self.ctx.nodes = static.nodes

    def _resolve(self, kind: LeafKind, label: str) -> Callable[[], Behaviour]:
        return self.registry.resolve(kind, label, self.ctx)

    def _compile_subtask(self, inst: Instantiator, spec: SubtaskSpec, i: int) -> SubtaskState:
        plan: Plan = inst.compile(spec.template, dict(spec.bindings))
        root, nodes = plan.root, plan.nodes
        factories = {label: self._resolve("condition", label) for label in (*spec.pre, *spec.post)}
        if spec.pre:  # case study 1's dashed sequence: Sequence(C_11, C_12, ..., sort box)
            conds = tuple(PlanNode("condition", c, factory=factories[c]) for c in spec.pre)
            root = PlanNode("sequence", f"{spec.name} preconditions", (*conds, root))
            nodes += 1 + len(conds)
        stimuli = self.registry.stimuli
        if spec.stimulus.kind not in stimuli:
            known = ", ".join(sorted(stimuli))
            raise InstantiationError(
                Problem(
                    "",
                    spec.name,
                    "stimulus.kind",
                    f"unknown stimulus '{spec.stimulus.kind}' (known: {known})",
                )
            )
        theta = stimuli[spec.stimulus.kind](spec.stimulus)
        s = spec.stimulus
        return SubtaskState(
            spec, i, root, nodes, theta, spec.pre, spec.post, spec.retries, s.theta_min, s.theta_max
        )

    def sense(self) -> None:
        self.sensors.write(self.bb, self.world.sense())

    def tick(self) -> Status:
        """One tick of the whole tree (sense first with :meth:`sense`)."""
        self.root.tick_once()
        return self.root.status

    def tick_visiting(self) -> tuple[Status, set[int]]:
        """Like :meth:`tick`, and also return the ``id()`` of every node the tick visited."""
        visited = {id(node) for node in self.root.tick()}
        return self.root.status, visited

    def stop(self) -> None:
        """Halt the tree: every running leaf gets ``terminate`` (skills cancel, the arm halts)."""
        self.root.stop(Status.INVALID)
