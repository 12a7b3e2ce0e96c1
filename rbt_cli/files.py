"""Writing output files whole or not at all: a temporary file beside the target, renamed into place,
with the permissions a plain ``open()`` would give (``mkstemp`` alone makes them 0600)."""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path


def default_mode() -> int:
    """0666 less the process umask: what ``open(path, "w")`` gives a new file."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def stage(target: Path, data: bytes) -> Path:
    """``data`` in a temporary file beside ``target`` (same folder, so a rename is atomic), with
    :func:`default_mode` permissions; the caller renames it into place or removes it."""
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.chmod(tmp, default_mode())
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return Path(tmp)


def write_atomic(target: Path, data: bytes) -> None:
    """Write ``target`` whole or not at all (a reader never sees half a file)."""
    tmp = stage(target, data)
    try:
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
