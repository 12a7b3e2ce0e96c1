"""Shipped scenarios by name: `rbt scenarios` lists them, `rbt run NAME` runs one from any folder."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from rbt_cli.cli import app
from rbt_cli.data import scenario_path, shipped_scenarios

runner = CliRunner()


def test_scenarios_lists_every_shipped_scenario_with_its_description() -> None:
    result = runner.invoke(app, ["scenarios", "--format", "json"])
    assert result.exit_code == 0, result.output
    rows = json.loads(result.stdout)["scenarios"]
    assert [r["name"] for r in rows] == [p.stem for p in shipped_scenarios()]
    assert {"case1", "case2", "stack", "bins", "push", "clear-table"} <= {r["name"] for r in rows}
    assert all(r["description"] for r in rows)


def test_a_shipped_scenario_runs_by_name_from_any_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    result = runner.invoke(app, ["run", "case1", "-m", "instant", "-f", "json"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["outcome"] == "goal"


def test_a_path_is_a_path_and_an_unknown_name_stays_what_was_typed(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "case1").write_text("{}")  # a file of that name here wins over the shipped one
    assert scenario_path("case1") == Path("case1")
    assert scenario_path("nosuch") == Path("nosuch")
    assert scenario_path("./case2") == Path("case2") and scenario_path("case2.json") == Path("case2.json")
    assert scenario_path("case2").name == "case2.json" and scenario_path("case2").is_file()
    result = runner.invoke(app, ["run", "nosuch", "-m", "instant"])
    assert result.exit_code == 1 and "nosuch: does not exist" in result.output
