"""What every command shares: the error edge, stderr console, and path defaults."""

from __future__ import annotations

import functools
import os
import sys
from collections.abc import Callable
from enum import Enum
from pathlib import Path
from typing import Any, TypeVar

import typer
from rich.console import Console

from rbt_cli.errors import RbtError

F = TypeVar("F", bound=Callable[..., Any])

err_console = Console(stderr=True, highlight=False, soft_wrap=True)


class ModeChoice(str, Enum):
    """Where a run happens (``--mode``): the pybullet world, or the instant world (the paper's timing
    protocol: every action succeeds at once)."""

    instant = "instant"
    sim = "sim"


def print_error(error: RbtError) -> None:
    for p in error.problems:
        err_console.print(f"[bold red]error:[/] {p.render()}", markup=True, highlight=False, emoji=False)
    if error.hint:
        err_console.print(f"[dim]hint: {error.hint}[/]")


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


def package_data(kind: str) -> Path:
    """The packaged copy of the shipped ``ltm`` or ``scenarios`` folder."""
    from importlib import resources

    packaged = Path(str(resources.files("rbt_cli.data"))) / kind
    if packaged.is_dir():
        return packaged
    return Path(__file__).resolve().parents[2] / kind  # an editable install: the checkout's own folder


def default_ltm(explicit: str | Path | None) -> Path:
    """An explicit path wins; otherwise ``./ltm`` if present; otherwise the packaged copy."""
    if explicit is not None:
        return Path(explicit)
    here = Path("ltm")
    if here.is_dir():
        return here
    return package_data("ltm")
