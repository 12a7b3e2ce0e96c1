"""BehaviorTree.CPP v4 XML: export, import, the round trip, and ticking the export in the real engine."""

from __future__ import annotations

import os
import shutil
import subprocess
import xml.etree.ElementTree as ET
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, ClassVar

import pytest
from typer.testing import CliRunner

from rbt_cli.builtin import builtin_registry
from rbt_cli.cli import app
from rbt_cli.commands.show import plan_json
from rbt_cli.errors import LtmError
from rbt_cli.interop.btcpp import BtcppExport, export_btcpp, import_btcpp, leaf_id, pattern_id
from rbt_cli.ltm.loader import build_index
from rbt_cli.ltm.template import substitute
from rbt_cli.tree.instantiate import Instantiator, Plan, PlanNode
from rbt_cli.tree.registry import patterns

ROOT = Path(__file__).resolve().parents[2]
runner = CliRunner()

CASES = [("rbt_root", {}), ("sort_box_root", {"box": "b_box"}), ("sort_box_root", {})]
#: The leaf patterns ``rbt show -f btcpp`` exports by default: the built-ins and the sim world's.
PATTERNS = [(p.kind, p.pattern) for p in patterns(builtin_registry(), "sim") if p.kind != "value"]
ODD = "a<&\"'>\tb &amp; c"  # a placeholder value with XML's special characters, a tab and an entity


def compile_(index: Any, task: str, bindings: dict[str, str] | None = None) -> Plan:
    return Instantiator(index, partial=True).compile(task, bindings or {})


def reimport(plan: Plan, pats: Sequence[tuple[str, str]] = ()) -> Plan:
    result = import_btcpp(export_btcpp(plan, patterns=pats).text.encode(), "t.xml")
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


def test_pattern_ids() -> None:
    assert pattern_id("pick {a}") == "Pick"
    assert pattern_id("{obj} placed") == "Placed"
    assert pattern_id("goal reached") == "GoalReached"
    assert pattern_id("d({a}) <= d({b})") == "DLessOrEqualD"
    assert pattern_id("{obj} placed", taken=["Placed"]) == "ObjPlaced"  # placeholders join in
    assert pattern_id("{obj} placed", taken=["Placed", "ObjPlaced"]) == "ObjPlaced2"
    assert pattern_id("sequence") == "Sequence2"  # BT.CPP's own node name
    assert pattern_id("{a}") == "A" and pattern_id("3 boxes {n}") == "N3Boxes"


def test_export_typed_sort_box(shipped_index: Any) -> None:
    """One node type per pattern, the placeholders as ports, each type once in the TreeNodesModel."""
    plan = compile_(shipped_index, "sort_box_root", {"box": "b_box"})
    ex = export_btcpp(plan, patterns=PATTERNS)
    assert '      <Pick a="b_box"/>\n' in ex.text and '<Place a="b_box"/>' in ex.text
    assert '<Placed a="b_box"/>' in ex.text and '<Picked a="b_box"/>' in ex.text
    assert ex.xml_nodes == plan.nodes == 7 and 'name="pick b_box"' not in ex.text
    root = ET.fromstring(ex.text)
    leaves = [e for e in root.iter() if e.tag in ("Pick", "Place", "Placed", "Picked")]
    assert [(e.tag, e.attrib) for e in leaves] == [
        ("Placed", {"a": "b_box"}),
        ("Picked", {"a": "b_box"}),
        ("Pick", {"a": "b_box"}),
        ("Place", {"a": "b_box"}),
    ]
    model = root.find("TreeNodesModel")
    assert model is not None
    assert [(e.tag, e.attrib["ID"]) for e in model] == [
        ("Condition", "Placed"),
        ("Condition", "Picked"),
        ("Action", "Pick"),
        ("Action", "Place"),
    ]
    (pick,) = [e for e in model if e.attrib["ID"] == "Pick"]
    assert [(e.tag, e.attrib) for e in pick.iter()][1:] == [
        ("input_port", {"name": "a", "type": "std::string"}),
        ("MetadataFields", {}),
        ("Metadata", {"rbt_pattern": "pick {a}"}),
    ]
    assert ex.ids[("action", "pick b_box")] == "Pick" and ex.types["Pick"].ports == ("a",)
    unbound = export_btcpp(compile_(shipped_index, "sort_box_root"), patterns=PATTERNS)
    assert '<Pick a="{box}"/>' in unbound.text  # what BT.CPP reads from the blackboard entry box


