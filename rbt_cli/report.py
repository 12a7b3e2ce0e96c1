"""Rendering: trace lines, summary tables, trees and progress. The only library module importing rich."""

from __future__ import annotations

import os
from collections.abc import Iterable

from rich.console import Console
from rich.markup import escape as markup_escape
from rich.status import Status
from rich.table import Table

from rbt_cli.errors import escape as _escape
from rbt_cli.events import describe
from rbt_cli.runtime.observers import Observer
from rbt_cli.runtime.records import RunResult, TickRecord, goals_by_object


def escape(text: str) -> str:
    """User or plugin text as rich prints it verbatim: control characters escaped, never markup."""
    return markup_escape(_escape(text))


def trace_line(rec: TickRecord, *, verbose: bool = False) -> str | None:
    """A compact line for a tick with events; every tick when ``verbose``. None: nothing to print."""
    parts = trace_parts(rec, verbose=verbose)
    return None if parts is None else f"{parts[0]} {parts[1]}"


def trace_parts(rec: TickRecord, *, verbose: bool = False) -> tuple[str, str] | None:
    """:func:`trace_line` as its head (tick, time, status) and its body (the events)."""
    if not rec.events and not verbose:
        return None
    head = f"[dim]tick {rec.tick:>5}  t={rec.time:7.2f}s[/]  {rec.status:<7}"
    body = "; ".join(describe(e, markup=True) for e in rec.events)
    if verbose:
        prios = " ".join(f"{escape(k)}={'-' if v is None else f'{v:.3f}'}" for k, v in rec.priorities.items())
        body = (
            body + "  " if body else ""
        ) + f"[dim]{rec.nodes} nodes  {rec.tick_ns / 1000:.1f} µs  {prios}[/]"
    return head, body


def wrapped(head: str, body: str) -> Table:
    """A trace line for a terminal: the body wraps between words, under itself (the head's column
    stays clear), never mid-word at the terminal's edge."""
    grid = Table.grid(padding=(0, 1))
    grid.add_column(no_wrap=True)
    grid.add_column(overflow="fold")
    grid.add_row(head, body)
    return grid


def _same_terminal(a: Console, b: Console) -> bool:
    """Whether two consoles write to one terminal (stdout and stderr both on the same tty)."""
    if not (a.is_terminal and b.is_terminal):
        return False
    try:
        return os.path.samestat(os.fstat(a.file.fileno()), os.fstat(b.file.fileno()))
    except (OSError, ValueError, AttributeError):  # no file descriptor (a StringIO, a proxy)
        return False


class TraceLines(Observer):
    """The live output of ``rbt run``: a trace line per tick with events (every tick when ``verbose``)
    on ``console``, and every 15 ticks the spinner's text on ``status`` (goals met, running subtask).

    While the spinner is live on the same terminal, the lines go through the spinner's console: a
    second Console writes past rich's Live (rich unwraps its stdout proxy, ``rich_proxied_file``), so
    the spinner, left without a newline, would be glued in front of every line. Printed through the
    Live's console, rich erases the spinner, prints the line at column 0 and redraws the spinner
    under it. Piped or redirected stdout is written to as before."""

    def __init__(
        self, console: Console | None, verbose: bool, status: Status | None, goals: Iterable[str]
    ) -> None:
        if console is not None and status is not None and _same_terminal(console, status.console):
            console = status.console  # see the class docstring
        self.console, self.verbose, self.status = console, verbose, status
        self.goals = sorted(set(goals))

    def ticked(self, record: TickRecord) -> None:
        if self.console is not None:
            parts = trace_parts(record, verbose=self.verbose)
            if parts is not None and self.console.is_terminal:  # as wide as the terminal, no wider
                self.console.print(wrapped(*parts), highlight=False)
            elif parts is not None:  # a pipe or a file: one line per tick, whatever its length
                self.console.print(f"{parts[0]} {parts[1]}", highlight=False, soft_wrap=True)
        if self.status is not None and record.tick % 15 == 0 and record.observation is not None:
            done = sum(1 for k in self.goals if record.observation.conditions.get(k))
            running = record.loaded or "-"
            self.status.update(f"t={record.time:6.1f} s  goals {done}/{len(self.goals)}  running: {running}")


def _ms(ns: float) -> str:
    return f"{ns / 1e6:.3f}"


def summary_tables(result: RunResult, console: Console) -> None:
    subs = Table(title="Subtasks", title_justify="left")
    for col in ("subtask", "object", "loads", "start (s)", "end (s)", "preemptions"):
        subs.add_column(col, justify="left" if col in ("subtask", "object") else "right")
    for s in result.subtasks:
        subs.add_row(
            escape(s.name),
            escape(s.object),
            str(s.loads),
            "-" if s.start is None else f"{s.start:.2f}",
            "-" if s.end is None else f"{s.end:.2f}",
            str(s.preemptions),
        )
    console.print(subs)
    summary = result.summary()
    timing = Table(title="Timing", title_justify="left")
    timing.add_column("measure")
    timing.add_column("value", justify="right")
    timing.add_row("ticks", str(result.ticks))
    timing.add_row("total tick compute (ms)", f"{result.tick_time_ms:.3f}")
    timing.add_row("median tick (ms)", f"{summary['tick_ms']['median']:.4f}")
    timing.add_row("p99 tick (ms)", f"{summary['tick_ms']['p99']:.4f}")
    timing.add_row("instantiating (ms)", f"{result.instantiation_ns / 1e6:.3f}")
    timing.add_row("nodes min / max", f"{result.nodes_min} / {result.nodes_max}")
    if result.world_stats:
        stats = result.world_stats
        timing.add_row("physics (s, wall)", f"{stats.get('physics_s', result.step_s):.3f}")
        if "ik_s" in stats:
            timing.add_row("IK (s, wall)", f"{stats['ik_s']:.3f}")
        timing.add_row("sim time (s)", f"{result.sim_time_s:.2f}")
        timing.add_row("wall time (s, no rendering)", f"{result.wall_time_s:.3f}")
        rtf = result.sim_time_s / result.wall_time_s if result.wall_time_s else 0.0
        timing.add_row("real-time factor", f"{rtf:.1f}x")
    console.print(timing)
    if result.objects:
        console.print(objects_table(result))


def objects_table(result: RunResult) -> Table:
    """Every object at the end: where it is, and the goals of the subtasks bound to it, each as the
    world senses it (an object no subtask is bound to has no goal of its own)."""
    goals = {
        obj: [f"{'[green]✓[/]' if holds else '[red]✗[/]'} {escape(label)}" for label, holds in held]
        for obj, held in goals_by_object((st.object, st.goal) for st in result.subtasks).items()
    }
    table = Table(title="Objects", title_justify="left")
    for col in ("object", "position (m)", "goal at the end"):
        table.add_column(col)
    for name, o in result.objects.items():
        where = (
            "[dim]absent[/]"
            if o["position"] is None
            else "[" + ", ".join(f"{v:.3f}" for v in o["position"]) + "]"
        )
        table.add_row(escape(name), where, "\n".join(goals.get(name, [])) or "[dim]-[/]")
    return table


def outcome_line(result: RunResult) -> str:
    colour = "green" if result.goal_reached else "red"
    return f"[bold {colour}]{result.outcome.value}[/]: {escape(result.message)}"
