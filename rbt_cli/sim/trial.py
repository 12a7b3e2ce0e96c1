"""Scripted sorting runs without a behaviour tree: robustness over seeds and the real-time factor.

``python -m rbt_cli.sim.trial --seeds 20`` sorts the three default boxes, drawn from the default region
by each seed, closest box first, driving the skills exactly as the runtime does (sense, poll, step once
per tick), and reports successes, failure reasons and where the wall time went. ``--runs 5`` repeats
the shipped layout to give medians. It measures; it does not judge.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

from rbt_cli.sim.layout import DEFAULT_OBJECTS, DEFAULT_REGION, default_config, random_layout
from rbt_cli.sim.world import PandaWorld, SimStats
from rbt_cli.world import SkillState, WorldConfig


@dataclass
class SortResult:
    """One scripted sort: whether every box ended placed, failures met on the way, and timings."""

    sorted_all: bool
    order: list[str]
    failures: list[str] = field(default_factory=list)
    sim_time_s: float = 0.0
    wall_time_s: float = 0.0
    stats: SimStats | None = None

    @property
    def realtime_factor(self) -> float:
        return self.sim_time_s / self.wall_time_s if self.wall_time_s > 0 else 0.0


def seeded_config(seed: int) -> WorldConfig:
    """The default scene with its boxes drawn from the default region by ``seed``."""
    poses = random_layout(DEFAULT_REGION, [o.name for o in DEFAULT_OBJECTS], seed)
    objects = tuple(
        replace(o, position=poses[o.name].position, yaw=poses[o.name].yaw) for o in DEFAULT_OBJECTS
    )
    return default_config(objects=objects, seed=seed)


def sort_boxes(world: PandaWorld, attempts: int = 2, time_budget_s: float = 120.0) -> SortResult:
    """Pick and place every box not yet placed, closest first, retrying a failed box ``attempts`` times.

    Wall time covers ticks only (sense, poll, step), not construction or rendering.
    """
    order: list[str] = []
    failures: list[str] = []
    tries = dict.fromkeys(world.config.names, 0)
    wall = 0.0
    while world.time < time_budget_s:
        obs = world.sense()
        todo = [n for n in world.config.names if not obs.placed[n] and tries[n] < attempts]
        if not todo:
            break
        name = min(todo, key=lambda n: obs.distances[n])
        order.append(name)
        tries[name] += 1
        for verb in ("pick", "place"):
            start = time.perf_counter()
            skill = world.skill(verb, name)
            skill.start()
            while True:
                world.sense()
                status = skill.poll()
                if status.state is not SkillState.RUNNING:
                    break
                world.step()
            wall += time.perf_counter() - start
            if status.state is SkillState.FAILED:
                failures.append(f"{verb} {name}: {status.reason}")
                break
    placed = world.sense().placed
    return SortResult(all(placed.values()), order, failures, world.time, wall, world.stats)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20, help="randomised layouts to sort (seeds 0..N-1)")
    parser.add_argument("--runs", type=int, default=5, help="repeats of the shipped layout, for medians")
    args = parser.parse_args(argv)

    ok = 0
    for seed in range(args.seeds):
        with PandaWorld(seeded_config(seed)) as world:
            result = sort_boxes(world, attempts=1)
        ok += result.sorted_all
        why = "; ".join(result.failures) or "-"
        print(
            f"seed {seed:2d}: {'sorted' if result.sorted_all else 'FAILED'}  order {','.join(result.order)}  "
            f"sim {result.sim_time_s:5.1f} s  rtf {result.realtime_factor:5.1f}x  failures: {why}"
        )
    if args.seeds:
        print(f"{ok}/{args.seeds} seeds sorted all boxes on the first attempt")

    results: list[SortResult] = []
    for _ in range(args.runs):
        with PandaWorld(default_config()) as world:
            results.append(sort_boxes(world, attempts=1))
    if results:

        def med(values: list[float]) -> float:
            return statistics.median(values)

        stats = [r.stats for r in results if r.stats is not None]
        other = [
            r.wall_time_s - s.physics_s - s.ik_s - s.sense_s for r, s in zip(results, stats, strict=True)
        ]
        print(
            f"shipped layout x{len(results)} (median): sim {med([r.sim_time_s for r in results]):.2f} s, "
            f"wall {med([r.wall_time_s for r in results]):.3f} s, "
            f"realtime factor {med([r.realtime_factor for r in results]):.1f}x; "
            f"physics {med([s.physics_s for s in stats]):.3f} s, IK {med([s.ik_s for s in stats]):.3f} s, "
            f"sensing {med([s.sense_s for s in stats]):.3f} s, "
            f"other (skills, python) {med(other):.3f} s; "
            f"all sorted: {all(r.sorted_all for r in results)}"
        )
        with PandaWorld(default_config()) as world, tempfile.TemporaryDirectory() as folder:
            world.render(Path(folder) / "snapshot.png")
            print(f"one 640x480 snapshot: {world.stats.render_s:.3f} s")
    return 0 if ok == args.seeds else 1


if __name__ == "__main__":
    raise SystemExit(main())
