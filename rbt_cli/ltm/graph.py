"""Linear-time graph algorithms over the LTM's name graph (node -> the nodes its children name).

All iterative, so a 10,000-node chain cannot hit Python's recursion limit, and none of them ever
expands shared subtrees into paths (a DAG of 80 nodes can have 2^40 root-to-leaf paths).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import TypeVar

T = TypeVar("T")

Graph = Mapping[str, Sequence[str]]


def strongly_connected(nodes: Iterable[str], succ: Graph) -> list[list[str]]:
    """Tarjan's strongly connected components, each once, in reverse topological order.

    Every component comes after all components reachable from it, so walking the result in order
    visits children before parents: the order the dynamic programs below need. O(V + E).
    """
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    out: list[list[str]] = []
    counter = 0
    for start in nodes:
        if start in index:
            continue
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on_stack.add(start)
        work: list[tuple[str, int]] = [(start, 0)]
        while work:
            v, i = work[-1]
            children = succ.get(v, ())
            if i < len(children):
                work[-1] = (v, i + 1)
                w = children[i]
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, 0))
                elif w in on_stack:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[v])
            if low[v] == index[v]:
                component: list[str] = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    component.append(w)
                    if w == v:
                        break
                out.append(component)
    return out


def is_cyclic(component: Sequence[str], succ: Graph) -> bool:
    """A component is a cycle when it has several nodes, or one node that names itself."""
    return len(component) > 1 or component[0] in succ.get(component[0], ())


def cycle_through(start: str, members: set[str], succ: Graph) -> list[str]:
    """A shortest cycle ``[start, ..., start]`` inside one strongly connected component (BFS)."""
    parent: dict[str, str] = {}
    queue = deque([start])
    seen = {start}
    while queue:
        v = queue.popleft()
        for w in succ.get(v, ()):
            if w == start:
                path = [v]
                while path[-1] != start:
                    path.append(parent[path[-1]])
                return [*reversed(path), start]
            if w in members and w not in seen:
                seen.add(w)
                parent[w] = v
                queue.append(w)
    return [start, start]  # unreachable for a real component; keeps the type total


def longest_paths(order: Iterable[str], succ: Graph, skip: set[str]) -> tuple[dict[str, int], dict[str, str]]:
    """Depth in nodes (a leaf is 1) of every node in ``order`` (children first), and the deepest child.

    Nodes in ``skip`` (e.g. on a cycle) get no depth, nor does any node that reaches them.
    """
    depth: dict[str, int] = {}
    via: dict[str, str] = {}
    for v in order:
        if v in skip:
            continue
        best = 0
        for w in succ.get(v, ()):
            d = depth.get(w)
            if d is None:
                best = -1
                break
            if d > best:
                best = d
                via[v] = w
        if best >= 0:
            depth[v] = best + 1
    return depth, via


def reachable(starts: Iterable[str], succ: Graph) -> set[str]:
    """Every node reachable from ``starts`` (including them). O(V + E)."""
    seen = set(starts)
    stack = list(seen)
    while stack:
        for w in succ.get(stack.pop(), ()):
            if w not in seen:
                seen.add(w)
                stack.append(w)
    return seen


def path_via(start: str, via: Mapping[str, str]) -> list[str]:
    """Follow ``via`` pointers from ``start`` (the deepest path found by :func:`longest_paths`)."""
    path = [start]
    while path[-1] in via:
        path.append(via[path[-1]])
    return path


def abbreviate(items: Sequence[T], render: Callable[[T], str], *, keep: int = 4) -> str:
    """``a -> b -> c -> d -> ... -> y -> z`` for long paths; the whole path when short."""
    if len(items) <= 2 * keep + 1:
        return " -> ".join(render(x) for x in items)
    head = " -> ".join(render(x) for x in items[:keep])
    tail = " -> ".join(render(x) for x in items[-keep:])
    return f"{head} -> ... -> {tail}"
