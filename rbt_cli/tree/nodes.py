"""Composites and decorators that py_trees lacks: Table I's parallel "M" policy, and a sim-time timeout."""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence

import py_trees
from py_trees.behaviour import Behaviour
from py_trees.common import Status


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

    def update(self) -> Status:
        if self.decorated.status == Status.RUNNING and self.clock() - self.started >= self.seconds:
            self.feedback_message = f"timed out after {self.seconds:g} s"
            return Status.FAILURE
        return self.decorated.status
