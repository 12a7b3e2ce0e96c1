"""Shipped data: the ltm/ and scenarios/ folders of the repository, mapped here in the wheel, and
where a command finds the LTM when none is named."""

from __future__ import annotations

from pathlib import Path


def shipped(kind: str) -> Path:
    """The packaged copy of the shipped ``ltm`` or ``scenarios`` folder."""
    from importlib import resources

    packaged = Path(str(resources.files("rbt_cli.data"))) / kind
    if packaged.is_dir():
        return packaged
    return Path(__file__).resolve().parents[2] / kind  # an editable install: the checkout's own folder


def default_ltm(explicit: str | Path | None = None) -> Path:
    """An explicit path wins; otherwise ``./ltm`` if present; otherwise the packaged copy."""
    if explicit is not None:
        return Path(explicit)
    here = Path("ltm")
    if here.is_dir():
        return here
    return shipped("ltm")
