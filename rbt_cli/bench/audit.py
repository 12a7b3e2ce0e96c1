"""Measurements of the simulated Panda against the tabletop's models (slow: run them niced, one at a
time). ``python -m rbt_cli.bench.audit reach|contacts|towers -o FILE``:

- ``reach``: the reach model (:mod:`rbt_cli.tabletop.reach`) against the simulator, by a fixed
  protocol. For each point of a seeded sample over the workspace (out to 0.90 m from the base's axis,
  all the way round it, grasp heights 0.015-0.30 m) and a cube yaw: the model's grasp yaw among the
  cube's equivalent ones (:func:`~rbt_cli.tabletop.reach.choose_yaw`); then, with the skills' gate off,
  from ``gripper_start`` the hand rises to the travel height, moves over the point and comes down to
  it at that yaw (as ``pick`` does) around a fixed 5 cm cube, and waits there one second. The
  simulator fails the point when the grasp point stays more than 2 cm from it, a joint of the arm is
  at its limit, or the hand touched the robot or the table on the way. Counted: false accepts (the
  model accepts, the simulator fails) with how far inside the model's boundary each lies, and the
  share of the points the simulator reaches that the model accepts.
- ``contacts``: every robot link touching an object it does not hold, over runs of the shipped tasks
  and seeds. Holding counts from the first finger contact of a ``pick`` (its descent) until the
  release; the ticks of the release (a place's ``settle``, the fingers opening off the object) and
  those of a ``push`` at the object it pushes are counted apart (a push that meets anything else
  touches what it does not hold).
- ``towers``: towers of N 5 cm cubes from random starts, per seed: the outcome, and the contacts as
  ``contacts`` counts them.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rbt_cli import provenance
from rbt_cli.builtin import builtin_registry
from rbt_cli.errors import ScenarioError
from rbt_cli.ltm.model import LtmIndex
from rbt_cli.runtime import RunOptions, RunResult, run_scenario
from rbt_cli.runtime.observers import Observer
from rbt_cli.scenario.check import load_scenario
from rbt_cli.scenario.model import Scenario
from rbt_cli.sim import panda, skills
from rbt_cli.sim.kind import default_config
from rbt_cli.sim.world import PandaWorld
from rbt_cli.tabletop import reach
from rbt_cli.tabletop.config import TabletopConfig, TabletopObject
from rbt_cli.tree.registry import Registry
from rbt_cli.worlds.base import Vec3

FORMAT_VERSION = 1
ROOT = Path(__file__).resolve().parents[2]
#: The hand's links in ``panda.urdf`` (the hand and the fingers); links 0-5 and the base (-1) are the
#: robot the hand must not touch (link 6 carries the hand).
HAND_LINKS = (panda.HAND_LINK, *panda.FINGER_JOINTS)
ROBOT_LINKS = (-1, 0, 1, 2, 3, 4, 5)
PUTS = ("place", "place_on", "place_in", "drop")
SHIPPED = ("case1", "case2", "disturbance", "knocked-off", "stack", "bins", "push", "clear-table")


def _header() -> dict[str, Any]:
    return provenance.header(FORMAT_VERSION)


# -- reach ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Trial:
    """What the simulator did with one grasp point: how far short the grasp point stayed, the joints
    (1-7) at their limits, and what the hand touched (``"robot"``, ``"table"``)."""

    short: float
    at_limit: tuple[int, ...]
    touched: tuple[str, ...]

    @property
    def reached(self) -> bool:
        return self.short <= skills.UNREACHABLE_TOLERANCE and not self.at_limit and not self.touched


def reach_trial(world: PandaWorld, point: Vec3, yaw: float) -> Trial:
    """The protocol for one point in ``world`` (an empty table): reset the arm to ``gripper_start``,
    fix a 5 cm cube at ``point`` turned to ``yaw``, rise, move over it, come down to it, wait."""
    p, arm, config = world.physics, world.arm, world.config
    arm.reset_to(config.gripper_start)
    half = 0.025
    shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=(half, half, half))
    cube = p.createMultiBody(0.0, shape, -1, point, p.getQuaternionFromEuler((0.0, 0.0, yaw)))
    table = world.scene.table
    touched: set[str] = set()
    try:
        arm.open_fingers(2 * half)
        x, y, z = point
        travel = max(z + half + skills.TRAVEL_CLEARANCE, config.table_height + skills.TRAVEL_CLEARANCE)
        sx, sy, sz = config.gripper_start
        legs: list[tuple[Vec3, float | None, float]] = [
            ((sx, sy, max(sz, travel)), None, panda.TRAVEL_SPEED),
            ((x, y, travel), yaw, panda.TRAVEL_SPEED),
            ((x, y, z), yaw, panda.APPROACH_SPEED),
        ]
        for goal, leg_yaw, speed in legs:
            arm.move_to(goal, leg_yaw, speed)
            settle = 0
            for _ in range(int(20.0 / world.tick_period)):
                world.step()
                touched |= _hand_touches(p, arm.body, table)
                if arm.waypoint_at_goal():
                    settle += 1
                    if settle * world.tick_period >= skills.CONVERGE_S:
                        break
        joints = arm.joint_positions()
        at_limit = tuple(
            j + 1
            for j, (q, lo, hi) in enumerate(zip(joints, panda.ARM_LOWER, panda.ARM_UPPER, strict=True))
            if min(q - lo, hi - q) <= skills.JOINT_LIMIT_NEAR
        )
        return Trial(arm.error_to_goal(), at_limit, tuple(sorted(touched)))
    finally:
        p.removeBody(cube)


def _hand_touches(p: Any, robot: int, table: int) -> set[str]:
    out = set()
    for hand in HAND_LINKS:
        if any(c[8] <= 0.0 for c in p.getContactPoints(bodyA=robot, bodyB=table, linkIndexA=hand)):
            out.add("table")
        for link in ROBOT_LINKS:
            if p.getClosestPoints(robot, robot, 0.0, linkIndexA=hand, linkIndexB=link):
                out.add("robot")
                break
    return out


def sample(n: int, seed: int) -> list[tuple[Vec3, float]]:
    """``n`` points ``(x, y, z)`` and cube yaws drawn uniformly: radius 0-0.90 m from the base's axis,
    all the way round it, grasp heights 0.015-0.30 m."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        r, theta = float(rng.uniform(0.0, 0.90)), float(rng.uniform(-math.pi, math.pi))
        z, yaw = float(rng.uniform(0.015, 0.30)), float(rng.uniform(-math.pi / 4, math.pi / 4))
        out.append(((r * math.cos(theta), r * math.sin(theta), z), yaw))
    return out


