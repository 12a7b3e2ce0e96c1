"""The parsed scenario: which LTM and task, the world and its kind, the subtasks with their conditions
and stimuli, the preemption policy, budgets and disturbances. Loading lives in ``rbt_cli.scenario``."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from rbt_cli.tree.spec import Preemption, SubtaskSpec
from rbt_cli.worlds.base import Disturbance, WorldConfig


@dataclass(frozen=True)
class Budget:
    ticks: int = 20_000
    sim_time_s: float = 600.0


@dataclass(frozen=True)
class Scenario:
    """``kind``: the world kind the scenario was checked for (``--mode``), e.g. ``"sim"``."""

    path: Path
    name: str
    ltm: tuple[Path, ...]  # the LTMs composed, in order (``rbt_cli.ltm.loader.SHIPPED`` for rbt's own)
    task: str
    world: WorldConfig
    subtasks: tuple[SubtaskSpec, ...]
    priority: str = "eps"
    preemption: Preemption = Preemption()
    budget: Budget = Budget()
    disturbances: tuple[Disturbance, ...] = ()
    description: str = ""
    kind: str = "sim"
