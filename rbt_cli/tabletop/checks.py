"""The tabletop kinds' reading and checks of a scenario (their ``WorldKind.scenario``; the protocol is
:class:`rbt_cli.scenario.model.ScenarioChecks`), run by the generic scenario layer
(``rbt_cli.scenario.check``) before anything is opened:

- :func:`parse_world`: the scene (shapes, containers, regions, seeded random positions, colours), and
  what every object and target must be (finite, apart, resting on something: :mod:`.scene`);
- :func:`parse_subtasks` and :func:`parse_disturbances`, against the vocabulary (:mod:`.subtasks`);
- :func:`check_tasks`: what each subtask's plan asks of the objects (grasp, fit, reach: :mod:`.tasks`);
- :func:`check_destinations` and :func:`goal_problems`: where disturbances put objects, and goals that
  contradict each other or cannot hold.

A plugin world's kind that names no ``scenario`` of its own is read by these too (the registry's
default, ``rbt_cli.builtin``), without the resting checks (``WorldKind.tabletop`` False).
"""

from rbt_cli.tabletop.random_draws import region_of
from rbt_cli.tabletop.scene import check_destinations, parse_world
from rbt_cli.tabletop.subtasks import goal_problems, parse_disturbances, parse_subtasks
from rbt_cli.tabletop.tasks import check_tasks, task_problem
from rbt_cli.tabletop.vocabulary import COLORS

__all__ = [
    "COLORS",
    "check_destinations",
    "check_tasks",
    "goal_problems",
    "parse_disturbances",
    "parse_subtasks",
    "parse_world",
    "region_of",
    "task_problem",
]
