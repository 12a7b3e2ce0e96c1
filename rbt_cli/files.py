"""Writing output files whole or not at all: a temporary file beside the target, renamed into place,
with the permissions a plain ``open()`` would give (``mkstemp`` alone makes them 0600).

The target is where the name leads: through a symbolic link, the file it points to is replaced (the
link stays); a device or a FIFO (``/dev/null``, a pipe) is written in place, as ``open()`` would,
since renaming over it would put a file where the device was; so is an open descriptor
(``/dev/stdout``, ``/proc/self/fd/N``: whatever it is open on, a pipe, a file, a terminal). Nothing
here waits on a FIFO that nobody reads (:func:`open_output`).
"""

from __future__ import annotations

import contextlib
import errno
import os
import stat
import tempfile
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO


def unnameable(text: str) -> str:
    """Why a path-valued field of a file cannot name a file on any system ('' when it can): a NUL
    byte ends a name for the operating system, so Python refuses it (a ValueError, not an OSError)."""
    return "holds a NUL byte (\\x00): no file can be named so" if "\x00" in text else ""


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
    """Where writing ``target`` puts the data: the file a symbolic link points to, else ``target``; a
    link to an open descriptor (``/dev/stdout`` -> ``/proc/self/fd/1``) stops at the descriptor, whose
    own link names no file (``pipe:[...]``)."""
    if not target.is_symlink():
        return target
    step = target
    for _ in range(40):  # the kernel's own limit on links followed
        if is_descriptor(step) or not step.is_symlink():
            return step
        step = step.parent / os.readlink(step)
    return Path(os.path.realpath(target))


def is_descriptor(path: Path) -> bool:
    """A name of an open file descriptor: ``/proc/PID/fd/N`` (``self``, ``thread-self``) or
    ``/dev/fd/N``. Written in place, as what it is open on."""
    folder = os.path.normpath(os.path.abspath(path.parent))
    parts = folder.split(os.sep)
    return path.name.isdigit() and (
        folder == "/dev/fd" or (len(parts) == 4 and parts[1] == "proc" and parts[3] == "fd")
    )


def is_stdout(path: Path) -> bool:
    """Whether writing ``path`` writes this process's stdout (``-o /dev/stdout``, or the very file
    stdout is redirected to): what the command would print there must go to stderr instead."""
    try:
        a, b = os.stat(path), os.fstat(1)
    except (OSError, ValueError):
        return False
    return (a.st_dev, a.st_ino) == (b.st_dev, b.st_ino)


def _own_descriptor(path: Path) -> int | None:
    """N when ``path`` names this process's descriptor N (``/dev/fd/N``, ``/proc/self/fd/N``)."""
    if not is_descriptor(path):
        return None
    pid = Path(os.path.abspath(path)).parent.parent.name
    mine = pid in ("self", "thread-self", str(os.getpid())) or str(path.parent) == "/dev/fd"
    return int(path.name) if mine else None


@dataclass(frozen=True)
class Code:
    """A plugin's code as an input of a command: its module's file, or a package's folder (every file
    under it is its code)."""

    plugin: str
    where: str


def plugin_code(plugin_files: Mapping[str, str]) -> list[Code]:
    """The code of the loaded plugins (``Registry.plugin_files``), as inputs for :func:`overwrites`."""
    return [Code(name, where) for name, where in plugin_files.items()]


def overwrites(target: Path, inputs: Iterable[str | Path | Code | None]) -> str | None:
    """Why writing ``target`` would harm an input, or None: it is the same file (also through links),
    a ``*.json`` straight inside an input folder (an LTM folder: a new file there joins the LTM), or a
    plugin's code (its module, or any file in its package's folder). The one judge of an output over
    an input: every command asks it, for every output it writes. Devices, FIFOs and open descriptors
    harm nothing (``-o /dev/stdout``), unless the descriptor is open on an input."""
    try:
        out = Path(os.path.realpath(destination(target)))
    except (OSError, ValueError):
        return None
    if is_special(out):
        return None
    for given in inputs:
        if given is None:
            continue
        where = given.where if isinstance(given, Code) else given
        try:
            q = Path(os.path.realpath(where))
        except (OSError, ValueError):
            continue
        if isinstance(given, Code):
            if out == q or _same_file(out, q):
                return f"would overwrite the code of plugin '{given.plugin}' ({where}), an input"
            if q.is_dir() and q in out.parents:
                return f"would write into the package folder of plugin '{given.plugin}' ({where}), an input"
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


def open_output(target: Path, flags: int = 0) -> int:
    """A write descriptor of ``target`` (``flags`` added, e.g. ``O_CREAT``), opened without waiting:
    a FIFO nobody reads is refused at once (ENXIO, "is a FIFO that nobody reads"), never waited on
    forever; anything else is written as ``open()`` would (the descriptor is blocking again)."""
    own = _own_descriptor(destination(target))
    if own is not None:  # this process's stdout: the same open file, at its offset, in its mode (>>)
        return os.dup(own)
    try:
        fd = os.open(target, os.O_WRONLY | os.O_NONBLOCK | flags, 0o666)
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
    if is_special(target) or is_descriptor(target):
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
    itself when it is a device, a FIFO or an open descriptor), then :meth:`commit` (renamed into place
    whole) or :meth:`abandon` (the temporary file removed, the target as it was)."""

    def __init__(self, target: Path) -> None:
        self.target = destination(Path(target))
        self.in_place = is_special(self.target) or is_descriptor(self.target)
        if self.in_place:
            self.path = self.target
        else:
            fd, self.path = temp_beside(self.target)
            os.close(fd)

    def open(self) -> BinaryIO:
        """``path`` open for writing (a FIFO nobody reads: an error, see :func:`open_output`)."""
        return open(open_output(self.path) if self.in_place else self.path, "wb")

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
