"""Scenario files: read, check against the schema, then check the meaning for a world kind, before any
physics starts; and the one way to build a scenario's RBT. Every problem names the file, the subtask
or object, and the JSON path. See README "Scenario format"."""

from rbt_cli.scenario.check import (
    DEFAULT_KIND,
    CompiledScenario,
    ScenarioReport,
    build_rbt,
    check_scenario,
    compile_scenario,
    load_scenario,
)
from rbt_cli.scenario.model import Budget, Scenario

__all__ = [
    "DEFAULT_KIND",
    "Budget",
    "CompiledScenario",
    "Scenario",
    "ScenarioReport",
    "build_rbt",
    "check_scenario",
    "compile_scenario",
    "load_scenario",
]
