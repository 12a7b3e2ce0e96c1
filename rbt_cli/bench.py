"""``rbt bench``: the paper's Table I measured on this machine, RBT beside the standard BT, and how both
scale with the number of objects. Orchestration only; returns plain data (rendering is the command's).

Protocols (``mode``):

* ``instant`` -- the paper's: every action succeeds at once and the execution time is the sum of the
  tree's tick times (``rbt_cli.run``'s ``tick_ns``: the tree tick alone, sensing excluded) until the
  goal is reached. The RBT needs 2N+1 ticks (load, sort, load, sort, ..., goal); the BT of either case
  reaches its goal in its first tick, because every action succeeds inside that tick.
* ``sim`` -- the same trees driving the pybullet Panda. Still only tick compute time is summed (physics
  excluded, the paper's definition), over every tick until the goal or the budget; success and sim time
  are reported beside it.

Every repetition builds a fresh tree and world (``run_scenario``), after one untimed warm-up run per
configuration. Repetitions of the configurations compared with each other (same number
of objects) are interleaved, so a slow phase of the machine hits all of them alike. Timing is always
measured sequentially in this process; only ``seeds`` runs (success rates) go to worker processes.

Scenarios are built here, not read from files: N boxes on a grid on the table inside the Panda's reach
(the paper's layout of ``scenarios/case1.json`` for N = 3), targets in a storage area to the robot's
right, one subtask ``sort <box>`` per box with the sort-box template. Case 1 chains preconditions (box k
needs every earlier box placed); case 2 has none. Above :data:`SIM_MAX_BOXES` the grid is denser than
the boxes are wide, which only the kinematic instant world tolerates.

Limits: the case-2 BT has N! stumps and is built only while the Instantiator accepts it (NODE_LIMIT;
N <= 6); case 1 is swept up to :data:`CASE1_MAX_BOXES` objects, because its chained preconditions hold
N(N-1)/2 condition leaves and the Emphasizer checks them every tick, so beyond that the sweep measures
the precondition encoding rather than the tree.
"""

from __future__ import annotations

import gc
import math
import os
import platform
import statistics
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Literal

from rbt_cli.errors import InstantiationError, LtmError, Problem, RunError, UsageError
from rbt_cli.ltm.model import LtmIndex
from rbt_cli.run import Mode, RunOptions, RunResult, run_scenario
from rbt_cli.scenario import COLORS
from rbt_cli.scenario_model import Budget, Scenario, Stimulus, SubtaskSpec
from rbt_cli.sim.layout import DEFAULT_REGION, random_layout
from rbt_cli.tree import baselines
from rbt_cli.tree.baselines import Case
from rbt_cli.tree.blackboard import placed_key
from rbt_cli.tree.instantiate import NODE_LIMIT, Instantiator
from rbt_cli.world import ObjectConfig, Vec3, WorldConfig

Method = Literal["RBT", "BT"]
METHODS: tuple[Method, ...] = ("RBT", "BT")
CASES: tuple[Case, ...] = (1, 2)

#: Table I of the paper: (method, case) -> (# nodes as printed, min, max, execution time in ms).
PAPER: dict[tuple[Method, Case], tuple[str, int, int, float]] = {
    ("RBT", 1): ("19–22", 19, 22, 507.04),
    ("BT", 1): ("27", 27, 27, 503.24),
    ("RBT", 2): ("19", 19, 19, 505.17),
    ("BT", 2): ("151", 151, 151, 819.78),
}
PAPER_BOXES = len(baselines.PAPER_BOXES)

#: Case 1's chained preconditions grow as N(N-1)/2 leaves: swept up to this many objects.
CASE1_MAX_BOXES = 100
#: Default repetitions: instant runs are milliseconds, sim runs about a second of wall time each.
DEFAULT_REPEAT: dict[str, int] = {"instant": 100, "sim": 5}
#: With the default repeat, a configuration whose runs are slow gets at most this many seconds of
#: repetitions (but never fewer than MIN_REPEAT); an explicit --repeat is always honoured.
TIME_BUDGET_S = 4.0
MIN_REPEAT = 5

