"""The world protocol: what the tree senses of a world, what it asks of it, and what a kind of world is.

A :class:`World` is sensed once per tick (:meth:`World.sense` returns an :class:`Observation` of named
conditions and named values), stepped once per tick (:meth:`World.step`) and commanded through
:class:`Skill` objects asked for by verb and parameters, shaped like a ROS 2 action (start / poll /
cancel). Optional abilities (rendering a picture, retreating the arm, a time breakdown) are
runtime-checkable protocols: ``isinstance(world, Renders)``.

A :class:`WorldKind` is what ``--mode`` names: it checks a world configuration (located problems),
says which conditions, values and skills a configuration offers (:class:`Vocabulary`, known before
anything is opened, so ``rbt validate`` needs no world), and opens a world. Kinds are registered by
the built-ins and by plugins (``rbt_cli.tree.registry``). Patterns use the LTM's placeholder syntax
(``rbt_cli.ltm.template``). No pybullet, no py_trees here.
"""

from __future__ import annotations

import enum
import functools
import itertools
from collections.abc import Callable, Iterator, Mapping
from collections.abc import Set as AbstractSet
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

from rbt_cli.errors import Problem
from rbt_cli.events import FailureReason
from rbt_cli.ltm.template import placeholders, substitute

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]

#: Seconds below which two sim times are the same instant (sim time is steps / rate, rounded in floats).
TIME_EPS = 1e-9

# -- skills ----------------------------------------------------------------------------------------------


class SkillState(str, enum.Enum):
    RUNNING = "running"
    SUCCEEDED = "succeeded"
    FAILED = "failed"


@dataclass(frozen=True)
class SkillStatus:
    """A skill's progress. A failure carries a human-readable ``reason`` ("grasp slipped") and its
    category ``code``, shared with the trace, the summary and sweeps."""

    state: SkillState
    reason: str = ""
    code: FailureReason | None = None


RUNNING = SkillStatus(SkillState.RUNNING)
SUCCEEDED = SkillStatus(SkillState.SUCCEEDED)


def failed(reason: str, code: FailureReason = FailureReason.OTHER) -> SkillStatus:
    return SkillStatus(SkillState.FAILED, reason, code)


class Skill(Protocol):
    """A long-running robot skill, the shape of a ROS 2 action goal.

    ``start`` sends the goal, ``poll`` is called once per tick and reports progress (it must not block),
    ``cancel`` stops it and halts the arm. A skill object is used for one goal only.
    """

    def start(self) -> None: ...
    def poll(self) -> SkillStatus: ...
    def cancel(self) -> None: ...


@dataclass(frozen=True)
class SkillInfo:
    """The skill commanding the robot now: its verb, parameters and current phase ("approach")."""

    verb: str
    params: tuple[tuple[str, str], ...] = ()
    phase: str = ""


# -- observations ----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ObjectState:
    """Where an object is: its centre (m), orientation (x, y, z, w), and whether it is in the scene."""

    position: Vec3
    orientation: Quat = (0.0, 0.0, 0.0, 1.0)
    present: bool = True


class Poses(Mapping[str, ObjectState]):
    """Object poses by name, made into :class:`ObjectState` only when read: a world with many objects
    senses every tick, and most ticks nobody reads the poses. ``positions`` (and ``orientations``) are
    the world's values at sensing time; pass copies if the world changes them in place. ``absent``:
    the names of objects not in the scene now (their pose is where they were last, or will appear)."""

    __slots__ = ("_absent", "_orientations", "_positions")

    def __init__(
        self,
        positions: Mapping[str, Vec3],
        orientations: Mapping[str, Quat] | None = None,
        absent: frozenset[str] = frozenset(),
    ) -> None:
        self._positions, self._orientations, self._absent = positions, orientations, absent

    def __getitem__(self, name: str) -> ObjectState:
        position = self._positions[name]
        orientation = (0.0, 0.0, 0.0, 1.0) if self._orientations is None else self._orientations[name]
        return ObjectState(position, orientation, name not in self._absent)

    def __iter__(self) -> Iterator[str]:
        return iter(self._positions)

    def __len__(self) -> int:
        return len(self._positions)


@dataclass(frozen=True)
class Observation:
    """One tick's sensing, read from the world, never set by the actions.

    ``conditions``: logical conditions by label (``"b_box placed"``). ``values``: sensed numbers by name
    (``"distance b_box"``, metres). ``holding``: the object in the gripper, if any. ``objects``: every
    object's pose. ``skill``: the skill commanding the robot and its phase, if any. ``gripper``: where
    the gripper (its grasp point) is, for worlds that have one.
    """

    time: float
    conditions: Mapping[str, bool]
    values: Mapping[str, float]
    holding: str | None = None
    objects: Mapping[str, ObjectState] = field(default_factory=dict)
    skill: SkillInfo | None = None
    gripper: Vec3 | None = None


