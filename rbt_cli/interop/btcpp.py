"""BehaviorTree.CPP v4 XML: export an instantiated plan, import the BT.CPP subset back into LTM JSON.

Export (:func:`export_btcpp`) writes the *instantiated* plan of one task, Algorithm 1's pre- and
postcondition wrappers included, fully inlined into one ``<BehaviorTree ID="task">``: a task reused as a
child is inlined too, because each use binds it differently and BT.CPP node names are static text.
So the XML has exactly the plan's node count, plus the re-tick wrappers described below.

Mapping (rbt -> BT.CPP v4):

=====================  ==========================================================================
sequence / fallback    ``ReactiveSequence`` / ``ReactiveFallback``: rbt's composites are memoryless and
                       re-evaluate from the left every tick; BT.CPP's plain ``Sequence`` / ``Fallback``
                       resume at the running child instead.
parallel               ``Parallel success_count=M failure_count=F``: M = n for ``all``, 1 for ``one``,
                       M for an integer policy; F = 1 for ``all`` and ``one`` (py_trees fails on any
                       failure), n - M + 1 for an integer policy (Table I's counts).
                       BT.CPP's ``Parallel`` never re-ticks a child that has completed until the
                       parallel itself completes -- the trap of py_trees' ``synchronise=True``: under it
                       ``parallel_1`` would stop ticking the execute-subtree slot after its first
                       SUCCESS. So every child of a parallel whose success count is above 1 is wrapped in
                       ``KeepRunningUntilFailure name="re-tick"``: it turns the child's SUCCESS into
                       RUNNING (and resets the child), so the child is ticked again on every tick, and
                       FAILURE still fails the parallel. Exact for ``parallel_1`` (its Emphasizer is
                       always RUNNING, so it never succeeds in either engine); the one difference is that
                       a wrapped parallel can never succeed, where rbt's succeeds on a tick on which
                       enough children succeed together. ``retick=False`` writes the plain ``Parallel``.
inverter               ``Inverter``
retry                  ``RetryUntilSuccessful num_attempts`` (BT.CPP retries within the same tick)
timeout                ``Timeout msec`` -- wall-clock milliseconds in BT.CPP, sim-time seconds in rbt
success_is_failure     ``ForceFailure``;  failure_is_success: ``ForceSuccess``
action / condition     ``<Pick_b_box name="pick b_box"/>`` (v4's compact form): ``name`` is the exact
                       label (what Groot2 shows, and what import reads back); the tag is the node ID,
                       the label made a C++-style identifier (runs of other characters become ``_``,
                       first letter upper case, ``_2``... on collisions and on BT.CPP's own node
                       names), one per distinct label, declared as ``<Action>`` or ``<Condition>`` in
                       ``<TreeNodesModel>`` so a BT.CPP user registers one node type per leaf. (BT.CPP
                       4.8 rejects the explicit ``<Condition ID=...>`` form under ReactiveSequence.)
=====================  ==========================================================================

Import (:func:`import_btcpp`) reads ``Sequence``/``ReactiveSequence``/``Fallback``/``ReactiveFallback``/
``Parallel``, ``Inverter``/``RetryUntilSuccessful``/``Timeout``/``ForceSuccess``/``ForceFailure``,
``SubTree``, ``Action``/``Condition`` leaves and leaves declared in ``<TreeNodesModel>``; it strips the
re-tick wrappers directly under a ``Parallel``. It reverses Algorithm 1: conditions become the
pre/postconditions of the child they guard, and the wrappers export wrote (``x goal``,
``x preconditions``, ``goals``) fold back into their parent's ``params``. Anything else is refused with
its line; the result is checked with the LTM validator, and each task is instantiated again and
compared with the XML, before anything is written.
"""

from __future__ import annotations

import json
import re
import xml.parsers.expat
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

from rbt_cli.errors import InstantiationError, LtmError, Problem
from rbt_cli.ltm.model import DecoratorSpec
from rbt_cli.ltm.syntax import is_root, name_problems
from rbt_cli.tree.instantiate import Plan, PlanNode

