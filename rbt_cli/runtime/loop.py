"""The tick loop. It only sequences: sense -> tick -> account -> decide -> observe -> step.

Sense: read the world into the blackboard, fire due disturbances (then sense again), note
postconditions that changed. Tick: the tree, timed (``tick_ns`` is the tree alone). Account: load
order, preemptions, subtask start and end times. Decide: :func:`rbt_cli.runtime.outcome.decide`.
Observe: hand the tick's record to every observer. Step: advance the world one tick. Ctrl-C, SIGTERM
and SIGHUP halt the tree and the arm and end the run as interrupted (at a tick boundary).
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from py_trees.common import Status

from rbt_cli.errors import Abort, Problem, RbtError, RunError, UsageError
from rbt_cli.events import Event, EventKind, FailureReason, Outcome
from rbt_cli.files import overwrites, plugin_code
from rbt_cli.host import PluginHost, faults
from rbt_cli.host.faults import FAULTS
from rbt_cli.ltm.model import LtmIndex
from rbt_cli.runtime import outcome
from rbt_cli.runtime.disturber import Disturber
from rbt_cli.runtime.observers import Observer, SnapshotWriter
from rbt_cli.runtime.progress import ProgressWatch
from rbt_cli.runtime.records import RunResult, SubtaskSummary, TickRecord
from rbt_cli.runtime.trace import TraceWriter
from rbt_cli.scenario.check import CompiledScenario, compile_scenario
from rbt_cli.scenario.model import Scenario
from rbt_cli.tree.rbt import Rbt
from rbt_cli.tree.registry import Registry
from rbt_cli.tree.spec import PreemptionPolicyName
from rbt_cli.worlds.base import Films, Observation, Renders, ReportsTimes, World


@dataclass(frozen=True)
class RunOptions:
    max_ticks: int | None = None
    max_sim_time: float | None = None
    trace: Path | None = None
    snapshots: Path | None = None  # write PNGs of the scene here: initial, final, one per event
    video: Path | None = None  # film the run here: FILE.gif or FILE.mp4, in a world that films (sim)
    video_fps: float = 10.0  # video frames per sim second
    video_size: tuple[int, int] = (640, 480)
    trace_statuses: bool = False  # record every visited node's status in each TickRecord
    preemption: PreemptionPolicyName | None = None  # override the scenario's policy
    window: bool = False  # open the world in a window (rbt run --gui), if its kind has one


def open_world(scenario: Scenario, registry: Registry, *, window: bool = False) -> World:
    """Open a world of the scenario's kind (``window``: one that shows itself, ``rbt run --gui``); its
    configuration errors point into the scenario's ``world``."""
    kind = registry.world_kind(scenario.kind)
    kind.require()  # bad usage on this machine: not a problem of the scenario's world
    opener = kind.open
    if window:
        if kind.open_window is None:
            raise RunError(f"the {kind.name} world has no window (--gui): run it with --mode sim")
        opener = kind.open_window
    try:
        return opener(scenario.world)
    except RunError:
        raise
    except RbtError as e:
        shown = str(scenario.path)
        problems = [
            Problem(p.file or shown, p.node, f"world.{p.path}" if p.path else "world", p.message)
            for p in e.problems
        ]
        raise RunError(problems) from None


def run_scenario(
    scenario: Scenario,
    index: LtmIndex,
    registry: Registry,
    options: RunOptions = RunOptions(),
    *,
    world: World | None = None,
    observers: Sequence[Observer] = (),
) -> RunResult:
    """Compile ``scenario`` (built in code, or loaded) and run it: :func:`run_compiled`. With
    ``options.preemption``, that policy in place of the scenario's."""
    if options.preemption is not None:
        policy = replace(scenario.preemption, policy=options.preemption)
        scenario = replace(scenario, preemption=policy)
    compiled = compile_scenario(scenario, index, registry)
    return run_compiled(compiled, replace(options, preemption=None), world=world, observers=observers)