# -- configuration ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ObjectConfig:
    """An object of the scene: its ``name``, where it is (``position``, its centre), where a task wants
    it (``target``; None: nowhere in particular) and whether it is in the scene from the start
    (``present`` False: not until a ``spawn`` disturbance brings it). A domain's objects are a subclass
    (the tabletop's: :class:`rbt_cli.tabletop.config.TabletopObject`, with its shape and colour)."""

    name: str
    position: Vec3
    target: Vec3 | None = None
    present: bool = True


@dataclass(frozen=True)
class Region:
    """An axis-aligned rectangle (x, y), e.g. where random positions are drawn."""

    low: tuple[float, float]
    high: tuple[float, float]


@dataclass(frozen=True)
class WorldConfig:
    """A scene, as every kind of world reads it: its objects, the tree's tick rate, the seed of its
    random draws. Settings that only one kind reads (the simulator's ``physics_hz``, say) stay in
    ``settings`` as given in the scenario, checked by that kind; a domain's own scene is a subclass
    (the tabletop's: :class:`rbt_cli.tabletop.config.TabletopConfig`, with its table, robot,
    containers and regions)."""

    objects: tuple[ObjectConfig, ...]
    tick_hz: float = 30.0
    seed: int = 0
    settings: Mapping[str, Any] = field(default_factory=dict, compare=False, hash=False)

    @functools.cached_property
    def names(self) -> tuple[str, ...]:
        return tuple(o.name for o in self.objects)

    @functools.cached_property
    def indices(self) -> Mapping[str, int]:
        """Each object's name -> the index of the first object of that name: what ``name in`` and
        :meth:`object` look up, so that checks of many objects are not quadratic."""
        first: dict[str, int] = {}
        for i, o in enumerate(self.objects):
            first.setdefault(o.name, i)
        return first

    def object(self, name: str) -> ObjectConfig:
        """The first object called ``name``; KeyError if there is none."""
        return self.objects[self.indices[name]]


@dataclass(frozen=True)
class Disturbance:
    """Something a person does to the scene: ``move`` an object (to ``to``), ``knock`` it (to ``to`` or
    back to its initial pose), ``spawn`` one that is not present (at ``to`` or its ``position``), or
    ``remove`` one from the scene.

    Fired once, at sim time ``at`` or on the first tick that condition label ``when`` holds
    (after ``delay`` seconds of sim time).
    """

    kind: str  # "move" | "knock" | "spawn" | "remove"
    object: str
    to: Vec3 | None = None  # knock with no "to": back to its initial pose on the table
    at: float | None = None
    when: str | None = None
    delay: float = 0.0
    label: str = ""


# -- the world and its optional abilities ----------------------------------------------------------------


class World(Protocol):
    """A robot and its scene. Every call is cheap except :meth:`step` in simulation."""

    @property
    def config(self) -> WorldConfig: ...
    @property
    def time(self) -> float: ...
    @property
    def tick_period(self) -> float: ...
    def sense(self) -> Observation: ...
    def step(self) -> None: ...
    def skill(self, verb: str, params: Mapping[str, str]) -> Skill: ...
    def disturb(self, disturbance: Disturbance) -> None: ...
    def halt(self) -> None: ...
    def close(self) -> None: ...


@runtime_checkable
class Focuses(Protocol):
    """A world that can sense only what a run reads: ``focus(conditions, values)`` names the labels the
    tree will look at (a tabletop of N objects has N² pair labels; a run reads a few)."""

    def focus(self, conditions: AbstractSet[str], values: AbstractSet[str]) -> None: ...


@runtime_checkable
class Renders(Protocol):
    """A world that can draw itself: a PNG of the scene."""

    def render(self, path: str | Path, width: int = 640, height: int = 480) -> Path: ...


@runtime_checkable
class Films(Protocol):
    """A world that can give a picture of itself as pixels: an ``(height, width, 3)`` uint8 RGB array
    (for videos; :class:`Renders` writes a PNG)."""

    def frame(self, width: int = 640, height: int = 480) -> Any: ...


@runtime_checkable
class Retreats(Protocol):
    """A world whose arm can move clear of the scene (e.g. before a final picture)."""

    def retreat(self) -> Skill: ...


@runtime_checkable
class ReportsTimes(Protocol):
    """A world that keeps a breakdown of where its wall time went (``{"physics_s": ..., ...}``)."""

    def time_breakdown(self) -> dict[str, float]: ...


# -- kinds of worlds -------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SkillPattern:
    """An action label a world serves: ``"pick {obj}"`` asks the world for skill ``verb`` "pick" with
    ``params`` {"obj": ...}. Parameters in ``objects`` must name an object of the world."""

    pattern: str
    verb: str
    objects: tuple[str, ...] = ()
    description: str = ""


