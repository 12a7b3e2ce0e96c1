"""The ``rbt`` command line. Only wiring: each command lives in ``rbt_cli.commands``."""

from __future__ import annotations

from typing import Any

import typer

from rbt_cli import __version__

app = typer.Typer(
    name="rbt",
    help=(
        "Reconfigurable Behavior Trees: validate an LTM of JSON subtrees, show the trees it instantiates, "
        "run a task on a headless Franka Panda (or any world a plugin brings), and benchmark RBTs against "
        "standard BTs. Start a task of your own with rbt init DIR."
    ),
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": ["-h", "--help"]},
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"rbt {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(
        False, "--version", callback=_version, is_eager=True, help="Print the version."
    ),
) -> None:
    """Reconfigurable Behavior Trees."""


def _register() -> None:
    from rbt_cli.commands import (
        bench,
        init,
        ltm,
        plugins,
        report,
        run,
        scenarios,
        schema,
        show,
        sweep,
        validate,
    )

    for module in (init, validate, schema, show, scenarios, run, report, sweep, bench, ltm, plugins):
        module.register(app)


_register()


def main() -> None:
    import os
    import sys

    # a closed stderr (`2>&-`): Python gives None; what would go there goes nowhere. A closed stdout
    # (`>&-`) is an error, as for a shell tool: the results would be lost and the exit code say success
    if sys.stderr is None:
        sys.stderr = open(os.devnull, "w", encoding="utf-8")  # noqa: SIM115 -- for the process
    if sys.stdout is None:  # said at the edge (rbt_cli.edge), as every error
        from rbt_cli.errors import RunError

        raise RunError("stdout is closed: the output would be lost (redirect it: > FILE or > /dev/null)")
    for stream in (sys.stdout, sys.stderr):
        _escape_what_cannot_be_encoded(stream)
    if not os.environ.get("RBT_DEBUG"):  # a plugin's __del__ or thread that raises: one line, no traceback
        from rbt_cli.commands._common import command_host
        from rbt_cli.host import hooks

        hooks.install(command_host)
    import rich.console

    # rich's answer to a reader that left (`rbt --help | head -1`: typer's own consoles) is
    # SystemExit(1), which says "failed"; a shell tool's is 141, as rbt's own consoles say
    rich.console.Console.on_broken_pipe = _broken_pipe  # type: ignore[method-assign]
    command()()


def command() -> Any:
    """The app as the ``rbt`` console script runs it, its ``--help`` made for a terminal of any width:
    each paragraph of a command's text flows as one (the source's line breaks are not the terminal's),
    and every value is shown by a name (``N``, ``PATH``, ``text|json``), not by its Python type
    (``<list[str]>``, ``<int range>``); a flag shows none."""
    built = typer.main.get_command(app)
    _readable(built)
    return built


def _readable(cmd: Any) -> None:
    if cmd.help:
        cmd.help = reflow(cmd.help)
    for param in cmd.params:
        if param.param_type_name == "argument":  # shown by its name (TASK, PATH...): no type beside it
            param.metavar = param.metavar or (param.name or "").upper()
            param.display_type_rich = lambda ctx: None
        elif param.metavar is None:
            param.metavar = _value_name(param)
    help_option = cmd.get_help_option

    def flag_help(ctx: Any) -> Any:
        option = help_option(ctx)
        if option is not None:
            option.metavar = ""  # a flag: no value to name
        return option

    cmd.get_help_option = flag_help
    for sub in getattr(cmd, "commands", {}).values():
        _readable(sub)


def _value_name(param: Any) -> str:
    """A value's name by its declared type (typer's parameter model: ``type_descriptor``)."""
    import typing
    from pathlib import Path

    desc = param.type_descriptor
    if getattr(param, "is_flag", False):
        return ""
    if desc.is_choice:
        return "|".join(str(getattr(c, "value", c)) for c in desc.choices or ())
    kind = desc.annotation
    if typing.get_origin(kind) is list:
        (kind,) = typing.get_args(kind)
    names: dict[Any, str] = {int: "N", float: "X", Path: "PATH"}
    return names.get(kind, "TEXT")


def reflow(text: str) -> str:
    """``text`` with each paragraph on one line (an indented line, such as an example command, and a
    ``- `` item start lines of their own); click's ``\\b`` paragraphs stay as written."""
    import inspect

    out = []
    for paragraph in inspect.cleandoc(text).split("\n\n"):
        if paragraph.startswith("\b"):
            out.append(paragraph)
            continue
        lines: list[str] = []
        for line in paragraph.splitlines():
            if lines and not line.startswith((" ", "- ", "* ")):
                lines[-1] += " " + line.strip()
            elif (
                lines
                and line.startswith(" ")
                and lines[-1].startswith(" ")
                and not line.lstrip().startswith("rbt ")
            ):
                lines[-1] += " " + line.strip()  # an example command continued
            else:
                lines.append(line.rstrip())
        out.append("\n".join(lines))
    return "\n\n".join(out)


#: the error handler of an output whose encoding cannot carry every character (PYTHONIOENCODING=ascii, a
#: C locale): rbt's own glyphs become ASCII of the same width (tables keep their columns), any other
#: character ``\uXXXX``. JSON documents are made ASCII before (``commands._common.echo_json``).
ESCAPE = "rbt-ascii"
_STAND_INS = str.maketrans(
    {"✓": "+", "✗": "x", "×": "x", "–": "-", "—": "-", "…": "~", "µ": "u", "·": ".", "→": ">", "⇉": "=",
     "◇": "o", "◀": "<", "▶": ">", "█": "#", "░": ".", "²": "2", "⠋": "|", "⠙": "/", "⠹": "-", "⠸": "\\",
     "⠼": "|", "⠴": "/", "⠦": "-", "⠧": "\\", "⠇": "|", "⠏": "/"}
)  # fmt: skip


def _stand_in(error: UnicodeError) -> tuple[str, int]:
    if not isinstance(error, UnicodeEncodeError):
        raise error
    chars = error.object[error.start : error.end].translate(_STAND_INS)
    return "".join(c if c.isascii() else f"\\u{ord(c):04x}" for c in chars), error.end


def _escape_what_cannot_be_encoded(stream: object) -> None:
    """Characters ``stream``'s encoding cannot carry are escaped (:data:`ESCAPE`), not an error."""
    import codecs

    encoding = getattr(stream, "encoding", None)
    reconfigure = getattr(stream, "reconfigure", None)
    if not encoding or reconfigure is None or codecs.lookup(encoding).name.startswith("utf-"):
        return
    try:
        codecs.lookup_error(ESCAPE)
    except LookupError:
        codecs.register_error(ESCAPE, _stand_in)
    if getattr(stream, "errors", "strict") == "strict":  # a user's own (PYTHONIOENCODING=ascii:replace) stays
        reconfigure(errors=ESCAPE)


def _broken_pipe(self: object) -> None:
    raise BrokenPipeError
