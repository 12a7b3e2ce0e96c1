"""One tick of a trace as a picture: the tree at that tick, coloured by the node statuses it records.

A trace record of ``rbt run --trace`` holds one tick's summary (``tick``, ``time``, ``status``, ``loaded``,
``priorities``, ``events``, ``nodes``, ``tick_ns``), not the status of every node. The optional field
``statuses`` adds that (``rbt run --trace FILE.jsonl --trace-statuses``): ``{path: status}`` for every
node whose status is not ``INVALID`` after the tick. Format 1 keys it by dotted child indices from the
root (``"0"`` the root, ``"0.1"`` its second child); format 2 by node paths of names
(``rbt_root/sequence_1``, see :func:`rbt_cli.runtime.trace.split_path`). The trace is read by
``rbt_cli.runtime.trace.read_tick``; :func:`tick_view` maps its node paths onto the rebuilt tree (a
path it cannot find there is left uncoloured, with a warning).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from rbt_cli.events import describe
from rbt_cli.interop.dot import Colouring
from rbt_cli.ltm.model import LtmIndex
from rbt_cli.runtime.trace import TraceError, plan_paths
from rbt_cli.tree.instantiate import PlanNode, count, find_slot, replace_at

# -- one tick of a trace as a picture ---------------------------------------------------------------------


def _dotted(root: PlanNode, statuses: Mapping[str, str], warnings: list[str]) -> dict[str, str]:
    """Format 2 statuses (by node path) keyed by the dotted paths of ``root``'s nodes."""
    dotted = {path: d for d, path, _ in plan_paths(root)}
    out: dict[str, str] = {}
    missing = 0
    for path, status in statuses.items():
        d = dotted.get(path)
        if d is None:
            missing += 1
        else:
            out[d] = status
    if missing:
        warnings.append(f"{missing} node paths of the trace are not in the rebuilt tree: left uncoloured")
    return out


@dataclass(frozen=True)
class TickView:
    """The tree at one tick of a trace, ready to draw, and what could not be matched."""

    root: PlanNode
    colouring: Colouring
    title: str
    warnings: tuple[str, ...] = ()


def _plan_of(nodes: Sequence[Mapping[str, Any]]) -> PlanNode:
    """The plan whose nodes a header lists (``{"path", "name", "kind"}``, depth first, in child order)."""
    from rbt_cli.runtime.trace import node_path, split_path

    children: dict[str | None, list[str]] = {}
    info: dict[str, Mapping[str, Any]] = {}
    for n in nodes:
        steps = split_path(n["path"])
        info[n["path"]] = n
        children.setdefault(node_path(steps[:-1]) if len(steps) > 1 else None, []).append(n["path"])

    def build(path: str) -> PlanNode:
        n = info[path]
        kids = tuple(build(c) for c in children.get(path, []))
        return PlanNode(n["kind"], n["name"], kids, origin=n["name"] if n.get("ltm") else "")

    return build(children[None][0])


def plans_from_header(header: Mapping[str, Any]) -> tuple[PlanNode, dict[str, PlanNode]]:
    """The static tree and every subtask's plan, from a format-2 trace's header alone."""
    static = _plan_of(header["tree"])
    return static, {name: _plan_of(nodes) for name, nodes in (header.get("subtrees") or {}).items() if nodes}


def tick_view(
    index: LtmIndex | None,
    task: str,
    record: Mapping[str, Any],
    *,
    bindings: Mapping[str, str] | None = None,
    subtask_plans: Mapping[str, PlanNode] | None = None,
    static_root: PlanNode | None = None,
) -> TickView:
    """The tree of ``task`` at the tick of ``record``: the loaded subtask's plan in the slot (when
    ``subtask_plans`` holds it; else a stand-in leaf naming it), coloured by the record's statuses, or
    by the root's status alone when the record has none. ``static_root``: the static tree as a trace's
    header gives it (then ``index`` is not needed)."""
    if static_root is None:
        from rbt_cli.tree.instantiate import Instantiator

        if index is None:
            raise TraceError("drawing a trace needs its LTM, or a trace whose header holds the tree")
        static_root = Instantiator(index, partial=True).compile(task, bindings).root
    root = static_root
    static_nodes = count(root)
    slot = find_slot(root)
    loaded = record.get("loaded")
    warnings: list[str] = []
    dynamic, label = None, ""
    if slot is not None and loaded is not None:
        plan = (subtask_plans or {}).get(loaded)
        if plan is None:
            size = int(record.get("nodes", 0)) - (static_nodes - 1)
            plan = PlanNode("action", f"{loaded}: {size} nodes (pass --scenario to draw them)")
            if subtask_plans is not None:
                warnings.append(f"the scenario has no subtask '{loaded}'")
        root = replace_at(root, slot, plan)
        dynamic, label = slot, f"dynamically allocated: {loaded}"
        if subtask_plans and loaded in subtask_plans and count(root) != record.get("nodes"):
            warnings.append(
                f"the trace says {record.get('nodes')} nodes at this tick, the rebuilt tree has "
                f"{count(root)}: was it recorded with another LTM or scenario?"
            )
    statuses = record.get("statuses")
    if statuses is not None and record.get("format_version", 1) >= 2:
        statuses = _dotted(root, statuses, warnings if subtask_plans is not None else [])
    caption = [
        f"tick {record['tick']} · t = {float(record.get('time', 0.0)):.2f} s · root {record['status']}"
    ]
    events = [describe(e) for e in record.get("events", []) if isinstance(e, dict)]
    if events:
        caption.append("events: " + "; ".join(events))
    prios = record.get("priorities") or {}
    if isinstance(prios, dict) and prios:
        shown = ", ".join(f"{k} {'–' if v is None else f'{float(v):.2f}'}" for k, v in prios.items())
        caption.append(f"priorities: {shown}")
    if statuses is None:
        caption.append("this trace records no per-node statuses: only the root is coloured")
    colouring = Colouring(
        statuses=statuses,
        root_status=str(record["status"]),
        dynamic=dynamic,
        dynamic_label=label,
        caption=tuple(caption),
    )
    return TickView(root, colouring, f"{task} at tick {record['tick']}", tuple(warnings))
