"""`rbt schema [node|trace|scenario|run]`: print a JSON Schema: of an LTM file (for editors), a trace
line, a scenario file, or the run summary of `rbt run --format json`."""

from __future__ import annotations

import json
from enum import Enum
from typing import Annotated, Any

import typer

from rbt_cli.commands._common import PluginOption, echo_json, guarded, registry_with


class SchemaKind(str, Enum):
    node = "node"
    trace = "trace"
    scenario = "scenario"
    run = "run"


def _shipped(name: str) -> Any:
    from rbt_cli import schemas

    return schemas.load(name)


def register(app: typer.Typer) -> None:
    @app.command("schema")
    @guarded
    def schema(
        kind: Annotated[
            SchemaKind,
            typer.Argument(
                help="node: an LTM file (the default); trace: one line of `rbt run --trace`; "
                "scenario: a scenario file; run: the summary of `rbt run --format json`."
            ),
        ] = SchemaKind.node,
        plugin: PluginOption = [],  # noqa: B006 -- typer reads the default; it is never mutated
    ) -> None:
        """Print the JSON Schema of an LTM file, a trace line, a scenario file or a run summary.

        Draft 2020-12. By default: an LTM file (one node object or an array of them). `rbt schema
        trace`: one line of a `rbt run --trace FILE.jsonl` trace (format 2: a header record, one tick
        record per tick, a summary record; a oneOf over the three). `rbt schema scenario`: a scenario
        file, with the world settings of every world kind (the simulator's physics_hz, say) and the
        colour names. `rbt schema run`: the summary `rbt run --format json` prints.

        Save the LTM schema and point your editor at it for LTM files, e.g.:

            rbt schema > .vscode/rbt-node.schema.json

        then in VS Code's settings.json:

            "json.schemas": [{"fileMatch": ["ltm/*.json"], "url": "./.vscode/rbt-node.schema.json"}]

        The schema checks each file's structure. `rbt validate DIR` checks the rest: references,
        roots, cycles, depth, condition ids, placeholders and bindings (for a scenario: names, shapes,
        overlaps, what the subtasks ask of the objects).
        """
        doc: Any
        if kind is SchemaKind.trace:
            doc = _shipped("trace.schema.json")
        elif kind is SchemaKind.run:
            doc = _shipped("run.schema.json")
        elif kind is SchemaKind.scenario:
            from rbt_cli.scenario.document import scenario_schema

            doc = scenario_schema(registry_with(tuple(plugin)).worlds)
        else:
            from rbt_cli.ltm.schema import file_schema

            doc = file_schema()
        echo_json(json.dumps(doc, indent=2, ensure_ascii=False))
