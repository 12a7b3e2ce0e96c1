"""The import: BNode trees turned back into LTM JSON (Algorithm 1 reversed), validated and re-instantiated."""

from __future__ import annotations

import json
import re
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

from rbt_cli.errors import LtmError, Problem
from rbt_cli.interop.btcpp.common import MODEL_TEXT
from rbt_cli.interop.btcpp.reader import BNode, _Reader, _Tree
from rbt_cli.interop.btcpp.safe_xml import parse_xml
from rbt_cli.ltm.syntax import is_root, name_problems
from rbt_cli.ltm.writer import format_ltm_file
from rbt_cli.tree.instantiate import PlanNode

# -- from BNodes to LTM nodes --------------------------------------------------------------------------------


@dataclass
class _Entry:
    """One child of an LTM node, with the conditions Algorithm 1 would wrap it in."""

    target: BNode
    pre: list[str] = field(default_factory=list)
    post: list[str] = field(default_factory=list)


def _is_cond(b: BNode) -> bool:
    return b.kind == "condition"


def _conditions_only(b: BNode) -> bool:
    return b.kind == "sequence" and len(b.children) >= 2 and all(_is_cond(c) for c in b.children)


def _shown_name(b: BNode) -> str | None:
    """The name Algorithm 1 would give this node in wrapper names (a leaf's label, a node's name)."""
    if b.kind in ("action", "condition"):
        return b.label
    return b.name


def _unwrap_pre(b: BNode) -> _Entry | None:
    """``Sequence "x preconditions"(C1, ..., x)`` -> x with its preconditions."""
    if b.kind != "sequence" or len(b.children) < 2:
        return None
    *conds, x = b.children
    if not all(_is_cond(c) for c in conds) or _is_cond(x):
        return None
    inner = _shown_name(x)
    if inner is None or b.name != f"{inner} preconditions":
        return None
    return _Entry(x, pre=[c.label for c in conds])


def _goal_labels(b: BNode, strict: bool) -> list[str] | None:
    if _is_cond(b):
        return [b.label]
    if _conditions_only(b) and (not strict or b.name == "goals"):
        return [c.label for c in b.children]
    return None


def _unwrap_goal(b: BNode) -> _Entry | None:
    """``Fallback "x goal"(goal, X)`` -> x with its postconditions (and X's preconditions)."""
    if b.kind != "fallback" or len(b.children) != 2:
        return None
    goal, inner_node = b.children
    post = _goal_labels(goal, strict=True)
    if post is None or _is_cond(inner_node):
        return None
    entry = _unwrap_pre(inner_node) or _Entry(inner_node)
    inner = _shown_name(entry.target)
    if inner is None or b.name != f"{inner} goal":
        return None
    entry.post = post
    return entry


