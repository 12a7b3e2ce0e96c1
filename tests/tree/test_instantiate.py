"""Algorithm 1 on the shipped LTM and on small LTMs: tree shapes, splicing, node counts, limits."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from rbt_cli.errors import InstantiationError
from rbt_cli.ltm.loader import load_ltm
from rbt_cli.tree.instantiate import NODE_LIMIT, Instantiator, PlanNode, count_nodes


def shape(node: PlanNode) -> Any:
    """(kind, name, [children]) for composites; (kind, name) for leaves."""
    if node.children:
        return (node.kind, node.name, [shape(c) for c in node.children])
    return (node.kind, node.name)


def write_ltm(tmp_path: Path, nodes: list[dict[str, Any]]) -> Path:
    d = tmp_path / "ltm"
    d.mkdir(exist_ok=True)
    (d / "tree.json").write_text(json.dumps(nodes), encoding="utf-8")
    return d


def test_generic_rbt_is_exactly_the_papers_figure(shipped_index) -> None:  # type: ignore[no-untyped-def]
    plan = Instantiator(shipped_index).compile("rbt_root")
    assert shape(plan.root) == (
        "fallback", "rbt_root", [
            ("condition", "goal reached"),
            ("sequence", "sequence_1", [
                ("fallback", "initialize blackboard goal", [
                    ("condition", "blackboard initialized"),
                    ("action", "initialize blackboard"),
                ]),
                ("parallel", "parallel_1", [
                    ("action", "handle priority"),
                    ("fallback", "fallback_1", [
                        ("sequence", "load subtree preconditions", [
                            ("condition", "priority changed"),
                            ("action", "load subtree"),
                        ]),
                        ("action", "execute subtree"),
                    ]),
                ]),
            ]),
        ],
    )  # fmt: skip
    assert plan.nodes == 13
    assert count_nodes(plan.build()) == 13


def test_sort_box_template_binds_to_seven_nodes(shipped_index) -> None:  # type: ignore[no-untyped-def]
    plan = Instantiator(shipped_index).compile("sort_box_root", {"box": "b_box"})
    assert shape(plan.root) == (
        "fallback", "sort_box_root", [
            ("condition", "b_box placed"),
            ("sequence", "sort_box_sequence", [
                ("fallback", "pick b_box goal", [("condition", "b_box picked"), ("action", "pick b_box")]),
                ("action", "place b_box"),
            ]),
        ],
    )  # fmt: skip
    assert plan.nodes == count_nodes(plan.build()) == 7


def test_unbound_placeholder_is_an_error_when_running(shipped_index) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(InstantiationError) as e:
        Instantiator(shipped_index).compile("sort_box_root")
    (p,) = e.value.problems
    assert p.node == "sort_box_root"
    assert p.message == "placeholder {box} is not bound (bind it, e.g. --bind box=...)"


def test_partial_instantiation_keeps_placeholders(shipped_index) -> None:  # type: ignore[no-untyped-def]
    plan = Instantiator(shipped_index, partial=True).compile("sort_box_root")
    assert shape(plan.root)[2][0] == ("condition", "{box} placed")


def test_unknown_binding_is_refused(shipped_index) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(InstantiationError) as e:
        Instantiator(shipped_index).compile("sort_box_root", {"bx": "b_box"})
    assert e.value.problems[0].message == "unknown binding 'bx'; 'sort_box_root' takes box"


def test_splicing_only_wrappers_never_ltm_nodes(tmp_path: Path) -> None:
    ltm = write_ltm(tmp_path, [
        {"name": "t_root", "type": "fallback", "children": ["inner", "A(a)", "A(b)"],
         "params": ["G_21", "g a", "C_31", "c b"]},
        {"name": "inner", "type": "fallback", "children": ["A(x)"]},
    ])  # fmt: skip
    plan = Instantiator(load_ltm(ltm)).compile("t_root")
    assert shape(plan.root) == (
        "fallback", "t_root", [
            ("fallback", "inner", [("action", "x")]),  # an LTM fallback inside a fallback stays a node
            ("condition", "g a"),  # the postcondition wrapper of child 2 is spliced
            ("action", "a"),
            ("sequence", "b preconditions", [("condition", "c b"), ("action", "b")]),  # not spliced
        ],
    )  # fmt: skip
    assert plan.nodes == count_nodes(plan.build()) == 8


def test_several_postconditions_and_preconditions_in_a_sequence(tmp_path: Path) -> None:
    ltm = write_ltm(tmp_path, [
        {"name": "t_root", "type": "sequence", "children": ["A(a)", "A(b)"],
         "params": ["C_11", "p", "G_21", "g1", "G_22", "g2", "C_21", "q"]},
    ])  # fmt: skip
    plan = Instantiator(load_ltm(ltm)).compile("t_root")
    assert shape(plan.root) == (
        "sequence", "t_root", [
            ("condition", "p"),  # spliced: a precondition wrapper inside a sequence
            ("action", "a"),
            ("fallback", "b goal", [
                ("sequence", "goals", [("condition", "g1"), ("condition", "g2")]),
                ("sequence", "b preconditions", [("condition", "q"), ("action", "b")]),
            ]),
        ],
    )  # fmt: skip
    assert plan.nodes == count_nodes(plan.build()) == 10


def test_parallel_parent_gets_unspliced_wrappers(tmp_path: Path) -> None:
    ltm = write_ltm(tmp_path, [
        {"name": "t_root", "type": "parallel", "policy": 1, "children": ["A(a)", "A(b)"],
         "params": ["G_11", "g", "C_21", "c"]},
    ])  # fmt: skip
    plan = Instantiator(load_ltm(ltm)).compile("t_root")
    kinds = [c.kind for c in plan.root.children]
    assert kinds == ["fallback", "sequence"]
    assert plan.nodes == count_nodes(plan.build()) == 7


def test_shared_subtrees_are_instantiated_afresh_and_counted_without_expansion(tmp_path: Path) -> None:
    # A chain of 40 nodes, each using the next twice: 2^40 leaves if expanded. The size is computed in
    # linear time and the tree is refused before anything is built.
    nodes = [{"name": f"n{i}", "type": "sequence", "children": [f"n{i + 1}", f"n{i + 1}"]} for i in range(40)]
    nodes[0]["name"] = "chain_root"
    nodes[1]["children"] = ["n2", "n2"]
    nodes.append({"name": "n40", "type": "sequence", "children": ["A(leaf)"]})
    ltm = write_ltm(tmp_path, nodes)
    inst = Instantiator(load_ltm(ltm))
    with pytest.raises(InstantiationError) as e:
        inst.compile("chain_root")
    msg = e.value.problems[0].message
    assert msg.startswith("the instantiated tree would have ")
    assert msg.endswith(f"nodes, over the limit of {NODE_LIMIT:,}")
    assert inst.size("n30") == 2**11 - 1 + 2**10  # 10 levels of binary sharing, then n40 (2 nodes)


def test_reference_bindings_specialise_a_shared_template(tmp_path: Path, shipped_index) -> None:  # type: ignore[no-untyped-def]
    ltm = tmp_path / "ltm"
    ltm.mkdir()
    for f in (Path(__file__).resolve().parents[2] / "ltm").glob("sort_box.json"):
        (ltm / f.name).write_bytes(f.read_bytes())
    (ltm / "two.json").write_text(json.dumps([
        {"name": "two_root", "type": "sequence",
         "children": ["sort_box_root{box=b_box}", "sort_box_root{box={other}}"]},
    ]), encoding="utf-8")  # fmt: skip
    inst = Instantiator(load_ltm(ltm))
    assert inst.parameters("two_root") == ("other",)
    plan = inst.compile("two_root", {"other": "g_box"})
    first, second = plan.root.children
    assert first.children[0].name == "b_box placed"
    assert second.children[0].name == "g_box placed"
    assert plan.nodes == 15


def test_cheap_construction_matches_py_trees_own(shipped_index, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    import py_trees

    from rbt_cli.tree import nodes

    plan = Instantiator(shipped_index).compile("sort_box_root", {"box": "b_box"})
    fast = plan.build()
    monkeypatch.setattr(nodes, "_FAST", False)  # as if py_trees' constructor had changed
    slow = plan.build()
    for a, b in zip(fast.iterate(), slow.iterate(), strict=True):
        assert type(a) is type(b) and a.name == b.name
        assert set(vars(a)) == set(vars(b))
        assert isinstance(a.id, type(b.id))
    ids = [n.id for n in fast.iterate()] + [n.id for n in plan.build().iterate()]
    assert len(set(ids)) == len(ids) == 14  # ids stay unique across builds
    assert isinstance(fast, py_trees.composites.Selector) and fast.memory is False