BTCPP_FORMAT = "4"
RETICK_TAG = "KeepRunningUntilFailure"
RETICK_NAME = "re-tick"
#: XML nesting deeper than this is refused (the LTM allows 256 levels; a plan adds wrappers).
MAX_XML_DEPTH = 2048

#: Node IDs BehaviorTree.CPP 4.x registers itself, and its XML's own tags: no leaf ID may be one of them.
BUILTIN_NODES = frozenset(
    [
        "AlwaysSuccess",
        "AlwaysFailure",
        "Script",
        "ScriptCondition",
        "SetBlackboard",
        "UnsetBlackboard",
        "Sleep",
        "WasEntryUpdated",
        "SubTree",
        "Sequence",
        "SequenceWithMemory",
        "ReactiveSequence",
        "Fallback",
        "ReactiveFallback",
        "Parallel",
        "ParallelAll",
        "IfThenElse",
        "WhileDoElse",
        "Switch2",
        "Switch3",
        "Switch4",
        "Switch5",
        "Switch6",
        "ManualSelector",
        "TryCatch",
        "Inverter",
        "RetryUntilSuccessful",
        "KeepRunningUntilFailure",
        "Repeat",
        "Timeout",
        "Delay",
        "ForceSuccess",
        "ForceFailure",
        "RunOnce",
        "Precondition",
        "SkipUnlessUpdated",
        "WaitValueUpdate",
        "LoopInt",
        "LoopBool",
        "LoopDouble",
        "LoopString",
        "EntryUpdatedAction",
        "EntryUpdatedDecorator",
        "Action",
        "Condition",
        "Control",
        "Decorator",
        "root",
        "BehaviorTree",
        "TreeNodesModel",
        "include",
    ]
)

# XML 1.0 allows only these characters (tab, newline, carriage return and the printable ranges).
_XML_BAD = re.compile("[^\t\n\r\x20-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")
_NOT_ID = re.compile(r"[^A-Za-z0-9_]+")


# -- export ------------------------------------------------------------------------------------------------


def leaf_id(label: str) -> str:
    """A BT.CPP/C++-style identifier for a leaf label: ``pick b_box`` -> ``Pick_b_box``.

    Runs of characters other than ``[A-Za-z0-9_]`` become one ``_``; leading/trailing ``_`` go; a
    leading digit gets an ``N`` in front; the first letter is made upper case; empty becomes ``Leaf``.
    """
    text = re.sub("_+", "_", _NOT_ID.sub("_", label)).strip("_") or "Leaf"
    if text[0].isdigit():
        text = "N" + text
    return text[0].upper() + text[1:]


def _attr(value: str) -> str:
    out = value.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;").replace('"', "&quot;")
    return out.replace("\n", "&#10;").replace("\r", "&#13;").replace("\t", "&#9;")


def _comment(text: str) -> str:
    # "--" may not appear inside an XML comment
    return "<!-- " + re.sub("-(?=-)", "- ", text).rstrip("-") + " -->"


@dataclass(frozen=True)
class BtcppExport:
    """The XML text, the plan's node count, and how many re-tick wrappers were added to it."""

    text: str
    nodes: int
    wrappers: int
    ids: Mapping[tuple[str, str], str]  # (kind, label) -> leaf ID

    @property
    def xml_nodes(self) -> int:
        return self.nodes + self.wrappers


def parallel_counts(policy: object, n: int) -> tuple[int, int]:
    """``(success_count, failure_count)`` of BT.CPP's Parallel for an rbt parallel policy."""
    if policy in (None, "all") or policy == n:
        return n, 1
    if policy in ("one", 1):
        return 1, 1
    if isinstance(policy, int) and 1 <= policy <= n:
        return policy, n - policy + 1
    raise InstantiationError(f"unknown parallel policy {policy!r}")


def _decorator_tag(spec: DecoratorSpec | None) -> tuple[str, dict[str, str]]:
    kind = spec.kind if spec else "inverter"
    args = dict(spec.args) if spec else {}
    if kind == "inverter":
        return "Inverter", {}
    if kind == "retry":
        return "RetryUntilSuccessful", {"num_attempts": str(int(args.get("attempts", 1)))}
    if kind == "timeout":
        return "Timeout", {"msec": str(max(1, round(float(args.get("seconds", 1.0)) * 1000)))}
    if kind == "success_is_failure":
        return "ForceFailure", {}
    if kind == "failure_is_success":
        return "ForceSuccess", {}
    raise InstantiationError(f"decorator kind {kind!r} has no BehaviorTree.CPP equivalent")


