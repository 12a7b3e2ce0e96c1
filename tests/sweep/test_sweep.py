"""rbt sweep: rows are what rbt run --seed gives, failures grouped by reason, nothing lost on Ctrl-C,
--resume finishes without rerunning, another sweep's file is refused, and Dask runs the same rows."""

from __future__ import annotations

import contextlib
import json
import multiprocessing
import os
import shutil
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from rbt_cli.cli import app
from rbt_cli.errors import UsageError
from rbt_cli.sweep.job import SweepJob
from rbt_cli.sweep.run import SweepOptions, parse_seeds, run_sweep
from rbt_cli.sweep.stats import wilson

ROOT = Path(__file__).resolve().parents[2]
CASE2 = str(ROOT / "scenarios" / "case2.json")
SLOW = str(ROOT / "tests" / "plugins" / "slow_plugin.py")
runner = CliRunner()
TIMING = {"tick_time_ms", "tick_ms", "instantiation_ms", "wall_time_s", "physics_time_s", "step_time_s",
          "realtime_factor", "world_time_s"}  # fmt: skip


def rows(path: Path) -> list[dict[str, Any]]:
    with sqlite3.connect(path) as db:
        db.row_factory = sqlite3.Row
        return [dict(r) for r in db.execute("SELECT * FROM runs ORDER BY seed")]


def rows_or_none(path: Path) -> list[dict[str, Any]] | None:
    """The rows, or None while the file is being made."""
    try:
        return rows(path)
    except sqlite3.Error:
        return None


def sweep(*args: str) -> Any:
    return runner.invoke(app, ["sweep", *args])


def test_wilson_interval_and_seed_ranges() -> None:
    assert wilson(8, 8) == pytest.approx((0.6756, 1.0), abs=1e-4)
    assert wilson(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert wilson(5, 10) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    assert wilson(0, 0) is None
    assert parse_seeds("5") == range(5) and parse_seeds("100:200") == range(100, 200)
    for bad in ("x", "3:3", "-1:2", "0"):
        with pytest.raises(UsageError):
            parse_seeds(bad)


@pytest.mark.slow
def test_a_row_is_what_rbt_run_with_that_seed_gives(tmp_path: Path) -> None:
    out = tmp_path / "r.sqlite"
    result = sweep(CASE2, "-m", "instant", "--seeds", "0:4", "--out", str(out), "-f", "json")
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert (doc["runs"], doc["succeeded"], doc["ran"], doc["complete"]) == (4, 4, 4, True)
    assert doc["wilson95"] == pytest.approx([0.5101, 1.0], abs=1e-4)
    for row in rows(out):
        alone = runner.invoke(app, ["run", CASE2, "-m", "instant", "--seed", str(row["seed"]), "-f", "json"])
        want = {k: v for k, v in json.loads(alone.stdout).items() if k not in TIMING}
        got = {k: v for k, v in json.loads(row["summary"]).items() if k not in TIMING}
        assert got == want


def test_failures_are_grouped_by_reason_with_a_command_that_reproduces_them(tmp_path: Path) -> None:
    out = tmp_path / "r.sqlite"
    args = [CASE2, "-m", "instant", "--seeds", "0:3", "--out", str(out), "--plugin", SLOW, "--max-ticks", "3"]
    result = sweep(*args, "-f", "json")
    assert result.exit_code == 0, result.output  # every run was carried out, whatever its outcome
    doc = json.loads(result.stdout)
    assert doc["success_rate"] == 0.0 and doc["wilson95"] == pytest.approx([0.0, 0.5615], abs=1e-4)
    ((f,),) = [doc["failures"]]
    assert (f["reason"], f["count"], f["seeds"], f["outcomes"]) == ("budget", 3, [0, 1, 2], ["budget"])
    assert f["reproduce"] == f"rbt run {CASE2} --seed 0 --mode instant --plugin {SLOW} --max-ticks 3"
    result = sweep(*args, "--resume", "--min-success", "0.5")
    assert result.exit_code == 1, result.output
    assert "budget ×3 (seeds 0, 1, 2): budget exhausted after 3 ticks" in result.stdout


def test_resume_runs_only_the_missing_seeds_and_never_overwrites(tmp_path: Path) -> None:
    out = tmp_path / "r.sqlite"
    assert sweep(CASE2, "-m", "instant", "--seeds", "3", "--out", str(out)).exit_code == 0
    again = sweep(CASE2, "-m", "instant", "--seeds", "6", "--out", str(out))
    assert again.exit_code == 1
    assert again.stderr.strip() == (
        f"error: {out}: already exists: add --resume to finish that sweep, or choose another --out"
    )
    result = sweep(CASE2, "-m", "instant", "--seeds", "6", "--out", str(out), "--resume", "-f", "json")
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert (doc["ran"], doc["resumed"], doc["runs"]) == (3, 3, 6)
    assert [r["seed"] for r in rows(out)] == [0, 1, 2, 3, 4, 5]


def test_a_results_file_of_another_sweep_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "r.sqlite"
    assert sweep(CASE2, "-m", "instant", "--seeds", "2", "--out", str(out)).exit_code == 0
    case1 = str(ROOT / "scenarios" / "case1.json")
    result = sweep(case1, "-m", "instant", "--seeds", "2", "--out", str(out), "--resume")
    assert result.exit_code == 1
    assert result.stderr.strip() == (
        f"error: {out}: holds the results of another sweep ({CASE2}, mode instant): choose another --out"
    )
    (tmp_path / "junk.sqlite").write_text("not a database")
    result = sweep(CASE2, "-m", "instant", "--seeds", "2", "--out", str(tmp_path / "junk.sqlite"), "--resume")
    assert result.exit_code == 1
    assert result.stderr == (
        f"error: {tmp_path / 'junk.sqlite'}: is not an SQLite file, so not an rbt sweep results file: "
        "choose another --out\n"
    )


@pytest.mark.slow
def test_ctrl_c_keeps_every_finished_run_and_resume_finishes_the_sweep(
    tmp_path: Path, default_signals: Any
) -> None:
    out = tmp_path / "r.sqlite"
    args = [CASE2, "-m", "instant", "--seeds", "40", "--out", str(out), "--plugin", SLOW, "--max-ticks", "5"]
    cmd = [sys.executable, "-m", "rbt_cli", "sweep", *args]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=default_signals
    )
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        time.sleep(0.05)
        if out.exists() and out.stat().st_size and len(rows(out)) >= 3:
            break
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    kept = rows(out)
    assert 3 <= len(kept) < 40 and [r["seed"] for r in kept] == list(range(len(kept)))
    assert "--resume finishes it" in err and "Traceback" not in err
    result = sweep(*args, "--resume", "-j", "2", "-f", "json")
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert (doc["resumed"], doc["ran"], doc["runs"]) == (len(kept), 40 - len(kept), 40)
    assert [r["seed"] for r in rows(out)] == list(range(40))  # none lost, none twice


