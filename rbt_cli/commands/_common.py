"""What every command shares: the error edge, the stderr console, and the registry with plugins."""

from __future__ import annotations

import errno
import functools
import os
import sys
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import typer
from rich.console import Console
from rich.markup import escape as markup_escape

from rbt_cli.errors import Problem, RbtError, escape, shorten
from rbt_cli.files import overwrites

if TYPE_CHECKING:
    from rbt_cli.registry import Registry

F = TypeVar("F", bound=Callable[..., Any])


class PipeConsole(Console):
    """A rich console whose reader may leave (``rbt run ... | head -1``): rich's own answer is
    ``SystemExit(1)``, which says "task failed"; this one raises BrokenPipeError, which :func:`guarded`
    ends quietly with 141 (128 + SIGPIPE), as a shell tool does."""

    def on_broken_pipe(self) -> None:
        self.quiet = True
        raise BrokenPipeError


err_console = PipeConsole(stderr=True, highlight=False, soft_wrap=True)


#: ``--mode``: a world kind. The choices come from the registry, checked after ``--plugin`` modules load.
MODE_HELP = (
    "The world to run in: sim (pybullet physics, default) or instant (every action succeeds at once, "
    "the paper's timing protocol); plugins add more (rbt_cli.plugin)."
)


def registry_with(plugins: list[str] | tuple[str, ...]) -> Registry:
    """The built-ins, installed plugins and ``--plugin`` modules."""
    from rbt_cli.registry import make_registry

    return make_registry(tuple(plugins))


def refuse_overwrite(option: str, output: Path | None, inputs: Iterable[str | Path | None]) -> None:
    """Stop before any work when ``output`` would destroy one of the command's ``inputs``."""
    if output is None:
        return
    harm = overwrites(output, inputs)
    if harm is not None:
        raise RbtError(
            Problem(str(output), message=f"{option} {harm}; nothing was written"), hint="choose another file"
        )


def print_error(error: RbtError) -> None:
    """Each problem on a line of its own, then the hint; their text is never read as rich markup
    (``pip install 'rbt-cli[plot]'`` keeps its brackets)."""
    for p in error.problems:
        err_console.print(f"[bold red]error:[/] {markup_escape(p.render())}", highlight=False, emoji=False)
    if error.hint:
        err_console.print(f"[dim]hint: {markup_escape(error.hint)}[/]", highlight=False, emoji=False)


def guarded(func: F) -> F:
    """Turn RbtError into located one-line messages and an exit code; never show a traceback.

    Set RBT_DEBUG=1 to see the traceback of an unexpected error.
    """

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except RbtError as e:
            print_error(e)
            raise typer.Exit(e.exit_code) from None
        except KeyboardInterrupt:
            err_console.print("interrupted")
            raise typer.Exit(130) from None
        except BrokenPipeError:  # e.g. `rbt run ... | head`: the reader left; not a failure of ours
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            raise typer.Exit(141) from None
        except (typer.Exit, typer.Abort, SystemExit):
            raise
        except OSError as e:  # the system refused (a name too long, a full disk): say what, not "a bug"
            where = f"{shorten(str(e.filename), 200)}: " if e.filename else ""
            if not where and e.errno == errno.ENOSPC:
                where = "cannot write the output: "
            err_console.print(f"[bold red]error:[/] {markup_escape(escape(where + (e.strerror or str(e))))}")
            raise typer.Exit(1) from None
        except Exception as e:  # a bug: say so plainly, keep the traceback for RBT_DEBUG=1
            if os.environ.get("RBT_DEBUG"):
                raise
            err_console.print(
                f"[bold red]internal error:[/] {type(e).__name__}: {e}\n"
                "[dim]This is a bug in rbt. Re-run with RBT_DEBUG=1 for the traceback.[/]"
            )
            raise typer.Exit(1) from None

    return wrapper  # type: ignore[return-value]


def stdout_is_tty() -> bool:
    return sys.stdout.isatty()