def run_compiled(
    compiled: CompiledScenario,
    options: RunOptions = RunOptions(),
    *,
    world: World | None = None,
    observers: Sequence[Observer] = (),
) -> RunResult:
    """Run a compiled scenario to its end and return the result; it takes the compiled tree (an RBT
    runs once). ``world``: run in this world (it is closed afterwards); default: open one of the
    scenario's kind. ``observers`` see every tick record. ``options.preemption`` must be None here: a
    policy is compiled into the tree (``check_scenario(..., preemption=...)``)."""
    if options.preemption is not None and options.preemption != compiled.scenario.preemption.policy:
        raise ValueError("the preemption policy is compiled into the tree: give it to check_scenario")
    scenario, registry, rbt = compiled.scenario, compiled.registry, compiled.rbt
    for option, path in (("--trace", options.trace), ("--video", options.video)):
        if path is not None:
            _refuse_input(option, path, scenario, registry)
    _refuse_shared(options)
    if world is None:
        world = open_world(scenario, registry, window=options.window)
    watchers = list(observers)
    loop: _Loop | None = None
    try:
        _refuse_pictures(options, world, scenario.kind)
        rbt.attach(world)
        if options.trace is not None:
            plans = {st.name: st.plan for st in rbt.subtasks}
            watchers.insert(0, TraceWriter(options.trace, rbt.plan.root, plans))
        if options.snapshots is not None:
            watchers.insert(0, SnapshotWriter(world, options.snapshots))
        if options.video is not None:
            from rbt_cli.runtime.video import VideoWriter

            width, height = options.video_size
            watchers.insert(
                0, VideoWriter(world, options.video, fps=options.video_fps, width=width, height=height)
            )
        loop = _Loop(scenario, options, world, rbt, watchers, registry)
        return loop.run()
    finally:
        for w in watchers:
            w.close()
        if loop is None or not loop.closed:  # the loop closes it before the summary (its fault counts)
            _close_quietly(world, registry)


def _refuse_shared(options: RunOptions) -> None:
    """Two outputs of one run on one path: the second would destroy the first (a trace under a video)."""
    given = [(o, p) for o, p in (("--trace", options.trace), ("--video", options.video),
                                 ("--snapshots", options.snapshots)) if p is not None]  # fmt: skip
    for i, (option, path) in enumerate(given):
        for other, there in given[i + 1 :]:
            if Path(path).resolve() == Path(there).resolve():
                raise UsageError(f"{option} and {other} are the same path '{path}': give each its own")


def _refuse_pictures(options: RunOptions, world: World, kind: str) -> None:
    """--snapshots or --video from a world that draws nothing would write nothing: said before the run."""
    for option, wanted, can in (
        ("--snapshots", options.snapshots, isinstance(world, Renders)),
        ("--video", options.video, isinstance(world, Films)),
    ):
        if wanted is not None and not can:
            raise UsageError(
                f"{option}: the {kind} world draws no pictures; nothing would be written",
                hint="run it in a world that does (--mode sim)",
            )


def _close_quietly(world: World, registry: Registry) -> None:
    """Close ``world`` on the way out of an error: a plugin's fault in close() must not hide that
    error (rbt's own exceptions still go on up)."""
    try:
        world.close()
    except BaseException as e:
        if faults.classify(e, registry.host, 0) is None:
            raise


def _refuse_input(option: str, path: Path, scenario: Scenario, registry: Registry) -> None:
    """An output file must not be the scenario, a file of its LTMs or a plugin's code (a typo would
    overwrite them)."""
    harm = overwrites(path, [scenario.path, *scenario.ltm, *plugin_code(registry.host.files)])
    if harm is not None:
        raise RunError(Problem(str(path), message=f"{option} {harm}"))


