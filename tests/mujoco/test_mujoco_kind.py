"""``--mode mujoco`` where MuJoCo is not installed: bad usage (exit 2) naming the install, before any
world is opened or any run made. No physics: runs in the fast lane."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from rbt_cli.cli import app

ROOT = Path(__file__).resolve().parents[2]
CASE1 = str(ROOT / "scenarios/case1.json")


@pytest.mark.parametrize(
    "args",
    [
        ["run", CASE1],
        ["sweep", CASE1, "--seeds", "2", "--out", "{tmp}/x.sqlite"],
        ["bench", "case1", "--repeat", "1"],
    ],
    ids=["run", "sweep", "bench"],
)
def test_mode_mujoco_without_the_extra_is_bad_usage_naming_the_install(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, args: list[str]
) -> None:
    monkeypatch.setitem(
        sys.modules, "mujoco", None
    )  # what find_spec and import see where it is not installed
    result = CliRunner().invoke(app, [*(a.replace("{tmp}", str(tmp_path)) for a in args), "--mode", "mujoco"])
    assert result.exit_code == 2, result.output
    assert result.stderr.splitlines() == [
        "error: --mode mujoco needs MuJoCo, which is not installed",
        "hint: pip install 'rbt-cli[mujoco]'",
    ]
    assert result.stdout == ""
    assert not (tmp_path / "x.sqlite").exists()  # a sweep fails before any run


def test_the_help_names_the_extras_whole() -> None:
    result = CliRunner().invoke(app, ["run", "--help"], env={"COLUMNS": "400"})
    assert result.exit_code == 0, result.output
    assert "mujoco (the same world in MuJoCo: pip install 'rbt-cli[mujoco]')" in result.stdout
    assert "Needs pip install 'rbt-cli[video]'." in result.stdout
    bench = CliRunner().invoke(app, ["bench", "--help"], env={"COLUMNS": "400"})
    assert "mujoco: as sim, in MuJoCo (pip install 'rbt-cli[mujoco]')." in bench.stdout
