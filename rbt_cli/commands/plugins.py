"""``rbt plugins``: what a run can be made of here — worlds, actions, conditions, values, stimuli and
priority functions — and which plugin (or built-in) provides each."""

from __future__ import annotations

import json
from typing import Any

import typer
from rich import box
from rich.table import Table

from rbt_cli.commands._common import (
    PipeConsole,
    PluginOption,
    TextFormat,
    echo_json,
    guarded,
    json_stdout,
    registry_with,
    stdout_is_tty,
)
from rbt_cli.markup import plain


def register(app: typer.Typer) -> None:
    app.command("plugins")(plugins)


def catalogue(plugin: list[str]) -> dict[str, Any]:
    """The ``--format json`` document (``format_version`` 1)."""
    from rbt_cli.tree.registry import patterns

    registry = registry_with(plugin)
    return {
        "format_version": 1,
        "plugins": list(registry.plugins),
        "worlds": [
            {
                "name": k.name,
                "description": k.description,
                "provider": k.provider,
                "settings": sorted(k.settings),
            }
            for k in registry.worlds.values()
        ],
        "patterns": _merged(patterns(registry)),
        "stimuli": [{"name": n, "provider": v.provider} for n, v in registry.stimuli.items()],
        "priority_functions": [{"name": n, "provider": v.provider} for n, v in registry.priorities.items()],
    }


def _merged(found: list[Any]) -> list[dict[str, Any]]:
    """One entry per pattern and provider; ``worlds``: the world kinds that serve or sense it (None:
    every world, a leaf or a plugin sensor)."""
    out: dict[tuple[str, str, str, str], dict[str, Any]] = {}
    for p in found:
        key = (p.kind, p.pattern, p.provider, p.origin)
        entry = out.setdefault(
            key,
            {
                "kind": p.kind,
                "pattern": p.pattern,
                "params": list(p.params),
                "provider": p.provider,
                "origin": p.origin,
                "worlds": [] if p.world else None,
                "description": p.description,
            },
        )
        if p.world:
            entry["worlds"].append(p.world)
    return list(out.values())


def _table(title: str, columns: tuple[str, ...]) -> Table:
    table = Table(title=title, title_justify="left", box=box.SIMPLE_HEAD, pad_edge=False, min_width=60)
    for c in columns:
        table.add_column(c, overflow="fold")
    return table


@guarded
@json_stdout
def plugins(
    plugin: PluginOption = [],  # noqa: B006 -- typer reads the default; it is never mutated
    output: TextFormat = typer.Option(
        TextFormat.text, "--format", "-f", help="text: tables; json: one document on stdout."
    ),
) -> None:
    """List what a run can be made of (worlds, actions, conditions, stimuli, ...) and who provides it.

    Worlds, action and condition patterns, sensed values, stimuli and priority functions, each with
    its provider: built-in, an installed plugin (entry points rbt.plugins and rbt.worlds), or a
    --plugin module.

    A pattern's {placeholders} are its parameters: "pick {obj}" is the action A(pick b_box). Where
    it says a world, only that world (--mode) serves or senses it; world conditions and values name
    the scene's objects. Sensed conditions can be a subtask's pre and post; sensed values are what
    the "value" stimulus reads.

    Examples:

      rbt plugins

      rbt plugins --plugin ./my_plugin.py --format json
    """
    doc = catalogue(plugin)
    if output is TextFormat.json:
        echo_json(json.dumps(doc, indent=2, ensure_ascii=False))
        return
    console = PipeConsole(highlight=False, width=None if stdout_is_tty() else 100)
    worlds = _table("Worlds (--mode)", ("name", "provider", "settings", "description"))
    for w in doc["worlds"]:
        worlds.add_row(
            plain(w["name"]),
            plain(w["provider"]),
            plain(", ".join(w["settings"])) or "-",
            plain(str(w["description"])),
        )
    console.print(worlds)
    for kind, title in (
        ("action", "Actions: A(...)"),
        ("condition", "Conditions"),
        ("value", "Sensed values"),
    ):
        table = _table(title, ("pattern", "provider", "where"))
        for p in doc["patterns"]:
            if p["kind"] != kind:
                continue
            if p["worlds"]:
                where = f"{'skill' if p['origin'] == 'skill' else 'sensed'} of {', '.join(p['worlds'])}"
            else:
                where = "sensed, every world" if p["origin"] == "sensed" else "every world"
            table.add_row(plain(p["pattern"]), plain(p["provider"]), plain(where))
        console.print(table)
    for key, title in (
        ("stimuli", "Stimuli (a subtask's stimulus.kind)"),
        ("priority_functions", "Priority functions"),
    ):
        table = _table(title, ("name", "provider"))
        for item in doc[key]:
            table.add_row(plain(item["name"]), plain(item["provider"]))
        console.print(table)
