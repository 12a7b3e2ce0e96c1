"""The reach audit's protocol (:func:`rbt_cli.bench.audit.reach_trial`) and the reach model agree close to
the base and low, where the arm comes down from above (bench/reach.json at b91a188: 7 false accepts)."""

from __future__ import annotations

import pytest

from rbt_cli.bench.audit import TabletopObject, reach_trial
from rbt_cli.sim.kind import default_config
from rbt_cli.sim.world import PandaWorld
from rbt_cli.tabletop import reach
from tests.tabletop.test_reach import NEAR_BASE_LOW


@pytest.mark.sim
def test_close_to_the_base_and_low_the_model_refuses_what_the_arm_cannot_come_down_to() -> None:
    config = default_config(objects=(TabletopObject("aside", (1.5, 1.5, 0.025)),))
    with PandaWorld(config) as world:
        for point, yaw in NEAR_BASE_LOW:
            trial = reach_trial(world, point, yaw)
            assert not trial.reached and {2, 4} <= set(trial.at_limit)
            assert not reach.reachable(point, config.robot_base, yaw)
