"""``rbt bench``: the paper's Table I on this machine, RBT beside the standard-BT baselines, and scaling."""

from __future__ import annotations

import contextlib
import json
from collections.abc import Iterator
from enum import Enum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich import box
from rich.console import Console
from rich.table import Table

from rbt_cli.commands._common import (
    PipeConsole,
    echo_json,
    err_console,
    guarded,
    refuse_overwrite,
    stdout_is_tty,
)
from rbt_cli.data import default_ltm
from rbt_cli.errors import UsageError
from rbt_cli.markup import plain

if TYPE_CHECKING:
    from rbt_cli.bench import BenchReport, Progress, Row
    from rbt_cli.tree.baselines import Case


class BenchFormat(str, Enum):
    table = "table"
    json = "json"


class BenchMode(str, Enum):
    """The paper's protocol (instant) or the same trees on the simulated Panda (sim: pybullet; mujoco)."""

    instant = "instant"
    sim = "sim"
    mujoco = "mujoco"


CASE_WORDS: dict[str, Case] = {"case1": 1, "case2": 2}


def register(app: typer.Typer) -> None:
    app.command("bench")(bench)


def parse_selection(words: list[str], boxes: list[str]) -> tuple[tuple[Case, ...], tuple[int, ...]]:
    """Split ``rbt bench case1 case2 --boxes 3 4 5`` into cases and box counts.

    Click options take one value each, so ``--boxes 3 4 5`` leaves ``4 5`` among the arguments: numbers
    there are more box counts, allowed only when ``--boxes`` was given. ``--boxes 3,4,5`` works too.

    >>> parse_selection(["case2", "4", "5"], ["3"])
    ((2,), (3, 4, 5))
    """
    cases: list[Case] = []
    counts: list[int] = []
    extra: list[int] = []
    for text in boxes:
        counts.extend(_counts(text))
    for w in words:
        if w.lower() in CASE_WORDS:
            cases.append(CASE_WORDS[w.lower()])
        elif w.replace(",", "").isdigit():
            extra.extend(_counts(w))
        else:
            raise UsageError(f"unknown argument '{w}': give case1 and/or case2, and box counts after --boxes")
    if extra and not counts:
        raise UsageError(f"'{extra[0]}' is a number of boxes: write it after --boxes (e.g. --boxes 3 4 5 6)")
    counts += extra
    return tuple(dict.fromkeys(cases or (1, 2))), tuple(dict.fromkeys(counts or (3,)))


def _counts(text: str) -> list[int]:
    out = []
    for part in text.split(","):
        if not part.strip().isdigit() or int(part) < 1:
            raise UsageError(f"--boxes takes whole numbers >= 1, got '{part}'")
        out.append(int(part))
    return out


