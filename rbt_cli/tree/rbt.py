"""The Reconfigurable Behavior Tree of one task: compiled once from the LTM, then ticked (SPEC §3).

The static tree is the LTM task (``rbt_root``); its ``A(execute subtree)`` leaf is the slot into which
the Instantiator puts the winning subtask. Building needs no world: what a world offers is its
:class:`~rbt_cli.worlds.base.Vocabulary`; :meth:`Rbt.attach` gives it the world it senses and commands.
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Sequence

import py_trees
from py_trees.behaviour import Behaviour
from py_trees.common import Status

from rbt_cli.errors import InstantiationError, PluginFault, Problem
from rbt_cli.events import Event, FailureReason
from rbt_cli.host import guard
from rbt_cli.ltm.model import LtmIndex
from rbt_cli.tree.blackboard import Blackboard
from rbt_cli.tree.context import RunContext, SubtaskState
from rbt_cli.tree.instantiate import Instantiator, Plan, PlanNode
from rbt_cli.tree.registry import BUILTIN, LeafKind, Registry
from rbt_cli.tree.slot import SLOT_LABEL, EmptySlot
from rbt_cli.tree.spec import Preemption, SubtaskSpec
from rbt_cli.worlds.base import Focuses, Observation, Vocabulary, World


def compile_subtasks(
    index: LtmIndex, subtasks: Sequence[SubtaskSpec]
) -> tuple[Plan | InstantiationError, ...]:
    """Each subtask's template compiled with its bindings, its leaves not yet resolved (:class:`Rbt`
    resolves them): the one compile of a scenario's subtasks, or the error where one does not compile."""
    inst = Instantiator(index, None)
    out: list[Plan | InstantiationError] = []
    for spec in subtasks:
        try:
            out.append(inst.compile(spec.template, dict(spec.bindings)))
        except InstantiationError as e:
            out.append(e)
    return tuple(out)


