"""``rbt bench``: scenes, options, the JSON shape and the table. Shapes and counts only, never times."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from rbt_cli.bench import scenes as bench
from rbt_cli.cli import app
from rbt_cli.commands.bench import parse_selection
from rbt_cli.errors import UsageError
from rbt_cli.tabletop.reach import reachable

ROOT = Path(__file__).resolve().parents[2]
RESULT_KEYS = {
    "method",
    "case",
    "boxes",
    "mode",
    "nodes_min",
    "nodes_max",
    "ticks",
    "time_ms",
    "repeat",
    "paper",
}


def invoke(*args: str) -> Any:
    result = CliRunner().invoke(app, ["bench", *args])
    return result


def bench_json(*args: str) -> dict[str, Any]:
    result = invoke(*args, "--format", "json")
    assert result.exit_code == 0, result.output
    doc: dict[str, Any] = json.loads(result.stdout)
    return doc


def by_key(doc: dict[str, Any]) -> dict[tuple[str, int, int], dict[str, Any]]:
    return {(r["method"], r["case"], r["boxes"]): r for r in doc["results"]}


# -- scenes ------------------------------------------------------------------------------------------------


def test_three_boxes_use_the_papers_layout() -> None:
    shipped = json.loads((ROOT / "scenarios" / "case1.json").read_text(encoding="utf-8"))["world"]
    objects = bench.layout(3)
    assert [o.name for o in objects] == [o["name"] for o in shipped["objects"]]
    assert [list(o.position) for o in objects] == [o["position"] for o in shipped["objects"]]
    assert [list(o.target) for o in objects] == [o["target"] for o in shipped["objects"]]


@pytest.mark.parametrize("n", [1, 4, 6, 30, 1000])
def test_layouts_are_in_reach_with_distinct_targets(n: int) -> None:
    objects = bench.layout(n)
    assert len({o.name for o in objects}) == n
    assert all(
        reachable(o.position, (0.0, 0.0, 0.0)) and reachable(o.target, (0.0, 0.0, 0.0)) for o in objects
    )
    assert len({o.target for o in objects}) == n
    if n <= bench.SIM_MAX_BOXES:  # physically possible: boxes 10 cm apart, targets a box apart
        pairs = [(a, b) for i, a in enumerate(objects) for b in objects[:i]]
        assert all(math.dist(a.position, b.position) >= bench.SIM_SPACING - 1e-9 for a, b in pairs)
        assert all(math.dist(a.target, b.target) >= bench.BOX_SIZE for a, b in pairs)


def test_seeded_layouts_are_deterministic_and_keep_the_targets() -> None:
    a, b, c = bench.layout(3, seed=5), bench.layout(3, seed=5), bench.layout(3, seed=6)
    assert a == b and a != c
    assert [o.target for o in a] == [o.target for o in bench.layout(3)]


def test_seeded_layout_is_the_one_rbt_run_draws_for_the_same_seed(load_shipped) -> None:  # type: ignore[no-untyped-def]
    sc, _ = load_shipped("case2", seed=3)
    assert [o.position for o in bench.layout(3, seed=3)] == [o.position for o in sc.world.objects]


def test_case1_chains_preconditions_and_case2_has_none() -> None:
    one = bench.scenario("RBT", 1, 4)
    assert [s.pre for s in one.subtasks] == [
        (),
        ("o1 placed",),
        ("o1 placed", "o2 placed"),
        ("o1 placed", "o2 placed", "o3 placed"),
    ]
    two = bench.scenario("BT", 2, 4)
    assert two.task == "bt_case2_root" and all(s.pre == () for s in two.subtasks)
    assert [s.post for s in two.subtasks] == [(f"o{i} placed",) for i in range(1, 5)]


# -- options -----------------------------------------------------------------------------------------------


def test_parse_selection() -> None:
    assert parse_selection([], []) == ((1, 2), (3,))
    assert parse_selection(["case2", "4", "5", "6"], ["3"]) == ((2,), (3, 4, 5, 6))
    assert parse_selection(["case1"], ["3,4", "5"]) == ((1,), (3, 4, 5))
    with pytest.raises(UsageError, match="after --boxes"):
        parse_selection(["case1", "4"], [])
    with pytest.raises(UsageError, match="unknown argument 'case3'"):
        parse_selection(["case3"], [])
    with pytest.raises(UsageError, match=">= 1"):
        parse_selection([], ["0"])


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["case1", "4"], "write it after --boxes"),
        (["--boxes", "0"], "whole numbers >= 1"),
        (["--mode", "sim", "--boxes", "7"], "at most 6 boxes"),
        (["case9"], "unknown argument"),
    ],
)
def test_usage_errors_exit_2(args: list[str], message: str) -> None:
    result = invoke(*args)
    assert result.exit_code == 2, result.output
    assert message in result.output


# -- the JSON document -------------------------------------------------------------------------------------


@pytest.mark.slow
def test_tiny_bench_json_shape() -> None:
    doc = bench_json("case1", "case2", "--repeat", "3")
    assert set(doc) == {"format_version", "date", "commit", "dirty", "machine", "load_average", "results"}
    assert doc["format_version"] == 1
    assert {"cpu", "python", "py_trees", "platform"} <= set(doc["machine"])
    rows = by_key(doc)
    assert set(rows) == {("RBT", 1, 3), ("BT", 1, 3), ("RBT", 2, 3), ("BT", 2, 3)}
    for r in doc["results"]:
        assert set(r) >= RESULT_KEYS
        assert r["mode"] == "instant" and r["repeat"] == 3
        assert set(r["time_ms"]) == {"median", "p25", "p75"}
        assert all(isinstance(v, float) and v > 0 for v in r["time_ms"].values())
        assert r["time_ms"]["p25"] <= r["time_ms"]["median"] <= r["time_ms"]["p75"]
        assert set(r["tick_us"]) == {"median", "p25", "p75"}
        assert set(r["paper"]) >= {"nodes", "time_ms"}
    # Table I, from the runs
    assert [(rows[k]["nodes_min"], rows[k]["nodes_max"], rows[k]["ticks"]) for k in sorted(rows)] == [
        (27, 27, 1), (151, 151, 1), (19, 22, 7), (19, 19, 7),
    ]  # fmt: skip
    assert rows[("RBT", 1, 3)]["paper"] == {
        "nodes": "19–22",
        "nodes_min": 19,
        "nodes_max": 22,
        "time_ms": 507.04,
    }
    assert rows[("BT", 2, 3)]["paper"]["time_ms"] == 819.78
    assert set(rows[("RBT", 2, 3)]["vs_bt"]) == {"time_ratio", "tick_ratio", "paper_time_ratio"}
    assert "vs_bt" not in rows[("BT", 2, 3)]


@pytest.mark.slow
def test_sweep_reports_where_the_bt_stops() -> None:
    doc = bench_json("case2", "--boxes", "4", "8", "--repeat", "1")
    rows = by_key(doc)
    assert rows[("BT", 2, 4)]["nodes_max"] == 775 and rows[("BT", 2, 4)]["paper"] is None
    assert rows[("RBT", 2, 8)]["nodes_max"] == 19 and rows[("RBT", 2, 8)]["ticks"] == 17
    stopped = rows[("BT", 2, 8)]
    assert set(stopped) >= RESULT_KEYS
    assert "node limit" in stopped["skipped"] and stopped["repeat"] == 0
    assert stopped["time_ms"] == {"median": None, "p25": None, "p75": None}


def test_case1_is_swept_up_to_its_limit() -> None:
    result = invoke("case1", "--boxes", str(bench.CASE1_MAX_BOXES + 1), "--repeat", "1", "--format", "json")
    assert result.exit_code == 1  # nothing was measured: not a success
    doc = json.loads(result.stdout)
    assert all("case 1 is swept up to" in r["skipped"] for r in doc["results"])


@pytest.mark.slow
def test_seeds_run_in_worker_processes_and_come_back_as_data() -> None:
    doc = bench_json("case2", "--repeat", "1", "--seeds", "2", "--jobs", "2")
    for r in doc["results"]:
        assert r["seeds"]["count"] == 2 and r["seeds"]["jobs"] == 2
        assert r["seeds"]["success_rate"] == 1.0 and r["seeds"]["failures"] == []


# -- the table and the plot --------------------------------------------------------------------------------


@pytest.mark.slow
def test_table_shows_ours_beside_the_papers() -> None:
    result = invoke("case2", "--repeat", "3")
    assert result.exit_code == 0, result.output
    out = result.stdout
    assert "Paper # Nodes" in out and "819.78" in out and "151" in out
    assert "RBT/BT case 2, 3 boxes: execution time" in out and "(paper 0.62)" in out


@pytest.mark.slow
def test_plot_writes_a_png(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    target = tmp_path / "scaling.png"
    result = invoke("--boxes", "3", "4", "--repeat", "1", "--plot", str(target))
    assert result.exit_code == 0, result.output
    assert target.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plot_into_a_missing_folder_fails_before_measuring(tmp_path: Path) -> None:
    result = invoke("--plot", str(tmp_path / "nope" / "x.png"))
    assert result.exit_code == 2 and "does not exist" in result.output
    result = invoke("--plot", str(tmp_path / "x.json"))
    assert result.exit_code == 2
    assert (
        f"--plot takes FILE.png, FILE.svg or FILE.pdf, not '.json' ('{tmp_path / 'x.json'}')" in result.output
    )
    assert not (tmp_path / "x.json").exists()


@pytest.mark.sim
def test_sim_mode_reports_success_and_sim_time() -> None:
    pytest.importorskip("pybullet")
    doc = bench_json("case1", "--mode", "sim", "--repeat", "1")
    for r in doc["results"]:
        assert r["mode"] == "sim" and r["success_rate"] == 1.0 and r["sim_time_s"] > 1.0
        assert r["ticks"] > 100  # the arm takes many ticks; only their compute time is summed


@pytest.mark.slow
def test_the_overhead_benchmark_measures_the_shipped_rbt() -> None:
    from rbt_cli.bench.overhead import measure

    figures = measure(50)
    assert figures["rbt_nodes"] == figures["static_nodes"] == 19  # the same shape, ticked both ways
    assert all(figures[k] > 0 for k in ("rbt_tick_ns", "plain_py_trees_tick_ns", "reconfiguration_ns"))


def test_the_readmes_bench_table_is_what_rbt_bench_prints() -> None:
    """The README's `$ rbt bench case1 case2` block, re-rendered from its own numbers by the command's
    renderer (piped: 140 columns), is the block itself: the README shows the table rbt prints."""
    import io
    import re
    from pathlib import Path

    from rich.console import Console

    from rbt_cli.bench.results import BenchReport, Row, Stats
    from rbt_cli.commands.bench import render

    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text(encoding="utf-8")
    block = readme.split("$ rbt bench case1 case2\n", 1)[1].split("```", 1)[0].rstrip("\n")
    rows = []
    lines = block.splitlines()
    for i, line in enumerate(lines):
        m = re.match(r" (RBT|BT) +(\d) +(\d) +(\d+)(?:–(\d+))? +(\d+) +([\d.]+) +([\d.]+) ", line)
        if m is None:
            continue
        p25, p75 = lines[i + 1].split()[0].split("–")
        lo = int(m[4])
        row = Row(
            m[1], int(m[2]), int(m[3]), "instant", nodes_min=lo, nodes_max=int(m[5] or lo), ticks=int(m[6])
        )  # type: ignore[arg-type]
        row.time_ms, row.tick_us = Stats(float(m[7]), float(p25), float(p75)), Stats(float(m[8]), 0.0, 0.0)
        rows.append(row)
    assert len(rows) == 4
    out = io.StringIO()
    render(BenchReport(machine={}, rows=rows), Console(file=out, width=140, highlight=False))
    assert "\n".join(line.rstrip() for line in out.getvalue().rstrip("\n").splitlines()) == block
