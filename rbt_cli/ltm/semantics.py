"""Checks on one node object, after its schema check: names, children, condition ids, policy, decorator.

:func:`check_node` reads one node as parsed JSON and returns :class:`NodeFacts`: what could be read
(parsed children, per-child conditions, placeholders) and every problem, located by file, node and
path. Checks across nodes (references, cycles, depth, roots) live in :mod:`rbt_cli.ltm.loader`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, cast

from rbt_cli.errors import Problem
from rbt_cli.ltm.model import (
    ActionRef,
    ChildRef,
    DecoratorKind,
    DecoratorSpec,
    NodeRef,
    NodeType,
    ParallelPolicy,
)
from rbt_cli.ltm.schema import describe, schema_problems
from rbt_cli.ltm.syntax import (
    ConditionId,
    child_placeholders,
    did_you_mean,
    looks_like_condition_id,
    name_problems,
    quote,
    read_child,
    read_condition_id,
    text_problems,
)
from rbt_cli.ltm.template import placeholders

DECORATOR_KINDS: tuple[DecoratorKind, ...] = (
    "inverter",
    "retry",
    "timeout",
    "success_is_failure",
    "failure_is_success",
)
# The arguments each decorator takes; all of them are required.
DECORATOR_ARGS: Mapping[str, tuple[str, ...]] = MappingProxyType(
    {"retry": ("attempts",), "timeout": ("seconds",)}
)
_DECORATOR_EXAMPLE = '"inverter" or {"kind": "retry", "attempts": 3} or {"kind": "timeout", "seconds": 5}'


@dataclass
class NodeFacts:
    """What one node object says, as far as it could be read, and what is wrong with it."""

    file: str
    index: int | None
    label: str  # the name, or "#index" when there is no usable name
    name: str | None = None  # a non-empty string name (even if it breaks a name rule)
    type: NodeType | None = None
    n_children: int | None = None
    # (position in ``children``, reference) for each child that parsed
    children: list[tuple[int, ChildRef]] = field(default_factory=list)
    # False when some children could not be read: edges and placeholders are then incomplete
    complete: bool = True
    pre: tuple[tuple[str, ...], ...] = ()
    post: tuple[tuple[str, ...], ...] = ()
    policy: ParallelPolicy | None = None
    decorator: DecoratorSpec | None = None
    description: str | None = None
    placeholders: set[str] = field(default_factory=set)
    errors: list[Problem] = field(default_factory=list)
    warnings: list[Problem] = field(default_factory=list)

    def error(self, path: str, message: str) -> None:
        self.errors.append(Problem(self.file, self.label, path, message))

    def warn(self, path: str, message: str) -> None:
        self.warnings.append(Problem(self.file, self.label, path, message, severity="warning"))

    @property
    def valid(self) -> bool:
        return not self.errors


def _normal_type(value: object) -> NodeType | None:
    if value == "selector":
        return "fallback"  # Table I: Fallback/Selector are one type
    if value in ("sequence", "fallback", "parallel", "decorator"):
        return value
    return None


def check_node(raw: dict[str, Any], file: str, index: int | None, label: str) -> NodeFacts:
    """Check one node object; never raises."""
    facts = NodeFacts(file, index, label)
    bad_paths: set[str] = set()
    for path, message in schema_problems(raw):
        facts.error(path, message)
        bad_paths.add(path)

    name = raw.get("name")
    if isinstance(name, str):
        if name:
            facts.name = name
        for message in name_problems(name):
            facts.error("name", message)

    facts.type = _normal_type(raw.get("type"))
    description = raw.get("description")
    facts.description = description if isinstance(description, str) else None

    children = raw.get("children")
    if isinstance(children, list) and "children" not in bad_paths:
        _check_children(facts, children, bad_paths)
    else:
        facts.complete = False

    params = raw.get("params", [])
    if facts.n_children is not None:
        facts.pre = facts.post = tuple(() for _ in range(facts.n_children))
    if isinstance(params, list) and not any(p == "params" or p.startswith("params[") for p in bad_paths):
        _check_params(facts, [str(p) for p in params])

    _check_policy(facts, raw)
    _check_decorator(facts, raw)
    return facts


def _check_children(facts: NodeFacts, children: list[Any], bad_paths: set[str]) -> None:
    facts.n_children = len(children)
    for pos, text in enumerate(children):
        path = f"children[{pos}]"
        if path in bad_paths or not isinstance(text, str):
            facts.complete = False
            continue
        result = read_child(text)
        for message in result.errors:
            facts.error(path, message)
        for message in result.warnings:
            facts.warn(path, message)
        if result.ref is None:
            facts.complete = False
            continue
        facts.children.append((pos, result.ref))
        if isinstance(result.ref, ActionRef):
            facts.placeholders.update(placeholders(result.ref.label))
        else:
            facts.placeholders.update(child_placeholders(result.ref))
    if facts.type == "decorator" and len(children) != 1:
        facts.error("children", f"a decorator node has exactly one child, not {len(children)}")


def _check_params(facts: NodeFacts, params: list[str]) -> None:
    if params in ([], [""]):
        return
    if len(params) % 2:
        last = len(params) - 1
        facts.error(
            "params",
            f"params must pair each id with a label, but it holds {len(params)} items: "
            f"{quote(params[last])} (params[{last}]) has no partner",
        )
        return
    n = facts.n_children
    seen: dict[tuple[str, int, int], int] = {}
    conditions: dict[tuple[str, int], list[tuple[int, str]]] = {}
    for k in range(0, len(params), 2):
        id_text, label = params[k], params[k + 1]
        parsed = read_condition_id(id_text)
        if isinstance(parsed, str):
            if looks_like_condition_id(label):
                parsed = (
                    f"{quote(id_text)} is not a condition id; the id and its label look swapped "
                    f"(write {quote(label)} first, then the label)"
                )
            facts.error(f"params[{k}]", parsed)
            continue
        cid: ConditionId = parsed
        if n is not None and cid.child > n:
            plural = "child" if n == 1 else "children"
            facts.error(
                f"params[{k}]", f"{quote(id_text)} refers to child {cid.child}, but the node has {n} {plural}"
            )
            continue
        key = (cid.kind, cid.child, cid.j)
        if key in seen:
            first = seen[key]
            same = "" if params[first] == id_text else f" as {quote(params[first])}"
            facts.error(
                f"params[{k}]", f"{quote(id_text)} is the same id{same} (params[{first}]); ids are unique"
            )
            continue
        seen[key] = k
        stripped = label.strip()
        if not stripped:
            facts.error(f"params[{k + 1}]", f"the label of {quote(id_text)} must not be blank")
            continue
        errors, warnings = text_problems(label, "label")
        if errors or warnings or stripped != label:
            where = f"params[{k + 1}]"
            for message in errors:
                facts.error(where, message)
            for message in warnings:
                facts.warn(where, message)
            if stripped != label:
                facts.warn(where, "label has leading or trailing white space (labels are compared exactly)")
            if errors:
                continue
        if "{" in label:
            facts.placeholders.update(placeholders(label))
        conditions.setdefault((cid.kind, cid.child), []).append((cid.j, label))

    pre: list[tuple[str, ...]] = [()] * (n or 0)
    post: list[tuple[str, ...]] = [()] * (n or 0)
    for (kind, child), items in sorted(conditions.items()):
        items.sort()
        numbers = [j for j, _ in items]
        if numbers[-1] != len(numbers):  # j values are unique, so this means a gap
            what = "preconditions" if kind == "C" else "postconditions"
            facts.warn(
                "params",
                f"{what} of child {child} are numbered {', '.join(map(str, numbers))}: "
                "they are taken in order of j, so the gap only hides a missing condition",
            )
        if n is not None:
            (pre if kind == "C" else post)[child - 1] = tuple(label for _, label in items)
    if n is not None:
        facts.pre, facts.post = tuple(pre), tuple(post)


def _check_policy(facts: NodeFacts, raw: dict[str, Any]) -> None:
    if "policy" not in raw:
        return
    value = raw["policy"]
    if facts.type is not None and facts.type != "parallel":
        facts.error("policy", f"policy applies only to parallel nodes, and this one is a {raw.get('type')}")
        return
    if value in ("all", "one"):
        facts.policy = cast(ParallelPolicy, value)
        return
    # The schema took an integer M >= 1; JSON may write it 2.0.
    if isinstance(value, (int, float)) and not isinstance(value, bool) and value == int(value) and value >= 1:
        m = int(value)
        if facts.n_children is not None and m > facts.n_children:
            facts.error(
                "policy",
                f"policy {m} needs {m} children to succeed, but the node has {facts.n_children}",
            )
            return
        facts.policy = m


def _check_decorator(facts: NodeFacts, raw: dict[str, Any]) -> None:
    if facts.type != "decorator":
        if "decorator" in raw and facts.type is not None:
            facts.error(
                "decorator", f"decorator applies only to decorator nodes, and this one is a {raw.get('type')}"
            )
        return
    if "decorator" not in raw:
        kinds = ", ".join(DECORATOR_KINDS)
        facts.error("", f"a decorator node needs a 'decorator' field saying which one ({kinds})")
        return
    spec = read_decorator(raw["decorator"])
    if isinstance(spec, DecoratorSpec):
        facts.decorator = spec
        return
    for path, message in spec:
        facts.error(json_join("decorator", path), message)


def json_join(head: str, tail: str) -> str:
    return f"{head}.{tail}" if tail else head


def _kind_problem(kind: object) -> str:
    if isinstance(kind, str):
        kinds = ", ".join(DECORATOR_KINDS)
        return f"unknown decorator {quote(kind)}{did_you_mean(kind, DECORATOR_KINDS)}; one of {kinds}"
    return f"the decorator kind must be a string, not {describe(kind)}"


def read_decorator(value: object) -> DecoratorSpec | list[tuple[str, str]]:
    """A :class:`DecoratorSpec`, or ``(path inside 'decorator', message)`` for each problem."""
    if isinstance(value, str):
        if value not in DECORATOR_KINDS:
            return [("", _kind_problem(value))]
        if value in DECORATOR_ARGS:
            needed = ", ".join(f'"{a}": ...' for a in DECORATOR_ARGS[value])
            return [("", f'{value} takes arguments: write {{"kind": "{value}", {needed}}}')]
        return DecoratorSpec(value)
    if not isinstance(value, dict):
        return [("", f"decorator must be {_DECORATOR_EXAMPLE}, not {describe(value)}")]
    if "kind" not in value:
        return [("", f'a decorator object needs "kind", e.g. {_DECORATOR_EXAMPLE}')]
    kind = value["kind"]
    if kind not in DECORATOR_KINDS:
        return [("kind", _kind_problem(kind))]
    wanted = DECORATOR_ARGS.get(kind, ())
    problems: list[tuple[str, str]] = []
    args: dict[str, float | int] = {}
    for key in value:
        if key != "kind" and key not in wanted:
            takes = f"takes {', '.join(wanted)}" if wanted else "takes no arguments"
            problems.append(
                (key, f"unknown argument {quote(key)}{did_you_mean(key, wanted)}: {kind} {takes}")
            )
    for key in wanted:
        if key not in value:
            problems.append(("", f"{kind} needs {quote(key)}"))
            continue
        arg = value[key]
        number = isinstance(arg, (int, float)) and not isinstance(arg, bool)
        if key == "attempts":
            if not (number and arg == int(arg) and arg >= 1):
                problems.append((key, f"attempts must be an integer >= 1, not {describe(arg)}"))
            else:
                args[key] = int(arg)
        elif not (number and arg > 0):
            problems.append((key, f"seconds must be a number > 0 (simulated time), not {describe(arg)}"))
        else:
            args[key] = float(arg)
    if problems:
        return problems
    return DecoratorSpec(cast(DecoratorKind, kind), MappingProxyType(args))


def to_child_refs(children: list[tuple[int, ChildRef]]) -> tuple[ChildRef, ...]:
    return tuple(ref for _, ref in children)


def node_refs(facts: NodeFacts) -> list[tuple[int, NodeRef]]:
    return [(pos, ref) for pos, ref in facts.children if isinstance(ref, NodeRef)]
