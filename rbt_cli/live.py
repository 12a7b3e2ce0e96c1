"""``rbt run --live``: a live terminal view of a run (rich), as an observer.

The view shows the tree at the last tick coloured by status (SUCCESS green, FAILURE red, RUNNING
yellow, not ticked dim), the dynamically loaded branch marked, a bar per subtask priority, the running
skill and its phase, and the last events. The tree is rebuilt from each record the way ``rbt show
--trace`` does it (:func:`rbt_cli.interop.statuses.tick_view`: the loaded subtask's plan put into the
slot), so the run must collect statuses (``RunOptions(trace_statuses=True)``).

Cheap by construction: the view is rebuilt and redrawn at most ``refresh_hz`` times a second (10 by
default), never per tick; between redraws a tick costs only keeping its record and its events. When
the console is not a terminal, :class:`LiveView` prints the plain trace lines instead.
"""

from __future__ import annotations

import time
from collections import deque
from typing import TYPE_CHECKING

from rich.console import Console, ConsoleOptions, Group, RenderableType, RenderResult
from rich.live import Live
from rich.segment import Segment
from rich.table import Table
from rich.text import Text
from rich.tree import Tree

from rbt_cli.interop.dot import SYMBOLS, decorator_text
from rbt_cli.interop.statuses import tick_view
from rbt_cli.report import event_markup, trace_line
from rbt_cli.runtime.observers import Observer
from rbt_cli.runtime.records import RunResult, TickRecord

if TYPE_CHECKING:
    from rbt_cli.scenario.check import CompiledScenario
    from rbt_cli.scenario.model import Scenario
    from rbt_cli.tree.instantiate import PlanNode

STYLE = {"SUCCESS": "green", "FAILURE": "red", "RUNNING": "yellow"}
BAR = 20


def _label(node: PlanNode) -> str:
    if node.kind in ("action", "condition"):
        return f"{'A' if node.kind == 'action' else 'C'}({node.name})"
    head = SYMBOLS[node.kind]
    if node.kind == "decorator":
        head += f" {decorator_text(node.decorator)}"
    return f"{head} {node.name}" if node.origin else head


def tree_of(root: PlanNode, statuses: dict[str, str] | None, dynamic: str | None, dynamic_label: str) -> Tree:
    """``root`` as a rich Tree: each node styled by its status at ``statuses`` (by dotted path); the
    branch at ``dynamic`` outlined (orange, with ``dynamic_label``)."""
    statuses = statuses or {}

    def text(node: PlanNode, path: str) -> Text:
        status = statuses.get(path)
        style = STYLE.get(status or "", "dim")
        out = Text(_label(node), style=style)
        if status:
            out.append(f"  {status}", style=f"{style} italic")
        if path == dynamic:
            out.append(f"  ◀ {dynamic_label}", style="bold dark_orange")
        return out

    top = Tree(text(root, "0"), guide_style="dim")
    stack: list[tuple[Tree, PlanNode, str]] = [(top, root, "0")]
    while stack:
        branch, node, path = stack.pop()
        for i, child in enumerate(node.children):
            cpath = f"{path}.{i}"
            sub = branch.add(text(child, cpath), guide_style="dark_orange" if cpath == dynamic else "dim")
            stack.append((sub, child, cpath))
    return top


def priority_bars(priorities: dict[str, float | None], loaded: str | None) -> Table:
    table = Table.grid(padding=(0, 1))
    for name, value in priorities.items():
        if value is None:
            bar, shown = Text("·" * BAR, style="dim"), "   -"
        else:
            full = round(max(0.0, min(1.0, value)) * BAR)
            bar = Text("█" * full, style="cyan") + Text("░" * (BAR - full), style="dim")
            shown = f"{value:.3f}"
        mark = Text("▶ " if name == loaded else "  ", style="bold")
        table.add_row(mark + Text(name), bar, shown)
    return table


#: the fewest lines of the tree the view keeps, however small the terminal
MIN_TREE = 4


class _Lines:
    """Lines already laid out (rich segments), drawn as they are."""

    def __init__(self, lines: list[list[Segment]]) -> None:
        self.lines = lines

    def __rich_console__(self, console: Console, options: ConsoleOptions) -> RenderResult:
        for line in self.lines:
            yield from line
            yield Segment.line()


