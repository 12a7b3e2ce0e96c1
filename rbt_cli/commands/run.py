"""``rbt run SCENARIO``: run a sorting scenario in the simulator (default) or in instant mode."""

from __future__ import annotations

import contextlib
import json
from collections.abc import Iterable
from enum import Enum
from pathlib import Path

import typer

from rbt_cli.commands._common import (
    MODE_HELP,
    PluginOption,
    TextFormat,
    echo_json,
    err_console,
    guarded,
    json_stdout,
    out_console,
    registry_with,
)
from rbt_cli.data import scenario_path
from rbt_cli.errors import UsageError
from rbt_cli.events import Outcome
from rbt_cli.files import not_regular
from rbt_cli.markup import plain
from rbt_cli.text import escape


class PolicyChoice(str, Enum):
    hysteresis = "hysteresis"
    always = "always"
    never = "never"


def register(app: typer.Typer) -> None:
    app.command("run")(run)


@guarded
@json_stdout
def run(
    scenario: Path = typer.Argument(
        ...,
        help="Scenario JSON file (scenarios/case2.json), or a shipped one by name (case2: rbt scenarios).",
        show_default=False,
    ),
    mode: str = typer.Option("sim", "--mode", "-m", metavar="WORLD", help=MODE_HELP),
    seed: int | None = typer.Option(
        None, "--seed", min=0, max=2**32 - 1, help="Override the scenario's seed (random object poses)."
    ),
    ltm: list[Path] = typer.Option(
        [],
        "--ltm",
        metavar="LTM",
        help="Use this LTM (a folder, a .sqlite file, or rbt:shipped) instead of the scenario's. "
        "Repeatable: each adds its nodes to those before it.",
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
        help="Write PNGs of the scene here, in a world that renders (sim): initial, final, and one per "
        "load, preemption and disturbance.",
    ),
    video: Path | None = typer.Option(
        None,
        "--video",
        help="Film the run to FILE.gif or FILE.mp4, in a world that films (sim), with a caption: tick, "
        "sim time, loaded subtree, top priorities, last event. Needs pip install 'rbt-cli\\[video]'.",
    ),
    fps: float = typer.Option(10.0, "--fps", min=0.1, help="Video frames per sim second (with --video)."),
    video_size: str = typer.Option(
        "640x480", "--video-size", metavar="WxH", help="Video frame size in pixels (with --video)."
    ),
    live: bool = typer.Option(
        False,
        "--live",
        help="A live view of the tree coloured by status, the loaded branch, a bar per subtask "
        "priority, the running skill and its phase, the last events (plain lines when not a terminal).",
    ),
    speed: float | None = typer.Option(
        None,
        "--speed",
        min=0.0,
        help="Pace the run to the wall clock: 1 = real time, 2 = twice as fast, 0 = unpaced "
        "(default: unpaced; 1 with --gui).",
        show_default=False,
    ),
    gui: bool = typer.Option(
        False,
        "--gui",
        help="Show the run in pybullet's own window (needs a display; xvfb-run works), paced to real "
        "time unless --speed says otherwise. The same physics and outcome as headless.",
    ),
    output: TextFormat = typer.Option(
        TextFormat.text,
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
    plugin: PluginOption = [],  # noqa: B006 -- typer reads the default; it is never mutated
) -> None:
    """Run a scenario and print its tick trace, then subtask and timing tables.

    Examples:

      rbt run scenarios/case2.json                  # the Panda sorts three boxes, closest first

      rbt run scenarios/case1.json --mode instant   # the paper's protocol: actions succeed at once

      rbt run scenarios/disturbance.json --trace out/run.jsonl --snapshots out/shots

      rbt run scenarios/case2.json --live --speed 1     # watch the tree tick, in real time

      rbt run scenarios/disturbance.json --video out/disturbance.gif

      rbt run bins --gui                                 # in pybullet's window, in real time

      rbt run my_task.json --mode my_world --plugin ./my_world.py   # a world from a plugin

    Exit status: 0 when the goal is reached, 1 otherwise (deadlock, failure, no progress, budget,
    invalid input), 2 for bad usage; 130 when interrupted with Ctrl-C, 143 by SIGTERM, 129 by SIGHUP
    (each at a tick boundary: the arm halted, the trace flushed, the summary printed); 141 when the
    reader of its output left (`rbt run ... | head -1`).
    """
    from rbt_cli.report import TraceLines, outcome_line, summary_tables
    from rbt_cli.runtime import Observer, RunOptions, run_compiled
    from rbt_cli.scenario import check_scenario

    scenario = scenario_path(scenario)  # a shipped scenario by name: rbt run case2
    if trace_statuses and trace is None:
        raise UsageError("--trace-statuses needs --trace FILE.jsonl")
    size = _size(video_size)
    if video is not None:
        from rbt_cli.runtime.video import check_video

        check_video(video)  # a bad suffix or a missing library fails before anything opens
    registry = registry_with(plugin)
    kind = registry.world_kind(mode)  # after the plugins: they may add worlds
    kind.require()  # its library installed, before any work
    report = check_scenario(
        scenario,
        registry,
        kind=kind.name,
        seed=seed,
        ltm_override=ltm,
        preemption=preemption.value if preemption else None,
    )
    compiled = report.require()  # read, checked and compiled once: what the run takes
    sc = compiled.scenario
    for warning in report.warnings:  # said before the run, not lost (e.g. an object no subtask moves)
        err_console.print(f"[yellow]warning:[/] {plain(warning.render())}", highlight=False)
    folders = (("--snapshots", snapshots), ("--trace", trace.parent if trace else None),
               ("--video", video.parent if video else None))  # fmt: skip
    made = _make_folders(folders)  # refused later (before the run), they are removed again
    try:
        out = out_console()
        text = output is TextFormat.text
        progress = err_console.status("starting", spinner="dots")
        lines = TraceLines(
            out if text else None, verbose, progress, goals=[k for st in sc.subtasks for k in st.post]
        )
        opts = RunOptions(
            max_ticks=max_ticks,
            trace=trace,
            trace_statuses=trace_statuses or live,
            snapshots=snapshots,
            video=video,
            video_fps=fps,
            video_size=size,
            window=gui,
        )
        from rbt_cli.runtime.pacing import Pacer

        if speed is None:
            speed = 1.0 if gui else 0.0
        observers: list[Observer] = [Pacer(speed)] if speed else []
        if live and text:
            from rbt_cli.live import LiveView

            observers.append(LiveView(out, compiled))  # it draws the lines itself: no spinner
            result = run_compiled(compiled, opts, observers=observers)
        elif err_console.is_terminal:
            with progress:
                result = run_compiled(compiled, opts, observers=[*observers, lines])
        else:
            result = run_compiled(compiled, opts, observers=[*observers, lines])
        if text:
            summary_tables(result, out)
            out.print(outcome_line(result))
            for d in result.unfired:  # said, not dropped without a word
                what = escape(f"{d['action']} {d['object']}" + (f" ({d['label']})" if d["label"] else ""))
                out.print(f"[dim]not fired (the run ended first): {plain(what)}[/]")
            for option, path, wrote in (
                ("snapshots", snapshots, snapshots is not None and any(snapshots.glob("*.png"))),
                ("video", video, video is not None and video.exists()),
            ):
                if path is not None:
                    said = f"{option} in {escape(str(path))}" if wrote else f"no {option} written"
                    out.print(f"[dim]{plain(said)}[/]")
        else:
            echo_json(json.dumps(result.summary(), indent=2))
        if result.outcome is Outcome.INTERRUPTED:  # 130 for Ctrl-C, 143 for SIGTERM, 129 for SIGHUP
            raise typer.Exit(128 + (result.signal or 2))
        raise typer.Exit(0 if result.goal_reached else 1)
    finally:
        _remove_if_empty(made)


def _make_folders(folders: Iterable[tuple[str, Path | None]]) -> list[Path]:
    """Create the output folders that are not there yet; the new ones, outermost first."""
    made: list[Path] = []
    for option, folder in folders:
        if folder is None:
            continue
        new = [f for f in (folder, *folder.parents) if not f.exists()][::-1]
        if folder.exists() and not folder.is_dir():
            _remove_if_empty(made)
            what = not_regular(folder) or "a file"
            raise UsageError(f"{option}: '{folder}' is {what}, not a folder: give a folder (or a new name)")
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            _remove_if_empty(made)
            raise UsageError(f"{option}: cannot create the folder '{folder}': {e.strerror}") from None
        made += new
    return made


def _remove_if_empty(made: list[Path]) -> None:
    """Remove the folders a run created and left empty (innermost first): a refused run leaves none."""
    for folder in reversed(made):
        with contextlib.suppress(OSError):
            folder.rmdir()


def _size(text: str) -> tuple[int, int]:
    """``"640x480"`` -> (640, 480); a usage error otherwise."""
    width, sep, height = text.lower().partition("x")
    if not sep or not width.isdigit() or not height.isdigit() or int(width) < 64 or int(height) < 64:
        raise UsageError(f"--video-size takes WIDTHxHEIGHT in pixels, each at least 64, got '{text}'")
    return int(width), int(height)
