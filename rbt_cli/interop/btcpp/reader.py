"""The BT.CPP subset read from parsed XML into BNode trees, each unsupported element refused with its line."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

from rbt_cli.errors import Problem
from rbt_cli.interop.btcpp.common import BTCPP_FORMAT, PATTERN_KEY, RETICK_TAG, is_port_name
from rbt_cli.interop.btcpp.safe_xml import XmlElement
from rbt_cli.ltm.template import placeholders, substitute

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
_MODEL_PARTS = "input_port, output_port, inout_port, description, MetadataFields"


@dataclass
class _Model:
    """A node type declared in ``<TreeNodesModel>``: its input ports (and defaults), rbt's label pattern."""

    tag: str
    line: int
    inputs: dict[str, str | None] = field(default_factory=dict)
    others: list[str] = field(default_factory=list)  # output and inout ports
    pattern: str | None = None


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
        self.models: dict[str, _Model] = {}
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
            self.models[ident] = self._node_model(decl, ident)

    def _node_model(self, decl: XmlElement, ident: str) -> _Model:
        """The ports and the ``rbt_pattern`` metadata of one model; the pattern checked against the ports."""
        model = _Model(decl.tag, decl.line)
        what = f"<{decl.tag} ID={ident!r}>"
        for part in decl.children:
            if part.tag in ("input_port", "output_port", "inout_port"):
                port = part.attrs.get("name")
                if not port:
                    self.error(part, f"<{part.tag}> of {what} needs a name")
                elif part.tag == "input_port":
                    model.inputs[port] = part.attrs.get("default")
                else:
                    model.others.append(port)
                if port and not is_port_name(port):
                    self.error(part, f"{port!r} of {what} is not a BT.CPP port name")
            elif part.tag == "MetadataFields":
                for field_ in part.children:
                    if field_.tag != "Metadata":
                        self.error(field_, f"<{field_.tag}> in <MetadataFields> of {what} is not <Metadata>")
                    elif PATTERN_KEY in field_.attrs:
                        model.pattern = field_.attrs[PATTERN_KEY]
            elif part.tag != "description":
                self.error(part, f"<{part.tag}> is not part of a node model ({_MODEL_PARTS})")
        if model.pattern is None:
            return model
        if decl.tag not in ("Action", "Condition"):
            self.error(decl, f"{what} has an {PATTERN_KEY}, which only an Action or a Condition can have")
            model.pattern = None
            return model
        wanted, have = set(placeholders(model.pattern)), set(model.inputs)
        if wanted != have or model.others:
            missing = ", ".join(sorted(wanted - have)) or "none"
            extra = ", ".join(sorted((have - wanted) | set(model.others))) or "none"
            self.error(
                decl,
                f"the ports of {what} do not fit its {PATTERN_KEY}={model.pattern!r}: an input port per "
                f"placeholder and no other (missing: {missing}; not in the pattern: {extra})",
            )
            model.pattern = None
        return model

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
            kind_: Literal["action", "condition"] = "action" if tag == "Action" else "condition"
            model = self.models.get(el.attrs.get("ID", ""))
            if model is not None and model.pattern is not None:
                return self._typed(el, kind_, model, model.pattern, ("ID",))
            if not self._attrs(el, ("ID", "name"), ("ID",)):
                return None
            return self._leaf(el, kind_, name or el.attrs["ID"])
        kind = self.declared.get(tag)
        if kind in ("Action", "Condition"):
            kind_ = "action" if kind == "Action" else "condition"
            model = self.models[tag]
            if model.pattern is not None:
                return self._typed(el, kind_, model, model.pattern)
            ports = [k for k in el.attrs if k in model.inputs]
            if ports:
                self.error(
                    el,
                    f"{el.describe()} sets the port {ports[0]!r}, but the model of {tag!r} has no "
                    f'<Metadata {PATTERN_KEY}="..."/>: rbt needs the label pattern to read ports '
                    f'(e.g. {PATTERN_KEY}="{tag.lower()} {{{ports[0]}}}"), or the label as name="..."',
                )
                return None
            if not self._attrs(el, ("name",)):
                return None
            return self._leaf(el, kind_, name or tag)
        if kind is not None:
            self.error(
                el,
                f"{el.describe()} is a custom {kind} node declared in <TreeNodesModel>; rbt cannot "
                "know its semantics (supported: " + _SUPPORTED + ")",
            )
            return None
        self.error(el, f"{el.describe()} is not in the supported BT.CPP subset ({_SUPPORTED})")
        return None

    def _typed(
        self,
        el: XmlElement,
        kind: Literal["action", "condition"],
        model: _Model,
        pattern: str,
        extra: tuple[str, ...] = (),
    ) -> BNode | None:
        """A leaf of a pattern type (``pattern``: its model's): the pattern with the port values put in."""
        if not self._attrs(el, ("name", *extra, *model.inputs), extra):
            return None
        values: dict[str, str] = {}
        for port, default in model.inputs.items():
            value = el.attrs.get(port, default)
            if value is None:
                self.error(
                    el,
                    f"{el.describe()} needs the port {port!r} (its type's {PATTERN_KEY} is {pattern!r})",
                )
                return None
            values[port] = value
        return self._leaf(el, kind, substitute(pattern, values))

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
