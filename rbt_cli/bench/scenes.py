"""The bench's scenes: N boxes on a grid (the paper's layout for N = 3) or drawn from a seed, one
``sort <box>`` subtask each, and the LTM with the baseline BTs generated for N objects."""

from __future__ import annotations

import math
from collections.abc import Iterable
from pathlib import Path
from typing import Literal

from rbt_cli.errors import InstantiationError, LtmError, Problem, UsageError
from rbt_cli.ltm.model import LtmIndex
from rbt_cli.scenario.model import Budget, Scenario
from rbt_cli.tabletop.config import GRIPPER_START, TabletopConfig, TabletopObject
from rbt_cli.tabletop.layout import DEFAULT_REGION
from rbt_cli.tabletop.reach import reachable
from rbt_cli.tabletop.scene import draw_positions
from rbt_cli.tabletop.vocabulary import COLORS, placed
from rbt_cli.tree import baselines
from rbt_cli.tree.baselines import Case
from rbt_cli.tree.instantiate import NODE_LIMIT, Instantiator
from rbt_cli.tree.spec import Stimulus, SubtaskSpec
from rbt_cli.worlds.base import Vec3

Method = Literal["RBT", "BT"]
METHODS: tuple[Method, ...] = ("RBT", "BT")
CASES: tuple[Case, ...] = (1, 2)

#: The paper's scene: three boxes.
PAPER_BOXES = len(baselines.PAPER_BOXES)
#: Case 1's chained preconditions grow as N(N-1)/2 leaves: swept up to this many objects.
CASE1_MAX_BOXES = 100

# The scene (world coordinates, metres; the robot base at the origin, +x over the table): boxes on the
# table in front of the robot, targets on the storage plate to its right, as in scenarios/*.json.
BOX_SIZE = 0.05
ON_TABLE = BOX_SIZE / 2
ON_STORAGE = 0.01 + BOX_SIZE / 2
TABLE_REGION = (DEFAULT_REGION.low, DEFAULT_REGION.high)  # the scenarios' region for random poses
STORAGE_REGION = ((0.30, -0.42), (0.60, -0.30))
#: The paper's layout, as in scenarios/case1.json and case2.json: name -> (position, target, colour).
PAPER_LAYOUT: dict[str, tuple[Vec3, Vec3, str]] = {
    "b_box": ((0.58, 0.06, ON_TABLE), (0.40, -0.38, ON_STORAGE), "blue"),
    "g_box": ((0.42, -0.02, ON_TABLE), (0.50, -0.38, ON_STORAGE), "green"),
    "r_box": ((0.55, 0.22, ON_TABLE), (0.60, -0.38, ON_STORAGE), "red"),
}
PALETTE = ("blue", "green", "red", "yellow", "orange", "purple", "cyan", "magenta", "white", "black")
#: Boxes 10 cm apart on the table and targets 7.5 cm apart fit the sim up to this many boxes.
#: The world kinds with physics (pybullet's, MuJoCo's): a run may miss its goal, so their rows get a
#: success rate and the sim time; the instant world's never does.
PHYSICS = frozenset({"sim", "mujoco"})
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


def layout(n: int, seed: int | None = None) -> tuple[TabletopObject, ...]:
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
            positions = draw_positions(DEFAULT_REGION, names, seed, accept=reachable)
        except ValueError as e:
            raise UsageError(f"cannot scatter {n} boxes for seed {seed}: {e}") from None
    return tuple(
        TabletopObject(o, p, t, size=BOX_SIZE, color=COLORS[c])
        for o, p, t, c in zip(names, positions, targets, colours, strict=True)
    )


def task_of(method: Method, case: Case) -> str:
    """The LTM task a method runs: the generic RBT, or the case's baseline BT."""
    return "rbt_root" if method == "RBT" else baselines.root_name(case)


def scenario(
    method: Method, case: Case, n: int, *, mode: str = "instant", seed: int | None = None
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
            pre=tuple(placed(p) for p in names[:k]) if case == 1 else (),
            post=(placed(o),),
            stimulus=Stimulus("gripper_distance", o, 0.05, 1.0),
        )
        for k, o in enumerate(names)
    )
    world = TabletopConfig(objects=objects, gripper_start=GRIPPER_START, seed=seed or 0)
    budget = (
        Budget(ticks=max(20_000, 4 * n + 10), sim_time_s=20.0 * n + 20.0)
        if mode in PHYSICS
        else Budget(ticks=max(20_000, 4 * n + 10))
    )
    label = f"{method.lower()}-case{case}-{n}-boxes" + (f"-seed{seed}" if seed is not None else "")
    return Scenario(
        path=Path(f"<bench {label}>"),
        name=label,
        ltm=(Path("ltm"),),
        task=task_of(method, case),
        world=world,
        subtasks=subtasks,
        budget=budget,
        description=f"rbt bench: {method} case {case} with {n} boxes",
        kind=mode,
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
