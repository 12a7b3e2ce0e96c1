"""Big scenes: how ``rbt validate`` and the simulator scale with the number of objects.

``python -m rbt_cli.bench.crowd validate|physics`` prints one JSON document with the header of
:func:`rbt_cli.provenance.header` (``make bench`` writes ``bench/crowd-validate.json`` and
``bench/crowd-physics.json``).

- ``validate``: ``rbt validate --mode instant|sim -f json`` (a process of its own, as a user runs it)
  of :func:`crowd` scenes of 1,000, 5,000 and 20,000 objects, each with a target and a ``sort``
  subtask. The command's wall time less its start-up (the same command on a one-object crowd), and
  the ratio of 5,000 to 1,000 objects: linear checks give about 5.
- ``physics``: one simulator with 3, 60 and 240 resting 5 cm cubes (:func:`resting`), one after the
  other in the same process: the median cost of a physics step and the real-time factor of the
  world's ticks (physics and sensing) while the objects rest, and the ratios to 3 objects.
"""

from __future__ import annotations

import argparse
import json
import math
import random
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from rbt_cli import provenance
from rbt_cli.data import shipped
from rbt_cli.tabletop.reach import MIN_RADIUS

#: the version of the JSON documents this module prints
FORMAT_VERSION = 1
COUNTS = (1000, 5000, 20000)
KINDS = ("instant", "sim")
#: the crowd's cubes (m) and how far round the robot they are drawn: its reach, less a margin
EDGE = 0.05
RADII = (MIN_RADIUS + 0.03, 0.70)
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


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    measured: dict[str, Callable[[], dict[str, Any]]] = {"validate": validate}
    ap.add_argument("figure", choices=list(measured))
    figure = ap.parse_args(argv).figure
    doc = {**provenance.header(FORMAT_VERSION), "figure": figure, **measured[figure]()}
    print(json.dumps(doc, indent=2))


if __name__ == "__main__":
    main()