@pytest.mark.slow
@pytest.mark.parametrize(("sig", "code"), [(signal.SIGTERM, 143), (signal.SIGHUP, 129)])
def test_sigterm_and_sighup_stop_a_parallel_sweep_as_ctrl_c_does_and_leave_no_worker(
    tmp_path: Path, default_signals: Any, sig: signal.Signals, code: int
) -> None:
    out = tmp_path / "r.sqlite"
    args = [CASE2, "-m", "instant", "--seeds", "40", "--out", str(out), "--plugin", SLOW, "--max-ticks", "5"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "rbt_cli", "sweep", *args, "--jobs", "2"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=default_signals,
    )  # fmt: skip
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        time.sleep(0.05)
        if out.exists() and out.stat().st_size and len(rows(out)) >= 3:
            break
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    assert "--resume finishes it" in err and "Traceback" not in err
    kept = rows(out)
    assert 3 <= len(kept) < 40
    if shutil.which("pgrep"):
        left = subprocess.run(["pgrep", "-f", str(out)], capture_output=True, text=True).stdout.split()
        assert left == []  # its workers ended with it


@pytest.mark.slow
def test_a_killed_local_worker_loses_no_run(tmp_path: Path) -> None:
    job = SweepJob(CASE2, "instant", (SLOW,), (), 8)
    killed: list[int] = []

    def progress(done: int, total: int, ok: int) -> None:
        if done == 1 and not killed:
            child = multiprocessing.active_children()[0]
            killed.append(child.pid or 0)
            os.kill(child.pid or 0, signal.SIGKILL)

    doc = run_sweep(job, range(12), SweepOptions(tmp_path / "r.sqlite", jobs=2), progress)
    assert killed and doc["runs"] == 12 and doc["complete"]
    assert [r["seed"] for r in rows(tmp_path / "r.sqlite")] == list(range(12))


