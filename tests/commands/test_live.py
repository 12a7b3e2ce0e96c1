"""The ``--live`` view and the pacer, driven directly with records of a real instant run."""

from __future__ import annotations

import io
import time
from pathlib import Path

import pytest
from rich.console import Console

from rbt_cli.builtin import builtin_registry
from rbt_cli.live import LiveView
from rbt_cli.runtime import RunOptions, run_compiled, run_scenario
from rbt_cli.runtime.pacing import Pacer
from rbt_cli.scenario import compile_scenario


def _run(load_shipped, console: Console, **kw):  # type: ignore[no-untyped-def]
    registry = builtin_registry()
    sc, index = load_shipped("case2", kind="instant")
    compiled = compile_scenario(sc, index, registry)
    view = LiveView(console, compiled, **kw)
    result = run_compiled(compiled, RunOptions(trace_statuses=True), observers=[view])
    return view, result


def test_live_view_draws_the_tree_priorities_and_events(load_shipped) -> None:  # type: ignore[no-untyped-def]
    out = io.StringIO()
    view, result = _run(load_shipped, Console(file=out, force_terminal=True, width=100), refresh_hz=1000)
    assert result.goal_reached and view.frames >= 1
    shown = io.StringIO()
    Console(file=shown, width=100).print(view.render(result.records[3]))
    text = shown.getvalue()
    assert "dynamically allocated: sort g_box" in text  # the loaded branch, marked
    assert "A(pick g_box)  SUCCESS" in text and "RUNNING" in text
    assert "▶ sort g_box" in text and "█" in text  # the bar of the running subtask
    assert "goal reached" in text  # the last events
    assert "\x1b[" in out.getvalue()  # drawn live, in colour


def test_refresh_is_capped_at_10_hz(load_shipped, monkeypatch: pytest.MonkeyPatch) -> None:  # type: ignore[no-untyped-def]
    import types

    clock = iter(0.03 * n for n in range(10_000))  # the view sees each tick 30 ms after the one before
    monkeypatch.setattr("rbt_cli.live.time", types.SimpleNamespace(perf_counter=lambda: next(clock)))
    view, result = _run(load_shipped, Console(file=io.StringIO(), force_terminal=True, width=100))
    assert view.period == 0.1 and len(result.records) == 7
    assert view.frames == 3  # ticks 1 (0 s) and 5 (0.12 s) of 7 (0.18 s), and the last at the end


def test_plain_lines_when_not_a_terminal(load_shipped) -> None:  # type: ignore[no-untyped-def]
    out = io.StringIO()
    view, _ = _run(load_shipped, Console(file=out, force_terminal=False, width=100))
    lines = out.getvalue().splitlines()
    assert view.frames == 0 and "\x1b" not in out.getvalue()
    assert lines[0].startswith("tick     1  t=   0.00s  RUNNING load sort")
    assert "goal reached" in lines[-1]


def test_pacer_follows_sim_time(load_shipped) -> None:  # type: ignore[no-untyped-def]
    registry = builtin_registry()
    sc, index = load_shipped("case1", kind="instant")
    pacer = Pacer(2.0)  # 0.2 s of sim time at twice real time: about 0.1 s
    t = time.perf_counter()
    result = run_scenario(sc, index, registry, RunOptions(), observers=[pacer])
    wall = time.perf_counter() - t
    assert result.goal_reached
    expected = (result.records[-1].time - result.records[0].time) / 2.0
    assert wall >= expected * 0.95 and pacer.slept_s > 0
    unpaced = Pacer(0)
    run_scenario(sc, index, registry, RunOptions(), observers=[unpaced])
    assert unpaced.slept_s == 0


def test_run_live_through_the_cli_prints_plain_lines_when_not_a_terminal() -> None:
    from typer.testing import CliRunner

    from rbt_cli.cli import app

    args = ["run", str(Path(__file__).resolve().parents[2] / "scenarios/case1.json"), "-m", "instant"]
    plain = CliRunner().invoke(app, args)
    live = CliRunner().invoke(app, [*args, "--live", "--speed", "0"])
    assert live.exit_code == plain.exit_code == 0, live.output
    ticks = [ln for ln in live.stdout.splitlines() if ln.startswith("tick ")]
    assert ticks == [ln for ln in plain.stdout.splitlines() if ln.startswith("tick ")] and len(ticks) == 4


@pytest.mark.slow
def test_the_view_fits_an_80_by_30_terminal_with_its_events_and_the_slot_label(load_shipped) -> None:  # type: ignore[no-untyped-def]
    """bins' tree, seven priority bars and the events are taller than 30 lines: the tree gives way
    (its root and its last lines, where the loaded branch is, stay), the last events stay, and no
    line is cut at the edge (rich's Live crops what does not fit)."""
    registry = builtin_registry()
    sc, index = load_shipped("bins", kind="instant")
    console = Console(file=io.StringIO(), force_terminal=True, width=80, height=30)
    compiled = compile_scenario(sc, index, registry)
    view = LiveView(console, compiled, refresh_hz=1000)
    result = run_compiled(compiled, RunOptions(trace_statuses=True), observers=[view])
    record = next(r for r in result.records if r.loaded and r.tick > 5)
    shown = io.StringIO()
    Console(file=shown, width=80, height=30).print(view.render(record))
    lines = shown.getvalue().splitlines()
    assert len(lines) <= 29, "\n".join(lines)  # Live keeps a line for the cursor
    text = " ".join(line.strip() for line in lines)
    assert "last events" in text and "goal reached" in text
    assert f"dynamically allocated: {record.loaded}" in text  # whole, wrapped if need be
    assert "more lines of the tree above" in text and lines[1].startswith("? rbt_root")
