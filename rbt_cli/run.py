"""Running a scenario: the tick loop, tick records, termination, and the summary. Returns plain data.

One tick: sense the world into the blackboard, fire due disturbances (and re-sense), tick the tree
(timed), record, step the world. The run ends on the goal, a deadlock, a failed subtree (after its
retries), or the tick / sim-time budget; Ctrl-C halts the tree and the arm and ends it as interrupted.
"""

from __future__ import annotations

import json
import statistics
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import IO, Any, Literal

from py_trees.common import Status

from rbt_cli.errors import Problem, RbtError, RunError
from rbt_cli.ltm.model import LtmIndex
from rbt_cli.scenario_model import Scenario
from rbt_cli.tree.rbt import Event, Rbt
from rbt_cli.tree.registry import LeafRegistry
from rbt_cli.world import Disturbance, World

Mode = Literal["instant", "sim"]
Outcome = Literal["goal", "deadlock", "failed", "budget", "interrupted"]
FORMAT_VERSION = 1


@dataclass(frozen=True)
class TickRecord:
    """What one tick did. Plain data: rendering lives in ``rbt_cli.report``. ``tick_ns`` is the only
    timing field (the tree tick alone, sensing and physics excluded)."""

    tick: int
    time: float
    status: str
    loaded: str | None
    priorities: dict[str, float | None]
    events: list[dict[str, Any]]
    nodes: int
    tick_ns: int
    # {dotted child-index path: status} of every node not INVALID after the tick (--trace-statuses)
    statuses: dict[str, str] | None = None

    def as_dict(self) -> dict[str, Any]:
        out = asdict(self)
        if self.statuses is None:
            del out["statuses"]
        return out


@dataclass
class SubtaskSummary:
    name: str
    object: str
    loads: int = 0
    start: float | None = None
    end: float | None = None
    preemptions: int = 0
    ends: int = field(default=0, repr=False)


@dataclass
class RunResult:
    scenario: str
    mode: str
    outcome: Outcome
    message: str
    ticks: int
    records: list[TickRecord]
    order: list[str]
    preemptions: int
    nodes_min: int
    nodes_max: int
    tick_ns: list[int]
    instantiation_ns: int
    sim_time_s: float
    wall_time_s: float
    physics_s: float
    render_s: float
    subtasks: list[SubtaskSummary]
    boxes: dict[str, dict[str, Any]] = field(default_factory=dict)
    world_stats: dict[str, float] = field(default_factory=dict)

    @property
    def goal_reached(self) -> bool:
        return self.outcome == "goal"

    @property
    def tick_time_ms(self) -> float:
        return sum(self.tick_ns) / 1e6

    def summary(self) -> dict[str, Any]:
        """The ``--format json`` summary (documented in README "Output formats"; keep it stable)."""
        ns = sorted(self.tick_ns) or [0]
        p99 = ns[min(len(ns) - 1, round(0.99 * (len(ns) - 1)))]
        out: dict[str, Any] = {
            "format_version": FORMAT_VERSION,
            "scenario": self.scenario,
            "mode": self.mode,
            "goal_reached": self.goal_reached,
            "outcome": self.outcome,
            "message": self.message,
            "ticks": self.ticks,
            "order": self.order,
            "preemptions": self.preemptions,
            "tick_time_ms": round(self.tick_time_ms, 6),
            "tick_ms": {"median": statistics.median(ns) / 1e6, "p99": p99 / 1e6},
            "instantiation_ms": self.instantiation_ns / 1e6,
            "nodes": {"min": self.nodes_min, "max": self.nodes_max},
            "subtasks": [
                {
                    "name": s.name,
                    "object": s.object,
                    "loads": s.loads,
                    "start": _round(s.start),
                    "end": _round(s.end),
                    "preemptions": s.preemptions,
                }
                for s in self.subtasks
            ],
        }
        if self.mode == "sim":
            out.update(
                {
                    "boxes": self.boxes,
                    "sim_time_s": round(self.sim_time_s, 6),
                    "wall_time_s": round(self.wall_time_s, 6),
                    "physics_time_s": round(self.world_stats.get("physics_s", self.physics_s), 6),
                    "step_time_s": round(self.physics_s, 6),  # all of world.step(): physics, IK, sensing
                    "realtime_factor": round(self.sim_time_s / self.wall_time_s, 3)
                    if self.wall_time_s
                    else None,
                    "world_time_s": self.world_stats,
                }
            )
        return out


