"""The ``rbt`` console script. Stop signals and an unwritable stdout are handled from its first instant
to its last: importing the CLI (typer, rich, the commands) takes a moment, and so does the interpreter's
end (it waits for threads and child processes); a Ctrl-C or a full disk then would otherwise end in a
Python traceback, a warning about an ignored KeyboardInterrupt, or a process killed by SIGINT (CPython
ends so when a KeyboardInterrupt reaches the top). The stop signals' one handler and the one turning of an
exception into an exit code and a message are :mod:`rbt_cli.edge`'s, here as in every command."""

from __future__ import annotations

import contextlib
import os
import sys

from rbt_cli import edge  # cheap: the stop signals are handled before anything heavy is imported


def main() -> None:
    edge.install()
    try:
        _main()
    finally:
        _forget_keyboard_interrupts()


def _main() -> None:
    try:
        from rbt_cli.cli import main as cli_main

        try:
            cli_main()
        except SystemExit as e:  # typer's way to end: the command is done
            _leave_stray_threads(e.code if isinstance(e.code, int) else 1)
            raise
        _leave_stray_threads(0)
    except SystemExit:
        raise
    except BaseException as e:  # outside a command (importing the CLI, typer's own output): as in one
        end = edge.ending(e, None)
        if end is None:
            raise
        if end.quiet_stdout:
            edge.quiet_stdout()
        for line in edge.plain_lines(end):
            edge.say(line)
        raise SystemExit(end.code) from None


def _forget_keyboard_interrupts() -> None:
    """CPython 3.11 notes every KeyboardInterrupt that passes through code run by ``exec`` of a string
    (dataclasses and namedtuples are made so, while modules import) and, at exit, kills the process by
    SIGINT when the note is set, even if the interrupt was handled and the command chose its exit code
    (130): an ``exec`` of a string that ends well clears the note."""
    exec("")


#: modules whose threads are the libraries' own and end with them (a process pool's manager thread)
_OURS = ("concurrent.", "multiprocessing", "distributed", "tornado", "asyncio", "rbt_cli")


def _leave_stray_threads(code: int) -> None:
    """A thread a plugin started and left running would keep the process alive after the command
    ended (Python waits for it at exit): say so and end without it, with the command's exit code."""
    import threading

    stray = [
        t
        for t in threading.enumerate()
        if t is not threading.main_thread() and not t.daemon and not type(t).__module__.startswith(_OURS)
    ]
    if not stray:
        return
    names = ", ".join(f"'{t.name}'" for t in stray[:3])
    edge.say(
        f"warning: a thread still runs ({names}), started by plugin code: rbt exits without waiting for it"
    )
    with contextlib.suppress(OSError, ValueError, AttributeError):
        sys.stdout.flush()
    os._exit(code)
