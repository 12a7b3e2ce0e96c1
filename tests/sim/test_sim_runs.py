"""Whole sorting runs in the pybullet world, checked from the world's poses (marked ``sim``)."""

from __future__ import annotations

import math
from typing import Any

import pytest

from rbt_cli.builtin import builtin_registry
from rbt_cli.runtime import Observer, RunOptions, RunResult, TickRecord, run_scenario

pytestmark = pytest.mark.sim


class Decisions(Observer):
    """At every load: which subtask was loaded, and the sensed distance of every active subtask's box."""

    def __init__(self, sc: Any) -> None:
        self.objects = {st.name: st.bound_object for st in sc.subtasks}
        self.seen: list[dict[str, Any]] = []

    def ticked(self, rec: TickRecord) -> None:
        assert rec.observation is not None
        for e in rec.as_dict()["events"]:
            if e["kind"] == "loaded":
                active = {self.objects[n] for n, p in rec.priorities.items() if p is not None}
                dist = {o: rec.observation.values[f"distance {o}"] for o in active}
                self.seen.append({"tick": rec.tick, "loaded": e["object"], "distances": dist})


def sim_run(load_shipped: Any, name: str, **kw: Any) -> tuple[RunResult, Any, list[dict[str, Any]]]:
    sc, index = load_shipped(name)
    decisions = Decisions(sc)
    result = run_scenario(sc, index, builtin_registry(), RunOptions(**kw), observers=[decisions])
    return result, sc, decisions.seen


def assert_all_on_target(result: RunResult, sc: Any) -> None:
    for o in sc.world.objects:
        pos = result.extra["boxes"][o.name]["position"]
        assert math.dist(pos[:2], o.target[:2]) <= sc.world.place_tolerance, (o.name, pos, o.target)
        assert abs(pos[2] - o.target[2]) < 0.01, (o.name, pos)
        assert result.extra["boxes"][o.name]["placed"] is True


def test_case1_sorts_in_the_fixed_order(load_shipped) -> None:  # type: ignore[no-untyped-def]
    r, sc, _ = sim_run(load_shipped, "case1")
    assert r.outcome == "goal", r.message
    assert r.order == ["b_box", "g_box", "r_box"]
    assert (r.nodes_min, r.nodes_max) == (19, 22)
    assert_all_on_target(r, sc)


def test_case2_takes_the_closest_box_at_every_decision(load_shipped) -> None:  # type: ignore[no-untyped-def]
    r, sc, decisions = sim_run(load_shipped, "case2")
    assert r.outcome == "goal", r.message
    assert len(decisions) == 3 and sorted(r.order) == ["b_box", "g_box", "r_box"]
    for d in decisions:
        assert d["loaded"] == min(d["distances"], key=d["distances"].__getitem__), d
    assert r.preemptions == 0
    assert_all_on_target(r, sc)


def test_disturbance_reprioritises_and_preempts(load_shipped) -> None:  # type: ignore[no-untyped-def]
    r, sc, _ = sim_run(load_shipped, "disturbance")
    assert r.outcome == "goal", r.message
    kinds = [[e["kind"] for e in rec.as_dict()["events"]] for rec in r.records]
    tick = next(i for i, k in enumerate(kinds) if "disturbance" in k)
    assert kinds[tick] == ["disturbance", "preempted", "loaded"]
    assert r.preemptions == 1
    assert r.order[0] == "r_box" and r.order[-1] == "r_box"
    assert_all_on_target(r, sc)


def test_knocked_off_box_is_sorted_a_second_time(load_shipped) -> None:  # type: ignore[no-untyped-def]
    r, sc, _ = sim_run(load_shipped, "knocked-off")
    assert r.outcome == "goal", r.message
    flips = [e for rec in r.records for e in rec.as_dict()["events"] if e["kind"] == "postcondition"]
    r_flips = [e["value"] for e in flips if e["condition"] == "r_box placed"]
    assert r_flips == [True, False, True]
    assert r.order.count("r_box") == 2
    assert_all_on_target(r, sc)


def test_same_seed_same_sim_trace(load_shipped) -> None:  # type: ignore[no-untyped-def]
    a, _, _ = sim_run(load_shipped, "case2", max_ticks=150)
    b, _, _ = sim_run(load_shipped, "case2", max_ticks=150)
    strip = [
        [{k: v for k, v in rec.as_dict().items() if k != "tick_ns"} for rec in r.records] for r in (a, b)
    ]
    assert strip[0] == strip[1]
    assert a.extra["boxes"] == b.extra["boxes"]
