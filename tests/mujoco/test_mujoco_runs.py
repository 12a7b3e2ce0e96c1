"""The paper's scenarios in MuJoCo give what they give in pybullet: the same outcome, the same order of
loads, the same preemptions and loads per subtask (pybullet's as recorded in tests/golden/)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
from typer.testing import CliRunner

from rbt_cli.cli import app

os.environ.setdefault("MUJOCO_GL", "egl")
pytest.importorskip("mujoco", reason="the mujoco extra is not installed (pip install 'rbt-cli[mujoco]')")

pytestmark = pytest.mark.sim

ROOT = Path(__file__).resolve().parents[2]


def _loads(summary: dict[str, object]) -> list[tuple[object, ...]]:
    subtasks = summary["subtasks"]
    assert isinstance(subtasks, list)
    return [(s["name"], s["loads"], s["preemptions"], s["goal"]) for s in subtasks]


@pytest.mark.parametrize("name", ["case1", "case2", "disturbance", "knocked-off"])
def test_a_paper_scenario_runs_in_mujoco_as_in_pybullet(name: str) -> None:
    pybullet = json.loads((ROOT / "tests/golden" / f"{name}-sim.json").read_text())["summary"]
    result = CliRunner().invoke(
        app, ["run", str(ROOT / f"scenarios/{name}.json"), "--mode", "mujoco", "--format", "json"]
    )
    assert result.exit_code == 0, result.output
    mujoco = json.loads(result.stdout)
    assert mujoco["mode"] == "mujoco"
    for key in ("goal_reached", "outcome", "order", "preemptions", "unfired"):
        assert mujoco[key] == pybullet[key], key
    assert _loads(mujoco) == _loads(pybullet)
    assert {n: b["placed"] for n, b in mujoco["boxes"].items()} == {
        n: b["placed"] for n, b in pybullet["boxes"].items()
    }


def test_rbt_bench_runs_the_rbt_and_the_bt_in_mujoco() -> None:
    result = CliRunner().invoke(
        app, ["bench", "case1", "--mode", "mujoco", "--repeat", "1", "--format", "json"]
    )
    assert result.exit_code == 0, result.output
    rows = json.loads(result.stdout)["results"]
    assert [(r["method"], r["mode"], r["success_rate"]) for r in rows] == [
        ("RBT", "mujoco", 1.0),
        ("BT", "mujoco", 1.0),
    ]
    assert all(r["sim_time_s"] > 10 for r in rows)
