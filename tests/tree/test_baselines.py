"""The standard-BT baselines: generated LTM nodes, the shipped file, and Table I's node counts, all
counted from instantiated trees and runs (the formulas below are only what the counts are compared to)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from rbt_cli.builtin import builtin_registry
from rbt_cli.errors import InstantiationError
from rbt_cli.ltm.loader import build_index, check_ltm
from rbt_cli.runtime import RunOptions, RunResult, run_scenario
from rbt_cli.tree import baselines
from rbt_cli.tree.instantiate import Instantiator, PlanNode, count_nodes

LTM = Path(__file__).resolve().parents[2] / "ltm"


def index_for(n: int, *cases: baselines.Case) -> Any:
    docs = [(p.name, p.read_bytes()) for p in sorted(LTM.glob("*.json")) if p.name != baselines.SHIPPED_FILE]
    docs += [baselines.document(c, baselines.box_names(n)) for c in cases]
    report = build_index("test", docs)
    assert report.index is not None, report.errors
    return report.index


def built_count(index: Any, task: str) -> tuple[int, int]:
    """(the plan's count, the count of nodes in a built tree)."""
    plan = Instantiator(index).compile(task)
    return plan.nodes, count_nodes(plan.build())


def shape(node: PlanNode) -> Any:
    if node.children:
        return (node.kind, node.name, [shape(c) for c in node.children])
    return (node.kind, node.name)


def run_bench_scenario(method: str, case: int, n: int = 3) -> RunResult:
    from rbt_cli.bench import bench_index, scenario

    index, skipped = bench_index(LTM, n, [case])
    assert not skipped
    return run_scenario(scenario(method, case, n), index, builtin_registry(), RunOptions())  # type: ignore[arg-type]


# -- the shipped file --------------------------------------------------------------------------------------


def test_shipped_file_is_the_generators_output() -> None:
    text = (LTM / baselines.SHIPPED_FILE).read_text(encoding="utf-8")
    assert text == baselines.dumps(baselines.shipped_nodes()), (
        "ltm/baselines.json is stale: python -m rbt_cli.tree.baselines > ltm/baselines.json"
    )


def test_shipped_ltm_with_baselines_is_valid() -> None:
    report = check_ltm(LTM)
    assert report.errors == [] and report.warnings == []
    assert {"bt_case1_root", "bt_case2_root", "rbt_root", "sort_box_root"} <= set(report.tasks)


# -- Table I -----------------------------------------------------------------------------------------------


def test_table1_bt_node_counts_from_instantiated_trees(shipped_index) -> None:  # type: ignore[no-untyped-def]
    assert built_count(shipped_index, "bt_case1_root") == (27, 27)
    assert built_count(shipped_index, "bt_case2_root") == (151, 151)


def test_case1_bt_is_figure_a(shipped_index) -> None:  # type: ignore[no-untyped-def]
    root = Instantiator(shipped_index).compile("bt_case1_root").root
    assert shape(root)[:2] == ("fallback", "bt_case1_root")
    goal, seq = root.children
    assert shape(goal) == ("condition", "goal reached")
    init, *sorts = seq.children
    assert shape(init) == (
        "fallback", "initialize blackboard goal",
        [("condition", "blackboard initialized"), ("action", "initialize blackboard")],
    )  # fmt: skip
    assert [s.children[0].name for s in sorts] == ["b_box placed", "g_box placed", "r_box placed"]


def test_case2_stump_is_the_24_node_sequence_of_figure_b(shipped_index) -> None:  # type: ignore[no-untyped-def]
    root = Instantiator(shipped_index).compile("bt_case2_root").root
    orders = root.children[1].children[1]
    assert orders.name == "bt_case2_orders" and len(orders.children) == 6
    first = orders.children[0]
    # the guards are preconditions of the first child, spliced into the stump's sequence
    assert [shape(c) for c in first.children[:2]] == [
        ("condition", "d(b_box) <= d(g_box)"),
        ("condition", "d(g_box) <= d(r_box)"),
    ]
    assert [c.name for c in first.children[2:]] == ["sort_box_root"] * 3
    assert count_nodes(first.build()) == 24


def test_table1_rbt_and_bt_node_counts_from_runs() -> None:
    counts = {}
    for method in ("RBT", "BT"):
        for case in (1, 2):
            r = run_bench_scenario(method, case)
            assert r.outcome == "goal", r.message
            counts[(method, case)] = (r.nodes_min, r.nodes_max, r.ticks)
    assert counts == {
        ("RBT", 1): (19, 22, 7),
        ("RBT", 2): (19, 19, 7),
        ("BT", 1): (27, 27, 1),  # the BT of case 1 reaches its goal at tick 1
        ("BT", 2): (151, 151, 1),
    }


def test_case2_bt_and_rbt_sort_the_bench_layout_in_the_same_order() -> None:
    """On the bench's fixed layout only: the BT's order is fixed by the initial distances, the RBT
    re-decides after each place, and on about a quarter of random layouts they differ (README)."""
    from rbt_cli.bench import bench_index, scenario
    from rbt_cli.tabletop.instant import InstantWorld

    calls: list[tuple[str, str]] = []

    class Recording(InstantWorld):
        def skill(self, verb: str, params: Any) -> Any:  # type: ignore[override]
            calls.append((verb, params["a"]))
            return super().skill(verb, params)

    sc = scenario("BT", 2, 3)
    index, _ = bench_index(LTM, 3, [2])
    bt = run_scenario(sc, index, builtin_registry(), RunOptions(), world=Recording(sc.world))
    bt_order = [o for v, o in calls if v == "place"]
    rbt = run_bench_scenario("RBT", 2)
    assert bt.outcome == rbt.outcome == "goal"
    assert bt_order == rbt.order == ["g_box", "b_box", "r_box"]


# -- N objects ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("n", [1, 2, 3, 4, 6, 10])
def test_case1_with_n_objects_has_6_plus_7n_nodes(n: int) -> None:
    assert built_count(index_for(n, 1), "bt_case1_root") == (6 + 7 * n, 6 + 7 * n)


@pytest.mark.parametrize(("n", "expected"), [(1, 15), (2, 39), (3, 151), (4, 775), (5, 4807)])
def test_case2_with_n_objects_has_n_factorial_stumps(n: int, expected: int) -> None:
    assert expected == 7 + math.factorial(n) * 8 * n
    assert built_count(index_for(n, 2), "bt_case2_root") == (expected, expected)


@pytest.mark.slow
def test_case2_with_six_objects_builds_34567_nodes() -> None:
    index = index_for(6, 2)
    assert built_count(index, "bt_case2_root") == (34_567, 34_567)


@pytest.mark.slow
def test_case2_stops_at_the_node_limit() -> None:
    from rbt_cli.bench import bench_index

    # N = 7 is generated and checked; the Instantiator refuses it with its exact size
    _, skipped = bench_index(LTM, 7, [1, 2])
    assert list(skipped) == [2]
    assert "282,247 nodes, over the node limit of 100,000" in skipped[2]
    # N = 8: the stumps alone cannot fit, so nothing is generated
    with pytest.raises(InstantiationError, match=r"8! = 40,320 stumps"):
        baselines.case2_nodes(baselines.box_names(8))


def test_generator_rejects_bad_objects() -> None:
    with pytest.raises(InstantiationError, match="unique"):
        baselines.case1_nodes(["a", "a"])
    with pytest.raises(InstantiationError, match="cannot be bound"):
        baselines.case2_nodes(["a", "b=c"])
    with pytest.raises(InstantiationError, match="at least one"):
        baselines.case1_nodes([])
    with pytest.raises(InstantiationError, match="no case"):
        baselines.baseline_nodes(3, ["a"])  # type: ignore[arg-type]


def test_box_names() -> None:
    assert baselines.box_names(3) == ("b_box", "g_box", "r_box")
    assert baselines.box_names(2) == ("o1", "o2")


def test_show_prints_the_case2_baseline() -> None:
    from rbt_cli.cli import app

    result = CliRunner().invoke(app, ["show", "bt_case2_root", "--ltm", str(LTM)])
    assert result.exit_code == 0, result.output
    assert result.output.rstrip().endswith("151 nodes")
    assert "d(b_box) <= d(g_box)" in result.output
