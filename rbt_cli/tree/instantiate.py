"""Algorithm 1: turn an LTM task and its bindings into an executable py_trees tree.

For each schema, child i becomes a subtree (SPEC §2):

* preconditions ``C_i*``: ``Sequence(C_i1, ..., C_in, child_i)`` -- the child runs only when all hold;
* postconditions ``G_i*``: ``Fallback(G_i1, X)`` for one, ``Fallback(Sequence(G_i1, ...), X)`` for
  several, where X is the child or its precondition sequence -- execution ends when the goal holds;
* a Fallback *wrapper* inside a fallback parent, or a Sequence wrapper inside a sequence parent, is
  spliced into the parent (same semantics, fewer nodes). Only wrappers are spliced, never LTM nodes.

All composites are memoryless. Compilation is split in two so that reconfiguration stays cheap:
:meth:`Instantiator.compile` resolves a task once into a :class:`Plan` (labels bound, leaves resolved
to factories, node count known), and :meth:`Plan.build` only constructs fresh py_trees objects. With
no resolver, ``compile`` leaves the leaves unresolved (the plan's shape, what the scenario checks read)
and :meth:`Instantiator.resolve` resolves them later, without compiling again.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Literal

import py_trees
from py_trees.behaviour import Behaviour
from py_trees.common import ParallelPolicy, Status

from rbt_cli.errors import InstantiationError, Problem
from rbt_cli.ltm.model import ActionRef, DecoratorSpec, LtmIndex, NodeRef, NodeSchema
from rbt_cli.ltm.syntax import did_you_mean
from rbt_cli.ltm.template import placeholders, substitute, substitute_partial
from rbt_cli.tree.nodes import LeanSelector, LeanSequence, ParallelAtLeast, SimTimeout
from rbt_cli.tree.spec import SLOT_LABEL

#: The one node limit of the whole tool: no instantiated tree may exceed it. Well above the 34,567 nodes
#: of the 6-object case-2 baseline BT, and small enough that building the tree stays well under a second.
NODE_LIMIT = 100_000

LeafKind = Literal["action", "condition"]
LeafFactory = Callable[[], Behaviour]
#: Resolves a bound leaf label to a factory of fresh behaviours, or raises InstantiationError.
LeafResolver = Callable[[LeafKind, str], LeafFactory]
_LEAVES = ("action", "condition")

Composite = Literal["sequence", "fallback", "parallel", "decorator"]


@dataclass(frozen=True)
class PlanNode:
    """One node of a compiled plan: a composite with children, or a leaf with its factory."""

    kind: Composite | LeafKind
    name: str
    children: tuple[PlanNode, ...] = ()
    factory: LeafFactory | None = None
    policy: object = None  # parallel policy ("all" | "one" | int)
    decorator: DecoratorSpec | None = None
    origin: str = ""  # LTM node name the composite came from; "" for wrappers and leaves
    clock: Callable[[], float] | None = None  # sim-time clock, for timeout decorators
    #: a leaf's place in the LTM, (node, field), where a problem resolving it is reported
    site: tuple[str, str] = field(default=("", ""), compare=False, repr=False)

    def build(self) -> Behaviour:
        """Construct a fresh, never-ticked py_trees subtree for this plan node."""
        if self.factory is not None:
            return self.factory()
        kids = [c.build() for c in self.children]
        if self.kind == "sequence":
            return LeanSequence(self.name, kids)
        if self.kind == "fallback":
            return LeanSelector(self.name, kids)
        if self.kind == "parallel":
            return _parallel(self.name, self.policy, kids)
        return _decorator(self.name, self.decorator, kids[0], self.clock)


@dataclass(frozen=True)
class Plan:
    """A compiled task: build it as often as needed; ``nodes`` is the exact node count of each build."""

    root: PlanNode
    nodes: int
    task: str
    bindings: tuple[tuple[str, str], ...] = ()

    def build(self) -> Behaviour:
        return self.root.build()


def _parallel(name: str, policy: object, kids: list[Behaviour]) -> Behaviour:
    # synchronise=False: with py_trees' default a finished child is never ticked again, so parallel_1
    # would stop ticking the execute-subtree slot once it succeeded once (SPEC §3).
    n = len(kids)
    if policy in (None, "all") or policy == n:
        return py_trees.composites.Parallel(name, ParallelPolicy.SuccessOnAll(synchronise=False), kids)
    if policy in ("one", 1):
        return py_trees.composites.Parallel(name, ParallelPolicy.SuccessOnOne(), kids)
    if isinstance(policy, int):
        return ParallelAtLeast(name, policy, kids)
    raise InstantiationError(f"parallel node '{name}': unknown policy {policy!r}")


def _decorator(
    name: str, spec: DecoratorSpec | None, child: Behaviour, clock: Callable[[], float] | None
) -> Behaviour:
    kind = spec.kind if spec else "inverter"
    args = dict(spec.args) if spec else {}
    if kind == "inverter":
        return py_trees.decorators.Inverter(name, child)
    if kind == "retry":
        return py_trees.decorators.Retry(name, child, int(args.get("attempts", 1)))
    if kind == "timeout":
        return SimTimeout(name, child, float(args.get("seconds", 1.0)), clock or time.monotonic)
    if kind == "success_is_failure":
        return py_trees.decorators.SuccessIsFailure(name, child)
    if kind == "failure_is_success":
        return py_trees.decorators.FailureIsSuccess(name, child)
    raise InstantiationError(f"decorator node '{name}': unknown decorator {kind!r}")


class _GenericLeaf(Behaviour):
    """A stand-in leaf for display (``rbt show``): never ticked."""

    def __init__(self, name: str, kind: LeafKind) -> None:
        super().__init__(name)
        self.kind = kind

    def update(self) -> Status:
        return Status.FAILURE


def display_resolver(kind: LeafKind, label: str) -> LeafFactory:
    """Resolve every leaf to a stand-in: for showing a tree without a world."""
    return lambda: _GenericLeaf(label, kind)


class Instantiator:
    """Builds trees from a warm :class:`LtmIndex`; never re-reads or re-validates files.

    ``resolver`` maps each bound leaf label to a factory (the action/condition registries at run time,
    :func:`display_resolver` for ``rbt show``); None leaves every leaf unresolved, for :meth:`resolve`.
    With ``partial=True`` unbound placeholders are kept as text instead of being an error (for showing
    templates).
    """

    def __init__(
        self,
        index: LtmIndex,
        resolver: LeafResolver | None = display_resolver,
        *,
        partial: bool = False,
        clock: Callable[[], float] | None = None,
    ):
        self.index = index
        self.resolver = resolver
        self.partial = partial
        self.clock = clock
        self._sizes: dict[str, int] = {}
        self._params: dict[str, tuple[str, ...]] = {}
        self._problems: list[Problem] = []

    # -- sizes ------------------------------------------------------------------------------------------
    def size(self, name: str) -> int:
        """Exact node count of ``name`` once instantiated; linear in the LTM (memoised, no expansion)."""
        memo = self._sizes
        if name in memo:
            return memo[name]
        # Iterative post-order: the validator bounds depth at 256, but stay off Python's recursion limit.
        stack: list[tuple[str, bool]] = [(name, False)]
        while stack:
            current, ready = stack.pop()
            if current in memo:
                continue
            schema = self._schema(current)
            refs = [c.name for c in schema.children if isinstance(c, NodeRef)]
            if not ready:
                stack.append((current, True))
                stack.extend((r, False) for r in refs if r not in memo)
                continue
            memo[current] = self._size_of(schema)
        return memo[name]

    def _size_of(self, schema: NodeSchema) -> int:
        total = 1
        for i, child in enumerate(schema.children):
            x = 1 if isinstance(child, ActionRef) else self._sizes[child.name]
            pre, post = schema.pre[i], schema.post[i]
            if pre:
                x += len(pre) + (0 if schema.type == "sequence" and not post else 1)
            if post:
                g = 1 if len(post) == 1 else len(post) + 1
                x += g + (0 if schema.type == "fallback" else 1)
            total += x
        return total

    def _schema(self, name: str) -> NodeSchema:
        try:
            return self.index.nodes[name]
        except KeyError:
            hint = did_you_mean(name, list(self.index.nodes))
            raise InstantiationError(
                Problem(self.index.source, name, "", f"no task or node named '{name}' in the LTM{hint}")
            ) from None

    # -- compile ----------------------------------------------------------------------------------------
    def compile(self, task: str, bindings: Mapping[str, str] | None = None) -> Plan:
        """Resolve ``task`` with ``bindings`` into a :class:`Plan`. Raises InstantiationError if the tree
        would exceed :data:`NODE_LIMIT`, a placeholder is unbound, or a leaf cannot be resolved."""
        bindings = dict(bindings or {})
        nodes = self.size(task)
        if nodes > NODE_LIMIT:
            raise InstantiationError(
                Problem(
                    self.index.source,
                    task,
                    "",
                    f"the instantiated tree would have {nodes:,} nodes, over the limit of {NODE_LIMIT:,}",
                )
            )
        self._check_bindings(task, bindings)
        self._problems = []  # every leaf that cannot be resolved, not only the first
        root = self._compile_node(self._schema(task), bindings)
        problems, self._problems = self._problems, []
        if problems:
            raise InstantiationError(list(dict.fromkeys(problems)))
        return Plan(root, nodes, task, tuple(sorted(bindings.items())))

    def resolve(self, plan: Plan) -> Plan:
        """``plan``, compiled with no resolver, with its leaves resolved and its timeouts on this
        instantiator's clock: what :meth:`compile` with this resolver gives, without compiling again.
        Raises InstantiationError naming every leaf that cannot be resolved."""
        self._problems = []
        root = self._resolved(plan.root)
        problems, self._problems = self._problems, []
        if problems:
            raise InstantiationError(list(dict.fromkeys(problems)))
        return dataclasses.replace(plan, root=root)

    def _resolved(self, node: PlanNode) -> PlanNode:
        if node.kind in _LEAVES:
            name, path = node.site
            return self._leaf(node.kind, node.name, self._schema(name), path)  # type: ignore[arg-type]
        kids = tuple(self._resolved(c) for c in node.children)
        clock = self.clock if node.origin else node.clock  # as compiling sets it: on LTM nodes only
        return dataclasses.replace(node, children=kids, clock=clock)

    def _check_bindings(self, task: str, bindings: Mapping[str, str]) -> None:
        schema = self._schema(task)
        unknown = sorted(set(bindings) - set(self.parameters(task)))
        if unknown:
            raise InstantiationError(
                Problem(
                    self.index.source,
                    task,
                    "",
                    f"unknown binding {', '.join(repr(k) for k in unknown)}; "
                    f"'{schema.name}' takes {', '.join(self.parameters(task)) or 'no parameters'}",
                )
            )
        missing = [p for p in self.parameters(task) if p not in bindings]
        if missing and not self.partial:
            names = ", ".join("{" + p + "}" for p in missing)
            example = " ".join(f"--bind {p}=..." for p in missing)
            raise InstantiationError(
                Problem(
                    self.index.source, task, "", f"placeholder {names} is not bound (bind it, e.g. {example})"
                )
            )

    def parameters(self, task: str) -> tuple[str, ...]:
        """The placeholders a task uses that its caller must bind, in order of appearance (memoised)."""
        if task in self._params:
            return self._params[task]
        schema = self._schema(task)
        texts: list[str] = [lbl for group in (*schema.pre, *schema.post) for lbl in group]
        for child in schema.children:
            if isinstance(child, ActionRef):
                texts.append(child.label)
            else:
                bound = {k for k, _ in child.bindings}
                texts.extend(v for _, v in child.bindings)
                # the referenced node's own placeholders that this reference leaves unbound
                texts.extend("{" + p + "}" for p in self.parameters(child.name) if p not in bound)
        seen: dict[str, None] = {}
        for t in texts:
            for p in placeholders(t):
                seen.setdefault(p)
        self._params[task] = tuple(seen)
        return self._params[task]

    def _bind(self, text: str, bindings: Mapping[str, str], where: NodeSchema) -> str:
        if self.partial:
            return substitute_partial(text, bindings)
        try:
            return substitute(text, bindings)
        except KeyError as e:
            raise InstantiationError(
                Problem(
                    where.location.file or self.index.source,
                    where.name,
                    "",
                    f"placeholder {{{e.args[0]}}} in '{text}' is not bound "
                    f"(bind it, e.g. --bind {e.args[0]}=...)",
                )
            ) from None

    def _leaf(self, kind: LeafKind, label: str, where: NodeSchema, path: str) -> PlanNode:
        if self.resolver is None:
            return PlanNode(kind, label, site=(where.name, path))
        try:
            factory = self.resolver(kind, label)
        except InstantiationError as e:  # point at the LTM node and field that holds the leaf
            file = where.location.file or self.index.source
            self._problems.extend(Problem(file, where.name, path, p.message) for p in e.problems)
            return PlanNode(kind, label)  # compiling goes on, to find every other unknown leaf too
        return PlanNode(kind, label, factory=factory, site=(where.name, path))

    def _conditions(
        self, labels: tuple[str, ...], bindings: Mapping[str, str], where: NodeSchema, child: int, kind: str
    ) -> list[PlanNode]:
        path = f"params ({kind}_{child + 1}*)"
        return [self._leaf("condition", self._bind(lbl, bindings, where), where, path) for lbl in labels]

    def _compile_node(self, schema: NodeSchema, bindings: Mapping[str, str]) -> PlanNode:
        kids: list[PlanNode] = []
        for i, child in enumerate(schema.children):
            if isinstance(child, ActionRef):
                x = self._leaf("action", self._bind(child.label, bindings, schema), schema, f"children[{i}]")
            else:
                inner = {k: self._bind(v, bindings, schema) for k, v in child.bindings}
                # a reference passes its own bindings, plus the caller's for names it leaves unbound
                merged = {**bindings, **inner}
                x = self._compile_node(self._schema(child.name), merged)
            pre, post = schema.pre[i], schema.post[i]
            group = [x]
            if pre:
                conds = self._conditions(pre, bindings, schema, i, "C")
                if schema.type == "sequence" and not post:
                    group = [*conds, x]  # spliced into the sequence parent
                else:
                    group = [PlanNode("sequence", f"{x.name} preconditions", (*conds, x))]
            if post:  # (a spliced precondition group never has postconditions: group is one node here)
                goals = self._conditions(post, bindings, schema, i, "G")
                goal = goals[0] if len(goals) == 1 else PlanNode("sequence", "goals", tuple(goals))
                if schema.type == "fallback":
                    group = [goal, group[0]]  # spliced into the fallback parent
                else:
                    group = [PlanNode("fallback", f"{x.name} goal", (goal, group[0]))]
            kids.extend(group)
        return PlanNode(
            schema.type,
            schema.name,
            tuple(kids),
            policy=schema.policy,
            decorator=schema.decorator,
            origin=schema.name,
            clock=self.clock,
        )


def count_nodes(root: Behaviour) -> int:
    """Count every node of a built tree by walking it (what tests use to check the plan's count)."""
    return sum(1 for _ in root.iterate())


# -- plans as trees ------------------------------------------------------------------------------------


def find_slot(root: PlanNode) -> str | None:
    """The dotted path of the first ``A(execute subtree)`` leaf under ``root``, or None."""
    stack: list[tuple[PlanNode, str]] = [(root, "0")]
    while stack:
        node, path = stack.pop()
        if node.kind == "action" and node.name == SLOT_LABEL:  # the Instantiator's slot
            return path
        stack.extend((c, f"{path}.{i}") for i, c in reversed(list(enumerate(node.children))))
    return None


def replace_at(root: PlanNode, path: str, new: PlanNode) -> PlanNode:
    """A copy of ``root`` with the node at ``path`` replaced by ``new``."""
    steps = [int(p) for p in path.split(".")[1:]]
    chain = [root]
    for i in steps:
        chain.append(chain[-1].children[i])
    node = new
    for parent, i in zip(reversed(chain[:-1]), reversed(steps), strict=True):
        kids = list(parent.children)
        kids[i] = node
        node = dataclasses.replace(parent, children=tuple(kids))
    return node


def count(root: PlanNode) -> int:
    """Nodes under ``root``, itself included."""
    total, stack = 0, [root]
    while stack:
        node = stack.pop()
        total += 1
        stack.extend(node.children)
    return total
