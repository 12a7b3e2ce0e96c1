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
from collections.abc import Iterator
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


def import_pybullet() -> tuple[ModuleType, ModuleType]:
    """``(pybullet, pybullet_data)``, imported with the C-level banner suppressed."""
    with quiet_fds():
        import pybullet
        import pybullet_data
    return pybullet, pybullet_data