def depth(point: Vec3, yaw: float, base: Vec3, largest: float = 0.05) -> float:
    """How far ``point`` lies inside the model's boundary for a grasp at ``yaw``: the distance to the
    nearest point the model rejects, searched on spheres 2.5 mm apart up to ``largest``."""
    directions = [
        (a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1) if (a, b, c) != (0, 0, 0)
    ]
    for k in range(1, int(largest / 0.0025) + 1):
        d = k * 0.0025
        for a, b, c in directions:
            n = math.sqrt(a * a + b * b + c * c)
            q = (point[0] + d * a / n, point[1] + d * b / n, point[2] + d * c / n)
            if not reach.reachable(q, base, yaw):
                return d
    return largest


def reach_agreement(n: int, seed: int, progress: bool = True) -> dict[str, Any]:
    """The reach protocol over ``n`` sampled points (see the module docstring)."""
    # the world needs an object: one far off on the table, out of the arm's way
    aside = TabletopObject("aside", (1.5, 1.5, 0.025), color=(1.0, 1.0, 1.0, 1.0))
    config: TabletopConfig = default_config(objects=(aside,))
    base = config.robot_base
    rows: list[dict[str, Any]] = []
    with PandaWorld(config) as world:
        for i, (point, cube_yaw) in enumerate(sample(n, seed)):
            equivalents = [cube_yaw + k * math.pi / 2 for k in range(2)]
            yaw = reach.choose_yaw(point, base, equivalents)
            accepted = reach.reachable(point, base, yaw)
            trial = reach_trial(world, point, yaw)
            rows.append({
                "point": [round(v, 4) for v in point], "yaw": round(yaw, 4), "model": accepted,
                "sim": trial.reached, "short_cm": round(trial.short * 100, 2),
                "at_limit": list(trial.at_limit), "touched": list(trial.touched),
                "depth_cm": round(depth(point, yaw, base) * 100, 2) if accepted and not trial.reached
                else None,
                "why": None if accepted else reach.reach_problem(point, base, yaw),
            })  # fmt: skip
            if progress and (i + 1) % 50 == 0:
                print(f"{i + 1}/{n} points", file=sys.stderr)
    accepts = [r for r in rows if r["model"]]
    false_accepts = [r for r in accepts if not r["sim"]]
    reached = [r for r in rows if r["sim"]]
    return {
        **_header(),
        "protocol": "gate off; from gripper_start rise, move over, come down to the point at the model's "
        "yaw around a fixed 5 cm cube, wait 1 s; fails: > 2 cm short, a joint within 0.02 rad of its limit, "
        "the hand touching the robot or the table",
        "seed": seed,
        "points": len(rows),
        "model_accepts": len(accepts),
        "sim_reaches": len(reached),
        "false_accepts": len(false_accepts),
        "false_accept_rate": round(len(false_accepts) / len(rows), 4),
        "false_accepts_deeper_than_1cm": sum(1 for r in false_accepts if r["depth_cm"] > 1.0),
        "sim_reached_accepted": round(sum(1 for r in reached if r["model"]) / max(1, len(reached)), 4),
        "rows": rows,
    }


