"""The ``rbt`` command line. Only wiring: each command lives in ``rbt_cli.commands``."""

from __future__ import annotations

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
    if sys.stdout is None:
        sys.stderr.write(
            "error: stdout is closed: the output would be lost (redirect it: > FILE or > /dev/null)\n"
        )
        raise SystemExit(1)
    import rich.console

    # rich's answer to a reader that left (`rbt --help | head -1`: typer's own consoles) is
    # SystemExit(1), which says "failed"; a shell tool's is 141, as rbt's own consoles say
    rich.console.Console.on_broken_pipe = _broken_pipe  # type: ignore[method-assign]
    app()


def _broken_pipe(self: object) -> None:
    raise BrokenPipeError
