"""The ``rbt`` console script. Stop signals and an unwritable stdout are handled from its first instant
to its last: importing the CLI (typer, rich, the commands) takes a moment, and so does the interpreter's
end (it waits for threads and child processes); a Ctrl-C or a full disk then would otherwise end in a
Python traceback, a warning about an ignored KeyboardInterrupt, or a process killed by SIGINT (CPython
ends so when a KeyboardInterrupt reaches the top). A command takes the signals over while it runs
(``rbt_cli.commands._common.guarded``); everything else is :func:`rbt_cli.cli.main`'s."""

from __future__ import annotations

import contextlib
import errno
import os
import sys


def main() -> None:
    _end_on_signals()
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
    except KeyboardInterrupt:  # before a command's own handling is in place (it says the same)
        _say("interrupted")
        raise SystemExit(130) from None
    except BrokenPipeError:  # `rbt --help | head -1`: the reader left
        _quiet_stdout()
        raise SystemExit(141) from None
    except OSError as e:  # `rbt --version > /dev/full`: typer's own output, outside any command
        if e.errno not in (errno.ENOSPC, errno.EIO, errno.EBADF):
            raise
        _quiet_stdout()
        _say(f"error: cannot write the output: {e.strerror}")
        raise SystemExit(1) from None


def _end_on_signals() -> None:
    """Outside a command's own handling (importing, ending), Ctrl-C, SIGTERM and SIGHUP end the
    process at once with 128 + the signal: nothing is under way that a stop would have to finish (no
    run, no open results file, no worker). An inherited "ignore" stays."""
    import signal

    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        if signal.getsignal(sig) is not signal.SIG_IGN:
            signal.signal(sig, _end_now)


def _end_now(signum: int, frame: object) -> None:
    errors = sys.modules.get("rbt_cli.errors")
    if not getattr(errors, "_signals", None):  # the first stop signal: say it (a command said its own)
        import signal

        by = "" if signum == signal.SIGINT else f" by {signal.Signals(signum).name}"
        _say(f"interrupted{by}")
    for stream in (sys.stdout, sys.stderr):  # what was printed reaches its reader
        with contextlib.suppress(OSError, ValueError, AttributeError):
            stream.flush()
    os._exit(128 + signum)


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
    _say(f"warning: a thread still runs ({names}), started by plugin code: rbt exits without waiting for it")
    with contextlib.suppress(OSError, ValueError, AttributeError):
        sys.stdout.flush()
    os._exit(code)


def _say(line: str) -> None:
    with contextlib.suppress(OSError, ValueError, AttributeError):
        sys.stderr.write(line + "\n")
        sys.stderr.flush()


def _quiet_stdout() -> None:
    """Point fd 1 at /dev/null, so the interpreter's own flush at exit does not fail again."""
    with contextlib.suppress(OSError, ValueError, AttributeError):
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
