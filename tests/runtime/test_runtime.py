"""The RBT at run time, tick by tick, without physics (instant and scripted worlds)."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest

from rbt_cli.builtin import builtin_registry
from rbt_cli.events import FailureReason
from rbt_cli.runtime import RunOptions, RunResult, run_scenario
from rbt_cli.scenario import Scenario
from rbt_cli.tabletop.instant import InstantWorld
from rbt_cli.tree.spec import Preemption
from rbt_cli.worlds.base import RUNNING, SUCCEEDED, Disturbance, SkillState, SkillStatus, World


def run(scenario: Scenario, index: Any, world: World | None = None, **kw: Any) -> RunResult:
    """Run in the instant world (or in ``world``): the scenario's world kind is set to instant."""
    return run_scenario(
        replace(scenario, kind="instant"), index, builtin_registry(), RunOptions(**kw), world=world
    )


def events(result: RunResult, kind: str) -> list[tuple[int, dict[str, Any]]]:
    return [(r.tick, e) for r in result.records for e in r.as_dict()["events"] if e["kind"] == kind]


def test_case1_follows_the_papers_trace(load_shipped) -> None:  # type: ignore[no-untyped-def]
    sc, index = load_shipped("case1")
    r = run(sc, index)
    assert r.outcome == "goal" and r.ticks == 7
    assert [(t, e["subtask"], e["nodes"]) for t, e in events(r, "loaded")] == [
        (1, "sort b_box", 19),
        (3, "sort g_box", 21),
        (5, "sort r_box", 22),
    ]
    assert [rec.loaded for rec in r.records] == ["sort b_box"] * 2 + ["sort g_box"] * 2 + ["sort r_box"] * 3
    assert [rec.nodes for rec in r.records] == [19, 19, 21, 21, 22, 22, 22]
    assert [rec.status for rec in r.records] == ["RUNNING"] * 6 + ["SUCCESS"]
    assert r.order == ["b_box", "g_box", "r_box"]
    assert (r.nodes_min, r.nodes_max) == (19, 22)
    assert r.preemptions == 0
    # preconditions gate activity: before b_box is placed, g and r are inactive (priority None)
    assert r.records[0].priorities["sort g_box"] is None and r.records[0].priorities["sort r_box"] is None


def test_working_memory_node_count_matches_the_tree(load_shipped) -> None:  # type: ignore[no-untyped-def]
    from rbt_cli.tree.instantiate import count_nodes

    sc, index = load_shipped("case1")
    from rbt_cli.scenario import build_rbt

    # tick the RBT by hand, as the loop does, and count the nodes of the live tree after each tick
    registry = builtin_registry()
    rbt = build_rbt(replace(sc, kind="instant"), index, registry)
    rbt.attach(InstantWorld(sc.world))
    seen: list[tuple[int, int]] = []
    for _ in range(7):
        rbt.sense()
        rbt.tick()
        rbt.take_events()
        seen.append((rbt.nodes, count_nodes(rbt.root)))
    assert seen == [(19, 19), (19, 19), (21, 21), (21, 21), (22, 22), (22, 22), (22, 22)]


def test_case2_loads_the_closest_box_first(load_shipped) -> None:  # type: ignore[no-untyped-def]
    sc, index = load_shipped("case2")
    world = InstantWorld(sc.world)
    expected, remaining = [], set(sc.world.names)
    while remaining:  # closest to the gripper first; the gripper ends each place at the box's target
        nxt = min(sorted(remaining), key=lambda n: world.sense().values[f"distance {n}"])
        expected.append(nxt)
        remaining.discard(nxt)
        world.gripper = world.objects[nxt].target
    r = run(sc, index)
    assert r.outcome == "goal"
    assert r.order == expected
    assert r.nodes_min == r.nodes_max == 19


def test_a_box_moved_closer_is_loaded_next(load_shipped) -> None:  # type: ignore[no-untyped-def]
    sc, index = load_shipped("case2")
    base = run(sc, index)
    first, third = base.order[0], base.order[2]
    # once the first box is placed, a person puts the last box right under the gripper
    near = sc.world.object(first).target
    move = Disturbance("move", third, (near[0], near[1] + 0.06, 0.025), when=f"{first} placed")
    r = run(replace(sc, disturbances=(move,)), index)
    assert r.outcome == "goal"
    assert r.order[:2] == [first, third]
    assert events(r, "disturbance")


def test_a_knocked_off_box_makes_its_subtree_active_again(load_shipped) -> None:  # type: ignore[no-untyped-def]
    sc, index = load_shipped("case1")
    knock = Disturbance("knock", "b_box", None, when="g_box placed")
    r = run(replace(sc, disturbances=(knock,)), index)
    assert r.outcome == "goal"
    assert r.order == ["b_box", "g_box", "b_box", "g_box", "r_box"] or r.order[:3] == [
        "b_box",
        "g_box",
        "b_box",
    ]
    flips = [(e["condition"], e["value"]) for _, e in events(r, "postcondition")]
    assert ("b_box placed", False) in flips
    assert flips.count(("b_box placed", True)) == 2


