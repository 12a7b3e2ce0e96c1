"""What the leaves of one RBT share: the run's mutable :class:`RunContext` (built-in leaves only), the
read-only :class:`LeafContext` view that plugin leaves get, and each subtask's compiled state."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from collections.abc import Set as AbstractSet
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING

from py_trees.behaviour import Behaviour

from rbt_cli.events import Event, FailureReason
from rbt_cli.host import guard
from rbt_cli.host.attribution import MAX_TEXT
from rbt_cli.text import escape, short_value, shorten
from rbt_cli.tree.blackboard import Blackboard
from rbt_cli.tree.spec import Preemption, SubtaskSpec
from rbt_cli.worlds.base import Observation, Skill, Vocabulary, World

if TYPE_CHECKING:
    from rbt_cli.host import PluginHost
    from rbt_cli.tree.instantiate import PlanNode
    from rbt_cli.tree.registry import Sensor

#: f(theta, theta_min, theta_max) -> priority in [0, 1]
PriorityFunction = Callable[[float, float, float], float]


@dataclass(eq=False)
class SubtaskState:
    """A subtask compiled once: its plan (with the precondition sequence), node count and stimulus."""

    spec: SubtaskSpec
    index: int
    plan: PlanNode
    nodes: int
    theta: Callable[[Blackboard], float]
    pre: tuple[str, ...]
    post: tuple[str, ...]
    theta_min: float = 0.05
    theta_max: float = 1.0
    #: conditions it needs to be active besides ``pre``, not part of its subtree: ``"{a} present"`` of
    #: every object it binds (SPEC §5: a subtask binding an object not in the scene is inactive)
    requires: tuple[str, ...] = ()
    #: the objects it binds
    objects: tuple[str, ...] = ()
    #: the sensed value that says how far its goal is (``distance a to target``...), or ''
    goal_value: str = ""

    #: what must hold for it to be active: ``requires``, then ``pre`` (one loop in the Emphasizer)
    gate: tuple[str, ...] = field(init=False, default=())

    def __post_init__(self) -> None:
        self.gate = (*self.requires, *self.pre)

    @property
    def name(self) -> str:
        return self.spec.name

    def done(self, cond: Mapping[str, bool]) -> bool:
        """All its postconditions hold (the Emphasizer inlines this loop in its hot path)."""
        return all(cond.get(k, False) for k in self.post)


@dataclass(eq=False)
class RunContext:
    """Everything the built-in leaves of one RBT share. Plugins see it through :class:`LeafContext`."""

    bb: Blackboard
    vocabulary: Vocabulary
    mode: str
    source: str
    preemption: Preemption
    priority: PriorityFunction
    world: World | None = None
    subtasks: list[SubtaskState] = field(default_factory=list)
    events: list[Event] = field(default_factory=list)
    loaded: SubtaskState | None = None
    winner: SubtaskState | None = None
    slot: Behaviour | None = None
    static_nodes: int = 0
    nodes: int = 0
    instantiation_ns: int = 0
    last_failure: str = ""
    last_failure_code: FailureReason | None = None
    failures: int = 0  # leaf failures noted so far
    reload_requested: bool = False
    #: subtasks that no longer count: an object they bind was removed from the scene
    dropped: set[str] = field(default_factory=set)
    #: something may still change the scene (a spawn is pending): no subtask active is not a deadlock
    waiting: bool = False
    #: labels of the skills started since the runtime last took them
    starts: list[str] = field(default_factory=list)
    #: the world's condition labels and values this tree reads (a world that Focuses senses only these
    #: of its pair labels)
    reads_conditions: set[str] = field(default_factory=set)
    reads_values: set[str] = field(default_factory=set)
    #: plugin-sensed conditions and values this tree reads: label -> function(observation)
    condition_sensors: dict[str, Callable[[Observation], bool]] = field(default_factory=dict)
    value_sensors: dict[str, Callable[[Observation], float]] = field(default_factory=dict)

    @property
    def condition_keys(self) -> AbstractSet[str]:
        return self.vocabulary.conditions

    def goal_holds(self) -> bool:
        """Every subtask that counts is done."""
        cond, dropped = self.bb.conditions, self.dropped
        return all(st.done(cond) for st in self.subtasks if st.name not in dropped)

    def note_failure(self, reason: str, code: FailureReason | None = None) -> None:
        """Record why a leaf failed (the run's summary and trace report the last one)."""
        self.last_failure, self.last_failure_code = reason, code
        self.failures += 1

    def note_start(self, label: str) -> None:
        """A skill leaf sent its goal (the runtime watches for attempts that make no progress)."""
        self.starts.append(label)

    def add_sensor(
        self, kind: str, label: str, sensor: Sensor, params: Mapping[str, str], host: PluginHost
    ) -> None:
        """Sense ``label`` every tick with a plugin's ``sensor`` (bound to ``params``)."""
        # a plugin's code: what it raises or returns is checked, and said as its fault
        if kind == "condition":
            self.condition_sensors[label] = guard.condition_sensor(
                host, sensor.provider, label, sensor.function, params
            )
        else:
            self.value_sensors[label] = guard.value_sensor(
                host, sensor.provider, label, sensor.function, params
            )

    def skill(self, verb: str, params: Mapping[str, str]) -> Skill:
        """A new skill of the world this RBT is attached to."""
        if self.world is None:
            raise RuntimeError("the RBT is not attached to a world (Rbt.attach)")
        return self.world.skill(verb, params)


class LeafContext:
    """The read-only view of a run that a plugin's leaf builder gets: ``builder(ctx, label, **params)``.

    ``conditions`` and ``values`` are this tick's sensed conditions and values (read-only mappings);
    ``skill(verb, params)`` asks the world for a skill; ``note_failure(reason)`` says why a leaf failed.
    """

    __slots__ = ("_ctx", "conditions", "values")

    def __init__(self, ctx: RunContext) -> None:
        self._ctx = ctx
        self.conditions: Mapping[str, bool] = MappingProxyType(ctx.bb.conditions)
        self.values: Mapping[str, float] = MappingProxyType(ctx.bb.values)

    @property
    def time(self) -> float:
        return self._ctx.bb.time

    @property
    def holding(self) -> str | None:
        return self._ctx.bb.holding

    @property
    def vocabulary(self) -> Vocabulary:
        return self._ctx.vocabulary

    @property
    def mode(self) -> str:
        return self._ctx.mode

    @property
    def source(self) -> str:
        return self._ctx.source

    def skill(self, verb: str, params: Mapping[str, str]) -> Skill:
        return self._ctx.skill(verb, params)

    def note_failure(self, reason: str, code: FailureReason | None = None) -> None:
        # a plugin's reason: text, escaped and shortened (it goes into every trace line and message)
        text = reason if isinstance(reason, str) else short_value(reason)
        self._ctx.note_failure(shorten(escape(text), MAX_TEXT), code)

    def note_start(self, label: str) -> None:
        self._ctx.note_start(label)
