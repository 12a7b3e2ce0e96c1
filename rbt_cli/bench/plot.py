"""The scaling plot: nodes and execution time against the number of objects, RBT vs BT (matplotlib)."""

from __future__ import annotations

from pathlib import Path

from rbt_cli.bench.results import BenchReport
from rbt_cli.bench.scenes import CASE1_MAX_BOXES
from rbt_cli.sweep.plot import pyplot, save
from rbt_cli.tree.instantiate import NODE_LIMIT


def plot(report: BenchReport, path: Path) -> None:
    """Write a PNG: # nodes (left) and execution time (right) against the number of objects, RBT vs BT,
    both cases, log-log. Skipped BT sizes are marked where the tree stops. Needs the ``plot`` extra."""
    plt = pyplot()
    styles = {
        ("RBT", 1): dict(color="#1f77b4", marker="o", linestyle="-"),
        ("RBT", 2): dict(color="#2ca02c", marker="s", linestyle="-"),
        ("BT", 1): dict(color="#ff7f0e", marker="^", linestyle="--"),
        ("BT", 2): dict(color="#d62728", marker="D", linestyle="--"),
    }
    fig, (ax_n, ax_t) = plt.subplots(1, 2, figsize=(12, 5.2), constrained_layout=True)
    for (method, case), style in styles.items():
        mine = sorted((r for r in report.rows if (r.method, r.case) == (method, case)), key=lambda r: r.boxes)
        done = [r for r in mine if r.time_ms is not None]
        if not done:
            continue
        label = f"{method} case {case}"
        xs = [r.boxes for r in done]
        ax_n.plot(xs, [r.nodes_max for r in done], label=label, **style)
        ax_t.plot(xs, [r.time_ms.median for r in done if r.time_ms], label=label, **style)
        lo = [r.time_ms.p25 for r in done if r.time_ms]
        hi = [r.time_ms.p75 for r in done if r.time_ms]
        ax_t.fill_between(xs, lo, hi, color=style["color"], alpha=0.15, linewidth=0)
        stop = next((r for r in mine if r.skipped and "node limit" in r.skipped and r.boxes > xs[-1]), None)
        if stop is not None:
            ax_n.annotate(
                f"{label} stops: N={stop.boxes} would be\nover the {NODE_LIMIT:,}-node limit",
                xy=(xs[-1], done[-1].nodes_max or 1),
                xytext=(xs[-1] * 1.6, (done[-1].nodes_max or 1) * 1.5),
                fontsize=9,
                color=style["color"],
                arrowprops=dict(arrowstyle="->", color=style["color"]),
            )
    if any(r.case == 1 and r.skipped and "case 1 is swept" in r.skipped for r in report.rows):
        ax_t.text(
            0.98, 0.02, f"case 1 swept up to N = {CASE1_MAX_BOXES}: its chained preconditions grow as N²",
            transform=ax_t.transAxes, ha="right", va="bottom", fontsize=8.5, color="dimgrey",
        )  # fmt: skip
    ax_n.axhline(NODE_LIMIT, color="grey", linestyle=":", linewidth=1)
    ax_n.text(3, NODE_LIMIT * 1.15, f"node limit {NODE_LIMIT:,}", color="grey", fontsize=9)
    mode = report.rows[0].mode if report.rows else "instant"
    for ax, title, ylabel in (
        (ax_n, "Tree size", "# nodes (max over the run)"),
        (ax_t, f"Execution time ({mode} mode: sum of tick times to the goal)", "time (ms), median and IQR"),
    ):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("number of objects N")
        ax.set_ylabel(ylabel)
        ax.set_title(title, fontsize=11)
        ax.grid(True, which="major", alpha=0.4)
        ax.grid(True, which="minor", alpha=0.12)
        ax.legend(fontsize=9)
    machine = report.machine
    where = ", ".join(
        (
            f"{machine.get('cpu', '?')}, {machine.get('cores', '?')} cores",
            f"Python {machine.get('python', '?')}",
            f"py_trees {machine.get('py_trees', '?')}",
        )
    )
    fig.suptitle(
        f"RBT vs standard BT, sorting N boxes  ({where})",
        fontsize=10,
    )
    save(plt, fig, path, dpi=130)
