"""What every command shares: the error edge, the stderr console, and the registry with plugins."""

from __future__ import annotations

import codecs
import contextlib
import functools
import io
import json
import re
import sys
from collections.abc import Callable, Iterable
from contextvars import ContextVar
from enum import Enum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, TypeVar

import typer
from rich.console import Console

from rbt_cli import edge
from rbt_cli.errors import Problem, UsageError
from rbt_cli.files import overwrites, plugin_code
from rbt_cli.host import PluginHost
from rbt_cli.markup import plain

if TYPE_CHECKING:
    from rbt_cli.tree.registry import Registry

F = TypeVar("F", bound=Callable[..., Any])


class PipeConsole(Console):
    """A rich console whose reader may leave (``rbt run ... | head -1``): rich's own answer is
    ``SystemExit(1)``, which says "task failed"; this one raises BrokenPipeError, which :func:`guarded`
    ends quietly with 141 (128 + SIGPIPE), as a shell tool does."""

    def on_broken_pipe(self) -> None:
        self.quiet = True
        raise BrokenPipeError


#: stderr: on a terminal, a long message wraps between words (the terminal would break it mid-word)
err_console = PipeConsole(stderr=True, highlight=False, soft_wrap=not (sys.stderr and sys.stderr.isatty()))


def out_console() -> PipeConsole:
    """A command's stdout console: on a terminal, text wraps between words at its width (the
    terminal would break a line mid-word); piped or redirected, every line is whole."""
    return PipeConsole(highlight=False, soft_wrap=not sys.stdout.isatty())


def say(text: str, *, err: bool = False) -> None:
    """A line of plain text (never markup) for a person: on a terminal it wraps between words at its
    width, each continuation starting with a word; piped or redirected, it is one line."""
    console = err_console if err else out_console()
    console.print(text, markup=False, highlight=False, emoji=False)


class TextFormat(str, Enum):
    """``--format`` of a command that prints text for a person or one JSON document on stdout."""

    text = "text"
    json = "json"


#: ``--plugin MODULE``, repeatable: the one definition of the option every command that loads plugins
#: takes (``plugin: PluginOption = []``)
PluginOption = Annotated[
    list[str],
    typer.Option(
        "--plugin",
        metavar="MODULE",
        help="Import MODULE (a module name or a path to a .py file) first and call its "
        "register(registry): the actions, conditions, stimuli, priority functions and worlds it adds "
        "count. Repeatable.",
        show_default=False,
    ),
]


#: ``--mode``: a world kind. The choices come from the registry, checked after ``--plugin`` modules load.
MODE_HELP = (
    "The world to run in: sim (pybullet physics, default), mujoco (the same world in MuJoCo: pip install "
    "'rbt-cli\\[mujoco]') or instant (every action succeeds at once, the paper's timing protocol); plugins "
    "add more (rbt_cli.plugin)."
)


def command_host() -> PluginHost:
    """The plugin host of the running command; outside :func:`guarded`, a new one that knows the stop
    signals that came while the commands before ran."""
    running = edge.running()
    if running is not None:
        return running
    host = PluginHost()
    host.signals.extend(edge.signalled)
    return host


def registry_with(plugins: list[str] | tuple[str, ...]) -> Registry:
    """The built-ins, installed plugins and ``--plugin`` modules, in the command's plugin host. What
    plugins print while they load goes to stderr (stdout is the command's: a JSON document, a table);
    what loading them has to say (a plugin that changed the working folder) is a warning."""
    from rbt_cli.builtin import make_registry

    with contextlib.redirect_stdout(_ToStderr()):
        registry = make_registry(tuple(plugins), host=command_host())
    for warning in registry.host.warnings:
        err_console.print(f"[yellow]warning:[/] {plain(warning)}", highlight=False, emoji=False)
    return registry


class _ToStderr(io.TextIOBase):
    """What plugin code sees as sys.stdout while its output must not reach stdout: it writes to stderr,
    and closing it closes nothing (a plugin's ``sys.stdout.close()`` must not close rbt's stderr)."""

    def __init__(self) -> None:
        self.target = sys.stderr

    def writable(self) -> bool:
        return True

    def write(self, text: str) -> int:
        self.target.write(text)
        return len(text)

    def flush(self) -> None:
        self.target.flush()

    def close(self) -> None:
        pass

    def isatty(self) -> bool:
        return False


