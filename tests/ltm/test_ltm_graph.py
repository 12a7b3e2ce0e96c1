"""The LTM as a graph: no cycles anywhere, depth at most 256 from any root, linear-time checks."""

from __future__ import annotations

import itertools
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pytest

from rbt_cli.ltm.graph import cycle_through, longest_paths, strongly_connected
from rbt_cli.ltm.loader import MAX_DEPTH, check_ltm

if TYPE_CHECKING:
    from conftest import Ltm

F = "ltm/t.json"


def n(name: str, *children: str, type: str = "sequence") -> dict[str, Any]:
    return {"name": name, "type": type, "children": list(children)}


# -- cycles ----------------------------------------------------------------------------------------


def test_a_node_naming_itself(ltm: Ltm) -> None:
    assert ltm.errors([n("t_root", "A(x)", "t_root")]) == [
        (
            F,
            "t_root",
            "children[1]",
            "cycle: 't_root' -> 't_root' (a node must not contain itself, directly or through others)",
        )
    ]


def test_a_cycle_through_several_nodes_is_reported_once(ltm: Ltm) -> None:
    nodes = [n("t_root", "a"), n("a", "b"), n("b", "c", "A(x)"), n("c", "a")]
    assert ltm.errors(nodes) == [
        (
            F,
            "c",
            "children[0]",
            "cycle: 'a' -> 'b' -> 'c' -> 'a' (a node must not contain itself, directly or through others)",
        )
    ]


def test_cycles_are_found_where_no_root_reaches(ltm: Ltm) -> None:
    nodes = [n("t_root", "A(x)"), n("p", "q"), n("q", "p")]
    assert ltm.errors(nodes) == [
        (
            F,
            "q",
            "children[0]",
            "cycle: 'p' -> 'q' -> 'p' (a node must not contain itself, directly or through others)",
        )
    ]


def test_cycles_across_files(ltm: Ltm) -> None:
    files = {"a.json": [n("t_root", "x")], "b.json": n("x", "y"), "c.json": n("y", "x")}
    assert ltm.errors(files) == [
        (
            "ltm/c.json",
            "y",
            "children[0]",
            "cycle: 'x' -> 'y' -> 'x' (a node must not contain itself, directly or through others)",
        )
    ]


def test_each_separate_cycle_is_reported(ltm: Ltm) -> None:
    nodes = [n("t_root", "a", "c"), n("a", "b"), n("b", "a"), n("c", "c")]
    assert [r[3].split(" (")[0] for r in ltm.errors(nodes)] == [
        "cycle: 'a' -> 'b' -> 'a'",
        "cycle: 'c' -> 'c'",
    ]


def test_the_shortest_cycle_in_a_tangle_is_shown(ltm: Ltm) -> None:
    # a -> b -> c -> d -> a and a -> d: one strongly connected component, one report, a short cycle.
    nodes = [n("t_root", "a"), n("a", "b", "d"), n("b", "c"), n("c", "d"), n("d", "a")]
    assert [r[3].split(" (")[0] for r in ltm.errors(nodes)] == ["cycle: 'a' -> 'd' -> 'a'"]


def test_no_depth_or_binding_noise_around_a_cycle(ltm: Ltm) -> None:
    nodes = [n("t_root", "a{box=b}"), n("a", "b"), n("b", "a", "A({box})")]
    assert len(ltm.errors(nodes)) == 1


def test_a_root_may_be_reused_as_a_child_without_a_cycle(ltm: Ltm) -> None:
    assert ltm.errors([n("a_root", "b_root"), n("b_root", "A(x)")]) == []


# -- depth -----------------------------------------------------------------------------------------


