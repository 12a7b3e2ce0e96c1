"""The tabletop kinds' reading and checks of a scenario (their ``WorldKind.scenario``; the protocol is
:class:`rbt_cli.scenario.model.ScenarioChecks`), run by the generic scenario layer
(``rbt_cli.scenario.check``) before anything is opened:

- ``parse_world``: the scene (shapes, containers, regions, seeded random positions, colours), and what
  every object and target must be (finite, apart, resting on something: :mod:`.scene`);
- ``parse_subtasks`` and ``parse_disturbances``, against the vocabulary (:mod:`.subtasks`);
- ``check_tasks``: what each subtask's plan asks of the objects (grasp, fit, reach: :mod:`.tasks`);
- ``check_destinations`` and ``goal_problems``: where disturbances put objects, and goals that
  contradict each other or cannot hold.

:data:`TABLETOP` is the tabletop kinds' (objects rest on the table top, a container floor or another
object: SPEC §5). :data:`UNRESTING` is what a plugin world's kind that names no ``scenario`` of its own
is read by (the registry's default, set by ``rbt_cli.builtin``): the same reading without the resting
checks (a rail's tokens rest on nothing).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from rbt_cli.errors import Problem
from rbt_cli.tabletop import scene
from rbt_cli.tabletop.random_draws import region_of
from rbt_cli.tabletop.subtasks import goal_problems, parse_disturbances, parse_subtasks
from rbt_cli.tabletop.tasks import check_tasks, task_problem
from rbt_cli.tabletop.vocabulary import COLORS
from rbt_cli.worlds.base import Disturbance, WorldConfig, WorldKind


@dataclass(frozen=True)
class TabletopChecks:
    """The reading and checks above; ``resting``: objects, targets and disturbance destinations must
    rest on something (neither inside the table nor floating)."""

    resting: bool

    # what does not depend on resting
    COLORS = COLORS
    task_problem = staticmethod(task_problem)
    parse_subtasks = staticmethod(parse_subtasks)
    check_tasks = staticmethod(check_tasks)
    region_of = staticmethod(region_of)
    parse_disturbances = staticmethod(parse_disturbances)
    goal_problems = staticmethod(goal_problems)

    def parse_world(
        self, shown: str, w: dict[str, Any], kind: WorldKind, seed_override: int | None
    ) -> tuple[WorldConfig, list[Problem]]:
        return scene.parse_world(shown, w, kind, seed_override, resting=self.resting)

    def check_destinations(
        self, shown: str, cfg: WorldConfig, disturbances: Sequence[Disturbance], kind: WorldKind
    ) -> tuple[list[Problem], list[Problem]]:
        return scene.check_destinations(shown, cfg, disturbances, kind, resting=self.resting)


TABLETOP = TabletopChecks(resting=True)
UNRESTING = TabletopChecks(resting=False)