class _Converter:
    """Reverses Algorithm 1 over the trees of one document and writes LTM node objects."""

    def __init__(self, reader: _Reader) -> None:
        self.r = reader
        self.entries: dict[int, list[_Entry]] = {}
        self.names: dict[int, str] = {}
        self.by_name: dict[str, str] = {}  # LTM name -> signature
        self.sig: dict[int, str] = {}
        self.task_of: dict[str, str] = {}  # tree ID -> task name
        self.nodes: dict[str, dict[str, Any]] = {}
        self.owner: dict[str, str] = {}  # LTM name -> tree ID of the file it goes in
        self.order: list[str] = []
        self.reserved: set[str] = set()  # task names, fixed before any other node is named

    def absorb(self, parent: BNode) -> list[_Entry] | None:
        kids, kind, out = parent.children, parent.kind, []
        if kind == "sequence":
            pending: list[BNode] = []
            for k in kids:
                if _is_cond(k):
                    pending.append(k)
                    continue
                entry = None if pending else _unwrap_goal(k)
                entry = entry or _Entry(k)
                entry.pre = [c.label for c in pending] + entry.pre
                pending = []
                out.append(entry)
            if pending:
                self.r.error(
                    pending[0].line,
                    f"<{pending[0].tag} name={pending[0].label!r}> ends a sequence: "
                    "in an LTM a condition is a precondition of the child that follows it",
                )
                return None
            return out
        if kind == "fallback":
            goal: list[str] | None = None
            goal_at = 0
            for k in kids:
                labels = _goal_labels(k, strict=False)
                if labels is not None:
                    if goal is not None:
                        self.r.error(
                            k.line,
                            f"<{k.tag}> follows another goal in a fallback: in an LTM a goal is "
                            "the postcondition of the child that follows it",
                        )
                        return None
                    goal, goal_at = labels, k.line
                    continue
                entry = _unwrap_pre(k) or _Entry(k)
                entry.post = goal or []
                goal = None
                out.append(entry)
            if goal is not None:
                self.r.error(
                    goal_at,
                    "a goal condition ends a fallback: in an LTM a goal is the postcondition "
                    "of the child that follows it",
                )
                return None
            return out
        for k in kids:  # parallel, decorator: no splicing
            if _is_cond(k):
                self.r.error(
                    k.line,
                    f"<{k.tag} name={k.label!r}> directly under <{parent.tag}>: an LTM has no "
                    "condition children, only pre/postconditions of a child",
                )
                return None
            out.append(_unwrap_goal(k) or _unwrap_pre(k) or _Entry(k))
        return out

    def plan(self, trees: list[_Tree]) -> None:
        """Decide, top-down, which composites are LTM nodes and which are folded-in wrappers."""
        for tree in trees:
            if tree.root is None:
                continue
            stack = [tree.root]
            while stack:
                b = stack.pop()
                if id(b) in self.entries:
                    continue
                entries = self.absorb(b)
                if entries is None:
                    continue
                self.entries[id(b)] = entries
                stack.extend(e.target for e in entries if e.target.kind not in ("action", "subtree"))

    def name_all(self, trees: list[_Tree]) -> None:
        known = {t.id for t in trees}
        for tree in trees:
            want = self._task_name(tree)
            name, k = want, 2
            while name in self.reserved:
                name, k = f"{want}_{k}", k + 1
            self.task_of[tree.id] = name
            self.reserved.add(name)
        for tree in trees:
            if tree.root is None or id(tree.root) not in self.entries:
                continue
            for b in self._post_order(tree.root):
                for e in self.entries[id(b)]:
                    if e.target.kind == "subtree" and e.target.label not in known:
                        self.r.error(
                            e.target.line,
                            f"<SubTree ID={e.target.label!r}> names no <BehaviorTree> "
                            f"(trees: {', '.join(sorted(known))})",
                        )
                self._define(b, tree, root=b is tree.root)

    def _post_order(self, top: BNode) -> Iterator[BNode]:
        out: list[BNode] = []
        stack = [top]
        while stack:
            b = stack.pop()
            out.append(b)
            stack.extend(e.target for e in self.entries.get(id(b), []) if id(e.target) in self.entries)
        return reversed(out)

    def _task_name(self, tree: _Tree) -> str:
        own = tree.root.name if tree.root is not None else None
        for candidate in (own, tree.id):
            if candidate and is_root(candidate) and not name_problems(candidate):
                return candidate
        return _valid_name(f"{tree.id}_root")

    def _child_text(self, e: _Entry) -> str:
        t = e.target
        if t.kind == "action":
            return f"A({t.label})"
        if t.kind == "subtree":
            return self.task_of.get(t.label, t.label)
        return self.names[id(t)]

    def _define(self, b: BNode, tree: _Tree, root: bool) -> None:
        entries = self.entries[id(b)]
        children = [self._child_text(e) for e in entries]
        params: list[str] = []
        for i, e in enumerate(entries, start=1):
            for j, label in enumerate(e.pre, start=1):
                params += [_cond_id("C", i, j), label]
            for j, label in enumerate(e.post, start=1):
                params += [_cond_id("G", i, j), label]
        node: dict[str, Any] = {"type": b.kind, "children": children}
        if params:
            node["params"] = params
        if b.policy is not None:
            node["policy"] = b.policy
        if b.decorator is not None:
            node["decorator"] = b.decorator
        signature = json.dumps(node, sort_keys=True)
        if root:
            name = self.task_of[tree.id]
        else:
            want = _valid_name(b.name or b.tag)
            name, k = want, 2
            while name in self.reserved or (name in self.by_name and self.by_name[name] != signature):
                name, k = f"{want}_{k}", k + 1
        self.names[id(b)] = name
        if name in self.by_name:
            return  # the same subtree again: share the node
        self.by_name[name] = signature
        out: dict[str, Any] = {"name": name}
        if root:
            out["description"] = f"Imported from BehaviorTree.CPP XML (<BehaviorTree ID={tree.id!r}>)."
        out.update(node)
        self.nodes[name] = out
        self.owner[name] = tree.id
        self.order.append(name)


