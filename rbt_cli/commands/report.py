"""``rbt report TRACE.jsonl -o run.html``: one self-contained HTML page of a run, from its trace."""

from __future__ import annotations

from pathlib import Path

import typer

from rbt_cli.commands._common import err_console, guarded, say
from rbt_cli.errors import UsageError
from rbt_cli.files import is_special, is_stdout
from rbt_cli.markup import plain
from rbt_cli.text import escape


def register(app: typer.Typer) -> None:
    app.command("report")(report)


@guarded
def report(
    trace: Path = typer.Argument(
        ...,
        metavar="TRACE.jsonl",
        help="A trace of rbt run --trace FILE.jsonl (format 2; add --trace-statuses for node colours).",
        show_default=False,
    ),
    output: Path | None = typer.Option(
        None,
        "--output",
        "-o",
        metavar="FILE.html",
        help="Where to write the page (default: the trace's name with .html). Written whole or not at all.",
        show_default=False,
    ),
    snapshots: Path | None = typer.Option(
        None,
        "--snapshots",
        metavar="DIR",
        help="The folder rbt run --snapshots DIR wrote for the same run: its PNGs are shown at their ticks.",
    ),
    video: Path | None = typer.Option(
        None,
        "--video",
        metavar="FILE.gif",
        help="The GIF rbt run --video FILE.gif made of the same run: its frames are shown at their ticks.",
    ),
    fps: float | None = typer.Option(
        None,
        "--fps",
        min=0.1,
        help="The --fps the video was filmed at (default: read from the GIF's frame delay).",
    ),
    frame_width: int = typer.Option(
        480,
        "--frame-width",
        min=64,
        metavar="PX",
        help="Video frames are scaled down to this width in the page (smaller page, smaller frames).",
    ),
) -> None:
    """Write a self-contained HTML page of a run, from its trace.

    One file, no network: open it from disk, attach it to a paper.

    A slider (play, ←/→, Home/End) walks the ticks. The tree is drawn with
    the paper's symbols (→ sequence, ? fallback, ⇉ parallel, ellipses for
    conditions, boxes for actions), each node coloured by its status at the
    tick (SUCCESS, FAILURE, RUNNING; grey: not ticked), the subtree the
    Instantiator loaded outlined in orange. Below: every subtask's priority
    over time with the tick marked, the events on a timeline (click one to
    jump to its tick), and the summary tables. With --snapshots / --video
    from the same run, the scene at the tick is shown beside the tree.

    Record the run with --trace-statuses for node colours (without them only
    the root is coloured). A trace cut short (an interrupted run) is shown up
    to its last tick, and the page says so.

    A trace is data: every line is checked against rbt schema trace (a bad
    one is an error naming the line and the field), and only the files the
    command line names are read, or, without --snapshots / --video, those the
    trace's header names inside the trace's own folder (anything else it
    names is a warning, and the page is made without it).

    Examples:

      rbt run scenarios/disturbance.json --trace out/d.jsonl \\
          --trace-statuses --snapshots out/snap --video out/d.gif

      rbt report out/d.jsonl -o out/d.html --snapshots out/snap --video out/d.gif

      rbt report out/case1.jsonl            # writes out/case1.html
    """
    from rbt_cli.webreport import make_report

    if output is None:
        output = trace.with_suffix(".html")
        if output == trace:
            raise UsageError(f"{trace} already ends in .html: give -o FILE.html")
    page, size = make_report(
        trace, output, snapshots=snapshots, video=video, fps=fps, frame_width=frame_width
    )
    for warning in page.warnings:  # what the trace named and the page was made without
        err_console.print(f"[yellow]warning:[/] {plain(warning)}", markup=True, highlight=False, emoji=False)
    notes = list(page.notes)
    to_stdout = is_stdout(output)  # -o /dev/stdout: the page is stdout, the summary goes to stderr
    if output.suffix.lower() not in (".html", ".htm") and not (to_stdout or is_special(output)):
        notes.append(f"{output} does not end in .html: a browser may not open it as a page")
    for note in notes:
        err_console.print(f"[yellow]note:[/] {plain(note)}", markup=True, highlight=False, emoji=False)
    parts = [f"{page.ticks} ticks", f"{page.events} events"]
    parts.append("node statuses" if page.statuses else "no node statuses (record with --trace-statuses)")
    if page.frames:
        parts.append(f"{page.frames} frames")
    if page.interrupted:
        parts.append("interrupted run")
    say(f"wrote {escape(str(output))} ({size / 1024:,.0f} KiB): {', '.join(parts)}", err=to_stdout)