@pytest.fixture(scope="module")
def cluster() -> Any:
    pytest.importorskip("distributed")
    from rbt_cli.sweep.executors import local_cluster

    with local_cluster(2) as c:  # the cluster rbt starts itself, addressed as a running one
        yield c


@pytest.mark.slow
def test_the_local_clusters_workers_log_only_what_is_critical(cluster: Any) -> None:
    """A worker whose heartbeat meets a scheduler a stop already closed logs an ERROR with a traceback:
    on rbt's stderr after its own "interrupted" line (seen in CI)."""
    import logging

    from distributed import Client

    def levels() -> list[int]:
        return [logging.getLogger(n).getEffectiveLevel() for n in ("distributed", "distributed.worker")]

    with Client(cluster) as client:
        assert list(client.run(levels).values()) == [[logging.CRITICAL] * 2] * 2
    assert "DASK_LOGGING__DISTRIBUTED" not in os.environ  # the parent's environment is left as it was


@pytest.mark.slow
def test_dask_runs_the_same_rows_as_the_local_executor(tmp_path: Path, cluster: Any) -> None:
    local, dask = tmp_path / "local.sqlite", tmp_path / "dask.sqlite"
    assert sweep(CASE2, "-m", "instant", "--seeds", "6", "--out", str(local)).exit_code == 0
    result = sweep(CASE2, "-m", "instant", "--seeds", "6", "--out", str(dask), "-e", "dask",
                   "--scheduler", cluster.scheduler_address)  # fmt: skip
    assert result.exit_code == 0, result.output

    def strip(r: dict[str, Any]) -> dict[str, Any]:
        summary = {k: v for k, v in json.loads(r["summary"]).items() if k not in TIMING}
        return {**{k: v for k, v in r.items() if k not in ("wall_time_s", "tick_time_ms", "finished_at")},
                "summary": summary}  # fmt: skip

    assert [strip(r) for r in rows(dask)] == [strip(r) for r in rows(local)]


@pytest.mark.slow
def test_a_killed_dask_worker_loses_no_run_and_duplicates_none(tmp_path: Path, cluster: Any) -> None:
    job = SweepJob(CASE2, "instant", (SLOW,), (), 8)
    killed: list[int] = []

    def progress(done: int, total: int, ok: int) -> None:
        if done == 2 and not killed:
            nanny = next(iter(cluster.workers.values()))
            pid = nanny.process.process.pid
            killed.append(pid)
            os.kill(pid, signal.SIGKILL)

    options = SweepOptions(tmp_path / "r.sqlite", executor="dask", scheduler=cluster.scheduler_address)
    doc = run_sweep(job, range(16), options, progress)
    assert killed and doc["runs"] == 16 and doc["complete"]
    assert [r["seed"] for r in rows(tmp_path / "r.sqlite")] == list(range(16))


