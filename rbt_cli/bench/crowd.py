"""Big scenes: how ``rbt validate`` and the simulator scale with the number of objects.

``python -m rbt_cli.bench.crowd validate|physics`` prints one JSON document with the header of
:func:`rbt_cli.provenance.header` (``make bench`` writes ``bench/crowd-validate.json`` and
``bench/crowd-physics.json``).

- ``validate``: ``rbt validate --mode instant|sim -f json`` (a process of its own, as a user runs it)
  of :func:`crowd` scenes of 1,000, 5,000 and 20,000 objects, each with a target and a ``sort``
  subtask. The command's wall time less its start-up (the same command on a one-object crowd), and
  the ratio of 5,000 to 1,000 objects: linear checks give about 5.
- ``physics``: ``sort o0`` among 3, 60 and 240 resting 5 cm cubes (:func:`resting`), run one after
  the other in this process: the run's real-time factor, the mean cost of a physics step, of a
  tick's sensing and of its IK (the arm's, whatever the count); then the same world idle once its
  objects have settled (3 s), and the ratios to 3 objects.
"""

from __future__ import annotations

import json
import math
import random
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rbt_cli import provenance
from rbt_cli.data import shipped

#: the version of the JSON documents this module prints
FORMAT_VERSION = 1
COUNTS = (1000, 5000, 20000)
KINDS = ("instant", "sim")
#: the crowd's cubes (m) and how far round the robot they are drawn: its reach, less a margin
EDGE = 0.05
RADII = (0.28, 0.70)  # well inside the reach model's boundary all round the front
MAX_DEGREES = 150.0
#: the share of objects (and of targets) set on top of another one's height: resting or airborne
STACKED = 0.2


def _draw(rng: random.Random) -> tuple[float, float]:
    """A point uniform over the ring sector :data:`RADII` x ±:data:`MAX_DEGREES` around the robot."""
    r = math.sqrt(rng.uniform(RADII[0] ** 2, RADII[1] ** 2))
    a = math.radians(rng.uniform(-MAX_DEGREES, MAX_DEGREES))
    return round(r * math.cos(a), 4), round(r * math.sin(a), 4)


def crowd(n: int, seed: int = 0) -> dict[str, Any]:
    """A scenario of ``n`` 5 cm cubes drawn uniformly over the Panda's reach (about 1.3 m²), so each
    overlaps others (about n / 130 of them on average); every object has a target drawn the same way
    and a ``sort`` subtask (``sort_box_root``). A fifth of the objects, and of the targets, are one
    cube higher up: resting on another where one is under them, else airborne. Invalid on purpose
    (every overlap is an error): what is measured is finding and wording every problem."""
    rng = random.Random(seed)
    objects = []
    for i in range(n):
        spots = []
        for _ in range(2):
            x, y = _draw(rng)
            z = EDGE * (1.5 if rng.random() < STACKED else 0.5)
            spots.append([x, y, z])
        objects.append({"name": f"o{i}", "position": spots[0], "target": spots[1]})
    return {
        "format_version": 1,
        "name": f"crowd-{n}",
        "ltm": str(shipped("ltm")),
        "world": {"objects": objects},
        "subtasks": [
            {"name": f"sort o{i}", "template": "sort_box_root", "bind": {"box": f"o{i}"}} for i in range(n)
        ],
    }


def _rbt(*args: str) -> tuple[float, dict[str, Any]]:
    """``rbt ARGS`` in a process of its own: its wall time and its JSON output."""
    t0 = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "rbt_cli", *args], capture_output=True, text=True, check=False
    )
    took = time.perf_counter() - t0
    if done.returncode not in (0, 1):
        raise RuntimeError(f"rbt {' '.join(args)} exited {done.returncode}: {done.stderr[-2000:]}")
    return took, json.loads(done.stdout)


def _mean_overlaps(errors: Sequence[dict[str, Any]]) -> float:
    """How many start positions each object overlaps of those before it, on average, from the errors."""
    total = 0
    for e in errors:
        m = e["message"]
        if e["path"].endswith(".position") and m.startswith("overlaps "):
            word = m.split()[1]
            total += int(word) if word.isdigit() else 1
    return total


def validate(counts: Sequence[int] = COUNTS, kinds: Sequence[str] = KINDS, seed: int = 0) -> dict[str, Any]:
    area = math.radians(2 * MAX_DEGREES) / 2 * (RADII[1] ** 2 - RADII[0] ** 2)
    out: dict[str, Any] = {"seed": seed, "crowd_area_m2": round(area, 3), "kinds": {}}
    with tempfile.TemporaryDirectory() as tmp:

        def scene(n: int) -> str:
            path = Path(tmp) / f"crowd-{n}.json"
            if not path.exists():
                path.write_text(json.dumps(crowd(n, seed)), encoding="utf-8")
            return str(path)

        for kind in kinds:
            start_up = statistics.median(
                _rbt("validate", scene(1), "--mode", kind, "-f", "json")[0] for _ in range(3)
            )
            rows: dict[str, Any] = {"start_up_s": round(start_up, 3)}
            for n in counts:
                took, doc = _rbt("validate", scene(n), "--mode", kind, "-f", "json")
                rows[str(n)] = {
                    "command_s": round(took, 3),
                    "checks_s": round(took - start_up, 3),
                    "errors": len(doc["errors"]),
                    "warnings": len(doc["warnings"]),
                    "overlapping_pairs": _mean_overlaps(doc["errors"]),
                }
            if "1000" in rows and "5000" in rows:
                rows["ratio_5000_to_1000"] = round(rows["5000"]["checks_s"] / rows["1000"]["checks_s"], 2)
            out["kinds"][kind] = rows
    return out