#: the running command's stdout, as it was when the command started: where a JSON document goes,
#: whatever plugin code did to sys.stdout (with --format json, sys.stdout is stderr while it runs)
_STDOUT: ContextVar[Any] = ContextVar("rbt_command_stdout", default=None)


def machine_stdout() -> Any:
    """Where ``--format json`` output goes: the real stdout (see :func:`guarded`)."""
    out = _STDOUT.get()
    return out if out is not None else sys.stdout


def echo_json(text: str) -> None:
    """Write a JSON document to the command's real stdout; on a stdout that cannot carry every
    character (PYTHONIOENCODING=ascii), what it cannot is written as JSON's own escapes (``\\u2713``):
    the document stays valid, and equal."""
    out = machine_stdout()
    encoding = getattr(out, "encoding", None) or "utf-8"
    if not codecs.lookup(encoding).name.startswith("utf-"):
        text = _NOT_ASCII.sub(lambda m: json.dumps(m.group(), ensure_ascii=True)[1:-1], text)
    typer.echo(text, file=out)


#: in a JSON document, a character that is not ASCII is inside a string, where an escape means it
_NOT_ASCII = re.compile(r"[^\x00-\x7f]")


def _wants_json(func: Callable[..., Any], kwargs: dict[str, Any]) -> bool:
    output = kwargs.get("output")
    return getattr(func, "_json_to_stdout", False) and getattr(output, "value", output) == "json"


def json_stdout(func: F) -> F:
    """Mark a command (under :func:`guarded`) whose ``--format json`` document it writes with
    :func:`echo_json`: while it runs, whatever else is printed to sys.stdout (plugin code) goes to
    stderr, so the document stays valid."""
    func._json_to_stdout = True  # type: ignore[attr-defined]
    return func


def refuse_overwrite(
    option: str, output: Path | None, inputs: Iterable[str | Path | None], registry: Registry | None = None
) -> None:
    """Stop before any work when ``output`` would destroy one of the command's ``inputs`` or the code
    of a plugin ``registry`` loaded (``--plugin`` modules and installed ones)."""
    if output is None:
        return
    code = plugin_code(registry.host.files) if registry is not None else []
    harm = overwrites(output, [*inputs, *code])
    if harm is not None:  # bad usage (exit 2), as rbt report -o TRACE says
        raise UsageError(
            Problem(str(output), message=f"{option} {harm}; nothing was written"), hint="choose another file"
        )


#: how :func:`guarded` shows each label of an ending's lines (:class:`rbt_cli.edge.Ending`)
_LABELS = {
    "error": "[bold red]error:[/] ",
    "internal error": "[bold red]internal error:[/] ",
    "hint": "[dim]hint: ",
    "note": "[dim]",
}


def _say_ending(end: edge.Ending) -> None:
    """An ending's lines on stderr; their text is never read as rich markup (``pip install
    'rbt-cli[plot]'`` keeps its brackets)."""
    for label, text in end.said:
        close = "[/]" if label in ("hint", "note") else ""
        err_console.print(f"{_LABELS.get(label, '')}{plain(text)}{close}", highlight=False, emoji=False)


def guarded(func: F) -> F:
    """Run a command at the CLI's edge (:mod:`rbt_cli.edge`): with its own plugin host, which hears the
    stop signals while it runs, and every exception turned into located one-line messages and an exit
    code; never a traceback. What plugin code raised, whatever it is (SystemExit, KeyboardInterrupt
    with no Ctrl-C, any BaseException), is said as that plugin's fault, exit 1; rbt's own SystemExit
    and typer.Exit pass. With ``--format json`` whatever is printed to sys.stdout goes to stderr, and
    the document to the real stdout (:func:`echo_json`). Set RBT_DEBUG=1 to see the traceback of an
    unexpected error.
    """

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        stdout = _STDOUT.set(sys.stdout)
        host = PluginHost()
        redirect: contextlib.AbstractContextManager[Any] = (
            contextlib.redirect_stdout(_ToStderr()) if _wants_json(func, kwargs) else contextlib.nullcontext()
        )
        try:
            with edge.command(host), redirect:
                return func(*args, **kwargs)
        except (typer.Exit, typer.Abort):
            raise
        except BaseException as e:
            end = edge.ending(e, host)
            if end is None:
                raise
            if end.quiet_stdout:
                edge.quiet_stdout()
            _say_ending(end)
            raise typer.Exit(end.code) from None
        finally:
            _STDOUT.reset(stdout)

    return wrapper  # type: ignore[return-value]


def stdout_is_tty() -> bool:
    return sys.stdout.isatty()
