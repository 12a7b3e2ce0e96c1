"""Python's own reports of an exception it could not raise: a ``__del__`` that raised (an "ignored"
exception) and a thread that ended by one, each said on one line, without a traceback (plugin code
runs finalisers and threads rbt does not own)."""

from __future__ import annotations

import contextlib
import functools
import signal
import sys
import threading
from collections.abc import Callable

from rbt_cli.host import PluginHost
from rbt_cli.host.attribution import fault_text
from rbt_cli.text import escape


def install(host_of: Callable[[], PluginHost]) -> None:
    """Take over ``sys.unraisablehook`` and ``threading.excepthook`` for the process; ``host_of()``: the
    plugin host of the command running then (which knows the signals that came)."""
    sys.unraisablehook = functools.partial(_ignored, host_of)
    threading.excepthook = _thread_raised


def _ignored(host_of: Callable[[], PluginHost], unraisable: object) -> None:
    """An exception Python had to ignore: one line. A KeyboardInterrupt of a real stop signal (it came
    while Python ran a finaliser) is no one's fault: the signal is raised again, so that the stop it
    asks for still happens."""
    e = getattr(unraisable, "exc_value", None)
    host = host_of()
    if isinstance(e, KeyboardInterrupt) and host.not_a_fault(e):
        signal.raise_signal(host.last_signal() or signal.SIGINT)
        return
    if isinstance(e, OSError) and host.signals and _of_the_pools(getattr(unraisable, "object", None)):
        return  # a stop closed the pipe first (see _of_the_pools): nothing the user can act on
    what = fault_text(e) if isinstance(e, BaseException) else "an exception"
    _warn(f"warning: an exception was ignored ({what})")


#: the standard library's process pools, whose finalisers may meet a pipe a stop already closed
_POOLS = ("concurrent.futures", "multiprocessing")


def _of_the_pools(obj: object) -> bool:
    """Whether ``obj`` (what raised the ignored exception: a finaliser, a method) is the standard
    library's process pools'. When a stop ends a parallel sweep, ``ProcessPoolExecutor``'s wakeup
    pipe can be closed by one of its threads while its finaliser closes it again (an ``OSError``,
    EBADF, that Python can only ignore: CPython 3.11's ``_ThreadWakeup``); said only after a stop."""
    module = getattr(obj, "__module__", None) or type(obj).__module__
    return isinstance(module, str) and any(module == p or module.startswith(p + ".") for p in _POOLS)


def _thread_raised(args: object) -> None:
    """A thread (a plugin's) ended by an exception: one line, not its traceback."""
    e = getattr(args, "exc_value", None)
    thread = getattr(args, "thread", None)
    name = escape(thread.name) if thread is not None else "?"
    what = fault_text(e) if isinstance(e, BaseException) else "an exception"
    _warn(f"warning: thread '{name}' ended with {what}")


def _warn(line: str) -> None:
    with contextlib.suppress(OSError, ValueError, AttributeError):
        sys.stderr.write(line + "\n")
