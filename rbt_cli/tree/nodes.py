"""Composites and decorators that py_trees lacks (Table I's parallel "M" policy, a sim-time timeout),
and cheap construction for the nodes the Instantiator builds at every reconfiguration.

Why cheap construction: ``py_trees.behaviour.Behaviour.__init__`` gives every node a ``uuid.uuid4()``,
which reads ``os.urandom`` -- about 2.3 µs of a node's 3 µs construction here, so building the 7-node
sort-box subtree cost about as much as a whole tick. :func:`init_behaviour` does exactly what
``Behaviour.__init__`` does, with a process-unique id instead (a real ``uuid.UUID``: a random
per-process prefix and a counter). It checks once, at import, that py_trees' constructor still sets the
attributes it knows, and otherwise falls back to calling it.
"""

from __future__ import annotations

import itertools
import uuid
from collections.abc import Callable, Iterator, Sequence

import py_trees
from py_trees.behaviour import Behaviour
from py_trees.common import BlackBoxLevel, Status

from rbt_cli.worlds.base import TIME_EPS

_KNOWN_ATTRS = frozenset(
    {"id", "name", "blackboards", "qualified_name", "status", "iterator", "parent", "children", "logger",
     "feedback_message", "blackbox_level"}
)  # fmt: skip


class _Probe(Behaviour):
    def update(self) -> Status:
        return Status.INVALID


_FAST = frozenset(vars(_Probe("probe"))) == _KNOWN_ATTRS
_ID_PREFIX = uuid.uuid4().int & ~((1 << 64) - 1)
_ids = itertools.count(1)
_new, _set, _safe = object.__new__, object.__setattr__, uuid.SafeUUID.unknown
# py_trees' Logger only holds the node name as a prefix; nodes of the same name can share one.
_loggers: dict[str, py_trees.logging.Logger] = {}


def _next_id() -> uuid.UUID:
    u = _new(uuid.UUID)
    _set(u, "int", _ID_PREFIX | next(_ids))
    _set(u, "is_safe", _safe)
    return u


def init_behaviour(self: Behaviour, name: str) -> None:
    """``Behaviour.__init__(self, name)`` without the uuid4 system call (see the module docstring)."""
    if not _FAST:
        Behaviour.__init__(self, name)
        return
    self.id = _next_id()
    self.name = name
    self.blackboards = []
    self.qualified_name = f"{self.__class__.__qualname__}/{name}"
    self.status = Status.INVALID
    self.iterator = self.tick()
    self.parent = None
    self.children = []
    logger = _loggers.get(name)
    if logger is None:
        logger = _loggers[name] = py_trees.logging.Logger(name)
    self.logger = logger
    self.feedback_message = ""
    self.blackbox_level = BlackBoxLevel.NOT_A_BLACKBOX


def _init_composite(self: py_trees.composites.Composite, name: str, children: Sequence[Behaviour]) -> None:
    init_behaviour(self, name)
    for child in children:
        self.add_child(child)
    self.current_child = None


class _Memoryless:
    """Mixin: a memoryless py_trees composite (same class, same tick), built cheaply."""

    def __init__(self, name: str, children: Sequence[Behaviour] = ()) -> None:
        if not _FAST:
            super().__init__(name, memory=False, children=list(children))  # type: ignore[call-arg]
            return
        _init_composite(self, name, children)  # type: ignore[arg-type]
        self.memory = False


class LeanSequence(_Memoryless, py_trees.composites.Sequence):
    """A memoryless ``py_trees.composites.Sequence``."""


class LeanSelector(_Memoryless, py_trees.composites.Selector):
    """A memoryless ``py_trees.composites.Selector`` (a fallback)."""


class ParallelAtLeast(py_trees.composites.Composite):
    """Tick every child each tick (never synchronised). SUCCESS once at least ``m`` children succeed,
    FAILURE once more than ``n - m`` fail (Table I, BehaviorTree.CPP's success/failure counts),
    otherwise RUNNING. Running children are stopped when it completes."""

    def __init__(self, name: str, m: int, children: Sequence[Behaviour] | None = None) -> None:
        super().__init__(name, children)
        self.m = m

    def tick(self) -> Iterator[Behaviour]:
        if self.status != Status.RUNNING:
            for child in self.children:
                if child.status != Status.INVALID:
                    child.stop(Status.INVALID)
            self.initialise()
        for child in self.children:
            yield from child.tick()
        ok = sum(1 for c in self.children if c.status == Status.SUCCESS)
        failed = sum(1 for c in self.children if c.status == Status.FAILURE)
        new_status = Status.RUNNING
        if ok >= self.m:
            new_status = Status.SUCCESS
        elif failed > len(self.children) - self.m:
            new_status = Status.FAILURE
        self.current_child = self.children[-1] if self.children else None
        if new_status != Status.RUNNING:
            self.stop(new_status)
        self.status = new_status
        yield self

    def stop(self, new_status: Status = Status.INVALID) -> None:
        for child in self.children:
            if child.status == Status.RUNNING:
                child.stop(Status.INVALID)
        super().stop(new_status)


class SimTimeout(py_trees.decorators.Decorator):
    """FAILURE if the child is still RUNNING ``seconds`` after it started, measured on ``clock``
    (the world's sim time, so a timeout means the same at any real-time factor)."""

    def __init__(self, name: str, child: Behaviour, seconds: float, clock: Callable[[], float]) -> None:
        super().__init__(name=name, child=child)
        self.seconds = seconds
        self.clock = clock
        self.started = 0.0

    def initialise(self) -> None:
        self.started = self.clock()
        self.feedback_message = ""

    def update(self) -> Status:
        # the sim clock is physics steps / physics_hz: 2.0 s can come out as 1.9999999999999998
        if self.decorated.status == Status.RUNNING and self.clock() - self.started >= self.seconds - TIME_EPS:
            self.feedback_message = f"timed out after {self.seconds:g} s"
            return Status.FAILURE
        return self.decorated.status
