"""Events stay typed until the edge: a run's records hold Event objects (dicts only in the trace and
the JSON summary), their words are plain text, and markup is made only by the renderer."""

from __future__ import annotations

import io
from dataclasses import replace

from rich.console import Console

from rbt_cli.builtin import builtin_registry
from rbt_cli.events import Event, EventKind, describe
from rbt_cli.report import event_markup
from rbt_cli.runtime import RunOptions, run_scenario


def test_a_runs_records_hold_typed_events(load_shipped) -> None:  # type: ignore[no-untyped-def]
    sc, index = load_shipped("case1")
    result = run_scenario(replace(sc, kind="instant"), index, builtin_registry(), RunOptions())
    events = [e for r in result.records for e in r.events]
    assert events and all(isinstance(e, Event) for e in events)
    assert result.records[0].as_dict()["events"][0] == {
        "kind": "loaded", "subtask": "sort b_box", "object": "b_box", "nodes": 19,
    }  # fmt: skip


def test_an_events_words_are_plain_and_its_markup_prints_names_verbatim() -> None:
    e = Event(EventKind.FAILED, "[red]sort[/]", {"reason": "a [bold]slip[/]"})
    assert describe(e) == "failed [red]sort[/]: a [bold]slip[/]"
    assert describe(e.as_dict()) == describe(e)  # a trace line's event reads the same
    out = io.StringIO()
    Console(file=out, width=200, color_system="truecolor", force_terminal=True).print(event_markup(e))
    printed = Console(file=io.StringIO(), width=200)
    printed.print(event_markup(e))
    assert printed.file.getvalue() == "failed [red]sort[/]: a [bold]slip[/]\n"  # type: ignore[attr-defined]
    assert "\x1b[31mfailed\x1b[0m" in out.getvalue()  # the verb is coloured
