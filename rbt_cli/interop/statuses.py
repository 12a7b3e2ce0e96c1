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
see :func:`rbt_cli.runtime.trace.split_path`); :func:`read_tick` checks every line up to the tick with
the one trace checker (:func:`rbt_cli.runtime.trace.record_problems`), skips the header and summary and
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
from rbt_cli.runtime.trace import (
    MAX_LINE,
    TRACE_FORMAT_VERSION,
    decode_line,
    located,
    plan_paths,
    record_problems,
    spelled,
)
from rbt_cli.tree.instantiate import PlanNode, count, find_slot, replace_at

if TYPE_CHECKING:
    pass


class TraceError(RbtError):
    """A trace file is unreadable, or has no usable record at the tick asked for."""


def read_tick(path: str | os.PathLike[str], tick: int) -> dict[str, Any]:
    """The record of ``tick`` in the JSON Lines trace at ``path``, with ``format_version`` added.
    Every line read up to it is checked (:func:`rbt_cli.runtime.trace.record_problems`): a bad one is a
    :class:`TraceError` naming the line and the field."""
    shown = os.fspath(path)
    seen: list[int] = []
    version = 1
    with _open(path, shown) as f:
        for number, raw in enumerate(_lines(f, shown), start=1):
            if not raw.strip():
                continue
            record = _decoded(raw, shown, number)
            if number == 1 and isinstance(record, dict) and record.get("record") == "header":
                version = _version(record, shown)
            problems = record_problems(record, version)
            if problems:
                raise TraceError(located(shown, number, problems))
            if version >= 2 and record["record"] != "tick":
                if record["record"] == "header" and number > 1:
                    raise TraceError(Problem(shown, path=f"line {number}", message="a second header line"))
                continue
            if record["tick"] == tick:
                return {**record, "format_version": version}
            seen.append(record["tick"])
    if not seen:
        raise TraceError(Problem(shown, message="holds no trace records"))
    raise TraceError(
        Problem(shown, message=f"has no record of tick {tick} (it holds ticks {min(seen)} to {max(seen)})")
    )


def _open(path: str | os.PathLike[str], shown: str) -> IO[bytes]:
    """The trace at ``path`` open for reading; a FIFO or a device is refused unopened (nobody writing
    it, reading would wait forever, or never end)."""
    kind = not_regular(Path(path))
    if kind:
        raise TraceError(Problem(shown, message=f"is {kind}, not a trace file; refused unread"))
    if Path(path).is_dir():
        raise TraceError(Problem(shown, message="is a folder, not a trace file"))
    try:
        return open(path, "rb")
    except FileNotFoundError:
        raise TraceError(Problem(shown, message="does not exist")) from None
    except OSError as e:
        raise TraceError(Problem(shown, message=f"cannot be read: {e.strerror}")) from None


def _decoded(raw: bytes, shown: str, number: int) -> Any:
    try:
        return decode_line(raw)
    except ValueError as e:
        raise TraceError(Problem(shown, path=f"line {number}", message=str(e))) from None


def _version(header: Mapping[str, Any], shown: str) -> int:
    version = header.get("format_version", 1)
    if version != TRACE_FORMAT_VERSION:
        raise TraceError(
            Problem(shown, path="line 1", message=f"trace format {spelled(version)} is not 1 or 2")
        )
    return TRACE_FORMAT_VERSION


def _lines(f: IO[bytes], shown: str) -> Iterator[bytes]:
    number = 0
    while True:
        line = f.readline(MAX_LINE + 1)
        if not line:
            return
        number += 1
        if len(line) > MAX_LINE:
            raise TraceError(
                Problem(shown, path=f"line {number}", message=f"is longer than {MAX_LINE:,} bytes")
            )
        yield line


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
    """The header record of a format-2 trace (its first line, checked), or None for a format-1 trace."""
    shown = os.fspath(path)
    with _open(path, shown) as f:
        first = next(_lines(f, shown), b"")
    try:
        record = decode_line(first)
    except ValueError:
        return None  # read_tick says what is wrong with it
    if not isinstance(record, dict) or record.get("record") != "header":
        return None
    _version(record, shown)
    problems = record_problems(record)
    if problems:
        raise TraceError(located(shown, 1, problems))
    return record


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