class _Loop:
    """One run's tick loop and its bookkeeping (see the module docstring)."""

    def __init__(
        self,
        scenario: Scenario,
        options: RunOptions,
        world: World,
        rbt: Rbt,
        observers: list[Observer],
        registry: Registry,
    ) -> None:
        self.scenario, self.world, self.rbt, self.bb = scenario, world, rbt, rbt.bb
        self.observers = observers
        self.registry = registry
        named = registry.priorities.get(scenario.priority)
        self.priority_provider = named.provider if named is not None and named.provider != "built-in" else ""
        self.trace_statuses = options.trace_statuses
        self.budget = outcome.Budget(
            options.max_ticks or scenario.budget.ticks, options.max_sim_time or scenario.budget.sim_time_s
        )
        self.disturber = Disturber(scenario.disturbances)
        self.progress = ProgressWatch(rbt.subtasks)
        self.failures_seen = 0
        self.summaries = {st.name: SubtaskSummary(st.name, st.spec.bound_object) for st in rbt.subtasks}
        self.retries = {st.name: st.spec.retries for st in rbt.subtasks}
        self.post_keys = sorted({k for st in rbt.subtasks for k in st.post})
        self.previous_post: dict[str, bool] = {}
        self.records: list[TickRecord] = []
        self.order: list[str] = []
        self.tick_ns: list[int] = []
        self.preemptions = 0
        self.verdict = outcome.Verdict()  # no outcome yet
        self.step_s = 0.0
        self.signum: int | None = None  # the signal that interrupted the run
        #: faults of plugin code after the first (halting, closing, sensing at the end): said in the
        #: message, never raised; the first fault is the run's outcome
        self.notes: list[str] = []
        self.closed = False  # the world is closed
        self.first: tuple[str, str, str] = ("", "", "")  # the first fault: plugin, hook, text

    # -- the phases of a tick -----------------------------------------------------------------------
    def sense(self) -> Observation:
        """Sense, fire due disturbances (then sense again), and note postconditions that changed."""
        rbt, bb = self.rbt, self.bb
        obs = rbt.sense()
        fired = self.disturber.due(bb.time, bb.conditions)
        for d in fired:
            self.world.disturb(d)
            detail: dict[str, Any] = {
                "action": d.kind,
                "object": d.object,
                "to": list(d.to) if d.to else None,
                "label": d.label,
            }
            if d.kind == "remove":  # its subtasks no longer count toward the goal (SPEC §5)
                detail["dropped"] = rbt.drop_object(d.object)
            self.progress.disturbed(d.object)
            rbt.add_event(Event(EventKind.DISTURBANCE, detail=detail))
        if fired:
            obs = rbt.sense()
        rbt.ctx.waiting = self.disturber.spawn_pending
        for k in self.post_keys:
            v = bb.conditions.get(k, False)
            if k in self.previous_post and self.previous_post[k] != v:
                rbt.add_event(Event(EventKind.POSTCONDITION, detail={"condition": k, "value": v}))
            self.previous_post[k] = v
        return obs

    def account(self, events: list[Event]) -> None:
        """Update the load order, preemption counts and subtask start/end times from a tick's events."""
        now = self.bb.time
        for e in events:
            if e.kind is EventKind.LOADED:
                self.order.append(e.detail["object"])
                s = self.summaries[e.subtask]
                s.loads += 1
                if s.start is None:
                    s.start = now
            elif e.kind is EventKind.PREEMPTED:
                self.preemptions += 1
                self.summaries[e.subtask].preemptions += 1
        if any(e.kind is EventKind.POSTCONDITION for e in events):
            for st in self.rbt.subtasks:  # a subtask ends (again) when its postconditions come to hold
                s = self.summaries[st.name]
                if (
                    s.start is not None
                    and st.done(self.bb.conditions)
                    and (s.end is None or s.loads > s.ends)
                ):
                    s.end, s.ends = now, s.loads

    def decide(self, tick: int, status: Status, events: list[Event]) -> outcome.Verdict:
        rbt, ctx = self.rbt, self.rbt.ctx
        loaded = rbt.loaded.name if rbt.loaded is not None else None
        failure, code = rbt.last_failure
        new_failure = failure if ctx.failures != self.failures_seen else ""
        self.failures_seen = ctx.failures
        starts, ctx.starts = ctx.starts, []
        bb = self.bb
        stall = self.progress.update(
            loaded, starts, new_failure, bb.conditions, bb.values, bb.time, rbt.loaded_succeeded
        )
        verdict = outcome.decide(
            outcome.TickResult(
                tick, self.bb.time, status, tuple(events), loaded,
                self.retries.get(loaded, 0) if loaded else 0, failure, code,
                stall.message if stall is not None else "",
            ),
            self.budget,
        )  # fmt: skip
        if verdict.retry and loaded is not None:
            self.retries[loaded] -= 1
            rbt.retry()
        events.extend(verdict.events)
        return verdict

    # -- the loop -----------------------------------------------------------------------------------
    def run(self) -> RunResult:
        wall0 = time.perf_counter()  # before the observers start: a first video frame's time is theirs
        for o in self.observers:
            self._after(o.started, self.scenario)
        ticks = self._ticks()
        for o in self.observers:
            self._after(o.ending, self.verdict.outcome or Outcome.INTERRUPTED)
        observers_s = sum(o.seconds for o in self.observers)  # pictures, videos, pacing: not the run's
        wall = time.perf_counter() - wall0 - observers_s
        result = self._result(ticks, wall, observers_s)
        self.closed = True  # closed here, before the summary: a plugin's fault in close() is in it
        self._after(self.world.close)
        if self.notes:
            result.outcome, result.message, result.reason = self._with_notes()
        for o in self.observers:
            self._after(o.finished, result)
        return result

    def _after(self, call: Callable[..., Any], *args: Any) -> Any:
        """``call(*args)`` outside the tick body (observers, halting, closing): a plugin's fault there
        is noted (the first fault stays the run's outcome); anything else is rbt's and goes on up."""
        try:
            return call(*args)
        except BaseException as e:
            fault = faults.classify(e, self.registry.host, len(self.records), self.priority_provider)
            if fault is None:
                raise
            if (fault.plugin, fault.hook, fault.text) != self.first:  # the same fault again: said once
                self.notes.append(fault.untimed)
            return None

    def _with_notes(self) -> tuple[Outcome, str, FailureReason | None]:
        """The outcome with the faults noted after it: a run that reached its goal and then had a
        plugin fault (its world's close() raised) fails as the plugin's (exit 1), saying both."""
        v = self.verdict
        notes = "; ".join(self.notes)
        if v.outcome is Outcome.GOAL:
            return Outcome.FAILED, f"{notes} (after the run: {v.message})", FailureReason.PLUGIN
        return v.outcome or Outcome.BUDGET, f"{v.message}; then {notes}", v.reason

    def _halt(self) -> None:
        """Halt the tree (leaves terminate, skills cancel) and the arm; a plugin's fault is noted."""
        self._after(self.rbt.stop)
        self._after(self.world.halt)

    def _ticks(self) -> int:
        """Tick until the run ends; return the number of ticks. Ctrl-C is taken between ticks, so a
        tick is either recorded and seen by every observer, or not run at all. A second Ctrl-C while a
        plugin's code does not return abandons it (an :class:`~rbt_cli.errors.Abort`)."""
        stop = _Interrupt(self.registry.host)
        with stop:
            try:
                self._loop(stop)
            except Abort as e:  # a second signal: stop now, whatever was running
                self._abandoned(e)
            except KeyboardInterrupt:  # outside the main thread no handler can be installed: Python's own
                pass
            if self.verdict.outcome is None:  # stopped by a signal, not by the run's own end
                try:
                    self._halt()
                except Abort as e:
                    self._abandoned(e)
        if self.verdict.outcome is None:
            self.signum = stop.signum or signal.SIGINT
            by = "" if self.signum == signal.SIGINT else f" by {signal.Signals(self.signum).name}"
            message = f"interrupted{by} after tick {len(self.records)}"  # the cut tick left no record
            self.verdict = outcome.Verdict(Outcome.INTERRUPTED, message)
        elif stop.requested:  # it came in the last tick: the run ended on its own, the stop is still owed
            self.signum = stop.signum
        return len(self.records)  # an interrupted tick left no record

    def _abandoned(self, e: Abort) -> None:
        leaf = faults.leaf_of(e)
        plugin, hook = self.registry.host.frame(e)
        what = f"plugin leaf '{leaf}'" if leaf else f"plugin '{plugin}' in {hook}" if plugin else "the tick"
        said = f"stopping now: {what} did not return"
        self.notes.append(said)
        with contextlib.suppress(Exception):
            print(said, file=sys.stderr, flush=True)

    def _loop(self, stop: _Interrupt) -> None:
        tick = 0
        while not stop.requested:
            tick += 1
            try:
                if self._tick(tick):
                    return
            except FAULTS as e:  # plugin code raised: its fault, reported as such; anything else is ours
                fault = faults.classify(e, self.registry.host, tick, self.priority_provider)
                if fault is None:
                    raise
                self.verdict = outcome.Verdict(Outcome.FAILED, fault.message, FailureReason.PLUGIN)
                self.first = (fault.plugin, fault.hook, fault.text)
                self._halt()  # a fault of its own here is noted: the first fault is the outcome
                return

    def _tick(self, tick: int) -> bool:
        """One tick; True when the run ends with it."""
        rbt, perf, observers = self.rbt, time.perf_counter_ns, self.observers
        obs = self.sense()
        visited: set[int] | None = None
        t0 = perf()
        if not self.trace_statuses:
            status = rbt.tick()
        else:  # collecting visited nodes costs a little tick time; only with --trace-statuses
            status, visited = rbt.tick_visiting()
        dt = perf() - t0
        self.tick_ns.append(dt)
        events = rbt.take_events()
        self.account(events)
        verdict = self.decide(tick, status, events)
        loaded = rbt.loaded.name if rbt.loaded is not None else None
        rec = TickRecord(
            tick, round(self.bb.time, 6), status.value, loaded, dict(self.bb.priorities),
            list(events), rbt.nodes, dt,
            rbt.statuses(visited) if self.trace_statuses else None, obs,
        )  # fmt: skip
        for o in observers:
            o.ticked(rec)
        # the observation is for the observers of this tick: kept, a long run's records would
        # hold every pose of every tick (and the garbage collector would walk them all)
        self.records.append(replace(rec, observation=None))
        if verdict.outcome is not None:
            self.verdict = verdict
            return True
        t1 = time.perf_counter()
        self.world.step()
        self.step_s += time.perf_counter() - t1
        return False

    def _result(self, ticks: int, wall: float, observers_s: float) -> RunResult:
        rbt, world, records = self.rbt, self.world, self.records
        # "Nodes" of a run: the whole executable tree, counted at every tick after the first load (a
        # baseline BT loads nothing: every tick counts).
        first = 0 if not rbt.reconfigurable else next((i for i, r in enumerate(records) if r.loaded), None)
        counted = ([r.nodes for r in records[first:]] if first is not None else []) or [rbt.nodes]
        # sensed as every tick is, plugins' sensed conditions too; a plugin's fault is noted, the
        # summary kept (the goals as last sensed)
        obs = self._after(rbt.sense)
        for st in rbt.subtasks:
            self.summaries[st.name].goal = {k: bool(self.bb.conditions.get(k)) for k in st.post}
        states = obs.objects if obs is not None else {}
        summary = self.registry.world_kind(self.scenario.kind).summary
        extra = self._after(summary, obs) if summary is not None and obs is not None else None
        objects = {
            n: {
                "position": [round(v, 4) for v in s.position] if s.present else None,
                "orientation": [round(v, 4) for v in s.orientation] if s.present else None,
                "present": s.present,
            }
            for n, s in states.items()
        }
        stats = self._after(world.time_breakdown) if isinstance(world, ReportsTimes) else {}
        verdict = self.verdict
        return RunResult(
            scenario=str(self.scenario.path),
            mode=self.scenario.kind,
            outcome=verdict.outcome or Outcome.BUDGET,
            message=verdict.message,
            ticks=ticks,
            records=records,
            order=self.order,
            preemptions=self.preemptions,
            nodes_min=min(counted),
            nodes_max=max(counted),
            tick_ns=self.tick_ns,
            instantiation_ns=rbt.instantiation_ns,
            sim_time_s=self.bb.time,
            wall_time_s=wall,
            step_s=self.step_s,
            observers_s=observers_s,
            subtasks=list(self.summaries.values()),
            reason=verdict.reason,
            extra=dict(extra) if isinstance(extra, Mapping) else {},
            objects=objects,
            signal=self.signum,
            unfired=[
                {"action": d.kind, "object": d.object, "label": d.label} for d in self.disturber.pending
            ],
            world_stats=stats if isinstance(stats, dict) else {},
        )


