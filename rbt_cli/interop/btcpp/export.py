"""The export: an instantiated plan written as BT.CPP v4 XML (the mapping is in the package docstring)."""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

from rbt_cli.errors import InstantiationError
from rbt_cli.interop.btcpp.common import (
    BTCPP_FORMAT,
    BUILTIN_NODES,
    PATTERN_KEY,
    PORT_TYPE,
    RETICK_NAME,
    RETICK_TAG,
    is_port_name,
)
from rbt_cli.ltm.model import DecoratorSpec
from rbt_cli.ltm.template import PLACEHOLDER, compile_pattern, placeholders, substitute
from rbt_cli.tree.instantiate import Plan, PlanNode

# XML 1.0 allows only these characters (tab, newline, carriage return and the printable ranges).
_XML_BAD = re.compile("[^\t\n\r\x20-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")
_NOT_ID = re.compile(r"[^A-Za-z0-9_]+")


def leaf_id(label: str) -> str:
    """A BT.CPP/C++-style identifier for a leaf label: ``pick b_box`` -> ``Pick_b_box``.

    Runs of characters other than ``[A-Za-z0-9_]`` become one ``_``; leading/trailing ``_`` go; a
    leading digit gets an ``N`` in front; the first letter is made upper case; empty becomes ``Leaf``.
    """
    text = re.sub("_+", "_", _NOT_ID.sub("_", label)).strip("_") or "Leaf"
    if text[0].isdigit():
        text = "N" + text
    return text[0].upper() + text[1:]


_WORD = re.compile(r"<=|>=|==|!=|[<>=]|[A-Za-z0-9]+")
_OPERATORS = {
    "<=": "LessOrEqual",
    ">=": "GreaterOrEqual",
    "==": "Equal",
    "!=": "NotEqual",
    "<": "Less",
    ">": "Greater",
    "=": "Equal",
}


def _words(pattern: str) -> tuple[list[str], list[str]]:
    """``(literal words, all words)`` of a pattern, capitalised; placeholder names are in the second only."""
    literal: list[str] = []
    every: list[str] = []
    pos = 0
    for m in [*PLACEHOLDER.finditer(pattern), None]:
        text = pattern[pos : m.start() if m else len(pattern)]
        found = [_OPERATORS.get(w, w[0].upper() + w[1:]) for w in _WORD.findall(text)]
        literal += found
        every += found
        if m is not None:
            if m.group(1):
                every += [w[0].upper() + w[1:] for w in _WORD.findall(m.group(1))]
            pos = m.end()
    return literal, every


def pattern_id(pattern: str, taken: Iterable[str] = ()) -> str:
    """The BT.CPP node type of a label pattern: ``pick {obj}`` -> ``Pick``, ``{obj} placed`` -> ``Placed``.

    The pattern's literal words, each capitalised and joined (CamelCase); comparison operators become
    words (``d({a}) <= d({b})`` -> ``DLessOrEqualD``); other characters go. If that is empty or in
    ``taken`` (or one of BT.CPP's own node names), the placeholder names join in, in place
    (``{obj} placed`` -> ``ObjPlaced``); if that is taken too, ``2``, ``3``... follow it. A leading digit
    gets an ``N`` in front.
    """
    used = set(taken) | BUILTIN_NODES
    literal, every = _words(pattern)

    def ident(words: list[str]) -> str:
        text = "".join(words)
        return "N" + text if text[:1].isdigit() else text

    first, second = ident(literal), ident(every) or "Leaf"
    if first and first not in used:
        return first
    candidate, k = second, 2
    while candidate in used:
        candidate, k = f"{second}{k}", k + 1
    return candidate


@dataclass(frozen=True)
class LeafType:
    """A node type written for a label pattern: its kind, the pattern, and its input ports (placeholders)."""

    kind: str
    pattern: str
    ports: tuple[str, ...]


def _typable(pattern: str) -> bool:
    """Whether a pattern can be a BT.CPP node type: each placeholder a valid port name, used once."""
    names = [m.group(1) for m in PLACEHOLDER.finditer(pattern) if m.group(1)]
    return len(set(names)) == len(names) and all(is_port_name(n) for n in names)


