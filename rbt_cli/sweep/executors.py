"""Where a sweep's runs happen: ``local`` (this machine's processes, concurrent.futures) or ``dask``
(Dask distributed: a LocalCluster, or a running cluster by its scheduler address). Both run any
picklable top-level function over a list of tasks and hand each result to ``on_result`` in the
calling process, as it arrives, in whatever order runs finish.

A worker that dies mid-run loses no run and duplicates none: Dask reschedules its task; the local
executor starts a new pool for the tasks that have no result yet. Results are keyed by the caller
(seed), so a run that did finish twice would be written once.
"""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Literal

from rbt_cli.errors import RunError, UsageError

ExecutorName = Literal["local", "dask"]
OnResult = Callable[[Any, Any], None]
#: How often the local executor starts a new pool after a worker died, before it gives up.
LOCAL_RESTARTS = 3


def _ignore_sigint() -> None:
    """Workers leave Ctrl-C to the parent, which cancels them (no tracebacks from every worker); the
    parent's SIGTERM/SIGHUP handler is not theirs: terminated by the parent, they simply end."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for sig in (signal.SIGTERM, signal.SIGHUP):
        if signal.getsignal(sig) is not signal.SIG_IGN:
            signal.signal(sig, signal.SIG_DFL)


def run_tasks(
    fn: Callable[[Any], Any],
    tasks: Sequence[Any],
    on_result: OnResult,
    *,
    executor: ExecutorName = "local",
    jobs: int = 1,
    scheduler: str | None = None,
    warm: Callable[[], Any] | None = None,
) -> None:
    """``on_result(task, fn(task))`` for every task. ``jobs``: worker processes (local, or the
    LocalCluster's workers); ``scheduler``: a running Dask scheduler (``tcp://HOST:8786``). ``warm``:
    run once in every worker process before its first task (loading what every task needs)."""
    if executor == "dask":
        _dask(fn, tasks, on_result, jobs, scheduler, warm)
    elif jobs <= 1:
        if warm is not None:
            warm()
        for task in tasks:
            on_result(task, fn(task))
    else:
        _local(fn, tasks, on_result, jobs, warm)


def _initialise(warm: Callable[[], Any] | None) -> None:
    _ignore_sigint()
    if warm is not None:
        warm()


def _local(
    fn: Callable[[Any], Any],
    tasks: Sequence[Any],
    on_result: OnResult,
    jobs: int,
    warm: Callable[[], Any] | None,
) -> None:
    pending = list(range(len(tasks)))
    for _ in range(LOCAL_RESTARTS + 1):
        pool = ProcessPoolExecutor(max_workers=jobs, initializer=_initialise, initargs=(warm,))
        futures: dict[Future[Any], int] = {pool.submit(fn, tasks[i]): i for i in pending}
        broken = False
        try:
            for fut in as_completed(futures):
                i = futures[fut]
                try:
                    value = fut.result()
                except BrokenProcessPool:
                    broken = True  # a worker died: the tasks without a result go to a new pool
                    break
                on_result(tasks[i], value)
                pending.remove(i)
        except KeyboardInterrupt:  # Ctrl-C, SIGTERM, SIGHUP: drop the queued runs, end the running ones
            pool.shutdown(wait=False, cancel_futures=True)
            for process in list((getattr(pool, "_processes", None) or {}).values()):
                with contextlib.suppress(OSError, AttributeError):
                    process.terminate()  # no worker outlives the sweep (a cut-short run is no result)
            raise
        pool.shutdown(wait=not broken, cancel_futures=broken)
        if not pending:
            return
    raise RunError(f"worker processes kept dying: {len(pending)} runs could not be carried out")


def require(executor: ExecutorName) -> None:
    """A usage error now, before anything is opened, when ``executor`` cannot run here."""
    if executor == "dask":
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise UsageError(
                "--executor dask needs Dask distributed, which is not installed",
                hint="pip install 'rbt-cli[cluster]'",
            ) from None


def _dask(
    fn: Callable[[Any], Any],
    tasks: Sequence[Any],
    on_result: OnResult,
    jobs: int,
    scheduler: str | None,
    warm: Callable[[], Any] | None,
) -> None:
    require("dask")
    from distributed import Client

    cluster = None
    try:
        if scheduler is None:
            cluster = local_cluster(jobs)
            client = Client(cluster)
        else:
            client = Client(scheduler, timeout=30)
    except OSError as e:
        raise RunError(f"cannot reach the Dask scheduler {scheduler or '(local)'}: {e}") from None
    _submit_all(client, fn, tasks, on_result, warm, cluster)


def local_cluster(workers: int) -> Any:
    """A Dask LocalCluster of ``workers`` single-threaded worker processes, with the workers' statistical
    profiler off: it samples every 10 ms, and on a small machine that costs runs (measured: 0.88x of the
    local executor's throughput with it, 0.93x without)."""
    import dask
    from distributed import LocalCluster

    with dask.config.set({"distributed.worker.profile.enabled": False}):
        return LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
            silence_logs=logging.ERROR,
        )  # fmt: skip


def _submit_all(
    client: Any,
    fn: Callable[[Any], Any],
    tasks: Sequence[Any],
    on_result: OnResult,
    warm: Callable[[], Any] | None,
    cluster: Any,
) -> None:
    from distributed import as_completed as dask_completed

    try:
        if warm is not None:
            client.run(warm)  # every worker there now; one that joins later warms on its first task
        futures = {client.submit(fn, t, pure=False, retries=2): i for i, t in enumerate(tasks)}
        try:
            for fut in dask_completed(futures):
                on_result(tasks[futures[fut]], fut.result())
        except KeyboardInterrupt:
            client.cancel(list(futures))
            raise
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
