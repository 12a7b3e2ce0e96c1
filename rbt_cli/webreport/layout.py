"""The tree drawings of a report: trees rebuilt from a trace header, and their layout, computed once.

A trace's header lists the static tree and each subtask's subtree (``{"path", "name", "kind"}``, depth
first). The tree at a tick is the static tree with the loaded subtask's subtree in the slot: a
:class:`Drawing` is one such tree laid out (node boxes in pixels, depth by depth, the paper's shapes:
composites a box with their symbol, decorators a diamond, actions a rectangle, conditions an ellipse);
the page draws it once and recolours it per tick.

The layout is a tidy tree (Reingold-Tilford style, contours per row): sibling subtrees are pushed
apart until no row of one comes within a gap of the same row of the other, a parent is centred over
its children, the order of children is kept, so no two nodes overlap; the loaded subtree's outline is
a rectangle nothing else enters. Text widths are estimated from character classes (no font metrics:
no graphviz needed).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from rbt_cli.runtime.trace import node_path, node_step, split_path

SYMBOLS = {"sequence": "→", "fallback": "?", "parallel": "⇉", "decorator": "◇"}
KINDS = ("sequence", "fallback", "parallel", "decorator", "condition", "action")
LABEL_PX = 12  # leaf labels
NAME_PX = 10  # an LTM composite's name under its symbol
LINE_H = 15
GAP_X = 14  # between sibling subtrees
GAP_Y = 34  # between rows
DYN_PAD = 7  # the dynamic branch's outline, around its nodes
DYN_LABEL_H = 17
WRAP = 22  # characters per line of a leaf label


@dataclass
class Node:
    name: str
    kind: str
    ltm: bool = False
    children: list[Node] = field(default_factory=list)


def tree_of(nodes: Sequence[Mapping[str, Any]]) -> Node:
    """The tree a header's node list describes (paths give the parents; the list gives child order)."""
    by_path: dict[str, Node] = {}
    root: Node | None = None
    for n in nodes:
        try:
            steps = split_path(n["path"])
        except ValueError as e:
            raise ValueError(f"node path {n['path']!r}: {e}") from None
        node = Node(str(n["name"]), str(n["kind"]), bool(n.get("ltm")))
        by_path[n["path"]] = node
        if len(steps) == 1:
            if root is not None:
                raise ValueError(f"two roots: {node_path(steps)!r}")
            root = node
            continue
        parent = by_path.get(node_path(steps[:-1]))
        if parent is None:
            raise ValueError(f"node {n['path']!r} comes before its parent")
        parent.children.append(node)
    if root is None:
        raise ValueError("no root")
    return root


def _with_slot(static: Node, slot: str, subtree: Node) -> tuple[Node, Node] | None:
    """A copy of ``static`` with the node at path ``slot`` replaced by ``subtree`` (and that subtree's
    root in it), or None when ``slot`` is not a path of ``static``."""
    steps = split_path(slot)

    def copy(node: Node, depth: int, on_path: bool) -> tuple[Node, Node | None]:
        if on_path and depth == len(steps) - 1:
            return subtree, subtree
        out = Node(node.name, node.kind, node.ltm)
        found: Node | None = None
        seen: dict[str, int] = {}
        for child in node.children:
            k = seen.get(child.name, 0)
            seen[child.name] = k + 1
            here = on_path and depth + 1 < len(steps) and steps[depth + 1] == (child.name, k)
            c, f = copy(child, depth + 1, here)
            out.children.append(c)
            found = found or f
        return out, found

    if not steps or steps[0] != (static.name, 0):
        return None
    root, found = copy(static, 0, True)
    return (root, found) if found is not None else None


# -- text ---------------------------------------------------------------------------------------------------

_NARROW = set("iljtf.,:;'|!()[]{} ")
_WIDE = set("mwMW@%")


def text_width(text: str, px: float) -> float:
    """A generous estimate of ``text``'s width in DejaVu Sans / a sans-serif at ``px`` pixels."""
    w = 0.0
    for ch in text:
        if ch in _NARROW:
            w += 0.36
        elif ch in _WIDE:
            w += 0.9
        elif ch.isupper() or ch.isdigit():
            w += 0.68
        elif ord(ch) > 0x2000:
            w += 0.85
        else:
            w += 0.6
    return w * px