def _check_text(text: str, what: str) -> str:
    bad = _XML_BAD.search(text)
    if bad is not None:
        raise InstantiationError(
            f"{what} {text!r} holds the character U+{ord(bad.group()):04X}, which XML 1.0 cannot carry"
        )
    return text


def export_btcpp(plan: Plan, *, retick: bool = True, command: str | None = None) -> BtcppExport:
    """The BT.CPP v4 XML of ``plan`` (see the module docstring for the mapping).

    ``retick=False`` writes BT.CPP's plain ``Parallel`` without re-tick wrappers (to show the trap).
    ``command`` goes into the leading comment (e.g. ``rbt show rbt_root``).
    """
    ids: dict[tuple[str, str], str] = {}
    taken: set[str] = set(BUILTIN_NODES)
    lines: list[str] = []
    wrappers = 0
    # iterative: a plan may be hundreds of levels deep
    stack: list[tuple[PlanNode, int, bool, bool]] = [(plan.root, 2, False, False)]
    while stack:
        node, depth, closing, wrapped = stack.pop()
        pad = "  " * depth
        if closing:
            tag = _composite_tag(node)[0]
            lines.append(f"{pad}</{tag}>")
            if wrapped:
                lines.append(f"{'  ' * (depth - 1)}</{RETICK_TAG}>")
            continue
        if wrapped:
            lines.append(f'{"  " * (depth - 1)}<{RETICK_TAG} name="{RETICK_NAME}">')
        name = _attr(_check_text(node.name, "the name"))
        if node.kind in ("action", "condition"):
            key = (node.kind, node.name)
            if key not in ids:
                base = leaf_id(node.name)
                candidate, k = base, 2
                while candidate in taken:
                    candidate, k = f"{base}_{k}", k + 1
                ids[key] = candidate
                taken.add(candidate)
            lines.append(f'{pad}<{ids[key]} name="{name}"/>')
            if wrapped:
                lines.append(f"{'  ' * (depth - 1)}</{RETICK_TAG}>")
            continue
        tag, extra = _composite_tag(node)
        attrs = "".join(f' {k}="{v}"' for k, v in extra.items())
        lines.append(f'{pad}<{tag} name="{name}"{attrs}>')
        stack.append((node, depth, True, wrapped))
        wrap_children = (
            retick and node.kind == "parallel" and parallel_counts(node.policy, len(node.children))[0] > 1
        )
        step = 2 if wrap_children else 1
        for child in reversed(node.children):
            stack.append((child, depth + step, False, wrap_children))
        if wrap_children:
            wrappers += len(node.children)
    model = [
        f'    <{"Action" if kind == "action" else "Condition"} ID="{leaf}"/>'
        for (kind, _), leaf in ids.items()
    ]
    task = _attr(_check_text(plan.task, "the task name"))
    head = command or f"rbt show {plan.task}"
    note = f"{head}: {plan.nodes} nodes"
    if wrappers:
        note += (
            f" + {wrappers} KeepRunningUntilFailure re-tick wrappers"
            " (BT.CPP's Parallel skips finished children)"
        )
    text = "\n".join(
        [
            '<?xml version="1.0" encoding="UTF-8"?>',
            _comment(_check_text(note, "the command")),
            f'<root BTCPP_format="{BTCPP_FORMAT}" main_tree_to_execute="{task}">',
            f'  <BehaviorTree ID="{task}">',
            *lines,
            "  </BehaviorTree>",
            "  <TreeNodesModel>",
            *model,
            "  </TreeNodesModel>",
            "</root>",
            "",
        ]
    )
    return BtcppExport(text, plan.nodes, wrappers, dict(ids))


