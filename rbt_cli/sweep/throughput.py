"""How fast sweeps go on this machine: ``python -m rbt_cli.sweep.throughput [--seeds N] [--scaling M]``
(``make bench`` writes ``bench/sweep.json``).

Measured for scenarios/case2.json in the simulator: runs per second with the local executor and with
a Dask LocalCluster (both 2 workers; the cluster's start-up and its first sweep reported apart); a
sweep's wall time per run (elapsed x workers / runs) against the same seeds run alone, one after
another, in this process; and an M-seed sweep with 1 and with 2 workers (efficiency = T1 / (2 T2)).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from rbt_cli import provenance
from rbt_cli.data import shipped
from rbt_cli.sweep.executors import ExecutorName, local_cluster
from rbt_cli.sweep.job import SweepJob, run_seed
from rbt_cli.sweep.run import SweepOptions, run_sweep

#: the version of the JSON document this benchmark prints (bench/sweep.json)
FORMAT_VERSION = 1


def _timed_sweep(
    job: SweepJob, seeds: range, executor: ExecutorName, jobs: int, folder: Path, scheduler: str | None = None
) -> float:
    out = folder / f"{executor}-{jobs}-{seeds.start}-{seeds.stop}.sqlite"
    t0 = time.perf_counter()
    doc = run_sweep(job, seeds, SweepOptions(out, executor=executor, jobs=jobs, scheduler=scheduler))
    elapsed = time.perf_counter() - t0
    if not doc["complete"]:
        raise RuntimeError(f"the {executor} sweep did not finish")
    return elapsed


def _cpu_local() -> tuple[float, float]:
    """CPU seconds of this process (every thread) and of its ended children (a local sweep's pool)."""
    t = os.times()
    return time.process_time(), t.children_user + t.children_system


def _cpu_dask() -> tuple[float, float]:
    """CPU seconds of this process (every thread: the LocalCluster's scheduler, its nannies and the
    client live here) and of the processes under it (the workers)."""
    import psutil

    workers = 0.0
    for child in psutil.Process().children(recursive=True):
        with contextlib.suppress(psutil.Error):
            t = child.cpu_times()
            workers += t.user + t.system
    return time.process_time(), workers


def measure(seeds: int = 40, scaling: int = 200) -> dict[str, Any]:
    job = SweepJob(str(shipped("scenarios") / "case2.json"), "sim")
    out: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        out["load_average_before"] = round(os.getloadavg()[0], 2)
        alone = []
        cpu0 = time.process_time()
        for s in range(seeds):  # the same runs, one after another, in this process
            t0 = time.perf_counter()
            run_seed(job, s)
            alone.append(time.perf_counter() - t0)
        alone_cpu = (time.process_time() - cpu0) / seeds
        before = _cpu_local()
        local = _timed_sweep(job, range(seeds), "local", 2, folder)
        after = _cpu_local()
        t0 = time.perf_counter()
        with local_cluster(2) as cluster:
            out["dask_cluster_start_s"] = round(time.perf_counter() - t0, 3)
            address = cluster.scheduler_address
            dask_cold = _timed_sweep(
                job, range(1000, 1000 + seeds), "dask", 2, folder, address
            )  # workers warm up
            cpu_before = _cpu_dask()
            dask = _timed_sweep(job, range(seeds), "dask", 2, folder, address)
            cpu_after = _cpu_dask()
        out["runs"] = seeds
        # Where the time goes (CPU seconds, this process's threads and its process tree): what a run
        # costs alone and in each sweep, and what the executor itself costs beside the runs
        out["cpu"] = {
            "alone_s_per_run": round(alone_cpu, 4),
            "local": {
                "workers_s_per_run": round((after[1] - before[1]) / seeds, 4),
                "parent_s": round(after[0] - before[0], 3),
                "elapsed_s": round(local, 3),
            },
            "dask": {
                "workers_s_per_run": round((cpu_after[1] - cpu_before[1]) / seeds, 4),
                "scheduler_nannies_and_client_s": round(cpu_after[0] - cpu_before[0], 3),
                "elapsed_s": round(dask, 3),
            },
        }
        out["load_average_after"] = round(os.getloadavg()[0], 2)
        out["alone_s_per_run"] = round(statistics.mean(alone), 4)
        out["local_runs_per_s"] = round(seeds / local, 3)
        out["dask_runs_per_s"] = round(seeds / dask, 3)
        out["dask_first_sweep_runs_per_s"] = round(seeds / dask_cold, 3)
        out["dask_over_local"] = round(local / dask, 3)
        out["local_wall_per_run_over_alone"] = round(local * 2 / seeds / statistics.mean(alone), 3)
        out["dask_wall_per_run_over_alone"] = round(dask * 2 / seeds / statistics.mean(alone), 3)
        t1 = _timed_sweep(job, range(2000, 2000 + scaling), "local", 1, folder)
        t2 = _timed_sweep(job, range(3000, 3000 + scaling), "local", 2, folder)
        out["scaling"] = {
            "seeds": scaling,
            "one_worker_s": round(t1, 2),
            "two_workers_s": round(t2, 2),
            "efficiency": round(t1 / (2 * t2), 3),
        }
    return {**provenance.header(FORMAT_VERSION), **out}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=40, help="runs per executor (default 40)")
    ap.add_argument(
        "--scaling", type=int, default=200, help="seeds of the 1- vs 2-worker sweep (default 200)"
    )
    args = ap.parse_args(argv)
    print(json.dumps(measure(args.seeds, args.scaling), indent=2))


if __name__ == "__main__":
    main()
