"""A test plugin that adds (not replaces): a priority function and a condition."""

from __future__ import annotations

from rbt_cli.plugin import Registry


def step(theta: float, theta_min: float, theta_max: float) -> float:
    """1 within reach, else 0."""
    return 1.0 if theta < theta_max else 0.0


def register(registry: Registry) -> None:
    registry.priority("step", step)