def chain(length: int, files: int = 1) -> dict[str, Any]:
    """t_root -> n1 -> ... -> n{length-1}: ``length`` nodes, spread over ``files`` files."""
    names = ["t_root"] + [f"n{i}" for i in range(1, length)]
    nodes = [n(a, b) for a, b in itertools.pairwise(names)] + [n(names[-1], "A(x)")]
    per = -(-len(nodes) // files)
    return {f"part{k:02}.json": nodes[k * per : (k + 1) * per] for k in range(files)}


def test_depth_of_256_is_allowed_across_files(ltm: Ltm) -> None:
    assert MAX_DEPTH == 256
    assert ltm.errors(chain(256, files=7)) == []


def test_depth_of_257_is_refused_and_the_path_shown(ltm: Ltm) -> None:
    assert ltm.errors(chain(257, files=7)) == [
        (
            "ltm/part00.json",
            "t_root",
            "",
            "task 't_root' is 257 levels deep, over the limit of 256: "
            "'t_root' -> 'n1' -> 'n2' -> 'n3' -> ... -> 'n253' -> 'n254' -> 'n255' -> 'n256'",
        )
    ]


def test_depth_counts_the_longest_path_not_the_first(ltm: Ltm) -> None:
    files = chain(257)
    nodes = files["part00.json"]
    nodes[0]["children"] = ["short", "n1"]
    nodes.append(n("short", "A(x)"))
    assert [r[3].split(":")[0] for r in ltm.errors(files)] == [
        "task 't_root' is 257 levels deep, over the limit of 256"
    ]


def test_depth_is_checked_from_every_root(ltm: Ltm) -> None:
    files = chain(300)
    files["part00.json"].append(n("other_root", "n250"))
    assert [(r[1], r[3].split(":")[0]) for r in ltm.errors(files)] == [
        ("t_root", "task 't_root' is 300 levels deep, over the limit of 256")
    ]


@pytest.mark.slow
def test_a_chain_of_10000_nodes_does_not_recurse(ltm: Ltm) -> None:
    rows = ltm.errors(chain(10_000))
    assert [r[3].split(":")[0] for r in rows] == ["task 't_root' is 10000 levels deep, over the limit of 256"]


@pytest.mark.slow
def test_a_10000_node_cycle_does_not_recurse(ltm: Ltm) -> None:
    files = chain(10_000)
    files["part00.json"][-1]["children"] = ["t_root"]
    assert ltm.errors(files) == [
        (
            "ltm/part00.json",
            "t_root",
            "children[0]",
            "cycle: 'n1' -> 'n2' -> 'n3' -> 'n4' -> ... -> 'n9998' -> 'n9999' -> 't_root' -> 'n1' "
            "(10000 nodes) "
            "(a node must not contain itself, directly or through others)",
        )
    ]


# -- shared subtrees: never expanded into paths ---------------------------------------------------


def diamond_ladder(levels: int) -> list[dict[str, Any]]:
    """Two nodes per level, each naming both nodes of the next: 2^levels root-to-leaf paths."""
    nodes = [n("t_root", "l0a", "l0b")]
    for i in range(levels):
        below = [f"l{i + 1}a", f"l{i + 1}b"] if i + 1 < levels else ["A(leaf)"]
        nodes += [n(f"l{i}a", *below), n(f"l{i}b", *below)]
    return nodes


def test_an_80_node_dag_with_2_to_the_40_paths(ltm: Ltm) -> None:
    nodes = diamond_ladder(40)
    assert len(nodes) == 81
    report = ltm.report(nodes)
    assert report.errors == [] and report.warnings == []


def test_a_deep_dag_with_exponentially_many_paths_gets_its_depth(ltm: Ltm) -> None:
    rows = ltm.errors(diamond_ladder(300))
    assert [r[3].split(":")[0] for r in rows] == ["task 't_root' is 301 levels deep, over the limit of 256"]


def test_placeholders_over_a_shared_dag(ltm: Ltm) -> None:
    nodes = diamond_ladder(40)
    nodes[-1]["children"] = ["A(pick {box})"]
    nodes[0]["children"] = ["l0a{box=b}", "l0b{bx=b}"]
    assert ltm.errors(nodes) == [
        (F, "t_root", "children[1]", "'l0b' has no placeholder {bx} (did you mean {box}?); it has {box}")
    ]


def generated(count: int) -> dict[str, list[dict[str, Any]]]:
    """A 10,000-node LTM over 20 files: a wide tree (node k names 2k+1 and 2k+2), with conditions."""
    nodes = []
    for k in range(count):
        kids = [f"node_{c}" for c in (2 * k + 1, 2 * k + 2) if c < count] or ["A(act {box})"]
        name = "gen_root" if k == 0 else f"node_{k}"
        params = ["C_11", f"ready {k}", "G_11", f"done {k}"]
        nodes.append(
            {"name": name, "type": ("sequence", "fallback")[k % 2], "children": kids, "params": params}
        )
    nodes[0]["children"] = [
        c.replace("node_1", "node_1{box=b_box}") if c == "node_1" else c for c in nodes[0]["children"]
    ]
    per = count // 20
    return {f"f{i:02}.json": nodes[i * per : (i + 1) * per] for i in range(20)}


@pytest.mark.slow
def test_a_generated_10000_node_ltm_validates(ltm: Ltm, tmp_path: Path) -> None:
    files = generated(10_000)
    folder = tmp_path / "big"
    folder.mkdir()
    for name, nodes in files.items():
        (folder / name).write_text(json.dumps(nodes))
    report = check_ltm(folder)
    assert report.errors == [] and report.warnings == []
    assert (report.files, report.nodes, report.tasks) == (20, 10_000, ["gen_root"])
    assert report.index is not None and len(report.index.nodes) == 10_000


@pytest.mark.slow
def test_many_dangling_references_in_a_big_ltm_stay_cheap(ltm: Ltm) -> None:
    nodes = [n("t_root", *[f"missing_{i}" for i in range(2000)])] + [
        n(f"have_{i}", "A(x)") for i in range(2000)
    ]
    rows = ltm.errors(nodes)
    assert len(rows) == 2000 and rows[0][3].startswith("'missing_0' is not defined")


# -- the algorithms themselves --------------------------------------------------------------------


def test_components_come_children_first() -> None:
    succ = {"a": ["b", "c"], "b": ["c"], "c": [], "d": ["d"]}
    components = strongly_connected(sorted(succ), succ)
    order = [c[0] for c in components]
    assert order.index("c") < order.index("b") < order.index("a")
    assert ["d"] in components


def test_longest_paths_skip_what_reaches_a_cycle() -> None:
    succ = {"a": ["b"], "b": ["c"], "c": [], "x": ["y"], "y": []}
    depth, via = longest_paths(["c", "b", "a", "y", "x"], succ, skip={"y"})
    assert depth == {"c": 1, "b": 2, "a": 3} and via == {"a": "b", "b": "c"}


@pytest.mark.parametrize("size", [1, 2, 5])
def test_cycle_through_returns_a_closed_walk(size: int) -> None:
    names = [f"v{i}" for i in range(size)]
    succ = {v: [names[(i + 1) % size]] for i, v in enumerate(names)}
    cycle = cycle_through("v0", set(names), succ)
    assert cycle[0] == cycle[-1] == "v0" and len(cycle) == size + 1
