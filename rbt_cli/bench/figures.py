"""The README's measured figures beyond Table I, each from one command (``make figures`` runs them all):
``python -m rbt_cli.bench.figures tasks|placement|rates|validate|report`` prints one JSON document with
the header of :func:`rbt_cli.provenance.header`.

- ``tasks``: the four tasks beyond the paper (stack, bins, push, clear-table) swept over seeds 0-19 in
  the simulator (the local executor, 2 workers): successes with the Wilson interval, median sim time,
  wall time and real-time factor, and the failures.
- ``placement``: how far from its target each box of case 2 comes to rest in the simulator, seeds 0-19.
- ``rates``: whether each shipped simulator task reaches its goal (seed 0) at other physics rates (30
  ticks a second) and other tick rates (240 Hz physics), including rates a scenario may not ask for.
- ``validate``: ``rbt validate``'s checks (instant world) of N objects, in a sparse layout (a 6 cm grid:
  no two objects touch) and in an overlapping one (all in one row, 0.1 mm apart).
- ``report``: ``rbt report`` of a simulator trace (time, page size), and the page in Chromium (load event,
  one tick change), when Playwright and ``/usr/bin/chromium`` are there.
"""

from __future__ import annotations

import argparse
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
from rbt_cli.runtime import RunOptions, run_scenario
from rbt_cli.scenario import check_scenario, load_scenario
from rbt_cli.sweep.job import SweepJob
from rbt_cli.sweep.run import SweepOptions, run_sweep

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
        sc, index = load_scenario(shipped("scenarios") / "case2.json", registry, kind="sim", seed=seed)
        summary = run_scenario(sc, index, registry, RunOptions()).summary()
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


def rates() -> dict[str, Any]:
    """Each task at seed 0 with the rates set on its loaded scenario: past the checks that refuse the
    rates outside the measured ones (that is what is measured here)."""
    registry = builtin_registry()
    kind = registry.world_kind("sim")
    out: dict[str, Any] = {"seed": 0, "physics_hz_at_30_ticks": {}, "tick_hz_at_240_physics": {}}

    def run(name: str, tick_hz: float, physics_hz: float) -> str:
        sc, index = load_scenario(shipped("scenarios") / f"{name}.json", registry, kind="sim")
        settings = {**sc.world.settings, "physics_hz": physics_hz}
        world = replace(sc.world, tick_hz=tick_hz, settings=settings)
        sc = replace(sc, world=world)
        try:
            result = run_scenario(sc, index, registry, RunOptions(), world=kind.open(world))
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
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("figure", choices=["tasks", "placement", "rates", "validate", "report"])
    figure = ap.parse_args(argv).figure
    measured: dict[str, Callable[[], dict[str, Any]]] = {
        "tasks": tasks, "placement": placement, "rates": rates, "validate": validate, "report": report,
    }  # fmt: skip
    doc = {**provenance.header(FORMAT_VERSION), "figure": figure, **measured[figure]()}
    print(json.dumps(doc, indent=2))


if __name__ == "__main__":
    main()
