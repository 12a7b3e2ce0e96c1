"""``rbt ltm ...``: move an LTM between stores -- folders, SQLite databases, BehaviorTree.CPP XML."""

from __future__ import annotations

from pathlib import Path

import typer

from rbt_cli.commands._common import err_console, guarded, refuse_overwrite, say
from rbt_cli.markup import plain
from rbt_cli.text import escape

ltm_app = typer.Typer(
    name="ltm",
    help="Move an LTM between a folder of JSON files, an SQLite database and BehaviorTree.CPP XML.",
    no_args_is_help=True,
    context_settings={"help_option_names": ["-h", "--help"]},
)


def register(app: typer.Typer) -> None:
    app.add_typer(ltm_app, name="ltm")


@ltm_app.command("import")
@guarded
def import_(
    folder: Path = typer.Argument(..., help="LTM folder of *.json files, e.g. ltm/.", show_default=False),
    database: Path = typer.Argument(
        ..., help="SQLite file to create or replace, e.g. ltm.sqlite.", show_default=False
    ),
) -> None:
    """Check an LTM folder like `rbt validate` does, then store it in an SQLite database.

    One transaction replaces the database's whole content: a failed import changes nothing.
    Every --ltm option then accepts the .sqlite file.

    Examples:

      rbt ltm import ltm/ ltm.sqlite

      rbt show rbt_root --ltm ltm.sqlite
    """
    from rbt_cli.ltm.sqlite_source import import_folder

    refuse_overwrite("DATABASE", database, [folder])
    summary = import_folder(folder, database)
    again = f", replacing {summary.replaced} document(s)" if summary.replaced else ""
    say(
        f"{escape(str(database))}: imported {summary.documents} document(s) from {escape(str(folder))} — "
        f"{summary.nodes} nodes, "
        f"{len(summary.tasks)} task(s) ({escape(', '.join(summary.tasks))}){again}"
    )


@ltm_app.command("export")
@guarded
def export(
    database: Path = typer.Argument(..., help="SQLite LTM, e.g. ltm.sqlite.", show_default=False),
    folder: Path = typer.Argument(
        ..., help="Folder to write the *.json files into (created if missing).", show_default=False
    ),
    force: bool = typer.Option(False, "--force", help="Overwrite files that already exist."),
) -> None:
    """Write every document of an SQLite LTM back as the JSON file it was imported from.

    Refuses to overwrite existing files unless --force; then nothing is written.

    Examples:

      rbt ltm export ltm.sqlite out/ltm

      rbt validate out/ltm
    """
    from rbt_cli.interop.folder import write_documents
    from rbt_cli.ltm.sqlite_source import SqliteSource

    docs = SqliteSource(database).raw()
    for name in sorted(docs):
        refuse_overwrite("OUT_DIR", folder / name, [database])
    written = write_documents(folder, docs, force=force)
    say(f"{escape(str(folder))}: wrote {len(written)} file(s) from {escape(str(database))}")


@ltm_app.command("import-btcpp")
@guarded
def import_btcpp(
    xml_file: Path = typer.Argument(
        ..., metavar="FILE.xml", help="BehaviorTree.CPP v4 XML file.", show_default=False
    ),
    folder: Path = typer.Argument(
        ..., metavar="OUT_DIR", help="Folder to write the LTM JSON files into.", show_default=False
    ),
    force: bool = typer.Option(False, "--force", help="Overwrite files that already exist."),
) -> None:
    """Turn BehaviorTree.CPP v4 XML into LTM JSON files: one file per <BehaviorTree>, one task each.

    Reads Sequence/ReactiveSequence, Fallback/ReactiveFallback, Parallel, Inverter,
    RetryUntilSuccessful, Timeout, ForceSuccess/ForceFailure, SubTree, Action/Condition leaves and
    leaves declared in <TreeNodesModel>; conditions become the pre/postconditions of the child they
    guard. A node of a type whose model has <Metadata rbt_pattern="pick {obj}"/>, as rbt show -f btcpp
    writes it, is the label the pattern gives with its ports: <Pick obj="b_box"/> is pick b_box.
    Anything else is refused with its line. The result is validated before it is written.

    Examples:

      rbt show sort_box_root --bind box=b_box -f btcpp -o sort.xml

      rbt ltm import-btcpp sort.xml out/imported && rbt show sort_box_root --ltm out/imported
    """
    from rbt_cli.errors import LtmError
    from rbt_cli.interop.btcpp import import_btcpp as convert
    from rbt_cli.interop.folder import write_documents
    from rbt_cli.ltm.source import display_folder, read_regular_file

    doc = read_regular_file(xml_file, str(xml_file))
    if doc.data is None:
        raise LtmError(doc.problem or str(xml_file))
    result = convert(doc.data, str(xml_file), display_folder(folder))
    for w in result.warnings:
        err_console.print(f"[yellow]warning:[/] {plain(w.render())}", markup=True, highlight=False)
    for name in sorted(result.documents):
        refuse_overwrite("OUT_DIR", folder / name, [xml_file])
    written = write_documents(folder, result.documents, force=force)
    tasks = escape(", ".join(f"{t} ({n} nodes)" for t, n in result.tasks))
    say(
        f"{escape(str(folder))}: wrote {len(written)} file(s) from {escape(str(xml_file))} — task(s): {tasks}"
    )