# -- contacts and towers ----------------------------------------------------------------------------


class ContactWatch:
    """After every tick of a run in ``world``: each robot link touching an object the hand does not
    hold (see the module docstring for what counts as holding)."""

    def __init__(self, world: PandaWorld) -> None:
        self.world = world
        self.events: list[dict[str, Any]] = []
        self._pushed: str | None = None  # what the last skill pushed, until the hand leaves it

    def __call__(self) -> None:
        world = self.world
        p, robot = world.physics, world.arm.body
        obs_skill = world.sense().skill
        verb, phase = (obs_skill.verb, obs_skill.phase) if obs_skill is not None else ("", "")
        params = dict(obs_skill.params) if obs_skill is not None else {}
        if obs_skill is not None:
            self._pushed = params.get("a") if verb == "push" else None
        for name in world.config.names:
            body = world.scene.bodies.get(name)
            s = world.state(name)
            if body is None or not s.present or world.holding == name:
                continue
            mine = params.get("a") == name
            if mine and verb == "pick" and phase in ("descend", "close", "lift"):
                continue
            links = sorted({c[3] for c in p.getContactPoints(bodyA=robot, bodyB=body) if c[8] <= 0.0})
            if not links:
                continue
            kind = "other"
            # what a push pushes, and the hand still at it on the ticks after the tree ended the push
            if (verb == "push" and mine) or (obs_skill is None and name == self._pushed):
                kind = "push"
            elif mine and verb in PUTS and phase == "settle":
                kind = "release"
            self.events.append({
                "time": round(world.time, 3), "object": name, "links": links, "kind": kind,
                "hand": any(link in HAND_LINKS for link in links), "skill": verb, "phase": phase,
                "a": params.get("a"),
            })  # fmt: skip


def watched_run(path: Path, seed: int) -> dict[str, Any]:
    """Run the scenario at ``path`` with ``seed`` in the simulator, watching its contacts."""
    registry = builtin_registry()
    try:
        scenario, index = load_scenario(path, registry, kind="sim", seed=seed)
    except ScenarioError as e:  # this seed's draws make a task validate refuses: a finding, not a crash
        problems = [p.render() for p in e.problems]
        return {"seed": seed, "outcome": "refused", "goal": False, "ticks": 0, "message": "; ".join(problems),
                "contacts": []}  # fmt: skip
    result, contacts = run_watched(scenario, index, registry)
    return {
        "seed": seed,
        "outcome": result.outcome.value,
        "goal": result.goal_reached,
        "ticks": result.ticks,
        "message": result.message,
        "contacts": contacts,
    }


def run_watched(
    scenario: Scenario, index: LtmIndex, registry: Registry
) -> tuple[RunResult, list[dict[str, Any]]]:
    """Run loaded ``scenario`` in a simulator world of its own with :class:`ContactWatch` watching
    every tick: the run's result and the watch's events."""
    world = PandaWorld(scenario.world)
    watch = ContactWatch(world)

    class _Watcher(Observer):
        def ticked(self, record: Any) -> None:
            watch()

    result = run_scenario(scenario, index, registry, RunOptions(), world=world, observers=[_Watcher()])
    return result, watch.events


