"""BehaviorTree.CPP v4 XML: export, import, the round trip, and ticking the export in the real engine."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Callable
from pathlib import Path
from typing import Any, ClassVar

import pytest
from typer.testing import CliRunner

from rbt_cli.cli import app
from rbt_cli.commands.show import plan_json
from rbt_cli.errors import LtmError
from rbt_cli.interop.btcpp import export_btcpp, import_btcpp, leaf_id
from rbt_cli.ltm.loader import build_index
from rbt_cli.tree.instantiate import Instantiator, Plan, PlanNode

ROOT = Path(__file__).resolve().parents[2]
runner = CliRunner()

CASES = [("rbt_root", {}), ("sort_box_root", {"box": "b_box"}), ("sort_box_root", {})]


def compile_(index: Any, task: str, bindings: dict[str, str] | None = None) -> Plan:
    return Instantiator(index, partial=True).compile(task, bindings or {})


def reimport(plan: Plan) -> Plan:
    result = import_btcpp(export_btcpp(plan).text.encode(), "t.xml")
    report = build_index("out/", [("out/" + name, data) for name, data in result.documents.items()])
    assert report.index is not None, [p.render() for p in report.errors]
    return compile_(report.index, plan.task)


def shape(node: PlanNode) -> Any:
    """The tree without composite names (names of renamed shared nodes may differ)."""
    if node.kind in ("action", "condition"):
        return (node.kind, node.name)
    return (node.kind, [shape(c) for c in node.children])


# -- export ------------------------------------------------------------------------------------------------


def test_leaf_ids() -> None:
    assert leaf_id("pick b_box") == "Pick_b_box"
    assert leaf_id("d(b_box) <= d(g_box)") == "D_b_box_d_g_box"
    assert leaf_id("{box} placed") == "Box_placed"
    assert leaf_id("3 boxes") == "N3_boxes"
    assert leaf_id("???") == "Leaf"


def test_export_rbt_root(shipped_index: Any) -> None:
    plan = compile_(shipped_index, "rbt_root")
    ex = export_btcpp(plan)
    root = ET.fromstring(ex.text)
    assert root.tag == "root" and root.attrib == {"BTCPP_format": "4", "main_tree_to_execute": "rbt_root"}
    (tree,) = root.findall("BehaviorTree")
    assert tree.attrib == {"ID": "rbt_root"}
    elements = list(tree.iter())[1:]
    wrappers = [e for e in elements if e.tag == "KeepRunningUntilFailure"]
    assert len(elements) - len(wrappers) == plan.nodes == 13
    assert len(wrappers) == ex.wrappers == 2  # both children of parallel_1 are re-ticked
    top = elements[0]
    assert (top.tag, top.attrib["name"]) == ("ReactiveFallback", "rbt_root")
    (parallel,) = [e for e in elements if e.tag == "Parallel"]
    assert parallel.attrib == {"name": "parallel_1", "success_count": "2", "failure_count": "1"}
    assert [c.tag for c in parallel] == ["KeepRunningUntilFailure"] * 2
    assert not [e for e in elements if e.tag in ("Sequence", "Fallback")]  # memoryless: Reactive*
    model = {e.attrib["ID"]: e.tag for e in root.find("TreeNodesModel") or []}
    leaves = [e for e in elements if e.tag in model]
    assert len(leaves) == 7 and model["Priority_changed"] == "Condition"
    assert model["Execute_subtree"] == "Action"
    assert {e.attrib["name"] for e in leaves if e.tag == "Handle_priority"} == {"handle priority"}


def test_export_plain_parallel_and_counts(shipped_index: Any) -> None:
    plan = compile_(shipped_index, "sort_box_root", {"box": "b_box"})
    ex = export_btcpp(plan)
    assert ex.wrappers == 0 and ex.xml_nodes == plan.nodes == 7
    assert 'name="b_box placed"' in ex.text and "{box}" not in ex.text
    plain = export_btcpp(compile_(shipped_index, "rbt_root"), retick=False)
    assert plain.wrappers == 0 and "KeepRunningUntilFailure" not in plain.text


@pytest.mark.parametrize(("task", "bindings"), CASES)
def test_round_trip_same_tree(shipped_index: Any, task: str, bindings: dict[str, str]) -> None:
    plan = compile_(shipped_index, task, bindings)
    back = reimport(plan)
    assert back.nodes == plan.nodes
    assert plan_json(back.root) == plan_json(plan.root)  # names included


@pytest.mark.parametrize("task", ["bt_case1_root", "bt_case2_root"])
def test_round_trip_baselines(shipped_index: Any, task: str) -> None:
    if task not in shipped_index:
        pytest.skip("ltm/baselines.json is not there")
    plan = compile_(shipped_index, task)
    back = reimport(plan)
    assert (back.nodes, shape(back.root)) == (plan.nodes, shape(plan.root))


def test_round_trip_gives_the_shipped_rbt_nodes(shipped_index: Any) -> None:
    result = import_btcpp(export_btcpp(compile_(shipped_index, "rbt_root")).text.encode(), "t.xml")
    text = result.documents["rbt_root.json"].decode()
    for name in ("rbt_root", "sequence_1", "parallel_1", "fallback_1"):
        assert f'"name": "{name}"' in text
    assert '"params": ["C_11", "priority changed"]' in text
    assert "goal" not in result.documents["rbt_root.json"].decode().replace("goal reached", "")


# -- import: the subset and its errors ---------------------------------------------------------------------

GOOD = """<?xml version="1.0"?>
<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <Sequence>
      <IsReady/>
      <Inverter><Action ID="Beep" name="beep twice"/></Inverter>
      <RetryUntilSuccessful num_attempts="3"><SubTree ID="Grab"/></RetryUntilSuccessful>
    </Sequence>
  </BehaviorTree>
  <BehaviorTree ID="Grab">
    <ReactiveFallback name="grab">
      <Condition ID="Holding" name="holding"/>
      <Parallel success_count="1" failure_count="1"><Grasp/><Timeout msec="2500"><Wait/></Timeout></Parallel>
    </ReactiveFallback>
  </BehaviorTree>
  <TreeNodesModel>
    <Condition ID="IsReady"/><Action ID="Grasp"/><Action ID="Wait"/>
  </TreeNodesModel>
