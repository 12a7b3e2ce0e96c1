"""Writing LTM documents into a folder: every file or none of them, and no overwriting unless asked."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

from rbt_cli.errors import LtmError, Problem
from rbt_cli.files import stage


def write_documents(
    folder: str | os.PathLike[str], documents: Mapping[str, bytes], *, force: bool = False
) -> list[Path]:
    """Write ``{file name: bytes}`` into ``folder`` (created when missing); returns the paths written.

    Refuses, before writing anything, when a file already exists and ``force`` is false, or when a name
    is not a plain file name. Each file is written to a temporary name and renamed into place.
    """
    target = Path(folder)
    shown = os.fspath(folder)
    if target.exists() and not target.is_dir():
        raise LtmError(Problem(shown, message="exists and is not a folder"))
    bad = [n for n in documents if not n or n != os.path.basename(n) or n in (".", "..")]
    if bad:
        raise LtmError(Problem(shown, message=f"refusing to write {bad[0]!r}: not a plain file name"))
    folders = sorted(n for n in documents if (target / n).is_dir() and not (target / n).is_symlink())
    if folders:
        raise LtmError(
            Problem(str(target / folders[0]), message="is a folder, not a file; nothing was written"),
            hint="move it away or choose another folder",
        )
    existing = sorted(n for n in documents if (target / n).exists() or (target / n).is_symlink())
    if existing and not force:
        names = ", ".join(existing[:5]) + (f" and {len(existing) - 5} more" if len(existing) > 5 else "")
        raise LtmError(
            Problem(shown, message=f"already holds {names}; nothing was written"),
            hint="pass --force to overwrite, or choose another folder",
        )
    try:
        target.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise LtmError(Problem(shown, message=f"cannot be created: {e.strerror}")) from None
    # Write every file to a temporary name first; rename only once all are written, so a failure
    # (a full disk, say) leaves no partial LTM and no temporary files behind.
    staged: list[tuple[Path, Path]] = []
    try:
        for name, data in sorted(documents.items()):
            staged.append((stage(target / name, data), target / name))
    except OSError as e:
        for tmp, _ in staged:
            tmp.unlink(missing_ok=True)
        where = str(target / sorted(documents)[len(staged)]) if len(staged) < len(documents) else shown
        raise LtmError(
            Problem(where, message=f"cannot be written: {e.strerror}; nothing was written")
        ) from None
    done = 0
    try:
        for tmp, path in staged:
            os.replace(tmp, path)
            done += 1
    except OSError as e:  # a rename refused (the folder changed under us): say what was left
        for tmp, _ in staged[done:]:
            tmp.unlink(missing_ok=True)
        raise LtmError(
            Problem(str(staged[done][1]), message=f"cannot be written: {e.strerror}; {done} file(s) were")
        ) from None
    return [path for _, path in staged]
