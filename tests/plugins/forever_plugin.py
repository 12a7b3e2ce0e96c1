"""A test plugin: ``pick {obj}`` never finishes (RUNNING forever), so a run only ends on Ctrl-C."""

from __future__ import annotations

from py_trees.common import Status

from rbt_cli.tree.rbt import LeanBehaviour
from rbt_cli.tree.registry import LeafRegistry


class Forever(LeanBehaviour):
    def update(self) -> Status:
        return Status.RUNNING


def register(registry: LeafRegistry) -> None:
    registry.action("pick {obj}", lambda ctx, label, obj: Forever(label))
    registry.condition("always true", lambda ctx, label: _Const(label, True))


class _Const(LeanBehaviour):
    def __init__(self, name: str, value: bool) -> None:
        super().__init__(name)
        self.value = value

    def update(self) -> Status:
        return Status.SUCCESS if self.value else Status.FAILURE
