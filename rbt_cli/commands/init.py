"""``rbt init DIR``: scaffold a task to edit — an LTM template on rbt's shipped RBT, a scenario, and a
plugin with one sensed condition and one action — that validates and runs as written."""

from __future__ import annotations

import os
import shlex
import shutil
import tempfile
from importlib import resources
from pathlib import Path

import typer

from rbt_cli.commands._common import err_console, guarded
from rbt_cli.errors import Problem, RbtError, UsageError
from rbt_cli.markup import plain
from rbt_cli.text import escape

#: What ``rbt init`` writes, relative to DIR, and its source in the package ``rbt_cli.scaffold``.
FILES = {
    "README.md": "README.md",
    "scenario.json": "scenario.json",
    "my_plugin.py": "my_plugin.py",
    "ltm/my_task.json": "my_task.json",
    ".gitignore": "gitignore",  # what rbt writes as it runs (sweep results, traces)
}


def register(app: typer.Typer) -> None:
    app.command("init")(init)


def scaffold(folder: Path) -> list[Path]:
    """Write the scaffold into ``folder`` (which must not exist, or be empty): all files or none.

    A new folder is made whole beside its place and renamed there; an empty one (``rbt init .``) is
    kept (the shell may stand in it; its owner and permissions are the user's) and the files are
    made whole in a hidden folder inside it, then moved out of it, each by a rename."""
    if folder.exists() and (not folder.is_dir() or any(folder.iterdir())):
        raise UsageError(f"'{folder}' already exists and is not an empty folder: choose a new one")
    place = Path(os.path.abspath(folder))  # "." and "./" have no name of their own
    keep = place.is_dir()
    parent = place if keep else place.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=f".{place.name}-", dir=parent))
    except OSError as e:
        raise RbtError(Problem(str(folder), message=f"cannot be created: {e.strerror}")) from None
    source = resources.files("rbt_cli.scaffold")
    moved: list[Path] = []
    try:
        for name, packaged in FILES.items():
            target = staging / name
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(source.joinpath(packaged).read_bytes())
        os.chmod(staging, 0o755)  # mkdtemp makes it 0700
        if not keep:
            staging.rename(place)
        else:
            for entry in sorted({Path(name).parts[0] for name in FILES}):
                (staging / entry).rename(place / entry)
                moved.append(place / entry)
            staging.rmdir()
    except OSError as e:
        for done in moved:  # the folder is left empty, as it was
            if done.is_dir():
                shutil.rmtree(done, ignore_errors=True)
            else:
                done.unlink(missing_ok=True)
        shutil.rmtree(staging, ignore_errors=True)
        raise RbtError(Problem(str(folder), message=f"cannot be written: {e.strerror}")) from None
    return [folder / name for name in FILES]


@guarded
def init(
    folder: Path = typer.Argument(
        ..., metavar="DIR", help="The folder to create (new, or empty).", show_default=False
    ),
) -> None:
    """Create DIR with a task of your own to edit: an LTM template, a scenario and a plugin.

    The LTM has one template that uses rbt's shipped rbt_root and sort_box_root; the plugin has one
    sensed condition (the scenario's goal) and one action.

    It validates and runs as written:

      rbt init my_task && cd my_task

      rbt validate scenario.json --plugin my_plugin.py

      rbt run scenario.json --plugin my_plugin.py

    Then edit: DIR/README.md says what each file holds.
    """
    if escape(str(folder)) != str(folder):  # a name a command line cannot carry as it is
        raise UsageError(f"DIR must not contain control characters: '{escape(str(folder))}'")
    written = scaffold(folder)
    for path in written:
        typer.echo(escape(str(path)))
    where = plain(shlex.quote(str(folder)))  # a command to paste: quoted, one line
    cd = "" if Path(os.path.abspath(folder)) == Path.cwd() else f"cd {where} && "  # rbt init .
    err_console.print(
        f"[dim]next: {cd}rbt validate scenario.json --plugin my_plugin.py && "
        "rbt run scenario.json --plugin my_plugin.py[/]"
    )
