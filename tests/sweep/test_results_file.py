"""A results file is untrusted input: every way it can be broken or altered is one located refusal
(file, table, seed, column), exit 1, before anything is written to it; a --resume that would mix runs
of other inputs (the bytes of the scenario, an LTM file, a plugin file) is refused naming what
changed; seeds are bounded and streamed."""

from __future__ import annotations

import hashlib
import itertools
import json
import os
import shutil
import sqlite3
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from rbt_cli.cli import app
from rbt_cli.errors import UsageError
from rbt_cli.sweep import executors
from rbt_cli.sweep.job import SweepJob
from rbt_cli.sweep.run import SweepOptions, parse_seeds, run_sweep
from rbt_cli.sweep.store import StoreError, read_results

ROOT = Path(__file__).resolve().parents[2]
CASE1 = str(ROOT / "scenarios" / "case1.json")
runner = CliRunner()
REFUSED = "hint: this file cannot be resumed or read: choose another --out"


def sweep(*args: str) -> Any:
    return runner.invoke(app, ["sweep", *args])


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def made(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real results file of seeds 0:3 (instant), made once; tests change copies of it."""
    out = tmp_path_factory.mktemp("made") / "r.sqlite"
    result = sweep(CASE1, "-m", "instant", "--seeds", "0:3", "--out", str(out))
    assert result.exit_code == 0, result.output
    return out


@pytest.fixture
def results(made: Path, tmp_path: Path) -> Path:
    copy = tmp_path / "r.sqlite"
    shutil.copy(made, copy)
    return copy


def resume(path: Path, *extra: str) -> Any:
    return sweep(CASE1, "-m", "instant", "--seeds", "0:5", "--out", str(path), "--resume", *extra)


TRIGGER = "CREATE TRIGGER t AFTER INSERT ON runs BEGIN UPDATE meta SET value = 'x' WHERE key = 'kind'; END"
RUNS = (
    "seed INTEGER PRIMARY KEY, outcome TEXT NOT NULL, reason TEXT, message TEXT NOT NULL, "
    "goal_reached INTEGER NOT NULL, ticks INTEGER NOT NULL, sim_time_s REAL NOT NULL, "
    "preemptions INTEGER NOT NULL, tick_time_ms REAL NOT NULL, wall_time_s REAL NOT NULL, summary TEXT, "
    "finished_at TEXT NOT NULL"
)
NOT_PART = "is not part of a results file (it holds the tables meta and runs only)"


def redefine(columns: str) -> str:
    """SQL that makes ``runs`` anew with ``columns`` (and its rows)."""
    return (
        f"ALTER TABLE runs RENAME TO old; CREATE TABLE runs ({columns}); INSERT INTO runs SELECT * FROM old; "
        "DROP TABLE old"
    )


@pytest.mark.slow
@pytest.mark.parametrize(
    ("sql", "said"),
    [
        ("DROP TABLE runs", "table runs: is missing: this is not an rbt sweep results file"),
        ("ALTER TABLE runs DROP COLUMN message", "table runs, column message: is missing"),
        ("ALTER TABLE runs ADD COLUMN extra",
         "table runs, column 'extra': is not a column of a results file"),
        ("UPDATE runs SET summary = 'not json' WHERE seed = 2",
         "table runs, seed 2, column summary: is not JSON: invalid JSON: Expecting value"),
        ("UPDATE runs SET summary = '{\"a\": NaN}' WHERE seed = 0",
         "table runs, seed 0, column summary: is not JSON: NaN is not allowed (JSON has no NaN or Infinity)"),
        ("UPDATE runs SET summary = '[1]' WHERE seed = 0",
         "table runs, seed 0, column summary: is not a JSON object"),
        ("UPDATE runs SET ticks = 'abc' WHERE seed = 1",
         "table runs, seed 1, column ticks: holds text ('abc'), not an integer"),
        ("UPDATE runs SET sim_time_s = 'slow' WHERE seed = 1",
         "table runs, seed 1, column sim_time_s: holds text ('slow'), not a number"),
        ("UPDATE runs SET sim_time_s = 1e308 WHERE seed = 1",
         "table runs, seed 1, column sim_time_s: holds 1e+308, not a number from 0 to 1e+12"),
        ("UPDATE runs SET wall_time_s = 9e999 WHERE seed = 1",
         "table runs, seed 1, column wall_time_s: holds inf, not a number from 0 to 1e+12"),
        ("UPDATE runs SET preemptions = -1 WHERE seed = 1",
         "table runs, seed 1, column preemptions: holds -1, not a number from 0 to 1e+12"),
        ("UPDATE runs SET goal_reached = 7 WHERE seed = 1",
         "table runs, seed 1, column goal_reached: holds 7, not 0 or 1"),
        ("UPDATE runs SET seed = -3 WHERE seed = 1",
         "table runs, seed -3: a seed is an integer from 0 to 4294967295"),
        ("UPDATE runs SET seed = 9223372036854775807 WHERE seed = 1",
         "table runs, seed 9223372036854775807: a seed is an integer from 0 to 4294967295"),
        ("UPDATE runs SET message = x'00' WHERE seed = 1",
         "table runs, seed 1, column message: holds blob, not text"),
        ("UPDATE runs SET summary = CAST(x'ff22' AS TEXT) WHERE seed = 1",
         "table runs, seed 1, column summary: is not valid UTF-8"),
        ("UPDATE runs SET outcome = 'weird' WHERE seed = 1",
         "table runs, seed 1, column outcome: 'weird' is none of budget, deadlock, error, failed, goal"),
        ("UPDATE runs SET reason = 'nope' WHERE seed = 1",
         "table runs, seed 1, column reason: 'nope' is not a failure reason"),
        ("UPDATE runs SET message = CAST(zeroblob(11000000) AS TEXT) WHERE seed = 1",
         "table runs, seed 1, column message: holds 11,000,000 bytes, over the 10 MiB of a results text"),
        ("DELETE FROM meta WHERE key = 'inputs'", "table meta, key 'inputs': is missing"),
        ("UPDATE meta SET value = '[1, 2]' WHERE key = 'inputs'",
         "table meta, key 'inputs': is not a JSON list of [what, key, shown, sha256] texts"),
        ("UPDATE meta SET value = x'05' WHERE key = 'kind'",
         "table meta, key 'kind': the value is blob, not text"),
        ("INSERT INTO meta VALUES (NULL, 'x')", "table meta, key NULL: a key is text"),
        ("UPDATE meta SET value = CAST(zeroblob(11000000) AS TEXT) WHERE key = 'inputs'",
         "table meta, key 'inputs': the value is 11,000,000 bytes, over the 10 MiB"),
        (TRIGGER, "trigger 't': a results file holds no trigger (it would run on every write): refused"),
        ("CREATE VIEW v AS SELECT 1", "view 'v': a results file holds no view: refused"),
        ("CREATE UNIQUE INDEX i ON runs (seed, ticks)",
         "index 'i': a results file holds no index of its own (a UNIQUE one would refuse writes)"),
        ("CREATE TABLE extra (a)", f"table 'extra': {NOT_PART}"),
        ("CREATE VIRTUAL TABLE vt USING rtree(id, a, b)",
         f"table 'vt': {NOT_PART}"),
        (redefine(f"{RUNS}, CHECK (seed < 4)"),
         "table runs: is not defined as a results file's (its constraints differ)"),
        (redefine(RUNS.replace("ticks INTEGER", "ticks TEXT")),
         "table runs, column ticks: is declared TEXT, not INTEGER"),
        (redefine(RUNS.replace("message TEXT NOT NULL", "message TEXT")),
         "table runs, column message: allows NULL (a results file's is NOT NULL)"),
    ],
)  # fmt: skip
def test_a_changed_results_file_is_refused_located_and_left_as_it_was(
    results: Path, sql: str, said: str
) -> None:
    with sqlite3.connect(results) as db:
        db.executescript(sql)
    db.close()
    before = digest(results)
    result = resume(results)
    assert result.exit_code == 1, result.output
    lines = result.stderr.splitlines()
    assert (lines[0], lines[-1]) == (f"error: {results}: {said}", REFUSED)
    assert len(lines) == (5 if "rtree" in sql else 2)  # an R*Tree is four tables
    assert digest(results) == before  # nothing written: not a row, not a journal replay
    assert sorted(p.name for p in results.parent.iterdir()) == ["r.sqlite"]


def test_every_problem_of_a_file_is_said_at_once_up_to_twenty(results: Path) -> None:
    with sqlite3.connect(results) as db:
        db.execute("UPDATE runs SET ticks = 'x', sim_time_s = 'y'")
        columns = "outcome, reason, message, goal_reached, ticks, sim_time_s, preemptions, tick_time_ms, " \
                  "wall_time_s, summary, finished_at"  # fmt: skip
        copy = f"INSERT INTO runs SELECT ?, {columns} FROM runs WHERE seed = 0"
        db.executemany(copy, [(s,) for s in range(10, 30)])
    db.close()
    result = resume(results)
    assert result.exit_code == 1
    lines = result.stderr.splitlines()
    assert lines[:3] == [
        f"error: {results}: table runs, seed 0, column sim_time_s: holds text ('y'), not a number",
        f"error: {results}: table runs, seed 0, column ticks: holds text ('x'), not an integer",
        f"error: {results}: table runs, seed 1, column sim_time_s: holds text ('y'), not a number",
    ]
    assert lines[-2:] == [f"error: {results}: ~: and 26 more problems like these", REFUSED]
    assert len(lines) == 22


def test_a_trigger_never_runs_and_no_attached_file_is_written(results: Path, tmp_path: Path) -> None:
    elsewhere = tmp_path / "elsewhere.sqlite"
    with sqlite3.connect(results) as db:
        db.execute(f"ATTACH DATABASE '{elsewhere}' AS other")  # an ATTACH lives in a connection, not a file
        db.execute("CREATE TABLE other.t (a)")
        db.execute(TRIGGER)
    db.close()
    before = digest(elsewhere)
    assert resume(results).exit_code == 1
    assert digest(elsewhere) == before
    with sqlite3.connect(results) as db:
        assert db.execute("SELECT value FROM meta WHERE key = 'kind'").fetchone() == ("instant",)
    db.close()


@pytest.mark.parametrize("kind", ["folder", "fifo", "device", "text", "truncated", "old"])
def test_what_is_not_a_results_file_of_this_rbt_is_refused_unread(
    results: Path, tmp_path: Path, kind: str
) -> None:
    target = tmp_path / "x.sqlite"
    said = {
        "folder": "is a folder, not a results file: choose another --out FILE.sqlite",
        "fifo": "is a FIFO, not a results file: choose another --out FILE.sqlite",
        "device": "is a device, not a results file: choose another --out FILE.sqlite",
        "text": "is not an SQLite file, so not an rbt sweep results file: choose another --out",
        "truncated": "is not a readable SQLite database (database disk image is malformed): "
        "choose another --out",
        "old": "was made by an older rbt (its fingerprint covers the names of the LTMs and plugins, "
        "not their contents): start a new --out file",
    }[kind]
    if kind == "folder":
        target.mkdir()
    elif kind == "fifo":
        os.mkfifo(target)
    elif kind == "device":
        target = Path("/dev/null")
    elif kind == "text":
        target.write_text("seed,outcome\n0,goal\n")
    elif kind == "truncated":
        target.write_bytes(results.read_bytes()[:9000])
    else:
        shutil.copy(results, target)
        with sqlite3.connect(target) as db:
            db.execute("UPDATE meta SET value = '1' WHERE key = 'format_version'")
        db.close()
    result = resume(target)
    assert result.exit_code == 1, result.output
    assert result.stderr.splitlines()[0] == f"error: {target}: {said}"


def test_the_one_reader_gives_the_checked_rows(results: Path) -> None:
    found = read_results(results)
    assert [r["seed"] for r in found.rows] == [0, 1, 2] and found.meta["format_version"] == "2"
    assert set(found.rows[0]) == {"seed", "outcome", "reason", "message", "goal_reached", "ticks",
                                  "sim_time_s", "preemptions", "tick_time_ms", "wall_time_s"}  # fmt: skip
    with sqlite3.connect(results) as db:
        db.execute("UPDATE runs SET ticks = 'x' WHERE seed = 2")
    db.close()
    with pytest.raises(StoreError) as e:
        read_results(results)
    assert [p.render() for p in e.value.problems] == [
        f"{results}: table runs, seed 2, column ticks: holds text ('x'), not an integer"
    ]


def test_plot_reads_the_file_through_the_same_checks(results: Path, tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    with sqlite3.connect(results) as db:
        db.execute("UPDATE runs SET ticks = 'x' WHERE seed = 2")
    db.close()
    result = resume(results, "--plot", str(tmp_path / "p.png"), "--seeds", "0:3")
    assert result.exit_code == 1
    assert (
        result.stderr.splitlines()[0]
        == f"error: {results}: table runs, seed 2, column ticks: holds text ('x'), not an integer"
    )
    assert not (tmp_path / "p.png").exists()


# -- what the fingerprint covers: the bytes of every input ---------------------------------------------


@pytest.fixture
def inputs(tmp_path: Path) -> dict[str, Path]:
    """A scenario, its LTM folder and a plugin, copied where a test may change them."""
    ltm = tmp_path / "ltm"
    shutil.copytree(ROOT / "ltm", ltm)
    scenario = tmp_path / "s.json"
    data = json.loads(Path(CASE1).read_text())
    data["ltm"] = "ltm"
    scenario.write_text(json.dumps(data))
    plugin = tmp_path / "p.py"
    plugin.write_text("def register(registry):\n    pass\n")
    return {"scenario": scenario, "ltm": ltm, "plugin": plugin, "out": tmp_path / "r.sqlite"}


def sweep_of(inputs: dict[str, Path], *extra: str) -> Any:
    return sweep(str(inputs["scenario"]), "-m", "instant", "--seeds", "0:2", "--out", str(inputs["out"]),
                 "--plugin", str(inputs["plugin"]), *extra)  # fmt: skip


def sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()[:12]


def changed(then: str, now: str) -> str:
    return f"changed since the results were started (sha256 {then}… then, {now}… now)"


@pytest.mark.slow
@pytest.mark.parametrize("change", ["ltm", "ltm file added", "sqlite ltm", "plugin", "scenario", "max ticks"])
def test_a_resume_after_an_input_changed_is_refused_naming_what_changed(
    inputs: dict[str, Path], change: str
) -> None:
    extra: tuple[str, ...] = ()
    if change == "sqlite ltm":
        db = inputs["ltm"].parent / "ltm.sqlite"
        assert runner.invoke(app, ["ltm", "import", str(inputs["ltm"]), str(db)]).exit_code == 0
        extra = ("--ltm", str(db))
    assert sweep_of(inputs, *extra).exit_code == 0
    before = digest(inputs["out"])
    rbt = inputs["ltm"] / "rbt.json"
    old = sha(rbt)
    if change in ("ltm", "sqlite ltm"):
        nodes = json.loads(rbt.read_text())
        nodes[0]["description"] = "changed"
        rbt.write_text(json.dumps(nodes))
        if change == "sqlite ltm":
            assert runner.invoke(app, ["ltm", "import", str(inputs["ltm"]), str(db)]).exit_code == 0
        shown = f"{db}/rbt.json" if change == "sqlite ltm" else f"{inputs['ltm']}/rbt.json"
        said = f"the LTM file {shown} {changed(old, sha(rbt))}"
    elif change == "ltm file added":
        (inputs["ltm"] / "more.json").write_text(
            '{"name": "more_root", "type": "sequence", "children": ["A(x)"]}'
        )
        said = f"the LTM file {inputs['ltm']}/more.json is an input now, and was not when the results were "
        said += "started"
    elif change == "plugin":
        old = sha(inputs["plugin"])
        inputs["plugin"].write_text("def register(registry):\n    pass  # changed\n")
        said = f"the plugin file {inputs['plugin']} {changed(old, sha(inputs['plugin']))}"
    elif change == "scenario":
        old = sha(inputs["scenario"])
        inputs["scenario"].write_text(inputs["scenario"].read_text() + "\n")
        said = f"the scenario {inputs['scenario']} {changed(old, sha(inputs['scenario']))}"
    else:
        extra = ("--max-ticks", "50")
        said = "the tick budget (--max-ticks) was none when the results were started, and is 50 now"
    result = sweep_of(inputs, *extra, "--resume", "--seeds", "0:4")
    assert result.exit_code == 1, result.output
    assert result.stderr.splitlines() == [
        f"error: {inputs['out']}: {said}",
        "hint: runs of other inputs would mix: choose another --out, or restore the inputs as they were",
    ]
    assert digest(inputs["out"]) == before


def test_the_same_inputs_by_other_names_resume(
    inputs: dict[str, Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    assert sweep_of(inputs).exit_code == 0
    monkeypatch.chdir(inputs["scenario"].parent)  # the same files, named from their folder
    result = sweep("s.json", "-m", "instant", "--seeds", "0:3", "--out", "r.sqlite", "--plugin", "p.py",
                   "--resume", "-f", "json")  # fmt: skip
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["ran"] == 1


# -- where the file is ------------------------------------------------------------------------------------


def test_a_results_file_in_a_read_only_folder_is_refused_before_any_run(
    made: Path, unprivileged: Any
) -> None:
    folder = unprivileged.folder / "ro"
    folder.mkdir()
    out = folder / "r.sqlite"
    shutil.copy(made, out)
    out.chmod(0o666)
    folder.chmod(0o555)
    before = digest(out)
    job = SweepJob(CASE1, "instant")

    def attempt() -> str:
        try:
            run_sweep(job, range(5), SweepOptions(out, resume=True))
        except StoreError as e:
            return "\n".join(p.render() for p in e.problems)
        return "ran"

    assert unprivileged.call(attempt) == (
        f"{out}: cannot be written: the folder {folder} is not writable "
        "(SQLite writes its journal beside the results file)"
    )
    assert digest(out) == before


# -- seeds: bounded, and taken one by one -----------------------------------------------------------------


def test_seeds_are_bounded_by_what_rbt_run_takes() -> None:
    assert parse_seeds("4294967290:4294967296") == range(4294967290, 4294967296)
    for text in ("0:4294967297", f"0:{2**63 + 5}", "9" * 5000):
        with pytest.raises(UsageError) as e:
            parse_seeds(text)
        assert e.value.problems[0].message.endswith(
            ": a seed is at most 4294967295 (2^32-1, what rbt run --seed takes)"
        )
    result = sweep(CASE1, "-m", "instant", "--seeds", f"0:{2**63 + 5}", "--out", "never.sqlite")
    assert result.exit_code == 2
    assert result.stderr == (
        f"error: --seeds 0:{2**63 + 5}: a seed is at most 4294967295 (2^32-1, what rbt run --seed takes)\n"
    )
    assert not Path("never.sqlite").exists()


def test_a_sweep_of_four_billion_seeds_starts_at_once_and_stops_when_told(tmp_path: Path) -> None:
    seen: list[tuple[int, int]] = []

    def progress(done: int, total: int, ok: int) -> None:
        seen.append((done, total))
        if done == 2:
            raise KeyboardInterrupt  # as Ctrl-C: what finished is kept

    seeds = parse_seeds("0:4294967296")
    doc = run_sweep(SweepJob(CASE1, "instant"), seeds, SweepOptions(tmp_path / "r.sqlite"), progress)
    assert seen == [(0, 2**32), (1, 2**32), (2, 2**32)]
    assert doc["interrupted"] and doc["runs"] == 2 and doc["seeds"]["count"] == 2**32 and not doc["complete"]


@pytest.mark.parametrize("jobs", [1, 2])
def test_the_local_executor_takes_tasks_one_by_one_a_few_ahead(jobs: int) -> None:
    taken: list[int] = []

    def endless() -> Any:
        for i in itertools.count():
            taken.append(i)
            yield i

    results: list[int] = []

    def on_result(task: int, value: int) -> None:
        results.append(value)
        if len(results) == 6:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        executors.run_tasks(abs, endless(), on_result, jobs=jobs)
    assert len(taken) <= 6 + jobs * executors.LOCAL_AHEAD


@pytest.mark.slow
def test_the_dask_executor_keeps_a_bounded_number_of_tasks_submitted(monkeypatch: pytest.MonkeyPatch) -> None:
    distributed = pytest.importorskip("distributed")
    monkeypatch.setattr(executors, "DASK_AHEAD", 4)
    taken: list[int] = []

    def endless() -> Any:
        for i in itertools.count():
            taken.append(i)
            yield i

    results: list[int] = []

    def on_result(task: int, value: int) -> None:
        results.append(value)
        if len(results) == 10:
            raise KeyboardInterrupt

    cluster = distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None,
        scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},  # not 8787: another cluster may hold it
    )  # fmt: skip
    with cluster, pytest.raises(KeyboardInterrupt):
        executors.run_tasks(abs, endless(), on_result, executor="dask", scheduler=cluster.scheduler_address)
    assert 10 <= len(taken) <= 10 + 4


def test_a_results_file_in_a_missing_folder_is_refused_naming_it(tmp_path: Path) -> None:
    out = tmp_path / "nowhere" / "r.sqlite"
    result = sweep(CASE1, "-m", "instant", "--seeds", "2", "--out", str(out))
    assert result.exit_code == 1
    assert result.stderr == f"error: {out}: cannot be written: the folder {out.parent} does not exist\n"
