"""``rbt init DIR``: the scaffold validates and runs as written, in the simulator and instant mode."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from rbt_cli.cli import app

runner = CliRunner()


@pytest.fixture
def task(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    folder = tmp_path / "my_task"
    result = runner.invoke(app, ["init", str(folder)])
    assert result.exit_code == 0, result.output
    assert result.stdout.splitlines() == [
        str(folder / name)
        for name in ("README.md", "scenario.json", "my_plugin.py", "ltm/my_task.json", ".gitignore")
    ]
    monkeypatch.chdir(folder)  # the README's commands run from the task's folder
    return folder


def test_the_scaffold_validates_as_written(task: Path) -> None:
    result = runner.invoke(app, ["validate", "scenario.json", "--plugin", "my_plugin.py"])
    assert result.exit_code == 0, result.output
    assert result.stdout.strip() == "scenario.json: valid"
    result = runner.invoke(app, ["validate", "rbt:shipped", "ltm"])
    assert result.exit_code == 0, result.output
    assert "tidy_box_root" in result.stdout


@pytest.mark.parametrize("mode", ["instant", pytest.param("sim", marks=pytest.mark.sim)])
def test_the_scaffold_runs_to_its_custom_goal(task: Path, mode: str) -> None:
    args = ["run", "scenario.json", "--plugin", "my_plugin.py", "--mode", mode, "--format", "json"]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert doc["outcome"] == "goal" and doc["mode"] == mode
    assert doc["order"] == ["blue", "red"]  # blue starts closer to the gripper
    assert doc["nodes"] == {"min": 23, "max": 23}  # 12 static + tidy_box_root's 11
    # the goals at the end are read as every tick reads them: with the plugin's sensed conditions
    assert [st["goal"] for st in doc["subtasks"]] == [{"red in storage": True}, {"blue in storage": True}]
    if mode == "sim":  # the goal is the plugin's condition, sensed from the world: both boxes in storage
        assert all(b["position"][1] < -0.25 for b in doc["boxes"].values()), doc["boxes"]


def test_the_scaffolds_goal_is_the_plugins_condition(task: Path) -> None:
    result = runner.invoke(app, ["run", "scenario.json", "--plugin", "my_plugin.py", "-m", "instant"])
    assert result.exit_code == 0, result.output
    assert "blue in storage -> true; load tidy red (23 nodes)" in result.stdout
    assert "│ red    │ [0.450, -0.380, 0.035] │ ✓ red in storage  │" in result.stdout  # the Objects table
    # without the plugin, the goal is not a sensed condition: a located error, before anything runs
    result = runner.invoke(app, ["validate", "scenario.json"])
    assert result.exit_code == 1, result.output
    assert result.stdout.splitlines()[1] == (
        "scenario.json: node 'tidy red': subtasks[0].post[0]: 'red in storage' is not a sensed condition "
        "(known: blue on red, blue picked, blue placed, blue present, gripper empty, red on blue, "
        "red picked, red placed, red present)"
    )


def test_a_condition_no_loaded_code_senses_says_a_plugin_may_be_missing(task: Path) -> None:
    hint = (
        "hint: a plugin may be missing: beside the scenario is my_plugin.py "
        "(load it with --plugin my_plugin.py)"
    )
    result = runner.invoke(app, ["run", "scenario.json", "-m", "instant"])
    assert result.exit_code == 1, result.output
    assert result.stderr.splitlines()[-1] == hint
    result = runner.invoke(app, ["validate", "scenario.json"])
    assert result.stdout.splitlines()[-2:] == ["scenario.json: 2 errors", hint]
    # a plugin loaded is not listed, nor a file elsewhere
    (task / "helper.py").write_text("def register(registry):\n    pass\n", encoding="utf-8")
    result = runner.invoke(app, ["run", "scenario.json", "-m", "instant", "--plugin", "helper.py"])
    assert result.stderr.splitlines()[-1] == hint
    (task / "my_plugin.py").rename(task / "ltm" / "my_plugin.py")
    result = runner.invoke(app, ["run", "scenario.json", "-m", "instant", "--plugin", "helper.py"])
    assert result.stderr.splitlines()[-1] == "hint: a plugin may be missing: load it with --plugin FILE.py"
    result = runner.invoke(app, ["run", "scenario.json", "-m", "instant", "--plugin", "ltm/my_plugin.py"])
    assert result.exit_code == 0, result.output


def test_init_refuses_a_folder_with_files(tmp_path: Path) -> None:
    (tmp_path / "taken").mkdir()
    (tmp_path / "taken" / "keep.txt").write_text("mine")
    result = runner.invoke(app, ["init", str(tmp_path / "taken")])
    assert result.exit_code == 2, result.output
    assert (
        result.stderr.strip()
        == f"error: '{tmp_path / 'taken'}' already exists and is not an empty folder: choose a new one"
    )
    assert sorted(p.name for p in (tmp_path / "taken").iterdir()) == ["keep.txt"]  # nothing written
    assert sorted(p.name for p in tmp_path.iterdir()) == ["taken"]  # no staging folder left


def test_the_next_command_can_be_pasted_whatever_the_folder_is_called(tmp_path: Path) -> None:
    import shlex

    folder = tmp_path / "my task [v2]"
    result = runner.invoke(app, ["init", str(folder)])
    assert result.exit_code == 0, result.output
    assert result.stderr.strip() == (
        f"next: cd {shlex.quote(str(folder))} && rbt validate scenario.json --plugin my_plugin.py && "
        "rbt run scenario.json --plugin my_plugin.py"
    )
    odd = tmp_path / "new\nline"
    result = runner.invoke(app, ["init", str(odd)])
    assert result.exit_code == 2 and not odd.exists()
    said = f"error: DIR must not contain control characters: '{tmp_path}/new\\x0aline'"
    assert result.stderr.strip() == said


@pytest.mark.parametrize("name", [".", "./", "ABSOLUTE"])
def test_init_writes_into_an_empty_folder_named_any_way(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, name: str
) -> None:
    folder = tmp_path / "empty"
    folder.mkdir(mode=0o750)
    monkeypatch.chdir(folder)
    result = runner.invoke(app, ["init", str(folder) if name == "ABSOLUTE" else name])
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in folder.iterdir()) == [
        ".gitignore",
        "README.md",
        "ltm",
        "my_plugin.py",
        "scenario.json",
    ]
    assert (folder / "ltm" / "my_task.json").is_file()
    assert folder.stat().st_mode & 0o777 == 0o750  # the user's folder is kept, not replaced
    assert sorted(p.name for p in tmp_path.iterdir()) == ["empty"]  # no staging folder left
    assert result.stderr.strip() == (
        "next: rbt validate scenario.json --plugin my_plugin.py && "
        "rbt run scenario.json --plugin my_plugin.py"
    )


def test_init_refuses_the_current_folder_when_it_holds_a_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / ".hidden").write_text("mine")
    monkeypatch.chdir(tmp_path)
    result = runner.invoke(app, ["init", "."])
    assert result.exit_code == 2
    assert result.stderr.strip() == "error: '.' already exists and is not an empty folder: choose a new one"
    assert sorted(p.name for p in tmp_path.iterdir()) == [".hidden"]


def test_a_name_that_is_no_file_nor_a_shipped_scenario_says_what_is_shipped(tmp_path: Path) -> None:
    result = runner.invoke(app, ["run", "case9", "-m", "instant"])
    assert (result.exit_code, result.stderr.splitlines()) == (
        1,
        [
            "error: case9: does not exist",
            "hint: nor is it the name of a shipped scenario (did you mean 'case2'?): "
            "rbt scenarios lists them",
        ],
    )
