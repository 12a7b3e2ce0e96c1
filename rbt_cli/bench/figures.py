"""The README's measured figures beyond Table I, each from one command (``make figures`` runs them;
``make bench`` the two of the engines, ``engines`` and ``breakdown``):
``python -m rbt_cli.bench.figures tasks|placement|capacity|rates|validate|report|realtime|video|engines|
breakdown`` prints one JSON document with the header of :func:`rbt_cli.provenance.header`.

- ``tasks``: the four tasks beyond the paper (stack, bins, push, clear-table) swept over seeds 0-19 in
  the simulator (the local executor, 2 workers): successes with the Wilson interval, median sim time,
  wall time and real-time factor, and the failures.
- ``placement``: how far from its target each box of case 2 comes to rest in the simulator, seeds 0-19.
- ``capacity``: what a bin with 6 cm walls (20 and 28 cm square) takes of 5 cm cubes and of cans (5 cm
  across, 7 cm tall): validate's packing (:func:`rbt_cli.tabletop.places.pack`, with the settling
  slack validate allows) beside the simulator's ``pick`` and ``place in`` driven one object after
  another until ``place in`` fails (no tree, no checks), counting what is in the bin at the end.
- ``rates``: whether each shipped simulator task reaches its goal (seed 0) at other physics rates (30
  ticks a second) and other tick rates (240 Hz physics), including rates a scenario may not ask for.
- ``validate``: ``rbt validate``'s checks (instant world) of N objects, in a sparse layout (a 6 cm grid:
  no two objects touch) and in an overlapping one (all in one row, 0.1 mm apart).
- ``report``: ``rbt report`` of a simulator trace (time, page size), and the page in Chromium (load event,
  one tick change), when Playwright and ``/usr/bin/chromium`` are there.
- ``realtime``: case 2 in the simulator, 5 runs of ``rbt run -f json``: the median sim time, wall time,
  real-time factor, and where the wall time goes (physics, IK, sensing, the tree's ticks).
- ``video``: ``rbt run case2 --video case2.gif --video-size 320x240``: frames, the command's wall time
  beside the same run without a video, and the file's size.
- ``engines``: every shipped simulator task swept over seeds 0-19 in pybullet (``--mode sim``) and in
  MuJoCo (``--mode mujoco``), one engine after the other per task (the local executor, 2 workers):
  successes, how many seeds load their subtrees in the same order in both (and the others' orders),
  median loads and preemptions, median sim time, real-time factor, physics per step, IK and
  sensing seconds, tree compute per tick, the failures, and MuJoCo's physics speed-up over pybullet's
  (needs the ``mujoco`` extra).
- ``breakdown``: what the engines' speed ratio is made of. The physics step's wall time in each engine
  (the world's own timing) in case 1 (seed 0) with the arm alone, with its boxes at rest, and holding
  a box, with the contacts per step (and MuJoCo's solver iterations); pybullet also with its solver
  iterations and contact breaking threshold lowered from what rbt sets, MuJoCo also with its CG solver
  for Newton. Then case 1 and case 2, 3 runs of ``rbt run -f json`` per engine: the wall time per tick
  split into the engine's (physics, sensing) and what both share (the IK, the tree, the loop), with
  the IK's and the tree's own figures (needs the ``mujoco`` extra).
"""

from __future__ import annotations

import json
import math
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

from rbt_cli import provenance
from rbt_cli.builtin import builtin_registry
from rbt_cli.data import shipped
from rbt_cli.errors import RbtError
from rbt_cli.runtime import RunOptions, open_world, run_compiled, run_scenario
from rbt_cli.scenario import check_scenario, load_scenario
from rbt_cli.sweep.job import SweepJob
from rbt_cli.sweep.run import SweepOptions, run_sweep
from rbt_cli.worlds.base import SkillState

#: the version of the JSON documents this module prints
FORMAT_VERSION = 1
TASKS = ("stack", "bins", "push", "clear-table")
#: the simulator tasks the rates are measured over
RATE_TASKS = ("case1", "case2", "stack", "bins", "push", "clear-table")
#: the bounds the simulator's checks allow (physics 120-480, ticks 20-240), the default, and one step
#: beyond each bound
PHYSICS_HZ = (60, 120, 240, 480, 960)
TICK_HZ = (5, 10, 15, 20, 240)


def _median(values: list[float]) -> float | None:
    return round(statistics.median(values), 4) if values else None