def _round(t: float | None) -> float | None:
    return None if t is None else round(t, 6)


@dataclass(frozen=True)
class RunOptions:
    mode: Mode = "sim"
    max_ticks: int | None = None
    max_sim_time: float | None = None
    trace: Path | None = None
    snapshots: Path | None = None  # write PNGs of the scene here: initial, final, one per event
    plugins: tuple[str, ...] = ()
    trace_statuses: bool = False  # record every node's status in each TickRecord (for tree pictures)
    preemption: str | None = None  # override the scenario's policy


def make_world(scenario: Scenario, mode: Mode) -> World:
    if mode == "instant":
        from rbt_cli.instant import InstantWorld

        return InstantWorld(scenario.world)
    try:
        from rbt_cli.sim.world import PandaWorld
    except ImportError as e:
        raise RunError(f"the simulator is not available: {e}") from None
    try:
        return PandaWorld(scenario.world)
    except RbtError as e:  # the world's own config checks: point into the scenario's "world"
        shown = str(scenario.path)
        raise RunError(
            [
                Problem(p.file or shown, p.node, f"world.{p.path}" if p.path else "world", p.message)
                for p in e.problems
            ]
        ) from None


class _Disturber:
    """Fires each disturbance once: at its sim time, or ``delay`` s after its condition first holds."""

    def __init__(self, disturbances: tuple[Disturbance, ...]) -> None:
        self.pending = list(disturbances)
        self.armed: dict[int, float] = {}

    def due(self, now: float, conditions: dict[str, bool]) -> list[Disturbance]:
        fired = []
        for i, d in enumerate(self.pending):
            if d.at is not None:
                if now + 1e-9 >= d.at:
                    fired.append(d)
                continue
            if i not in self.armed and d.when is not None and conditions.get(d.when):
                self.armed[i] = now  # the condition first holds: the delay runs from here
            if i in self.armed and now + 1e-9 >= self.armed[i] + d.delay:
                fired.append(d)
        if fired:
            keep = [(i, d) for i, d in enumerate(self.pending) if d not in fired]
            self.armed = {j: self.armed[i] for j, (i, _) in enumerate(keep) if i in self.armed}
            self.pending = [d for _, d in keep]
        return fired


@contextmanager
def _trace_writer(path: Path | None) -> Iterator[Callable[[TickRecord], None]]:
    if path is None:
        yield lambda r: None
        return
    try:
        f: IO[str] = open(path, "w", encoding="utf-8")  # noqa: SIM115 -- closed below, flushed per tick
    except OSError as e:
        raise RunError(Problem(str(path), message=f"cannot write the trace: {e.strerror}")) from None

    def write(r: TickRecord) -> None:
        f.write(json.dumps(r.as_dict(), separators=(",", ":")) + "\n")
        f.flush()  # a crash loses nothing already ticked

    try:
        yield write
    finally:
        f.close()


def run_scenario(
    scenario: Scenario,
    index: LtmIndex,
    options: RunOptions = RunOptions(),
    *,
    on_tick: Callable[[TickRecord, Rbt], None] | None = None,
    on_event: Callable[[str, World], None] | None = None,
    registry: LeafRegistry | None = None,
) -> RunResult:
    """Run ``scenario`` to its end and return the result. ``on_tick`` sees every record (live view);
    ``on_event`` is called with a label when a snapshot-worthy event happens (initial/final/events)."""
    from dataclasses import replace

    preemption = scenario.preemption
    if options.preemption is not None:
        preemption = replace(preemption, policy=options.preemption)  # type: ignore[arg-type]
    world = make_world(scenario, options.mode)
    try:
        if registry is None:
            from rbt_cli.tree.rbt import make_registry

            registry = make_registry(preemption, scenario.priority, options.plugins, where=str(scenario.path))
        rbt = Rbt(
            index,
            scenario.task,
            scenario.subtasks,
            world,
            mode=options.mode,
            registry=registry,
            preemption=preemption,
            priority=scenario.priority,
        )
        with _trace_writer(options.trace) as write:
            return _loop(scenario, options, world, rbt, write, on_tick, on_event)
    finally:
        world.close()


