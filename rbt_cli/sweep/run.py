"""A whole sweep: open the results file, run the seeds it does not hold yet, write each run as it
finishes, and summarise every seed of the range from the file."""

from __future__ import annotations

import functools
import json
import shlex
import signal
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rbt_cli.errors import UsageError
from rbt_cli.sweep import stats
from rbt_cli.sweep.executors import ExecutorName, require, run_tasks
from rbt_cli.sweep.job import SweepJob, bundled, fingerprint, inputs, run_seed, warm
from rbt_cli.sweep.store import MAX_SEED, ResultsStore

FORMAT_VERSION = 1
#: progress(done, total, succeeded): after every finished run
Progress = Callable[[int, int, int], None]


_BOUND = f"a seed is at most {MAX_SEED} (2^32-1, what rbt run --seed takes)"


def parse_seeds(text: str) -> range:
    """``"A:B"`` (half-open, as Python ranges) or ``"N"`` (``0:N``), seeds 0 to :data:`MAX_SEED`. A
    range, never a list: a sweep takes its seeds one by one."""
    start, sep, stop = text.partition(":")
    if len(text) > 40:  # no int() of a 5000-digit number (Python refuses it, after the work)
        raise UsageError(f"--seeds {text[:30]}…: {_BOUND}")
    try:
        seeds = range(int(start), int(stop)) if sep else range(int(text))
    except ValueError:
        raise UsageError(f"--seeds takes N or A:B (half-open, e.g. 0:100), got '{text}'") from None
    if seeds.start >= seeds.stop or seeds.start < 0:
        raise UsageError(f"--seeds {text} holds no seed: give N >= 1, or A:B with 0 <= A < B")
    if seeds.stop - 1 > MAX_SEED:
        raise UsageError(f"--seeds {text}: {_BOUND}")
    return seeds


def count(seeds: range) -> int:
    """How many seeds ``seeds`` holds (``len()`` fails beyond 2^63)."""
    return max(0, seeds.stop - seeds.start)


def _task(arg: tuple[SweepJob, int]) -> dict[str, Any]:
    """The worker side of one run (a top-level function, so every executor can ship it)."""
    job, seed = arg
    return run_seed(job, seed)


@dataclass(frozen=True)
class SweepOptions:
    out: Path
    resume: bool = False
    executor: ExecutorName = "local"
    jobs: int = 1
    scheduler: str | None = None


def reproduce_command(job: SweepJob) -> str:
    """``rbt run ...`` for one seed (``{seed}`` left to fill): what reproduces a row."""
    parts = ["rbt", "run", job.scenario, "--seed", "{seed}", "--mode", job.kind]
    parts += [w for p in job.plugins for w in ("--plugin", p)]
    parts += [w for p in job.ltm for w in ("--ltm", p)]
    if job.max_ticks is not None:
        parts += ["--max-ticks", str(job.max_ticks)]
    return " ".join(p if p == "{seed}" else shlex.quote(p) for p in parts)


def run_sweep(
    job: SweepJob, seeds: range, options: SweepOptions, progress: Progress | None = None
) -> dict[str, Any]:
    """Run every seed of ``seeds`` not yet in ``options.out``; return the summary of all of them.

    A Ctrl-C stops it: the runs that finished are in the file (``--resume`` finishes the rest)."""
    from rbt_cli import __version__

    require(options.executor)  # before the results file is made
    entries = inputs(job)
    meta = {
        "scenario": job.scenario,
        "kind": job.kind,
        "fingerprint": fingerprint(entries, job.kind),
        "inputs": json.dumps(entries),
        "rbt_version": __version__,
    }
    store = ResultsStore(options.out, meta, resume=options.resume)
    try:
        held = store.rows(seeds)
        done = {r["seed"] for r in held}
        # a cluster of its own may share no file system with this machine: the files go with the work
        work = bundled(job) if options.scheduler is not None else job
        todo = ((work, s) for s in seeds if s not in done)  # one by one: a range of 4e9 seeds is no list
        total = count(seeds)
        finished, succeeded = len(done), sum(1 for r in held if r["goal_reached"])
        if progress is not None:
            progress(finished, total, succeeded)

        def on_result(task: tuple[SweepJob, int], row: dict[str, Any]) -> None:
            nonlocal finished, succeeded
            store.add(row)
            finished += 1
            succeeded += bool(row["goal_reached"])
            if progress is not None:
                progress(finished, total, succeeded)

        signum: int | None = None  # what stopped it: Ctrl-C, or SIGTERM/SIGHUP (the CLI's handler, or
        try:  # a run's own, whose interrupted result the job turns into errors.Interrupted)
            run_tasks(
                _task,
                todo,
                on_result,
                executor=options.executor,
                jobs=options.jobs,
                scheduler=options.scheduler,
                warm=functools.partial(warm, work) if finished < total else None,
            )
        except KeyboardInterrupt as e:  # what finished is in the file; say what is there
            signum = getattr(e, "signum", None) or signal.SIGINT
        out = report(job, seeds, store, options, ran=finished - len(done), resumed=len(done))
        out["interrupted"] = signum is not None
        out["signal"] = signum
        return out
    finally:
        store.close()


def report(
    job: SweepJob, seeds: range, store: ResultsStore, options: SweepOptions, *, ran: int, resumed: int
) -> dict[str, Any]:
    rows = store.rows(seeds)
    return {
        "format_version": FORMAT_VERSION,
        "scenario": job.scenario,
        "mode": job.kind,
        "seeds": {"start": seeds.start, "stop": seeds.stop, "count": count(seeds)},
        "results": str(options.out),
        "executor": options.executor,
        "jobs": options.jobs,
        "ran": ran,
        "resumed": resumed,
        "complete": len(rows) == count(seeds),
        **stats.summarize(rows, reproduce_command(job)),
    }