def _composite_tag(node: PlanNode) -> tuple[str, dict[str, str]]:
    if node.kind == "sequence":
        return "ReactiveSequence", {}
    if node.kind == "fallback":
        return "ReactiveFallback", {}
    if node.kind == "parallel":
        ok, fail = parallel_counts(node.policy, len(node.children))
        return "Parallel", {"success_count": str(ok), "failure_count": str(fail)}
    return _decorator_tag(node.decorator)


# -- reading XML with lines ---------------------------------------------------------------------------------


@dataclass
class XmlElement:
    """One element of the document, with where it starts (1-based line and column)."""

    tag: str
    attrs: dict[str, str]
    line: int
    column: int
    children: list[XmlElement] = field(default_factory=list)

    def describe(self) -> str:
        name = self.attrs.get("name") or self.attrs.get("ID")
        return f"<{self.tag} name={name!r}>" if name else f"<{self.tag}>"


class _Refused(Exception):
    def __init__(self, line: int, column: int, message: str) -> None:
        super().__init__(message)
        self.line, self.column, self.message = line, column, message


def parse_xml(data: bytes, shown: str) -> XmlElement:
    """Parse ``data`` with expat, keeping each element's line; DTDs and entities are refused.

    Raises :class:`LtmError` with the line and column of the first problem; never an ExpatError.
    """
    parser = xml.parsers.expat.ParserCreate()
    parser.SetParamEntityParsing(xml.parsers.expat.XML_PARAM_ENTITY_PARSING_NEVER)
    top: list[XmlElement] = []
    open_: list[XmlElement] = []

    def where() -> tuple[int, int]:
        return parser.CurrentLineNumber, parser.CurrentColumnNumber + 1

    def start(tag: str, attrs: dict[str, str]) -> None:
        line, column = where()
        element = XmlElement(tag, dict(attrs), line, column)
        if len(open_) >= MAX_XML_DEPTH:
            raise _Refused(line, column, f"elements are nested deeper than {MAX_XML_DEPTH} levels")
        (open_[-1].children if open_ else top).append(element)
        open_.append(element)

    def end(tag: str) -> None:
        open_.pop()

    def text(data: str) -> None:
        if data.strip() and open_:
            line, column = where()
            raise _Refused(line, column, f"unexpected text {data.strip()[:40]!r} inside <{open_[-1].tag}>")

    def doctype(*_: Any) -> None:
        raise _Refused(*where(), "a DOCTYPE is not supported (BT.CPP files have none)")

    def entity(*_: Any) -> None:
        raise _Refused(*where(), "entity declarations are not supported")

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.CharacterDataHandler = text
    parser.StartDoctypeDeclHandler = doctype
    parser.EntityDeclHandler = entity
    try:
        parser.Parse(data, True)
    except xml.parsers.expat.ExpatError as e:
        message = xml.parsers.expat.errors.messages.get(e.code, str(e))
        raise LtmError(
            Problem(shown, path=f"line {e.lineno}, column {e.offset + 1}", message=f"invalid XML: {message}")
        ) from None
    except _Refused as e:
        raise LtmError(Problem(shown, path=f"line {e.line}, column {e.column}", message=e.message)) from None
    if not top:  # expat reports "no element found" itself; stay total
        raise LtmError(Problem(shown, message="invalid XML: no element found"))
    return top[0]


# -- the BT.CPP subset as a tree -----------------------------------------------------------------------------

BKind = Literal["sequence", "fallback", "parallel", "decorator", "action", "condition", "subtree"]

CONTROLS: Mapping[str, BKind] = {
    "Sequence": "sequence",
    "ReactiveSequence": "sequence",
    "Fallback": "fallback",
    "ReactiveFallback": "fallback",
    "Parallel": "parallel",
}
DECORATORS: Mapping[str, tuple[str, ...]] = {
    "Inverter": (),
    "RetryUntilSuccessful": ("num_attempts",),
    "Timeout": ("msec",),
    "ForceSuccess": (),
    "ForceFailure": (),
}
_SUPPORTED = (
    "Sequence, ReactiveSequence, Fallback, ReactiveFallback, Parallel, Inverter, RetryUntilSuccessful, "
    "Timeout, ForceSuccess, ForceFailure, SubTree, Action, Condition and leaves declared in <TreeNodesModel>"
)


