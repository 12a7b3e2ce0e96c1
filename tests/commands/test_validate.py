"""`rbt validate` and `rbt schema` through the CLI: output lines, JSON shape, exit codes, imports."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from rbt_cli.cli import app
from rbt_cli.ltm.schema import file_schema

ROOT = Path(__file__).resolve().parents[2]
runner = CliRunner()


def write(folder: Path, files: dict[str, Any]) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for name, content in files.items():
        data = content if isinstance(content, bytes) else json.dumps(content).encode()
        (folder / name).write_bytes(data)
    return folder


GOOD = {
    "a.json": [
        {"name": "a_root", "type": "sequence", "children": ["A(x)", "sub"]},
        {"name": "sub", "type": "fallback", "children": ["A(y)"]},
    ],
    "b.json": {"name": "b_root", "type": "sequence", "children": ["A(z)"]},
}
BAD = {
    "tree.json": [
        {"name": "t_root", "type": "sequence", "children": ["fallback_1"]},
        {"name": "fallback_1", "type": "fallback", "children": ["A(a)", "ghost"]},
        {"name": "ghost_1", "type": "sequnce", "children": ["A(b)"]},
        {"name": "lonely", "type": "sequence", "children": ["A(c)"], "params": ["G_11", " x"]},
    ],
}


def test_validate_the_shipped_ltm(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(ROOT)
    result = runner.invoke(app, ["validate", "ltm/"])
    assert result.exit_code == 0, result.output
    assert result.stdout.startswith("ltm/: valid — ")
    assert "rbt_root" in result.stdout and "sort_box_root" in result.stdout


def test_valid_ltm_summary(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    write(tmp_path / "ltm", GOOD)
    monkeypatch.chdir(tmp_path)
    result = runner.invoke(app, ["validate", "ltm"])
    assert result.exit_code == 0, result.output
    assert result.stdout == "ltm/: valid — 2 files, 3 nodes, 2 tasks (a_root, b_root)\n"


def test_invalid_ltm_lists_every_problem_then_a_summary(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    write(tmp_path / "ltm", BAD)
    monkeypatch.chdir(tmp_path)
    result = runner.invoke(app, ["validate", "ltm/"])
    assert result.exit_code == 1, result.output
    assert result.stdout.splitlines() == [
        "ltm/tree.json: node 'fallback_1': children[1]: 'ghost' is not defined (did you mean 'ghost_1'?)",
        "ltm/tree.json: node 'ghost_1': type: unknown type 'sequnce' (did you mean 'sequence'?); "
        "a type is sequence, fallback, selector, parallel or decorator",
        "warning: ltm/tree.json: node 'ghost_1': 'ghost_1' is not reachable from any task (no root uses it)",
        "warning: ltm/tree.json: node 'lonely': 'lonely' is not reachable from any task (no root uses it)",
        "warning: ltm/tree.json: node 'lonely': params[1]: label has leading or trailing white space "
        "(labels are compared exactly)",
        "ltm/: 2 errors, 3 warnings in 1 file",
    ]


def test_valid_with_warnings_exits_0(tmp_path: Path) -> None:
    folder = write(
        tmp_path / "ltm",
        {"t.json": [*GOOD["a.json"], {"name": "x", "type": "sequence", "children": ["A(q)"]}]},
    )
    result = runner.invoke(app, ["validate", str(folder)])
    assert result.exit_code == 0, result.output
    assert result.stdout.splitlines()[-1] == f"{folder}/: valid, 1 warning — 1 file, 3 nodes, 1 task (a_root)"


def test_json_format(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    write(tmp_path / "ltm", BAD)
    monkeypatch.chdir(tmp_path)
    result = runner.invoke(app, ["validate", "ltm/", "--format", "json"])
    assert result.exit_code == 1, result.output
    doc = json.loads(result.stdout)
    assert list(doc) == ["format_version", "valid", "files", "nodes", "tasks", "errors", "warnings"]
    assert doc["valid"] is False and doc["files"] == 1 and doc["nodes"] == 4 and doc["tasks"] == ["t_root"]
    assert doc["errors"][0] == {
        "file": "ltm/tree.json",
        "node": "fallback_1",
        "path": "children[1]",
        "message": "'ghost' is not defined (did you mean 'ghost_1'?)",
    }
    assert [w["node"] for w in doc["warnings"]] == ["ghost_1", "lonely", "lonely"]


def test_json_format_of_a_valid_ltm(tmp_path: Path) -> None:
    folder = write(tmp_path / "ltm", GOOD)
    result = runner.invoke(app, ["validate", str(folder), "-f", "json"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout) == {
        "format_version": 1,
        "valid": True,
        "files": 2,
        "nodes": 3,
        "tasks": ["a_root", "b_root"],
        "errors": [],
        "warnings": [],
    }


def test_control_characters_are_escaped_in_text_output(tmp_path: Path) -> None:
    nasty = "evil\x1b[31m\x07"
    folder = write(
        tmp_path / "ltm",
        {
            "t.json": [
                {"name": "t_root", "type": "sequence", "children": ["A(x)", nasty]},
                {"name": nasty, "type": "x"},
            ]
        },
    )
    result = runner.invoke(app, ["validate", str(folder)])
    assert result.exit_code == 1, result.output
    assert "\x1b" not in result.stdout and "\x07" not in result.stdout
    assert "node 'evil\\x1b[31m\\x07': name: name contains a control character (\\x1b)" in result.stdout


def test_lone_surrogates_do_not_break_either_format(tmp_path: Path) -> None:
    folder = write(
        tmp_path / "ltm",
        {"t.json": b'[{"name": "t_root_\\ud800", "type": "sequence", "children": ["A(x)"]}]'},
    )
    text = runner.invoke(app, ["validate", str(folder)])
    assert text.exit_code == 1, text.output
    assert "node 't_root_\\ud800': name: name contains a lone surrogate (\\ud800)" in text.stdout
    as_json = runner.invoke(app, ["validate", str(folder), "--format", "json"])
    assert as_json.exit_code == 1, as_json.output
    assert json.loads(as_json.stdout)["errors"][0]["node"] == "t_root_\ud800"


def test_a_missing_path_is_invalid_input(tmp_path: Path) -> None:
    result = runner.invoke(app, ["validate", str(tmp_path / "nope")])
    assert result.exit_code == 1, result.output
    assert result.stdout.splitlines() == [f"{tmp_path}/nope: does not exist", f"{tmp_path}/nope: 1 error"]


def test_the_papers_listing_as_printed(tmp_path: Path) -> None:
    listing = (ROOT / "tests" / "ltm" / "listing1_as_printed.txt").read_bytes()
    folder = write(tmp_path / "ltm", {"rbt.json": listing})
    result = runner.invoke(app, ["validate", str(folder)])
    assert result.exit_code == 1, result.output
    first = result.stdout.splitlines()[0]
    assert first.startswith(
        f"{folder}/rbt.json: line 6, column 2: this is several JSON values one after another"
    )
    assert "wrap the node objects in [ ]" in first


@pytest.mark.slow
@pytest.mark.parametrize(
    "args",
    [
        ["validate"],
        ["validate", "ltm/", "--format", "xml"],
        ["validate", "ltm/", "--colour"],
        ["validate", "scenarios/case1.json", "ltm/"],  # one scenario, or LTMs: not both
    ],
)
def test_bad_usage_exits_2(args: list[str]) -> None:
    result = runner.invoke(app, args)
    assert result.exit_code == 2, result.output


def test_an_ltm_file_instead_of_its_folder(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(ROOT)
    result = runner.invoke(app, ["validate", "ltm/rbt.json"])
    assert result.exit_code == 1, result.output
    assert "ltm/rbt.json: is an LTM file; an LTM is a whole folder of them" in result.output
    assert "rbt validate ltm/" in result.output


def test_a_scenario_file_goes_to_the_scenario_checker(tmp_path: Path) -> None:
    scenario = tmp_path / "case.json"
    scenario.write_text('{"ltm": "ltm"}')
    result = runner.invoke(app, ["validate", str(scenario)])
    assert result.exit_code == 1, result.output
    assert result.stdout.splitlines() == [
        f"{scenario}: 'subtasks' is required",
        f"{scenario}: 'world' is required",
        f"{scenario}: 2 errors",
    ]


def test_validate_mode_names_a_world_kind(tmp_path: Path) -> None:
    result = runner.invoke(app, ["validate", str(ROOT / "scenarios/case1.json"), "--mode", "instant"])
    assert result.exit_code == 0, result.output
    result = runner.invoke(app, ["validate", str(ROOT / "scenarios/case1.json"), "--mode", "simm"])
    assert result.exit_code == 2, result.output
    message = "error: --mode: unknown world 'simm' (did you mean 'sim'?) (known: instant, mujoco, sim)"
    assert result.stderr.strip() == message


def test_schema_command_prints_the_schema() -> None:
    result = runner.invoke(app, ["schema"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout) == file_schema()


def test_validate_help_teaches_with_examples() -> None:
    result = runner.invoke(app, ["validate", "--help"])
    assert result.exit_code == 0, result.output
    assert "rbt validate ltm/ --format json" in result.stdout


def _imported_after(args: list[str]) -> list[str]:
    """Run the CLI in a fresh interpreter and list the heavy modules it imported."""
    code = (
        "import sys\n"
        "from rbt_cli.cli import app\n"
        "try:\n"
        f"    app({args!r})\n"
        "except SystemExit:\n"
        "    pass\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('pybullet', 'pybullet_data')"
        " or m == 'rbt_cli.sim' or m.startswith('rbt_cli.sim.')))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
        env={**os.environ, "COLUMNS": "100"},
    )
    return list(json.loads(out.stdout.strip().splitlines()[-1].replace("'", '"')))


@pytest.mark.slow
@pytest.mark.parametrize("args", [["validate", "ltm/"], ["--help"], ["schema"]])
def test_validate_and_help_do_not_import_pybullet(args: list[str]) -> None:
    assert _imported_after(args) == []


def test_the_ltm_package_imports_neither_py_trees_nor_pybullet() -> None:
    code = (
        "import sys\n"
        "from rbt_cli.ltm.loader import check_ltm\n"
        "assert not check_ltm('ltm').errors\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('py_trees', 'pybullet', 'rich')))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"
