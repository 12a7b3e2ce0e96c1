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

import os
import stat
from pathlib import Path

from rbt_cli.errors import Problem, UsageError
from rbt_cli.files import destination, is_descriptor, overwrites, refusal
from rbt_cli.runtime.trace import Trace, read_trace, spelled
from rbt_cli.webreport.frames import Frames, read_gif, read_snapshots
from rbt_cli.webreport.inputs import ReportError
from rbt_cli.webreport.page import Page, build, write_atomically

__all__ = ["Page", "ReportError", "Trace", "make_report", "read_trace"]


def _refuse_input(output: Path, inputs: list[Path | None]) -> None:
    harm = overwrites(output, inputs)
    if harm is not None:
        raise UsageError(Problem(str(output), message=f"{harm}: choose another -o FILE.html"))


#: What every page of rbt report carries in its head (page.html): a file that has it is a page to replace.
GENERATOR = b'<meta name="generator" content="rbt report">'


def _run_inputs(trace: Trace) -> list[Path]:
    """The scenario the trace names: compared with the output by name and inode, never opened (a
    trace is data: what it names outside its folder is not read)."""
    named = trace.header.get("scenario")
    return [Path(named)] if isinstance(named, str) and named else []


def _refuse_other_files(output: Path) -> None:
    """``-o`` replaces a page rbt report wrote, or an empty file, never anything else (the run's LTM
    files, its scenario: the report cannot know them without reading what the trace names, so it
    keeps off every file that is not a page). A device, FIFO or descriptor is written in place."""
    try:
        if is_descriptor(destination(output)) or not stat.S_ISREG(os.stat(output).st_mode):
            return
        with open(output, "rb") as f:
            head = f.read(4096)
    except (OSError, ValueError):  # not there (a new file), or a name the file system refuses: said later
        return
    if head and GENERATOR not in head:
        raise UsageError(
            Problem(
                str(output),
                message="exists and is not a page of rbt report: choose another -o FILE.html (or remove it)",
            )
        )


def _inside(folder: Path, value: str) -> str:
    """Why the path ``value`` a trace's header names is not a file under ``folder``, or ""."""
    named = Path(value)
    if named.is_absolute():
        return "is an absolute path, not one in the trace's folder"
    if ".." in named.parts:
        return "climbs out of the trace's folder ('..')"
    try:
        real, home = Path(os.path.realpath(folder / named)), Path(os.path.realpath(folder))
    except (OSError, ValueError):
        return "is not a path this system can read"
    if not real.is_relative_to(home):
        return "is outside the trace's folder (through a symbolic link)"
    return ""


def _recorded(trace: Trace, key: str, warnings: list[str]) -> Path | None:
    """The frame source the trace's header names (``snapshots``, ``video``: a path relative to the
    trace's folder), when it is under that folder and fit to read; else None, with one located warning
    (the page is made without it). A trace is data: it never makes the report read elsewhere."""
    value = trace.header.get(key)
    if value is None:
        return None
    path = trace.path.parent / str(value)
    why = _inside(trace.path.parent, str(value))
    if not why and key == "snapshots":
        why = "" if path.is_dir() else refusal(path, "a folder") or "is a file, not a folder"
    elif not why:
        why = refusal(path, "a GIF")
        if not why and path.suffix.lower() != ".gif":
            why = "is not a .gif (the report reads the GIF of rbt run --video FILE.gif)"
    if not why and _linked(path):
        why = "has other hard links (it may be a file outside the trace's folder)"
    if why:
        said = f"header field '{key}': {spelled(value)} {why}; left out"
        warnings.append(Problem(os.fspath(trace.path), path="line 1", message=said).render())
        return None
    return path


def _linked(path: Path) -> bool:
    """A file with other hard links: the same bytes may be a file anywhere on the file system."""
    try:
        st = os.stat(path)
    except OSError:
        return False
    return not stat.S_ISDIR(st.st_mode) and st.st_nlink > 1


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
    names any under its own folder: see :func:`_recorded`). Raises :class:`ReportError` (exit 1) for an
    unusable file, :class:`UsageError` (exit 2) for an output that would overwrite an input (the trace,
    its snapshots or video, the scenario it names) or a ``--video`` that is not a GIF."""
    if video is not None and video.suffix.lower() != ".gif":
        raise UsageError(
            Problem(str(video), message="--video takes the GIF of rbt run --video FILE.gif (MP4 is not read)")
        )
    _refuse_input(output, [trace_path])
    trace = read_trace(trace_path)
    warnings: list[str] = []
    sources = {"snapshots": snapshots, "video": video}  # given on the command line
    recorded = {k: _recorded(trace, k, warnings) for k, v in sources.items() if v is None}
    chosen = {k: v or recorded.get(k) for k, v in sources.items()}
    _refuse_input(output, [*chosen.values(), *_run_inputs(trace)])
    _refuse_other_files(output)
    frames: list[Frames] = []
    notes: list[str] = []
    times = [(int(r["tick"]), float(r["time"])) for r in trace.ticks]
    for key, path in chosen.items():
        if path is None:
            continue
        try:
            if key == "snapshots":
                f, n = read_snapshots(path, times[-1][0], confined=key in recorded)
            else:
                f, n = read_gif(path, times, fps=fps, width=frame_width)
        except ReportError as e:
            if key not in recorded:
                raise
            said = f"header field '{key}': {'; '.join(p.render() for p in e.problems)}; left out"
            warnings.append(Problem(os.fspath(trace.path), path="line 1", message=said).render())
            continue
        frames.append(f)
        notes += n
    page = build(trace, frames, notes, warnings)
    size = write_atomically(page.html, output)
    return page, size