def wrap(text: str, width: int = WRAP) -> list[str]:
    """``text`` in lines of at most ``width`` characters, broken at spaces (a long word stays whole)."""
    lines: list[str] = []
    line = ""
    for word in text.split(" "):
        if line and len(line) + 1 + len(word) > width:
            lines.append(line)
            line = word
        else:
            line = f"{line} {word}" if line else word
    lines.append(line)
    return lines[:4] if len(lines) <= 4 else [*lines[:3], lines[3] + " …"]


# -- the layout ---------------------------------------------------------------------------------------------


@dataclass
class Box:
    """One node placed: top-left ``x``, ``y``, size ``w`` x ``h``; ``lines`` of its label, ``parent``
    its parent's index (-1 for the root), ``path`` its node path, ``dynamic``: in the loaded subtree."""

    name: str
    kind: str
    ltm: bool
    path: str
    parent: int
    depth: int
    lines: list[str]
    w: float
    h: float
    x: float = 0.0
    y: float = 0.0
    dynamic: bool = False


def _size(node: Node) -> tuple[list[str], float, float]:
    if node.kind in ("action", "condition"):
        lines = wrap(node.name)
        tw = max(text_width(line, LABEL_PX) for line in lines)
        th = LINE_H * len(lines)
        if node.kind == "condition":  # an ellipse holds a box of about 0.72 of its axes
            return lines, max(56.0, tw / 0.78 + 10), max(30.0, th / 0.74 + 4)
        return lines, max(44.0, tw + 18), th + 14
    symbol = SYMBOLS.get(node.kind, "•")
    lines = [symbol, node.name] if node.ltm or node.kind == "decorator" else [symbol]
    tw = text_width(node.name, NAME_PX) if len(lines) > 1 else 0.0
    if node.kind == "decorator":
        return lines, max(60.0, tw * 1.5 + 20), 52.0
    return lines, max(38.0, tw + 14), 44.0 if len(lines) > 1 else 30.0


@dataclass
class Drawing:
    """A tree laid out: its boxes depth first, its size, and the dynamic branch's outline, if any."""

    boxes: list[Box]
    width: float
    height: float
    dynamic: tuple[float, float, float, float] | None = None
    dynamic_label: str = ""


