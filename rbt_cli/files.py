"""Writing output files whole or not at all: a temporary file beside the target, renamed into place,
with the permissions a plain ``open()`` would give (``mkstemp`` alone makes them 0600).

The target is where the name leads: through a symbolic link, the file it points to is replaced (the
link stays); a device or a FIFO (``/dev/null``, ``/dev/stdout``, a pipe) is written in place, as
``open()`` would, since renaming over it would put a file where the device was.
"""

from __future__ import annotations

import contextlib
import errno
import os
import stat
import tempfile
from collections.abc import Iterable
from pathlib import Path
from typing import BinaryIO


def default_mode() -> int:
    """0666 less the process umask: what ``open(path, "w")`` gives a new file."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def temp_beside(target: Path) -> tuple[int, Path]:
    """A new temporary file beside ``target`` (same folder, so a rename is atomic): its open file
    descriptor and path. Hidden, named after the target, so a leftover says whose it was."""
    # a name the file system allows must still work: 255 bytes less what is added to it
    prefix = f".{target.name}." if len(os.fsencode(target.name)) <= 200 else ".rbt-"
    fd, tmp = tempfile.mkstemp(prefix=prefix, suffix=".tmp", dir=target.parent)
    return fd, Path(tmp)


def publish(tmp: Path, target: Path) -> None:
    """Rename the finished ``tmp`` into ``target`` with :func:`default_mode` permissions; on failure
    ``tmp`` is removed and the error raised (``target`` is then as it was)."""
    try:
        os.chmod(tmp, default_mode())
        os.replace(tmp, target)
    except BaseException:
        discard(tmp)
        raise


def discard(tmp: Path) -> None:
    """Remove an unfinished temporary file, if it is still there."""
    with contextlib.suppress(OSError):
        os.unlink(tmp)


def stage(target: Path, data: bytes) -> Path:
    """``data`` in a temporary file beside ``target`` (see :func:`temp_beside`) with
    :func:`default_mode` permissions; the caller renames it into place (:func:`publish`, or
    ``os.replace`` for several at once) or :func:`discard`-s it."""
    fd, tmp = temp_beside(target)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.chmod(tmp, default_mode())
    except BaseException:
        discard(tmp)
        raise
    return tmp


def destination(target: Path) -> Path:
    """Where writing ``target`` puts the data: the file a symbolic link points to, else ``target``."""
    return Path(os.path.realpath(target)) if target.is_symlink() else target


def overwrites(target: Path, inputs: Iterable[str | Path | None]) -> str | None:
    """Why writing ``target`` would harm an input, or None: it is the same file (also through links),
    or a ``*.json`` straight inside an input folder (an LTM folder: a new file there joins the LTM).
    Devices and FIFOs harm nothing (``-o /dev/stdout``)."""
    try:
        out = Path(os.path.realpath(target))
    except (OSError, ValueError):
        return None
    if is_special(out):
        return None
    for given in inputs:
        if given is None:
            continue
        try:
            q = Path(os.path.realpath(given))
        except (OSError, ValueError):
            continue
        if out == q or _same_file(out, q):  # also a hard link to it
            return f"would overwrite an input ({given})"
        if q.is_dir() and out.parent == q and out.suffix == ".json":
            if out.exists():
                return f"would overwrite a file of the LTM folder {given}, an input"
            return f"would add a file to the LTM folder {given}, an input"
        if q.is_dir() and out.exists() and any(_same_file(out, f) for f in q.glob("*.json")):
            return f"would overwrite a file of the LTM folder {given}, an input (it is a hard link to it)"
    return None


def _same_file(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except (OSError, ValueError):
        return False


def open_special(target: Path) -> int:
    """A write descriptor of a device or FIFO. A FIFO nobody reads is refused at once (ENXIO), not
    waited on forever; one with a reader is written as ``open()`` would."""
    if not stat.S_ISFIFO(os.stat(target).st_mode):
        return os.open(target, os.O_WRONLY)
    try:
        fd = os.open(target, os.O_WRONLY | os.O_NONBLOCK)
    except OSError as e:
        if e.errno == errno.ENXIO:
            raise OSError(errno.ENXIO, "is a FIFO that nobody reads", str(target)) from None
        raise
    os.set_blocking(fd, True)
    return fd


def unwritable(target: Path) -> str:
    """Why a whole-file output cannot be written at ``target``, said before the work that makes it
    (a folder in its place, a folder that is not there or not writable), or ""."""
    target = destination(target)
    if target.is_dir():
        return "is a folder, not a file"
    if is_special(target):
        return ""
    folder = target.parent
    if not folder.is_dir():
        return f"cannot be written: the folder {folder} does not exist"
    if not os.access(folder, os.W_OK):
        return f"cannot be written: the folder {folder} is not writable"
    return ""


def kind_of(mode: int) -> str:
    """What a file that is not a regular one is, for a message: "a folder", "a FIFO", "a socket",
    "a device", else "not a regular file" (the one home of these words)."""
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a FIFO"
    if stat.S_ISSOCK(mode):
        return "a socket"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    return "not a regular file"


def not_regular(path: Path) -> str:
    """What ``path`` is when it exists and is neither a regular file nor a folder ("a FIFO", "a
    device", "a socket"), else "": an input read as a file is refused unread, never waited on."""
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return ""
    return "" if stat.S_ISREG(mode) or stat.S_ISDIR(mode) else kind_of(mode)


def is_special(target: Path) -> bool:
    """An existing device, FIFO or socket: written in place, never renamed over."""
    try:
        mode = os.stat(target).st_mode
    except OSError:
        return False
    return not (stat.S_ISREG(mode) or stat.S_ISDIR(mode))


class Staged:
    """An output file on its way: write to ``path`` (a temporary file beside the target, or the target
    itself when it is a device or a FIFO), then :meth:`commit` (renamed into place whole) or
    :meth:`abandon` (the temporary file removed, the target as it was)."""

    def __init__(self, target: Path) -> None:
        self.target = destination(Path(target))
        self.in_place = is_special(self.target)
        if self.in_place:
            self.path = self.target
        else:
            fd, self.path = temp_beside(self.target)
            os.close(fd)

    def open(self) -> BinaryIO:
        """``path`` open for writing (a FIFO nobody reads: an error, see :func:`open_special`)."""
        return open(open_special(self.path) if self.in_place else self.path, "wb")

    def commit(self) -> None:
        if not self.in_place:
            publish(self.path, self.target)

    def abandon(self) -> None:
        if not self.in_place:
            discard(self.path)


def write_atomic(target: Path, data: bytes) -> None:
    """Write ``target`` whole or not at all (a reader never sees half a file); see the module."""
    out = Staged(target)
    try:
        with out.open() as f:
            f.write(data)
    except BaseException:
        out.abandon()
        raise
    out.commit()
