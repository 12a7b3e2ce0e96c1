"""Every composite and decorator the Instantiator builds, ticked tick by tick with scripted leaves.

Each leaf returns a scripted status per tick and logs its initialise/update/terminate calls, so a test
can say, for every tick: the parent's status, which leaves were ticked (in order), and which were
*halted* (stopped while RUNNING: ``terminate(INVALID)`` from RUNNING). Expectations follow the
installed py_trees 2.x (``composites.py``, ``decorators.py``); ``ParallelAtLeast`` and ``SimTimeout``
are rbt_cli's own (``rbt_cli/tree/nodes.py``).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

import py_trees
import pytest
from py_trees.behaviour import Behaviour
from py_trees.common import ParallelPolicy, Status

from rbt_cli.errors import InstantiationError
from rbt_cli.ltm.loader import load_ltm
from rbt_cli.ltm.model import DecoratorKind, DecoratorSpec
from rbt_cli.tree.instantiate import Instantiator, LeafFactory, _decorator, _parallel
from rbt_cli.tree.nodes import LeanSelector, LeanSequence, ParallelAtLeast, SimTimeout

S, F, R, INVALID = Status.SUCCESS, Status.FAILURE, Status.RUNNING, Status.INVALID

Event = tuple[Any, ...]
Step = tuple[Status, str, str]  # (parent's status, leaves ticked, leaves halted): names space-separated


# -- scripted leaves -----------------------------------------------------------------------------------


class Scripted(Behaviour):
    """A leaf whose k-th update returns ``script[k]``; ticking it more often than scripted fails the test.

    Logs ``("initialise", name)``, ``("update", name)`` and ``("terminate", name, old, new)``, and
    counts its initialisations (``inits``) and the statuses it terminated with (``ends``)."""

    def __init__(self, name: str, script: Iterable[Status], log: list[Event]) -> None:
        super().__init__(name)
        self.script = list(script)
        self.log = log
        self.inits = 0
        self.ends: list[Status] = []

    def initialise(self) -> None:
        self.inits += 1
        self.log.append(("initialise", self.name))

    def update(self) -> Status:
        assert self.script, f"leaf {self.name!r} was ticked more often than scripted"
        self.log.append(("update", self.name))
        return self.script.pop(0)

    def terminate(self, new_status: Status) -> None:
        self.ends.append(new_status)
        self.log.append(("terminate", self.name, self.status, new_status))  # self.status: still the old one


class Leaves:
    """Scripted leaves sharing one log; also an Instantiator resolver (label -> factory of a leaf)."""

    def __init__(self, **scripts: Sequence[Status]) -> None:
        self.scripts = scripts
        self.log: list[Event] = []
        self.built: dict[str, Scripted] = {}

    def __getitem__(self, name: str) -> Scripted:
        if name not in self.built:
            self.built[name] = Scripted(name, self.scripts[name], self.log)
        return self.built[name]

    def __call__(self, kind: str, label: str) -> LeafFactory:
        if label not in self.scripts:
            raise InstantiationError(f"no script for {kind} {label!r}")

        def make() -> Behaviour:
            self.built[label] = Scripted(label, self.scripts[label], self.log)
            return self.built[label]

        return make

    def many(self, names: str) -> list[Behaviour]:
        return [self[n] for n in names.split()]


def step(root: Behaviour, leaves: Leaves) -> Step:
    """Tick ``root`` once: its status, the leaves updated and the leaves halted during that tick."""
    del leaves.log[:]
    root.tick_once()
    ticked = [e[1] for e in leaves.log if e[0] == "update"]
    halted = [e[1] for e in leaves.log if e[0] == "terminate" and e[2:] == (R, INVALID)]
    return root.status, " ".join(ticked), " ".join(halted)


def run(root: Behaviour, leaves: Leaves, ticks: int) -> list[Step]:
    return [step(root, leaves) for _ in range(ticks)]


def assert_scripts_used_up(leaves: Leaves) -> None:
    assert {n: leaf.script for n, leaf in leaves.built.items() if leaf.script} == {}


class Clock:
    """A fake sim-time clock: tests set ``now``."""

    def __init__(self, now: float = 0.0) -> None:
        self.now = now

    def __call__(self) -> float:
        return self.now


def compile_ltm(
    tmp_path: Path, nodes: list[dict[str, Any]], leaves: Leaves, clock: Callable[[], float] | None = None
) -> Behaviour:
    """Write ``nodes`` as an LTM, load it, compile ``t_root`` with ``leaves`` as the resolver, build it."""
    folder = tmp_path / "ltm"
    folder.mkdir()
    (folder / "t.json").write_text(json.dumps(nodes), encoding="utf-8")
    return Instantiator(load_ltm(folder), leaves, clock=clock).compile("t_root").build()


def decorator_node(decorator: dict[str, Any], child: str = "A(x)", name: str = "t_root") -> dict[str, Any]:
    return {"name": name, "type": "decorator", "children": [child], "decorator": decorator}


# -- memoryless sequence and selector ------------------------------------------------------------------

SEQUENCES = pytest.mark.parametrize(
    "make",
    [LeanSequence, lambda name, kids: py_trees.composites.Sequence(name, memory=False, children=kids)],
    ids=["LeanSequence", "py_trees-Sequence-memory-False"],
)
SELECTORS = pytest.mark.parametrize(
    "make",
    [LeanSelector, lambda name, kids: py_trees.composites.Selector(name, memory=False, children=kids)],
    ids=["LeanSelector", "py_trees-Selector-memory-False"],
)


def test_lean_sequence_and_selector_are_memoryless_py_trees_composites() -> None:
    leaves = Leaves(a=[], b=[], c=[], d=[])
    seq, sel = LeanSequence("seq", leaves.many("a b")), LeanSelector("sel", leaves.many("c d"))
    assert isinstance(seq, py_trees.composites.Sequence) and isinstance(sel, py_trees.composites.Selector)
    for node, kids in ((seq, "a b"), (sel, "c d")):
        assert node.memory is False and node.status == INVALID and node.current_child is None
        assert [c.name for c in node.children] == kids.split()
        assert all(c.parent is node for c in node.children)


@SEQUENCES
def test_sequence_reticks_from_the_left_and_halts_a_running_child_when_an_earlier_one_fails(
    make: Callable[[str, list[Behaviour]], Behaviour],
) -> None:
    leaves = Leaves(a=[S, S, F], b=[R, R], c=[])
    root = make("seq", leaves.many("a b c"))
    assert run(root, leaves, 3) == [
        (R, "a b", ""),
        (R, "a b", ""),  # a is ticked again although it succeeded: no memory
        (F, "a", "b"),  # a fails: the sequence fails and the running b is halted
    ]
    assert leaves["a"].inits == 3 and leaves["b"].inits == 1  # b kept running on tick 2, not restarted
    assert leaves["b"].status == INVALID and leaves["c"].status == INVALID
    assert_scripts_used_up(leaves)


@SEQUENCES
def test_sequence_halts_a_running_later_child_when_an_earlier_child_turns_running(
    make: Callable[[str, list[Behaviour]], Behaviour],
) -> None:
    leaves = Leaves(a=[S, R], b=[R])
    root = make("seq", leaves.many("a b"))
    assert run(root, leaves, 2) == [(R, "a b", ""), (R, "a", "b")]
    assert leaves["a"].status == R and leaves["b"].status == INVALID
    assert_scripts_used_up(leaves)


@SEQUENCES
def test_sequence_succeeds_on_the_tick_every_child_succeeds(
    make: Callable[[str, list[Behaviour]], Behaviour],
) -> None:
    leaves = Leaves(a=[S, S], b=[R, S], c=[S])
    root = make("seq", leaves.many("a b c"))
    assert run(root, leaves, 2) == [(R, "a b", ""), (S, "a b c", "")]
    assert_scripts_used_up(leaves)


@SELECTORS
def test_selector_reticks_from_the_left_and_halts_a_running_child_when_an_earlier_one_succeeds(
    make: Callable[[str, list[Behaviour]], Behaviour],
) -> None:
    leaves = Leaves(a=[F, F, S], b=[R, R], c=[])
    root = make("sel", leaves.many("a b c"))
    assert run(root, leaves, 3) == [
        (R, "a b", ""),
        (R, "a b", ""),  # the higher-priority a is checked again every tick
        (S, "a", "b"),  # a succeeds: the selector succeeds and the running b is halted
    ]
    assert leaves["b"].inits == 1 and leaves["b"].status == INVALID and leaves["c"].status == INVALID
    assert_scripts_used_up(leaves)


@SELECTORS
def test_selector_halts_a_running_later_child_when_an_earlier_child_turns_running(
    make: Callable[[str, list[Behaviour]], Behaviour],
) -> None:
    leaves = Leaves(a=[F, R], b=[R])
    root = make("sel", leaves.many("a b"))
    assert run(root, leaves, 2) == [(R, "a b", ""), (R, "a", "b")]
    assert leaves["b"].status == INVALID
    assert_scripts_used_up(leaves)


@SELECTORS
def test_selector_fails_only_when_every_child_fails(
    make: Callable[[str, list[Behaviour]], Behaviour],
) -> None:
    leaves = Leaves(a=[F, F], b=[R, F])
    root = make("sel", leaves.many("a b"))
    assert run(root, leaves, 2) == [(R, "a b", ""), (F, "a b", "")]
    assert_scripts_used_up(leaves)


# -- ParallelAtLeast (an integer policy M, here 2 of 3) ------------------------------------------------


def test_parallel_at_least_2_of_3_succeeds_on_the_second_success_and_halts_the_running_child() -> None:
    leaves = Leaves(a=[R, S], b=[S, S], c=[R, R])
    root = ParallelAtLeast("par", 2, leaves.many("a b c"))
    assert run(root, leaves, 2) == [
        (R, "a b c", ""),  # one success is not enough
        (S, "a b c", "c"),  # two successes: SUCCESS, and the still-running c is stopped
    ]
    assert [leaves[n].status for n in "abc"] == [S, S, INVALID]
    assert_scripts_used_up(leaves)


def test_parallel_at_least_2_of_3_fails_on_the_second_failure_and_halts_the_running_child() -> None:
    leaves = Leaves(a=[F, F], b=[R, F], c=[R, R])
    root = ParallelAtLeast("par", 2, leaves.many("a b c"))
    assert run(root, leaves, 2) == [
        (R, "a b c", ""),  # 1 failure is not more than n - m = 1: 2 successes are still possible
        (F, "a b c", "c"),  # 2 failures: 2 successes are out of reach
    ]
    assert [leaves[n].status for n in "abc"] == [F, F, INVALID]
    assert_scripts_used_up(leaves)


def test_parallel_at_least_2_of_3_keeps_running_while_neither_count_is_reached() -> None:
    leaves = Leaves(a=[S] * 4, b=[F] * 4, c=[R, R, R, S])
    root = ParallelAtLeast("par", 2, leaves.many("a b c"))
    assert run(root, leaves, 4) == [(R, "a b c", "")] * 3 + [(S, "a b c", "")]
    assert_scripts_used_up(leaves)


def test_parallel_at_least_reticks_finished_children_so_only_this_ticks_statuses_count() -> None:
    leaves = Leaves(a=[S, R, R], b=[R, S, S], c=[R, R, S])
    root = ParallelAtLeast("par", 2, leaves.many("a b c"))
    assert run(root, leaves, 3) == [
        (R, "a b c", ""),
        (R, "a b c", ""),  # a succeeded on tick 1 but runs again now: only b counts
        (S, "a b c", "a"),
    ]
    assert leaves["a"].inits == 2  # restarted on tick 2 after its success on tick 1
    assert_scripts_used_up(leaves)


def test_parallel_at_least_resets_its_finished_children_when_entered_again() -> None:
    leaves = Leaves(a=[S, S], b=[S, S], c=[R, R])
    root = ParallelAtLeast("par", 2, leaves.many("a b c"))
    assert step(root, leaves) == (S, "a b c", "c")
    assert step(root, leaves) == (S, "a b c", "c")
    # entering again: the children that finished last time are reset before anything is ticked
    assert leaves.log[:2] == [("terminate", "a", S, INVALID), ("terminate", "b", S, INVALID)]
    assert [leaves[n].inits for n in "abc"] == [2, 2, 2]
    assert_scripts_used_up(leaves)


def test_parallel_at_least_halted_by_its_parent_stops_its_running_children() -> None:
    leaves = Leaves(guard=[F, S], a=[R], b=[R], c=[S])
    par = ParallelAtLeast("par", 2, leaves.many("a b c"))
    root = LeanSelector("sel", [leaves["guard"], par])
    assert run(root, leaves, 2) == [(R, "guard a b c", ""), (S, "guard", "a b")]
    assert par.status == INVALID and [leaves[n].status for n in "abc"] == [INVALID] * 3
    assert_scripts_used_up(leaves)


# -- py_trees Parallel: policies "all" (SuccessOnAll, synchronise=False) and "one" (SuccessOnOne) ------


def test_parallel_all_ticks_a_child_that_already_succeeded_again_next_tick() -> None:
    leaves = Leaves(a=[S, S, S], b=[R, R, S])
    root = _parallel("par", "all", leaves.many("a b"))
    assert run(root, leaves, 3) == [(R, "a b", ""), (R, "a b", ""), (S, "a b", "")]
    assert leaves["a"].inits == 3
    assert_scripts_used_up(leaves)


def test_parallel_all_differs_from_py_trees_default_which_skips_succeeded_children() -> None:
    leaves = Leaves(a=[S], b=[R, R, S])
    root = py_trees.composites.Parallel("par", ParallelPolicy.SuccessOnAll(), leaves.many("a b"))
    assert run(root, leaves, 3) == [(R, "a b", ""), (R, "b", ""), (S, "b", "")]  # synchronise=True
    assert_scripts_used_up(leaves)


def test_parallel_all_counts_a_succeeded_child_that_runs_again_as_running() -> None:
    leaves = Leaves(a=[S, R, S], b=[R, S, S])
    root = _parallel("par", "all", leaves.many("a b"))
    assert run(root, leaves, 3) == [(R, "a b", ""), (R, "a b", ""), (S, "a b", "")]
    assert_scripts_used_up(leaves)


def test_parallel_all_fails_on_the_first_failure_and_halts_running_children() -> None:
    leaves = Leaves(a=[R, F], b=[R, R], c=[S, S])
    root = _parallel("par", "all", leaves.many("a b c"))
    assert run(root, leaves, 2) == [(R, "a b c", ""), (F, "a b c", "b")]
    assert [leaves[n].status for n in "abc"] == [F, INVALID, S]
    assert_scripts_used_up(leaves)


def test_parallel_one_succeeds_on_the_first_success_and_halts_running_children() -> None:
    leaves = Leaves(a=[R, R], b=[R, S], c=[R, R])
    root = _parallel("par", "one", leaves.many("a b c"))
    assert run(root, leaves, 2) == [(R, "a b c", ""), (S, "a b c", "a c")]
    assert [leaves[n].status for n in "abc"] == [INVALID, S, INVALID]
    assert_scripts_used_up(leaves)


def test_parallel_one_fails_on_any_failure_even_if_another_child_succeeds() -> None:
    # py_trees checks failures first; unlike an integer policy M, which tolerates n - M failures.
    leaves = Leaves(a=[S], b=[F], c=[R])
    root = _parallel("par", "one", leaves.many("a b c"))
    assert run(root, leaves, 1) == [(F, "a b c", "c")]
    assert_scripts_used_up(leaves)


@pytest.mark.parametrize(
    ("policy", "expected"),
    [
        (None, ("all", False)),
        ("all", ("all", False)),
        (3, ("all", False)),
        ("one", ("one", False)),
        (1, ("one", False)),
        (2, ("at least", 2)),
    ],
    ids=["default", "all", "3-of-3", "one", "1", "2-of-3"],
)
def test_parallel_policies_from_the_ltm_build_the_documented_nodes(
    tmp_path: Path, policy: object, expected: tuple[str, object]
) -> None:
    node: dict[str, Any] = {"name": "t_root", "type": "parallel", "children": ["A(a)", "A(b)", "A(c)"]}
    if policy is not None:
        node["policy"] = policy
    root = compile_ltm(tmp_path, [node], Leaves(a=[], b=[], c=[]))
    if isinstance(root, ParallelAtLeast):
        got: tuple[str, object] = ("at least", root.m)
    else:
        assert type(root) is py_trees.composites.Parallel
        kind = {ParallelPolicy.SuccessOnAll: "all", ParallelPolicy.SuccessOnOne: "one"}[type(root.policy)]
        got = (kind, root.policy.synchronise)
    assert got == expected
    assert [c.name for c in root.children] == ["a", "b", "c"]


# -- SimTimeout -----------------------------------------------------------------------------------------


def test_sim_timeout_fails_at_exactly_seconds_after_entry_not_before_and_halts_the_child() -> None:
    clock, leaves = Clock(3.0), Leaves(x=[R, R, R, R])
    root = SimTimeout("timeout", leaves["x"], 2.0, clock)  # built at t=3: the deadline counts from entry
    steps = []
    for now in (10.0, 11.0, 11.75, 12.0):
        clock.now = now
        steps.append(step(root, leaves))
    assert steps == [(R, "x", ""), (R, "x", ""), (R, "x", ""), (F, "x", "x")]
    assert leaves["x"].status == INVALID and root.feedback_message == "timed out after 2 s"
    assert_scripts_used_up(leaves)


@pytest.mark.parametrize("result", [S, F], ids=["success", "failure"])
def test_sim_timeout_passes_through_the_result_of_a_child_that_finishes_in_time(result: Status) -> None:
    clock, leaves = Clock(), Leaves(x=[R, R, result])
    root = SimTimeout("timeout", leaves["x"], 2.0, clock)
    steps = []
    for now in (0.0, 1.0, 1.75):
        clock.now = now
        steps.append(step(root, leaves))
    assert steps == [(R, "x", ""), (R, "x", ""), (result, "x", "")]
    assert leaves["x"].status == result and root.feedback_message == ""
    assert_scripts_used_up(leaves)


def test_sim_timeout_lets_a_child_that_finishes_on_the_deadline_tick_succeed() -> None:
    clock, leaves = Clock(), Leaves(x=[R, S])
    root = SimTimeout("timeout", leaves["x"], 2.0, clock)
    assert step(root, leaves) == (R, "x", "")
    clock.now = 2.0
    assert step(root, leaves) == (S, "x", "")  # the child is ticked before the deadline is checked
    assert_scripts_used_up(leaves)


def test_sim_timeout_restarts_its_deadline_each_time_it_is_entered() -> None:
    clock, leaves = Clock(), Leaves(x=[R, S, R, R, R])
    root = SimTimeout("timeout", leaves["x"], 2.0, clock)
    steps = []
    for now in (0.0, 1.0, 1.5, 3.0, 3.5):
        clock.now = now
        steps.append(step(root, leaves))
    assert steps == [
        (R, "x", ""),
        (S, "x", ""),
        (R, "x", ""),  # entered again at t=1.5
        (R, "x", ""),  # 3.0 s after the first entry, but only 1.5 s after this one
        (F, "x", "x"),
    ]
    assert_scripts_used_up(leaves)


def test_sim_timeout_from_the_ltm_runs_on_the_instantiators_clock(tmp_path: Path) -> None:
    clock, leaves = Clock(100.0), Leaves(x=[R, R, R])
    root = compile_ltm(tmp_path, [decorator_node({"kind": "timeout", "seconds": 0.5})], leaves, clock)
    assert isinstance(root, SimTimeout) and root.seconds == 0.5
    steps = []
    for now in (100.0, 100.25, 100.5):
        clock.now = now
        steps.append(step(root, leaves))
    assert steps == [(R, "x", ""), (R, "x", ""), (F, "x", "x")]
    assert_scripts_used_up(leaves)


def test_sim_timeout_fires_on_the_tick_that_reaches_seconds_on_a_float_world_clock() -> None:
    steps_done = 8  # physics steps; a world at 240 Hz ticking every 8 steps (30 Hz)
    leaves = Leaves(x=[R] * 62)
    root = SimTimeout("timeout", leaves["x"], 2.0, lambda: steps_done / 240)
    assert step(root, leaves) == (R, "x", "")  # entered at 8/240 s
    for _ in range(59):  # up to 472/240 s: 1.933 s elapsed
        steps_done += 8
        assert step(root, leaves) == (R, "x", "")
    steps_done += 8  # 488/240 s: exactly 2 s after entry (in exact arithmetic)
    assert step(root, leaves) == (F, "x", "x")


# -- decorators through the LTM: retry, inverter, success_is_failure, failure_is_success ---------------


def test_retry_3_from_the_ltm_restarts_a_failing_child_and_fails_on_its_third_failure(tmp_path: Path) -> None:
    leaves = Leaves(x=[F, F, F])
    root = compile_ltm(tmp_path, [decorator_node({"kind": "retry", "attempts": 3})], leaves)
    assert isinstance(root, py_trees.decorators.Retry) and root.num_failures == 3
    assert run(root, leaves, 3) == [(R, "x", ""), (R, "x", ""), (F, "x", "")]
    assert leaves["x"].inits == 3 and leaves["x"].ends == [F, F, F]  # one attempt a tick, each afresh
    assert_scripts_used_up(leaves)


def test_retry_3_succeeds_when_the_child_succeeds_before_its_third_failure(tmp_path: Path) -> None:
    leaves = Leaves(x=[F, R, F, S])
    root = compile_ltm(tmp_path, [decorator_node({"kind": "retry", "attempts": 3})], leaves)
    assert run(root, leaves, 4) == [(R, "x", ""), (R, "x", ""), (R, "x", ""), (S, "x", "")]
    assert_scripts_used_up(leaves)


def test_retry_counts_failures_afresh_each_time_it_is_entered(tmp_path: Path) -> None:
    leaves = Leaves(x=[F, F, F, F, F, S])
    root = compile_ltm(tmp_path, [decorator_node({"kind": "retry", "attempts": 3})], leaves)
    assert [s for s, _, _ in run(root, leaves, 6)] == [R, R, F, R, R, S]
    assert_scripts_used_up(leaves)


def test_retry_halted_by_its_parent_stops_its_running_child(tmp_path: Path) -> None:
    leaves = Leaves(guard=[F, F, S], x=[F, R])
    nodes = [
        {"name": "t_root", "type": "fallback", "children": ["A(guard)", "again"]},
        decorator_node({"kind": "retry", "attempts": 3}, name="again"),
    ]
    root = compile_ltm(tmp_path, nodes, leaves)
    assert run(root, leaves, 3) == [
        (R, "guard x", ""),  # x's first attempt fails: retry is RUNNING
        (R, "guard x", ""),  # second attempt, running
        (S, "guard", "x"),  # the guard succeeds: the fallback halts retry, which halts x
    ]
    assert leaves["x"].status == INVALID and root.children[1].status == INVALID
    assert_scripts_used_up(leaves)


CHILD = [R, S, F]  # the child's statuses on three ticks


def decorated_statuses(tmp_path: Path, kind: str) -> list[Step]:
    leaves = Leaves(x=CHILD)
    root = compile_ltm(tmp_path, [decorator_node({"kind": kind})], leaves)
    steps = run(root, leaves, len(CHILD))
    assert_scripts_used_up(leaves)
    return steps


def test_inverter_swaps_success_and_failure_and_passes_running_through(tmp_path: Path) -> None:
    assert decorated_statuses(tmp_path, "inverter") == [(R, "x", ""), (F, "x", ""), (S, "x", "")]


def test_success_is_failure_turns_success_into_failure_and_keeps_failure_and_running(tmp_path: Path) -> None:
    assert decorated_statuses(tmp_path, "success_is_failure") == [(R, "x", ""), (F, "x", ""), (F, "x", "")]


def test_failure_is_success_turns_failure_into_success_and_keeps_success_and_running(tmp_path: Path) -> None:
    assert decorated_statuses(tmp_path, "failure_is_success") == [(R, "x", ""), (S, "x", ""), (S, "x", "")]


@pytest.mark.parametrize(
    ("kind", "cls"),
    [
        ("inverter", py_trees.decorators.Inverter),
        ("success_is_failure", py_trees.decorators.SuccessIsFailure),
        ("failure_is_success", py_trees.decorators.FailureIsSuccess),
    ],
)
def test_a_status_decorator_halted_by_its_parent_stops_its_running_child(
    kind: DecoratorKind, cls: type
) -> None:
    leaves = Leaves(guard=[F, S], x=[R])
    dec = _decorator("dec", DecoratorSpec(kind, {}), leaves["x"], None)
    assert type(dec) is cls
    root = LeanSelector("sel", [leaves["guard"], dec])
    assert run(root, leaves, 2) == [(R, "guard x", ""), (S, "guard", "x")]
    assert dec.status == INVALID and leaves["x"].status == INVALID
    assert_scripts_used_up(leaves)
