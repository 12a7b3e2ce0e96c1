"""A tower of six 5 cm cubes from random starts (:func:`rbt_cli.bench.audit.tower_scenario`) that failed
on the arm's clearance: seed 11 (bench/towers.json at b91a188, ``no progress``: ``panda_link5`` on
``c5`` as the arm came down to ``c6`` beside the tower of five; the clearance checked the posture the
IK had from the joints as they were, not the reach model's, which the arm was drawn to)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from rbt_cli.bench.audit import tower_scenario, watched_run


@pytest.mark.sim
@pytest.mark.slow  # about 1,200 ticks of physics
def test_tower_of_six_seed_11_reaches_its_goal(tmp_path: Path) -> None:
    path = tmp_path / "tower6.json"
    path.write_text(json.dumps(tower_scenario(6)))
    run = watched_run(path, 11)
    assert run["outcome"] == "goal" and run["goal"] is True, run["message"]
