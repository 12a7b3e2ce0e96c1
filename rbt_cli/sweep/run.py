"""A whole sweep: open the results file, run the seeds it does not hold yet, write each run as it
finishes, and summarise every seed of the range from the file."""

from __future__ import annotations

import functools
import shlex
import signal
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rbt_cli.errors import UsageError
from rbt_cli.sweep import stats
from rbt_cli.sweep.executors import ExecutorName, require, run_tasks
from rbt_cli.sweep.job import SweepJob, run_seed, warm
from rbt_cli.sweep.store import ResultsStore

FORMAT_VERSION = 1
#: progress(done, total, succeeded): after every finished run
Progress = Callable[[int, int, int], None]


def parse_seeds(text: str) -> range:
    """``"A:B"`` (half-open, as Python ranges) or ``"N"`` (``0:N``)."""
    start, sep, stop = text.partition(":")
    try:
        seeds = range(int(start), int(stop)) if sep else range(int(text))
    except ValueError:
        raise UsageError(f"--seeds takes N or A:B (half-open, e.g. 0:100), got '{text}'") from None
    if not seeds or seeds.start < 0:
        raise UsageError(f"--seeds {text} holds no seed: give N >= 1, or A:B with 0 <= A < B")
    return seeds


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
    meta = {
        "scenario": job.scenario,
        "kind": job.kind,
        "fingerprint": job.fingerprint(),
        "rbt_version": __version__,
    }
    store = ResultsStore(options.out, meta, resume=options.resume)
    try:
        done = store.done() & set(seeds)
        todo = [s for s in seeds if s not in done]
        finished, succeeded = len(done), sum(1 for r in store.rows(done) if r["goal_reached"])
        if progress is not None:
            progress(finished, len(seeds), succeeded)

        def on_result(task: tuple[SweepJob, int], row: dict[str, Any]) -> None:
            nonlocal finished, succeeded
            store.add(row)
            finished += 1
            succeeded += bool(row["goal_reached"])
            if progress is not None:
                progress(finished, len(seeds), succeeded)

        signum: int | None = None  # what stopped it: Ctrl-C, or SIGTERM/SIGHUP (the CLI's handler, or
        try:  # a run's own, whose interrupted result the job turns into errors.Interrupted)
            run_tasks(
                _task,
                [(job, s) for s in todo],
                on_result,
                executor=options.executor,
                jobs=options.jobs,
                scheduler=options.scheduler,
                warm=functools.partial(warm, job) if todo else None,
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
        "seeds": {"start": seeds.start, "stop": seeds.stop, "count": len(seeds)},
        "results": str(options.out),
        "executor": options.executor,
        "jobs": options.jobs,
        "ran": ran,
        "resumed": resumed,
        "complete": len(rows) == len(seeds),
        **stats.summarize(rows, reproduce_command(job)),
    }