def _cond_id(kind: str, i: int, j: int) -> str:
    return f"{kind}_{i}{j}" if i < 10 and j < 10 else f"{kind}_{i}_{j}"


def _valid_name(text: str) -> str:
    """``text`` made a valid LTM node name (braces, slashes, ``..`` and control characters removed)."""
    if not name_problems(text):
        return text
    out = re.sub("[\x00-\x1f\x7f-\x9f{}]", "", text).replace("/", "-").replace("\\", "-")
    out = re.sub(r"\.\.+", ".", out).strip()
    if out.startswith("A(") and out.endswith(")"):
        out = "node " + out
    return out if out and not name_problems(out) else "node"


def _file_name(tree_id: str) -> str:
    stem = re.sub(r"[^A-Za-z0-9_.\-]+", "_", tree_id).strip("._") or "tree"
    return f"{stem}.json"


# -- import -------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class BtcppImport:
    """LTM documents (file name -> JSON bytes), the tasks with their node counts, and warnings."""

    documents: Mapping[str, bytes]
    tasks: tuple[tuple[str, int], ...]
    warnings: tuple[Problem, ...]


def import_btcpp(data: bytes, shown: str, out_name: str = "out/") -> BtcppImport:
    """Convert BT.CPP v4 XML (the subset in :mod:`rbt_cli.interop.btcpp`) into LTM JSON documents.

    Raises :class:`LtmError` naming the line of every unsupported element or attribute; the documents
    are returned only when they form a valid LTM whose tasks instantiate to the XML's trees.
    """
    from rbt_cli.ltm.loader import build_index
    from rbt_cli.tree.instantiate import Instantiator

    reader = _Reader(shown)
    reader.document(parse_xml(data, shown, text_in=MODEL_TEXT))
    conv = _Converter(reader)
    if not reader.errors:
        conv.plan(reader.trees)
    if not reader.errors:
        conv.name_all(reader.trees)
    if reader.errors:
        raise LtmError(reader.errors)
    files: dict[str, list[dict[str, Any]]] = {}
    file_of = {t.id: _file_name(t.id) for t in reader.trees}
    used: dict[str, str] = {}
    for t in reader.trees:  # two tree IDs may sanitise to the same file name
        name, k = file_of[t.id], 2
        while name in used.values():
            name, k = f"{name[:-5]}_{k}.json", k + 1
        used[t.id] = name
    for name in conv.order:
        files.setdefault(used[conv.owner[name]], []).append(conv.nodes[name])
    # conv.order has children before parents; files list each task first, then its parts
    documents = {
        fname: format_ltm_file(nodes[::-1]).encode("utf-8") for fname, nodes in sorted(files.items())
    }
    report = build_index(out_name, [(out_name + f, d) for f, d in documents.items()])
    if report.index is None:
        raise LtmError(
            [Problem(shown, message=f"the converted LTM is invalid: {p.render()}") for p in report.errors]
        )
    inst = Instantiator(report.index, partial=True)
    tasks: list[tuple[str, int]] = []
    roots = {t.id: t.root for t in reader.trees if t.root is not None}
    for t in reader.trees:
        if t.root is None:
            continue
        task = conv.task_of[t.id]
        plan = inst.compile(task)
        mismatch = _compare(plan.root, t.root, roots)
        if mismatch is not None:
            raise LtmError(
                Problem(
                    shown,
                    path=f"line {mismatch}",
                    message="the converted LTM does not instantiate "
                    "to this tree (a bug in rbt's import; please report it)",
                )
            )
        tasks.append((task, plan.nodes))
    return BtcppImport(documents, tuple(tasks), tuple(reader.warnings))


def _compare(plan: PlanNode, tree: BNode, roots: Mapping[str, BNode]) -> int | None:
    """The line of the first XML node whose shape the plan does not reproduce, or None."""
    stack = [(plan, tree)]
    while stack:
        p, b = stack.pop()
        while b.kind == "subtree":
            b = roots[b.label]
        if p.kind != b.kind or len(p.children) != len(b.children):
            return b.line
        if b.kind in ("action", "condition"):
            if p.name != b.label:
                return b.line
            continue
        stack.extend(zip(p.children, b.children, strict=True))
    return None
