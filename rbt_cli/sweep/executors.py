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
import os
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Literal

from rbt_cli.errors import RunError, UsageError

ExecutorName = Literal["local", "dask"]
OnResult = Callable[[Any, Any], None]
#: How often the local executor starts a new pool after a worker died, before it gives up.
LOCAL_RESTARTS = 3


def _ignore_sigint() -> None:
    """Workers leave Ctrl-C to the parent, which ends them (no tracebacks from every worker; a
    terminal's Ctrl-C reaches every process of its group); the parent's SIGTERM/SIGHUP handler is not
    theirs. On Linux a worker also ends with its parent, however the parent ended (SIGKILL too): a
    forked worker holds the parent's open files, the results file's lock among them."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for sig in (signal.SIGTERM, signal.SIGHUP):
        if signal.getsignal(sig) is not signal.SIG_IGN:
            signal.signal(sig, signal.SIG_DFL)
    _end_with_parent()


def _end_with_parent() -> None:
    """Linux's PR_SET_PDEATHSIG: SIGKILL this process when the parent ends (elsewhere: nothing)."""
    import sys

    if not sys.platform.startswith("linux"):
        return
    import ctypes
    import signal

    with contextlib.suppress(OSError, AttributeError):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # 1: PR_SET_PDEATHSIG
        if os.getppid() == 1:  # the parent ended before the call: end now, as it asked
            os._exit(1)


#: how long (s) the local executor waits for its killed workers to be gone before it returns
_REAP_S = 5.0


