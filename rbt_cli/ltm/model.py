"""The parsed, checked LTM index that the Instantiator works from (never the files themselves).

A node schema is the paper's quadruple B = (l, t, c, p): ``name`` (l), ``type`` (t), ``children`` (c)
and ``params`` (p), the last already split into per-child pre- and postcondition lists.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal

NodeType = Literal["sequence", "fallback", "parallel", "decorator"]
ParallelPolicy = Literal["all", "one"] | int
DecoratorKind = Literal["inverter", "retry", "timeout", "success_is_failure", "failure_is_success"]


@dataclass(frozen=True)
class ActionRef:
    """A child written ``A(label)``: an action leaf. ``label`` may hold ``{placeholders}``."""

    label: str


@dataclass(frozen=True)
class NodeRef:
    """A child naming another LTM node, optionally binding its placeholders: ``sort_box_root{box=b_box}``.

    A binding value is a literal, or ``{param}`` to pass the parent's own binding through.
    """

    name: str
    bindings: tuple[tuple[str, str], ...] = ()


ChildRef = ActionRef | NodeRef


@dataclass(frozen=True)
class DecoratorSpec:
    """Which decorator a ``decorator`` node is, with its arguments.

    ``retry``: ``attempts`` (int >= 1); ``timeout``: ``seconds`` of sim time (float > 0).
    """

    kind: DecoratorKind
    args: Mapping[str, float | int] = field(default_factory=dict)


@dataclass(frozen=True)
class Location:
    """Where a node was defined: its file (as given on the command line) and element index in the file."""

    file: str
    index: int | None = None


@dataclass(frozen=True)
class NodeSchema:
    name: str
    type: NodeType
    children: tuple[ChildRef, ...]
    # pre[i] / post[i]: condition labels of child i (0-based), in the order of j.
    pre: tuple[tuple[str, ...], ...]
    post: tuple[tuple[str, ...], ...]
    policy: ParallelPolicy | None = None
    decorator: DecoratorSpec | None = None
    description: str | None = None
    location: Location = Location("")


@dataclass(frozen=True)
class LtmIndex:
    """A loaded, fully validated LTM. Built once; instantiation only reads it."""

    source: str
    nodes: Mapping[str, NodeSchema]
    roots: tuple[str, ...]
    files: tuple[str, ...] = ()

    def __contains__(self, name: object) -> bool:
        return name in self.nodes
