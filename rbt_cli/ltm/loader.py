"""Load and check an LTM: read its documents, parse them strictly, check schema and semantics, index it.

Public API::

    load_ltm(path) -> LtmIndex          raises LtmError carrying every problem
    check_ltm(path) -> LtmReport        never raises for a bad LTM; problems are in the report
    build_index(source_name, documents) -> LtmReport   the same checks on documents from any store
    parse_child(text) -> ChildRef       re-exported from rbt_cli.ltm.syntax

A path ending in ``.sqlite`` or ``.db`` is a database (``rbt_cli.ltm.sqlite_source``); anything else
is a folder (:class:`~rbt_cli.ltm.source.FolderSource`).

Checks run in this order, and each is linear in the size of the LTM: strict JSON per file; the node
schema; per-node rules (names, child references, condition ids, placeholders, policy, decorator);
unique names; references; cycles; bindings against the placeholders each subtree uses; roots;
depth from every root.

Follow-on problems are not reported. When a file could not be read or parsed, or a node has no
usable name, the LTM's set of names is unknown: references to undefined nodes then become a single
warning instead of one error each, and "no root" and "unreachable node" are not reported. A node
with errors of its own is not checked for bindings against, and a task that reaches a cycle gets no
depth check.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType

from rbt_cli.errors import LtmError, Problem
from rbt_cli.ltm.graph import (
    abbreviate,
    cycle_through,
    is_cyclic,
    longest_paths,
    path_via,
    reachable,
    strongly_connected,
)
from rbt_cli.ltm.jsontext import element_label, parse_document
from rbt_cli.ltm.model import ChildRef, Location, LtmIndex, NodeSchema
from rbt_cli.ltm.schema import describe
from rbt_cli.ltm.semantics import NodeFacts, check_node, node_refs, to_child_refs
from rbt_cli.ltm.source import Document, FolderSource, LtmSource
from rbt_cli.ltm.syntax import did_you_mean, is_root, parse_child, quote

__all__ = [
    "MAX_DEPTH",
    "SHIPPED",
    "Document",
    "FolderSource",
    "LtmReport",
    "LtmSource",
    "build_index",
    "check_ltm",
    "check_ltms",
    "check_source",
    "load_ltm",
    "load_ltms",
    "open_source",
    "parse_child",
]

MAX_DEPTH = 256  # LTM nodes on the longest path from a root, counted across files (SPEC §1)
SQLITE_SUFFIXES = (".sqlite", ".db")
# "Did you mean" compares a missing name with every name; cap the comparisons so a huge LTM full of
# dangling references stays linear. Past the cap, messages simply carry no suggestion.
_SUGGESTION_BUDGET = 250_000


@dataclass
class LtmReport:
    """The outcome of checking an LTM. ``index`` is set exactly when there are no errors."""

    index: LtmIndex | None
    errors: list[Problem] = field(default_factory=list)
    warnings: list[Problem] = field(default_factory=list)
    files: int = 0
    nodes: int = 0
    tasks: list[str] = field(default_factory=list)
    source: str = ""  # how the LTM is shown, e.g. "ltm/"

    @property
    def valid(self) -> bool:
        return not self.errors


def open_source(path: str | os.PathLike[str]) -> LtmSource:
    """The store behind ``path``: a folder, or a SQLite database file."""
    text = os.fspath(path)
    if text.lower().endswith(SQLITE_SUFFIXES):
        from rbt_cli.ltm.sqlite_source import open_source as open_database

        return open_database(path)
    return FolderSource(path)


def check_ltm(path: str | os.PathLike[str]) -> LtmReport:
    """Check the LTM at ``path`` and report every problem; never raises for a bad LTM."""
    try:
        source = open_source(resolve(path))
    except LtmError as e:
        return LtmReport(None, list(e.problems), source=os.fspath(path))
    return check_source(source)


#: The name by which a scenario or ``--ltm`` names the LTM shipped with rbt (``rbt_root``,
#: ``sort_box_root``, the baselines), e.g. ``"ltm": ["rbt:shipped", "my_ltm"]``.
SHIPPED = "rbt:shipped"

LtmPath = str | os.PathLike[str]


def resolve(path: LtmPath) -> LtmPath:
    """:data:`SHIPPED` is the packaged LTM; any other path is itself."""
    if os.fspath(path) == SHIPPED:
        from rbt_cli.data import shipped

        return shipped("ltm")
    return path


def check_ltms(paths: Sequence[LtmPath]) -> LtmReport:
    """Check several LTMs as one: each adds its nodes to those before it. A name defined in two of them
    is an error naming both files. One path is the same as :func:`check_ltm`."""
    if len(paths) == 1:
        return check_ltm(paths[0])
    documents: list[Document] = []
    problems: list[Problem] = []
    names: list[str] = []
    for path in paths:
        try:
            source = open_source(resolve(path))
            names.append(SHIPPED if os.fspath(path) == SHIPPED else source.name)
            documents.extend(sorted(source.documents(), key=lambda d: d.name))
        except LtmError as e:
            problems.extend(e.problems)
    shown = " + ".join(names)
    if problems:
        return LtmReport(None, problems, source=shown)
    return build_index(shown, documents, in_order=True)


def load_ltms(paths: Sequence[LtmPath]) -> LtmIndex:
    """The checked index of several LTMs composed (see :func:`check_ltms`); raises :class:`LtmError`."""
    report = check_ltms(paths)
    if report.index is None:
        raise LtmError(report.errors or [Problem(report.source, message="the LTM could not be loaded")])
    return report.index


def check_source(source: LtmSource) -> LtmReport:
    """Check the LTM held by any :class:`LtmSource`."""
    try:
        documents = source.documents()
    except LtmError as e:
        return LtmReport(None, list(e.problems), source=source.name)
    return build_index(source.name, documents)


def load_ltm(path: str | os.PathLike[str]) -> LtmIndex:
    """The checked index of the LTM at ``path``; raises :class:`LtmError` with every problem."""
    report = check_ltm(path)
    if report.index is None:
        raise LtmError(report.errors or [Problem(report.source, message="the LTM could not be loaded")])
    return report.index


def _where(f: NodeFacts) -> str:
    return f.file if f.index is None else f"{f.file} (element {f.index})"


class _Checker:
    """One run of the cross-node checks over the facts of every node (lives for one build)."""

    def __init__(self, source: str) -> None:
        self.source = source
        self.errors: list[Problem] = []
        self.warnings: list[Problem] = []
        self.facts: list[NodeFacts] = []
        self.unreadable: list[str] = []  # files that could not be read or parsed
        self.nameless = 0  # elements without a usable name
        self.files: list[str] = []
        self.nodes = 0
        self.tasks: list[str] = []

    # -- documents -------------------------------------------------------------------------------

    def read(self, doc: Document) -> None:
        self.files.append(doc.name)
        if doc.data is None:
            self.errors.append(doc.problem or Problem(doc.name, message="could not be read"))
            self.unreadable.append(doc.name)
            return
        parsed = parse_document(doc.name, doc.data)
        if not parsed.ok:
            self.errors.extend(parsed.problems)
            self.unreadable.append(doc.name)
            return
        value = parsed.value
        elements: Sequence[tuple[int | None, object]]
        if isinstance(value, dict):
            elements = [(None, value)]
        elif isinstance(value, list):
            elements = list(enumerate(value))
            if not value:
                self.warnings.append(
                    Problem(doc.name, message="holds an empty array: no nodes", severity="warning")
                )
        else:
            self.errors.append(
                Problem(
                    doc.name,
                    message=f"holds {describe(value)}: a file holds one node object "
                    "or an array of node objects",
                )
            )
            self.unreadable.append(doc.name)
            return
        for index, element in elements:
            label = element_label(element, index)
            if not isinstance(element, dict):
                self.errors.append(
                    Problem(doc.name, label, "", f"element {index} is {describe(element)}, not a node object")
                )
                self.nameless += 1
                continue
            self.nodes += 1
            facts = check_node(element, doc.name, index, label)
            if facts.name is None:
                self.nameless += 1
            self.facts.append(facts)

    # -- across nodes ----------------------------------------------------------------------------

    def run(self) -> LtmIndex | None:
        unknown_names = bool(self.unreadable or self.nameless)
        by_name: dict[str, list[NodeFacts]] = {}
        for f in self.facts:
            if f.name is not None:
                by_name.setdefault(f.name, []).append(f)
        self._duplicates(by_name)

        succ: dict[str, list[str]] = {name: [] for name in by_name}
        edge_at: dict[tuple[str, str], tuple[NodeFacts, int]] = {}
        dangling: list[tuple[NodeFacts, int, str]] = []
        for f in self.facts:
            for pos, ref in node_refs(f):
                if ref.name not in by_name:
                    dangling.append((f, pos, ref.name))
                elif f.name is not None:
                    succ[f.name].append(ref.name)
                    edge_at.setdefault((f.name, ref.name), (f, pos))
        self._dangling(dangling, sorted(by_name), unknown_names)

        components = strongly_connected(sorted(by_name), succ)
        cyclic: set[str] = set()
        for component in components:
            if is_cyclic(component, succ):
                cyclic.update(component)
                self._cycle(component, succ, edge_at)
        order = [c[0] for c in components if c[0] not in cyclic]  # children before parents

        self._bindings(order, by_name, cyclic)

        roots = sorted(name for name in by_name if is_root(name))
        self.tasks = roots
        if not roots and not unknown_names:
            self.errors.append(
                Problem(
                    self.source,
                    message="the LTM has no task: no node name holds the word 'root' "
                    "(split on _, - and space), e.g. 'sort_box_root'",
                )
            )
        depth, via = longest_paths(order, succ, cyclic)
        for root in roots:
            d = depth.get(root)
            if d is not None and d > MAX_DEPTH:
                path = abbreviate(path_via(root, via), quote)
                by_name[root][0].error(
                    "", f"task {quote(root)} is {d} levels deep, over the limit of {MAX_DEPTH}: {path}"
                )
        if roots and not unknown_names:
            used = reachable(roots, succ)
            for name in sorted(by_name.keys() - used):
                for f in by_name[name]:
                    f.warn("", f"{quote(name)} is not reachable from any task (no root uses it)")

        for f in self.facts:
            self.errors.extend(f.errors)
            self.warnings.extend(f.warnings)
        if self.errors:
            return None
        return self._index(by_name, roots)

    def _duplicates(self, by_name: dict[str, list[NodeFacts]]) -> None:
        for name, defs in by_name.items():
            if len(defs) < 2:
                continue
            first, others = defs[0], defs[1:]
            shown = ", ".join(_where(o) for o in others[:3]) + (
                f" and {len(others) - 3} more" if len(others) > 3 else ""
            )
            first.error(
                "name", f"name {quote(name)} is also defined in {shown}; names are unique across the LTM"
            )
            for other in others:
                other.error("name", f"name {quote(name)} is already defined in {_where(first)}")

    def _dangling(
        self, dangling: list[tuple[NodeFacts, int, str]], names: list[str], unknown_names: bool
    ) -> None:
        if not dangling:
            return
        if unknown_names:
            missing = sorted({target for _, _, target in dangling})
            shown = ", ".join(quote(m) for m in missing[:5]) + (", ..." if len(missing) > 5 else "")
            why = (
                f"{len(self.unreadable)} file(s) could not be read"
                if self.unreadable
                else "some nodes have no usable name"
            )
            self.warnings.append(
                Problem(
                    self.source,
                    message=f"{len(dangling)} reference(s) to nodes not defined ({shown}) were not checked, "
                    f"because {why}; fix that first",
                    severity="warning",
                )
            )
            return
        budget = _SUGGESTION_BUDGET
        hints: dict[str, str] = {}
        for f, pos, target in dangling:
            if target not in hints:
                if budget >= len(names):
                    budget -= len(names)
                    hints[target] = did_you_mean(target, names)
                else:
                    hints[target] = ""
            hint = hints[target]
            if not hint and target.startswith("A("):
                # Any string that is not A(...) names a node (SPEC §1); most likely a ')' is missing.
                hint = " (an action is written A(label), ending with ')')"
            f.error(f"children[{pos}]", f"{quote(target)} is not defined{hint}")

    def _cycle(
        self,
        component: list[str],
        succ: dict[str, list[str]],
        edge_at: dict[tuple[str, str], tuple[NodeFacts, int]],
    ) -> None:
        start = min(component)
        cycle = cycle_through(start, set(component), succ)
        closing = edge_at.get((cycle[-2], start))
        if closing is None:  # cannot happen: every edge of succ was recorded; stay total anyway
            return
        f, pos = closing
        text = abbreviate(cycle, quote)
        if len(cycle) > 10:
            text += f" ({len(cycle) - 1} nodes)"
        f.error(
            f"children[{pos}]", f"cycle: {text} (a node must not contain itself, directly or through others)"
        )

    def _bindings(self, order: list[str], by_name: dict[str, list[NodeFacts]], cyclic: set[str]) -> None:
        """Work out the placeholders each subtree leaves open; check each binding names one of them."""
        free: dict[str, frozenset[str]] = {}
        unknown: set[str] = set(cyclic)  # subtrees whose placeholders are not fully known
        for name in order:
            defs = by_name[name]
            acc: set[str] = set()
            incomplete = any(not d.valid or not d.complete for d in defs)
            for d in defs:
                acc |= d.placeholders
                for _, ref in node_refs(d):
                    target = ref.name
                    if target not in free:  # undefined, cyclic or itself unknown
                        incomplete = True
                        continue
                    incomplete = incomplete or target in unknown
                    acc |= free[target] - {k for k, _ in ref.bindings}
            free[name] = frozenset(acc)
            if incomplete:
                unknown.add(name)
        for f in self.facts:
            for pos, ref in node_refs(f):
                if not ref.bindings or ref.name not in free or ref.name in unknown:
                    continue
                has = free[ref.name]
                for key, _ in ref.bindings:
                    if key in has:
                        continue
                    target = quote(ref.name)
                    if not has:
                        message = f"cannot bind {{{key}}}: {target} has no placeholders"
                    else:
                        listed = ", ".join(f"{{{p}}}" for p in sorted(has))
                        hint = did_you_mean(key, has, wrap="{{{}}}")
                        message = f"{target} has no placeholder {{{key}}}{hint}; it has {listed}"
                    f.error(f"children[{pos}]", message)

    def _index(self, by_name: dict[str, list[NodeFacts]], roots: list[str]) -> LtmIndex:
        nodes: dict[str, NodeSchema] = {}
        for name in sorted(by_name):
            f = by_name[name][0]
            if f.type is None:  # not reachable for a valid node (the schema requires a type)
                continue
            children: tuple[ChildRef, ...] = to_child_refs(f.children)
            nodes[name] = NodeSchema(
                name=name,
                type=f.type,
                children=children,
                pre=f.pre,
                post=f.post,
                policy=f.policy,
                decorator=f.decorator,
                description=f.description,
                location=Location(f.file, f.index),
            )
        return LtmIndex(self.source, MappingProxyType(nodes), tuple(roots), tuple(self.files))


def _as_document(item: Document | tuple[str, bytes]) -> Document:
    if isinstance(item, Document):
        return item
    name, data = item
    return Document(name, data)


def build_index(
    source_name: str, documents: Iterable[Document | tuple[str, bytes]], *, in_order: bool = False
) -> LtmReport:
    """Parse and check LTM documents from any store; ``(display name, raw bytes)`` pairs will do.

    Documents are taken in name order, so the result does not depend on how a store lists them;
    ``in_order``: as given (composed LTMs: each sorted, the LTMs in their order).
    """
    given = [_as_document(d) for d in documents]
    docs = given if in_order else sorted(given, key=lambda d: d.name)
    checker = _Checker(source_name)
    for doc in docs:
        checker.read(doc)
    index = checker.run()
    return LtmReport(
        index=index,
        errors=sorted(dict.fromkeys(checker.errors)),
        warnings=sorted(dict.fromkeys(checker.warnings)),
        files=len(checker.files),
        nodes=checker.nodes,
        tasks=list(checker.tasks),
        source=source_name,
    )
