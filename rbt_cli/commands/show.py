"""``rbt show TASK``: print the tree an LTM task instantiates (Algorithm 1) and its node count."""

from __future__ import annotations

import json
from enum import Enum
from pathlib import Path
from typing import Any

import typer

from rbt_cli.commands._common import default_ltm, guarded
from rbt_cli.errors import UsageError


class ShowFormat(str, Enum):
    unicode = "unicode"
    json = "json"


def register(app: typer.Typer) -> None:
    app.command("show")(show)


def parse_bindings(pairs: list[str]) -> dict[str, str]:
    """``["box=b_box", "x=1"]`` -> ``{"box": "b_box", "x": "1"}``; a malformed pair is a usage error."""
    out: dict[str, str] = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key.strip() or not value:
            raise UsageError(f"--bind expects key=value, got '{pair}'")
        out[key.strip()] = value
    return out


def plan_json(node: Any) -> dict[str, Any]:
    out: dict[str, Any] = {"name": node.name, "type": node.kind}
    if node.children:
        out["children"] = [plan_json(c) for c in node.children]
    return out


@guarded
def show(
    task: str = typer.Argument(..., help="Task to instantiate: a root of the LTM, e.g. rbt_root.", show_default=False),
    ltm: Path | None = typer.Option(None, "--ltm", help="LTM folder (default: ./ltm, else the packaged one)."),
    bind: list[str] = typer.Option([], "--bind", "-b", help="Bind a template placeholder: key=value. Repeatable."),
    output: ShowFormat = typer.Option(ShowFormat.unicode, "--format", "-f", help="unicode tree or json."),
) -> None:
    """Print the instantiated tree of TASK and its node count.

    Placeholders you do not bind are printed as they are ({box}).

    Examples:

      rbt show rbt_root                           # the generic RBT: 13 nodes

      rbt show sort_box_root --bind box=b_box     # the sort-box subtree: 7 nodes
    """
    import py_trees

    from rbt_cli.ltm.loader import load_ltm
    from rbt_cli.tree.instantiate import Instantiator

    bindings = parse_bindings(bind)
    index = load_ltm(default_ltm(ltm))
    inst = Instantiator(index, partial=True)
    plan = inst.compile(task, bindings)
    if output is ShowFormat.json:
        doc = {"format_version": 1, "task": task, "bindings": bindings, "nodes": plan.nodes,
               "tree": plan_json(plan.root)}
        typer.echo(json.dumps(doc, indent=2, ensure_ascii=False))
        return
    typer.echo(py_trees.display.unicode_tree(plan.build()).rstrip())
    unbound = [p for p in inst.parameters(task) if p not in bindings]
    note = f" (unbound: {', '.join('{' + p + '}' for p in unbound)})" if unbound else ""
    typer.echo(f"{plan.nodes} nodes{note}")
