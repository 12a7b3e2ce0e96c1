"""What a sweep runs: a scenario, a world kind, plugins and LTMs (:class:`SweepJob`), and the run of
one seed in a worker process, which loads the registry (plugins) and the LTM once and reuses them for
every seed it runs; per seed only the scenario file is checked again (its layout and disturbance draws
depend on the seed), which takes about a millisecond."""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import time
from dataclasses import dataclass, field, replace
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rbt_cli.errors import Interrupted, Problem, RbtError, ScenarioError

if TYPE_CHECKING:
    from rbt_cli.scenario.check import CompiledScenario


@dataclass(frozen=True)
class SweepJob:
    """One scenario for one world kind, with its plugins and LTMs (as ``rbt run`` takes them)."""

    scenario: str
    kind: str = "sim"
    plugins: tuple[str, ...] = ()
    ltm: tuple[str, ...] = ()
    max_ticks: int | None = None
    #: the job's files (scenario, LTMs, plugin files) as a zip archive, sent with every run to workers
    #: that may share no file system with this machine (a Dask cluster of its own): :func:`bundled`
    files: bytes | None = field(default=None, repr=False)


def _sha256(path: str | os.PathLike[str]) -> str:
    h = hashlib.sha256()
    try:
        with open(path, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
    except OSError as e:
        raise ScenarioError(Problem(str(path), message=f"cannot be read: {e.strerror}")) from None
    return h.hexdigest()


def inputs(job: SweepJob) -> list[list[str]]:
    """What makes the results of ``job`` comparable, as ``[what, key, shown, sha256]``: the scenario
    file's bytes, every LTM file's (a folder's JSON files, an SQLite LTM's documents), every plugin
    file's (a package plugin: its every ``.py`` file), and the tick budget (``what`` "setting", the
    value in place of a digest). ``key`` is what stays the same from another folder (a resolved path)."""
    from rbt_cli.ltm.loader import open_source, resolve

    prepared = _prepared(job)
    registry, ltm = prepared.registry, prepared.scenario.ltm
    out = [["scenario", os.path.realpath(job.scenario), job.scenario, _sha256(job.scenario)]]
    for given in ltm:
        for doc in open_source(resolve(given)).documents():
            data = doc.data if doc.data is not None else b""
            key = os.path.join(os.path.realpath(resolve(given)), os.path.basename(doc.name))
            out.append(["LTM file", key, doc.name, hashlib.sha256(data).hexdigest()])
    for where in sorted(set(registry.host.files.values())):
        files = sorted(Path(where).rglob("*.py")) if Path(where).is_dir() else [Path(where)]
        for file in files:
            out.append(["plugin file", str(file), str(file), _sha256(file)])
    budget = "none" if job.max_ticks is None else str(job.max_ticks)
    out.append(["setting", "max_ticks", "the tick budget (--max-ticks)", budget])
    return out


def fingerprint(entries: list[list[str]], kind: str) -> str:
    """One digest of :func:`inputs` and the world kind: equal digests, comparable results (whatever
    names the files were given)."""
    what = [[e[0], e[1], e[3]] for e in entries]
    return hashlib.sha256(json.dumps([kind, what]).encode()).hexdigest()


def bundled(job: SweepJob) -> SweepJob:
    """``job`` with its files in it (:attr:`SweepJob.files`): the scenario, every LTM document (a
    folder's JSON files, an SQLite LTM's documents; the LTM rbt ships stays a name) and every plugin
    given as a file. A plugin given as a module name is imported by each worker from its own
    environment, as an installed plugin is. The worker writes them to a folder of its own
    (:func:`unbundled`), whatever its working folder, and runs them from there."""
    import io
    import zipfile

    from rbt_cli.ltm.loader import SHIPPED, open_source

    ltm = _prepared(job).scenario.ltm
    manifest: dict[str, Any] = {"scenario": os.path.basename(job.scenario), "ltm": [], "plugins": []}
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr(f"scenario/{manifest['scenario']}", _read(job.scenario))
        for i, given in enumerate(ltm):
            if os.fspath(given) == SHIPPED:
                manifest["ltm"].append(SHIPPED)
                continue
            manifest["ltm"].append(f"ltm/{i}")
            for doc in open_source(given).documents():
                archive.writestr(f"ltm/{i}/{os.path.basename(doc.name)}", doc.data or b"")
        for i, plugin in enumerate(job.plugins):
            if not os.path.isfile(plugin):  # a module name: the worker imports it
                manifest["plugins"].append({"module": plugin})
                continue
            name = f"plugins/{i}/{os.path.basename(plugin)}"
            archive.writestr(name, _read(plugin))
            manifest["plugins"].append({"file": name})
        archive.writestr("manifest.json", json.dumps(manifest))
    return replace(job, files=buffer.getvalue())


def _read(path: str) -> bytes:
    try:
        with open(path, "rb") as f:
            return f.read()
    except OSError as e:
        raise ScenarioError(Problem(path, message=f"cannot be read: {e.strerror}")) from None


@cache
def unbundled(job: SweepJob) -> SweepJob:
    """The job a worker runs: ``job`` itself, or, when it carries its files, the same job on a copy of
    them in a folder of this process's own (made once per process, removed when it ends)."""
    if job.files is None:
        return job
    import atexit
    import io
    import shutil
    import tempfile
    import zipfile

    folder = Path(tempfile.mkdtemp(prefix="rbt-sweep-"))
    atexit.register(shutil.rmtree, folder, ignore_errors=True)
    with zipfile.ZipFile(io.BytesIO(job.files)) as archive:
        manifest = json.loads(archive.read("manifest.json"))
        for name in archive.namelist():  # written by bundled(): plain names, no folder climbs out
            target = folder / name
            if ".." in Path(name).parts or not target.resolve().is_relative_to(folder.resolve()):
                raise ScenarioError(
                    Problem(job.scenario, message=f"the sweep's files hold an odd name {name!r}")
                )
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(archive.read(name))
    ltm = tuple(e if e.startswith("rbt:") else str(folder / e) for e in manifest["ltm"])
    plugins = tuple(p["module"] if "module" in p else str(folder / p["file"]) for p in manifest["plugins"])
    return SweepJob(str(folder / "scenario" / manifest["scenario"]), job.kind, plugins, ltm, job.max_ticks)


@cache
def _prepared(job: SweepJob) -> CompiledScenario:
    """``job``'s scenario at its own seed, checked and compiled once per process: its registry
    (plugins), LTM index and LTM paths are every seed's."""
    from rbt_cli.builtin import make_registry
    from rbt_cli.scenario import check_scenario

    registry = make_registry(job.plugins)
    return check_scenario(job.scenario, registry, kind=job.kind, ltm_override=job.ltm).require()


def warm(job: SweepJob) -> None:
    """Load once, in this worker process, what every run of ``job`` needs: the registry (plugins), the
    LTM, and the world's code (pybullet for the simulator: a throwaway world is opened and closed)."""
    from rbt_cli.runtime import open_world

    job = unbundled(job)
    prepared = _prepared(job)
    # a plugin world that cannot open: each run says so in its row, not a dead worker
    with contextlib.suppress(RbtError):
        open_world(prepared.scenario, prepared.registry).close()


def run_seed(job: SweepJob, seed: int) -> dict[str, Any]:
    """Run ``job`` with ``seed`` (exactly ``rbt run SCENARIO --seed SEED``) and return its row. A seed
    whose scenario is invalid (say, a layout that does not fit) gives a row with outcome "error"."""
    from rbt_cli.runtime import RunOptions, run_compiled
    from rbt_cli.scenario import check_scenario

    given, job = job.scenario, unbundled(job)
    prepared = _prepared(job)
    registry, index = prepared.registry, prepared.index
    t0 = time.perf_counter()
    try:
        compiled = check_scenario(
            job.scenario, registry, kind=job.kind, seed=seed, ltm_override=job.ltm, index=index
        ).require()
        # a row names the scenario as the sweep was given it, wherever this worker keeps its copy
        compiled = replace(compiled, scenario=replace(compiled.scenario, path=Path(given)))
        result = run_compiled(compiled, RunOptions(max_ticks=job.max_ticks))
    except RbtError as e:
        message = "; ".join(p.render() for p in e.problems).replace(job.scenario, given)
        return {
            "seed": seed,
            "outcome": "error",
            "reason": "other",
            "message": message,
            "goal_reached": False,
            "ticks": 0,
            "sim_time_s": 0.0,
            "preemptions": 0,
            "tick_time_ms": 0.0,
            "wall_time_s": time.perf_counter() - t0,
            "summary": None,
        }
    if result.outcome.value == "interrupted":  # Ctrl-C stops the sweep; a cut-short run is no result
        raise Interrupted(result.signal)
    if result.signal is not None:  # it came in the run's last tick: the run is whole, the stop still owed
        raise Interrupted(result.signal)
    summary = result.summary()
    return {
        "seed": seed,
        "outcome": result.outcome.value,
        "reason": result.reason.value if result.reason else None,
        "message": result.message,
        "goal_reached": result.goal_reached,
        "ticks": result.ticks,
        "sim_time_s": round(result.sim_time_s, 6),
        "preemptions": result.preemptions,
        "tick_time_ms": round(result.tick_time_ms, 6),
        "wall_time_s": round(time.perf_counter() - t0, 6),
        "summary": summary,
    }
