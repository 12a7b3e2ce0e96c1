"""`rbt schema`: print the JSON Schema of an LTM file, for editors."""

from __future__ import annotations

import json

import typer

from rbt_cli.commands._common import guarded


def register(app: typer.Typer) -> None:
    @app.command("schema")
    @guarded
    def schema() -> None:
        """Print the JSON Schema (draft 2020-12) of an LTM file: one node object or an array of them.

        Save it and point your editor at it for LTM files, e.g.:

            rbt schema > .vscode/rbt-node.schema.json

        then in VS Code's settings.json:

            "json.schemas": [{"fileMatch": ["ltm/*.json"], "url": "./.vscode/rbt-node.schema.json"}]

        The schema checks each file's structure. `rbt validate DIR` checks the rest: references,
        roots, cycles, depth, condition ids, placeholders and bindings.
        """
        from rbt_cli.ltm.schema import file_schema

        typer.echo(json.dumps(file_schema(), indent=2, ensure_ascii=False))
