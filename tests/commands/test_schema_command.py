"""`rbt schema scenario` and `rbt schema run`: the scenario schema with every world kind's settings
and the colour names, and a schema that real `rbt run --format json` summaries satisfy."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from jsonschema import Draft202012Validator
from typer.testing import CliRunner

from rbt_cli.cli import app
from rbt_cli.events import FailureReason, Outcome
from rbt_cli.tabletop.vocabulary import COLORS

ROOT = Path(__file__).resolve().parents[2]
runner = CliRunner()


def schema(kind: str) -> dict[str, Any]:
    result = runner.invoke(app, ["schema", kind])
    assert result.exit_code == 0, result.output
    doc: dict[str, Any] = json.loads(result.stdout)
    Draft202012Validator.check_schema(doc)
    return doc


def test_the_scenario_schema_has_the_world_settings_and_the_colour_names() -> None:
    doc = schema("scenario")
    world = doc["properties"]["world"]["properties"]
    assert {"physics_hz", "skill_timeout_s", "objects", "containers", "regions"} <= set(world)
    assert doc["$defs"]["color"]["then"]["enum"] == list(COLORS)
    validator = Draft202012Validator(doc)
    for f in sorted(ROOT.glob("scenarios/*.json")):
        assert list(validator.iter_errors(json.loads(f.read_text()))) == [], f


def summary(args: list[str]) -> dict[str, Any]:
    result = runner.invoke(app, ["run", *args, "--format", "json"])
    assert result.exit_code in (0, 1), result.output  # 1: a budget run
    doc: dict[str, Any] = json.loads(result.stdout)
    return doc


def check_summary(run: dict[str, Any], doc: dict[str, Any]) -> None:
    assert [e.message for e in Draft202012Validator(run).iter_errors(doc)] == []
    assert set(doc) <= set(run["properties"]), "a summary field the run schema does not describe"


@pytest.mark.sim
def test_real_run_summaries_satisfy_the_run_schema() -> None:
    run = schema("run")
    assert run["properties"]["outcome"]["enum"] == [o.value for o in Outcome]
    assert run["properties"]["reason"]["enum"] == [r.value for r in FailureReason] + [None]
    instant = summary([str(ROOT / "scenarios/case1.json"), "-m", "instant"])
    check_summary(run, instant)
    # "objects" is required by the schema: every mode's summary has it (SPEC §5)
    assert set(instant["objects"]) == {"b_box", "g_box", "r_box"}
    sim = summary([str(ROOT / "scenarios/case1.json"), "-m", "sim", "--max-ticks", "3"])
    check_summary(run, sim)
    assert "boxes" in sim and "world_time_s" in sim
