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


def scenario_path(text: str | Path) -> Path:
    """A scenario named on the command line: a path as given when it exists or looks like one (it has a
    folder or a suffix); otherwise the shipped scenario of that name (``rbt run case2``), if there is
    one, so an installed rbt runs the scenarios it ships from any folder."""
    p = Path(text)
    if p.exists() or p.suffix or "/" in str(text) or len(p.parts) != 1:
        return p
    candidate = shipped("scenarios") / f"{p.name}.json"
    return candidate if candidate.is_file() else p


def shipped_scenarios() -> list[Path]:
    """The shipped scenario files, by name."""
    return sorted(shipped("scenarios").glob("*.json"))