def tasks(seeds: int = 20, jobs: int = 2) -> dict[str, Any]:
    out: dict[str, Any] = {"seeds": seeds, "jobs": jobs, "tasks": {}}
    with tempfile.TemporaryDirectory() as tmp:
        for name in TASKS:
            job = SweepJob(str(shipped("scenarios") / f"{name}.json"), "sim")
            results = Path(tmp) / f"{name}.sqlite"
            doc = run_sweep(job, range(seeds), SweepOptions(results, executor="local", jobs=jobs))
            rows = _rows(results)
            out["tasks"][name] = {
                "runs": doc["runs"],
                "succeeded": doc["succeeded"],
                "wilson95": doc["wilson95"],
                "sim_time_s_median": doc["sim_time_s"]["median"],
                "wall_time_s_median": doc["wall_time_s"]["median"],
                "realtime_factor_median": _median(
                    [r["sim_time_s"] / r["wall_time_s"] for r in rows if r["wall_time_s"]]
                ),
                "failures": [
                    {"seed": r["seed"], "reason": r["reason"], "message": r["message"]}
                    for r in rows
                    if not r["goal_reached"]
                ],
            }
    return out


def _rows(path: Path) -> list[dict[str, Any]]:
    import sqlite3

    db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    try:
        db.row_factory = sqlite3.Row
        query = "select seed, goal_reached, reason, message, sim_time_s, wall_time_s from runs order by seed"
        return [dict(r) for r in db.execute(query)]
    finally:
        db.close()


def placement(seeds: int = 20) -> dict[str, Any]:
    registry = builtin_registry()
    errors: list[float] = []
    unplaced = 0
    for seed in range(seeds):
        path = shipped("scenarios") / "case2.json"
        compiled = check_scenario(path, registry, kind="sim", seed=seed).require()
        sc = compiled.scenario
        summary = run_compiled(compiled, RunOptions()).summary()
        for obj in sc.world.objects:
            pos = summary["objects"][obj.name]["position"]
            if obj.target is None or pos is None or not summary["boxes"][obj.name]["placed"]:
                unplaced += 1
                continue
            errors.append(math.hypot(pos[0] - obj.target[0], pos[1] - obj.target[1]))
    return {
        "scenario": "case2.json",
        "seeds": seeds,
        "placed": len(errors),
        "not_placed": unplaced,
        "error_mm": {
            "median": round(statistics.median(errors) * 1000, 3) if errors else None,
            "max": round(max(errors) * 1000, 3) if errors else None,
        },
    }