class _Typer:
    """Matches leaf labels to the typed patterns (the most literal text wins, then the first given)."""

    def __init__(self, patterns: Iterable[tuple[str, str]]) -> None:
        self.types: dict[str, LeafType] = {}
        self.by_kind: dict[str, list[tuple[int, int, str, re.Pattern[str]]]] = {}
        seen: set[tuple[str, str]] = set()
        for order, (kind, pattern) in enumerate(patterns):
            if kind not in ("action", "condition") or (kind, pattern) in seen or not _typable(pattern):
                continue
            seen.add((kind, pattern))
            ident = pattern_id(pattern, self.types)
            self.types[ident] = LeafType(kind, pattern, placeholders(pattern))
            literal = len(PLACEHOLDER.sub("", pattern))
            self.by_kind.setdefault(kind, []).append((-literal, order, ident, compile_pattern(pattern)))
        for entries in self.by_kind.values():
            entries.sort(key=lambda e: e[:2])

    def match(self, kind: str, label: str) -> tuple[str, dict[str, str]] | None:
        """``(node type, port values)`` of the first pattern that gives back exactly ``label``."""
        for _, _, ident, regex in self.by_kind.get(kind, ()):
            m = regex.match(label)
            if m is None:
                continue
            values = m.groupdict()
            if substitute(self.types[ident].pattern, values) == label:
                return ident, values
        return None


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
    ids: Mapping[tuple[str, str], str]  # (kind, label) -> leaf ID (a pattern's type, or the label's own)
    types: Mapping[str, LeafType] = field(default_factory=dict)  # the pattern types used, by ID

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


def export_btcpp(
    plan: Plan,
    *,
    retick: bool = True,
    command: str | None = None,
    patterns: Iterable[tuple[str, str]] = (),
) -> BtcppExport:
    """The BT.CPP v4 XML of ``plan`` (see :mod:`rbt_cli.interop.btcpp` for the mapping).

    ``retick=False`` writes BT.CPP's plain ``Parallel`` without re-tick wrappers (to show the trap).
    ``command`` goes into the leading comment (e.g. ``rbt show rbt_root``).
    ``patterns``: ``(kind, pattern)`` pairs (``("action", "pick {obj}")``); a leaf whose label one of
    them matches is written as a node of the pattern's type, its placeholders as ports
    (``<Pick obj="b_box"/>``); the others keep a type of their own (``<Pick_b_box name="pick b_box"/>``).
    """
    typer = _Typer(patterns)
    ids: dict[tuple[str, str], str] = {}
    values: dict[tuple[str, str], dict[str, str]] = {}
    taken: set[str] = set(BUILTIN_NODES) | set(typer.types)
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
                typed = typer.match(*key)
                if typed is not None:
                    ids[key], values[key] = typed
                else:
                    base = leaf_id(node.name)
                    candidate, k = base, 2
                    while candidate in taken:
                        candidate, k = f"{base}_{k}", k + 1
                    ids[key] = candidate
                    taken.add(candidate)
            if key in values:
                ports = "".join(f' {k}="{_attr(v)}"' for k, v in values[key].items())
                lines.append(f"{pad}<{ids[key]}{ports}/>")
            else:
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
    model: list[str] = []
    used: dict[str, LeafType] = {}
    for (kind, _), leaf in ids.items():
        tag = "Action" if kind == "action" else "Condition"
        spec = typer.types.get(leaf)
        if spec is None:
            model.append(f'    <{tag} ID="{leaf}"/>')
            continue
        if leaf in used:
            continue
        used[leaf] = spec
        pattern = _attr(_check_text(spec.pattern, "the pattern"))
        model += [
            f'    <{tag} ID="{leaf}">',
            *(f'      <input_port name="{p}" type="{PORT_TYPE}"/>' for p in spec.ports),
            "      <MetadataFields>",
            f'        <Metadata {PATTERN_KEY}="{pattern}"/>',
            "      </MetadataFields>",
            f"    </{tag}>",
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
    return BtcppExport(text, plan.nodes, wrappers, dict(ids), used)


def _composite_tag(node: PlanNode) -> tuple[str, dict[str, str]]:
    if node.kind == "sequence":
        return "ReactiveSequence", {}
    if node.kind == "fallback":
        return "ReactiveFallback", {}
    if node.kind == "parallel":
        ok, fail = parallel_counts(node.policy, len(node.children))
        return "Parallel", {"success_count": str(ok), "failure_count": str(fail)}
    return _decorator_tag(node.decorator)
