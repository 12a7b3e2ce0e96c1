"""The command line's edge: the one handler of the stop signals and the one place where an exception
becomes an exit code and what rbt says about it. The console script (:mod:`rbt_cli.entry`) and every
command (:func:`rbt_cli.commands._common.guarded`) use these; only their rendering differs (plain lines
before the CLI is imported, rich's console in a command). Cheap to import: it is the first thing the
console script does, and imports what it needs only when a signal or an error comes.

- :func:`on_stop`, for Ctrl-C, SIGTERM and SIGHUP from the process's first instant to its last:
  outside a command nothing is under way, so it ends the process at once (128 + the signal); while a
  command runs (:func:`command`) it notes the signal in the command's plugin host and ends the command
  as Ctrl-C does (a run's tick loop takes the signals over while it ticks: ``rbt_cli.runtime.loop``).
- :func:`ending`: 1 for a located error (or 2, bad usage), a plugin's fault or a system error, 141 when
  the reader of stdout left, 128 + the signal when stopped, 1 and "internal error" for a bug.
"""

from __future__ import annotations

import contextlib
import errno
import os
import signal
import sys
import threading
from collections.abc import Iterator
from contextvars import ContextVar

TYPE_CHECKING = False  # typing itself is not imported: this module is the first the console script loads
if TYPE_CHECKING:
    from typing import Any

    from rbt_cli.host import PluginHost

#: the signals that stop rbt as Ctrl-C does; the exit code is 128 + the signal
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)

#: the plugin host of the command running in this context (:func:`command`), None outside one
_COMMAND: ContextVar[PluginHost | None] = ContextVar("rbt_command", default=None)
#: the stop signals that came while the commands of this process ran: a process's, as signals are
#: (at its end, a stop that a command said already is not said again)
signalled: list[int] = []


def running() -> PluginHost | None:
    """The plugin host of the command running here, or None."""
    return _COMMAND.get()


def install() -> None:
    """Send the stop signals to :func:`on_stop` (an inherited "ignore" stays: a sweep's workers)."""
    for sig in STOP_SIGNALS:
        if signal.getsignal(sig) is not signal.SIG_IGN:
            signal.signal(sig, on_stop)


def on_stop(signum: int, frame: object) -> None:
    """The stop signals' one handler (see the module's text)."""
    host = _COMMAND.get()
    if host is None:
        _end_now(signum)
        return
    host.note_signal(signum)  # a KeyboardInterrupt after it is the user's, not a plugin's fault
    signalled.append(signum)
    if signum == signal.SIGINT:
        raise KeyboardInterrupt
    from rbt_cli.errors import Interrupted

    raise Interrupted(signum)  # outside a run's ticks; inside them the run's own handler takes it


def _end_now(signum: int) -> None:
    if not signalled:  # the first stop signal: say it (a command said its own)
        say(f"interrupted{_by(signum)}")
    for stream in (sys.stdout, sys.stderr):  # what was printed reaches its reader
        with contextlib.suppress(OSError, ValueError, AttributeError):
            stream.flush()
    os._exit(128 + signum)


@contextlib.contextmanager
def command(host: PluginHost) -> Iterator[None]:
    """While a command runs, ``host`` is its plugin host and hears the stop signals (:func:`on_stop`,
    installed for the block where the console script did not: a command called in-process, as tests
    do; the handlers before come back afterwards)."""
    previous: dict[signal.Signals, Any] = {}
    if threading.current_thread() is threading.main_thread():
        for sig in STOP_SIGNALS:
            current = signal.getsignal(sig)
            if current is not signal.SIG_IGN and current is not on_stop:
                previous[sig] = signal.signal(sig, on_stop)
    token = _COMMAND.set(host)
    try:
        yield
    finally:
        _COMMAND.reset(token)
        signalled.extend(host.signals)  # the run's own handler notes them in the host only
        for sig, handler in previous.items():
            signal.signal(sig, handler)


class Ending:
    """How rbt ends on an exception: the exit ``code``, the lines it says on stderr (``said``: pairs of
    a label, ``"error"``, ``"hint"``, ``"internal error"``, ``"note"`` or ``""`` for a bare line, and the
    text, never markup), and whether stdout is pointed at /dev/null (its reader left, or it cannot be
    written: the interpreter's own flush at exit would fail again)."""

    __slots__ = ("code", "quiet_stdout", "said")

    def __init__(self, code: int, said: tuple[tuple[str, str], ...] = (), *, quiet_stdout: bool = False):
        self.code, self.said, self.quiet_stdout = code, said, quiet_stdout


#: what an output that cannot be written raises, without naming a file
_UNWRITABLE = (errno.ENOSPC, errno.EIO, errno.EBADF)


def ending(e: BaseException, host: PluginHost | None) -> Ending | None:
    """How rbt ends on ``e``, raised in a command whose plugin host is ``host`` (None: outside any
    command, the console script's own moments); None when ``e`` goes on up (rbt's own SystemExit, a
    BaseException that is nobody's to catch, a bug with RBT_DEBUG set: its traceback)."""
    from rbt_cli.errors import Abort, RbtError

    if isinstance(e, RbtError):
        hint = (("hint", e.hint),) if e.hint else ()
        return Ending(e.exit_code, (*(("error", p.render()) for p in e.problems), *hint))
    if isinstance(e, BrokenPipeError):  # e.g. `rbt run ... | head`: the reader left; not a failure of ours
        return Ending(128 + signal.SIGPIPE, quiet_stdout=True)
    line = host.fault_line(e) if host is not None else None
    if line is not None:  # plugin code raised it (SystemExit too: never exit 0 for a plugin)
        return Ending(1, (("error", line),))
    if isinstance(e, (KeyboardInterrupt, Abort)):
        signum: int = getattr(e, "signum", None) or signal.SIGINT
        if host is None or not host.signals:  # not a signal this process took: a sweep's deferred stop
            signalled.append(signum)
        return Ending(128 + signum, (("", f"interrupted{_by(signum)}"),))
    if isinstance(e, SystemExit):  # rbt's own (or click's)
        return None
    if isinstance(e, OSError):  # the system refused (a name too long, a full disk): say what
        from rbt_cli.text import shorten

        where = f"{shorten(str(e.filename), 200)}: " if e.filename else ""
        unwritable = not where and e.errno in _UNWRITABLE
        if unwritable:
            where = "cannot write the output: "
        return Ending(
            1, (("error", where + (e.strerror or str(e))),), quiet_stdout=unwritable and host is None
        )
    if not isinstance(e, Exception) or os.environ.get("RBT_DEBUG"):  # RBT_DEBUG=1: the traceback
        return None
    from rbt_cli.host.attribution import fault_text

    return Ending(
        1,
        (
            ("internal error", fault_text(e)),
            ("note", "This is a bug in rbt. Re-run with RBT_DEBUG=1 for the traceback."),
        ),
    )


def quiet_stdout() -> None:
    """Point fd 1 at /dev/null, so the interpreter's own flush at exit does not fail again."""
    with contextlib.suppress(OSError, ValueError, AttributeError):
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())


def plain_lines(end: Ending) -> list[str]:
    """``end``'s lines as plain text (the console script's, before rich is imported)."""
    return [f"{label}: {text}" if label and label != "note" else text for label, text in end.said]


def _by(signum: int) -> str:
    return "" if signum == signal.SIGINT else f" by {signal.Signals(signum).name}"


def say(line: str) -> None:
    """A plain line on stderr, whatever state stderr is in (closed, full)."""
    with contextlib.suppress(OSError, ValueError, AttributeError):
        sys.stderr.write(line + "\n")
        sys.stderr.flush()
