"""The parsed scenario: which LTM and task, the world and its kind, the subtasks with their conditions
and stimuli, the preemption policy, budgets and disturbances. Loading lives in ``rbt_cli.scenario``."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from rbt_cli.errors import Problem
from rbt_cli.ltm.model import LtmIndex
from rbt_cli.tree.instantiate import PlanNode
from rbt_cli.tree.registry import SensedKind
from rbt_cli.tree.spec import Preemption, SubtaskSpec
from rbt_cli.worlds.base import Disturbance, Region, Vec3, Vocabulary, WorldConfig, WorldKind

#: ``senses(kind, label)``: whether a condition or value label is sensed (by the world or a plugin)
Senses = Callable[[SensedKind, str], bool]
Found = tuple[list[Problem], list[Problem]]  # (errors, warnings)


class ScenarioChecks(Protocol):
    """How a world kind reads and checks a scenario, before anything is opened (``WorldKind.scenario``:
    the tabletop kinds' is ``rbt_cli.tabletop.checks.TABLETOP``). Every problem is located (file, node,
    JSON path); :func:`rbt_cli.scenario.check_scenario` calls these in this order."""

    COLORS: Mapping[str, tuple[float, float, float, float]]  # colour names the schema allows

    def parse_world(
        self, shown: str, w: dict[str, Any], kind: WorldKind, seed_override: int | None
    ) -> tuple[WorldConfig, list[Problem]]: ...
    def parse_subtasks(
        self,
        shown: str,
        raw: list[dict[str, Any]],
        index: LtmIndex | None,
        vocabulary: Vocabulary,
        senses: Senses,
        *,
        world: WorldConfig | None = None,
        patterns: Mapping[str, Sequence[str]] | None = None,
        task: str = "rbt_root",
    ) -> tuple[tuple[SubtaskSpec, ...], list[Problem]]: ...
    def check_tasks(
        self,
        shown: str,
        world: WorldConfig,
        subtasks: Sequence[SubtaskSpec],
        plans: Sequence[PlanNode | None],
        accept: Callable[[WorldConfig, Vec3], bool] | None = None,
    ) -> list[Problem]: ...
    def region_of(self, world: Mapping[str, Any]) -> Region | None: ...
    def parse_disturbances(
        self,
        shown: str,
        raw: list[dict[str, Any]],
        vocabulary: Vocabulary,
        senses: Senses,
        *,
        world: WorldConfig,
        region: Region | None = None,
        accept: Callable[[WorldConfig, Vec3], bool] | None = None,
    ) -> tuple[tuple[Disturbance, ...], list[Problem]]: ...
    def check_destinations(
        self, shown: str, cfg: WorldConfig, disturbances: Sequence[Disturbance], kind: WorldKind
    ) -> Found: ...
    def goal_problems(
        self,
        shown: str,
        subtasks: Sequence[SubtaskSpec],
        disturbances: Sequence[Disturbance],
        world: WorldConfig,
        sim_time_s: float,
    ) -> Found: ...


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
