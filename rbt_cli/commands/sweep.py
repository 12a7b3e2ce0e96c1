"""``rbt sweep SCENARIO --seeds A:B``: one run per seed, on this machine or a Dask cluster, every run
written to a results file as it finishes; how often the task succeeds, and why not."""

from __future__ import annotations

import contextlib
import json
from collections.abc import Iterator
from enum import Enum
from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer
from rich.console import Console
from rich.table import Table

from rbt_cli.commands._common import (
    MODE_HELP,
    PluginOption,
    TextFormat,
    echo_json,
    err_console,
    guarded,
    json_stdout,
    out_console,
    refuse_overwrite,
    registry_with,
)
from rbt_cli.data import scenario_path
from rbt_cli.errors import UsageError
from rbt_cli.markup import plain

if TYPE_CHECKING:
    from rbt_cli.sweep.run import Progress


class ExecutorChoice(str, Enum):
    local = "local"
    dask = "dask"


def register(app: typer.Typer) -> None:
    app.command("sweep")(sweep)


@contextlib.contextmanager
def _progress() -> Iterator[Progress | None]:
    """Runs done, success so far and the time left, on stderr when it is a terminal."""
    if not err_console.is_terminal:
        yield None
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    bar = Progress(
        TextColumn("runs"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[ok]}"),
        TimeRemainingColumn(),
        console=err_console,
        transient=True,
    )
    task = bar.add_task("runs", total=None, ok="")

    def update(done: int, total: int, succeeded: int) -> None:
        bar.update(task, completed=done, total=total, ok=f"success {succeeded}/{done}" if done else "")

    with bar:
        yield update


def _quant(q: dict[str, float] | None, digits: int = 2) -> str:
    return "-" if q is None else f"{q['median']:.{digits}f} [{q['p5']:.{digits}f}, {q['p95']:.{digits}f}]"


def render(doc: dict[str, Any], console: Console) -> None:
    rate, ci = doc["success_rate"], doc["wilson95"]
    seeds = f"{doc['seeds']['start']}:{doc['seeds']['stop']}"
    head = f"{plain(doc['scenario'])} ({plain(doc['mode'])}), seeds {seeds}"
    console.print(f"[bold]{head}[/]: {doc['runs']} runs ({doc['ran']} now, {doc['resumed']} from the file)")
    if rate is not None:
        console.print(
            f"success {doc['succeeded']}/{doc['runs']} = {rate:.1%}, "
            f"95 % Wilson interval {ci[0]:.1%}-{ci[1]:.1%}"
        )
    table = Table(title="Per run: median \\[p5, p95]", title_justify="left", box=None, pad_edge=False)
    table.add_column("measure")
    table.add_column("value", justify="right")
    for key, label, digits in (
        ("sim_time_s", "sim time (s)", 2),
        ("ticks", "ticks", 0),
        ("preemptions", "preemptions", 0),
        ("tree_compute_ms", "tree compute (ms)", 3),
        ("wall_time_s", "wall time (s)", 3),
    ):
        table.add_row(label, _quant(doc[key], digits))
    console.print(table)
    for f in doc["failures"]:
        seeds = ", ".join(map(str, f["seeds"])) + (" ..." if f["count"] > len(f["seeds"]) else "")
        console.print(f"[red]{plain(f['reason'])}[/] ×{f['count']} (seeds {seeds}): {plain(f['example'])}")
        console.print(f"  [dim]reproduce: {plain(f['reproduce'])}[/]")
    console.print(f"[dim]results: {plain(doc['results'])}[/]")


