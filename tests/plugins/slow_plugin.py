"""A test plugin: ``pick {obj}`` takes 20 ms of wall time per tick and never finishes, so every run
lasts until its tick budget: sweeps of it can be interrupted, resumed and have workers killed."""

from __future__ import annotations

import time

from rbt_cli.plugin import LeanBehaviour, Registry, Status


class Slow(LeanBehaviour):
    def update(self) -> Status:
        time.sleep(0.02)
        return Status.RUNNING


def register(registry: Registry) -> None:
    registry.action("pick {obj}", lambda ctx, label, obj: Slow(label))