def test_impossible_preconditions_end_in_a_reported_deadlock(load_shipped) -> None:  # type: ignore[no-untyped-def]
    sc, index = load_shipped("case1")
    subs = list(sc.subtasks)
    subs[0] = replace(subs[0], pre=("r_box placed",))  # b needs r, r needs b: nothing can start
    r = run(replace(sc, subtasks=tuple(subs)), index)
    assert r.outcome == "deadlock"
    assert r.ticks == 1
    assert r.message == (
        "deadlock: no subtask is active and the goal is not reached; "
        "'sort b_box' needs 'r_box placed'; 'sort g_box' needs 'b_box placed'; "
        "'sort r_box' needs 'b_box placed', 'g_box placed'"
    )
    ((_, e),) = events(r, "deadlock")
    assert e["unmet"]["sort b_box"] == ["r_box placed"]


class _SlowSkill:
    """A skill that takes ``ticks`` polls, then acts like the instant one. Records cancels."""

    def __init__(self, world: SlowWorld, verb: str, obj: str) -> None:
        self.world, self.verb, self.obj, self.polls = world, verb, obj, 0
        self.inner = InstantWorld.skill(world, verb, {"a": obj})

    def start(self) -> None:
        self.world.started.append(f"{self.verb} {self.obj}")

    def poll(self) -> SkillStatus:
        self.polls += 1
        if self.polls < self.world.ticks:
            return RUNNING
        self.inner.start()
        return SUCCEEDED

    def cancel(self) -> None:
        self.world.cancelled.append(f"{self.verb} {self.obj}")


class SlowWorld(InstantWorld):
    ticks = 5

    def __init__(self, config: Any) -> None:
        super().__init__(config)
        self.started: list[str] = []
        self.cancelled: list[str] = []

    def skill(self, verb: str, params: Any) -> Any:  # type: ignore[override]
        return _SlowSkill(self, verb, params["a"])


def run_slow(sc: Scenario, index: Any, policy: str) -> tuple[RunResult, SlowWorld]:
    world = SlowWorld(sc.world)
    return run(replace(sc, preemption=Preemption(policy)), index, world), world  # type: ignore[arg-type]


def test_preemption_terminates_the_running_leaves(load_shipped) -> None:  # type: ignore[no-untyped-def]
    sc, index = load_shipped("case2")
    first = run(sc, index).order[0]
    other = next(n for n in sc.world.names if n != first)
    # at tick 2, while 'pick <first>' is running, a person puts another box right at the gripper
    g = sc.world.gripper_start
    move = Disturbance("move", other, (g[0], g[1], 0.025), at=1.5 / sc.world.tick_hz)
    r, world = run_slow(replace(sc, disturbances=(move,)), index, "always")
    assert r.outcome == "goal"
    ((tick, e),) = events(r, "preempted")[:1]
    assert e == {"kind": "preempted", "subtask": f"sort {first}", "by": f"sort {other}"}
    assert world.cancelled[0] == f"pick {first}"
    assert r.records[tick - 1].loaded == f"sort {other}"


def test_no_preemption_while_holding_under_the_default_policy(load_shipped) -> None:  # type: ignore[no-untyped-def]
    sc, index = load_shipped("case2")
    first = run(sc, index).order[0]
    other = next(n for n in sc.world.names if n != first)
    # 'pick' completes at tick 5; at tick 7 (holding, 'place' running) another box lands at the gripper
    move = Disturbance("move", other, (0.3, 0.0, 0.025), at=6.5 / sc.world.tick_hz)
    r, world = run_slow(replace(sc, disturbances=(move,)), index, "hysteresis")
    assert r.outcome == "goal"
    assert events(r, "preempted") == []
    assert world.cancelled == []
    assert r.order[0] == first


def test_never_policy_finishes_the_loaded_subtree(load_shipped) -> None:  # type: ignore[no-untyped-def]
    sc, index = load_shipped("case2")
    first = run(sc, index).order[0]
    other = next(n for n in sc.world.names if n != first)
    g = sc.world.gripper_start
    move = Disturbance("move", other, (g[0], g[1], 0.025), at=1.5 / sc.world.tick_hz)
    r, world = run_slow(replace(sc, disturbances=(move,)), index, "never")
    assert r.outcome == "goal"
    assert events(r, "preempted") == [] and world.cancelled == []
    assert r.order[0] == first


