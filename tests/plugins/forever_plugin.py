"""A test plugin: ``pick {obj}`` never finishes (RUNNING forever), so a run only ends on Ctrl-C."""

from __future__ import annotations

from rbt_cli.plugin import LeanBehaviour, Registry, Status


class Forever(LeanBehaviour):
    def update(self) -> Status:
        return Status.RUNNING


def register(registry: Registry) -> None:
    registry.action("pick {obj}", lambda ctx, label, obj: Forever(label))
    registry.condition("always true", lambda ctx, label: _Const(label, True))


class _Const(LeanBehaviour):
    def __init__(self, name: str, value: bool) -> None:
        super().__init__(name)
        self.value = value

    def update(self) -> Status:
        return Status.SUCCESS if self.value else Status.FAILURE