def test_export_typed_rbt_root_declares_each_type_once(shipped_index: Any) -> None:
    ex = export_btcpp(compile_(shipped_index, "rbt_root"), patterns=PATTERNS)
    root = ET.fromstring(ex.text)
    model = root.find("TreeNodesModel")
    assert model is not None
    ids = [e.attrib["ID"] for e in model]
    assert ids == sorted(set(ids), key=ids.index) and len(ids) == 7
    assert {"HandlePriority", "PriorityChanged", "GoalReached", "ExecuteSubtree"} <= set(ids)
    assert "<HandlePriority/>" in ex.text and "name=" not in "".join(
        line for line in ex.text.splitlines() if "<HandlePriority" in line
    )


def test_export_mixed_unmatched_labels_keep_their_own_type(shipped_index: Any) -> None:
    """Only pick {obj} given: the other leaves keep today's per-label types, with no ID clash."""
    if "bt_case1_root" not in shipped_index:
        pytest.skip("ltm/baselines.json is not there")
    plan = compile_(shipped_index, "bt_case1_root")
    ex = export_btcpp(plan, patterns=[("action", "pick {a}"), ("condition", "pick {obj}")])
    assert '<Pick a="b_box"/>' in ex.text and '<Pick a="r_box"/>' in ex.text
    assert '<Place_b_box name="place b_box"/>' in ex.text
    assert set(ex.types) == {"Pick"}  # the condition pattern matched no condition
    assert ex.text.count('<Action ID="Pick">') == 1
    assert ex.text.count('<Action ID="Place_b_box"/>') == 1


def test_export_more_literal_pattern_wins_and_bad_ports_are_not_typed(shipped_index: Any) -> None:
    plan = compile_(shipped_index, "sort_box_root", {"box": "b_box"})
    ex = export_btcpp(
        plan,
        patterns=[
            ("action", "pick {a}"),
            ("action", "pick {obj}_box"),  # more literal text: wins for pick b_box
            ("action", "place {name}"),  # "name" is no BT.CPP port: place keeps its own type
        ],
    )
    assert '<PickBox obj="b"/>' in ex.text
    assert '<Place_b_box name="place b_box"/>' in ex.text
    assert pattern_id("pick {obj}_box") == "PickBox"


def test_export_escapes_port_values(shipped_index: Any) -> None:
    ex = export_btcpp(compile_(shipped_index, "sort_box_root", {"box": ODD}), patterns=PATTERNS)
    assert '<Pick a="a&lt;&amp;&quot;\'&gt;&#9;b &amp;amp; c"/>' in ex.text
    (pick,) = [e for e in ET.fromstring(ex.text).iter("Pick")]
    assert pick.attrib == {"a": ODD}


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


@pytest.mark.parametrize(
    ("task", "bindings"), [*CASES, ("sort_box_root", {"box": ODD}), ("sort_box_root", {"box": "x y"})]
)
def test_round_trip_typed(shipped_index: Any, task: str, bindings: dict[str, str]) -> None:
    plan = compile_(shipped_index, task, bindings)
    back = reimport(plan, PATTERNS)
    assert back.nodes == plan.nodes
    assert plan_json(back.root) == plan_json(plan.root)


@pytest.mark.parametrize("task", ["bt_case1_root", "bt_case2_root"])
def test_round_trip_typed_baselines(shipped_index: Any, task: str) -> None:
    if task not in shipped_index:
        pytest.skip("ltm/baselines.json is not there")
    plan = compile_(shipped_index, task)
    ex = export_btcpp(plan, patterns=PATTERNS)
    if task == "bt_case2_root":
        assert '<DLessOrEqualD a="b_box" b="g_box"/>' in ex.text
    back = reimport(plan, PATTERNS)
    assert (back.nodes, shape(back.root)) == (plan.nodes, shape(plan.root))


