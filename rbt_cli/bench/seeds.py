"""Success-rate sweeps over seeds, spread over worker processes (untimed)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rbt_cli.bench.options import BenchOptions, Progress
from rbt_cli.bench.results import Row, Stats
from rbt_cli.bench.scenes import PHYSICS, bench_index, scenario
from rbt_cli.builtin import builtin_registry
from rbt_cli.runtime import RunOptions, run_scenario
from rbt_cli.sweep.executors import run_tasks


def seed_run(task: dict[str, Any]) -> dict[str, Any]:
    """Run one configuration on one random layout; plain data in and out (a worker-process entry point).

    ``task``: ``{"method", "case", "boxes", "mode", "seed", "ltm"}``. Returns ``{..., "outcome",
    "goal_reached", "sim_time_s", "ticks", "message"}``; never the timing (timed runs are sequential).
    """
    n, case, method, mode = int(task["boxes"]), task["case"], task["method"], task["mode"]
    index, _ = bench_index(Path(task["ltm"]), n, [case] if method == "BT" else [])
    sc = scenario(method, case, n, mode=mode, seed=int(task["seed"]))
    result = run_scenario(sc, index, builtin_registry(), RunOptions())
    return {
        **task,
        "outcome": result.outcome.value,
        "goal_reached": result.goal_reached,
        "sim_time_s": round(result.sim_time_s, 3),
        "ticks": result.ticks,
        "message": result.message,
    }


def sweep_seeds(options: BenchOptions, rows: list[Row], progress: Progress | None) -> None:
    targets = [r for r in rows if not r.skipped]
    tasks = [
        {
            "method": r.method,
            "case": r.case,
            "boxes": r.boxes,
            "mode": r.mode,
            "seed": s,
            "ltm": str(options.ltm),
        }
        for r in targets
        for s in range(options.seeds)
    ]
    results: list[dict[str, Any]] = []

    def on_result(task: dict[str, Any], row: dict[str, Any]) -> None:
        results.append(row)
        if progress:
            progress(f"seed {row['seed']}: {row['method']} case {row['case']}", len(results), len(tasks))

    # the same executor as rbt sweep: Ctrl-C drops the queued runs, a dead worker loses no run
    run_tasks(seed_run, tasks, on_result, jobs=options.jobs)
    for r in targets:
        mine = sorted(
            (x for x in results if (x["method"], x["case"], x["boxes"]) == (r.method, r.case, r.boxes)),
            key=lambda x: x["seed"],
        )
        ok = [x for x in mine if x["goal_reached"]]
        r.seeds = {
            "count": len(mine),
            "jobs": options.jobs,
            "success_rate": round(len(ok) / len(mine), 4) if mine else None,
            "sim_time_s": Stats.of([x["sim_time_s"] for x in ok]).as_dict(3)
            if ok and r.mode in PHYSICS
            else None,
            "ticks": Stats.of([float(x["ticks"]) for x in ok]).as_dict(1) if ok else None,
            "failures": [
                {"seed": x["seed"], "outcome": x["outcome"], "message": x["message"]}
                for x in mine
                if not x["goal_reached"]
            ],
        }
