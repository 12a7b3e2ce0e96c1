"""``rbt run SCENARIO``: run a sorting scenario in the simulator (default) or in instant mode."""

from __future__ import annotations

import json
from enum import Enum
from pathlib import Path
from typing import Any

import typer
from rich.console import Console

from rbt_cli.commands._common import ModeChoice, err_console, guarded
from rbt_cli.errors import UsageError


class PolicyChoice(str, Enum):
    hysteresis = "hysteresis"
    always = "always"
    never = "never"


class OutputFormat(str, Enum):
    text = "text"
    json = "json"


def register(app: typer.Typer) -> None:
    app.command("run")(run)


@guarded
def run(
    scenario: Path = typer.Argument(
        ..., help="Scenario JSON file, e.g. scenarios/case2.json.", show_default=False
    ),
    mode: ModeChoice = typer.Option(
        ModeChoice.sim,
        "--mode",
        "-m",
        help="sim: pybullet physics; instant: every action succeeds at once (the paper's timing protocol).",
    ),
    seed: int | None = typer.Option(None, "--seed", help="Override the scenario's seed (random box poses)."),
    ltm: Path | None = typer.Option(
        None, "--ltm", help="Use this LTM (a folder or a .sqlite file) instead of the scenario's."
    ),
    trace: Path | None = typer.Option(None, "--trace", help="Write every tick record as JSON Lines here."),
    trace_statuses: bool = typer.Option(
        False,
        "--trace-statuses",
        help="Also record every node's status in each trace record (for "
        "rbt show --trace FILE --tick N --format png). Needs --trace.",
    ),
    snapshots: Path | None = typer.Option(
        None,
        "--snapshots",
        help="Write PNGs of the scene here (sim only): initial, final, and one per event.",
    ),
    output: OutputFormat = typer.Option(
        OutputFormat.text,
        "--format",
        "-f",
        help="text: trace and tables; json: one summary object on stdout.",
    ),
    verbose: bool = typer.Option(
        False, "--verbose", "-v", help="Print every tick, not only ticks with events."
    ),
    max_ticks: int | None = typer.Option(
        None, "--max-ticks", min=1, help="Tick budget (overrides the scenario)."
    ),
    preemption: PolicyChoice | None = typer.Option(
        None, "--preemption", help="Override the preemption policy."
    ),
    plugin: list[str] = typer.Option(
        [],
        "--plugin",
        help="Import MODULE and call its register(registry) to add actions and conditions. Repeatable.",
    ),
) -> None:
    """Run a scenario and print its tick trace, then subtask and timing tables.

    Examples:

      rbt run scenarios/case2.json                  # the Panda sorts three boxes, closest first

      rbt run scenarios/case1.json --mode instant   # the paper's protocol: actions succeed at once

      rbt run scenarios/disturbance.json --trace out/run.jsonl --snapshots out/shots

    Exit status: 0 when the goal is reached, 1 otherwise (deadlock, failure, budget, invalid input),
    130 when interrupted with Ctrl-C.
    """
    from rbt_cli.report import outcome_line, summary_tables, trace_line
    from rbt_cli.run import RunOptions, run_scenario
    from rbt_cli.scenario import load_scenario
    from rbt_cli.tree.blackboard import placed_key

    if trace_statuses and trace is None:
        raise UsageError("--trace-statuses needs --trace FILE.jsonl")
    sc, index = load_scenario(scenario, seed=seed, ltm_override=ltm, plugins=tuple(plugin))
    for option, folder in (("--snapshots", snapshots), ("--trace", trace.parent if trace else None)):
        if folder is None or (option == "--snapshots" and mode is not ModeChoice.sim):
            continue
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise UsageError(f"{option}: cannot create the folder '{folder}': {e.strerror}") from None
    out = Console(highlight=False, soft_wrap=True)
    text = output is OutputFormat.text
    progress = err_console.status("starting", spinner="dots") if mode is ModeChoice.sim else None
    placed_keys = [placed_key(n) for n in sc.world.names]

    def on_tick(rec: Any, rbt: Any) -> None:
        if text:
            line = trace_line(rec, verbose=verbose)
            if line:
                out.print(line)
        if progress is not None and rec.tick % 15 == 0:
            placed = sum(1 for k in placed_keys if rbt.bb.conditions.get(k))
            progress.update(
                f"t={rec.time:6.1f} s  placed {placed}/{len(placed_keys)}  running: {rec.loaded or '-'}"
            )

    opts = RunOptions(
        mode=mode.value,
        max_ticks=max_ticks,
        trace=trace,
        trace_statuses=trace_statuses,
        snapshots=snapshots,
        plugins=tuple(plugin),
        preemption=preemption.value if preemption else None,
    )
    if progress is not None and err_console.is_terminal:
        with progress:
            result = run_scenario(sc, index, opts, on_tick=on_tick)
    else:
        result = run_scenario(sc, index, opts, on_tick=on_tick)
    if text:
        summary_tables(result, out)
        out.print(outcome_line(result))
        if snapshots is not None and mode is ModeChoice.sim:
            out.print(f"[dim]snapshots in {snapshots}/[/]")
    else:
        typer.echo(json.dumps(result.summary(), indent=2))
    if result.outcome == "interrupted":
        raise typer.Exit(130)
    raise typer.Exit(0 if result.goal_reached else 1)