def test_typed_and_old_forms_import_to_the_same_ltm(shipped_index: Any) -> None:
    plan = compile_(shipped_index, "sort_box_root", {"box": "b_box"})
    old = import_btcpp(export_btcpp(plan).text.encode(), "old.xml")
    new = import_btcpp(export_btcpp(plan, patterns=PATTERNS).text.encode(), "new.xml")
    assert new.documents == old.documents and new.tasks == old.tasks == (("sort_box_root", 7),)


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


TYPED = """<root BTCPP_format="4">
  <BehaviorTree ID="T">
    <ReactiveSequence name="grab_root">
      <IsNear what="the &lt;cup&gt;"/>
      <Action ID="Grasp" what="the cup" name="grasp it"/>
      <Grasp/>
    </ReactiveSequence>
  </BehaviorTree>
  <TreeNodesModel>
    <Condition ID="IsNear">
      <input_port name="what">the thing to be near</input_port>
      <MetadataFields><Metadata rbt_pattern="near {what}"/></MetadataFields>
    </Condition>
    <Action ID="Grasp" editable="true">
      <input_port name="what" type="std::string" default="a {{mug}}"/>
      <description>Grasps what.</description>
      <MetadataFields><Metadata other="1"/><Metadata rbt_pattern="grasp {what} firmly"/></MetadataFields>
    </Action>
  </TreeNodesModel>
</root>
"""


def test_import_typed_nodes() -> None:
    """The label is the pattern with the ports put in (a default where a port is left out); the
    explicit <Action ID=...> form works too, and a name attribute is only BT.CPP's instance name."""
    result = import_btcpp(TYPED.encode(), "typed.xml")
    text = result.documents["T.json"].decode()
    assert '"A(grasp the cup firmly)", "A(grasp a {{mug}} firmly)"' in text
    assert '"params": ["C_11", "near the <cup>"]' in text


@pytest.mark.parametrize(
    ("xml", "expected"),
    [
        (
            tree(
                "<Sequence><P/></Sequence>",
                "<Action ID='P'><input_port name='o'/>"
                "<MetadataFields><Metadata rbt_pattern='pick {o}'/></MetadataFields></Action>",
            ),
            "line 3: <P> needs the port 'o' (its type's rbt_pattern is 'pick {o}')",
        ),
        (
            tree(
                "<Sequence><P o='x' z='y'/></Sequence>",
                "<Action ID='P'><input_port name='o'/>"
                "<MetadataFields><Metadata rbt_pattern='pick {o}'/></MetadataFields></Action>",
            ),
            "line 3: attribute 'z' of <P> is not supported (allowed: name, o)",
        ),
        (
            tree(
                "<Sequence><P o='x'/></Sequence>",
                "<Action ID='P'><input_port name='p'/>"
                "<MetadataFields><Metadata rbt_pattern='pick {o}'/></MetadataFields></Action>",
            ),
            "do not fit its rbt_pattern='pick {o}': an input port per placeholder and no other "
            "(missing: o; not in the pattern: p)",
        ),
        (
            tree(
                "<Sequence><Grasp obj='x'/></Sequence>",
                "<Action ID='Grasp'><input_port name='obj'/></Action>",
            ),
            "<Grasp> sets the port 'obj', but the model of 'Grasp' has no <Metadata rbt_pattern=\"...\"/>",
        ),
        (
            tree("<Sequence><A/></Sequence>", "<Action ID='A'><inputs/></Action>"),
            "<inputs> is not part of a node model",
        ),
        (tree("<Sequence><A>text</A></Sequence>", "<Action ID='A'/>"), "unexpected text 'text' inside <A>"),
    ],
)
def test_import_typed_refuses_with_line(xml: str, expected: str) -> None:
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