def tower_scenario(n: int, size: float = 0.05) -> dict[str, Any]:
    """A scenario building a tower of ``n`` cubes of edge ``size`` from random starts: ``c2 on c1``,
    then ``c3 on c2`` once ``c2 on c1`` holds, and so on (the shipped ``stack`` task's template)."""
    names = [f"c{i + 1}" for i in range(n)]
    colours = ("red", "green", "blue", "yellow", "orange", "purple", "cyan", "magenta")
    subtasks: list[dict[str, Any]] = []
    for i in range(1, n):
        sub: dict[str, Any] = {
            "name": f"{names[i]} on {names[i - 1]}", "template": "stack_root",
            "bind": {"a": names[i], "b": names[i - 1]},
        }  # fmt: skip
        if i > 1:
            sub["pre"] = [f"{names[i - 1]} on {names[i - 2]}"]
        subtasks.append(sub)
    return {
        "format_version": 1,
        "name": f"tower{n}",
        "description": f"A tower of {n} {size * 100:.0f} cm cubes from random starts.",
        "ltm": str(ROOT / "ltm"),
        "task": "rbt_root",
        "world": {
            "seed": 0, "physics_hz": 240, "tick_hz": 30, "gripper_start": [0.3, 0.0, 0.45],
            "region": {"low": [0.35, -0.25], "high": [0.6, 0.25]},
            "objects": [
                {"name": c, "color": colours[i % len(colours)], "size": size, "position": "random"}
                for i, c in enumerate(names)
            ],
        },
        "subtasks": subtasks,
    }  # fmt: skip


def _scenario_path(name: str, folder: Path) -> Path:
    if name.startswith("tower"):
        path = folder / f"{name}.json"
        path.write_text(json.dumps(tower_scenario(int(name[5:]))))
        return path
    return ROOT / "scenarios" / f"{name}.json"


def contact_survey(tasks: Sequence[str], seeds: int, progress: bool = True) -> dict[str, Any]:
    """:func:`watched_run` over ``tasks`` (shipped names or ``towerN``) and seeds 0..``seeds``-1."""
    out: dict[str, Any] = {**_header(), "seed_count": seeds, "tasks": {}}
    with tempfile.TemporaryDirectory() as folder:
        for task in tasks:
            path = _scenario_path(task, Path(folder))
            runs = []
            for seed in range(seeds):
                runs.append(watched_run(path, seed))
                if progress:
                    r = runs[-1]
                    print(
                        f"{task} seed {seed}: {r['outcome']}, {len(r['contacts'])} contact ticks",
                        file=sys.stderr,
                    )

            def count(kind: str, runs: list[dict[str, Any]] = runs) -> int:
                return sum(1 for r in runs for c in r["contacts"] if c["kind"] == kind)

            out["tasks"][task] = {
                "goal": sum(r["goal"] for r in runs),
                "runs": len(runs),
                "runs_touching_what_is_not_held": sum(
                    1 for r in runs if any(c["kind"] == "other" for c in r["contacts"])
                ),
                "ticks_touching_what_is_not_held": count("other"),
                "release_ticks": count("release"),
                "push_ticks": count("push"),
                "ticks": sum(r["ticks"] for r in runs),
                "seeds": runs,
            }
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m rbt_cli.bench.audit", description=__doc__)
    parser.add_argument("what", choices=("reach", "contacts", "towers"))
    parser.add_argument("-o", "--output", type=Path, required=True)
    parser.add_argument("-n", "--points", type=int, default=1200, help="reach: how many points")
    parser.add_argument("--seed", type=int, default=0, help="reach: the sample's seed")
    parser.add_argument("--seeds", type=int, default=20, help="contacts, towers: seeds per task")
    parser.add_argument("--tasks", nargs="*", help="contacts: the tasks (default: the shipped ones)")
    args = parser.parse_args(argv)
    if args.what == "reach":
        result = reach_agreement(args.points, args.seed)
    elif args.what == "contacts":
        result = contact_survey(args.tasks or SHIPPED, args.seeds)
    else:
        result = contact_survey(args.tasks or ("tower5", "tower6"), args.seeds)
    args.output.write_text(json.dumps(result, indent=1) + "\n")
    summary = {k: v for k, v in result.items() if k not in ("rows", "tasks")}
    if "tasks" in result:
        summary["tasks"] = {
            t: {k: v for k, v in r.items() if k != "seeds"} for t, r in result["tasks"].items()
        }
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
