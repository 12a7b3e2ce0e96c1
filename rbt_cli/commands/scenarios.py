"""``rbt scenarios``: the scenarios shipped with rbt, by name (``rbt run NAME`` runs one from anywhere)."""

from __future__ import annotations

import json

import typer
from rich.table import Table

from rbt_cli.commands._common import PipeConsole, guarded, stdout_is_tty


@guarded
def scenarios(
    fmt: str = typer.Option("text", "--format", "-f", help="text (a table) or json."),
) -> None:
    """List the scenarios shipped with rbt: the paper's case studies and the tasks beyond them.

    Any command that takes a scenario file also takes a shipped scenario's name, from any folder:

      rbt run case2                    # the paper's case study 2, in the simulator

      rbt run bins --video bins.gif    # six objects into two bins, and one that appears mid-run

      rbt sweep stack --seeds 20       # the tower on 20 layouts

    Copy one to change it: its "ltm" then needs "rbt:shipped" (the LTM shipped with rbt) or a folder.
    """
    from rbt_cli.data import shipped_scenarios
    from rbt_cli.errors import UsageError

    if fmt not in ("text", "json"):
        raise UsageError(f"--format takes text or json, got '{fmt}'")
    rows = []
    for path in shipped_scenarios():
        try:
            doc = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        rows.append({"name": path.stem, "description": str(doc.get("description", "")), "path": str(path)})
    if fmt == "json":
        typer.echo(json.dumps({"scenarios": rows}, indent=2))
        return
    table = Table("name", "what it does", box=None, show_edge=False, pad_edge=False)
    for r in rows:
        table.add_row(f"[bold]{r['name']}[/]", r["description"])
    PipeConsole(highlight=False, width=None if stdout_is_tty() else 110).print(table)


def register(app: typer.Typer) -> None:
    app.command("scenarios")(scenarios)
