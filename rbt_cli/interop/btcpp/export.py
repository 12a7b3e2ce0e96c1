"""The export: an instantiated plan written as BT.CPP v4 XML (the mapping is in the package docstring)."""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass

from rbt_cli.errors import InstantiationError
from rbt_cli.interop.btcpp.common import BTCPP_FORMAT, BUILTIN_NODES, RETICK_NAME, RETICK_TAG
from rbt_cli.ltm.model import DecoratorSpec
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
    """The BT.CPP v4 XML of ``plan`` (see :mod:`rbt_cli.interop.btcpp` for the mapping).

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