class Rbt:
    """A Reconfigurable Behavior Tree for one task. Build once, :meth:`attach` a world, then
    :meth:`sense` and :meth:`tick` once per tick.

    ``task`` is normally ``rbt_root``; a task with no ``A(execute subtree)`` slot runs as a standard BT.
    Every subtask is compiled at construction (unknown actions, unbound placeholders and unknown
    conditions are errors now, not at tick time); a load only builds fresh objects from a plan.
    """

    def __init__(
        self,
        index: LtmIndex,
        task: str,
        subtasks: Sequence[SubtaskSpec],
        registry: Registry,
        vocabulary: Vocabulary,
        *,
        mode: str,
        preemption: Preemption = Preemption(),
        priority: str = "eps",
        where: str = "",
        sensed: Sequence[str] = (),
        presence_changes: bool = True,
        plans: Sequence[Plan | InstantiationError] | None = None,
    ) -> None:
        """``sensed``: condition labels to sense every tick even if no leaf reads them (a disturbance's
        ``when``). ``presence_changes``: objects may come and go (a spawn or a removal, or an object
        not present at the start): subtasks are then inactive while an object they bind is absent.
        ``plans``: the subtasks as :func:`compile_subtasks` compiled them (the scenario checks read
        them first); their leaves are resolved here, nothing is compiled again. Default: compiled here."""
        self.registry = registry
        self.presence_changes = presence_changes
        self.bb = Blackboard()
        function = registry.priority_function(priority, where)
        self.ctx = RunContext(self.bb, vocabulary, mode, index.source, preemption, function)
        inst = Instantiator(index, self._resolve, clock=lambda: self.bb.time)
        if plans is None:
            plans = compile_subtasks(index, subtasks)
        problems: list[Problem] = []
        for i, (spec, compiled) in enumerate(zip(subtasks, plans, strict=True)):
            try:
                if isinstance(compiled, InstantiationError):
                    raise compiled
                self.ctx.subtasks.append(self._compile_subtask(inst, spec, i, compiled))
            except PluginFault as e:  # a plugin's check or stimulus factory failed: say where
                problems.append(Problem(where, spec.name, e.path or f"subtasks[{i}]", e.problems[0].message))
            except InstantiationError as e:
                problems.extend(
                    Problem(p.file or where, p.node or spec.name, p.path or f"subtasks[{i}]", p.message)
                    for p in e.problems
                )
        for label in sensed:
            try:
                self._resolve("condition", label)
            except PluginFault as e:
                problems.append(Problem(where, "", "disturbances", e.problems[0].message))
            except InstantiationError as e:
                problems.extend(e.problems)
        if problems:
            raise InstantiationError(problems)
        try:
            static = inst.compile(task)
        except PluginFault as e:
            raise InstantiationError(Problem(where, task, "task", e.problems[0].message)) from None
        except InstantiationError as e:  # the task itself: point at the scenario's "task" field
            raise InstantiationError(
                [Problem(p.file, p.node, p.path or "task", p.message) for p in e.problems]
            ) from None
        self.plan = static  # the static tree as compiled: observers draw and name nodes from it
        try:
            self.root = static.build()
        except PluginFault as e:  # a plugin leaf of the static tree failed to build
            raise InstantiationError(Problem(where, task, "task", e.problems[0].message)) from None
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

    def _compile_subtask(self, inst: Instantiator, spec: SubtaskSpec, i: int, compiled: Plan) -> SubtaskState:
        plan = inst.resolve(compiled)
        root, nodes = plan.root, plan.nodes
        factories = {label: self._resolve("condition", label) for label in (*spec.pre, *spec.post)}
        if spec.pre:  # case study 1's dashed sequence: Sequence(C_11, C_12, ..., sort box)
            conds = tuple(PlanNode("condition", c, factory=factories[c]) for c in spec.pre)
            root = PlanNode("sequence", f"{spec.name} preconditions", (*conds, root))
            nodes += 1 + len(conds)
        if spec.stimulus.key:  # the 'value' stimulus reads a sensed value: make sure it is sensed
            try:
                self.registry.require_value(spec.stimulus.key, self.ctx)
            except InstantiationError as e:
                raise InstantiationError(
                    [Problem("", spec.name, f"subtasks[{i}].stimulus.key", p.message) for p in e.problems]
                ) from None
        named = self.registry.stimuli.get(spec.stimulus.kind)
        if named is None:
            known = ", ".join(sorted(self.registry.stimuli))
            message = f"unknown stimulus '{spec.stimulus.kind}' (known: {known})"
            raise InstantiationError(Problem("", spec.name, f"subtasks[{i}].stimulus.kind", message))
        s = spec.stimulus
        vocabulary = self.ctx.vocabulary
        if named.provider == BUILTIN:
            theta = named.value(s)
        else:  # a plugin's factory, and the theta it makes: guarded (rbt_cli.host.guard)
            what = f"making the '{s.kind}' stimulus of subtask '{spec.name}'"
            made = guard.call(self.registry.host, named.provider, named.value, what, s)
            theta = guard.stimulus(named.provider, s.kind, spec.name, made)
        objects = tuple(dict.fromkeys(v for _, v in spec.bindings if v in vocabulary.objects))
        # presence is a condition only where it can change (a spawn, a removal): else nothing to check
        presence = vocabulary.presence if self.presence_changes else None
        requires = (
            tuple(p for o in objects if (p := presence(o)) in vocabulary.conditions) if presence else ()
        )
        goal = s.key if s.kind == "goal_distance" else ""
        goal_of = vocabulary.goal_value
        if not goal and goal_of is not None:  # the first postcondition about a bound object, sensed
            found = (goal_of(label, o) for label in spec.post for o in objects)
            goal = next((k for k in found if k is not None and k in vocabulary.values), "")
        ctx = self.ctx
        ctx.reads_conditions.update(requires)
        if goal:
            ctx.reads_values.add(goal)
        read = named.reads(s) if named.reads is not None else ""
        if read in vocabulary.values:
            ctx.reads_values.add(read)
        return SubtaskState(
            spec, i, root, nodes, theta, spec.pre, spec.post, s.theta_min, s.theta_max,
            requires, objects, goal,
        )  # fmt: skip

    # -- running --------------------------------------------------------------------------------------
    def attach(self, world: World) -> None:
        """The world this RBT senses and whose skills its actions drive. A world that
        :class:`~rbt_cli.worlds.base.Focuses` is told which of its labels the tree reads. An RBT runs
        once: a second run needs a tree compiled afresh."""
        if self.ctx.world is not None:
            raise RuntimeError("this RBT ran already (attached to a world): compile the scenario again")
        self.ctx.world = world
        if isinstance(world, Focuses):
            world.focus(frozenset(self.ctx.reads_conditions), frozenset(self.ctx.reads_values))

    def sense(self) -> Observation:
        """Read the attached world into the blackboard; returns the observation."""
        world = self.ctx.world
        if world is None:
            raise RuntimeError("the RBT is not attached to a world (Rbt.attach)")
        obs = world.sense()
        bb, ctx = self.bb, self.ctx
        if isinstance(world, guard.GuardedWorld) and not ctx.reads_values <= obs.values.keys():
            missing = sorted(ctx.reads_values - obs.values.keys())
            raise PluginFault(
                world.plugin,
                "sense()",
                f"gave no value '{missing[0]}', which the tree reads (a stimulus needs it)",
            )
        bb.write(obs)
        if ctx.condition_sensors:  # a plugin's sensors: checked, a bool and a finite float
            for label, sense in ctx.condition_sensors.items():
                bb.conditions[label] = sense(obs)
        if ctx.value_sensors:
            for label, value in ctx.value_sensors.items():
                bb.values[label] = value(obs)
        return obs

    def tick(self) -> Status:
        """One tick of the whole tree (sense first with :meth:`sense`)."""
        self.root.tick_once()
        return self.root.status

    def tick_visiting(self) -> tuple[Status, set[int]]:
        """Like :meth:`tick`, and also return the ``id()`` of every node the tick visited."""
        visited = {id(node) for node in self.root.tick()}
        return self.root.status, visited

    def statuses(self, visited: Collection[int] | None = None) -> dict[str, str]:
        """``{path: status}`` of every node whose status is not INVALID (paths: dotted child indices
        from the root, ``"0.1.0"``). With ``visited`` (from :meth:`tick_visiting`), only those: py_trees
        keeps the last status of a node that this tick did not reach, which would show stale results."""
        out: dict[str, str] = {}
        stack: list[tuple[Behaviour, str]] = [(self.root, "0")]
        while stack:
            node, path = stack.pop()
            value = node.status.value
            if value != "INVALID" and (visited is None or id(node) in visited):
                out[path] = value
            stack.extend((child, f"{path}.{i}") for i, child in enumerate(node.children))
        return dict(sorted(out.items(), key=lambda kv: [int(p) for p in kv[0].split(".")]))

    def stop(self) -> None:
        """Halt the tree: every running leaf gets ``terminate`` (skills cancel, the arm halts)."""
        self.root.stop(Status.INVALID)

    def drop_object(self, obj: str) -> list[str]:
        """``obj`` left the scene for good: the subtasks that bind it no longer count toward the goal
        and are never active again. Returns their names."""
        names = [st.name for st in self.ctx.subtasks if obj in st.objects and st.name not in self.ctx.dropped]
        self.ctx.dropped.update(names)
        ctx = self.ctx
        if ctx.loaded is not None and ctx.loaded.name in names and ctx.slot is not None:
            # the loaded subtree goes: its skill is cancelled (not left to fail on an object that is
            # gone) and the slot is empty again, until the Instantiator loads the next winner
            old = ctx.slot
            if old.status is Status.RUNNING:
                old.stop(Status.INVALID)
            empty = EmptySlot(SLOT_LABEL)
            if isinstance(old.parent, py_trees.composites.Composite):
                old.parent.replace_child(old, empty)
                ctx.slot, ctx.loaded, ctx.nodes = empty, None, ctx.static_nodes + 1
        return names

    def retry(self) -> None:
        """Load the current subtask afresh on the next tick (after it failed)."""
        self.ctx.reload_requested = True

    def take_events(self) -> list[Event]:
        """The events since the last call (the Emphasizer's and the Instantiator's)."""
        events, self.ctx.events = self.ctx.events, []
        return events

    def add_event(self, event: Event) -> None:
        self.ctx.events.append(event)

    # -- reading --------------------------------------------------------------------------------------
    @property
    def subtasks(self) -> list[SubtaskState]:
        return self.ctx.subtasks

    @property
    def loaded(self) -> SubtaskState | None:
        return self.ctx.loaded

    @property
    def loaded_succeeded(self) -> bool:
        """Whether the loaded subtree returned SUCCESS at the last tick."""
        slot = self.ctx.slot
        return self.ctx.loaded is not None and slot is not None and slot.status is Status.SUCCESS

    @property
    def nodes(self) -> int:
        """Every node of the executable tree now (the static tree plus the loaded subtree)."""
        return self.ctx.nodes

    @property
    def instantiation_ns(self) -> int:
        return self.ctx.instantiation_ns

    @property
    def last_failure(self) -> tuple[str, FailureReason | None]:
        return self.ctx.last_failure, self.ctx.last_failure_code