def _end_workers(pool: ProcessPoolExecutor) -> None:
    """Stop ``pool`` at once: the queued runs dropped, every worker killed (SIGKILL: a worker's run
    loop takes SIGTERM as a request to stop at the next tick and would go on to its queued run; a run
    cut short is no result) and waited for, so that none outlives the sweep or holds its files."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        with contextlib.suppress(OSError, AttributeError, ValueError):
            process.kill()
    for process in processes:
        with contextlib.suppress(OSError, AttributeError, ValueError, AssertionError):
            process.join(_REAP_S)


def run_tasks(
    fn: Callable[[Any], Any],
    tasks: Iterable[Any],
    on_result: OnResult,
    *,
    executor: ExecutorName = "local",
    jobs: int = 1,
    scheduler: str | None = None,
    warm: Callable[[], Any] | None = None,
) -> None:
    """``on_result(task, fn(task))`` for every task. ``jobs``: worker processes (local, or the
    LocalCluster's workers); ``scheduler``: a running Dask scheduler (``tcp://HOST:8786``). ``warm``:
    run once in every worker process before its first task (loading what every task needs).
    ``tasks`` is taken one by one, a few ahead of the workers (never listed: it may be endless)."""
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


#: tasks handed to the local pool per worker ahead of their results: each worker has its next run
#: queued while the parent writes a result, and no more
LOCAL_AHEAD = 2


def _local(
    fn: Callable[[Any], Any],
    tasks: Iterable[Any],
    on_result: OnResult,
    jobs: int,
    warm: Callable[[], Any] | None,
) -> None:
    queue = iter(tasks)
    again: list[Any] = []  # the tasks of a broken pool that have no result
    for _ in range(LOCAL_RESTARTS + 1):
        pool = ProcessPoolExecutor(max_workers=jobs, initializer=_initialise, initargs=(warm,))
        running: dict[Future[Any], Any] = {}
        broken = False
        try:
            while True:
                while len(running) < jobs * LOCAL_AHEAD:
                    task = again.pop(0) if again else next(queue, _END)
                    if task is _END:
                        break
                    try:
                        running[pool.submit(fn, task)] = task
                    except BrokenProcessPool:
                        again.insert(0, task)
                        broken = True
                        break
                if broken or not running:
                    break
                finished, _ = wait(running, return_when=FIRST_COMPLETED)
                for fut in finished:
                    try:
                        value = fut.result()
                    except BrokenProcessPool:
                        broken = True  # a worker died: the tasks without a result go to a new pool
                        continue
                    on_result(running.pop(fut), value)
                if broken:
                    break
        except BaseException:  # Ctrl-C, SIGTERM, SIGHUP, an error writing a result: no worker goes on
            _end_workers(pool)
            raise
        again[:0] = list(running.values())
        pool.shutdown(wait=not broken, cancel_futures=broken)
        if not broken:
            return
    raise RunError(
        f"worker processes kept dying ({LOCAL_RESTARTS + 1} pools): {len(again)} runs under way had no "
        "result, and the rest were not started"
    )


_END = object()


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


#: tasks handed to Dask ahead of their results: enough to keep a cluster of hundreds of workers busy,
#: few enough that a range of billions of seeds is never submitted at once
DASK_AHEAD = 1000
#: how often (s) the Dask executor looks whether a stop signal came while it waits for results
_POLL_S = 0.2


@contextlib.contextmanager
def _deferred_signals() -> Iterator[list[int]]:
    """Ctrl-C, SIGTERM and SIGHUP recorded, not raised, while Dask code runs: raised in the middle of
    its event loop or of a LocalCluster's start, they leave its tasks failing and its loggers printing
    tracebacks (``CommClosedError``); the executor looks at the list between results, stops cleanly,
    and raises :class:`~rbt_cli.errors.Interrupted` itself. An inherited "ignore" stays."""
    import signal
    import threading

    from rbt_cli.errors import note_signal

    came: list[int] = []
    previous: dict[int, Any] = {}

    def record(signum: int, frame: Any) -> None:
        note_signal(signum)
        came.append(signum)  # nothing else here: a lock taken in a signal handler can deadlock

    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            if signal.getsignal(sig) is not signal.SIG_IGN:
                previous[sig] = signal.signal(sig, record)
    try:
        yield came
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)


def _quiet_dask() -> None:
    """Dask's loggers (and asyncio's, whose tasks it leaves failing) silenced for good: after a stop,
    its shutdown has nothing the user needs (what finished is said by the sweep)."""
    for name in ("distributed", "asyncio", "tornado"):
        logging.getLogger(name).disabled = True


def _dask(
    fn: Callable[[Any], Any],
    tasks: Iterable[Any],
    on_result: OnResult,
    jobs: int,
    scheduler: str | None,
    warm: Callable[[], Any] | None,
) -> None:
    from rbt_cli.errors import Interrupted

    with _deferred_signals() as came:
        client = cluster = None
        failed = False
        try:
            require("dask")
            from distributed import Client  # a second or more: a signal then is deferred too

            try:
                cluster = local_cluster(jobs) if scheduler is None else None
                client = Client(cluster) if cluster is not None else Client(scheduler, timeout=30)
            except OSError as e:
                raise RunError(f"cannot reach the Dask scheduler {scheduler or '(local)'}: {e}") from None
            if not came:
                _submit_all(client, fn, tasks, on_result, warm, came)
        except BaseException:
            failed = True
            if not came:  # a failure of Dask's after a stop is the stop's doing: not said
                raise
        finally:
            if came:
                _quiet_dask()
            for closing in (client, cluster):
                try:
                    if closing is not None:
                        closing.close()
                except Exception:
                    if not (came or failed):  # never hides the error that ended it
                        raise
    if came:
        raise Interrupted(came[0])


@contextlib.contextmanager
def _quiet_worker_processes() -> Iterator[None]:
    """The worker processes a LocalCluster starts log only what is CRITICAL. Their loggers are set up
    when ``distributed`` is imported in the new process, before the parent's Dask configuration reaches
    it, so the level goes by the environment they inherit. A worker whose heartbeat meets a scheduler
    already closed by a stop logs an ERROR with a traceback (``CommClosedError``) on rbt's stderr;
    what a run raises reaches rbt through its future, not through these logs."""
    key = "DASK_LOGGING__DISTRIBUTED"
    before = os.environ.get(key)
    os.environ[key] = "critical"
    try:
        yield
    finally:
        if before is None:
            del os.environ[key]
        else:
            os.environ[key] = before


def local_cluster(workers: int) -> Any:
    """A Dask LocalCluster of ``workers`` single-threaded worker processes, with the workers' statistical
    profiler off: it samples every 10 ms, and on a small machine that costs runs (measured: 0.88x of the
    local executor's throughput with it, 0.93x without)."""
    import dask
    from distributed import LocalCluster

    # the scheduler's HTTP server (no dashboard) on a free port of this host only: its default, 8787 on
    # every interface, taken by another cluster, is a UserWarning on rbt's stderr
    with dask.config.set({"distributed.worker.profile.enabled": False}), _quiet_worker_processes():
        return LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
            silence_logs=logging.ERROR, scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
        )  # fmt: skip


def _submit_all(
    client: Any,
    fn: Callable[[Any], Any],
    tasks: Iterable[Any],
    on_result: OnResult,
    warm: Callable[[], Any] | None,
    came: list[int],
) -> None:
    """Keep :data:`DASK_AHEAD` tasks submitted, hand each result on as it arrives; return early (the
    submitted tasks cancelled) when a stop signal came."""
    import collections
    import threading

    if warm is not None:
        client.run(warm)  # every worker there now; one that joins later warms on its first task
    if came:
        return
    queue = iter(tasks)
    running: dict[Any, Any] = {}
    finished: collections.deque[Any] = collections.deque()
    wake = threading.Event()

    def on_done(fut: Any) -> None:  # in Dask's thread
        finished.append(fut)
        wake.set()

    try:
        while not came:
            while len(running) < DASK_AHEAD and (task := next(queue, _END)) is not _END:
                fut = client.submit(fn, task, pure=False, retries=2)
                running[fut] = task
                fut.add_done_callback(on_done)
            if not running:
                return
            wake.wait(_POLL_S)
            wake.clear()
            while finished and not came:
                fut = finished.popleft()
                task = running.pop(fut)
                on_result(task, fut.result())
    finally:
        if came and running:
            with contextlib.suppress(Exception):
                client.cancel(list(running))
