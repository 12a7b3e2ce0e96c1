"""The trace, format 2: node paths by name, header / tick / summary records valid against
``rbt schema trace``, skill events, and a summary line at every stop (a budget, Ctrl-C)."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import jsonschema
import py_trees
import pytest
from typer.testing import CliRunner

from rbt_cli.cli import app
from rbt_cli.interop.statuses import read_tick
from rbt_cli.runtime.trace import SETTLE_M, SkillEvents, node_path, split_path, tree_paths
from rbt_cli.worlds.base import ObjectState, Observation

ROOT = Path(__file__).resolve().parents[2]
PLUGINS = ROOT / "tests" / "plugins"


def _schema() -> dict[str, Any]:
    result = CliRunner().invoke(app, ["schema", "trace"])
    assert result.exit_code == 0, result.output
    schema: dict[str, Any] = json.loads(result.stdout)
    jsonschema.Draft202012Validator.check_schema(schema)
    return schema


def _run(tmp_path: Path, mode: str, *extra: str) -> list[dict[str, Any]]:
    trace = tmp_path / f"{mode}.jsonl"
    args = ["run", str(ROOT / "scenarios/case1.json"), "-m", mode, "--trace", str(trace), *extra]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    return [json.loads(line) for line in trace.read_text(encoding="utf-8").splitlines()]


def _check_lines(lines: list[dict[str, Any]]) -> None:
    validator = jsonschema.Draft202012Validator(_schema())
    for number, line in enumerate(lines, start=1):
        errors = [e.message for e in validator.iter_errors(line)]
        assert not errors, (number, errors)
    kinds = [r["record"] for r in lines]
    assert kinds[0] == "header" and kinds[-1] == "summary" and set(kinds[1:-1]) == {"tick"}
    assert [r["tick"] for r in lines[1:-1]] == list(range(1, len(lines) - 1))


# -- node paths -----------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "steps",
    [
        [("rbt_root", 0)],
        [("root", 0), ("pick", 0), ("pick", 1), ("pick", 12)],
        [("a/b", 0), ("c#1", 0), ("back\\slash", 2), ("", 0), ("#", 1), ("/", 0)],
    ],
)
def test_node_paths_round_trip(steps: list[tuple[str, int]]) -> None:
    assert split_path(node_path(steps)) == steps


def test_node_path_spelling_and_bad_paths() -> None:
    assert node_path([("rbt_root", 0), ("a/b", 0), ("pick", 1)]) == "rbt_root/a\\/b/pick#1"
    assert split_path("x/y") != split_path("x\\/y")
    for bad in ("a\\x", "a#0", "a#01", "a#b", "a\\"):
        with pytest.raises(ValueError):
            split_path(bad)


def test_live_tree_paths_tell_duplicate_and_slashed_labels_apart() -> None:
    def leaf(name: str) -> py_trees.behaviour.Behaviour:
        return py_trees.behaviours.Success(name)

    root = py_trees.composites.Sequence(
        "root", memory=False, children=[leaf("pick"), leaf("a/b"), leaf("pick"), leaf("a"), leaf("pick")]
    )
    paths = tree_paths(root)
    assert paths == {
        "0": "root",
        "0.0": "root/pick",
        "0.1": "root/a\\/b",
        "0.2": "root/pick#1",
        "0.3": "root/a",
        "0.4": "root/pick#2",
    }
    assert len(set(paths.values())) == len(paths)


# -- records --------------------------------------------------------------------------------------------


def test_instant_trace_lines_are_valid_and_renderable(tmp_path: Path, shipped_index: Any) -> None:
    lines = _run(tmp_path, "instant", "--trace-statuses")
    _check_lines(lines)
    header, summary = lines[0], lines[-1]
    assert header["format_version"] == 2 and header["task"] == "rbt_root"
    assert header["subtasks"] == ["sort b_box", "sort g_box", "sort r_box"]
    assert header["tree"][0] == {"path": "rbt_root", "name": "rbt_root", "kind": "fallback", "ltm": True}
    assert header["slot"] == "rbt_root/sequence_1/parallel_1/fallback_1/execute subtree"
    assert sorted(header["subtrees"]) == ["sort b_box", "sort g_box", "sort r_box"]
    assert summary["outcome"] == "goal" and summary["ticks"] == len(lines) - 2
    tick = lines[4]
    assert tick["statuses"]["rbt_root"] == "RUNNING"
    assert set(tick["world"]["objects"]) == {"b_box", "g_box", "r_box"}
    # read back: format 2 node paths colour the rebuilt tree as format 1's dotted paths did
    from rbt_cli.commands.show import _subtask_plans
    from rbt_cli.interop.statuses import tick_view

    record = read_tick(tmp_path / "instant.jsonl", 4)
    assert record["format_version"] == 2
    plans = _subtask_plans(ROOT / "scenarios/case1.json", (ROOT / "ltm",), [])
    view = tick_view(shipped_index, "rbt_root", record, subtask_plans=plans)
    assert view.warnings == ()
    assert view.colouring.statuses is not None and len(view.colouring.statuses) == len(record["statuses"])
    assert view.colouring.statuses["0"] == "RUNNING"


def test_format_1_traces_still_read(tmp_path: Path) -> None:
    trace = tmp_path / "old.jsonl"
    trace.write_text('{"tick": 1, "status": "RUNNING", "statuses": {"0": "RUNNING", "0.1": "FAILURE"}}\n')
    record = read_tick(trace, 1)
    assert record["format_version"] == 1 and record["statuses"]["0.1"] == "FAILURE"


@pytest.mark.sim
def test_sim_trace_lines_are_valid_with_world_state_and_skill_events(tmp_path: Path) -> None:
    pytest.importorskip("pybullet")
    lines = _run(tmp_path, "sim")
    _check_lines(lines)
    ticks = lines[1:-1]
    assert all(t["world"]["gripper"] is not None for t in ticks)
    assert any(t["world"]["skill"] is not None and t["world"]["skill"]["phase"] for t in ticks)
    events = [e for t in ticks for e in t["skill_events"]]
    kinds = [e["kind"] for e in events]
    assert kinds.count("grasped") == 3 and kinds.count("released") == 3 and "settled" in kinds
    assert [e["object"] for e in events if e["kind"] == "grasped"] == lines[-1]["order"]
    assert all(e["time"] <= t["time"] for t in ticks for e in t["skill_events"])


def test_skill_events_from_observations() -> None:
    def obs(t: float, holding: str | None, z: float) -> Observation:
        return Observation(t, {}, {}, holding, {"box": ObjectState((0.0, 0.0, z))})

    derive = SkillEvents()
    assert derive.update(obs(0.0, None, 0.1), []) == []
    assert derive.update(obs(0.1, "box", 0.2), []) == [{"kind": "grasped", "object": "box", "time": 0.1}]
    slip = [{"kind": "retry", "reason": "pick box: grasp slipped"}]
    assert derive.update(obs(0.2, None, 0.15), slip) == [{"kind": "slipped", "object": "box", "time": 0.2}]
    assert derive.update(obs(0.3, None, 0.05), []) == []  # still falling
    settled = derive.update(obs(0.4, None, 0.05 + SETTLE_M / 2), [])
    assert settled == [{"kind": "settled", "object": "box", "time": 0.4}]
    assert derive.update(obs(0.5, None, 0.05), []) == []  # once per release
    derive.update(obs(0.6, "box", 0.05), [])
    assert derive.update(obs(0.7, None, 0.05), []) == [{"kind": "released", "object": "box", "time": 0.7}]


# -- every stop ends with a summary ---------------------------------------------------------------------


def test_a_budget_stop_ends_with_the_summary(tmp_path: Path) -> None:
    trace = tmp_path / "t.jsonl"
    args = ["run", str(ROOT / "scenarios/case1.json"), "-m", "instant", "--trace", str(trace)]
    CliRunner().invoke(app, [*args, "--max-ticks", "3"])
    lines = [json.loads(line) for line in trace.read_text(encoding="utf-8").splitlines()]
    _check_lines(lines)
    assert lines[-1]["outcome"] == "budget" and lines[-1]["ticks"] == 3 == len(lines) - 2


@pytest.mark.slow
def test_ctrl_c_leaves_whole_lines_and_a_summary(tmp_path: Path, default_signals: Any) -> None:
    trace = tmp_path / "t.jsonl"
    cmd = [sys.executable, "-m", "rbt_cli", "run", str(ROOT / "scenarios/case1.json"), "-m", "instant",
           "--plugin", "forever_plugin", "--max-ticks", "100000000", "--trace", str(trace)]  # fmt: skip
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(PLUGINS), env.get("PYTHONPATH", "")])
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=ROOT,
        preexec_fn=default_signals,
    )  # fmt: skip
    deadline = time.monotonic() + 60
    while (not trace.exists() or trace.stat().st_size < 10_000) and time.monotonic() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, (out, err)
    lines = [json.loads(line) for line in trace.read_text(encoding="utf-8").splitlines()]
    _check_lines(lines)
    assert lines[-1]["outcome"] == "interrupted"
    # Ctrl-C between an observed tick and the loop keeping its record: the trace holds one tick more
    assert lines[-1]["ticks"] in (len(lines) - 2, len(lines) - 3)


@pytest.mark.slow
def test_a_trace_alone_draws_the_same_tree_as_the_ltm_and_scenario(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from rbt_cli.cli import app

    root = Path(__file__).resolve().parents[2]
    trace = tmp_path / "t.jsonl"
    runner = CliRunner()
    case1 = str(root / "scenarios/case1.json")
    assert (
        runner.invoke(
            app, ["run", case1, "-m", "instant", "--trace", str(trace), "--trace-statuses"]
        ).exit_code
        == 0
    )
    for tick in ("1", "4", "7"):
        alone = runner.invoke(app, ["show", "--trace", str(trace), "--tick", tick, "-f", "dot"])
        assert alone.exit_code == 0, alone.output
        full = [
            "show",
            "rbt_root",
            "--ltm",
            str(root / "ltm"),
            "--trace",
            str(trace),
            "--tick",
            tick,
            "-f",
            "dot",
        ]
        with_ltm = runner.invoke(app, [*full, "--scenario", case1])
        assert alone.stdout == with_ltm.stdout
    missing = runner.invoke(app, ["show", "-f", "dot"])
    assert missing.exit_code == 2 and "give TASK" in missing.stderr


def test_a_second_writer_of_one_trace_is_refused_and_the_first_trace_stays_whole(
    load_shipped, tmp_path: Path
) -> None:  # type: ignore[no-untyped-def]
    from rbt_cli.errors import RunError
    from rbt_cli.runtime.trace import TraceWriter

    path = tmp_path / "t.jsonl"
    first = TraceWriter(path)
    first._write({"record": "header"})
    with pytest.raises(RunError) as e:
        TraceWriter(path)
    assert str(e.value.problems[0].render()) == (
        f"{path}: another run is writing this trace; give each its own"
    )
    first.close()
    assert path.read_text() == '{"record":"header"}\n'


def test_a_trace_never_overwrites_an_input_of_the_run(load_shipped) -> None:  # type: ignore[no-untyped-def]
    from rbt_cli.builtin import builtin_registry
    from rbt_cli.errors import RunError
    from rbt_cli.runtime import RunOptions, run_scenario

    sc, index = load_shipped("case1", kind="instant")
    before = sc.path.read_bytes()
    said = {
        sc.path: f"--trace would overwrite an input ({sc.path})",
        sc.ltm[0] / "rbt.json": f"--trace would overwrite a file of the LTM folder {sc.ltm[0]}, an input",
        sc.ltm[0] / "new.json": f"--trace would add a file to the LTM folder {sc.ltm[0]}, an input",
    }
    for target, message in said.items():
        with pytest.raises(RunError) as e:
            run_scenario(sc, index, builtin_registry(), RunOptions(trace=target))
        assert e.value.problems[0].render() == f"{target}: {message}"
    assert sc.path.read_bytes() == before and not (sc.ltm[0] / "new.json").exists()


# -- reading: a line the writer never makes is one located error, in every reader -------------------------


def _mutated(lines: list[str], number: int, edit: Any) -> list[str]:
    """``lines`` with line ``number`` (1-based) decoded, changed by ``edit`` (in place) and encoded;
    ``edit`` a string: that text in place of the line."""
    out = list(lines)
    if isinstance(edit, str):
        out[number - 1] = edit
    else:
        record = json.loads(out[number - 1])
        edit(record)
        out[number - 1] = json.dumps(record, ensure_ascii=False)
    return out


def _set(*path: Any, to: Any) -> Any:
    def edit(record: Any) -> None:
        for part in path[:-1]:
            record = record[part]
        record[path[-1]] = to

    return edit


def _text(number: int, field: str, new: str) -> Any:
    """Line ``number`` with the number of its first ``field`` spelled ``new`` (what json.dumps cannot
    spell: 1e400, 5000 digits)."""
    pattern = re.compile(f'("{re.escape(field)}":)-?[0-9.e+-]+')

    def edit(lines: list[str]) -> list[str]:
        return _mutated(lines, number, pattern.sub(lambda m: m.group(1) + new, lines[number - 1], 1))

    edit.whole = True  # type: ignore[attr-defined]
    return edit


def _line(number: int, text: str) -> Any:
    """Line ``number`` replaced by ``text``."""

    def edit(lines: list[str]) -> list[str]:
        return _mutated(lines, number, text)

    edit.whole = True  # type: ignore[attr-defined]
    return edit


def _event(event: dict[str, Any]) -> Any:
    return _set("events", to=[event])


_DISTURBANCE = {"kind": "disturbance", "action": "move", "object": "b_box", "label": None}
# (how the trace is changed, the line, what the error says): each a line rbt run never writes
WRITER_NEVER_MAKES: dict[str, tuple[Any, int, str]] = {
    "tick 1e400": (_text(3, "tick", "1e400"), 3,
                   "tick: is too large a number (it reads as infinity): a trace's numbers stay below 2^63"),
    "time 1e400": (_text(3, "time", "1e400"), 3,
                   "time: is too large a number (it reads as infinity): a trace's numbers stay below 2^63"),
    "priority -1e400": (_text(2, "sort b_box", "-1e400"), 2,
                        "priorities[\"sort b_box\"]: is too large a number (it reads as infinity): a trace's "
                        "numbers stay below 2^63"),
    "a 30-digit tick_ns": (_set("tick_ns", to=10**30), 2,
                           f"tick_ns: {10**30} is too large: a trace's numbers stay below 2^63"),
    "a 5000-digit number": (_text(2, "tick_ns", "9" * 5000), 2,
                            "holds an integer too long to be a number a trace holds"),
    "a negative tick": (_set("tick", to=-3), 2, "tick: -3 is below 1"),
    "a tick of 1.5": (_set("tick", to=1.5), 2, "tick: 1.5 is not an integer"),
    "a disturbance 'to' object": (_event({**_DISTURBANCE, "to": {"x": 1}}), 2,
                                  "events[0].to: an object is not a list or null"),
    "a disturbance 'to' of two": (_event({**_DISTURBANCE, "to": [0.1, 0.2]}), 2,
                                  "events[0].to: a list of 2 is not [x, y, z]"),
    "a disturbance 'to' of text": (_event({**_DISTURBANCE, "to": ["a", 0, 0]}), 2,
                                   'events[0].to[0]: "a" is not a number'),
    "a retry's retries_left text": (_event({"kind": "retry", "reason": "r", "retries_left": "2"}), 2,
                                    'events[0].retries_left: "2" is not an integer'),
    "an event without a kind": (_event({"subtask": "x"}), 2, "events[0]: 'kind' is missing"),
    "events an object": (_set("events", to={"kind": "goal"}), 2, "events: an object is not a list"),
    "priorities a list": (_set("priorities", to=[1]), 2, "priorities: a list is not an object"),
    "a priority text": (_set("priorities", "sort b_box", to="high"), 2,
                        'priorities["sort b_box"]: "high" is not a number or null'),
    "a status": (_set("status", to="DONE"), 2,
                 'status: "DONE" is not one of SUCCESS, FAILURE, RUNNING, INVALID'),
    "a node status": (_set("statuses", "rbt_root", to=1), 2,
                      "statuses.rbt_root: 1 is not one of SUCCESS, FAILURE, RUNNING, INVALID"),
    "a node path": (_set("statuses", to={"a#0": "SUCCESS"}), 2,
                    'statuses: "a#0" is not a node path (see rbt schema trace)'),
    "a world number": (_set("world", to=3), 2, "world: 3 is not an object or null"),
    "objects a list": (_set("world", "objects", to=[]), 2, "world.objects: a list is not an object"),
    "a gripper text": (_set("world", "gripper", to="up"), 2, 'world.gripper: "up" is not a list or null'),
    "an object's position": (_set("world", "objects", "b_box", "position", to=[0, 0]), 2,
                             "world.objects.b_box.position: a list of 2 is not [x, y, z]"),
    "a skill event's time": (_set("skill_events", to=[{"kind": "grasped", "object": "b", "time": -1}]), 2,
                             "skill_events[0].time: -1 is below 0"),
    "an unknown field": (_set("colour", to="red"), 2, "unknown field 'colour'"),
    "a record list": (_set("record", to=None), 2, 'record: null is not "header", "tick" or "summary"'),
    "a line a list": (_line(2, "[1, 2]"), 2,
                      "a list is not a trace record (a JSON object)"),
    "a record kind": (_set("record", to="tock"), 2, 'record: "tock" is not "header", "tick" or "summary"'),
    "header seed 1e400": (_text(1, "seed", "1e400"), 1,
                          "seed: is too large a number (it reads as infinity): a trace's numbers stay below "
                          "2^63"),
    "header node kind": (_set("tree", 0, "kind", to="loop"), 1,
                         'tree[0].kind: "loop" is not one of sequence, fallback, parallel, decorator, '
                         "condition, action"),
    "header node path": (_set("tree", 1, "path", to="rbt_root/a\\x"), 1,
                         'tree[1].path: "rbt_root/a\\\\x" is not a node path (see rbt schema trace)'),
    "header second root": (_set("tree", 1, "path", to="other"), 1, 'tree[1].path: "other": a second root'),
    "header orphan": (_set("tree", 1, "path", to="rbt_root/nowhere/x"), 1,
                      'tree[1].path: "rbt_root/nowhere/x": comes before its parent (or has none)'),
    "header empty tree": (_set("tree", to=[]), 1, "tree: a list of 0 is empty"),
    "header subtrees": (_set("subtrees", "sort b_box", to={"path": "x"}), 1,
                        'subtrees["sort b_box"]: an object is not a list'),
    "header video": (_set("video", to=5), 1, "video: 5 is not a string"),
}  # fmt: skip


@pytest.fixture(scope="module")
def good_lines(tmp_path_factory: pytest.TempPathFactory) -> list[str]:
    trace = tmp_path_factory.mktemp("good") / "t.jsonl"
    args = [
        "run",
        str(ROOT / "scenarios/case1.json"),
        "-m",
        "instant",
        "--trace",
        str(trace),
        "--trace-statuses",
    ]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    return trace.read_text(encoding="utf-8").splitlines()


@pytest.mark.slow
@pytest.mark.parametrize("case", list(WRITER_NEVER_MAKES))
def test_a_line_the_writer_never_makes_is_one_located_error_in_every_reader(
    good_lines: list[str], tmp_path: Path, case: str
) -> None:
    change, number, said = WRITER_NEVER_MAKES[case]
    lines = change(good_lines) if getattr(change, "whole", False) else _mutated(good_lines, number, change)
    trace = tmp_path / "t.jsonl"
    trace.write_text("\n".join(lines) + "\n", encoding="utf-8")
    expected = f"error: {trace}: line {number}: {said}\n"
    report = CliRunner().invoke(app, ["report", str(trace), "-o", str(tmp_path / "t.html")])
    assert (report.exit_code, report.stderr) == (1, expected)
    show = CliRunner().invoke(app, ["show", "--trace", str(trace), "--tick", "2", "-f", "dot"])
    assert (show.exit_code, show.stderr) == (1, expected)
    with_task = CliRunner().invoke(
        app, ["show", "rbt_root", "--trace", str(trace), "--tick", "2", "-f", "dot"]
    )
    assert (with_task.exit_code, with_task.stderr) == (1, expected)


def test_a_summary_the_writer_never_makes_is_a_located_error(good_lines: list[str], tmp_path: Path) -> None:
    last = len(good_lines)
    for edit, said in [
        (_set("ticks", to="7"), 'ticks: "7" is not an integer'),
        (_set("subtasks", 0, "loads", to=1.5), "subtasks[0].loads: 1.5 is not an integer"),
        (
            _set("subtasks", 0, "loads", to=1e300),
            "subtasks[0].loads: 1e+300 is too large: a trace's numbers stay below 2^63",
        ),
        (_set("tick_ms", to=[]), "tick_ms: a list is not an object"),
    ]:
        trace = tmp_path / "t.jsonl"
        trace.write_text("\n".join(_mutated(good_lines, last, edit)) + "\n", encoding="utf-8")
        result = CliRunner().invoke(app, ["report", str(trace), "-o", str(tmp_path / "t.html")])
        assert (result.exit_code, result.stderr) == (1, f"error: {trace}: line {last}: {said}\n")


@pytest.mark.slow
def test_the_schema_holds_what_the_writer_writes_of_objects_not_yet_in_the_scene(tmp_path: Path) -> None:
    """bins.json spawns an object later: until then the trace says ``"present": false``, which the
    schema did not allow."""
    trace = tmp_path / "bins.jsonl"
    args = ["run", str(ROOT / "scenarios/bins.json"), "-m", "instant", "--trace", str(trace)]
    CliRunner().invoke(app, args)
    lines = [json.loads(line) for line in trace.read_text(encoding="utf-8").splitlines()]
    assert any(o.get("present") is False for r in lines[1:-1] for o in r["world"]["objects"].values())
    _check_lines(lines)
