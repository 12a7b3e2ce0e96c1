"""`rbt run` (instant mode) and `rbt show` through the CLI: output, JSON shapes and exit codes."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from rbt_cli.cli import app

ROOT = Path(__file__).resolve().parents[2]
runner = CliRunner()


def test_run_instant_json_summary() -> None:
    result = runner.invoke(
        app, ["run", str(ROOT / "scenarios/case1.json"), "--mode", "instant", "--format", "json"]
    )
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert doc["format_version"] == 1
    assert doc["goal_reached"] is True
    assert doc["ticks"] == 7
    assert doc["order"] == ["b_box", "g_box", "r_box"]
    assert doc["preemptions"] == 0
    assert doc["nodes"] == {"min": 19, "max": 22}
    assert doc["mode"] == "instant"
    assert doc["scenario"].endswith("case1.json")
    assert isinstance(doc["tick_time_ms"], float)
    assert [s["name"] for s in doc["subtasks"]] == ["sort b_box", "sort g_box", "sort r_box"]


def test_run_text_trace_and_tables() -> None:
    result = runner.invoke(app, ["run", str(ROOT / "scenarios/case1.json"), "--mode", "instant"])
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    assert lines[0].startswith("tick     1  t=   0.00s  RUNNING load sort b_box (19 nodes)")
    assert any("load sort r_box (22 nodes)" in line for line in lines)
    assert "Subtasks" in result.stdout and "Timing" in result.stdout
    assert lines[-1] == "goal: goal reached after 7 ticks"


def test_the_objects_table_shows_each_goal_as_the_world_senses_it_at_the_end() -> None:
    stack = str(ROOT / "scenarios/stack.json")
    done = runner.invoke(app, ["run", stack, "--mode", "instant"])
    assert done.exit_code == 0, done.output
    rows = {line.split()[1]: line for line in done.stdout.splitlines() if line.startswith("│")}
    assert "✓ mid_box on base_box" in rows["mid_box"] and "✓ top_box on mid_box" in rows["top_box"]
    assert rows["base_box"].rstrip(" │").endswith("-")  # no subtask is bound to it: no goal of its own
    cut = runner.invoke(app, ["run", stack, "--mode", "instant", "--max-ticks", "3", "-f", "json"])
    assert cut.exit_code == 1
    goals = {s["name"]: s["goal"] for s in json.loads(cut.stdout)["subtasks"]}
    assert goals == {
        "mid on base": {"mid_box on base_box": True},
        "top on mid": {"top_box on mid_box": False},
    }


def test_run_writes_a_jsonl_trace(tmp_path: Path) -> None:
    trace = tmp_path / "out" / "t.jsonl"
    result = runner.invoke(
        app, ["run", str(ROOT / "scenarios/case2.json"), "-m", "instant", "--trace", str(trace)]
    )
    assert result.exit_code == 0, result.output
    lines = [json.loads(x) for x in trace.read_text().splitlines()]
    assert lines[0]["record"] == "header" and lines[-1]["record"] == "summary"  # trace format 2
    records = lines[1:-1]
    assert [r["tick"] for r in records] == list(range(1, 8))
    assert set(records[0]) == {"record", "tick", "time", "status", "loaded", "priorities", "events", "nodes",
                               "tick_ns", "world", "skill_events"}  # fmt: skip


def test_run_deadlock_exits_1(tmp_path: Path) -> None:
    doc = json.loads((ROOT / "scenarios/case1.json").read_text())
    doc["ltm"] = str(ROOT / "ltm")
    # nothing makes 'r_box on g_box' true (a warning: a cycle of preconditions would be an error)
    doc["subtasks"][0]["pre"] = ["r_box on g_box"]
    path = tmp_path / "dead.json"
    path.write_text(json.dumps(doc))
    result = runner.invoke(app, ["run", str(path), "-m", "instant"])
    assert result.exit_code == 1, result.output
    assert result.stdout.splitlines()[-1].startswith("deadlock: deadlock: no subtask is active")


def test_run_bad_scenario_names_every_problem(tmp_path: Path) -> None:
    doc = json.loads((ROOT / "scenarios/case1.json").read_text())
    doc["ltm"] = str(ROOT / "ltm")
    doc["world"]["objects"][1]["position"] = [3.0, 0.0, 0.025]  # out of reach
    doc["world"]["objects"][2]["target"] = doc["world"]["objects"][0]["target"]  # shared target
    doc["subtasks"][1]["template"] = "sort_bx_root"
    doc["subtasks"][2]["chidren"] = []
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    result = runner.invoke(app, ["run", str(path), "-m", "instant"])
    assert result.exit_code == 1, result.output
    assert "Traceback" not in result.output
    # the schema error does not hide the others (the checks beyond the schema run on the rest)
    said = result.stderr.strip().splitlines()
    assert f"error: {path}: node 'sort r_box': subtasks[2]: unknown field 'chidren'" in said
    template = "no template 'sort_bx_root' in the LTM (did you mean 'sort_box_root'?)"
    assert f"error: {path}: node 'sort g_box': subtasks[1].template: {template}" in said
    del doc["subtasks"][2]["chidren"]
    path.write_text(json.dumps(doc))
    result = runner.invoke(app, ["run", str(path), "-m", "sim"])
    assert result.exit_code == 1, result.output
    reach = (
        f"error: {path}: node 'g_box': world.objects[1].position: [3.000, 0.000, 0.025] is beyond the "
        "Panda's reach from its base at [0.000, 0.000, 0.000]: 3.000 m from the base's axis and 0.025 m "
        "above the base: farther than the arm reaches pointing down (the map stops at 0.90 m out and "
        "0.70 m up)"
    )
    others = [
        f"error: {path}: node 'r_box': world.objects[2].target: shares its target with 'b_box' "
        "([0.400, -0.380, 0.035]); each box needs its own spot",
        f"error: {path}: node 'sort g_box': subtasks[1].template: no template 'sort_bx_root' in the LTM "
        "(did you mean 'sort_box_root'?)",
    ]
    assert result.stderr.splitlines() == [reach, *others]
    # the Panda's reach is the simulator's check: the instant world has no arm
    result = runner.invoke(app, ["run", str(path), "-m", "instant"])
    assert result.exit_code == 1, result.output
    assert result.stderr.splitlines() == others


def test_run_missing_ltm_and_scenario(tmp_path: Path) -> None:
    doc = json.loads((ROOT / "scenarios/case1.json").read_text())
    doc["ltm"] = "nowhere"
    path = tmp_path / "s.json"
    path.write_text(json.dumps(doc))
    result = runner.invoke(app, ["run", str(path), "-m", "instant"])
    assert result.exit_code == 1
    assert f"error: {path}: ltm: the LTM '{tmp_path / 'nowhere'}' does not exist" in result.stderr
    result = runner.invoke(app, ["run", str(tmp_path / "none.json"), "-m", "instant"])
    assert result.exit_code == 1
    assert result.stderr.strip() == f"error: {tmp_path / 'none.json'}: does not exist"


def test_run_usage_errors_exit_2() -> None:
    assert runner.invoke(app, ["run"]).exit_code == 2
    assert runner.invoke(app, ["run", "x.json", "--mode", "warp"]).exit_code == 2
    assert runner.invoke(app, ["run", "x.json", "--bogus"]).exit_code == 2


def test_show_counts_and_bindings() -> None:
    result = runner.invoke(app, ["show", "rbt_root", "--ltm", str(ROOT / "ltm")])
    assert result.exit_code == 0, result.output
    assert result.stdout.splitlines()[-1] == "13 nodes"
    result = runner.invoke(app, ["show", "sort_box_root", "--ltm", str(ROOT / "ltm"), "--bind", "box=b_box"])
    assert result.exit_code == 0, result.output
    assert "--> b_box placed" in result.stdout
    assert result.stdout.splitlines()[-1] == "7 nodes"
    result = runner.invoke(app, ["show", "sort_box_root", "--ltm", str(ROOT / "ltm"), "-f", "json"])
    doc = json.loads(result.stdout)
    assert doc["nodes"] == 7 and doc["tree"]["children"][0] == {"name": "{box} placed", "type": "condition"}


def test_show_errors() -> None:
    result = runner.invoke(app, ["show", "rbt_rot", "--ltm", str(ROOT / "ltm")])
    assert result.exit_code == 1
    assert "no task or node named 'rbt_rot' in the LTM (did you mean 'rbt_root'?)" in result.stderr
    result = runner.invoke(app, ["show", "sort_box_root", "--ltm", str(ROOT / "ltm"), "--bind", "box"])
    assert result.exit_code == 2
    assert "--bind expects key=value, got 'box'" in result.stderr


def test_problems_sort_numbers_as_numbers() -> None:
    from rbt_cli.errors import Problem

    paths = ["children[10]", "children[2]", "line 10, column 1", "line 9, column 3"]
    ordered = [p.path for p in sorted(Problem("f.json", "n", path, "m") for path in paths)]
    assert ordered == ["children[2]", "children[10]", "line 9, column 3", "line 10, column 1"]


def test_validate_a_scenario_compiles_its_leaves_and_names_where(tmp_path: Path) -> None:
    ltm = tmp_path / "ltm"
    ltm.mkdir()
    (ltm / "rbt.json").write_bytes((ROOT / "ltm/rbt.json").read_bytes())
    text = (ROOT / "ltm/sort_box.json").read_text().replace("A(place {box})", "A(plaec {box})")
    (ltm / "sort_box.json").write_text(text)
    doc = json.loads((ROOT / "scenarios/case1.json").read_text())
    doc["ltm"] = "ltm"
    doc["priority"] = {"function": "epss"}
    path = tmp_path / "s.json"
    path.write_text(json.dumps(doc))
    result = runner.invoke(app, ["validate", str(path)])
    assert result.exit_code == 1, result.output
    assert result.stdout.splitlines() == [
        f"{path}: priority.function: unknown priority function 'epss' (known: eps)",
        f"{path}: 1 error",
        "hint: a plugin may be missing: load it with --plugin FILE.py",  # no .py beside the scenario
    ]
    del doc["priority"]
    path.write_text(json.dumps(doc))
    result = runner.invoke(app, ["validate", str(path)])
    assert result.exit_code == 1, result.output
    lines = result.stdout.splitlines()
    assert lines[0] == (
        f"{ltm}/sort_box.json: node 'sort_box_sequence': children[1]: "
        "unknown action 'plaec b_box' in mode 'sim' (did you mean 'place {a}'?)"
    )
    assert lines[-2:] == [f"{path}: 3 errors", "hint: a plugin may be missing: load it with --plugin FILE.py"]


def test_run_refuses_an_output_folder_it_cannot_create(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    result = runner.invoke(
        app, ["run", str(ROOT / "scenarios/case1.json"), "-m", "instant", "--trace", str(blocker / "t.jsonl")]
    )
    assert result.exit_code == 2, result.output
    assert f"--trace: '{blocker}' is a file, not a folder: give a folder (or a new name)" in result.stderr
    assert "internal error" not in result.output


def test_validate_checks_tick_rate_and_gripper_start(tmp_path: Path) -> None:
    doc = json.loads((ROOT / "scenarios/case1.json").read_text())
    doc["ltm"] = str(ROOT / "ltm")
    doc["world"]["tick_hz"] = 70
    doc["world"]["gripper_start"] = [1.5, 0.0, 0.4]
    path = tmp_path / "s.json"
    path.write_text(json.dumps(doc))
    result = runner.invoke(app, ["validate", str(path)])
    assert result.exit_code == 1
    assert result.stdout.splitlines() == [
        f"{path}: world.gripper_start: [1.500, 0.000, 0.400] is beyond the Panda's reach from its base "
        "at [0.000, 0.000, 0.000]: 1.500 m from the base's axis and 0.400 m above the base: farther than "
        "the arm reaches pointing down (the map stops at 0.90 m out and 0.70 m up)",
        f"{path}: world.tick_hz: physics_hz / tick_hz must be a whole number >= 1, got 3.42857 (240 / 70 Hz)",
        f"{path}: 2 errors",
    ]


def test_every_show_format_has_its_one_exporter() -> None:
    """rbt show picks its output from one table of exporters, not a chain of ifs."""
    from rbt_cli.commands.show import EXPORTERS, ShowFormat

    assert set(EXPORTERS) == set(ShowFormat)