def test_a_failed_subtask_fails_the_run_with_its_reason(load_shipped) -> None:  # type: ignore[no-untyped-def]
    sc, index = load_shipped("case1")

    class Broken(InstantWorld):
        def skill(self, verb: Any, params: Any) -> Any:  # type: ignore[override]
            class S:
                def start(self) -> None: ...
                def poll(self) -> SkillStatus:
                    return SkillStatus(SkillState.FAILED, "grasp slipped", FailureReason.SLIPPED)

                def cancel(self) -> None: ...

            return S() if verb == "pick" else super().skill(verb, params)

    r = run(sc, index, Broken(sc.world))
    assert r.outcome == "failed" and r.reason is FailureReason.SLIPPED
    assert r.message == "subtask 'sort b_box' failed: pick b_box: grasp slipped"
    assert r.summary()["reason"] == "slipped"
    subs = list(sc.subtasks)
    subs[0] = replace(subs[0], retries=2)
    r = run(replace(sc, subtasks=tuple(subs)), index, Broken(sc.world))
    assert r.outcome == "failed"
    assert [e["retries_left"] for _, e in events(r, "retry")] == [1, 0]
    assert [e["subtask"] for _, e in events(r, "loaded")] == ["sort b_box"] * 3


def test_tick_budget_ends_the_run(load_shipped) -> None:  # type: ignore[no-untyped-def]
    sc, index = load_shipped("case1")
    r = run(sc, index, max_ticks=3)
    assert r.outcome == "budget" and r.ticks == 3
    assert r.message == "budget exhausted after 3 ticks (0.1 s of sim time) without reaching the goal"


def test_same_scenario_same_trace(load_shipped, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    sc, index = load_shipped("case2")
    traces = []
    for i in range(2):
        path = tmp_path / f"t{i}.jsonl"
        run(sc, index, trace=path)
        lines = [json.loads(x) for x in path.read_text().splitlines()]
        lines = [r for r in lines if r["record"] == "tick"]  # trace format 2: header and summary aside
        for rec in lines:
            rec.pop("tick_ns")
        traces.append(lines)
    assert traces[0] == traces[1]
    assert len(traces[0]) == 7


def test_other_seed_other_layout(load_shipped) -> None:  # type: ignore[no-untyped-def]
    a, _ = load_shipped("case2")
    b, _ = load_shipped("case2", seed=1)
    c, _ = load_shipped("case2")
    assert a.world.objects == c.world.objects
    assert a.world.objects != b.world.objects


def test_unknown_action_is_an_error_at_load_time(load_shipped, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    from rbt_cli.errors import InstantiationError
    from rbt_cli.ltm.loader import load_ltm

    ltm = tmp_path / "ltm"
    ltm.mkdir()
    root = Path(__file__).resolve().parents[2] / "ltm"
    (ltm / "rbt.json").write_bytes((root / "rbt.json").read_bytes())
    (ltm / "sort_box.json").write_text(
        (root / "sort_box.json").read_text().replace("A(place {box})", "A(plaec {box})"), encoding="utf-8"
    )
    sc, _ = load_shipped("case1")
    with pytest.raises(InstantiationError) as e:
        run(sc, load_ltm(ltm))
    msgs = sorted({p.message for p in e.value.problems})
    assert msgs == [
        "unknown action 'plaec b_box' in mode 'instant' (did you mean 'place {a}'?)",
        "unknown action 'plaec g_box' in mode 'instant' (did you mean 'place {a}'?)",
        "unknown action 'plaec r_box' in mode 'instant' (did you mean 'place {a}'?)",
    ]


def test_trace_statuses_hold_only_the_nodes_this_tick_visited(load_shipped) -> None:  # type: ignore[no-untyped-def]
    sc, index = load_shipped("case1")
    r = run(sc, index, trace_statuses=True)
    init_action, load_action = "0.1.0.1", "0.1.1.1.0.1"  # under sequence_1 / fallback_1's first child
    assert r.records[0].statuses is not None
    assert r.records[0].statuses[init_action] == "SUCCESS"  # tick 1 initialises the blackboard
    assert r.records[0].statuses[load_action] == "SUCCESS"  # and loads sort b_box
    assert init_action not in (r.records[3].statuses or {})  # tick 4 does neither
    assert load_action not in (r.records[3].statuses or {})
    assert r.records[3].statuses["0.1.1.1.1"] == "SUCCESS"  # the loaded subtree ran to SUCCESS


def test_a_delayed_disturbance_fires_after_its_condition_first_held(load_shipped) -> None:  # type: ignore[no-untyped-def]
    from rbt_cli.runtime.disturber import Disturber

    d = Disturbance("knock", "b_box", None, when="b_box placed", delay=0.1)
    disturber = Disturber((d,))
    assert disturber.due(0.0, {"b_box placed": False}) == []
    assert disturber.due(0.5, {"b_box placed": True}) == []  # armed at 0.5
    assert disturber.due(0.55, {"b_box placed": False}) == []  # no longer holds: still armed
    assert disturber.due(0.6, {"b_box placed": False}) == [d]  # 0.1 s after it first held
    assert disturber.due(0.7, {"b_box placed": True}) == []  # fired once


def test_instant_place_of_a_box_not_held_fails_as_in_the_simulator(load_shipped) -> None:  # type: ignore[no-untyped-def]
    sc, _ = load_shipped("case1")
    world = InstantWorld(sc.world)
    skill = world.skill("place", {"a": "b_box"})
    skill.start()
    assert skill.poll() == SkillStatus(SkillState.FAILED, "not holding b_box", FailureReason.NOT_HOLDING)