class _Loop:
    """One run's tick loop and its bookkeeping (see the module docstring for the order of a tick)."""

    def __init__(self, scenario: Scenario, options: RunOptions, world: World, rbt: Rbt) -> None:
        self.world, self.rbt, self.ctx, self.bb = world, rbt, rbt.ctx, rbt.bb
        self.max_ticks = options.max_ticks or scenario.budget.ticks
        self.max_time = options.max_sim_time or scenario.budget.sim_time_s
        self.disturber = _Disturber(scenario.disturbances)
        self.summaries = {st.name: SubtaskSummary(st.name, st.spec.bound_object) for st in self.ctx.subtasks}
        self.post_keys = sorted({k for st in self.ctx.subtasks for k in st.post})
        self.previous_post: dict[str, bool] = {}
        self.records: list[TickRecord] = []
        self.order: list[str] = []
        self.tick_ns: list[int] = []
        self.preemptions = 0
        self.outcome: Outcome = "budget"
        self.message = ""
        self.physics_s = 0.0
        self.render_s = 0.0
        self.statuses: Callable[[Any, set[int] | None], dict[str, str]] | None = None
        if options.trace_statuses:
            from rbt_cli.interop.statuses import snapshot

            self.statuses = snapshot

    def sense(self) -> None:
        """Sense, fire due disturbances (then sense again), and note postconditions that changed."""
        rbt, bb, ctx = self.rbt, self.bb, self.ctx
        rbt.sense()
        fired = self.disturber.due(bb.time, bb.conditions)
        for d in fired:
            self.world.disturb(d)
            detail = {
                "action": d.kind,
                "object": d.object,
                "to": list(d.to) if d.to else None,
                "label": d.label,
            }
            ctx.events.append(Event("disturbance", detail=detail))
        if fired:
            rbt.sense()
        for k in self.post_keys:
            v = bb.conditions.get(k, False)
            if k in self.previous_post and self.previous_post[k] != v:
                ctx.events.append(Event("postcondition", detail={"condition": k, "value": v}))
            self.previous_post[k] = v

    def account(self, events: list[Event]) -> None:
        """Update the load order, preemption counts and subtask start/end times from a tick's events."""
        bb = self.bb
        for e in events:
            if e.kind == "loaded":
                self.order.append(e.detail["object"])
                s = self.summaries[e.subtask]
                s.loads += 1
                if s.start is None:
                    s.start = bb.time
            elif e.kind == "preempted":
                self.preemptions += 1
                self.summaries[e.subtask].preemptions += 1
        if any(e.kind == "postcondition" for e in events):
            for st in self.ctx.subtasks:  # a subtask ends (again) when its postconditions come to hold
                s = self.summaries[st.name]
                done = s.start is not None and st.done(bb.conditions)
                if done and (s.end is None or s.loads > s.ends):
                    s.end, s.ends = bb.time, s.loads

    def judge(self, tick: int, status: Status, events: list[Event]) -> bool:
        """Decide whether the run ends at this tick (goal, deadlock, failure); handle retries."""
        ctx = self.ctx
        if status == Status.SUCCESS:
            events.append(Event("goal"))
            self.outcome, self.message = "goal", f"goal reached after {tick} ticks"
            return True
        if status == Status.FAILURE:
            failed = ctx.loaded
            if failed is not None and failed.retries_left > 0:
                failed.retries_left -= 1
                ctx.force_reload = True
                detail = {"reason": ctx.last_failure, "retries_left": failed.retries_left}
                events.append(Event("retry", failed.name, detail))
            else:
                name = failed.name if failed else "the tree"
                self.message = f"subtask '{name}' failed: {ctx.last_failure or 'a subtree returned FAILURE'}"
                events.append(Event("failed", failed.name if failed else "", {"reason": ctx.last_failure}))
                self.outcome = "failed"
                return True
        deadlock = next((e for e in events if e.kind == "deadlock"), None)
        if deadlock is not None:
            unmet = deadlock.detail["unmet"]
            parts = [f"'{n}' needs {', '.join(repr(u) for u in us)}" for n, us in unmet.items() if us]
            self.outcome = "deadlock"
            self.message = "deadlock: no subtask is active and the goal is not reached" + (
                "; " + "; ".join(parts) if parts else ""
            )
            return True
        return False

    def run(
        self,
        write: Callable[[TickRecord], None],
        on_tick: Callable[[TickRecord, Rbt], None] | None,
        snapshot: Callable[[str], None],
    ) -> int:
        """Tick until the run ends; return the number of ticks."""
        rbt, ctx, bb, perf = self.rbt, self.ctx, self.bb, time.perf_counter_ns
        tick = 0
        try:
            while True:
                tick += 1
                self.sense()
                visited: set[int] | None = None
                t0 = perf()
                if self.statuses is None:
                    status = rbt.tick()
                else:  # collecting visited nodes costs a little tick time; only with --trace-statuses
                    status, visited = rbt.tick_visiting()
                dt = perf() - t0
                self.tick_ns.append(dt)
                events, ctx.events = ctx.events, []
                self.account(events)
                ended = self.judge(tick, status, events)
                loaded = ctx.loaded.name if ctx.loaded else None
                rec = TickRecord(
                    tick, round(bb.time, 6), status.value, loaded, dict(bb.priorities),
                    [e.as_dict() for e in events], ctx.nodes, dt,
                    self.statuses(rbt.root, visited) if self.statuses else None,
                )  # fmt: skip
                self.records.append(rec)
                write(rec)
                if on_tick is not None:
                    on_tick(rec, rbt)
                if any(e.kind in ("loaded", "preempted", "disturbance") for e in events):
                    snapshot(f"tick{tick:05d}")
                if ended:
                    break
                if tick >= self.max_ticks or bb.time >= self.max_time:
                    self.outcome = "budget"
                    self.message = (
                        f"budget exhausted after {tick} ticks ({bb.time:.1f} s of sim time) "
                        "without reaching the goal"
                    )
                    break
                t1 = time.perf_counter()
                self.world.step()
                self.physics_s += time.perf_counter() - t1
        except KeyboardInterrupt:
            rbt.stop()
            self.world.halt()
            self.outcome, self.message = "interrupted", f"interrupted at tick {tick}"
            return len(self.records)  # the interrupted tick left no record
        return tick