class LiveView(Observer):
    """The ``--live`` view on ``console``; at most ``refresh_hz`` redraws a second (capped at 10), and
    always one of the last tick. ``events``: how many of the last events to show."""

    def __init__(
        self,
        console: Console,
        compiled: CompiledScenario,
        *,
        refresh_hz: float = 10.0,
        events: int = 6,
    ) -> None:
        """``compiled``: the scenario the run runs, whose plans (compiled once) it draws each frame."""
        self.console, self.index = console, compiled.index
        rbt = compiled.rbt
        self.period = 1.0 / min(10.0, max(0.1, refresh_hz))
        self.events: deque[str] = deque(maxlen=events)
        self.live: Live | None = None
        self.last: TickRecord | None = None
        self.drawn_at = float("-inf")
        self.frames = 0
        self.task = compiled.scenario.task
        self.static: PlanNode = rbt.plan.root
        self.plans: dict[str, PlanNode] = {st.name: st.plan for st in rbt.subtasks}
        self.title = ""

    @property
    def interactive(self) -> bool:
        return self.console.is_terminal and not self.console.is_dumb_terminal

    def started(self, scenario: Scenario) -> None:
        self.title = f"{scenario.path.name} · {scenario.kind}"
        if self.interactive:
            self.live = Live(console=self.console, auto_refresh=False, transient=False)
            self.live.start()

    def ticked(self, record: TickRecord) -> None:
        self.last = record
        if self.live is None:
            line = trace_line(record)
            if line:
                self.console.print(line, highlight=False, soft_wrap=True)
            return
        for e in record.events:
            self.events.append(f"t={record.time:7.2f}s  {event_markup(e)}")
        now = time.perf_counter()
        if now - self.drawn_at >= self.period:
            self.draw()
            self.drawn_at = now

    def render(self, record: TickRecord) -> Group:
        """The view of ``record`` (a renderable): the tree, the priorities, the skill and the events."""
        view = tick_view(
            self.index, self.task, record.as_dict(), subtask_plans=self.plans, static_root=self.static
        )
        c = view.colouring
        tree = tree_of(view.root, record.statuses, c.dynamic, c.dynamic_label)
        head = Text.assemble(
            (f"{self.title}  ", "bold"),
            f"tick {record.tick}  t={record.time:.2f} s  root ",
            (record.status, STYLE.get(record.status, "")),
            f"  {record.nodes} nodes",
        )
        obs = record.observation
        skill = "-"
        if obs is not None and obs.skill is not None:
            params = " ".join(v for _, v in obs.skill.params)
            skill = f"{obs.skill.verb} {params}".strip() + (
                f"  [{obs.skill.phase}]" if obs.skill.phase else ""
            )
        holding = obs.holding if obs is not None and obs.holding else "-"
        status_line = Text.assemble(("skill ", "bold"), skill, ("   holding ", "bold"), holding)
        events = [Text.from_markup(e) for e in self.events] or [Text("no events yet", style="dim")]
        bars = priority_bars(record.priorities, record.loaded)
        width, height = self.console.size
        options = self.console.options.update(width=width)

        def lines(*parts: RenderableType) -> list[list[Segment]]:
            return self.console.render_lines(Group(*parts), options, pad=False)

        # what fits the terminal (rich's Live would crop the bottom): the events shrink to the last
        # few, then the tree keeps its root and its last lines (where the loaded branch is)
        fixed = lines(
            head, Text("priorities", style="bold"), bars, status_line, Text("last events", style="bold")
        )
        shown = lines(*events)
        while len(shown) > 3 and len(fixed) + len(shown) + MIN_TREE > height - 1:
            events = events[1:]
            shown = lines(*events)
        drawn = lines(tree)
        room = max(MIN_TREE, height - 1 - len(fixed) - len(shown))
        if len(drawn) > room:
            hidden = len(drawn) - room + 1
            note = lines(
                Text(f"  … {hidden} more lines of the tree above (a taller terminal shows them)", style="dim")
            )
            drawn = drawn[:1] + note + drawn[len(drawn) - room + 2 :]
        return Group(
            head,
            _Lines(drawn),
            Text("priorities", style="bold"),
            bars,
            status_line,
            Text("last events", style="bold"),
            *events,
        )

    def draw(self) -> None:
        if self.live is not None and self.last is not None:
            self.live.update(self.render(self.last), refresh=True)
            self.frames += 1

    def finished(self, result: RunResult) -> None:
        self.draw()  # the last tick, whatever the refresh cap

    def close(self) -> None:
        if self.live is not None:
            self.live.stop()
            self.live = None
