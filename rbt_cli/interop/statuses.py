"""Per-node statuses in traces: reading one tick of a JSON Lines trace back, and the tree at that tick
ready to draw.

A trace record of ``rbt run --trace`` holds one tick's summary (``tick``, ``time``, ``status``, ``loaded``,
``priorities``, ``events``, ``nodes``, ``tick_ns``), not the status of every node. The optional field
``statuses`` adds that: ``{path: status}`` for every node whose status is not ``INVALID`` after the
tick, where a path is the node's position as dotted child indices from the root (``"0"`` is the root,
``"0.1"`` its second child, ``"0.1.0"`` that one's first child). Paths follow the child order of the
instantiated plan, so a renderer that rebuilds the same tree finds each node again.

``rbt run --trace FILE.jsonl --trace-statuses`` writes it (``RunOptions.trace_statuses``), using
:meth:`rbt_cli.tree.rbt.Rbt.statuses` after each tick has been timed.

Both trace formats are read. Format 1 (no header line, tick lines only) keys ``statuses`` by the
dotted paths above. Format 2 (``rbt_cli.runtime.trace``: a header line with ``format_version`` 2,
``"record": "tick"`` lines, a summary line) keys them by node paths of names (``rbt_root/sequence_1``,
see :func:`rbt_cli.runtime.trace.split_path`); :func:`read_tick` skips the header and summary and
returns the tick record with ``format_version`` added, and :func:`tick_view` maps node paths onto the
rebuilt tree (a path it cannot find there is left uncoloured, with a warning).
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

from rbt_cli.errors import Problem, RbtError
from rbt_cli.events import describe
from rbt_cli.files import not_regular
from rbt_cli.interop.dot import Colouring
from rbt_cli.ltm.model import LtmIndex
from rbt_cli.runtime.trace import decode_line, plan_paths, split_path
from rbt_cli.tree.instantiate import PlanNode, count, find_slot, replace_at

if TYPE_CHECKING:
    pass

STATUSES = ("SUCCESS", "FAILURE", "RUNNING", "INVALID")
MAX_TRACE_LINE = 16 * 1024 * 1024  # one record; a tree of 100,000 nodes stays well below


class TraceError(RbtError):
    """A trace file is unreadable, or has no usable record at the tick asked for."""


def _refuse_special(path: str | os.PathLike[str], shown: str) -> None:
    """A FIFO (or a device) is refused unread: nobody writing it, reading would wait forever."""
    kind = not_regular(Path(path))
    if kind:
        raise TraceError(Problem(shown, message=f"is {kind}, not a trace file; refused unread"))


def read_tick(path: str | os.PathLike[str], tick: int) -> dict[str, Any]:
    """The record of ``tick`` in the JSON Lines trace at ``path``; :class:`TraceError` names the line."""
    shown = os.fspath(path)
    seen: list[int] = []
    _refuse_special(path, shown)
    try:
        f: IO[bytes] = open(path, "rb")  # noqa: SIM115 -- closed below
    except FileNotFoundError:
        raise TraceError(Problem(shown, message="does not exist")) from None
    except OSError as e:
        raise TraceError(Problem(shown, message=f"cannot be read: {e.strerror}")) from None
    version = 1
    with f:
        for number, raw in enumerate(_lines(f, shown), start=1):
            if not raw.strip():
                continue
            try:
                record = decode_line(raw)
            except ValueError as e:
                raise TraceError(Problem(shown, path=f"line {number}", message=str(e))) from None
            kind = record.get("record") if isinstance(record, dict) else None
            if kind == "header":
                version = record.get("format_version", 1)
                if not isinstance(version, int) or version > 2:
                    raise TraceError(
                        Problem(
                            shown, path=f"line {number}", message=f"trace format {version!r} is not 1 or 2"
                        )
                    )
                continue
            if kind == "summary":
                continue
            if not isinstance(record, dict) or not isinstance(record.get("tick"), int):
                raise TraceError(
                    Problem(shown, path=f"line {number}", message="is not a trace record (no integer 'tick')")
                )
            if record["tick"] == tick:
                _check_record(record, shown, number, version)
                return {**record, "format_version": version}
            seen.append(record["tick"])
    if not seen:
        raise TraceError(Problem(shown, message="holds no trace records"))
    raise TraceError(
        Problem(shown, message=f"has no record of tick {tick} (it holds ticks {min(seen)} to {max(seen)})")
    )


def _lines(f: IO[bytes], shown: str) -> Iterator[bytes]:
    while True:
        line = f.readline(MAX_TRACE_LINE + 1)
        if not line:
            return
        if len(line) > MAX_TRACE_LINE:
            raise TraceError(Problem(shown, message=f"has a line over {MAX_TRACE_LINE:,} bytes"))
        yield line


def _check_record(record: Mapping[str, Any], shown: str, number: int, version: int = 1) -> None:
    def bad(message: str) -> TraceError:
        return TraceError(Problem(shown, path=f"line {number}", message=message))

    if record.get("status") not in STATUSES:
        raise bad(f"status {record.get('status')!r} is not one of {', '.join(STATUSES)}")
    loaded = record.get("loaded")
    if loaded is not None and not isinstance(loaded, str):
        raise bad("'loaded' must be a subtask name or null")
    statuses = record.get("statuses")
    if statuses is None:
        return
    if not isinstance(statuses, dict):
        raise bad("'statuses' must be an object {path: status}")
    for key, value in statuses.items():
        if version >= 2:
            try:
                split_path(key)
            except ValueError as e:
                raise bad(f"'statuses' entry {key!r}: {e}") from None
            if value not in STATUSES:
                raise bad(f"'statuses' entry {key!r}: {value!r} is not SUCCESS|FAILURE|RUNNING|INVALID")
        elif not all(part.isdigit() for part in key.split(".")) or value not in STATUSES:
            raise bad(
                f"'statuses' entry {key!r}: {value!r} is not 'dotted.path': SUCCESS|FAILURE|RUNNING|INVALID"
            )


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


def read_header(path: str | os.PathLike[str]) -> dict[str, Any] | None:
    """The header record of a format-2 trace (its first line), or None for a format-1 trace."""
    shown = os.fspath(path)
    _refuse_special(path, shown)
    try:
        with open(path, "rb") as f:
            first = f.readline(MAX_TRACE_LINE)
    except OSError as e:
        raise TraceError(Problem(shown, message=f"cannot be read: {e.strerror}")) from None
    try:
        record = decode_line(first)
    except ValueError:
        return None
    return record if isinstance(record, dict) and record.get("record") == "header" else None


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
