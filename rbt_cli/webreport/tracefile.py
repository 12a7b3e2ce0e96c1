"""Reading a format-2 trace (``rbt run --trace``) for the report: the header, every tick, the summary.

The file is read line by line (a long run's trace is never held whole). Anything that is not such a
trace is a :class:`ReportError` naming the file (and the line) and what is wrong, in one line. A trace
without its summary line is an interrupted run: it is read up to its last whole tick; a last line cut
mid-way (a killed writer) is dropped with a note.
"""

from __future__ import annotations

import os
import stat
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from rbt_cli.errors import Problem, RbtError
from rbt_cli.files import kind_of
from rbt_cli.runtime.trace import MAX_LINE, decode_line, located, record_problems, spelled

#: The trace format this report reads (the header's ``format_version``).
FORMAT = 2
#: The largest file the report reads (the trace, a GIF, a snapshot; the snapshots of a run together): a
#: sim trace takes about 2.3 KB a tick, so this is a run of 100,000 ticks (almost an hour of sim time
#: at 30 Hz, ninety times the longest run the README measures), and a GIF or a PNG of rbt run is a few
#: MB. A bigger file is not one rbt wrote, and reading it would fill the memory the page is built in.
MAX_FILE = 256 * 1024 * 1024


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


def refusal(path: Path, noun: str) -> str:
    """Why the file at ``path`` is not read as ``noun`` ("a GIF"), or "": a folder, a FIFO (nobody
    writing it, reading would wait forever), a device (``/dev/zero`` never ends), anything over
    :data:`MAX_FILE`. Asked of the file itself (``stat``), never by opening it."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return "does not exist"
    except OSError as e:
        return f"cannot be read: {e.strerror}"
    if not stat.S_ISREG(st.st_mode):
        return f"is {kind_of(st.st_mode)}, not {noun}"
    if st.st_size > MAX_FILE:
        return f"is {st.st_size:,} bytes, more than rbt writes ({MAX_FILE // 2**20} MiB at most)"
    return ""


def refused(path: Path, noun: str) -> ReportError | None:
    """The error for an input the command line names that :func:`refusal` refuses, or None."""
    why = refusal(path, noun)
    if not why:
        return None
    there = not why.startswith(("does not exist", "cannot be read"))
    return ReportError(Problem(os.fspath(path), message=why + ("; refused unread" if there else "")))


def _open(path: Path, shown: str) -> IO[bytes]:
    if path.is_dir():
        raise _fail(shown, "is a folder, not a trace file (rbt run --trace FILE.jsonl writes one)")
    error = refused(path, "a trace file")
    if error:
        raise error
    try:
        return open(path, "rb")
    except FileNotFoundError:
        raise _fail(shown, "does not exist") from None
    except OSError as e:
        raise _fail(shown, f"cannot be read: {e.strerror}") from None


def _check(record: Any, shown: str, number: int) -> None:
    """Every problem the one trace checker finds on line ``number``, located: the report stops there."""
    problems = record_problems(record)
    if problems:
        raise ReportError(located(shown, number, problems))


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
        raise _fail(
            shown, f"trace format {spelled(version)} is not supported (this rbt reads format {FORMAT})", 1
        )
    _check(record, shown, 1)
    return record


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
            _check(record, shown, number)
            if kind == "tick":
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
