"""Reading a format-2 trace (``rbt run --trace``) for the report: the header, every tick, the summary.

The file is read line by line (a long run's trace is never held whole). Anything that is not such a
trace is a :class:`ReportError` naming the file (and the line) and what is wrong, in one line. A trace
without its summary line is an interrupted run: it is read up to its last whole tick; a last line cut
mid-way (a killed writer) is dropped with a note.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from rbt_cli.errors import Problem, RbtError
from rbt_cli.files import not_regular
from rbt_cli.runtime.trace import decode_line

#: The trace format this report reads (the header's ``format_version``).
FORMAT = 2
#: One line of a trace; a tree of 100,000 nodes stays well below.
MAX_LINE = 16 * 1024 * 1024
STATUSES = ("SUCCESS", "FAILURE", "RUNNING", "INVALID")
_TICK_FIELDS = ("tick", "time", "status", "loaded", "priorities", "events")


class ReportError(RbtError):
    """The trace, a frame source or the output of ``rbt report`` is unusable."""


@dataclass
class Trace:
    """A trace read whole: ``ticks`` are the tick records in file order (``world`` kept; they are
    small), ``summary`` None when the run was interrupted (no summary line); ``notes`` say what was
    dropped or odd."""

    path: Path
    header: dict[str, Any]
    ticks: list[dict[str, Any]]
    summary: dict[str, Any] | None
    notes: list[str] = field(default_factory=list)

    @property
    def interrupted(self) -> bool:
        """No summary line, or a summary that says the run was stopped (Ctrl-C)."""
        return self.summary is None or self.summary.get("outcome") == "interrupted"


def _fail(shown: str, message: str, line: int | None = None) -> ReportError:
    return ReportError(Problem(shown, path=f"line {line}" if line is not None else "", message=message))


def _open(path: Path, shown: str) -> IO[bytes]:
    if path.is_dir():
        raise _fail(shown, "is a folder, not a trace file (rbt run --trace FILE.jsonl writes one)")
    kind = not_regular(path)
    if kind:  # a FIFO nobody writes would be waited on forever
        raise _fail(shown, f"is {kind}, not a trace file; refused unread")
    try:
        return open(path, "rb")
    except FileNotFoundError:
        raise _fail(shown, "does not exist") from None
    except OSError as e:
        raise _fail(shown, f"cannot be read: {e.strerror}") from None


def _check_header(record: Any, shown: str) -> dict[str, Any]:
    if not isinstance(record, dict):
        raise _fail(shown, "is not a trace: its first line is not a JSON object", 1)
    if record.get("record") != "header":
        if isinstance(record.get("tick"), int):
            raise _fail(
                shown,
                "is a format-1 trace (no header line): the report needs format 2; "
                "record it again with this rbt (rbt run --trace)",
                1,
            )
        raise _fail(shown, 'is not a trace: its first line is not a header ({"record": "header", ...})', 1)
    version = record.get("format_version")
    if version != FORMAT:
        raise _fail(shown, f"trace format {version!r} is not supported (this rbt reads format {FORMAT})", 1)
    tree = record.get("tree")
    if not isinstance(tree, list) or not tree or not all(_node_ok(n) for n in tree):
        raise _fail(shown, "the header's 'tree' is missing or not a list of {path, name, kind}", 1)
    subtrees = record.get("subtrees", {})
    if not isinstance(subtrees, dict) or not all(
        isinstance(v, list) and all(_node_ok(n) for n in v) for v in subtrees.values()
    ):
        raise _fail(shown, "the header's 'subtrees' is not an object of node lists", 1)
    subtasks = record.get("subtasks", [])
    if not isinstance(subtasks, list) or not all(isinstance(s, str) for s in subtasks):
        raise _fail(shown, "the header's 'subtasks' is not a list of names", 1)
    slot = record.get("slot")
    if slot is not None and not isinstance(slot, str):
        raise _fail(shown, "the header's 'slot' is not a node path or null", 1)
    return record


def _node_ok(node: Any) -> bool:
    return (
        isinstance(node, dict)
        and isinstance(node.get("path"), str)
        and isinstance(node.get("name"), str)
        and isinstance(node.get("kind"), str)
    )


def _check_tick(record: dict[str, Any], shown: str, number: int) -> None:
    missing = [k for k in _TICK_FIELDS if k not in record]
    if missing:
        raise _fail(shown, f"tick record without {', '.join(repr(k) for k in missing)}", number)
    if not isinstance(record["tick"], int) or isinstance(record["tick"], bool) or record["tick"] < 1:
        raise _fail(shown, "'tick' is not a tick number (an integer from 1)", number)
    if not isinstance(record["time"], (int, float)) or isinstance(record["time"], bool) or record["time"] < 0:
        raise _fail(shown, "'time' is not a sim time (a number of seconds from 0)", number)
    if record["status"] not in STATUSES:
        raise _fail(shown, f"status {record['status']!r} is not one of {', '.join(STATUSES)}", number)
    if record["loaded"] is not None and not isinstance(record["loaded"], str):
        raise _fail(shown, "'loaded' is not a subtask name or null", number)
    prios = record["priorities"]
    if not isinstance(prios, dict) or not all(
        v is None or (isinstance(v, (int, float)) and not isinstance(v, bool)) for v in prios.values()
    ):
        raise _fail(shown, "'priorities' is not an object {subtask: number or null}", number)
    if not isinstance(record["events"], list) or not all(
        isinstance(e, dict) and isinstance(e.get("kind"), str) for e in record["events"]
    ):
        raise _fail(shown, "'events' is not a list of {kind, ...}", number)
    statuses = record.get("statuses")
    if statuses is not None and (
        not isinstance(statuses, dict) or not all(v in STATUSES for v in statuses.values())
    ):
        raise _fail(shown, "'statuses' is not an object {node path: status}", number)


def read_trace(path: str | os.PathLike[str]) -> Trace:
    """The trace at ``path``; :class:`ReportError` (one line: file, line, what) when it is not one."""
    path = Path(path)
    shown = os.fspath(path)
    header: dict[str, Any] | None = None
    ticks: list[dict[str, Any]] = []
    summary: dict[str, Any] | None = None
    notes: list[str] = []
    with _open(path, shown) as f:
        number = 0
        while True:
            raw = f.readline(MAX_LINE + 1)
            if not raw:
                break
            number += 1
            if len(raw) > MAX_LINE:
                raise _fail(shown, f"is longer than {MAX_LINE:,} bytes (not a trace line)", number)
            if not raw.strip():
                continue
            last = not raw.endswith(b"\n")
            try:
                record = decode_line(raw)
            except ValueError as e:
                said = str(e)
                if said.startswith("is not JSON") and last and header is not None and ticks:
                    # a writer killed mid-line: keep what is whole
                    notes.append(f"line {number} is cut off (the run was killed while writing it): dropped")
                    break
                if said.startswith("is not JSON") and number == 1:
                    said = "is not a trace: its first line " + said
                elif said == "is not UTF-8 text":
                    said += ": not a JSON Lines trace"
                raise _fail(shown, said, number) from None
            if header is None:
                header = _check_header(record, shown)
                continue
            kind = record.get("record") if isinstance(record, dict) else None
            if kind == "tick":
                _check_tick(record, shown, number)
                if summary is not None:
                    raise _fail(shown, "a tick record after the summary line", number)
                ticks.append(record)
            elif kind == "summary":
                if summary is not None:
                    raise _fail(shown, "a second summary line", number)
                summary = record
            elif kind == "header":
                raise _fail(shown, "a second header line (two traces in one file?)", number)
            else:
                raise _fail(shown, f"is not a trace record (record {kind!r})", number)
    if header is None:
        raise _fail(shown, "is empty: not a trace")
    if not ticks:
        raise _fail(shown, "holds no tick records (the run stopped before its first tick)")
    return Trace(path, header, ticks, summary, notes)
