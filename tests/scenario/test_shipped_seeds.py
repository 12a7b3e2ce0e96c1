"""Every shipped scenario is valid in the simulator for each of the seeds the audits, sweeps and
``rbt bench --seeds 20`` run it with (0-19): a seed's random draws never make a shipped task one that
``rbt validate`` refuses. (Its physics is the audits': ``python -m rbt_cli.bench.audit contacts``.)"""

from __future__ import annotations

from pathlib import Path

import pytest

from rbt_cli.builtin import builtin_registry
from rbt_cli.data import shipped_scenarios
from rbt_cli.scenario.check import check_scenario


@pytest.mark.parametrize("path", shipped_scenarios(), ids=lambda p: p.stem)
def test_every_seed_of_a_shipped_scenario_is_valid_in_the_simulator(path: Path) -> None:
    registry = builtin_registry()
    refused = {}
    for seed in range(20):
        report = check_scenario(path, registry, kind="sim", seed=seed)
        if report.errors:
            refused[seed] = [p.message for p in report.errors]
    assert refused == {}