def lay_out(root: Node, dynamic: Node | None = None, dynamic_label: str = "") -> Drawing:
    """Boxes for every node of ``root`` (depth first, in the trace's path order); ``dynamic``: the
    root of the loaded subtree, outlined."""
    boxes: list[Box] = []
    kids: list[list[int]] = []
    stack: list[tuple[Node, int, str, int, bool]] = [(root, -1, node_step(root.name, 0), 0, False)]
    while stack:  # depth first, iteratively (trees may be deep)
        node, parent, path, depth, dyn = stack.pop()
        dyn = dyn or node is dynamic
        lines, w, h = _size(node)
        boxes.append(Box(node.name, node.kind, node.ltm, path, parent, depth, lines, w, h, dynamic=dyn))
        kids.append([])
        me = len(boxes) - 1
        if parent >= 0:
            kids[parent].append(me)
        seen: dict[str, int] = {}
        steps = []
        for child in node.children:
            k = seen.get(child.name, 0)
            seen[child.name] = k + 1
            steps.append((child, f"{path}/{node_step(child.name, k)}"))
        stack.extend((c, me, p, depth + 1, dyn) for c, p in reversed(steps))
    n = len(boxes)
    dyn_root = next((i for i, b in enumerate(boxes) if b.dynamic), None)
    # contours, children before parents (the depth-first order reversed): per row below a node, the
    # leftmost and rightmost extent of its subtree relative to the node's centre
    contour: list[list[tuple[float, float]]] = [[] for _ in range(n)]
    offset = [0.0] * n  # a node's centre relative to its parent's
    for i in range(n - 1, -1, -1):
        b = boxes[i]
        rows = [(-b.w / 2, b.w / 2)]
        if kids[i]:
            acc = list(contour[kids[i][0]])
            placed = [0.0]
            for c in kids[i][1:]:
                cc = contour[c]
                shift = max(acc[d][1] + GAP_X - cc[d][0] for d in range(min(len(acc), len(cc))))
                for d, (lo, hi) in enumerate(cc):
                    if d < len(acc):
                        acc[d] = (min(acc[d][0], shift + lo), max(acc[d][1], shift + hi))
                    else:
                        acc.append((shift + lo, shift + hi))
                placed.append(shift)
                contour[c] = []  # no longer needed
            mid = (placed[0] + placed[-1]) / 2
            for c, x in zip(kids[i], placed, strict=True):
                offset[c] = x - mid
            rows += [(lo - mid, hi - mid) for lo, hi in acc]
        if i == dyn_root:  # the outline is a rectangle: nothing else may come inside it
            lo = min(r[0] for r in rows) - DYN_PAD - GAP_X / 2
            hi = max(r[1] for r in rows) + DYN_PAD + GAP_X / 2
            lo = min(lo, hi - text_width(dynamic_label, 11) - 2 * DYN_PAD - GAP_X)
            rows = [(lo, hi)] * len(rows)
        contour[i] = rows
    # rows: every node of a depth shares a row as tall as its tallest node
    depth_h: dict[int, float] = {}
    for b in boxes:
        depth_h[b.depth] = max(depth_h.get(b.depth, 0.0), b.h)
    row_y: dict[int, float] = {}
    y = 8.0
    for d in sorted(depth_h):
        row_y[d] = y
        y += depth_h[d] + GAP_Y
    # absolute centres, parents before children
    left = min(lo for lo, _ in contour[0]) if n else 0.0
    right = max(hi for _, hi in contour[0]) if n else 0.0
    centre = [0.0] * n
    for i, b in enumerate(boxes):
        centre[i] = (8.0 - left) if b.parent < 0 else centre[b.parent] + offset[i]
        b.x = centre[i] - b.w / 2
        b.y = row_y[b.depth] + (depth_h[b.depth] - b.h) / 2
    width = right - left + 16.0
    height = y - GAP_Y + 8
    outline = None
    if dyn_root is not None:
        members = [b for b in boxes if b.dynamic]
        x0 = min(b.x for b in members) - DYN_PAD
        x1 = max(b.x + b.w for b in members) + DYN_PAD
        x0 = min(x0, x1 - text_width(dynamic_label, 11) - 2 * DYN_PAD)
        y0 = min(b.y for b in members) - DYN_PAD
        y1 = max(b.y + b.h for b in members) + DYN_PAD + DYN_LABEL_H
        outline = (x0, y0, x1 - x0, y1 - y0)
        height = max(height, y1 + 8)
    return Drawing(boxes, width, height, outline, dynamic_label)


def variants(
    header: Mapping[str, Any], loaded: Sequence[str | None]
) -> tuple[dict[str | None, int], list[Drawing], list[str]]:
    """The drawings a run needs: the static tree, and the tree with each subtask of ``loaded`` that
    has a subtree in the slot. Returns ``{loaded subtask or None: drawing index}``, the drawings and
    notes (a subtask the header has no subtree for is drawn as the static tree)."""
    static = tree_of(header["tree"])
    slot = header.get("slot")
    subtrees = header.get("subtrees") or {}
    index: dict[str | None, int] = {None: 0}
    drawings = [lay_out(static)]
    notes: list[str] = []
    for name in dict.fromkeys(loaded):
        if name is None or name in index:
            continue
        nodes = subtrees.get(name)
        placed = _with_slot(static, slot, tree_of(nodes)) if slot and nodes else None
        if placed is None:
            index[name] = 0
            notes.append(
                f"the header has no subtree of '{name}' for the slot: its ticks show the static tree"
            )
            continue
        tree, sub = placed
        index[name] = len(drawings)
        drawings.append(lay_out(tree, sub, f"dynamically allocated: {name}"))
    return index, drawings, notes