@dataclass
class BNode:
    """One node of a BehaviorTree in the subset, before it becomes LTM nodes."""

    kind: BKind
    tag: str
    line: int
    name: str | None
    children: list[BNode] = field(default_factory=list)
    label: str = ""  # a leaf's label; a SubTree's ID
    policy: str | int | None = None
    decorator: str | dict[str, Any] | None = None


@dataclass
class _Tree:
    id: str
    line: int
    root: BNode | None


class _Reader:
    """Turns the parsed document into :class:`BNode` trees, collecting every problem with its line."""

    def __init__(self, shown: str) -> None:
        self.shown = shown
        self.errors: list[Problem] = []
        self.warnings: list[Problem] = []
        self.declared: dict[str, str] = {}  # TreeNodesModel ID -> Action | Condition | Control | ...
        self.trees: list[_Tree] = []
        self.main: str | None = None
        self._noted: set[str] = set()

    def error(self, el: XmlElement | int, message: str) -> None:
        line = el if isinstance(el, int) else el.line
        self.errors.append(Problem(self.shown, path=f"line {line}", message=message))

    def warn(self, el: XmlElement, message: str) -> None:
        self.warnings.append(Problem(self.shown, path=f"line {el.line}", message=message, severity="warning"))

    def _attrs(self, el: XmlElement, allowed: tuple[str, ...], required: tuple[str, ...] = ()) -> bool:
        ok = True
        for key in el.attrs:
            if key not in allowed:
                self.error(
                    el,
                    f"attribute {key!r} of {el.describe()} is not supported"
                    + (f" (allowed: {', '.join(allowed)})" if allowed else " (it takes none)"),
                )
                ok = False
        for key in required:
            if key not in el.attrs:
                self.error(el, f"{el.describe()} needs the attribute {key!r}")
                ok = False
        return ok

    def document(self, root: XmlElement) -> None:
        if root.tag != "root":
            self.error(root, f"the document element is <{root.tag}>; a BT.CPP file starts with <root>")
            return
        self._attrs(root, ("BTCPP_format", "main_tree_to_execute"))
        fmt = root.attrs.get("BTCPP_format")
        if fmt is None:
            self.warn(root, '<root> has no BTCPP_format; read as BTCPP_format="4"')
        elif fmt != BTCPP_FORMAT:
            self.error(root, f'BTCPP_format="{fmt}" is not supported: only version 4 files are read')
        self.main = root.attrs.get("main_tree_to_execute")
        for child in root.children:
            if child.tag == "TreeNodesModel":
                self._model(child)
        for child in root.children:
            if child.tag == "BehaviorTree":
                self._tree(child)
            elif child.tag != "TreeNodesModel":
                self.error(
                    child,
                    f"<{child.tag}> is not supported at the top level (only <BehaviorTree> and "
                    "<TreeNodesModel>)",
                )
        ids = [t.id for t in self.trees]
        if not ids and not self.errors:
            self.error(root, "the file holds no <BehaviorTree>")
        if self.main is not None and ids and self.main not in ids:
            self.error(
                root, f"main_tree_to_execute={self.main!r} names no <BehaviorTree> (trees: {', '.join(ids)})"
            )

    def _model(self, el: XmlElement) -> None:
        self._attrs(el, ())
        for decl in el.children:
            if decl.tag not in ("Action", "Condition", "Control", "Decorator", "SubTree"):
                self.error(
                    decl, f"<{decl.tag}> is not a node model (Action, Condition, Control, Decorator, SubTree)"
                )
                continue
            ident = decl.attrs.get("ID")
            if not ident:
                self.error(decl, f"<{decl.tag}> in <TreeNodesModel> needs an ID")
                continue
            self.declared[ident] = decl.tag

    def _tree(self, el: XmlElement) -> None:
        self._attrs(el, ("ID", "_fullpath", "_description"), ("ID",))
        ident = el.attrs.get("ID", "")
        if any(t.id == ident for t in self.trees):
            self.error(el, f"a second <BehaviorTree ID={ident!r}>; tree IDs are unique")
            return
        if len(el.children) != 1:
            self.error(
                el, f"<BehaviorTree ID={ident!r}> must hold exactly one root node, not {len(el.children)}"
            )
            self.trees.append(_Tree(ident, el.line, None))
            return
        root = self._node(el.children[0])
        if root is not None and root.kind in ("action", "condition", "subtree"):
            self.error(
                el.children[0],
                f"the root of <BehaviorTree ID={ident!r}> is a leaf ({el.children[0].describe()}); "
                "an LTM task is a control node or a decorator",
            )
            root = None
        self.trees.append(_Tree(ident, el.line, root))

    def _node(self, top: XmlElement) -> BNode | None:
        """Convert one element and its subtree (iteratively: trees may be deep)."""
        made: dict[int, BNode | None] = {}
        stack: list[tuple[XmlElement, bool, bool]] = [(top, False, False)]
        while stack:
            el, done, under_parallel = stack.pop()
            if not done:
                stack.append((el, True, under_parallel))
                for child in reversed(el.children):
                    stack.append((child, False, el.tag == "Parallel"))
                continue
            kids = [made.pop(id(c)) for c in el.children]
            made[id(el)] = self._one(el, kids, under_parallel)
        return made[id(top)]

    def _one(self, el: XmlElement, kids: list[BNode | None], under_parallel: bool) -> BNode | None:
        tag, name = el.tag, el.attrs.get("name")
        good = [k for k in kids if k is not None]
        broken = len(good) != len(kids)
        if tag in CONTROLS:
            allowed = ("name", "success_count", "failure_count") if tag == "Parallel" else ("name",)
            if not self._attrs(el, allowed) or broken:
                return None
            if not good:
                self.error(el, f"{el.describe()} has no children")
                return None
            if tag in ("Sequence", "Fallback") and tag not in self._noted:
                self._noted.add(tag)
                self.warn(
                    el,
                    f"<{tag}> read as a memoryless {CONTROLS[tag]} (rbt composites re-evaluate from the "
                    f"left every tick, like Reactive{tag}); the export writes Reactive{tag}",
                )
            node = BNode(CONTROLS[tag], tag, el.line, name, good)
            if tag == "Parallel":
                ok, node.policy = self._policy(el, len(good))
                if not ok:
                    return None
            return node
        if tag in DECORATORS:
            if not self._attrs(el, ("name", *DECORATORS[tag]), DECORATORS[tag]) or broken:
                return None
            if len(good) != 1:
                self.error(el, f"{el.describe()} is a decorator: it needs exactly one child, not {len(good)}")
                return None
            spec = self._decorator(el)
            if spec is None:
                return None
            return BNode("decorator", tag, el.line, name, good, decorator=spec)
        if tag == RETICK_TAG:
            if not under_parallel:
                self.error(
                    el,
                    f"{el.describe()} is supported only directly under a <Parallel>, as the "
                    "re-tick wrapper rbt's export writes",
                )
                return None
            if not self._attrs(el, ("name",)) or broken:
                return None
            if len(good) != 1:
                self.error(el, f"{el.describe()} needs exactly one child, not {len(good)}")
                return None
            return good[0]  # stripped: rbt's parallels re-tick every child by themselves
        if tag == "SubTree":
            if not self._attrs(el, ("ID", "name"), ("ID",)):
                return None
            if el.children:
                self.error(el, f"{el.describe()} must be empty")
                return None
            return BNode("subtree", tag, el.line, name, label=el.attrs["ID"])
        if tag in ("Action", "Condition"):
            if not self._attrs(el, ("ID", "name"), ("ID",)):
                return None
            return self._leaf(el, "action" if tag == "Action" else "condition", name or el.attrs["ID"])
        kind = self.declared.get(tag)
        if kind in ("Action", "Condition"):
            if not self._attrs(el, ("name",)):
                return None
            return self._leaf(el, "action" if kind == "Action" else "condition", name or tag)
        if kind is not None:
            self.error(
                el,
                f"{el.describe()} is a custom {kind} node declared in <TreeNodesModel>; rbt cannot "
                "know its semantics (supported: " + _SUPPORTED + ")",
            )
            return None
        self.error(el, f"{el.describe()} is not in the supported BT.CPP subset ({_SUPPORTED})")
        return None

    def _leaf(self, el: XmlElement, kind: Literal["action", "condition"], label: str) -> BNode | None:
        if el.children:
            self.error(el, f"{el.describe()} is a leaf and must not have children")
            return None
        if not label.strip():
            self.error(el, f"{el.describe()} has a blank label")
            return None
        return BNode(kind, el.tag, el.line, el.attrs.get("name"), label=label)

    def _int(self, el: XmlElement, key: str, default: int | None = None) -> int | None:
        raw = el.attrs.get(key)
        if raw is None:
            return default
        try:
            return int(raw.strip())
        except ValueError:
            self.error(
                el,
                f"{key}={raw!r} of {el.describe()} must be an integer (blackboard references "
                "such as {x} are not supported)",
            )
            return None

    def _policy(self, el: XmlElement, n: int) -> tuple[bool, str | int | None]:
        """``(readable, policy)``: the LTM policy of a Parallel (None for all) from its two counts."""
        ok = self._int(el, "success_count", -1)
        fail = self._int(el, "failure_count", 1)
        if ok is None or fail is None:
            return False, None
        m = n + ok + 1 if ok < 0 else ok  # BT.CPP: -1 means all children
        f = n + fail + 1 if fail < 0 else fail
        if not 1 <= m <= n:
            self.error(el, f"success_count={ok} of {el.describe()} does not fit its {n} children")
            return False, None
        policy: str | int | None = None if m == n else ("one" if m == 1 else m)
        expected = 1 if m in (1, n) else n - m + 1
        if f != expected:
            self.error(
                el,
                f"failure_count={fail} of {el.describe()} has no LTM form: an rbt parallel that "
                f"succeeds with {m} of {n} children fails after {expected} failure(s)",
            )
            return False, None
        return True, policy

    def _decorator(self, el: XmlElement) -> str | dict[str, Any] | None:
        tag = el.tag
        if tag == "Inverter":
            return "inverter"
        if tag == "ForceSuccess":
            return "failure_is_success"
        if tag == "ForceFailure":
            return "success_is_failure"
        if tag == "RetryUntilSuccessful":
            n = self._int(el, "num_attempts")
            if n is None:
                return None
            if n < 1:
                self.error(
                    el,
                    f"num_attempts={n} of {el.describe()}: rbt's retry needs at least 1 attempt "
                    "(BT.CPP's -1, retry forever, has no LTM form)",
                )
                return None
            return {"kind": "retry", "attempts": n}
        ms = self._int(el, "msec")
        if ms is None:
            return None
        if ms <= 0:
            self.error(el, f"msec={ms} of {el.describe()} must be > 0")
            return None
        self.warn(
            el,
            f"{el.describe()}: msec={ms} read as {ms / 1000:g} s of simulated time (BT.CPP's Timeout "
            "counts wall-clock time)",
        )
        return {"kind": "timeout", "seconds": ms / 1000}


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
    """Convert BT.CPP v4 XML (the subset in the module docstring) into LTM JSON documents.

    Raises :class:`LtmError` naming the line of every unsupported element or attribute; the documents
    are returned only when they form a valid LTM whose tasks instantiate to the XML's trees.
    """
    from rbt_cli.ltm.loader import build_index
    from rbt_cli.tree.instantiate import Instantiator

    reader = _Reader(shown)
    reader.document(parse_xml(data, shown))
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
    documents = {fname: format_nodes(nodes[::-1]) for fname, nodes in sorted(files.items())}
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


def format_nodes(nodes: list[dict[str, Any]]) -> bytes:
    """LTM node objects as a JSON array in the shipped files' layout: one key per line, lists inline."""
    parts = []
    for node in nodes:
        fields = ",\n".join(
            f"    {json.dumps(k)}: {json.dumps(v, ensure_ascii=False)}" for k, v in node.items()
        )
        parts.append("  {\n" + fields + "\n  }")
    return ("[\n" + ",\n".join(parts) + "\n]\n").encode("utf-8")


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
