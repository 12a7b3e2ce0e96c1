"""Importing and connecting pybullet quietly.

pybullet prints "pybullet build time: ..." from C on import (to stderr in this build, to stdout in
others), and its loaders print warnings with ``printf``. Both go to the raw file descriptors, below
Python's ``sys.stdout``/``sys.stderr``, so they would break the CLI's clean (or JSON) output.
:func:`quiet_fds` points fds 1 and 2 at ``/dev/null`` while they run and flushes C's stdio buffers
before restoring them, since a buffered banner would otherwise surface later. Python exceptions are
unaffected: they carry their own messages.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys
from collections.abc import Callable, Iterator
from types import ModuleType


def _flush_c_stdio() -> None:
    # No libc symbol table (an unusual platform): then there is no C buffer we could reach anyway.
    with contextlib.suppress(OSError, AttributeError, TypeError):
        ctypes.CDLL(None).fflush(None)


def _flush_python() -> None:
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError, ValueError, AttributeError):
            stream.flush()


@contextlib.contextmanager
def quiet_fds() -> Iterator[None]:
    """Silence everything written to file descriptors 1 and 2 (Python and C) inside the block."""
    _flush_python()
    try:
        saved = [os.dup(1), os.dup(2)]
    except OSError:  # no real fds (e.g. an embedded interpreter): nothing to silence
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        yield
    finally:
        _flush_python()
        _flush_c_stdio()
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, devnull):
            os.close(fd)


def divert_c_stdout() -> Callable[[], None]:
    """From now until the returned function is called, what C code writes to fd 1 goes to stderr
    (the GUI window's thread prints its OpenGL details whenever it gets round to it), while Python's
    ``sys.stdout`` still writes where fd 1 went: a ``--format json`` reader gets only JSON."""
    _flush_python()
    try:
        saved = os.dup(1)
        os.dup2(2, 1)
    except OSError:  # no real fds: nothing to divert
        return lambda: None
    before = sys.stdout
    encoding = getattr(before, "encoding", None) or "utf-8"
    sys.stdout = open(saved, "w", encoding=encoding, closefd=False)  # noqa: SIM115 -- closed by restore

    def restore() -> None:
        _flush_python()
        _flush_c_stdio()
        diverted = sys.stdout
        sys.stdout = before
        with contextlib.suppress(OSError, ValueError):
            diverted.close()
        with contextlib.suppress(OSError):
            os.dup2(saved, 1)
            os.close(saved)

    return restore


def import_pybullet() -> tuple[ModuleType, ModuleType]:
    """``(pybullet, pybullet_data)``, imported with the C-level banner suppressed."""
    with quiet_fds():
        import pybullet
        import pybullet_data
    return pybullet, pybullet_data
