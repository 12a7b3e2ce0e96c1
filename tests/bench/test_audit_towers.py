"""A tower of six 5 cm cubes from random starts (:func:`rbt_cli.bench.audit.tower_scenario`) that failed
on the arm's clearance: seed 11 (bench/towers.json at b91a188, ``no progress``). ``panda_link5`` met
``c5``: coming down to ``c6`` beside the tower of five (the clearance checked the posture the IK had
from the joints as they were, not the reach model's that the arm was drawn to), and rising from it
(the place after the pick drew the arm back to the model's pose while the hand was still low)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from rbt_cli.bench.audit import tower_scenario, watched_run


@pytest.mark.sim
@pytest.mark.slow  # about 600 ticks of physics
def test_tower_of_six_seed_11_reaches_its_goal_touching_nothing_it_does_not_hold(tmp_path: Path) -> None:
    path = tmp_path / "tower6.json"
    path.write_text(json.dumps(tower_scenario(6)))
    run = watched_run(path, 11)
    assert run["outcome"] == "goal" and run["goal"] is True, run["message"]
    assert [c for c in run["contacts"] if c["kind"] == "other"] == []
