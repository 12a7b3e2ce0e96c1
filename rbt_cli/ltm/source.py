"""Where LTM documents come from. A source yields raw documents; it neither parses nor checks them.

:class:`FolderSource` is the LTM as a folder (SPEC §1): its LTM files are the regular ``*.json``
files directly inside it. It is also where file-system safety lives:

- a file over :data:`MAX_FILE_BYTES` is refused from its ``lstat`` size, before it is opened;
- only regular files are opened: a FIFO, socket or device is refused from ``lstat`` and never opened
  (the open also uses ``O_NONBLOCK`` and re-checks with ``fstat``, in case the entry is swapped);
- symbolic links are refused and named (``O_NOFOLLOW`` too), even when they point at a good file;
- names starting with ``.`` are ignored like any other non-LTM name: editors keep lock files such as
  ``.#tree.json`` there. The folder itself may be given through a symbolic link.

Another store (e.g. SQLite) implements :class:`LtmSource` and hands its documents to
:func:`rbt_cli.ltm.loader.build_index`.
"""

from __future__ import annotations

import os
import stat
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from rbt_cli.errors import LtmError, Problem
from rbt_cli.files import kind_of

MAX_FILE_BYTES = 10 * 1024 * 1024  # 10 MiB (SPEC §1)
LTM_SUFFIX = ".json"

_OPEN_FLAGS = (
    os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)
)


@dataclass(frozen=True)
class Document:
    """One LTM document: its display name and raw bytes, or (``data is None``) why it was refused."""

    name: str
    data: bytes | None
    problem: Problem | None = None


class LtmSource(Protocol):
    """A store of LTM documents.

    ``name`` is how the whole LTM is shown (``ltm/``). :meth:`documents` returns every document,
    sorted by name, including refused ones (with their problem). It raises :class:`LtmError` only
    when the store as a whole is unusable (missing, not a folder, holding no documents).
    """

    @property
    def name(self) -> str: ...

    def documents(self) -> list[Document]: ...


def display_folder(path: str | os.PathLike[str]) -> str:
    """``ltm`` and ``ltm/`` both show as ``ltm/``; file names are appended to this."""
    text = os.fspath(path)
    return text if text.endswith(("/", os.sep)) else text + "/"


def _too_big(size: int, limit: int, noun: str) -> str:
    shown = "10 MiB" if limit == MAX_FILE_BYTES else f"{limit:,}-byte"
    return f"is {size:,} bytes, over the {shown} limit for {noun}; refused unread"


class FolderSource:
    """The LTM folder at ``path``: every regular ``*.json`` file directly inside it."""

    def __init__(self, path: str | os.PathLike[str], *, max_bytes: int = MAX_FILE_BYTES) -> None:
        self.path = Path(path)
        self._given = os.fspath(path)
        # "ltm/" for a folder; a path that is no folder is shown just as it was given
        self._name = display_folder(path) if os.path.isdir(path) else self._given
        self.max_bytes = max_bytes

    @property
    def name(self) -> str:
        return self._name

    def documents(self) -> list[Document]:
        try:
            st = os.stat(self.path)
        except FileNotFoundError:
            raise LtmError(Problem(self._name, message="does not exist")) from None
        except OSError as e:
            raise LtmError(Problem(self._name, message=f"cannot be read: {e.strerror}")) from None
        if not stat.S_ISDIR(st.st_mode):
            what = "a file" if stat.S_ISREG(st.st_mode) else kind_of(st.st_mode)
            message = f"is {what}, not a folder: an LTM is a folder of *.json files (or one .sqlite file)"
            raise LtmError(Problem(self._name, message=message))
        try:
            with os.scandir(self.path) as it:
                names = sorted(
                    e.name for e in it if e.name.endswith(LTM_SUFFIX) and not e.name.startswith(".")
                )
        except OSError as e:
            raise LtmError(Problem(self._name, message=f"cannot be listed: {e.strerror}")) from None
        if not names:
            raise LtmError(
                Problem(self._name, message="holds no *.json files: an LTM is a folder of *.json files")
            )
        return [self._read(display_folder(self._given), entry) for entry in names]

    def _read(self, folder: str, entry: str) -> Document:
        return read_regular_file(os.path.join(self.path, entry), folder + entry, max_bytes=self.max_bytes)


def read_regular_file(
    path: str | os.PathLike[str], shown: str, *, max_bytes: int = MAX_FILE_BYTES, noun: str = "an LTM file"
) -> Document:
    """Read one file safely: refuse symlinks, non-regular files and files over ``max_bytes`` unread.
    ``noun``: what the file is, in messages ("an LTM file", "a scenario file")."""

    def refused(message: str) -> Document:
        return Document(shown, None, Problem(shown, message=message))

    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return refused("does not exist")
    except OSError as e:
        return refused(f"cannot be read: {e.strerror}")
    if stat.S_ISLNK(st.st_mode):
        return refused(f"is a symbolic link; refused ({noun.split(' ', 1)[1]}s must be regular files)")
    if not stat.S_ISREG(st.st_mode):
        return refused(f"is {kind_of(st.st_mode)}, not a regular file; refused unread")
    if st.st_size > max_bytes:
        return refused(_too_big(st.st_size, max_bytes, noun))
    try:
        fd = os.open(path, _OPEN_FLAGS)
    except OSError as e:
        return refused(f"cannot be opened: {e.strerror}")
    try:
        now = os.fstat(fd)
        # The entry may have been replaced between lstat and open: check what was really opened.
        if not stat.S_ISREG(now.st_mode):
            return refused(f"is {kind_of(now.st_mode)}, not a regular file; refused unread")
        if now.st_size > max_bytes:
            return refused(_too_big(now.st_size, max_bytes, noun))
        chunks: list[bytes] = []
        total = 0
        while True:
            chunk = os.read(fd, min(1 << 20, max_bytes + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            if total > max_bytes:  # it grew while being read
                return refused(_too_big(total, max_bytes, noun))
    except OSError as e:
        return refused(f"cannot be read: {e.strerror}")
    finally:
        os.close(fd)
    return Document(shown, b"".join(chunks))
