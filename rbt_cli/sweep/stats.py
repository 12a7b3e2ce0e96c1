"""A sweep's numbers: the success rate with its 95 % Wilson interval, failures grouped by reason with
example seeds, and median / p5 / p95 of what each run measured."""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence
from typing import Any

Z95 = 1.959963984540054  # the two-sided 95 % normal quantile
#: Seeds named per failure reason (all are in the results file).
EXAMPLE_SEEDS = 5


def wilson(successes: int, runs: int, z: float = Z95) -> tuple[float, float] | None:
    """The Wilson score interval of ``successes`` out of ``runs`` (None for no runs). Unlike the
    normal approximation it stays inside [0, 1] and is honest for 0 or all successes."""
    if runs == 0:
        return None
    p = successes / runs
    centre = (p + z * z / (2 * runs)) / (1 + z * z / runs)
    half = z * math.sqrt(p * (1 - p) / runs + z * z / (4 * runs * runs)) / (1 + z * z / runs)
    return max(0.0, centre - half), min(1.0, centre + half)


def quantiles(values: Sequence[float]) -> dict[str, float] | None:
    """``{"median", "p5", "p95"}`` (inclusive method; one value is all three), or None."""
    if not values:
        return None
    if len(values) == 1:
        v = float(values[0])
        return {"median": v, "p5": v, "p95": v}
    q = statistics.quantiles(values, n=20, method="inclusive")
    return {"median": round(statistics.median(values), 6), "p5": round(q[0], 6), "p95": round(q[18], 6)}


def failures(rows: Sequence[dict[str, Any]], reproduce: str) -> list[dict[str, Any]]:
    """Failed runs grouped by reason (most frequent first), each with example seeds, a message and
    the command that reproduces the first (``reproduce`` holds ``{seed}``)."""
    groups: dict[str, list[dict[str, Any]]] = {}
    for row in rows:
        if not row["goal_reached"]:
            groups.setdefault(row["reason"] or row["outcome"], []).append(row)
    out = []
    for reason, items in sorted(groups.items(), key=lambda kv: (-len(kv[1]), kv[0])):
        first = items[0]
        out.append(
            {
                "reason": reason,
                "count": len(items),
                "outcomes": sorted({r["outcome"] for r in items}),
                "seeds": [r["seed"] for r in items[:EXAMPLE_SEEDS]],
                "example": first["message"],
                "reproduce": reproduce.format(seed=first["seed"]),
            }
        )
    return out


def summarize(rows: Sequence[dict[str, Any]], reproduce: str) -> dict[str, Any]:
    """The numbers of a sweep's rows (see README "rbt sweep")."""
    ok = [r for r in rows if r["goal_reached"]]
    interval = wilson(len(ok), len(rows))
    return {
        "runs": len(rows),
        "succeeded": len(ok),
        "success_rate": round(len(ok) / len(rows), 6) if rows else None,
        "wilson95": [round(interval[0], 6), round(interval[1], 6)] if interval else None,
        "failures": failures(rows, reproduce),
        "errors": sum(1 for r in rows if r["outcome"] == "error"),
        "sim_time_s": quantiles([r["sim_time_s"] for r in rows]),
        "ticks": quantiles([r["ticks"] for r in rows]),
        "preemptions": quantiles([r["preemptions"] for r in rows]),
        "tree_compute_ms": quantiles([r["tick_time_ms"] for r in rows]),
        "wall_time_s": quantiles([r["wall_time_s"] for r in rows]),
    }