#: the resting scenes' object counts, and the cubes' spacing on their grid (m)
RESTING = (3, 60, 240)
SPACING = 0.08
COLUMNS = 16


def resting(n: int) -> Any:
    """A run of ``sort o0`` (pick the 5 cm cube ``o0`` at (0.45, 0) and place it on its target on the
    storage plate at (0.45, -0.38)) among ``n - 1`` more 5 cm cubes resting on a 7 cm grid beside it
    (rows of 16 from x = 0.25 m, from y = 0.12 m on): a :class:`~rbt_cli.scenario.model.Scenario` of
    the simulator, as ``rbt bench`` builds them (not checked: most of the grid is beyond reach)."""
    from dataclasses import replace

    from rbt_cli.bench import scenes
    from rbt_cli.tabletop.config import TabletopObject

    sc = scenes.scenario("RBT", 2, 1, mode="sim")
    box = replace(sc.world.objects[0], position=(0.45, 0.0, EDGE / 2), target=(0.45, -0.38, 0.01 + EDGE / 2))
    grid = tuple(
        TabletopObject(
            f"r{i}",
            (round(0.25 + SPACING * (i % COLUMNS), 4), round(0.12 + SPACING * (i // COLUMNS), 4), EDGE / 2),
        )
        for i in range(n - 1)
    )
    return replace(sc, world=replace(sc.world, objects=(box, *grid)), name=f"resting-{n}")


def _settled(n: int, settle_ticks: int = 90, ticks: int = 150) -> dict[str, Any]:
    """The world of :func:`resting` ``n``, idle: ``settle_ticks`` ticks for the objects to come to rest
    and sleep, then ``ticks`` ticks measured (``step`` and ``sense``, as a run's loop calls them)."""
    from rbt_cli.sim.world import PandaWorld
    from rbt_cli.tabletop.vocabulary import placed

    with PandaWorld(resting(n).world) as world:
        world.focus(frozenset({placed("o0")}), frozenset())  # what a run's tree reads, not every pair
        for _ in range(settle_ticks):
            world.step()
            world.sense()
        before = world.time_breakdown()
        t0, sim0 = time.perf_counter(), world.time
        for _ in range(ticks):
            world.step()
            world.sense()
        wall, sim = time.perf_counter() - t0, world.time - sim0
        after = world.time_breakdown()
    steps = after["physics_steps"] - before["physics_steps"]
    return {
        "physics_step_ms": round((after["physics_s"] - before["physics_s"]) / steps * 1000, 4),
        "sense_ms_per_tick": round((after["sense_s"] - before["sense_s"]) / ticks * 1000, 4),
        "realtime_factor": round(sim / wall, 2),
    }


def physics(counts: Sequence[int] = RESTING) -> dict[str, Any]:
    """Each :func:`resting` run in this process, one after the other: its outcome, real-time factor
    (sim time over the loop's wall time), and the cost of a physics step, of sensing a tick and of
    its IK."""
    from rbt_cli.builtin import builtin_registry
    from rbt_cli.ltm.loader import check_ltms
    from rbt_cli.runtime import RunOptions, run_scenario

    registry = builtin_registry()
    index = check_ltms([shipped("ltm")]).index
    if index is None:
        raise RuntimeError("the shipped LTM does not load")
    rows: dict[str, Any] = {}
    for n in counts:
        summary = run_scenario(resting(n), index, registry, RunOptions()).summary()
        spent = summary["world_time_s"]
        rows[str(n)] = {
            "goal_reached": summary["goal_reached"],
            "ticks": summary["ticks"],
            "sim_time_s": summary["sim_time_s"],
            "wall_time_s": summary["wall_time_s"],
            "realtime_factor": summary["realtime_factor"],
            "physics_step_ms": round(spent["physics_s"] / spent["physics_steps"] * 1000, 4),
            "sense_ms_per_tick": round(spent["sense_s"] / summary["ticks"] * 1000, 4),
            "ik_ms_per_tick": round(spent["ik_s"] / summary["ticks"] * 1000, 4),
            "settled": _settled(n),
        }
    first, last = str(counts[0]), str(counts[-1])
    return {
        "scenario": "sort o0 among resting 5 cm cubes (rbt_cli.bench.crowd.resting)",
        "objects": rows,
        f"step_cost_{last}_over_{first}": round(
            rows[last]["physics_step_ms"] / rows[first]["physics_step_ms"], 2
        ),
        f"realtime_factor_{last}_over_{first}": round(
            rows[last]["realtime_factor"] / rows[first]["realtime_factor"], 3
        ),
        f"settled_step_cost_{last}_over_{first}": round(
            rows[last]["settled"]["physics_step_ms"] / rows[first]["settled"]["physics_step_ms"], 2
        ),
        f"settled_realtime_factor_{last}_over_{first}": round(
            rows[last]["settled"]["realtime_factor"] / rows[first]["settled"]["realtime_factor"], 3
        ),
    }


def main(argv: list[str] | None = None) -> None:
    provenance.figure_main(
        __doc__.splitlines()[0],
        {"validate": validate, "physics": physics},
        FORMAT_VERSION,
        argv,
    )


if __name__ == "__main__":
    main()
