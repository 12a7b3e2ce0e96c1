"""The tabletop kinds' reading and checks of a scenario (their ``WorldKind.scenario``; the protocol is
:class:`rbt_cli.scenario.model.ScenarioChecks`), run by the generic scenario layer
(``rbt_cli.scenario.check``) before anything is opened:

- ``parse_world``: the scene (shapes, containers, regions, seeded random positions, colours), and what
  every object and target must be (finite, apart, resting on the table, a container floor or another
  object: :mod:`.scene`);
- ``parse_subtasks`` and ``parse_disturbances``: the generic reading (:mod:`rbt_cli.scenario.subtasks`)
  with the tabletop's own checks of a label and of a disturbance (:mod:`.subtasks`);
- ``check_tasks``: what each subtask's plan asks of the objects (grasp, fit, reach: :mod:`.tasks`);
- ``check_destinations`` and ``goal_problems``: where disturbances put objects, and goals that
  contradict each other or cannot hold.

A plugin world for a tabletop may name :data:`TABLETOP` as its kind's ``scenario`` too.
"""

from __future__ import annotations

import functools

from rbt_cli.scenario import subtasks as generic
from rbt_cli.scenario.random_draws import region_of
from rbt_cli.tabletop import scene, subtasks, tasks
from rbt_cli.tabletop.vocabulary import COLORS


class TabletopChecks:
    """The reading and checks above, as one object."""

    COLORS = COLORS
    parse_world = staticmethod(scene.parse_world)
    parse_subtasks = staticmethod(
        functools.partial(
            generic.parse_subtasks, condition_problem=subtasks.condition_problem, goal_hint=subtasks.goal_hint
        )
    )
    check_tasks = staticmethod(tasks.check_tasks)
    region_of = staticmethod(region_of)
    parse_disturbances = staticmethod(
        functools.partial(
            generic.parse_disturbances,
            disturbance_problem=subtasks.disturbance_problem,
            rest_z=subtasks.rest_z,
        )
    )
    check_destinations = staticmethod(scene.check_destinations)
    goal_problems = staticmethod(subtasks.goal_problems)


TABLETOP = TabletopChecks()