def test_cli_show_btcpp_is_typed_and_imports_back(tmp_path: Path) -> None:
    args = ["show", "sort_box_root", "--ltm", str(ROOT / "ltm"), "-b", "box=b_box", "-f", "btcpp"]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert '<Pick a="b_box"/>' in result.stdout and '<Metadata rbt_pattern="pick {a}"/>' in result.stdout
    instant = runner.invoke(app, [*args, "--mode", "instant"]).stdout.splitlines()
    assert instant[1] == "<!-- rbt show sort_box_root -b box=b_box -m instant: 7 nodes -->"
    assert instant[2:] == result.stdout.splitlines()[2:]  # the same patterns as sim's
    xml = tmp_path / "sort.xml"
    xml.write_text(result.stdout)
    result = runner.invoke(app, ["ltm", "import-btcpp", str(xml), str(tmp_path / "out")])
    assert result.exit_code == 0 and "sort_box_root (7 nodes)" in result.stdout, result.output
    assert '"A(pick b_box)", "A(place b_box)"' in (tmp_path / "out" / "sort_box_root.json").read_text()
    bad = runner.invoke(app, [*args, "--mode", "nope"])
    assert bad.exit_code == 2 and "unknown world 'nope'" in bad.stderr
    bad = runner.invoke(app, ["show", "rbt_root", "--mode", "sim"])
    assert bad.exit_code == 2 and "use it with --format btcpp" in bad.stderr