def _write_snapshot(world: World, folder: Path, label: str, retreat_ticks: int = 90) -> None:
    """``folder/label.png`` if the world renders (the simulator does). Before the final picture the
    hand is lifted off the last box (the world's retreat skill, at most ``retreat_ticks``), so the
    picture shows every box."""
    render = getattr(world, "render", None)
    if render is None:
        return
    if label == "final" and hasattr(world, "retreat"):
        from rbt_cli.world import SkillState

        skill = world.retreat()
        skill.start()
        for _ in range(retreat_ticks):
            if skill.poll().state is not SkillState.RUNNING:
                break
            world.step()
    render(folder / f"{label}.png")


def _loop(
    scenario: Scenario,
    options: RunOptions,
    world: World,
    rbt: Rbt,
    write: Callable[[TickRecord], None],
    on_tick: Callable[[TickRecord, Rbt], None] | None,
    on_event: Callable[[str, World], None] | None,
) -> RunResult:
    loop = _Loop(scenario, options, world, rbt)
    wall0 = time.perf_counter()

    def snapshot(label: str) -> None:
        if on_event is None and options.snapshots is None:
            return
        t = time.perf_counter()
        if options.snapshots is not None:
            _write_snapshot(world, options.snapshots, label)
        if on_event is not None:
            on_event(label, world)
        loop.render_s += time.perf_counter() - t  # left out of wall time and the real-time factor

    snapshot("initial")
    ticks = loop.run(write, on_tick, snapshot)
    if loop.outcome != "interrupted":  # after Ctrl-C: no more motion, no more rendering
        snapshot("final")
    wall = time.perf_counter() - wall0 - loop.render_s
    # "Nodes" of a run: the whole executable tree, counted at every tick after the first load (a
    # baseline BT loads nothing: every tick counts).
    records = loop.records
    first = 0 if not rbt.reconfigurable else next((i for i, r in enumerate(records) if r.loaded), None)
    counted = ([r.nodes for r in records[first:]] if first is not None else []) or [rbt.ctx.nodes]
    obs = world.sense()
    boxes = {
        n: {"position": [round(v, 4) for v in p], "placed": bool(obs.placed.get(n))}
        for n, p in world.positions().items()
    }
    stats = getattr(world, "stats", None)  # the simulator's time breakdown, if the world keeps one
    return RunResult(
        scenario=str(scenario.path),
        mode=options.mode,
        outcome=loop.outcome,
        message=loop.message,
        ticks=ticks,
        records=records,
        order=loop.order,
        preemptions=loop.preemptions,
        nodes_min=min(counted),
        nodes_max=max(counted),
        tick_ns=loop.tick_ns,
        instantiation_ns=rbt.ctx.instantiation_ns,
        sim_time_s=rbt.bb.time,
        wall_time_s=wall,
        physics_s=loop.physics_s,
        render_s=loop.render_s,
        subtasks=list(loop.summaries.values()),
        boxes=boxes,
        world_stats=stats.as_dict() if stats is not None else {},
    )
