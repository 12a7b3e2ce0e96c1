"""Two classes of bad input that once ended in "internal error ... a bug in rbt": JSON nested deeply
enough to exhaust Python's recursion (in whichever reader: scenario, LTM file, trace), and a NUL byte
in a path-valued field (no file can be named so). Each is a located error, exit 1."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from rbt_cli.cli import app
from rbt_cli.ltm.jsontext import MAX_DEPTH

ROOT = Path(__file__).resolve().parents[2]
runner = CliRunner()
DEEP = "nested more than 100 levels deep (arrays and objects in one another): not read"


def nested(depth: int) -> str:
    return "[" * depth + "]" * depth


def scenario_with(tmp_path: Path, **fields: str) -> Path:
    """case1 with the LTM rbt ships, and ``fields`` as raw JSON text."""
    doc = json.loads((ROOT / "scenarios" / "case1.json").read_text(encoding="utf-8"))
    doc["ltm"] = "rbt:shipped"
    text = json.dumps(doc)
    for key, raw in fields.items():
        text = text[:-1] + f', "{key}": {raw}}}'
    path = tmp_path / "s.json"
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize("depth", [MAX_DEPTH + 1, 600, 5000])
def test_a_deeply_nested_scenario_is_a_located_error(tmp_path: Path, depth: int) -> None:
    path = scenario_with(tmp_path, extra=nested(depth))
    said = f"{path}: extra: {DEEP}" if depth < 900 else f"{path}: invalid JSON: {DEEP}"
    result = runner.invoke(app, ["validate", str(path)])
    assert (result.exit_code, result.stdout.splitlines()[0]) == (1, said)
    result = runner.invoke(app, ["run", str(path), "-m", "instant"])
    assert (result.exit_code, result.stderr.splitlines()[0]) == (1, f"error: {said}")


def test_a_scenario_nested_to_the_limit_is_read(tmp_path: Path) -> None:
    path = scenario_with(tmp_path, extra=nested(MAX_DEPTH - 1))  # the document itself is a level
    result = runner.invoke(app, ["validate", str(path)])
    assert result.stdout.splitlines()[0] == f"{path}: unknown field 'extra'"


def test_a_deeply_nested_ltm_file_and_trace_line_are_located_errors(tmp_path: Path) -> None:
    ltm = tmp_path / "ltm"
    ltm.mkdir()
    node = {"name": "x", "type": "sequence", "children": [], "params": "PARAMS"}
    (ltm / "a.json").write_text(json.dumps(node).replace('"PARAMS"', nested(400)), encoding="utf-8")
    result = runner.invoke(app, ["validate", str(ltm)])
    assert (result.exit_code, result.stdout.splitlines()[0]) == (1, f"{ltm / 'a.json'}: params: {DEEP}")
    trace = tmp_path / "t.jsonl"
    assert runner.invoke(app, ["run", "case1", "-m", "instant", "--trace", str(trace)]).exit_code == 0
    lines = trace.read_text(encoding="utf-8").splitlines()
    lines[1] = lines[1][:-1] + f', "deep": {nested(300)}}}'
    trace.write_text("\n".join(lines) + "\n", encoding="utf-8")
    result = runner.invoke(app, ["report", str(trace), "-o", str(tmp_path / "t.html")])
    assert result.exit_code == 1
    assert result.stderr.strip() == f"error: {trace}: line 2: is {DEEP} (field 'deep')"


@pytest.mark.parametrize(
    ("ltm", "field"), [('"rbt:shipped\\u0000x"', "ltm"), ('["rbt:shipped", "a\\u0000b"]', "ltm[1]")]
)
def test_a_nul_byte_in_a_path_field_is_a_located_error(tmp_path: Path, ltm: str, field: str) -> None:
    path = scenario_with(tmp_path)
    path.write_text(path.read_text(encoding="utf-8").replace('"rbt:shipped"', ltm), encoding="utf-8")
    shown = (json.loads(ltm) if field == "ltm" else json.loads(ltm)[1]).replace("\x00", "\\x00")
    said = f"{path}: {field}: '{shown}' holds a NUL byte (\\x00): no file can be named so"
    result = runner.invoke(app, ["validate", str(path)])
    assert (result.exit_code, result.stdout.splitlines()) == (1, [said, f"{path}: 1 error"])
    for command in (
        ["run", str(path), "-m", "instant"],
        ["sweep", str(path), "-m", "instant", "--seeds", "1"],
    ):
        result = runner.invoke(app, command)
        assert (result.exit_code, result.stderr.splitlines()) == (1, [f"error: {said}"])