#: The signals that end a run as Ctrl-C does: halted, flushed, summarised; exit 128 + the signal.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


#: how long the tick may go on after a stop signal before rbt says it waits (and how to stop now)
GRACE_S = 1.0


class _Interrupt:
    """Ctrl-C, SIGTERM or SIGHUP during a run, taken at the next tick boundary: inside the block, the
    signal sets ``requested`` (and ``signum``) instead of ending the process (in the main thread;
    elsewhere Python's KeyboardInterrupt stays, and a process that ignores a signal goes on ignoring
    it: a sweep's workers ignore SIGINT so that their parent alone stops the sweep).

    A tick that has not ended :data:`GRACE_S` after the signal (a plugin leaf that blocks) makes it say
    so on stderr (a SIGALRM, set only then: no thread watches the loop); a second signal raises
    :class:`~rbt_cli.errors.Abort` where the code is, which no guard of plugin code catches."""

    def __init__(self, host: PluginHost) -> None:
        self.host = host  # told of every signal: a KeyboardInterrupt after one is the user's
        self.requested = False
        self.signum: int | None = None
        self._previous: dict[int, Any] = {}
        self._alarm: Any = None  # the SIGALRM handler before ours, once ours is set
        self._done = False

    def __enter__(self) -> _Interrupt:
        if threading.current_thread() is threading.main_thread():
            for sig in STOP_SIGNALS:
                if signal.getsignal(sig) is not signal.SIG_IGN:
                    self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum: int, frame: Any) -> None:
        self.host.note_signal(signum)
        if self.requested:  # again: stop now
            raise Abort
        self.requested = True
        self.signum = signum
        if hasattr(signal, "setitimer") and self._alarm is None:
            self._alarm = signal.signal(signal.SIGALRM, self._late)
            signal.setitimer(signal.ITIMER_REAL, GRACE_S)

    def _late(self, signum: int, frame: Any) -> None:
        if not self._done:
            with contextlib.suppress(Exception):
                print("stopping at the end of this tick (again to stop now)", file=sys.stderr, flush=True)

    def __exit__(self, *exc: object) -> None:
        self._done = True
        if self._alarm is not None:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, self._alarm)
        for sig, previous in self._previous.items():
            signal.signal(sig, previous)