@dataclass(frozen=True)
class Vocabulary:
    """What a configured world offers the tree: sensed condition labels, sensed value names, skills,
    and its objects. Known from the configuration alone, before the world is opened.

    What the labels mean, where the tree needs to know it, the world kind says (each None: the world has
    no such notion): ``presence(obj)``, the condition that holds while ``obj`` is in the scene (a subtask
    binding an absent object is inactive); ``goal_value(label, obj)``, the value that says how far
    ``obj`` is from postcondition ``label`` (a stall names it; ``goal_distance`` reads it), or None;
    ``skill_problem(skill, params)``, why a skill label's parameters beyond its ``objects`` name
    nothing of the world (``place a in nowhere``), or ''."""

    conditions: AbstractSet[str]  # a frozenset, or a set that knows its members without listing them
    values: AbstractSet[str]
    skills: tuple[SkillPattern, ...]
    objects: tuple[str, ...]
    presence: Callable[[str], str] | None = None
    goal_value: Callable[[str, str], str | None] | None = None
    skill_problem: Callable[[SkillPattern, Mapping[str, str]], str] | None = None
    #: what the labels' placeholders may name, by what they are (``{"objects": ..., "regions": ...}``),
    #: for messages; empty: the objects alone
    names: Mapping[str, tuple[str, ...]] = field(default_factory=dict)


def _no_problems(config: WorldConfig) -> list[Problem]:
    return []


def expand(patterns: tuple[str, ...], objects: tuple[str, ...]) -> frozenset[str]:
    """Every label the patterns give when each placeholder names an object (``"{obj} placed"`` with
    objects a, b: ``"a placed"``, ``"b placed"``; two placeholders give every ordered pair of distinct
    objects)."""
    out: set[str] = set()
    for pattern in patterns:
        names = placeholders(pattern)
        for combo in itertools.permutations(objects, len(names)):
            out.add(substitute(pattern, dict(zip(names, combo, strict=True))))
    return frozenset(out)


@dataclass(frozen=True)
class WorldKind:
    """A kind of world, as ``--mode`` names it.

    What it senses and serves, as patterns whose placeholders name objects: ``conditions``
    (``"{obj} placed"``), ``values`` (``"distance {obj}"``) and ``skills``. They are expanded over a
    configuration's objects into its :class:`Vocabulary` (unless the kind gives its own ``vocabulary``
    function), known before anything is opened, so ``rbt validate`` needs no world.

    ``check(config)``: the kind's own checks of a configuration, as problems whose ``path`` is relative
    to the scenario's ``world`` (``"objects[0].target"``); run before anything is opened, once: ``open``
    is given a configuration the scenario checks (schema, reading, ``check``) passed, and trusts it.
    ``settings``: JSON Schema ``properties`` of the world settings only this kind reads (they arrive in
    ``WorldConfig.settings``). ``accept(config, point)``: where a random layout may put an object (e.g.
    the arm's reach); None accepts every point of the region.
    """

    name: str
    description: str
    open: Callable[[WorldConfig], World]
    conditions: tuple[str, ...] = ()
    values: tuple[str, ...] = ()
    skills: tuple[SkillPattern, ...] = ()
    check: Callable[[WorldConfig], list[Problem]] = _no_problems
    settings: Mapping[str, Any] = field(default_factory=dict)
    accept: Callable[[WorldConfig, Vec3], bool] | None = None
    vocabulary: Callable[[WorldConfig], Vocabulary] | None = None
    provider: str = "built-in"
    #: open a world that shows itself in a window (``rbt run --gui``), if the kind can
    open_window: Callable[[WorldConfig], World] | None = None
    #: raise a usage error (an :class:`~rbt_cli.errors.RbtError` of exit code 2, with the install hint)
    #: when this machine cannot open a world of the kind (an optional library is not installed);
    #: called before a world is opened
    requires: Callable[[], None] | None = None
    #: fields the kind adds to a run's JSON summary, from the run's last observation (the tabletop's
    #: simulator adds ``boxes``, derived from the observation's objects and conditions)
    summary: Callable[[Observation], Mapping[str, Any]] | None = None
    #: how a scenario for this kind is read and checked beyond the schema: an object of the protocol
    #: ``rbt_cli.scenario.model.ScenarioChecks`` (the tabletop kinds': ``rbt_cli.tabletop.checks``);
    #: None: the generic reading (``rbt_cli.scenario.world.GENERIC``: no tabletop fields)
    scenario: Any = None

    def require(self) -> None:
        """Raise the kind's usage error (:attr:`requires`: an optional library it needs is not
        installed) when this machine cannot open a world of the kind; the commands that open worlds
        ask before any work."""
        if self.requires is not None:
            self.requires()

    def vocabulary_for(self, config: WorldConfig) -> Vocabulary:
        """What a world of this kind with ``config`` senses and serves."""
        if self.vocabulary is not None:
            return self.vocabulary(config)
        names = config.names
        return Vocabulary(expand(self.conditions, names), expand(self.values, names), self.skills, names)
