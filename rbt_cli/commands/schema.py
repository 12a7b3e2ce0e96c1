"""`rbt schema [trace]`: print the JSON Schema of an LTM file (for editors), or of a trace line."""

from __future__ import annotations

import json
from enum import Enum
from typing import Annotated

import typer

from rbt_cli.commands._common import guarded


class SchemaKind(str, Enum):
    node = "node"
    trace = "trace"


def register(app: typer.Typer) -> None:
    @app.command("schema")
    @guarded
    def schema(
        kind: Annotated[
            SchemaKind,
            typer.Argument(help="node: an LTM file (the default); trace: one line of `rbt run --trace`."),
        ] = SchemaKind.node,
    ) -> None:
        """Print the JSON Schema of an LTM file, or (rbt schema trace) of a trace line.

        Draft 2020-12. By default: an LTM file (one node object or an array of them). `rbt schema
        trace`: one line of a `rbt run --trace FILE.jsonl` trace (format 2: a header record, one tick
        record per tick, a summary record; a oneOf over the three).

        Save the LTM schema and point your editor at it for LTM files, e.g.:

            rbt schema > .vscode/rbt-node.schema.json

        then in VS Code's settings.json:

            "json.schemas": [{"fileMatch": ["ltm/*.json"], "url": "./.vscode/rbt-node.schema.json"}]

        The schema checks each file's structure. `rbt validate DIR` checks the rest: references,
        roots, cycles, depth, condition ids, placeholders and bindings.
        """
        if kind is SchemaKind.trace:
            from importlib.resources import files

            text = files("rbt_cli.schemas").joinpath("trace.schema.json").read_text(encoding="utf-8")
            typer.echo(json.dumps(json.loads(text), indent=2, ensure_ascii=False))
            return
        from rbt_cli.ltm.schema import file_schema

        typer.echo(json.dumps(file_schema(), indent=2, ensure_ascii=False))
