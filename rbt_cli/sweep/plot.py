"""The picture of a sweep: how long successful runs took (sim time, ticks), and what the failures were."""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

from rbt_cli.errors import RunError, UsageError
from rbt_cli.files import unwritable, write_atomic


def save(plt: Any, fig: Any, path: str | Path, *, dpi: int) -> None:
    """Write ``fig`` to ``path`` (its format from the suffix) whole or not at all, and close it (for
    every ``--plot``: this one and rbt bench's)."""
    try:
        buffer = io.BytesIO()
        fig.savefig(buffer, dpi=dpi, format=Path(path).suffix.lstrip(".").lower() or "png")
        write_atomic(Path(path), buffer.getvalue())
    except OSError as e:
        raise RunError(f"cannot write the plot '{path}': {e.strerror}") from None
    finally:
        plt.close(fig)


#: what --plot writes, by the file's suffix (matplotlib's Agg backend writes these without extras)
FORMATS = ("png", "svg", "pdf")


def check_target(path: Path) -> None:
    """Fail before any run, not after them all: matplotlib must import, the suffix be a picture
    format and the folder exist (for every ``--plot``: this one and rbt bench's)."""
    import importlib.util

    if importlib.util.find_spec("matplotlib") is None:
        raise UsageError(
            "--plot needs matplotlib, which is not installed", hint="pip install 'rbt-cli[plot]'"
        )
    suffix = path.suffix.lstrip(".").lower()
    if suffix not in FORMATS:
        shown = f"'.{suffix}'" if suffix else "no suffix"
        raise UsageError(f"--plot takes FILE.png, FILE.svg or FILE.pdf, not {shown} ('{path}')")
    if path.parent != Path("") and not path.parent.is_dir():
        raise UsageError(f"--plot: the folder '{path.parent}' does not exist")
    why = unwritable(path)
    if why:
        raise UsageError(f"--plot: '{path}' {why}")


def pyplot() -> Any:
    """matplotlib's pyplot on the headless Agg backend, or the ``plot`` extra's install hint (for every
    ``--plot``: this one and rbt bench's)."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise RunError(
            "--plot needs matplotlib, which is not installed", hint="pip install 'rbt-cli[plot]'"
        ) from None
    return plt


def plot(summary: dict[str, Any], rows: list[dict[str, Any]], path: Path) -> None:
    """Write a PNG: sim-time and tick histograms of successful runs, and runs by outcome / reason."""
    plt = pyplot()
    ok = [r for r in rows if r["goal_reached"]]
    fig, (ax_t, ax_k, ax_r) = plt.subplots(1, 3, figsize=(13, 4.2), constrained_layout=True)
    ax_t.hist([r["sim_time_s"] for r in ok] or [0], bins=20, color="#2ca02c")
    ax_t.set(title="Sim time of successful runs", xlabel="s", ylabel="runs")
    ax_k.hist([r["ticks"] for r in ok] or [0], bins=20, color="#1f77b4")
    ax_k.set(title="Ticks of successful runs", xlabel="ticks")
    labels = ["goal"] + [f["reason"] for f in summary["failures"]]
    counts = [summary["succeeded"]] + [f["count"] for f in summary["failures"]]
    colours = ["#2ca02c"] + ["#d62728"] * len(summary["failures"])
    ax_r.barh(labels[::-1], counts[::-1], color=colours[::-1])
    ax_r.set(title="Runs by outcome / failure reason", xlabel="runs")
    from matplotlib.ticker import MaxNLocator

    for ax in (ax_t, ax_k):
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    ax_r.xaxis.set_major_locator(MaxNLocator(integer=True))
    lo, hi = summary["wilson95"] or (0.0, 0.0)
    rate = summary["success_rate"] or 0.0
    fig.suptitle(
        f"{summary['scenario']} ({summary['mode']}), "
        f"seeds {summary['seeds']['start']}:{summary['seeds']['stop']}: "
        f"success {rate:.1%} (95 % CI {lo:.1%}-{hi:.1%}, {summary['runs']} runs)",
        fontsize=10,
    )
    save(plt, fig, path, dpi=120)