@guarded
@json_stdout
def sweep(
    scenario: Path = typer.Argument(
        ...,
        help="Scenario JSON file (scenarios/case2.json), or a shipped one by name (case2: rbt scenarios).",
        show_default=False,
    ),
    seeds: str = typer.Option(
        "20",
        "--seeds",
        "-n",
        metavar="N|A:B",
        help="Seeds to run: N means 0:N; A:B is half-open, as Python ranges; a seed is at most 2^32-1.",
    ),
    mode: str = typer.Option("sim", "--mode", "-m", metavar="WORLD", help=MODE_HELP),
    out: Path | None = typer.Option(
        None,
        "--out",
        "-o",
        help="The SQLite results file (default: SCENARIO-NAME.sweep.sqlite here). Never overwritten.",
        show_default=False,
    ),
    resume: bool = typer.Option(
        False, "--resume", help="Finish the sweep in --out: run only the seeds it does not hold."
    ),
    executor: ExecutorChoice = typer.Option(
        ExecutorChoice.local,
        "--executor",
        "-e",
        help="local: processes on this machine; dask: Dask distributed (a LocalCluster, or --scheduler).",
    ),
    jobs: int = typer.Option(
        1, "--jobs", "-j", min=1, help="Worker processes (local, or the LocalCluster's workers)."
    ),
    scheduler: str | None = typer.Option(
        None,
        "--scheduler",
        metavar="ADDRESS",
        help="With --executor dask: a running scheduler, e.g. tcp://HOST:8786.",
        show_default=False,
    ),
    plugin: PluginOption = [],  # noqa: B006 -- typer reads the default; it is never mutated
    ltm: list[Path] = typer.Option([], "--ltm", metavar="LTM", help="As rbt run --ltm. Repeatable."),
    max_ticks: int | None = typer.Option(
        None, "--max-ticks", min=1, help="Tick budget of every run (overrides the scenario)."
    ),
    min_success: float | None = typer.Option(
        None, "--min-success", min=0.0, max=1.0, help="Exit 1 when the success rate is below this (0-1)."
    ),
    output: TextFormat = typer.Option(
        TextFormat.text, "--format", "-f", help="text: a summary; json: one document on stdout."
    ),
    plot: Path | None = typer.Option(
        None,
        "--plot",
        help="Also write a PNG: run times and failures by reason (needs matplotlib).",
        show_default=False,
    ),
) -> None:
    """Run SCENARIO once per seed and report how often it succeeds and why not.

    Every finished run is written to the results file as it finishes (SQLite: a sweep stopped by
    Ctrl-C or a crash keeps every finished run, and --resume finishes it). A row is exactly what
    rbt run SCENARIO --seed S gives, whichever executor ran it.

    Examples:

      rbt sweep scenarios/case2.json --seeds 100 --jobs 2

      rbt sweep scenarios/case2.json --seeds 100:200 --out case2.sqlite --resume

      rbt sweep scenarios/case2.json --seeds 1000 --out case2-1000.sqlite --executor dask --scheduler
      tcp://head:8786

    Exit status: 0 when every run was carried out (whatever their outcomes), 1 when one could not be
    (an invalid seed), the success rate is below --min-success or the results file cannot be used
    (another sweep's, inputs changed since, not a results file), 2 for bad usage, 130/143/129 when
    interrupted by Ctrl-C/SIGTERM/SIGHUP.
    """
    from rbt_cli.scenario import check_scenario
    from rbt_cli.sweep.job import SweepJob
    from rbt_cli.sweep.run import SweepOptions, parse_seeds, run_sweep

    scenario = scenario_path(scenario)  # a shipped scenario by name: rbt sweep case2
    seed_range = parse_seeds(seeds)
    if scheduler is not None and executor is not ExecutorChoice.dask:
        raise UsageError("--scheduler is for --executor dask")
    registry = registry_with(plugin)
    kind = registry.world_kind(mode)
    kind.require()  # its library installed, before any run
    # fail before any run (each run checks and compiles its own seed's scenario)
    compiled = check_scenario(scenario, registry, kind=kind.name, ltm_override=ltm).require()
    if plot is not None:
        from rbt_cli.sweep.plot import check_target

        check_target(plot)
    job = SweepJob(str(scenario), kind.name, tuple(plugin), tuple(str(p) for p in ltm), max_ticks)
    target = out or Path(f"{scenario.stem}.sweep.sqlite")
    inputs: list[str | Path] = [scenario, *ltm, *compiled.scenario.ltm]
    refuse_overwrite("--out", target, inputs, registry)
    refuse_overwrite("--plot", plot, [*inputs, target], registry)
    options = SweepOptions(
        target, resume, "dask" if executor is ExecutorChoice.dask else "local", jobs, scheduler
    )
    with _progress() as progress:
        doc = run_sweep(job, seed_range, options, progress)
    if plot is not None:
        from rbt_cli.sweep.plot import plot as write_plot
        from rbt_cli.sweep.store import read_results

        rows = [r for r in read_results(target).rows if r["seed"] in seed_range]
        write_plot(doc, rows, plot)
    if output is TextFormat.json:
        echo_json(json.dumps(doc, indent=2, ensure_ascii=False))
    else:
        render(doc, out_console())
    if doc["interrupted"]:
        err_console.print(
            f"interrupted: {doc['runs']} of {doc['seeds']['count']} runs are in {plain(str(target))}; "
            "--resume finishes it"
        )
        raise typer.Exit(128 + (doc["signal"] or 2))  # 130 for Ctrl-C, 143 for SIGTERM, 129 for SIGHUP
    below = min_success is not None and (doc["success_rate"] or 0.0) < min_success
    raise typer.Exit(1 if doc["errors"] or below or not doc["complete"] else 0)
