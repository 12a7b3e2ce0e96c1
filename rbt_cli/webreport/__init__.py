"""``rbt report TRACE.jsonl``: a self-contained HTML page of a run, from its trace (format 2).

The tree at every tick with the paper's symbols, coloured by node status (when the trace was recorded
with ``--trace-statuses``) with the loaded subtree outlined; the priorities of every subtask over time;
the events on a timeline; scene frames from ``--snapshots`` / ``--video``; the summary tables. One
file, no network: the data, the styles and the script are inlined (``page.html``, ``page.css``,
``page.js`` are package data), the frames are data URIs.

:func:`make_report` is the whole of it: read the trace (:mod:`~rbt_cli.webreport.tracefile`), read the
frames (:mod:`~rbt_cli.webreport.frames`), lay the trees out (:mod:`~rbt_cli.webreport.layout`),
build the page (:mod:`~rbt_cli.webreport.page`) and write it whole or not at all.
"""

from __future__ import annotations

import json
from pathlib import Path

from rbt_cli.errors import Problem, UsageError
from rbt_cli.files import overwrites
from rbt_cli.webreport.frames import Frames, read_gif, read_snapshots
from rbt_cli.webreport.page import Page, build, write_atomically
from rbt_cli.webreport.tracefile import ReportError, Trace, read_trace

__all__ = ["Page", "ReportError", "Trace", "make_report", "read_trace"]


def _refuse_input(output: Path, inputs: list[Path | None]) -> None:
    harm = overwrites(output, inputs)
    if harm is not None:
        raise UsageError(Problem(str(output), message=f"{harm}: choose another -o FILE.html"))


def _run_inputs(trace: Trace) -> list[Path]:
    """The scenario the trace names and that scenario's LTMs (as it names them, relative to it): the
    report must not be written over the run's inputs either."""
    named = trace.header.get("scenario")
    if not isinstance(named, str) or not named:
        return []
    scenario = Path(named)
    out = [scenario]
    try:
        doc = json.loads(scenario.read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):
        return out
    ltm = doc.get("ltm") if isinstance(doc, dict) else None
    for entry in [ltm] if isinstance(ltm, str) else ltm if isinstance(ltm, list) else []:
        if isinstance(entry, str) and not entry.startswith("rbt:"):
            out.append(scenario.parent / entry)
    return out


def _recorded(trace: Trace, key: str) -> Path | None:
    """A frame source the trace's header names (a path relative to the trace's folder), if any."""
    value = trace.header.get(key)
    if not isinstance(value, str) or not value:
        return None
    path = Path(value)
    return path if path.is_absolute() else trace.path.parent / path


def make_report(
    trace_path: Path,
    output: Path,
    *,
    snapshots: Path | None = None,
    video: Path | None = None,
    fps: float | None = None,
    frame_width: int = 480,
) -> tuple[Page, int]:
    """Write the report of the trace at ``trace_path`` to ``output``; the page and its size in bytes.

    ``snapshots``/``video``: scene frames of the same run (else those the trace's header names, if it
    names any). Raises :class:`ReportError` (exit 1) for an unusable file, :class:`UsageError` (exit 2)
    for an output that would overwrite an input (the trace, its snapshots or video)."""
    _refuse_input(output, [trace_path])
    trace = read_trace(trace_path)
    snapshots = snapshots or _recorded(trace, "snapshots")
    video = video or _recorded(trace, "video")
    _refuse_input(output, [snapshots, video, *_run_inputs(trace)])
    frames: list[Frames] = []
    notes: list[str] = []
    if snapshots is not None:
        f, n = read_snapshots(snapshots, int(trace.ticks[-1]["tick"]))
        frames.append(f)
        notes += n
    if video is not None:
        if video.suffix.lower() != ".gif":
            raise UsageError(
                Problem(
                    str(video), message="--video takes the GIF of rbt run --video FILE.gif (MP4 is not read)"
                )
            )
        times = [(int(r["tick"]), float(r["time"])) for r in trace.ticks]
        f, n = read_gif(video, times, fps=fps, width=frame_width)
        frames.append(f)
        notes += n
    page = build(trace, frames, notes)
    size = write_atomically(page.html, output)
    return page, size
