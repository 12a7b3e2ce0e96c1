"""Per-tick cost of the RBT against plain py_trees, the cost of one reconfiguration, and of an LTM read.

Run: ``.venv/bin/python -m rbt_cli.bench.overhead [--repeat N]`` (writes JSON to stdout; ``make bench``
writes ``bench/overhead.json``). All figures are medians over many ticks measured in this one process,
one after another. The RBT is the one ``rbt run scenarios/case2.json`` builds, in a world whose skills
never finish, so every tick is the steady state of a running pick.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from collections.abc import Callable
from typing import Any

import py_trees
from py_trees.behaviours import Failure, Running, Success
from py_trees.common import ParallelPolicy, Status
from py_trees.composites import Parallel, Selector, Sequence

from rbt_cli import provenance
from rbt_cli.builtin import builtin_registry
from rbt_cli.data import shipped
from rbt_cli.ltm.loader import load_ltm
from rbt_cli.scenario import check_scenario
from rbt_cli.tabletop.instant import InstantWorld
from rbt_cli.tree.leaves import LeanBehaviour
from rbt_cli.tree.slot import LoadSubtree
from rbt_cli.worlds.base import RUNNING

#: the version of the JSON document this benchmark prints (bench/overhead.json)
FORMAT_VERSION = 1


def median_ns(f: Callable[[], object], n: int) -> float:
    for _ in range(min(200, n)):
        f()
    ts = []
    clock = time.perf_counter_ns
    for _ in range(n):
        t = clock()
        f()
        ts.append(clock() - t)
    return statistics.median(ts)


class _Hold(InstantWorld):
    """Skills never finish: every tick is the steady state of a running pick."""

    def skill(self, verb: str, params: Any) -> Any:
        class S:
            def start(self) -> None: ...
            def poll(self) -> Any:
                return RUNNING

            def cancel(self) -> None: ...

        return S()


class _Lean(LeanBehaviour):
    def __init__(self, name: str, status: Status) -> None:
        super().__init__(name)
        self.result = status

    def update(self) -> Status:
        return self.result


def static_tree(leaf: Callable[[str, Status], py_trees.behaviour.Behaviour]) -> py_trees.behaviour.Behaviour:
    """The RBT's shape with sort-box loaded (19 nodes), as a plain static tree, in the same state as
    a running case-2 tick: goal false, blackboard initialised, no priority change, pick running."""
    S, F, R = Status.SUCCESS, Status.FAILURE, Status.RUNNING
    sort = Selector(
        "sort_box_root",
        False,
        [
            leaf("placed", F),
            Sequence(
                "seq",
                False,
                [Selector("pick goal", False, [leaf("picked", F), leaf("pick", R)]), leaf("place", R)],
            ),
        ],
    )
    return Selector("rbt_root", False, [leaf("goal reached", F), Sequence("sequence_1", False, [
        Selector("init goal", False, [leaf("bb initialized", S), leaf("init", S)]),
        Parallel("parallel_1", ParallelPolicy.SuccessOnAll(synchronise=False), [leaf("handle priority", R),
            Selector("fallback_1", False, [Sequence("load pre", False, [leaf("priority changed", F),
                leaf("load", S)]), sort])])])])  # fmt: skip


def py_trees_leaf(name: str, status: Status) -> py_trees.behaviour.Behaviour:
    return {Status.SUCCESS: Success, Status.FAILURE: Failure, Status.RUNNING: Running}[status](name)


def measure(n: int) -> dict[str, Any]:
    """The figures, with ``n`` timed ticks each (reconfigurations: ``max(1000, n // 10)``)."""
    registry = builtin_registry()
    compiled = check_scenario(shipped("scenarios") / "case2.json", registry, kind="instant").require()
    rbt = compiled.rbt
    rbt.attach(_Hold(compiled.scenario.world))
    for _ in range(3):
        rbt.sense()
        rbt.tick()

    def rbt_tick() -> None:
        rbt.root.tick_once()

    plain = static_tree(py_trees_leaf)
    lean = static_tree(lambda name, s: _Lean(name, s))
    bt = py_trees.trees.BehaviourTree(static_tree(py_trees_leaf))
    results: dict[str, Any] = {
        "rbt_tick_ns": median_ns(rbt_tick, n),
        "plain_py_trees_tick_ns": median_ns(plain.tick_once, n),
        "static_lean_leaves_tick_ns": median_ns(lean.tick_once, n),
        "py_trees_BehaviourTree_tick_ns": median_ns(bt.tick, n),
        "rbt_nodes": rbt.ctx.nodes,
        "static_nodes": sum(1 for _ in plain.iterate()),
    }
    # one reconfiguration: what load subtree does (stop the old subtree, build the winner, swap it in)
    ctx = rbt.ctx
    sts = ctx.subtasks
    loader = next(node for node in rbt.root.iterate() if isinstance(node, LoadSubtree))

    def reconfigure() -> None:
        ctx.winner = sts[0] if ctx.loaded is not sts[0] else sts[1]
        ctx.events.clear()
        ctx.bb.priority_changed = True
        loader.tick_once()

    results["reconfiguration_ns"] = median_ns(reconfigure, max(1000, n // 10))
    results["plan_build_ns"] = median_ns(sts[0].plan.build, max(1000, n // 10))
    # what Algorithm 1 would add to each load if it read the LTM then (rbt reads it once, at start-up):
    # reading and checking the shipped LTM's files
    ltm = shipped("ltm")
    results["ltm_read_ns"] = median_ns(lambda: load_ltm(ltm), 30)
    results["rbt_over_plain"] = results["rbt_tick_ns"] / results["plain_py_trees_tick_ns"]
    results["rbt_over_static_lean"] = results["rbt_tick_ns"] / results["static_lean_leaves_tick_ns"]
    results["reconfiguration_over_rbt_tick"] = results["reconfiguration_ns"] / results["rbt_tick_ns"]
    return {**provenance.header(FORMAT_VERSION), **results}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=20000, help="timed ticks per figure (default 20,000)")
    print(json.dumps(measure(ap.parse_args(argv).repeat), indent=2))


if __name__ == "__main__":
    main()
