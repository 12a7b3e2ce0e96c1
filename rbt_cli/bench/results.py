"""What the bench measured: statistics, one row per configuration, the report with the paper's Table I
beside ours, and the machine it ran on."""

from __future__ import annotations

import statistics
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from rbt_cli import provenance
from rbt_cli.bench.scenes import PAPER_BOXES, PHYSICS, Method
from rbt_cli.tree.baselines import Case

#: The version of the ``rbt bench --format json`` document; bump it when its shape changes.
FORMAT_VERSION = 1

#: Table I of the paper: (method, case) -> (# nodes as printed, min, max, execution time in ms).
PAPER: dict[tuple[Method, Case], tuple[str, int, int, float]] = {
    ("RBT", 1): ("19–22", 19, 22, 507.04),
    ("BT", 1): ("27", 27, 27, 503.24),
    ("RBT", 2): ("19", 19, 19, 505.17),
    ("BT", 2): ("151", 151, 151, 819.78),
}


# -- results -----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Stats:
    median: float
    p25: float
    p75: float

    @classmethod
    def of(cls, values: Sequence[float]) -> Stats:
        """Median and quartiles (inclusive method: with two values, p25 and p75 are those values)."""
        if len(values) == 1:
            return cls(values[0], values[0], values[0])
        q1, q2, q3 = statistics.quantiles(values, n=4, method="inclusive")
        return cls(q2, q1, q3)

    def as_dict(self, digits: int = 4) -> dict[str, float]:
        return {
            "median": round(self.median, digits),
            "p25": round(self.p25, digits),
            "p75": round(self.p75, digits),
        }


@dataclass
class Row:
    """One measured (or skipped) configuration. :meth:`as_dict` is the JSON result entry."""

    method: Method
    case: Case
    boxes: int
    mode: str
    nodes_min: int | None = None
    nodes_max: int | None = None
    ticks: int | None = None
    time_ms: Stats | None = None
    tick_us: Stats | None = None
    repeat: int = 0
    instantiation_ms: float | None = None
    success_rate: float | None = None
    outcomes: dict[str, int] = field(default_factory=dict)
    sim_time_s: float | None = None
    seeds: dict[str, Any] | None = None
    skipped: str | None = None

    @property
    def paper(self) -> dict[str, Any] | None:
        if self.boxes != PAPER_BOXES:
            return None
        text, lo, hi, ms = PAPER[(self.method, self.case)]
        return {"nodes": text, "nodes_min": lo, "nodes_max": hi, "time_ms": ms}

    def as_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "method": self.method,
            "case": self.case,
            "boxes": self.boxes,
            "mode": self.mode,
            "nodes_min": self.nodes_min,
            "nodes_max": self.nodes_max,
            "ticks": self.ticks,
            "time_ms": self.time_ms.as_dict() if self.time_ms else {"median": None, "p25": None, "p75": None},
            "repeat": self.repeat,
            "paper": self.paper,
            "tick_us": self.tick_us.as_dict(3) if self.tick_us else None,
        }
        if self.instantiation_ms is not None:
            out["instantiation_ms"] = round(self.instantiation_ms, 4)
        if self.mode in PHYSICS and not self.skipped:
            out["success_rate"] = self.success_rate
            out["outcomes"] = self.outcomes
            out["sim_time_s"] = self.sim_time_s
        if self.seeds is not None:
            out["seeds"] = self.seeds
        if self.skipped:
            out["skipped"] = self.skipped
        return out


@dataclass
class BenchReport:
    machine: dict[str, Any]
    rows: list[Row]

    def as_dict(self) -> dict[str, Any]:
        """``{"format_version": 1, "date", "commit", "dirty", "machine": {...}, "results": [...]}``: the
        ``--format json`` document (:func:`rbt_cli.provenance.header`).
        An RBT result with a measured BT beside it also carries ``vs_bt``: the RBT/BT time and per-tick
        ratios."""
        ratios = {(x["case"], x["boxes"]): x for x in self.ratios()}
        results = []
        for r in self.rows:
            d = r.as_dict()
            x = ratios.get((r.case, r.boxes)) if r.method == "RBT" else None
            if x is not None:
                d["vs_bt"] = {k: x[k] for k in ("time_ratio", "tick_ratio", "paper_time_ratio")}
            results.append(d)
        return {**provenance.header(FORMAT_VERSION), "machine": self.machine, "results": results}

    def find(self, method: Method, case: Case, boxes: int) -> Row | None:
        return next((r for r in self.rows if (r.method, r.case, r.boxes) == (method, case, boxes)), None)

    def ratios(self) -> list[dict[str, Any]]:
        """RBT/BT execution-time and per-tick ratios for every (case, boxes) where both were measured."""
        out = []
        for r in self.rows:
            if r.method != "RBT" or r.time_ms is None:
                continue
            bt = self.find("BT", r.case, r.boxes)
            if bt is None or bt.time_ms is None or r.tick_us is None or bt.tick_us is None:
                continue
            paper = None
            if r.boxes == PAPER_BOXES:
                paper = round(PAPER[("RBT", r.case)][3] / PAPER[("BT", r.case)][3], 3)
            out.append(
                {
                    "case": r.case,
                    "boxes": r.boxes,
                    "mode": r.mode,
                    "time_ratio": round(r.time_ms.median / bt.time_ms.median, 3),
                    "tick_ratio": round(r.tick_us.median / bt.tick_us.median, 3),
                    "paper_time_ratio": paper,
                }
            )
        return out


def machine_info() -> dict[str, Any]:
    """What the numbers were measured on, and how they were timed."""
    return {
        **provenance.machine_info(),
        "timer": "time.perf_counter_ns around each tree tick (sensing and physics excluded)",
    }