</root>
"""


def test_import_foreign_subset() -> None:
    result = import_btcpp(GOOD.encode(), "g.xml")
    assert dict(result.tasks) == {"Main_root": 11, "Grab_root": 6}  # Grab inlined in Main
    assert sorted(result.documents) == ["Grab.json", "Main.json"]
    main = result.documents["Main.json"].decode()
    assert '"children": ["A(beep twice)", "Inverter", "RetryUntilSuccessful"]' not in main
    assert '"params": ["C_11", "IsReady"]' in main
    assert '"decorator": {"kind": "retry", "attempts": 3}' in main
    assert '"children": ["Grab_root"]' in main
    grab = result.documents["Grab.json"].decode()
    assert '"policy": "one"' in grab and '"seconds": 2.5' in grab
    messages = [w.render() for w in result.warnings]
    assert any("line 4: <Sequence> read as a memoryless sequence" in m for m in messages)
    assert any("wall-clock" in m for m in messages)


def error_of(xml: str) -> str:
    with pytest.raises(LtmError) as info:
        import_btcpp(xml.encode(), "bad.xml")
    return "\n".join(p.render() for p in info.value.problems)


def tree(body: str, model: str = "") -> str:
    return (
        f'<root BTCPP_format="4">\n<BehaviorTree ID="T">\n{body}\n</BehaviorTree>\n'
        f"<TreeNodesModel>{model}</TreeNodesModel>\n</root>\n"
    )


@pytest.mark.parametrize(
    ("xml", "expected"),
    [
        (
            "<root>\n<BehaviorTree ID='T'>\n<Sequence>\n</BehaviorTree>",
            "bad.xml: line 4, column 3: invalid XML: mismatched tag",
        ),
        ("<root", "bad.xml: line 1, column 1: invalid XML: unclosed token"),
        ("", "bad.xml: line 1, column 1: invalid XML: no element found"),
        ('<!DOCTYPE x [<!ENTITY a "b">]><root/>', "a DOCTYPE is not supported"),
        (
            tree("<Switch2 name='s'/>"),
            "bad.xml: line 3: <Switch2 name='s'> is not in the supported BT.CPP subset",
        ),
        (
            tree("<Sequence>\n<A/>\n<Script code='x:=1'/>\n</Sequence>", "<Action ID='A'/>"),
            "line 5: <Script>",
        ),
        (
            tree("<Sequence foo='1'><A/></Sequence>", "<Action ID='A'/>"),
            "line 3: attribute 'foo' of <Sequence>",
        ),
        (tree("<Sequence><A/><C/></Sequence>", "<Action ID='A'/><Condition ID='C'/>"), "ends a sequence"),
        (
            tree("<Parallel><C/><A/></Parallel>", "<Action ID='A'/><Condition ID='C'/>"),
            "directly under <Parallel>",
        ),
        (tree("<Parallel failure_count='2'><A/><A/></Parallel>", "<Action ID='A'/>"), "failure_count=2"),
        (tree("<Sequence><SubTree ID='Nope'/></Sequence>"), "<SubTree ID='Nope'> names no <BehaviorTree>"),
        (
            tree(
                "<Inverter><KeepRunningUntilFailure><A/></KeepRunningUntilFailure></Inverter>",
                "<Action ID='A'/>",
            ),
            "supported only directly under a <Parallel>",
        ),
        (
            tree("<RetryUntilSuccessful num_attempts='{n}'><A/></RetryUntilSuccessful>", "<Action ID='A'/>"),
            "must be an integer",
        ),
        (tree("<A/>", "<Action ID='A'/>"), "is a leaf"),
        (tree("<Sequence><X/></Sequence>", "<Control ID='X'/>"), "custom Control node"),
        ('<root BTCPP_format="3"><BehaviorTree ID="T"><Sequence/></BehaviorTree></root>', "only version 4"),
        ("<trees/>", "a BT.CPP file starts with <root>"),
    ],
)
def test_import_refuses_with_line(xml: str, expected: str) -> None:
    assert expected in error_of(xml)


def test_cli_import_btcpp(tmp_path: Path) -> None:
    xml = tmp_path / "rbt.xml"
    result = runner.invoke(
        app, ["show", "rbt_root", "--ltm", str(ROOT / "ltm"), "-f", "btcpp", "-o", str(xml)]
    )
    assert result.exit_code == 0, result.output
    out = tmp_path / "imported"
    result = runner.invoke(app, ["ltm", "import-btcpp", str(xml), str(out)])
    assert result.exit_code == 0, result.output
    assert "rbt_root (13 nodes)" in result.stdout
    result = runner.invoke(app, ["show", "rbt_root", "--ltm", str(out)])
    assert result.exit_code == 0 and result.stdout.splitlines()[-1] == "13 nodes"
    again = runner.invoke(app, ["ltm", "import-btcpp", str(xml), str(out)])
    assert again.exit_code == 1 and "already holds rbt_root.json; nothing was written" in again.stderr
    assert runner.invoke(app, ["ltm", "import-btcpp", str(xml), str(out), "--force"]).exit_code == 0
    bad = tmp_path / "bad.xml"
    bad.write_text("<root BTCPP_format='4'>\n<BehaviorTree ID='T'>\n<Sequence>\n")
    result = runner.invoke(app, ["ltm", "import-btcpp", str(bad), str(tmp_path / "x")])
    assert result.exit_code == 1 and "Traceback" not in result.output
    assert result.stderr.startswith(f"error: {bad}: line 4, column 1: invalid XML: no element found")
    assert not (tmp_path / "x").exists()


# -- the real engine: BehaviorTree.CPP through behaviortreepy -----------------------------------------------


class StandIns:
    """The leaves of instant mode as plain functions over one state, shared by both engines.

    Case 1: b_box, then g_box (needs b_box placed), then r_box (needs both). ``execute subtree`` runs
    the loaded subtask's sort-box tree in one tick, as the loaded 19-22-node subtree does in instant mode.
    """

    PRE: ClassVar[dict[str, tuple[str, ...]]] = {
        "b_box": (),
        "g_box": ("b_box",),
        "r_box": ("b_box", "g_box"),
    }

    def __init__(self) -> None:
        self.placed = dict.fromkeys(self.PRE, False)
        self.picked = dict.fromkeys(self.PRE, False)
        self.initialized = self.flag = False
        self.loaded: str | None = None
        self.winner: str | None = None
        self.log: list[str] = []

    def conditions(self) -> dict[str, Callable[[], bool]]:
        out: dict[str, Callable[[], bool]] = {
            "goal reached": lambda: all(self.placed.values()),
            "blackboard initialized": lambda: self.initialized,
            "priority changed": lambda: self.flag,
        }
        for box in self.PRE:
            out[f"{box} placed"] = lambda box=box: self.placed[box]  # type: ignore[misc]
            out[f"{box} picked"] = lambda box=box: self.picked[box]  # type: ignore[misc]
        return out

    def actions(self) -> dict[str, Callable[[], str]]:
        out: dict[str, Callable[[], str]] = {
            "initialize blackboard": self.initialize,
            "handle priority": self.emphasize,
            "load subtree": self.load,
            "execute subtree": self.execute,
        }
        for box in self.PRE:
            out[f"pick {box}"] = lambda box=box: self.pick(box)  # type: ignore[misc]
            out[f"place {box}"] = lambda box=box: self.place(box)  # type: ignore[misc]
        return out

    def initialize(self) -> str:
        self.initialized = True
        return "SUCCESS"

    def emphasize(self) -> str:
        self.winner = next(
            (b for b, pre in self.PRE.items() if not self.placed[b] and all(self.placed[p] for p in pre)),
            None,
        )
        self.flag = self.winner is not None and self.winner != self.loaded
        return "RUNNING"

    def load(self) -> str:
        if self.winner is None:
            return "FAILURE"
        self.loaded, self.flag = self.winner, False
        self.log.append(f"load {self.loaded}")
        return "SUCCESS"

    def execute(self) -> str:
        if self.loaded is None:
            return "RUNNING"
        self.log.append(f"sort {self.loaded}")
        self.picked[self.loaded] = self.placed[self.loaded] = True
        return "SUCCESS"

    def pick(self, box: str) -> str:
        self.log.append(f"pick {box}")
        self.picked[box] = True
        return "SUCCESS"

    def place(self, box: str) -> str:
        self.log.append(f"place {box}")
        self.placed[box] = True
        return "SUCCESS"


def tick_btcpp(plan: Plan, *, retick: bool = True, ticks: int = 20) -> tuple[list[str], list[str]]:
    bt = pytest.importorskip(
        "behaviortreepy", reason="behaviortreepy (BehaviorTree.CPP v4 bindings) is not installed"
    )
    ex = export_btcpp(plan, retick=retick)
    s = StandIns()
    conds, acts = s.conditions(), s.actions()
    status = {
        "SUCCESS": bt.NodeStatus.SUCCESS,
        "FAILURE": bt.NodeStatus.FAILURE,
        "RUNNING": bt.NodeStatus.RUNNING,
    }
    factory = bt.BehaviorTreeFactory()
    for (kind, label), ident in ex.ids.items():
        if kind == "condition":
            check = conds[label]
            factory.register_simple_condition(
                ident, lambda node, f=check: status["SUCCESS" if f() else "FAILURE"]
            )
        else:
            act = acts[label]
            run = lambda node, f=act: status[f()]  # noqa: E731
            factory.register_simple_stateful_action(ident, run, run, lambda node: None)
    tree = factory.create_tree_from_text(ex.text)
    seen = []
    for _ in range(ticks):
        seen.append(tree.tick_once().name)
        if seen[-1] != "RUNNING":
            break
    return seen, s.log


def tick_py_trees(index: Any, plan: Plan, ticks: int = 20) -> tuple[list[str], list[str]]:
    from py_trees.behaviour import Behaviour
    from py_trees.common import Status

    s = StandIns()
    conds, acts = s.conditions(), s.actions()

    class Leaf(Behaviour):
        def __init__(self, label: str, fn: Callable[[], str]) -> None:
            super().__init__(label)
            self.fn = fn

        def update(self) -> Status:
            return Status(self.fn())

    def resolve(kind: str, label: str) -> Callable[[], Behaviour]:
        if kind == "condition":
            return lambda: Leaf(label, lambda: "SUCCESS" if conds[label]() else "FAILURE")
        return lambda: Leaf(label, acts[label])

    rebuilt = Instantiator(index, resolve).compile(plan.task, dict(plan.bindings))  # type: ignore[arg-type]
    root = rebuilt.build()
    seen = []
    for _ in range(ticks):
        root.tick_once()
        seen.append(root.status.value)
        if seen[-1] != "RUNNING":
            break
    return seen, s.log


def test_btcpp_ticks_sort_box_to_success_like_py_trees(shipped_index: Any) -> None:
    plan = Instantiator(shipped_index).compile("sort_box_root", {"box": "b_box"})
    ours = tick_py_trees(shipped_index, plan)
    theirs = tick_btcpp(plan)
    assert theirs == ours == (["SUCCESS"], ["pick b_box", "place b_box"])


def test_btcpp_ticks_rbt_root_to_success_like_py_trees(shipped_index: Any) -> None:
    """The static RBT with stand-ins: 7 ticks, as the instant-mode run of case 1 (SPEC §3)."""
    plan = Instantiator(shipped_index).compile("rbt_root")
    ours = tick_py_trees(shipped_index, plan)
    theirs = tick_btcpp(plan)
    order = ["load b_box", "sort b_box", "load g_box", "sort g_box", "load r_box", "sort r_box"]
    assert theirs == ours == (["RUNNING"] * 6 + ["SUCCESS"], order)


def test_btcpp_plain_parallel_is_the_trap(shipped_index: Any) -> None:
    """BT.CPP's Parallel never re-ticks a finished child: fallback_1 succeeds once (the load), and the
    execute-subtree slot is never ticked again. The re-tick wrappers are what avoid this."""
    plan = Instantiator(shipped_index).compile("rbt_root")
    seen, log = tick_btcpp(plan, retick=False, ticks=20)
    assert seen == ["RUNNING"] * 20
    assert log == ["load b_box"]


def test_py_trees_xml_parser_does_not_read_the_subset(shipped_index: Any, tmp_path: Path) -> None:
    """py_trees 2.6's experimental BT XML parser knows no Reactive*/KeepRunningUntilFailure tags (and reads
    <Sequence> with memory and <Parallel> with its own 'policy' attribute), so it cannot load the export."""
    parser = pytest.importorskip("py_trees.parsers.behaviour_tree_xml")
    from py_trees.behaviour import Behaviour
    from py_trees.ports import PortsMixin

    leaf = type("RbtInteropTestLeaf", (PortsMixin, Behaviour), {"INPUT_PORTS": {}, "OUTPUT_PORTS": {}})
    tmp = tmp_path / "t.xml"
    tmp.write_text(export_btcpp(compile_(shipped_index, "sort_box_root", {"box": "b_box"})).text)
    with pytest.raises(ValueError, match="Unsupported tag 'ReactiveFallback'"):
        parser.parse_behaviour_tree_xml(str(tmp), node_registry={"Leaf": leaf})