def test_without_dask_the_dask_executor_says_how_to_install_it(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setitem(sys.modules, "distributed", None)  # as if it were not installed
    result = sweep(CASE2, "-m", "instant", "--seeds", "2", "--out", str(tmp_path / "r.sqlite"), "-e", "dask")
    assert result.exit_code == 2, result.output
    assert not (tmp_path / "r.sqlite").exists()  # nothing made: a later sweep may use the name
    assert result.stderr.splitlines() == [
        "error: --executor dask needs Dask distributed, which is not installed",
        "hint: pip install 'rbt-cli[cluster]'",
    ]


def test_a_worker_loads_the_ltm_once_for_all_its_seeds(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    from rbt_cli.ltm import loader
    from rbt_cli.sweep import job as job_module

    job_module._prepared.cache_clear()
    calls: list[object] = []
    real = loader.check_ltms
    monkeypatch.setattr("rbt_cli.scenario.check.check_ltms", lambda paths: calls.append(paths) or real(paths))
    doc = run_sweep(SweepJob(CASE2, "instant"), range(5), SweepOptions(tmp_path / "r.sqlite"))
    assert doc["runs"] == 5 and len(calls) == 1


@pytest.mark.slow
@pytest.mark.parametrize("when", ["while the cluster starts", "while runs are under way"])
def test_sigterm_stops_a_dask_sweep_with_rbts_message_only_and_leaves_no_process(
    tmp_path: Path, default_signals: Any, when: str
) -> None:
    pytest.importorskip("distributed")
    psutil = pytest.importorskip("psutil")
    out = tmp_path / "r.sqlite"
    args = [CASE2, "-m", "instant", "--seeds", "40", "--out", str(out), "--plugin", SLOW, "--max-ticks", "5"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "rbt_cli", "sweep", *args, "-e", "dask", "--jobs", "2"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=default_signals,
    )  # fmt: skip
    seen: set[int] = set()

    def note_children() -> None:
        with contextlib.suppress(psutil.Error):
            seen.update(c.pid for c in psutil.Process(proc.pid).children(recursive=True))

    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:  # the file is made before the cluster; rows come after it
        time.sleep(0.05)
        note_children()
        made = out.exists() and out.stat().st_size and rows_or_none(out) is not None
        if made and (when == "while the cluster starts" or len(rows(out)) >= 2):
            break
    proc.send_signal(signal.SIGTERM)
    while proc.poll() is None and time.monotonic() < deadline:
        note_children()
        time.sleep(0.05)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    kept = len(rows(out))
    assert err == f"interrupted: {kept} of 40 runs are in {out}; --resume finishes it\n"
    gone = time.monotonic() + 10
    while time.monotonic() < gone and any(psutil.pid_exists(p) for p in seen):
        time.sleep(0.1)
    assert [p for p in seen if psutil.pid_exists(p)] == []  # the scheduler's nannies and workers ended too


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture
def cluster_apart(tmp_path: Path) -> Any:
    """A Dask scheduler and a worker started as their own processes, in a folder of their own (as on
    machines that share no file system with rbt's): the scheduler's address."""
    pytest.importorskip("distributed")
    psutil = pytest.importorskip("psutil")
    dask = Path(sys.executable).with_name("dask")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED": "False"}
    quiet = {"cwd": elsewhere, "env": env, "stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    procs = [
        subprocess.Popen([str(dask), "scheduler", "--host", "127.0.0.1", "--port", str(port),
                          "--dashboard-address", "127.0.0.1:0"], **quiet),  # type: ignore[call-overload]
    ]  # fmt: skip
    try:
        time.sleep(0.5)
        procs.append(
            subprocess.Popen([str(dask), "worker", address, "--nworkers", "1", "--nthreads", "1",
                              "--no-dashboard"], **quiet)  # type: ignore[call-overload]
        )  # fmt: skip
        from distributed import Client

        with Client(address, timeout=60) as client:
            client.wait_for_workers(1, timeout=60)
        yield address
    finally:
        children = [c for p in procs for c in psutil.Process(p.pid).children(recursive=True)]
        for p in procs:
            p.terminate()
        for p in procs:
            p.wait(timeout=30)
        for c in children:
            with contextlib.suppress(psutil.Error):
                c.kill()


def test_a_cluster_apart_gets_the_scenario_its_ltm_and_plugins_with_the_work(
    tmp_path: Path, cluster_apart: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """rbt init's task, named by relative paths from its folder: the workers (in another folder) run
    the same rows as this machine's executor (their own copies of the files, not the paths)."""
    task = tmp_path / "my_task"
    assert CliRunner().invoke(app, ["init", str(task)]).exit_code == 0
    monkeypatch.chdir(task)
    args = ["scenario.json", "--plugin", "my_plugin.py", "-m", "instant", "--seeds", "3"]
    assert sweep(*args, "--out", "local.sqlite").exit_code == 0
    result = sweep(*args, "--out", "dask.sqlite", "-e", "dask", "--scheduler", cluster_apart, "-f", "json")
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert (doc["succeeded"], doc["errors"]) == (3, 0), doc

    def strip(r: dict[str, Any]) -> dict[str, Any]:
        summary = {k: v for k, v in json.loads(r["summary"]).items() if k not in TIMING}
        return {**{k: v for k, v in r.items() if k not in ("wall_time_s", "tick_time_ms", "finished_at")},
                "summary": summary}  # fmt: skip

    assert [strip(r) for r in rows(task / "dask.sqlite")] == [strip(r) for r in rows(task / "local.sqlite")]