@contextlib.contextmanager
def _progress_bar(enabled: bool) -> Iterator[Progress | None]:
    """A rich progress bar on stderr, only when stderr is a terminal (stdout stays clean for JSON)."""
    if not enabled or not err_console.is_terminal:
        yield None
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    bar = Progress(
        TextColumn("{task.description:<34}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=err_console,
        transient=True,
        auto_refresh=False,  # no refresh thread competing with the timed ticks: redraw between runs only
    )
    task = bar.add_task("starting", total=None)

    def update(label: str, done: int, total: int) -> None:
        bar.update(task, description=label, completed=done, total=total)
        bar.refresh()

    with bar:
        yield update


@guarded
def bench(
    what: Annotated[
        list[str] | None,
        typer.Argument(
            metavar="[case1] [case2]",
            help="Case studies to run (default: both). Case 1: a fixed order; case 2: closest first.",
            show_default=False,
        ),
    ] = None,
    repeat: Annotated[
        int | None,
        typer.Option(
            "--repeat",
            "-r",
            min=1,
            help="Timed runs per configuration, each with a fresh tree and world. Default: 100 in instant "
            "mode (about 4 s of runs for slow configurations, at least 5), 5 in sim mode.",
            show_default=False,
        ),
    ] = None,
    mode: Annotated[
        BenchMode,
        typer.Option(
            "--mode",
            "-m",
            help="instant: every action succeeds at once; time = sum of tick times until the goal (the "
            "paper's protocol). sim: the same trees drive the pybullet Panda; only tick compute is summed. "
            "mujoco: as sim, in MuJoCo (pip install 'rbt-cli\\[mujoco]').",
        ),
    ] = BenchMode.instant,
    boxes: Annotated[
        list[str] | None,
        typer.Option(
            "--boxes",
            "-n",
            metavar="N",
            help="Numbers of objects to sweep, e.g. --boxes 3 4 5 6 (default: 3). The case-2 BT is built "
            "while it fits the node limit (N <= 6), case 1 runs up to 100 objects, the case-2 RBT to any N.",
            show_default=False,
        ),
    ] = None,
    output: Annotated[
        BenchFormat,
        typer.Option(
            "--format", "-f", help="table: a table and the RBT/BT ratios; json: one document on stdout."
        ),
    ] = BenchFormat.table,
    plot: Annotated[
        Path | None,
        typer.Option(
            "--plot",
            help="Also write a PNG of nodes and execution time against the number of objects, log scale "
            "(needs matplotlib: pip install 'rbt-cli\\[plot]').",
            show_default=False,
        ),
    ] = None,
    seeds: Annotated[
        int,
        typer.Option(
            "--seeds",
            min=0,
            help="Also run every configuration on this many random layouts (seeds 0..N-1, as with rbt run "
            "--seed) and report the success rate: a robustness sweep for sim mode. Not timed.",
        ),
    ] = 0,
    jobs: Annotated[
        int,
        typer.Option(
            "--jobs",
            "-j",
            min=1,
            help="Worker processes for the --seeds runs. Timing medians are always measured sequentially, "
            "in one process: on a small machine, parallel timing lies.",
        ),
    ] = 1,
) -> None:
    """Measure RBTs against standard BTs: Table I on this machine, and scaling.

    Every configuration (method, case, number of boxes) runs --repeat times,
    each with a fresh tree and world. The table shows the tree's node count
    (min-max over the run), ticks, the median execution time with its IQR
    (p25-p75), the cost per tick, and the paper's numbers beside ours.

    The paper's times (about 500 ms) hold something our loop does not, such
    as a tick period or a simulator round trip: ours are tree compute only.

    Examples:

      rbt bench                        # Table I: 3 boxes, both cases

      rbt bench case2 --boxes 3 4 5 6  # the BT grows as N!

      rbt bench --boxes 3 4 5 6 7 10 30 100 300 1000 --plot scaling.png

      rbt bench --mode sim --seeds 20 --jobs 2  # success rate, 20 layouts

    JSON (--format json): {"machine": {...}, "results": [{"method", "case",
    "boxes", "mode", "nodes_min", "nodes_max", "ticks", "time_ms": {"median",
    "p25", "p75"}, "repeat", "paper", "tick_us", ...}]}. A result with a
    "skipped" reason was not run and has null measurements.
    """
    from rbt_cli.bench import BenchOptions, run_bench
    from rbt_cli.bench import plot as write_plot

    cases, counts = parse_selection(list(what or []), list(boxes or []))
    if jobs > 1 and not seeds:
        err_console.print("[dim]note: --jobs only spreads --seeds runs; timing is always sequential[/]")
    options = BenchOptions(
        cases=cases,
        boxes=counts,
        mode=mode.value,
        repeat=repeat,
        seeds=seeds,
        jobs=jobs,
        ltm=default_ltm(),
    )
    options.check()
    if plot is not None:
        _check_plot_target(plot)
    with _progress_bar(True) as progress:
        report = run_bench(options, progress)
    if plot is not None:
        write_plot(report, plot)
    if output is BenchFormat.json:
        echo_json(json.dumps(report.as_dict(), indent=2, ensure_ascii=False))
    else:
        render(report, PipeConsole(highlight=False, width=None if stdout_is_tty() else 140))
    if plot is not None:
        err_console.print(f"[dim]plot written to {plain(str(plot))}[/]")
    if report.rows and all(r.skipped for r in report.rows):  # nothing was measured: not a success
        raise typer.Exit(1)


def _check_plot_target(path: Path) -> None:
    """Fail before measuring, not after (sweep.plot.check_target), and never over the LTM."""
    from rbt_cli.sweep.plot import check_target

    check_target(path)
    refuse_overwrite("--plot", path, [default_ltm()])


def _nodes(row: Row) -> str:
    if row.nodes_min is None:
        return "-"
    return str(row.nodes_min) if row.nodes_min == row.nodes_max else f"{row.nodes_min}–{row.nodes_max}"


def _ms(v: float) -> str:
    return f"{v:.3f}" if v < 100 else f"{v:.1f}"


#: What the abbreviated columns of the table mean: printed under it.
LEGEND = (
    "Tree: RBT or BT; Box: boxes; Time ms: median execution time, p25–p75 under it; µs/tick: median "
    "cost of one tick; Paper # Nodes / ms: the paper's Table I"
)
LEGEND_SIM = "; Goal: share of repeats reaching the goal (under it: of seeds / seeds run); Sim s: sim time"


def render(report: BenchReport, console: Console) -> None:
    """The results table (fits 80 columns: quartiles and seeds are folded under their cell), a legend of
    its columns, the RBT/BT ratios, and what was not run and why."""
    from rbt_cli.bench.scenes import PHYSICS

    rows = [r for r in report.rows if not r.skipped]
    sim = any(r.mode in PHYSICS for r in rows)
    mode = rows[0].mode if rows else "instant"
    table = Table(
        title=f"rbt bench ({mode} mode)",
        title_justify="left",
        box=box.SIMPLE_HEAD,
        pad_edge=False,
        collapse_padding=True,
    )
    heads = ["Tree", "Case", "Box", "Nodes", "Ticks", "Time ms\np25–p75", "µs/\ntick"]
    if sim:
        heads += ["Goal", "Sim\ns"]
    heads += ["Paper\nnodes", "Paper\nms"]
    for col in heads:
        table.add_column(
            col,
            justify="left" if col == "Tree" else "right",
            style="dim" if col.startswith("Paper") else None,
            overflow="fold",
        )
    for r in rows:
        t = r.time_ms
        cells = [
            r.method,
            str(r.case),
            str(r.boxes),
            _nodes(r),
            str(r.ticks),
            f"{_ms(t.median)}\n{_ms(t.p25)}–{_ms(t.p75)}" if t else "-",
            f"{r.tick_us.median:.1f}" if r.tick_us else "-",
        ]
        if sim:
            ok = f"{r.success_rate:.0%}" if r.success_rate is not None else "-"
            if r.seeds is not None and r.seeds.get("success_rate") is not None:
                ok += f"\n{r.seeds['success_rate']:.0%}/{r.seeds['count']}"
            cells += [ok, f"{r.sim_time_s:.1f}" if r.sim_time_s is not None else "-"]
        theirs = r.paper
        cells += [theirs["nodes"], f"{theirs['time_ms']:.2f}"] if theirs else ["", ""]
        table.add_row(*cells)
    console.print(table, markup=False)
    if rows:
        console.print(LEGEND + (LEGEND_SIM if sim else "") + ".", markup=False, style="dim")
    for x in report.ratios():
        paper = f" (paper {x['paper_time_ratio']:.2f})" if x["paper_time_ratio"] is not None else ""
        console.print(
            f"RBT/BT case {x['case']}, {x['boxes']} boxes: execution time {x['time_ratio']:.2f}x{paper}, "
            f"cost per tick {x['tick_ratio']:.2f}x"
        )
    skipped = [r for r in report.rows if r.skipped]
    if skipped:
        console.print("[bold]Not run:[/]")
        for r in skipped:
            console.print(f"  {r.method} case {r.case}, {r.boxes} boxes: {r.skipped}")
    if sim and any(r.seeds and r.seeds.get("failures") for r in rows):
        for r in rows:
            for f in (r.seeds or {}).get("failures", [])[:5]:
                console.print(f"  [yellow]{r.method} case {r.case} seed {f['seed']}[/]: {f['message']}")