# The scene (world coordinates, metres; the robot base at the origin, +x over the table): boxes on the
# table in front of the robot, targets on the storage plate to its right, as in scenarios/*.json.
BOX_SIZE = 0.05
ON_TABLE = BOX_SIZE / 2
ON_STORAGE = 0.01 + BOX_SIZE / 2
TABLE_REGION = (DEFAULT_REGION.low, DEFAULT_REGION.high)  # the scenarios' region for random poses
STORAGE_REGION = ((0.30, -0.42), (0.60, -0.30))
GRIPPER_START: Vec3 = (0.3, 0.0, 0.45)
#: The paper's layout, as in scenarios/case1.json and case2.json: name -> (position, target, colour).
PAPER_LAYOUT: dict[str, tuple[Vec3, Vec3, str]] = {
    "b_box": ((0.58, 0.06, ON_TABLE), (0.40, -0.38, ON_STORAGE), "blue"),
    "g_box": ((0.42, -0.02, ON_TABLE), (0.50, -0.38, ON_STORAGE), "green"),
    "r_box": ((0.55, 0.22, ON_TABLE), (0.60, -0.38, ON_STORAGE), "red"),
}
PALETTE = ("blue", "green", "red", "yellow", "orange", "purple", "cyan", "magenta", "white", "black")
#: Boxes 10 cm apart on the table and targets 7.5 cm apart fit the sim up to this many boxes.
SIM_MAX_BOXES = 6
SIM_SPACING = 0.10


# -- scenes and scenarios ----------------------------------------------------------------------------------


