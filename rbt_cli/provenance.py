"""What every measured figure carries (``bench/*.json``): its format version, when it was measured, the
commit of rbt it measured, and the machine. One home for that header: ``rbt bench --format json``,
``python -m rbt_cli.bench.overhead``, ``python -m rbt_cli.sweep.throughput`` and ``python -m
rbt_cli.bench.figures`` all write it."""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
from collections.abc import Callable, Mapping
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

#: the checkout rbt runs from, when it runs from one (``pip install -e .``); an installed wheel has none
_SOURCE = Path(__file__).resolve().parents[1]


def header(format_version: int) -> dict[str, Any]:
    """``{"format_version", "date" (UTC, ISO 8601), "commit" (or None), "dirty", "machine",
    "load_average"}``: the load average (1, 5 and 15 minutes) when the figures were written says how
    busy the machine was while they were measured."""
    commit, dirty = source_commit()
    return {
        "format_version": format_version,
        "date": datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "commit": commit,
        "dirty": dirty,
        "machine": machine_info(),
        "load_average": [round(x, 2) for x in os.getloadavg()] if hasattr(os, "getloadavg") else None,
    }


def source_commit() -> tuple[str | None, bool | None]:
    """The git commit of the checkout rbt's code comes from, and whether its tracked files differ from
    it; ``(None, None)`` outside a git checkout (an installed wheel) or without git."""
    if not (_SOURCE / ".git").exists():
        return None, None

    def git(*args: str) -> str | None:
        try:
            r = subprocess.run(
                ["git", "-C", str(_SOURCE), *args], capture_output=True, text=True, timeout=30, check=False
            )
        except (OSError, subprocess.SubprocessError):
            return None
        return r.stdout if r.returncode == 0 else None

    commit = git("rev-parse", "HEAD")
    if commit is None:
        return None, None
    changes = git("status", "--porcelain", "--untracked-files=no")
    return commit.strip(), bool(changes.strip()) if changes is not None else None


def machine_info() -> dict[str, Any]:
    """What the numbers were measured on."""
    from importlib.metadata import PackageNotFoundError, version

    from rbt_cli import __version__

    def pkg(name: str) -> str | None:
        try:
            return version(name)
        except PackageNotFoundError:
            return None

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            cpu = next((ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name")), cpu)
    except OSError:
        pass
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "implementation": platform.python_implementation(),
        "py_trees": pkg("py_trees"),
        "pybullet": pkg("pybullet"),
        "platform": platform.platform(),
        "rbt": __version__,
    }


def figure_main(
    description: str,
    measured: Mapping[str, Callable[[], dict[str, Any]]],
    format_version: int,
    argv: list[str] | None = None,
) -> None:
    """The command line of a module of named figures (``python -m rbt_cli.bench.figures NAME``): measure
    the one named and print it as JSON under :func:`header`."""
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("figure", choices=list(measured))
    figure = ap.parse_args(argv).figure
    print(json.dumps({**header(format_version), "figure": figure, **measured[figure]()}, indent=2))
