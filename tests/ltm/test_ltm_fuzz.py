"""Fuzzing: thousands of random and mutated LTMs never crash the checks, and what passes is sound.

check_ltm / build_index must never raise; load_ltm may raise only LtmError. A report without errors
must carry an index whose references resolve, with roots, no cycle and depth within the limit.
"""

from __future__ import annotations

import copy
import json
import os
import random
import tempfile
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from rbt_cli.errors import LtmError, Problem
from rbt_cli.ltm.loader import MAX_DEPTH, LtmReport, build_index, load_ltm
from rbt_cli.ltm.model import LtmIndex, NodeRef

pytestmark = pytest.mark.slow  # full-count fuzzing: seconds each (make test-fast leaves them out)

SHIPPED = Path(__file__).resolve().parents[2] / "ltm"
SEEDS = [(p.name, p.read_bytes()) for p in sorted(SHIPPED.glob("*.json"))]
FUZZ = settings(deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
# Example counts are multiples of the active profile's max_examples (tests/conftest.py): 100 under "ci",
# so `15 * UNIT` is 1500 there, and a tenth of that under "dev".
UNIT = FUZZ.max_examples


def check_problem(p: Problem) -> None:
    assert all(isinstance(x, str) for x in (p.file, p.node, p.path, p.message)) and p.message
    line = p.render()
    line.encode("utf-8", "backslashreplace")
    assert "\n" not in line and "\x1b" not in line  # control characters are escaped
    assert json.loads(json.dumps(p.as_dict())) == p.as_dict()


def check_index(index: LtmIndex) -> None:
    assert index.roots and all(r in index.nodes for r in index.roots)
    for node in index.nodes.values():
        assert node.children and len(node.pre) == len(node.post) == len(node.children)
        for child in node.children:
            if isinstance(child, NodeRef):
                assert child.name in index.nodes
        if node.type == "decorator":
            assert node.decorator is not None and len(node.children) == 1
    # An independent check of acyclicity and depth: iterative longest path with colours.
    depth: dict[str, int] = {}
    for start in index.nodes:
        stack: list[tuple[str, bool]] = [(start, False)]
        on_path: set[str] = set()
        while stack:
            name, done = stack.pop()
            if done:
                on_path.discard(name)
                kids = [c.name for c in index.nodes[name].children if isinstance(c, NodeRef)]
                depth[name] = 1 + max((depth[k] for k in kids), default=0)
                continue
            if name in depth:
                continue
            assert name not in on_path, f"cycle through {name!r} in a valid index"
            on_path.add(name)
            stack.append((name, True))
            stack.extend((c.name, False) for c in index.nodes[name].children if isinstance(c, NodeRef))
    assert all(depth[r] <= MAX_DEPTH for r in index.roots)


def check_report(report: LtmReport, *, events: bool = True) -> None:
    assert report.errors == sorted(report.errors) and report.warnings == sorted(report.warnings)
    for p in [*report.errors, *report.warnings]:
        check_problem(p)
    assert all(p.severity == "error" for p in report.errors)
    assert all(p.severity == "warning" for p in report.warnings)
    if events:  # hypothesis statistics: how often the inputs reach a valid LTM
        event("invalid" if report.errors else "valid")
    if report.errors:
        assert report.index is None
    else:
        assert report.index is not None
        check_index(report.index)


# -- mutated bytes of the shipped files ------------------------------------------------------------

mutations = st.lists(
    st.tuples(
        st.sampled_from(["flip", "delete", "insert", "dup"]), st.integers(0, 10_000), st.integers(0, 255)
    ),
    min_size=1,
    max_size=6,
)


def mutate(data: bytes, edits: list[tuple[str, int, int]]) -> bytes:
    buf = bytearray(data)
    for op, pos, byte in edits:
        at = pos % (len(buf) + 1)
        if op == "flip" and at < len(buf):
            buf[at] = byte
        elif op == "delete" and at < len(buf):
            del buf[at : at + 1 + byte % 8]
        elif op == "insert":
            buf[at:at] = bytes([byte])
        elif op == "dup":
            buf[at:at] = buf[at : at + byte % 32]
    return bytes(buf)


@settings(FUZZ, max_examples=15 * UNIT)
@given(st.integers(0, len(SEEDS) - 1), mutations, st.booleans())
def test_mutated_shipped_files_never_crash(
    which: int, edits: list[tuple[str, int, int]], keep_others: bool
) -> None:
    name, data = SEEDS[which]
    docs = [("ltm/" + name, mutate(data, edits))]
    if keep_others:
        docs += [("ltm/" + n, d) for n, d in SEEDS if n != name]
    check_report(build_index("ltm/", docs))


# -- a seeded corpus of structural mutations (fast, deterministic, no shrinking) -------------------

PALETTE: list[Any] = [
    None,
    True,
    0,
    -1,
    2,
    2.5,
    "",
    " ",
    "x",
    "A()",
    "A(x",
    "C_111",
    "G_11",
    "{box",
    "ghost",
    "rbt_root",
    "sequnce",
    "decorator",
    "parallel",
    "selector",
    "all",
    "retry",
    [],
    [""],
    ["A(y)"],
    {},
    {"kind": "retry"},
]
FIELDS = ["name", "type", "children", "params", "policy", "decorator", "description", "chidren"]


def structural_mutant(
    rng: random.Random, files: list[tuple[str, list[dict[str, Any]]]]
) -> list[tuple[str, bytes]]:
    files = copy.deepcopy(files)
    for _ in range(rng.randint(1, 3)):
        _, nodes = rng.choice(files)
        if not nodes:
            continue
        node = rng.choice(nodes)
        op = rng.randrange(7)
        if op == 0 and node:
            del node[rng.choice(list(node))]
        elif op == 1:
            node[rng.choice(FIELDS)] = copy.deepcopy(rng.choice(PALETTE))
        elif op == 2 and isinstance(node.get("children"), list):
            other = rng.choice([n.get("name") for _, ns in files for n in ns] + ["ghost", "A(z)"])
            node["children"].append(other if isinstance(other, str) else "A(z)")
        elif op == 3:
            nodes.append(copy.deepcopy(node))
        elif op == 4:
            nodes.remove(node)
        elif op == 5 and isinstance(node.get("params"), list):
            node["params"].extend([rng.choice(["C_11", "G_21", "C_1_1", "x"]), rng.choice(["", "{b}", "ok"])])
        else:
            node["name"] = rng.choice(["rbt_root", "sequence_1", "a/b", "x{y}", "", "fallback_1"])
    out = [(f"ltm/{name}", json.dumps(nodes).encode()) for name, nodes in files]
    if rng.random() < 0.2:
        name, data = out[0]
        out[0] = (
            name,
            mutate(
                data, [(rng.choice(["flip", "delete", "insert"]), rng.randrange(10_000), rng.randrange(256))]
            ),
        )
    return out


def test_a_seeded_corpus_of_structural_mutants_never_crashes() -> None:
    rng = random.Random(20_240_613)
    files = [(name, json.loads(data)) for name, data in SEEDS]
    files = [(name, value if isinstance(value, list) else [value]) for name, value in files]
    valid = 0
    for _ in range(3000):
        report = build_index("ltm/", structural_mutant(rng, files))
        check_report(report, events=False)
        valid += not report.errors
    assert 0 < valid < 3000  # the corpus reaches both outcomes


# -- random JSON values ----------------------------------------------------------------------------

json_values = st.recursive(
    st.one_of(
        st.none(),
        st.booleans(),
        st.integers(),
        st.floats(allow_nan=False, allow_infinity=False),
        st.text(max_size=12),
        st.sampled_from(["sequence", "parallel", "decorator", "A(x)", "t_root", "C_11", "{box}", "inverter"]),
    ),
    lambda inner: st.one_of(
        st.lists(inner, max_size=4),
        st.dictionaries(
            st.one_of(
                st.sampled_from(
                    ["name", "type", "children", "params", "policy", "decorator", "kind", "description"]
                ),
                st.text(max_size=5),
            ),
            inner,
            max_size=5,
        ),
    ),
    max_leaves=12,
)


@settings(FUZZ, max_examples=6 * UNIT)
@given(st.lists(json_values, min_size=1, max_size=3))
def test_random_json_documents_never_crash(values: list[Any]) -> None:
    docs = [(f"ltm/{i}.json", json.dumps(v).encode()) for i, v in enumerate(values)]
    check_report(build_index("ltm/", docs))


# -- random LTMs of plausible nodes ----------------------------------------------------------------

POOL = ["t_root", "a", "b", "c", "sub_root", "d", "A(x)"]
child_texts = st.one_of(
    st.sampled_from(POOL),
    st.sampled_from(
        ["A(pick {box})", "A(place)", "A()", "A((x)", "b{box=r}", "c{box={item}}", "d{bx=1}", "a{}"]
    ),
    st.text(max_size=6),
)
param_texts = st.one_of(
    st.sampled_from(
        ["C_11", "G_11", "C_12", "G_21", "C_1_1", "C_111", "G_31", "", "box placed", "{box} held"]
    ),
    st.text(max_size=6),
)
node_dicts = st.fixed_dictionaries(
    {
        "name": st.one_of(st.sampled_from(POOL), st.text(max_size=5)),
        "type": st.sampled_from(["sequence", "fallback", "selector", "parallel", "decorator", "sequnce"]),
        "children": st.lists(child_texts, max_size=4),
    },
    optional={
        "params": st.lists(param_texts, max_size=6),
        "policy": st.one_of(st.sampled_from(["all", "one", "most"]), st.integers(-1, 4)),
        "decorator": st.one_of(
            st.sampled_from(["inverter", "retry", "nope"]),
            st.fixed_dictionaries(
                {"kind": st.sampled_from(["retry", "timeout"])}, optional={"attempts": st.integers(0, 3)}
            ),
        ),
        "description": st.text(max_size=4),
    },
)


@settings(FUZZ, max_examples=8 * UNIT)
@given(st.lists(st.lists(node_dicts, max_size=5), min_size=1, max_size=3))
def test_random_ltms_never_crash_and_valid_ones_are_sound(files: list[list[dict[str, Any]]]) -> None:
    docs = [(f"ltm/f{i}.json", json.dumps(nodes).encode()) for i, nodes in enumerate(files)]
    check_report(build_index("ltm/", docs))


# -- through the file system: load_ltm raises nothing but LtmError ---------------------------------


@settings(FUZZ, max_examples=UNIT)
@given(
    st.lists(
        st.tuples(st.sampled_from(["a.json", "b.json", "c.txt", "d.json~"]), st.binary(max_size=200)),
        max_size=3,
    )
)
def test_load_ltm_raises_only_ltm_error(files: list[tuple[str, bytes]]) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        for name, data in files:
            Path(tmp, name).write_bytes(data)
        if files and files[0][0] == "a.json":
            os.symlink(os.path.join(tmp, "a.json"), os.path.join(tmp, "link.json"))
        try:
            index = load_ltm(tmp)
        except LtmError as e:
            assert e.problems and all(isinstance(p, Problem) for p in e.problems)
        else:
            check_index(index)


# -- random DAGs, built valid by construction ------------------------------------------------------


@st.composite
def dags(draw: st.DrawFn) -> tuple[list[dict[str, Any]], list[tuple[int, int]]]:
    """Nodes n0..nk where each names only later nodes (so no cycle), with conditions per child."""
    count = draw(st.integers(1, 25))
    names = ["task_root"] + [f"n{i}" for i in range(1, count)]
    nodes, edges = [], []
    for i in range(count):
        later = list(range(i + 1, count))
        refs = draw(st.lists(st.sampled_from(later), max_size=3)) if later else []
        children = [names[j] for j in refs] + draw(
            st.lists(st.sampled_from(["A(a)", "A(b {x})"]), max_size=2)
        )
        if not children:
            children = ["A(leaf)"]
        edges += [(i, j) for j in refs]
        params: list[str] = []
        for c in range(1, len(children) + 1):
            for kind in "CG":
                for j in range(1, draw(st.integers(0, 2)) + 1):
                    params += [f"{kind}_{c}{j}", f"cond {i} {c} {j}"]
        node_type = draw(st.sampled_from(["sequence", "fallback", "selector", "parallel"]))
        nodes.append({"name": names[i], "type": node_type, "children": children, "params": params})
    return nodes, edges


@settings(FUZZ, max_examples=2 * UNIT)
@given(dags(), st.data())
def test_generated_dags_are_valid_and_a_back_edge_is_one_cycle(
    dag: tuple[list[dict[str, Any]], list[tuple[int, int]]], data: st.DataObject
) -> None:
    nodes, edges = dag
    report = build_index("ltm/", [("ltm/dag.json", json.dumps(nodes).encode())])
    # Nodes no edge reaches from the root are only warned about; everything else is fine.
    assert report.errors == [], report.errors
    assert all("not reachable" in w.message for w in report.warnings)
    assert report.index is not None and len(report.index.nodes) == len(nodes)
    check_index(report.index)
    if not edges:
        return
    a, b = data.draw(st.sampled_from(edges))
    nodes[b]["children"].append(nodes[a]["name"])  # b now names its ancestor a: a cycle
    broken = build_index("ltm/", [("ltm/dag.json", json.dumps(nodes).encode())])
    assert len(broken.errors) >= 1 and all(e.message.startswith("cycle: ") for e in broken.errors)
