"""What ``rbt report`` reads besides the trace (``rbt_cli.runtime.trace.read_trace``): a GIF, snapshots,
a folder; refused unopened when it is not a regular file or is bigger than rbt writes."""

from __future__ import annotations

import os
from pathlib import Path

from rbt_cli.errors import Problem, RbtError
from rbt_cli.files import refusal


class ReportError(RbtError):
    """A frame source or the output of ``rbt report`` is unusable."""


def refused(path: Path, noun: str) -> ReportError | None:
    """The error for an input the command line names that :func:`~rbt_cli.files.refusal` refuses, or
    None."""
    why = refusal(path, noun)
    if not why:
        return None
    there = not why.startswith(("does not exist", "cannot be read"))
    return ReportError(Problem(os.fspath(path), message=why + ("; refused unread" if there else "")))