def test_cli_show_btcpp_types_plugin_patterns(tmp_path: Path) -> None:
    plugin = tmp_path / "wave_plugin.py"
    plugin.write_text(
        "def register(registry):\n"
        "    registry.action('wave at {who} {times} times', lambda ctx, label, who, times: None)\n"
    )
    ltm = tmp_path / "ltm"
    ltm.mkdir()
    (ltm / "greet.json").write_text(
        '[{"name": "greet_root", "type": "sequence", "children": ["A(wave at b_box 3 times)"]}]'
    )
    args = ["show", "greet_root", "--ltm", str(ltm), "-f", "btcpp"]
    plain = runner.invoke(app, args)
    assert plain.exit_code == 0 and '<Wave_at_b_box_3_times name="wave at b_box 3 times"/>' in plain.stdout
    typed = runner.invoke(app, [*args, "--plugin", str(plugin)])
    assert typed.exit_code == 0, typed.output
    assert '<WaveAtTimes who="b_box" times="3"/>' in typed.stdout
    assert '<input_port name="who" type="std::string"/>' in typed.stdout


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
    #: d(x) for the baselines' d(a) <= d(b) conditions: case 2 then sorts b_box, g_box, r_box.
    DIST: ClassVar[dict[str, float]] = {"b_box": 1.0, "g_box": 2.0, "r_box": 3.0}

    def __init__(self, *extra: str) -> None:
        self.boxes = {**self.PRE, **dict.fromkeys(extra, ())}  # extra: more boxes, needing none
        self.placed = dict.fromkeys(self.boxes, False)
        self.picked = dict.fromkeys(self.boxes, False)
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
        for box in self.boxes:
            out[f"{box} placed"] = lambda box=box: self.placed[box]  # type: ignore[misc]
            out[f"{box} picked"] = lambda box=box: self.picked[box]  # type: ignore[misc]
        for a, da in self.DIST.items():
            for b, db in self.DIST.items():
                out[f"d({a}) <= d({b})"] = lambda ok=da <= db: ok  # type: ignore[misc]
        return out

    def actions(self) -> dict[str, Callable[[], str]]:
        out: dict[str, Callable[[], str]] = {
            "initialize blackboard": self.initialize,
            "handle priority": self.emphasize,
            "load subtree": self.load,
            "execute subtree": self.execute,
        }
        for box in self.boxes:
            out[f"pick {box}"] = lambda box=box: self.pick(box)  # type: ignore[misc]
            out[f"place {box}"] = lambda box=box: self.place(box)  # type: ignore[misc]
        return out

    def initialize(self) -> str:
        self.initialized = True
        return "SUCCESS"

    def emphasize(self) -> str:
        self.winner = next(
            (b for b, pre in self.boxes.items() if not self.placed[b] and all(self.placed[p] for p in pre)),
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


def node_types(ex: BtcppExport) -> dict[str, tuple[str, tuple[str, ...]]]:
    """Each leaf node type of an export, once: ``ID -> (kind, input ports)``."""
    return {
        ident: (kind, ex.types[ident].ports if ident in ex.types else ())
        for (kind, _), ident in ex.ids.items()
    }


def leaf_label(ex: BtcppExport, ident: str, ports: dict[str, str]) -> str:
    """The label a leaf of type ``ident`` stands for: its pattern with the ports put in, or its own label."""
    if ident in ex.types:
        return substitute(ex.types[ident].pattern, ports)
    (label,) = [label for (_, label), i in ex.ids.items() if i == ident]
    return label


def tick_btcpp(
    plan: Plan, *, retick: bool = True, ticks: int = 20, pats: Sequence[tuple[str, str]] = ()
) -> tuple[list[str], list[str]]:
    """Tick the export in BehaviorTree.CPP through behaviortreepy: one builder per node type, which
    reads its ports, puts them into the pattern and runs that label's stand-in."""
    bt = pytest.importorskip(
        "behaviortreepy", reason="behaviortreepy (BehaviorTree.CPP v4 bindings) is not installed"
    )
    ex = export_btcpp(plan, retick=retick, patterns=pats)
    s = StandIns()
    conds, acts = s.conditions(), s.actions()
    status = {
        "SUCCESS": bt.NodeStatus.SUCCESS,
        "FAILURE": bt.NodeStatus.FAILURE,
        "RUNNING": bt.NodeStatus.RUNNING,
    }
    factory = bt.BehaviorTreeFactory()
    for ident, (kind, ports) in node_types(ex).items():

        def label(node: Any, ident: str = ident, ports: tuple[str, ...] = ports) -> str:
            return leaf_label(ex, ident, {p: node.get_input_string(p) for p in ports})

        if kind == "condition":
            factory.register_simple_condition(
                ident, lambda node, f=label: status["SUCCESS" if conds[f(node)]() else "FAILURE"]
            )
        else:
            run = lambda node, f=label: status[acts[f(node)]()]  # noqa: E731
            factory.register_simple_stateful_action(ident, run, run, lambda node: None)
    tree = factory.create_tree_from_text(ex.text)
    seen = []
    for _ in range(ticks):
        seen.append(tree.tick_once().name)
        if seen[-1] != "RUNNING":
            break
    return seen, s.log


def tick_py_trees(
    index: Any, plan: Plan, ticks: int = 20, extra: tuple[str, ...] = ()
) -> tuple[list[str], list[str]]:
    from py_trees.behaviour import Behaviour
    from py_trees.common import Status

    s = StandIns(*extra)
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


def test_btcpp_ticks_typed_rbt_root_like_py_trees(shipped_index: Any) -> None:
    """The RBT's leaves all fit placeholder-free patterns: seven typed nodes, one builder each."""
    plan = Instantiator(shipped_index).compile("rbt_root")
    ours = tick_py_trees(shipped_index, plan)
    theirs = tick_btcpp(plan, pats=PATTERNS)
    order = ["load b_box", "sort b_box", "load g_box", "sort g_box", "load r_box", "sort r_box"]
    assert theirs == ours == (["RUNNING"] * 6 + ["SUCCESS"], order)


@pytest.mark.parametrize("task", ["bt_case1_root", "bt_case2_root"])
def test_btcpp_ticks_baselines_like_py_trees(shipped_index: Any, task: str) -> None:
    if task not in shipped_index:
        pytest.skip("ltm/baselines.json is not there")
    plan = Instantiator(shipped_index).compile(task)
    ours = tick_py_trees(shipped_index, plan)
    theirs = tick_btcpp(plan)
    sort = ["pick b_box", "place b_box", "pick g_box", "place g_box", "pick r_box", "place r_box"]
    assert theirs == ours == (["SUCCESS"], sort)


def test_btcpp_reads_placeholders_as_ports(shipped_index: Any) -> None:
    """BT.CPP takes <Placed a="b_box"/> as the registered type Placed with its input port obj. The Python
    bindings (behaviortreepy 0.1.4) register a type with no ports, so BT.CPP refuses the port here; a C++
    node type declares it (InputPort<std::string>("a")): test_native_btcpp_ticks_typed_export."""
    bt = pytest.importorskip("behaviortreepy", reason="behaviortreepy is not installed")
    plan = compile_(shipped_index, "sort_box_root", {"box": "b_box"})
    ex = export_btcpp(plan, patterns=PATTERNS)
    factory = bt.BehaviorTreeFactory()
    for ident, (kind, _) in node_types(ex).items():
        if kind == "condition":
            factory.register_simple_condition(ident, lambda node: bt.NodeStatus.SUCCESS)
        else:
            factory.register_simple_action(ident, lambda node: bt.NodeStatus.SUCCESS)
    with pytest.raises(RuntimeError) as info:
        factory.create_tree_from_text(ex.text)
    assert str(info.value) == (
        "a port with name [a] is found in the XML (<Placed>, line 6) "
        "but not in the providedPorts() of its registered node type."
    )


# -- the real engine with real ports: a C++ program against a BehaviorTree.CPP 4 install -----------------

#: Registers, from stdin, one C++ node type per line ("action Pick obj"), each with an InputPort<std::string>
#: per port, as BT.CPP users write them; loads argv[1] and ticks it up to argv[2] times. A leaf's tick
#: prints "LEAF<TAB>ID<TAB>port=hex(value)..." and returns the status read back from stdin.
NATIVE_SOURCE = r"""#include <behaviortree_cpp/bt_factory.h>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>
using namespace BT;

static std::string hex(const std::string& s) {
  static const char* digits = "0123456789abcdef";
  std::string out;
  for (unsigned char c : s) { out += digits[c >> 4]; out += digits[c & 15]; }
  return out;
}

static NodeStatus ask(const TreeNode& node, const std::string& id, const std::vector<std::string>& ports) {
  std::cout << "LEAF\t" << id;
  for (const auto& p : ports) {
    auto value = node.getInput<std::string>(p);
    if (!value) throw RuntimeError(value.error());
    std::cout << '\t' << p << '=' << hex(value.value());
  }
  std::cout << std::endl;
  std::string reply;
  std::getline(std::cin, reply);
  if (reply == "SUCCESS") return NodeStatus::SUCCESS;
  if (reply == "RUNNING") return NodeStatus::RUNNING;
  return NodeStatus::FAILURE;
}

class Act : public StatefulActionNode {
 public:
  Act(const std::string& name, const NodeConfig& config, std::string id, std::vector<std::string> ports)
      : StatefulActionNode(name, config), id_(std::move(id)), ports_(std::move(ports)) {}
  NodeStatus onStart() override { return ask(*this, id_, ports_); }
  NodeStatus onRunning() override { return ask(*this, id_, ports_); }
  void onHalted() override {}
 private:
  std::string id_;
  std::vector<std::string> ports_;
};

class Cond : public ConditionNode {
 public:
  Cond(const std::string& name, const NodeConfig& config, std::string id, std::vector<std::string> ports)
      : ConditionNode(name, config), id_(std::move(id)), ports_(std::move(ports)) {}
  NodeStatus tick() override { return ask(*this, id_, ports_); }
 private:
  std::string id_;
  std::vector<std::string> ports_;
};

int main(int argc, char** argv) {
  if (argc != 3) return 64;
  BehaviorTreeFactory factory;
  std::string line;
  try {
    while (std::getline(std::cin, line) && line != "END") {
      std::istringstream in(line);
      std::string kind, id, port;
      in >> kind >> id;
      std::vector<std::string> ports;
      TreeNodeManifest manifest;
      manifest.type = kind == "action" ? NodeType::ACTION : NodeType::CONDITION;
      manifest.registration_ID = id;
      while (in >> port) {
        ports.push_back(port);
        manifest.ports.insert(InputPort<std::string>(port));
      }
      if (kind == "action") {
        factory.registerBuilder(manifest, [id, ports](const std::string& name, const NodeConfig& config) {
          return std::make_unique<Act>(name, config, id, ports);
        });
      } else {
        factory.registerBuilder(manifest, [id, ports](const std::string& name, const NodeConfig& config) {
          return std::make_unique<Cond>(name, config, id, ports);
        });
      }
    }
    auto tree = factory.createTreeFromFile(argv[1]);
    const int ticks = std::stoi(argv[2]);
    for (int i = 0; i < ticks; ++i) {
      const NodeStatus status = tree.tickOnce();
      std::cout << "STATUS\t" << toStr(status) << std::endl;
      if (status != NodeStatus::RUNNING) break;
    }
  } catch (const std::exception& e) {
    std::cout << "ERROR\t" << e.what() << std::endl;
    return 2;
  }
  return 0;
}
"""


@pytest.fixture(scope="session")
def native_btcpp(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The C++ ticker above, built against the BT.CPP install in $RBT_BTCPP_PREFIX (include/, lib/)."""
    prefix = os.environ.get("RBT_BTCPP_PREFIX")
    if not prefix:
        pytest.skip(
            "set RBT_BTCPP_PREFIX to a BehaviorTree.CPP 4 install to tick typed nodes with ports in "
            "C++ (behaviortreepy cannot declare ports)"
        )
    compiler = shutil.which(os.environ.get("CXX", "c++"))
    if compiler is None:
        pytest.skip("no C++ compiler")
    include, lib = Path(prefix) / "include", Path(prefix) / "lib"
    out = tmp_path_factory.mktemp("native_btcpp")
    (out / "tick.cpp").write_text(NATIVE_SOURCE)
    # a static BT.CPP build leaves its vendored libraries beside it
    vendored = [f"-l{n}" for n in ("tinyxml2", "minitrace", "lexy_file") if list(lib.glob(f"lib{n}.*"))]
    command = [
        compiler, "-std=c++17", "-O1", str(out / "tick.cpp"), f"-I{include}", f"-L{lib}",
        f"-Wl,-rpath,{lib}", "-lbehaviortree_cpp", *vendored, "-pthread", "-ldl", "-o", str(out / "tick"),
    ]  # fmt: skip
    built = subprocess.run(command, capture_output=True, text=True, check=False)
    assert built.returncode == 0, built.stderr[-4000:]
    return out / "tick"


def tick_native(
    exe: Path, plan: Plan, folder: Path, ticks: int = 20, extra: tuple[str, ...] = ()
) -> tuple[list[str], list[str]]:
    """Tick the typed export in BT.CPP itself; each leaf's ports, put into its pattern, pick its stand-in."""
    ex = export_btcpp(plan, patterns=PATTERNS)
    xml = folder / f"{plan.task}.xml"
    xml.write_text(ex.text, encoding="utf-8")
    s = StandIns(*extra)
    conds, acts = s.conditions(), s.actions()
    types = node_types(ex)
    declare = "".join(f"{kind} {ident} {' '.join(ports)}\n" for ident, (kind, ports) in types.items())
    seen: list[str] = []
    with subprocess.Popen(
        [str(exe), str(xml), str(ticks)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
    ) as proc:
        assert proc.stdin is not None and proc.stdout is not None
        proc.stdin.write(declare + "END\n")
        proc.stdin.flush()
        for line in proc.stdout:
            head, *rest = line.rstrip("\n").split("\t")
            if head == "STATUS":
                seen.append(rest[0])
                continue
            assert head == "LEAF", line
            ident, *pairs = rest
            ports = {k: bytes.fromhex(v).decode() for k, v in (pair.split("=", 1) for pair in pairs)}
            label = leaf_label(ex, ident, ports)
            kind = types[ident][0]
            reply = ("SUCCESS" if conds[label]() else "FAILURE") if kind == "condition" else acts[label]()
            proc.stdin.write(reply + "\n")
            proc.stdin.flush()
    assert proc.returncode == 0, seen
    return seen, s.log


@pytest.mark.parametrize(
    ("task", "bindings"),
    [
        ("sort_box_root", {"box": "b_box"}),
        ("sort_box_root", {"box": ODD}),
        ("rbt_root", {}),
        ("bt_case1_root", {}),
        ("bt_case2_root", {}),
    ],
)
def test_native_btcpp_ticks_typed_export(
    native_btcpp: Path, shipped_index: Any, tmp_path: Path, task: str, bindings: dict[str, str]
) -> None:
    if task not in shipped_index:
        pytest.skip("ltm/baselines.json is not there")
    plan = Instantiator(shipped_index).compile(task, bindings)
    extra = tuple(bindings.values())
    ours = tick_py_trees(shipped_index, plan, extra=extra)
    theirs = tick_native(native_btcpp, plan, tmp_path, extra=extra)
    assert theirs == ours and theirs[0][-1] == "SUCCESS"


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
