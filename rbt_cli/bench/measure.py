"""Timed runs: every configuration repeated with a fresh tree and world, interleaved, after a warm-up."""

from __future__ import annotations

import gc
import signal
import statistics
import time
from dataclasses import dataclass, field

from rbt_cli.bench.options import DEFAULT_REPEAT, MIN_REPEAT, TIME_BUDGET_S, BenchOptions, Progress
from rbt_cli.bench.results import BenchReport, Row, Stats, machine_info
from rbt_cli.bench.scenes import CASE1_MAX_BOXES, PHYSICS, bench_index, scenario
from rbt_cli.bench.seeds import sweep_seeds
from rbt_cli.builtin import builtin_registry
from rbt_cli.errors import RbtError, RunError
from rbt_cli.events import Outcome
from rbt_cli.ltm.model import LtmIndex
from rbt_cli.runtime import RunOptions, RunResult, run_scenario
from rbt_cli.scenario.model import Scenario
from rbt_cli.tree.registry import Registry


@dataclass
class _Config:
    row: Row
    scenario: Scenario
    index: LtmIndex
    repeat: int
    runs: list[RunResult] = field(default_factory=list)


class BenchInterrupted(RbtError):
    """A timed run was stopped by Ctrl-C, SIGTERM or SIGHUP: the whole bench stops (exit 128 + the
    signal); a cut-short run would make its row a lie."""

    def __init__(self, signum: int) -> None:
        super().__init__(f"interrupted by {signal.Signals(signum).name}: the bench stopped, no table")
        self.exit_code = 128 + signum


def _one_run(cfg: _Config, mode: str, registry: Registry) -> RunResult:
    result = run_scenario(cfg.scenario, cfg.index, registry, RunOptions())
    if result.outcome is Outcome.INTERRUPTED or result.signal is not None:  # also one in its last tick
        raise BenchInterrupted(result.signal or signal.SIGINT)
    if mode == "instant" and not result.goal_reached:
        r = cfg.row
        raise RunError(
            f"{r.method} case {r.case} with {r.boxes} boxes did not reach its goal: {result.message}"
        )
    return result


def _finish(cfg: _Config) -> None:
    row, runs = cfg.row, cfg.runs
    row.repeat = len(runs)
    row.nodes_min = min(r.nodes_min for r in runs)
    row.nodes_max = max(r.nodes_max for r in runs)
    row.ticks = round(statistics.median(r.ticks for r in runs))
    row.time_ms = Stats.of([r.tick_time_ms for r in runs])
    row.tick_us = Stats.of([sum(r.tick_ns) / r.ticks / 1e3 for r in runs])
    row.instantiation_ms = statistics.median(r.instantiation_ns / 1e6 for r in runs)
    if row.mode in PHYSICS:
        row.success_rate = sum(r.goal_reached for r in runs) / len(runs)
        row.outcomes = dict(
            sorted(
                {o: sum(r.outcome.value == o for r in runs) for o in {r.outcome.value for r in runs}}.items()
            )
        )
        row.sim_time_s = round(statistics.median(r.sim_time_s for r in runs), 3)
    cfg.runs = []  # the records of a 1,000-box run are large; keep only the numbers


def run_bench(options: BenchOptions, progress: Progress | None = None) -> BenchReport:
    """Measure every requested (method, case, boxes) configuration; see the module docstring."""
    options.check()
    registry = builtin_registry()  # Table I measures the built-in leaves, whatever plugins are installed
    rows: list[Row] = []
    done, total = 0, 0

    def report(label: str) -> None:
        if progress is not None:
            progress(label, done, total)

    for n in options.boxes:
        group: list[_Config] = []
        wanted_cases = options.cases if n <= CASE1_MAX_BOXES else tuple(c for c in options.cases if c != 1)
        bt_cases = wanted_cases if "BT" in options.methods else ()
        index, bt_skips = bench_index(options.ltm, n, bt_cases)
        for case in options.cases:
            for method in options.methods:
                row = Row(method, case, n, options.mode)
                rows.append(row)
                if case == 1 and n > CASE1_MAX_BOXES:
                    row.skipped = (
                        f"case 1 is swept up to {CASE1_MAX_BOXES} objects: its chained preconditions "
                        f"would hold {n * (n - 1) // 2:,} condition leaves"
                    )
                    continue
                if method == "BT" and case in bt_skips:
                    row.skipped = bt_skips[case]
                    continue
                sc = scenario(method, case, n, mode=options.mode)
                group.append(_Config(row, sc, index, options.repeat or DEFAULT_REPEAT[options.mode]))
        total += len(group) * (1 + (options.repeat or DEFAULT_REPEAT[options.mode]))
        for cfg in group:  # warm-up: untimed (first-use costs stay out), and it tells how long a run takes
            gc.collect()
            t0 = time.perf_counter()
            _one_run(cfg, options.mode, registry)
            wall = time.perf_counter() - t0
            if options.repeat is None:
                capped = max(MIN_REPEAT, min(cfg.repeat, int(TIME_BUDGET_S / max(wall, 1e-9))))
                total -= cfg.repeat - capped
                cfg.repeat = capped
            done += 1
            report(f"warm-up {_label(cfg.row)}")
        for k in range(max((c.repeat for c in group), default=0)):
            for cfg in group:
                if k < cfg.repeat:
                    gc.collect()  # garbage left by the previous run must not be collected inside these ticks
                    cfg.runs.append(_one_run(cfg, options.mode, registry))
                    done += 1
                    report(_label(cfg.row))
        for cfg in group:
            _finish(cfg)
    if options.seeds:
        sweep_seeds(options, rows, progress)
    return BenchReport(machine_info(), rows)


def _label(row: Row) -> str:
    return f"{row.method} case {row.case}, {row.boxes} boxes"