def _bin_scene(side: float, n: int, shape: str) -> tuple[Any, tuple[Any, ...]]:
    """A bin ``side`` square with 6 cm walls at (0.45, -0.3), and ``n`` objects of ``shape`` on a 9 cm
    grid beside it, within reach."""
    from rbt_cli.tabletop.config import ContainerConfig, TabletopConfig, TabletopObject

    extent = (0.05, 0.05, 0.07) if shape == "cylinder" else (0.05, 0.05, 0.05)
    grid = [(0.36 + 0.09 * (i % 3), 0.02 + 0.09 * (i // 3), extent[2] / 2) for i in range(n)]
    objects = tuple(TabletopObject(f"o{i}", p, shape=shape, extent=extent) for i, p in enumerate(grid))
    return TabletopConfig(
        objects, containers=(ContainerConfig("bin", (0.45, -0.3), (side, side, 0.06)),)
    ), objects


def _fill(config: Any, objects: tuple[Any, ...]) -> dict[str, Any]:
    """``pick`` and ``place in`` each object in turn in the simulator until one fails."""
    from rbt_cli.sim.world import PandaWorld
    from rbt_cli.worlds.base import SkillState

    world = PandaWorld(config)
    try:

        def drive(verb: str, params: dict[str, str]) -> Any:
            skill = world.skill(verb, params)
            skill.start()
            for _ in range(900):
                status = skill.poll()
                if status.state is not SkillState.RUNNING:
                    return status
                world.step()
            return status

        placed, stopped = 0, None
        for o in objects:
            status = drive("pick", {"a": o.name})
            if status.state is SkillState.SUCCEEDED:
                status = drive("place_in", {"a": o.name, "c": "bin"})
            if status.state is not SkillState.SUCCEEDED:
                stopped = f"{o.name}: {status.reason}"
                break
            placed += 1
        world.release()
        for _ in range(60):
            world.step()
        inside = sum(bool(world.conditions().get(f"{o.name} in bin")) for o in objects)
        return {"placed": placed, "in_bin_at_end": inside, "stopped_by": stopped}
    finally:
        world.close()


def capacity() -> dict[str, Any]:
    from rbt_cli.tabletop import places

    bins = []
    for side in (0.20, 0.28):
        for shape in ("box", "cylinder"):
            config, objects = _bin_scene(side, 16, shape)
            promised = sum(
                p is not None for p in places.pack(config, objects, "bin", slack=places.SETTLE_ERROR)
            )
            config, objects = _bin_scene(side, promised + 2, shape)  # the simulator is offered two more
            bins.append(
                {"side_m": side, "shape": shape, "validate": promised, "simulator": _fill(config, objects)}
            )
    return {"walls_m": 0.06, "bins": bins}


def rates() -> dict[str, Any]:
    """Each task at seed 0 with the rates set on its loaded scenario: past the checks that refuse the
    rates outside the measured ones (that is what is measured here)."""
    from rbt_cli.sim.world import PandaWorld

    registry = builtin_registry()
    out: dict[str, Any] = {"seed": 0, "physics_hz_at_30_ticks": {}, "tick_hz_at_240_physics": {}}

    def run(name: str, tick_hz: float, physics_hz: float) -> str:
        sc, index = load_scenario(shipped("scenarios") / f"{name}.json", registry, kind="sim")
        settings = {**sc.world.settings, "physics_hz": physics_hz}
        world = replace(sc.world, tick_hz=tick_hz, settings=settings)
        sc = replace(sc, world=world)
        try:  # the world built directly: it checks what no scenario check passed
            result = run_scenario(sc, index, registry, RunOptions(), world=PandaWorld(world))
        except RbtError as e:  # the world itself refuses the rate
            return f"refused: {e.problems[0].message}"
        summary = result.summary()
        return "goal" if result.goal_reached else f"{summary['outcome']}/{summary['reason']}"

    for hz in PHYSICS_HZ:
        out["physics_hz_at_30_ticks"][str(hz)] = {name: run(name, 30, hz) for name in RATE_TASKS}
    for hz in TICK_HZ:
        out["tick_hz_at_240_physics"][str(hz)] = {name: run(name, hz, 240) for name in RATE_TASKS}
    return out


def validate(
    counts: tuple[int, ...] = (1000, 5000, 20000), overlapping: tuple[int, ...] = (1000, 2000, 5000)
) -> dict[str, Any]:
    registry = builtin_registry()
    out: dict[str, Any] = {"world": "instant", "sparse": {}, "overlapping": {}}

    def sparse(i: int) -> list[float]:
        side = 120  # a 6 cm grid of 120 columns: 20,000 objects within 7.2 m x 10 m, in front of the robot
        return [round(0.3 + 0.06 * (i % side), 4), round(-5.0 + 0.06 * (i // side), 4)]

    def row(i: int) -> list[float]:
        return [round(0.4 + 0.0001 * i, 4), 0.1]

    with tempfile.TemporaryDirectory() as tmp:
        layouts = (("sparse", counts, sparse, [0.2, -5.0]), ("overlapping", overlapping, row, [0.4, 0.3]))
        for layout, ns, where, target in layouts:
            for n in ns:
                path = Path(tmp) / f"{layout}-{n}.json"
                _write_objects(path, n, where, target)
                t0 = time.perf_counter()
                report = check_scenario(path, registry, kind="instant")
                took = time.perf_counter() - t0
                out[layout][str(n)] = {
                    "seconds": round(took, 2),
                    "errors": len(report.errors),
                    "first_error": report.errors[0].render() if report.errors else None,
                }
    return out


def _write_objects(path: Path, n: int, where: Callable[[int], list[float]], target: list[float]) -> None:
    """N 5 cm boxes at ``where(i)``, the first with ``target`` and a subtask sorting it (the others are
    warnings: no subtask moves them)."""
    objects: list[dict[str, Any]] = [{"name": f"o{i}", "position": where(i)} for i in range(n)]
    objects[0]["target"] = target
    doc = {
        "ltm": str(shipped("ltm")),
        "world": {"objects": objects},
        "subtasks": [{"name": "sort o0", "template": "sort_box_root", "bind": {"box": "o0"}}],
    }
    path.write_text(json.dumps(doc), encoding="utf-8")


def report(scenario: str = "bins") -> dict[str, Any]:
    """``rbt report`` of a sim trace recorded with ``--trace-statuses``: the command's wall time (a
    process of its own, start-up included; median of 3), the page's size; then Chromium's load event
    and the redraw of one tick change (median of 5), where Playwright and Chromium are installed."""
    out: dict[str, Any] = {"scenario": f"{scenario}.json"}
    rbt = [sys.executable, "-m", "rbt_cli"]
    with tempfile.TemporaryDirectory() as tmp:
        trace, page = Path(tmp) / "run.jsonl", Path(tmp) / "run.html"
        path = str(shipped("scenarios") / f"{scenario}.json")
        subprocess.run([*rbt, "run", path, "--trace", str(trace), "--trace-statuses", "-f", "json"],
                       check=True, capture_output=True)  # fmt: skip
        out["ticks"] = sum(1 for _ in trace.open(encoding="utf-8")) - 2
        out["trace_bytes"] = trace.stat().st_size
        took = []
        for _ in range(3):
            page.unlink(missing_ok=True)
            t0 = time.perf_counter()
            subprocess.run([*rbt, "report", str(trace), "-o", str(page)], check=True, capture_output=True)
            took.append(time.perf_counter() - t0)
        out["report_s_median"] = _median(took)
        out["page_bytes"] = page.stat().st_size
        out["chromium"] = _chromium(page)
    return out


def _run_json(*args: str) -> tuple[dict[str, Any], float]:
    """``rbt run ARGS -f json`` in a process of its own: its summary and the command's wall time."""
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "rbt_cli", "run", *args, "-f", "json"],
                          check=True, capture_output=True, text=True)  # fmt: skip
    return json.loads(done.stdout), time.perf_counter() - t0


def realtime(runs: int = 5) -> dict[str, Any]:
    path = str(shipped("scenarios") / "case2.json")
    summaries = [_run_json(path)[0] for _ in range(runs)]

    def median(key: str) -> float | None:
        return _median([float(s[key]) for s in summaries])

    def spent(key: str) -> float | None:
        return _median([float(s["world_time_s"][key]) for s in summaries])

    return {
        "scenario": "case2.json",
        "runs": runs,
        "goal_reached": sum(bool(s["goal_reached"]) for s in summaries),
        "sim_time_s": median("sim_time_s"),
        "wall_time_s": median("wall_time_s"),
        "realtime_factor": median("realtime_factor"),
        "physics_s": spent("physics_s"),
        "physics_steps": spent("physics_steps"),
        "ik_s": spent("ik_s"),
        "sense_s": spent("sense_s"),
        "tree_s": _median([float(s["tick_time_ms"]) / 1000 for s in summaries]),
    }


#: The shipped tasks of the simulator (the paper's four, then the four beyond it).
ENGINE_TASKS = ("case1", "case2", "disturbance", "knocked-off", *TASKS)
ENGINES = ("sim", "mujoco")


def engines(seeds: int = 20, jobs: int = 2) -> dict[str, Any]:
    out: dict[str, Any] = {"seeds": seeds, "jobs": jobs, "engines": list(ENGINES), "tasks": {}}
    with tempfile.TemporaryDirectory() as tmp:
        for name in ENGINE_TASKS:  # per task, one engine's sweep after the other's: the same machine load
            row: dict[str, Any] = {}
            runs: dict[str, dict[int, dict[str, Any]]] = {}
            for mode in ENGINES:
                job = SweepJob(str(shipped("scenarios") / f"{name}.json"), mode)
                results = Path(tmp) / f"{name}-{mode}.sqlite"
                run_sweep(job, range(seeds), SweepOptions(results, executor="local", jobs=jobs))
                done = _summaries(results)
                runs[mode] = {s["seed"]: s for s in done}
                row[mode] = _engine_row(done)
            pairs = [(runs["sim"][k], runs["mujoco"][k]) for k in sorted(runs["sim"]) if k in runs["mujoco"]]
            row["same_outcome"] = sum(a["outcome"] == b["outcome"] for a, b in pairs)
            row["same_order"] = sum(a["order"] == b["order"] for a, b in pairs)
            row["other_orders"] = [
                {"seed": a["seed"], "sim": " ".join(a["order"]), "mujoco": " ".join(b["order"])}
                for a, b in pairs
                if a["order"] != b["order"]
            ]
            sim, mj = row["sim"], row["mujoco"]
            row["physics_speedup"] = round(sim["physics_step_us"] / mj["physics_step_us"], 2)
            row["realtime_ratio"] = round(mj["realtime_factor"] / sim["realtime_factor"], 2)
            out["tasks"][name] = row
    return out


#: The scenes whose physics step is timed, of case 1 (seed 0): without its objects, as it starts (the arm
#: still, the boxes at rest on the table), and holding its first box (a pick, done: the fingers closed on
#: it, the box lifted).
COST_SCENES = ("arm alone", "objects at rest", "holding a box")
#: ticks each scene is timed over, after as many to let it settle
COST_TICKS = 150
#: pybullet's solver iterations and contact breaking threshold, lowered from what rbt sets
#: (:data:`rbt_cli.sim.bullet.SOLVER_ITERATIONS` 20, :data:`~rbt_cli.sim.bullet.CONTACT_DISTANCE` 1 cm)
BULLET_LOWERED = {
    "iterations 5": {"numSolverIterations": 5},
    "threshold 1 mm": {"contactBreakingThreshold": 0.001},
}
#: ``mujoco.mjtSolver.mjSOL_CG`` (the scene runs MuJoCo's default, Newton; mujoco is imported only in
#: rbt_cli/mujoco/)
MJ_SOLVER_CG = 1
#: the shipped tasks whose runs' wall time per tick is split
BREAKDOWN_TASKS = ("case1", "case2")


def breakdown(runs: int = 3) -> dict[str, Any]:
    out: dict[str, Any] = {"scenario": "case1.json", "seed": 0, "ticks": COST_TICKS, "step": {}}
    for mode in ENGINES:
        variants: dict[str, Any] = {"as set": None, **(BULLET_LOWERED if mode == "sim" else {"CG": "CG"})}
        out["step"][mode] = {
            label: {where: _step_cost(mode, where, variant) for where in COST_SCENES}
            for label, variant in variants.items()
        }
    out["runs"] = runs
    out["per_tick_ms"] = {}
    for name in BREAKDOWN_TASKS:
        path = str(shipped("scenarios") / f"{name}.json")
        out["per_tick_ms"][name] = {
            mode: _tick_split([_run_json(path, "--mode", mode)[0] for _ in range(runs)]) for mode in ENGINES
        }
    return out


def _step_cost(mode: str, where: str, variant: Any) -> dict[str, Any]:
    """The physics step's wall time (us, from the world's own timing) over :data:`COST_TICKS` ticks of
    case 1 (seed 0) in scene ``where`` (:data:`COST_SCENES`), the engine's settings changed by
    ``variant`` (pybullet's parameters; MuJoCo's solver), and the contacts per step (MuJoCo's
    ``ncon``, with its solver's iterations; pybullet's contact points)."""
    from rbt_cli.sim.world import PandaWorld

    registry = builtin_registry()
    scenario = (
        check_scenario(shipped("scenarios") / "case1.json", registry, kind=mode, seed=0).require().scenario
    )
    if where == "arm alone":
        scenario = replace(scenario, world=replace(scenario.world, objects=()))
    world = open_world(scenario, registry)
    if not isinstance(world, PandaWorld):
        raise RbtError(f"--mode {mode} did not open the simulator's world")
    with world:
        client = world.engine.client
        if variant == "CG":
            client[0].opt.solver = MJ_SOLVER_CG
        elif variant is not None:
            client.setPhysicsEngineParameter(**variant)
        if where == "holding a box":
            name = scenario.world.objects[0].name
            skill = world.skill("pick", {"a": name})
            skill.start()
            while skill.poll().state is SkillState.RUNNING:
                world.sense()
                world.step()
            if world.holding != name:
                raise RbtError(f"--mode {mode}: the pick of {name} did not hold it")
        for _ in range(COST_TICKS):
            world.sense()
            world.step()
        before = world.stats
        contacts, iterations = [], []
        for _ in range(COST_TICKS):
            world.sense()
            world.step()
            if mode == "mujoco":
                contacts.append(float(client[1].ncon))
                iterations.append(float(client[1].solver_niter[0]))
            else:
                contacts.append(float(len(client.getContactPoints())))
        after = world.stats
    steps = after.physics_steps - before.physics_steps
    row = {
        "step_us": round(1e6 * (after.physics_s - before.physics_s) / steps, 1),
        "contacts": _median(contacts),
    }
    if iterations:
        row["solver_iterations"] = _median(iterations)
    return row


def _tick_split(summaries: list[dict[str, Any]]) -> dict[str, Any]:
    """Where a run's wall time per tick goes (ms, the median over ``summaries`` of each part): the
    engine's (physics; sensing, the state and contact reads) and the rest, which both engines share
    (``shared``: the IK, the tree's ticks with the skills' polls, the loop and its records). Of the
    shared part, ``ik`` and ``tree`` as the run counts them: they overlap, since a skill's poll inside
    the tree's tick starts the IK's reach search for each new goal."""

    def per_tick(s: dict[str, Any], part: str) -> float:
        t = s["world_time_s"]
        seconds = {
            "wall": s["wall_time_s"],
            "physics": t["physics_s"],
            "sense": t["sense_s"],
            "shared": s["wall_time_s"] - t["physics_s"] - t["sense_s"],
            "ik": t["ik_s"],
            "tree": s["tick_time_ms"] / 1000,
        }
        return 1000 * float(seconds[part]) / int(s["ticks"])

    parts = ("wall", "physics", "sense", "shared", "ik", "tree")
    return {p: _median([per_tick(s, p) for s in summaries]) for p in parts}


def _summaries(path: Path) -> list[dict[str, Any]]:
    """Each run's JSON summary of a sweep's results file (with its ``seed``), by seed."""
    import sqlite3

    db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    try:
        query = "select seed, summary from runs where summary is not null order by seed"
        return [{**json.loads(summary), "seed": seed} for seed, summary in db.execute(query)]
    finally:
        db.close()


def _engine_row(done: list[dict[str, Any]]) -> dict[str, Any]:
    ok = [s for s in done if s["goal_reached"]]
    return {
        "runs": len(done),
        "succeeded": len(ok),
        "loads_median": _median([float(len(s["order"])) for s in done]),
        "preemptions_median": _median([float(s["preemptions"]) for s in done]),
        "sim_time_s": _median([float(s["sim_time_s"]) for s in ok]),
        "realtime_factor": _median([float(s["realtime_factor"]) for s in done]),
        "physics_step_us": _median(
            [1e6 * s["world_time_s"]["physics_s"] / s["world_time_s"]["physics_steps"] for s in done]
        ),
        "physics_s": _median([float(s["world_time_s"]["physics_s"]) for s in done]),
        "ik_s": _median([float(s["world_time_s"]["ik_s"]) for s in done]),
        "sense_s": _median([float(s["world_time_s"]["sense_s"]) for s in done]),
        "tree_ms_per_tick": _median([float(s["tick_time_ms"]) / int(s["ticks"]) for s in done]),
        "failures": [
            {"seed": i, "message": s["message"]} for i, s in enumerate(done) if not s["goal_reached"]
        ],
    }


def video() -> dict[str, Any]:
    path = str(shipped("scenarios") / "case2.json")
    with tempfile.TemporaryDirectory() as tmp:
        gif = Path(tmp) / "case2.gif"
        filmed, with_video = _run_json(path, "--video", str(gif), "--video-size", "320x240")
        _, without = _run_json(path)
        from PIL import Image  # the video extra's

        with Image.open(gif) as im:
            frames = getattr(im, "n_frames", 1)
        return {
            "scenario": "case2.json",
            "size": "320x240",
            "frames": frames,
            "command_s_with_video": round(with_video, 3),
            "command_s_without": round(without, 3),
            "render_s": round(float(filmed["world_time_s"]["render_s"]), 3),
            "bytes": gif.stat().st_size,
        }


def _chromium(page: Path) -> dict[str, Any] | None:
    chromium = shutil.which("chromium") or "/usr/bin/chromium"
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        return None
    if not Path(chromium).exists():
        return None
    loads, redraws = [], []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, args=["--no-sandbox"])
        try:
            for _ in range(5):
                tab = browser.new_page()
                tab.goto(page.as_uri())
                loads.append(tab.evaluate("performance.getEntriesByType('navigation')[0].loadEventEnd"))
                redraws.append(
                    tab.evaluate(
                        "() => { const t0 = performance.now(); document.dispatchEvent("
                        "new KeyboardEvent('keydown', {key: 'ArrowRight', bubbles: true}));"
                        " return performance.now() - t0; }"
                    )
                )
                tab.close()
        finally:
            browser.close()
    return {"load_event_ms_median": _median(loads), "tick_change_ms_median": _median(redraws)}


def main(argv: list[str] | None = None) -> None:
    provenance.figure_main(
        __doc__.splitlines()[0],
        {
            "tasks": tasks,
            "placement": placement,
            "capacity": capacity,
            "rates": rates,
            "validate": validate,
            "report": report,
            "realtime": realtime,
            "video": video,
            "engines": engines,
            "breakdown": breakdown,
        },
        FORMAT_VERSION,
        argv,
    )


if __name__ == "__main__":
    main()