def _grid(region: tuple[tuple[float, float], tuple[float, float]], n: int, z: float) -> list[Vec3]:
    """``n`` points on a grid spanning ``region``, rows along y, filled row by row."""
    (x0, y0), (x1, y1) = region
    w, h = x1 - x0, y1 - y0
    cols = max(1, math.ceil(math.sqrt(n * w / h)))
    rows = max(1, math.ceil(n / cols))
    xs = [x0 + w / 2] if cols == 1 else [x0 + w * i / (cols - 1) for i in range(cols)]
    ys = [y0 + h / 2] if rows == 1 else [y0 + h * j / (rows - 1) for j in range(rows)]
    return [(round(xs[k % cols], 4), round(ys[k // cols], 4), z) for k in range(n)]


def layout(n: int, seed: int | None = None) -> tuple[ObjectConfig, ...]:
    """The boxes of an N-object bench scene.

    ``seed=None``: the paper's layout for N = 3, else a grid on the table; targets on a grid in the
    storage area (the paper's for N = 3). With a ``seed``, positions are drawn at random on the table
    (the targets stay), for success-rate sweeps: for 3 boxes, the layout ``rbt run
    scenarios/case2.json --seed SEED`` uses.
    """
    names = baselines.box_names(n)
    if n == PAPER_BOXES:
        targets = [PAPER_LAYOUT[o][1] for o in names]
        positions = [PAPER_LAYOUT[o][0] for o in names]
        colours = [PAPER_LAYOUT[o][2] for o in names]
    else:
        targets = _grid(STORAGE_REGION, n, ON_STORAGE)
        positions = _grid(TABLE_REGION, n, ON_TABLE)
        colours = [PALETTE[i % len(PALETTE)] for i in range(n)]
    if seed is not None:  # the same draw as `rbt run scenarios/case2.json --seed SEED` for 3 boxes
        try:
            poses = random_layout(DEFAULT_REGION, names, seed, min_separation=SIM_SPACING)
        except ValueError as e:
            raise UsageError(f"cannot scatter {n} boxes for seed {seed}: {e}") from None
        positions = [poses[o].position for o in names]
    return tuple(
        ObjectConfig(o, COLORS[c], p, t, size=BOX_SIZE)
        for o, p, t, c in zip(names, positions, targets, colours, strict=True)
    )


def task_of(method: Method, case: Case) -> str:
    """The LTM task a method runs: the generic RBT, or the case's baseline BT."""
    return "rbt_root" if method == "RBT" else baselines.root_name(case)


def scenario(
    method: Method, case: Case, n: int, *, mode: Mode = "instant", seed: int | None = None
) -> Scenario:
    """The bench scenario: ``n`` boxes, one ``sort <box>`` subtask each (sort-box template, stimulus =
    gripper distance, thresholds 0.05 m and 1 m); case 1 chains preconditions, case 2 has none.

    The BT runs the same subtasks: it ignores their priorities, but ``goal reached`` is their
    postconditions. The sim budget is 20 s of sim time per box plus 20 s (the RBT needs about 4 s a box).
    """
    objects = layout(n, seed)
    names = [o.name for o in objects]
    subtasks = tuple(
        SubtaskSpec(
            name=f"sort {o}",
            template=baselines.TEMPLATE,
            bindings=((baselines.PARAM, o),),
            pre=tuple(placed_key(p) for p in names[:k]) if case == 1 else (),
            post=(placed_key(o),),
            stimulus=Stimulus("gripper_distance", o, 0.05, 1.0),
        )
        for k, o in enumerate(names)
    )
    world = WorldConfig(objects=objects, gripper_start=GRIPPER_START, seed=seed or 0)
    budget = (
        Budget(ticks=max(20_000, 4 * n + 10), sim_time_s=20.0 * n + 20.0)
        if mode == "sim"
        else Budget(ticks=max(20_000, 4 * n + 10))
    )
    label = f"{method.lower()}-case{case}-{n}-boxes" + (f"-seed{seed}" if seed is not None else "")
    return Scenario(
        path=Path(f"<bench {label}>"),
        name=label,
        ltm=Path("ltm"),
        task=task_of(method, case),
        world=world,
        subtasks=subtasks,
        budget=budget,
        description=f"rbt bench: {method} case {case} with {n} boxes",
    )


# -- the LTM for N objects ---------------------------------------------------------------------------------


def bench_index(ltm: Path, n: int, cases: Iterable[Case]) -> tuple[LtmIndex, dict[Case, str]]:
    """The shipped LTM at ``ltm`` (without its 3-box ``baselines.json``) plus the baselines of
    ``cases`` generated for ``n`` objects, checked by the loader like any LTM.

    Returns the index and, per case whose BT cannot be built, why not (the node limit).
    """
    from rbt_cli.ltm.loader import build_index, open_source

    source = open_source(ltm)
    docs: list[tuple[str, bytes]] = []
    for d in source.documents():
        if Path(d.name).name == baselines.SHIPPED_FILE:
            continue
        if d.data is None:
            raise LtmError([d.problem] if d.problem else [Problem(d.name, message="cannot be read")])
        docs.append((d.name, d.data))
    skipped: dict[Case, str] = {}
    names = baselines.box_names(n)
    for case in cases:
        try:
            docs.append(baselines.document(case, names))
        except InstantiationError as e:
            skipped[case] = "; ".join(p.message for p in e.problems)
    report = build_index(f"{source.name} + generated baselines for {n} objects", docs)
    if report.index is None:
        raise LtmError(report.errors)
    inst = Instantiator(report.index)
    for case in cases:
        if case in skipped:
            continue
        size = inst.size(baselines.root_name(case))
        if size > NODE_LIMIT:
            skipped[case] = (
                f"the instantiated tree would have {size:,} nodes, over the node limit of {NODE_LIMIT:,}"
            )
    return report.index, skipped


# -- results -----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Stats:
    median: float
    p25: float
    p75: float

    @classmethod
    def of(cls, values: Sequence[float]) -> Stats:
        """Median and quartiles (inclusive method: with two values, p25 and p75 are those values)."""
        if len(values) == 1:
            return cls(values[0], values[0], values[0])
        q1, q2, q3 = statistics.quantiles(values, n=4, method="inclusive")
        return cls(q2, q1, q3)

    def as_dict(self, digits: int = 4) -> dict[str, float]:
        return {
            "median": round(self.median, digits),
            "p25": round(self.p25, digits),
            "p75": round(self.p75, digits),
        }


@dataclass
class Row:
    """One measured (or skipped) configuration. :meth:`as_dict` is the JSON result entry."""

    method: Method
    case: Case
    boxes: int
    mode: Mode
    nodes_min: int | None = None
    nodes_max: int | None = None
    ticks: int | None = None
    time_ms: Stats | None = None
    tick_us: Stats | None = None
    repeat: int = 0
    instantiation_ms: float | None = None
    success_rate: float | None = None
    outcomes: dict[str, int] = field(default_factory=dict)
    sim_time_s: float | None = None
    seeds: dict[str, Any] | None = None
    skipped: str | None = None

    @property
    def paper(self) -> dict[str, Any] | None:
        if self.boxes != PAPER_BOXES:
            return None
        text, lo, hi, ms = PAPER[(self.method, self.case)]
        return {"nodes": text, "nodes_min": lo, "nodes_max": hi, "time_ms": ms}

    def as_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "method": self.method,
            "case": self.case,
            "boxes": self.boxes,
            "mode": self.mode,
            "nodes_min": self.nodes_min,
            "nodes_max": self.nodes_max,
            "ticks": self.ticks,
            "time_ms": self.time_ms.as_dict() if self.time_ms else {"median": None, "p25": None, "p75": None},
            "repeat": self.repeat,
            "paper": self.paper,
            "tick_us": self.tick_us.as_dict(3) if self.tick_us else None,
        }
        if self.instantiation_ms is not None:
            out["instantiation_ms"] = round(self.instantiation_ms, 4)
        if self.mode == "sim" and not self.skipped:
            out["success_rate"] = self.success_rate
            out["outcomes"] = self.outcomes
            out["sim_time_s"] = self.sim_time_s
        if self.seeds is not None:
            out["seeds"] = self.seeds
        if self.skipped:
            out["skipped"] = self.skipped
        return out


@dataclass
class BenchReport:
    machine: dict[str, Any]
    rows: list[Row]

    def as_dict(self) -> dict[str, Any]:
        """``{"machine": {...}, "results": [...]}``: the ``--format json`` document. An RBT result with a
        measured BT beside it also carries ``vs_bt``: the RBT/BT time and per-tick ratios."""
        ratios = {(x["case"], x["boxes"]): x for x in self.ratios()}
        results = []
        for r in self.rows:
            d = r.as_dict()
            x = ratios.get((r.case, r.boxes)) if r.method == "RBT" else None
            if x is not None:
                d["vs_bt"] = {k: x[k] for k in ("time_ratio", "tick_ratio", "paper_time_ratio")}
            results.append(d)
        return {"machine": self.machine, "results": results}

    def find(self, method: Method, case: Case, boxes: int) -> Row | None:
        return next((r for r in self.rows if (r.method, r.case, r.boxes) == (method, case, boxes)), None)

    def ratios(self) -> list[dict[str, Any]]:
        """RBT/BT execution-time and per-tick ratios for every (case, boxes) where both were measured."""
        out = []
        for r in self.rows:
            if r.method != "RBT" or r.time_ms is None:
                continue
            bt = self.find("BT", r.case, r.boxes)
            if bt is None or bt.time_ms is None or r.tick_us is None or bt.tick_us is None:
                continue
            paper = None
            if r.boxes == PAPER_BOXES:
                paper = round(PAPER[("RBT", r.case)][3] / PAPER[("BT", r.case)][3], 3)
            out.append(
                {
                    "case": r.case,
                    "boxes": r.boxes,
                    "mode": r.mode,
                    "time_ratio": round(r.time_ms.median / bt.time_ms.median, 3),
                    "tick_ratio": round(r.tick_us.median / bt.tick_us.median, 3),
                    "paper_time_ratio": paper,
                }
            )
        return out


def machine_info() -> dict[str, Any]:
    """What the numbers were measured on."""
    from importlib.metadata import PackageNotFoundError, version

    from rbt_cli import __version__

    def pkg(name: str) -> str | None:
        try:
            return version(name)
        except PackageNotFoundError:
            return None

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            cpu = next((ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name")), cpu)
    except OSError:
        pass
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "implementation": platform.python_implementation(),
        "py_trees": pkg("py_trees"),
        "pybullet": pkg("pybullet"),
        "platform": platform.platform(),
        "rbt": __version__,
        "timer": "time.perf_counter_ns around each tree tick (sensing and physics excluded)",
        "date": datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
    }


# -- running -----------------------------------------------------------------------------------------------

#: progress(label, done, total): called after every run (``total`` shrinks once warm-ups show slow runs).
Progress = Callable[[str, int, int], None]


@dataclass(frozen=True)
class BenchOptions:
    """What to measure. ``repeat=None``: :data:`DEFAULT_REPEAT` for the mode, capped by
    :data:`TIME_BUDGET_S` per configuration for slow runs. ``seeds``: also run each configuration on
    that many random layouts (seeds 0..N-1), spread over ``jobs`` processes, for success rates."""

    cases: tuple[Case, ...] = CASES
    methods: tuple[Method, ...] = METHODS
    boxes: tuple[int, ...] = (PAPER_BOXES,)
    mode: Mode = "instant"
    repeat: int | None = None
    seeds: int = 0
    jobs: int = 1
    ltm: Path = Path("ltm")

    def check(self) -> None:
        """Raise UsageError for options that cannot be run, before anything runs."""
        if not self.cases or not self.methods or not self.boxes:
            raise UsageError("nothing to run: give at least one case, method and number of boxes")
        if any(n < 1 for n in self.boxes):
            raise UsageError(f"--boxes must be at least 1, got {min(self.boxes)}")
        if self.repeat is not None and self.repeat < 1:
            raise UsageError(f"--repeat must be at least 1, got {self.repeat}")
        if self.seeds < 0 or self.jobs < 1:
            raise UsageError("--seeds must be >= 0 and --jobs >= 1")
        if self.mode == "sim" and max(self.boxes) > SIM_MAX_BOXES:
            raise UsageError(
                f"sim mode fits at most {SIM_MAX_BOXES} boxes on the table, {SIM_SPACING * 100:.0f} cm "
                f"apart; got --boxes {max(self.boxes)}. Larger sweeps are instant mode only."
            )


@dataclass
class _Config:
    row: Row
    scenario: Scenario
    index: LtmIndex
    repeat: int
    runs: list[RunResult] = field(default_factory=list)


def _one_run(cfg: _Config, mode: Mode) -> RunResult:
    result = run_scenario(cfg.scenario, cfg.index, RunOptions(mode=mode))
    if mode == "instant" and not result.goal_reached:
        r = cfg.row
        raise RunError(
            f"{r.method} case {r.case} with {r.boxes} boxes did not reach its goal: {result.message}"
        )
    return result


def _finish(cfg: _Config) -> None:
    row, runs = cfg.row, cfg.runs
    row.repeat = len(runs)
    row.nodes_min = min(r.nodes_min for r in runs)
    row.nodes_max = max(r.nodes_max for r in runs)
    row.ticks = round(statistics.median(r.ticks for r in runs))
    row.time_ms = Stats.of([r.tick_time_ms for r in runs])
    row.tick_us = Stats.of([sum(r.tick_ns) / r.ticks / 1e3 for r in runs])
    row.instantiation_ms = statistics.median(r.instantiation_ns / 1e6 for r in runs)
    if row.mode == "sim":
        row.success_rate = sum(r.goal_reached for r in runs) / len(runs)
        row.outcomes = dict(
            sorted({o: sum(r.outcome == o for r in runs) for o in {r.outcome for r in runs}}.items())
        )
        row.sim_time_s = round(statistics.median(r.sim_time_s for r in runs), 3)
    cfg.runs = []  # the records of a 1,000-box run are large; keep only the numbers


def run_bench(options: BenchOptions, progress: Progress | None = None) -> BenchReport:
    """Measure every requested (method, case, boxes) configuration; see the module docstring."""
    options.check()
    rows: list[Row] = []
    done, total = 0, 0

    def report(label: str) -> None:
        if progress is not None:
            progress(label, done, total)

    for n in options.boxes:
        group: list[_Config] = []
        wanted_cases = options.cases if n <= CASE1_MAX_BOXES else tuple(c for c in options.cases if c != 1)
        bt_cases = wanted_cases if "BT" in options.methods else ()
        index, bt_skips = bench_index(options.ltm, n, bt_cases)
        for case in options.cases:
            for method in options.methods:
                row = Row(method, case, n, options.mode)
                rows.append(row)
                if case == 1 and n > CASE1_MAX_BOXES:
                    row.skipped = (
                        f"case 1 is swept up to {CASE1_MAX_BOXES} objects: its chained preconditions "
                        f"would hold {n * (n - 1) // 2:,} condition leaves"
                    )
                    continue
                if method == "BT" and case in bt_skips:
                    row.skipped = bt_skips[case]
                    continue
                sc = scenario(method, case, n, mode=options.mode)
                group.append(_Config(row, sc, index, options.repeat or DEFAULT_REPEAT[options.mode]))
        total += len(group) * (1 + (options.repeat or DEFAULT_REPEAT[options.mode]))
        for cfg in group:  # warm-up: untimed (first-use costs stay out), and it tells how long a run takes
            gc.collect()
            t0 = time.perf_counter()
            _one_run(cfg, options.mode)
            wall = time.perf_counter() - t0
            if options.repeat is None:
                capped = max(MIN_REPEAT, min(cfg.repeat, int(TIME_BUDGET_S / max(wall, 1e-9))))
                total -= cfg.repeat - capped
                cfg.repeat = capped
            done += 1
            report(f"warm-up {_label(cfg.row)}")
        for k in range(max((c.repeat for c in group), default=0)):
            for cfg in group:
                if k < cfg.repeat:
                    gc.collect()  # garbage left by the previous run must not be collected inside these ticks
                    cfg.runs.append(_one_run(cfg, options.mode))
                    done += 1
                    report(_label(cfg.row))
        for cfg in group:
            _finish(cfg)
    if options.seeds:
        _sweep_seeds(options, rows, progress)
    return BenchReport(machine_info(), rows)


def _label(row: Row) -> str:
    return f"{row.method} case {row.case}, {row.boxes} boxes"


# -- success-rate sweeps over seeds (worker processes) -----------------------------------------------------


def seed_run(task: dict[str, Any]) -> dict[str, Any]:
    """Run one configuration on one random layout; plain data in and out (a worker-process entry point).

    ``task``: ``{"method", "case", "boxes", "mode", "seed", "ltm"}``. Returns ``{..., "outcome",
    "goal_reached", "sim_time_s", "ticks", "message"}``; never the timing (timed runs are sequential).
    """
    n, case, method, mode = int(task["boxes"]), task["case"], task["method"], task["mode"]
    index, _ = bench_index(Path(task["ltm"]), n, [case] if method == "BT" else [])
    result = run_scenario(
        scenario(method, case, n, mode=mode, seed=int(task["seed"])), index, RunOptions(mode=mode)
    )
    return {
        **task,
        "outcome": result.outcome,
        "goal_reached": result.goal_reached,
        "sim_time_s": round(result.sim_time_s, 3),
        "ticks": result.ticks,
        "message": result.message,
    }


def _ignore_sigint() -> None:
    """Workers leave Ctrl-C to the parent, which cancels them (no BrokenProcessPool on the way out)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _sweep_seeds(options: BenchOptions, rows: list[Row], progress: Progress | None) -> None:
    targets = [r for r in rows if not r.skipped]
    tasks = [
        {
            "method": r.method,
            "case": r.case,
            "boxes": r.boxes,
            "mode": r.mode,
            "seed": s,
            "ltm": str(options.ltm),
        }
        for r in targets
        for s in range(options.seeds)
    ]
    results: list[dict[str, Any]] = []
    if options.jobs == 1:
        for t in tasks:
            results.append(seed_run(t))
            if progress:
                progress(f"seed {t['seed']}: {t['method']} case {t['case']}", len(results), len(tasks))
    else:
        from concurrent.futures import ProcessPoolExecutor, as_completed

        pool = ProcessPoolExecutor(max_workers=options.jobs, initializer=_ignore_sigint)
        try:
            futures = [pool.submit(seed_run, t) for t in tasks]
            for fut in as_completed(futures):
                results.append(fut.result())
                if progress:
                    t = results[-1]
                    progress(f"seed {t['seed']}: {t['method']} case {t['case']}", len(results), len(tasks))
        except KeyboardInterrupt:  # Ctrl-C: drop the queued runs instead of waiting for them
            pool.shutdown(wait=False, cancel_futures=True)
            raise
        pool.shutdown()
    for r in targets:
        mine = sorted(
            (x for x in results if (x["method"], x["case"], x["boxes"]) == (r.method, r.case, r.boxes)),
            key=lambda x: x["seed"],
        )
        ok = [x for x in mine if x["goal_reached"]]
        r.seeds = {
            "count": len(mine),
            "jobs": options.jobs,
            "success_rate": round(len(ok) / len(mine), 4) if mine else None,
            "sim_time_s": Stats.of([x["sim_time_s"] for x in ok]).as_dict(3)
            if ok and r.mode == "sim"
            else None,
            "ticks": Stats.of([float(x["ticks"]) for x in ok]).as_dict(1) if ok else None,
            "failures": [
                {"seed": x["seed"], "outcome": x["outcome"], "message": x["message"]}
                for x in mine
                if not x["goal_reached"]
            ],
        }


# -- the scaling plot --------------------------------------------------------------------------------------


def plot(report: BenchReport, path: Path) -> None:
    """Write a PNG: # nodes (left) and execution time (right) against the number of objects, RBT vs BT,
    both cases, log-log. Skipped BT sizes are marked where the tree stops. Needs the ``plot`` extra."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise RunError(
            "--plot needs matplotlib, which is not installed", hint="pip install 'rbt-cli[plot]'"
        ) from None
    styles = {
        ("RBT", 1): dict(color="#1f77b4", marker="o", linestyle="-"),
        ("RBT", 2): dict(color="#2ca02c", marker="s", linestyle="-"),
        ("BT", 1): dict(color="#ff7f0e", marker="^", linestyle="--"),
        ("BT", 2): dict(color="#d62728", marker="D", linestyle="--"),
    }
    fig, (ax_n, ax_t) = plt.subplots(1, 2, figsize=(12, 5.2), constrained_layout=True)
    for (method, case), style in styles.items():
        mine = sorted((r for r in report.rows if (r.method, r.case) == (method, case)), key=lambda r: r.boxes)
        done = [r for r in mine if r.time_ms is not None]
        if not done:
            continue
        label = f"{method} case {case}"
        xs = [r.boxes for r in done]
        ax_n.plot(xs, [r.nodes_max for r in done], label=label, **style)
        ax_t.plot(xs, [r.time_ms.median for r in done if r.time_ms], label=label, **style)
        lo = [r.time_ms.p25 for r in done if r.time_ms]
        hi = [r.time_ms.p75 for r in done if r.time_ms]
        ax_t.fill_between(xs, lo, hi, color=style["color"], alpha=0.15, linewidth=0)
        stop = next((r for r in mine if r.skipped and "node limit" in r.skipped and r.boxes > xs[-1]), None)
        if stop is not None:
            ax_n.annotate(
                f"{label} stops: N={stop.boxes} would be\nover the {NODE_LIMIT:,}-node limit",
                xy=(xs[-1], done[-1].nodes_max or 1),
                xytext=(xs[-1] * 1.6, (done[-1].nodes_max or 1) * 1.5),
                fontsize=9,
                color=style["color"],
                arrowprops=dict(arrowstyle="->", color=style["color"]),
            )
    if any(r.case == 1 and r.skipped and "case 1 is swept" in r.skipped for r in report.rows):
        ax_t.text(
            0.98, 0.02, f"case 1 swept up to N = {CASE1_MAX_BOXES}: its chained preconditions grow as N²",
            transform=ax_t.transAxes, ha="right", va="bottom", fontsize=8.5, color="dimgrey",
        )  # fmt: skip
    ax_n.axhline(NODE_LIMIT, color="grey", linestyle=":", linewidth=1)
    ax_n.text(3, NODE_LIMIT * 1.15, f"node limit {NODE_LIMIT:,}", color="grey", fontsize=9)
    mode = report.rows[0].mode if report.rows else "instant"
    for ax, title, ylabel in (
        (ax_n, "Tree size", "# nodes (max over the run)"),
        (ax_t, f"Execution time ({mode} mode: sum of tick times to the goal)", "time (ms), median and IQR"),
    ):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("number of objects N")
        ax.set_ylabel(ylabel)
        ax.set_title(title, fontsize=11)
        ax.grid(True, which="major", alpha=0.4)
        ax.grid(True, which="minor", alpha=0.12)
        ax.legend(fontsize=9)
    machine = report.machine
    where = ", ".join(
        (
            f"{machine.get('cpu', '?')}, {machine.get('cores', '?')} cores",
            f"Python {machine.get('python', '?')}",
            f"py_trees {machine.get('py_trees', '?')}",
        )
    )
    fig.suptitle(
        f"RBT vs standard BT, sorting N boxes  ({where})",
        fontsize=10,
    )
    try:
        fig.savefig(path, dpi=130)
    except OSError as e:
        raise RunError(f"cannot write the plot '{path}': {e.strerror}") from None
    finally:
        plt.close(fig)


def default_boxes_sweep() -> tuple[int, ...]:
    """The sweep ``make bench`` runs: the BT sizes that fit, then the RBT up to 1,000 objects."""
    return (3, 4, 5, 6, 7, 10, 30, 100, 300, 1000)


__all__ = [
    "CASE1_MAX_BOXES",
    "DEFAULT_REPEAT",
    "PAPER",
    "BenchOptions",
    "BenchReport",
    "Row",
    "Stats",
    "bench_index",
    "layout",
    "machine_info",
    "plot",
    "run_bench",
    "scenario",
    "seed_run",
]
