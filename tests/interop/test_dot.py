"""Pictures: DOT text with the paper's symbols, statuses of a traced tick, the dynamic branch, dot binary."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from rbt_cli.cli import app
from rbt_cli.interop import dot as dot_module
from rbt_cli.interop.dot import FILL, UNKNOWN, to_dot
from rbt_cli.interop.statuses import TraceError, read_tick, tick_view
from rbt_cli.ltm.loader import load_ltm
from rbt_cli.tree.instantiate import Instantiator

ROOT = Path(__file__).resolve().parents[2]
runner = CliRunner()
NODE = re.compile(r"^\s+(n\d+) \[(.*)\];$", re.M)


def nodes(text: str) -> dict[str, str]:
    return {m.group(1): m.group(2) for m in NODE.finditer(text)}


@pytest.fixture(scope="module")
def status_trace(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("trace") / "case1.jsonl"
    result = runner.invoke(
        app,
        ["run", str(ROOT / "scenarios/case1.json"), "-m", "instant", "--trace", str(out), "--trace-statuses"],
    )
    assert result.exit_code == 0, result.output
    assert len(out.read_text().splitlines()) == 9  # trace format 2: a header, 7 ticks, the summary
    return out


def test_shapes_and_symbols(shipped_index: Any) -> None:
    plan = Instantiator(shipped_index, partial=True).compile("rbt_root")
    text = to_dot(plan.root, title="rbt_root")
    found = nodes(text)
    assert len(found) == plan.nodes == 13
    labels = list(found.values())
    assert sum("shape=ellipse" in x for x in labels) == 3  # the conditions
    assert sum('shape=box, style="filled",' in x for x in labels) == 4  # the actions
    assert any(">→</FONT><BR/>" in x and "sequence_1" in x for x in labels)
    assert any(">⇉</FONT><BR/>" in x and "parallel_1" in x for x in labels)
    assert any(">?</FONT><BR/>" in x and "fallback_1" in x for x in labels)
    assert any(x.endswith('label=<<FONT POINT-SIZE="18">?</FONT>>') for x in labels)  # a wrapper: symbol only
    assert text.count(" -> ") == 12 and "cluster" not in text


def test_decorators_are_diamonds(tmp_path: Path) -> None:
    (tmp_path / "t.json").write_text(
        json.dumps(
            [
                {
                    "name": "d_root",
                    "type": "decorator",
                    "decorator": {"kind": "retry", "attempts": 3},
                    "children": ["inv"],
                },
                {
                    "name": "inv",
                    "type": "decorator",
                    "decorator": "inverter",
                    "children": ['A(say <hi> & "bye")'],
                },
            ]
        )
    )
    plan = Instantiator(load_ltm(tmp_path)).compile("d_root")
    text = to_dot(plan.root)
    assert text.count("shape=diamond") == 2 and "retry ×3" in text and ">inverter<" in text
    assert "say &lt;hi&gt; &amp; &quot;bye&quot;" in text


def test_tick_with_statuses_and_dynamic_branch(shipped_index: Any, status_trace: Path) -> None:
    from rbt_cli.commands.show import _subtask_plans

    record = read_tick(status_trace, 4)
    assert record["loaded"] == "sort g_box" and record["statuses"]["rbt_root"] == "RUNNING"  # format 2 paths
    plans = _subtask_plans(ROOT / "scenarios/case1.json", (ROOT / "ltm",), [])
    view = tick_view(shipped_index, "rbt_root", record, subtask_plans=plans)
    assert view.warnings == ()
    text = to_dot(view.root, view.colouring, title=view.title)
    assert len(nodes(text)) == record["nodes"] == 21
    cluster = text[
        text.index("subgraph cluster_dynamic") : text.index("  }\n", text.index("cluster_dynamic"))
    ]
    assert len(nodes(cluster)) == 9  # sort g_box: its precondition sequence + the 7-node sort-box tree
    assert "dynamically allocated: sort g_box" in cluster
    fills = [re.search(r'fillcolor="([^"]+)"', v).group(1) for v in nodes(text).values()]  # type: ignore[union-attr]
    assert fills[0] == FILL["RUNNING"]  # the root
    assert fills.count(FILL["SUCCESS"]) >= 9 and FILL["FAILURE"] in fills
    assert "tick 4" in text and "loaded" not in view.colouring.caption[0]


def test_tick_without_statuses_colours_only_the_root(shipped_index: Any, tmp_path: Path) -> None:
    trace = tmp_path / "t.jsonl"
    result = runner.invoke(
        app, ["run", str(ROOT / "scenarios/case1.json"), "-m", "instant", "--trace", str(trace)]
    )
    assert result.exit_code == 0, result.output
    view = tick_view(shipped_index, "rbt_root", read_tick(trace, 3))
    text = to_dot(view.root, view.colouring, title=view.title)
    fills = [re.search(r'fillcolor="([^"]+)"', v).group(1) for v in nodes(text).values()]  # type: ignore[union-attr]
    assert fills[0] == FILL["RUNNING"] and set(fills[1:]) == {UNKNOWN}
    assert "sort g_box: 9 nodes (pass --scenario to draw them)" in text
    assert "load sort g_box (21 nodes)" in text and "records no per-node statuses" in text


def test_read_tick_errors(tmp_path: Path) -> None:
    trace = tmp_path / "t.jsonl"
    trace.write_text('{"tick": 1, "status": "RUNNING"}\nnot json\n')
    with pytest.raises(TraceError, match=r"line 2: is not JSON \(Expecting value at column 1\)"):
        read_tick(trace, 2)
    trace.write_text('{"tick": 1, "status": "RUNNING"}\n' + "[" * 100_000 + "]" * 100_000 + "\n")
    with pytest.raises(TraceError, match=r"line 2: is nested more than 100 levels deep \(arrays and objects"):
        read_tick(trace, 2)
    trace.write_text('{"tick": 1, "status": "RUNNING"}\n{"tick": 2, "status": "SUCCESS"}\n')
    with pytest.raises(TraceError, match="has no record of tick 9 \\(it holds ticks 1 to 2\\)"):
        read_tick(trace, 9)
    with pytest.raises(TraceError, match="does not exist"):
        read_tick(tmp_path / "none.jsonl", 1)


def test_cli_dot_and_usage(tmp_path: Path) -> None:
    ltm = str(ROOT / "ltm")
    result = runner.invoke(app, ["show", "sort_box_root", "--ltm", ltm, "-b", "box=b_box", "-f", "dot"])
    assert result.exit_code == 0 and result.stdout.startswith("digraph rbt {")
    assert runner.invoke(app, ["show", "rbt_root", "--ltm", ltm, "--trace", "x.jsonl"]).exit_code == 2
    result = runner.invoke(app, ["show", "rbt_root", "--ltm", ltm, "--trace", "x.jsonl", "--tick", "1"])
    assert result.exit_code == 2 and "use it with --format dot, svg or png" in result.stderr


def test_svg_without_graphviz_says_how_to_get_it(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(dot_module.shutil, "which", lambda name: None)
    result = runner.invoke(app, ["show", "rbt_root", "--ltm", str(ROOT / "ltm"), "-f", "svg"])
    assert result.exit_code == 1 and "Traceback" not in result.output
    assert "needs graphviz's 'dot' program" in result.stderr and "apt-get install graphviz" in result.stderr


@pytest.mark.skipif(
    shutil.which("dot") is None, reason="graphviz's dot is not installed (apt-get install graphviz)"
)
def test_png_and_svg_with_graphviz(tmp_path: Path, status_trace: Path) -> None:
    png = tmp_path / "tick.png"
    args = [
        "show",
        "rbt_root",
        "--ltm",
        str(ROOT / "ltm"),
        "-f",
        "png",
        "-o",
        str(png),
        "--trace",
        str(status_trace),
        "--tick",
        "4",
        "--scenario",
        str(ROOT / "scenarios/case1.json"),
    ]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    result = runner.invoke(app, ["show", "rbt_root", "--ltm", str(ROOT / "ltm"), "-f", "svg"])
    assert result.exit_code == 0 and "<svg" in result.stdout and "parallel_1" in result.stdout
