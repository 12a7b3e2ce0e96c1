"""Objects that come and go (SPEC §5), and runs that make no progress, tick by tick in the instant world."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from rbt_cli.builtin import builtin_registry
from rbt_cli.events import FailureReason
from rbt_cli.runtime import RunOptions, RunResult, run_scenario
from rbt_cli.runtime.progress import ATTEMPTS, ProgressWatch
from rbt_cli.scenario import Scenario
from rbt_cli.tabletop.instant import InstantWorld
from rbt_cli.worlds.base import Disturbance, SkillStatus, Vec3


def run(scenario: Scenario, index: Any, world: Any = None) -> RunResult:
    return run_scenario(
        replace(scenario, kind="instant"), index, builtin_registry(), RunOptions(), world=world
    )


def events(result: RunResult, kind: str) -> list[tuple[int, dict[str, Any]]]:
    return [(r.tick, e) for r in result.records for e in r.as_dict()["events"] if e["kind"] == kind]


def _absent(sc: Scenario, name: str) -> Scenario:
    objects = tuple(replace(o, present=False) if o.name == name else o for o in sc.world.objects)
    return replace(sc, world=replace(sc.world, objects=objects))


def test_a_pending_spawn_is_waited_for_then_its_object_is_sorted(load_shipped) -> None:  # type: ignore[no-untyped-def]
    sc, index = load_shipped("case2", kind="instant")
    sc = _absent(sc, "r_box")
    sc = replace(sc, disturbances=(Disturbance("spawn", "r_box", at=1.0),))
    r = run(sc, index)
    assert r.outcome == "goal"
    spawned = events(r, "disturbance")
    assert [(e["action"], e["object"]) for _, e in spawned] == [("spawn", "r_box")]
    spawn_tick = spawned[0][0]
    assert spawn_tick == 31  # 1.0 s at 30 Hz: sim time 1.0 is the start of tick 31
    # before the spawn, its subtask is inactive (None), and the two others are sorted first
    assert all(rec.priorities["sort r_box"] is None for rec in r.records[: spawn_tick - 1])
    # without the spawn r_box is closest and goes first (case 2's order is r, g, b); here it goes last
    assert r.order == ["g_box", "b_box", "r_box"]
    # the run idled, waiting: no deadlock while the spawn was pending
    assert events(r, "deadlock") == []
    # g_box and b_box were sorted by tick 6; ticks 6-30 idled with nothing active, then r_box loaded
    assert all(set(rec.priorities.values()) == {None} for rec in r.records[6 : spawn_tick - 1])
    assert r.ticks == 33
    assert r.summary()["objects"]["r_box"]["present"] is True


def test_without_a_spawn_an_absent_object_is_a_deadlock(load_shipped) -> None:  # type: ignore[no-untyped-def]
    sc, index = load_shipped("case2", kind="instant")
    r = run(_absent(sc, "r_box"), index)
    assert r.outcome == "deadlock" and r.reason is FailureReason.DEADLOCK
    assert "'sort r_box' needs 'r_box present'" in r.message


def test_a_removed_object_no_longer_counts_toward_the_goal(load_shipped) -> None:  # type: ignore[no-untyped-def]
    sc, index = load_shipped("case2", kind="instant")
    sc = replace(sc, disturbances=(Disturbance("remove", "g_box", at=0.0),))
    r = run(sc, index)
    assert r.outcome == "goal"
    (tick, e), *_ = events(r, "disturbance")
    assert tick == 1 and e["dropped"] == ["sort g_box"]
    assert "g_box" not in r.order and sorted(r.order) == ["b_box", "r_box"]
    assert all(rec.priorities["sort g_box"] is None for rec in r.records)
    objects = r.summary()["objects"]
    assert objects["g_box"] == {"position": None, "orientation": None, "present": False}
    assert objects["b_box"]["present"] is True and objects["b_box"]["position"] == [0.4, -0.38, 0.035]


def test_removing_the_loaded_subtasks_object_unloads_it_instead_of_failing_the_run(load_shipped) -> None:  # type: ignore[no-untyped-def]
    sc, index = load_shipped("case2", kind="instant")  # closest first, no preconditions
    first = run(sc, index).order[0]
    r = run(replace(sc, disturbances=(Disturbance("remove", first, at=1.5 / 30),)), index)
    assert r.outcome == "goal" and events(r, "failed") == []
    (tick, e), *_ = events(r, "disturbance")
    assert e["dropped"] == [f"sort {first}"] and r.records[tick - 2].loaded == f"sort {first}"
    assert r.records[tick - 1].loaded != f"sort {first}"  # its subtree went with it; the next one loads
    assert first not in r.order[1:]
    # case 1: the others need b_box placed: an honest deadlock saying so, not "pick b_box: not in the scene"
    sc, index = load_shipped("case1", kind="instant")
    r = run(replace(sc, disturbances=(Disturbance("remove", "b_box", at=1.5 / 30),)), index)
    assert r.outcome == "deadlock" and events(r, "failed") == []
    assert r.message.endswith(
        "'sort g_box' needs 'b_box placed'; 'sort r_box' needs 'b_box placed', 'g_box placed'"
    )


class _Misplacing(InstantWorld):
    """Every place of ``victim`` succeeds, but puts it 5 cm beside its target: never placed."""

    victim = "b_box"

    def act(self, verb: str, params: Any) -> SkillStatus:
        status = super().act(verb, params)
        if verb == "place" and params.get("a") == self.victim:
            x, y, z = self.states[self.victim].position
            moved: Vec3 = (x + 0.05, y, z)
            self.states[self.victim].position = moved
        return status


def test_a_subtask_that_goes_round_in_circles_ends_the_run(load_shipped) -> None:  # type: ignore[no-untyped-def]
    sc, index = load_shipped("case1", kind="instant")
    r = run(sc, index, world=_Misplacing(sc.world))
    assert r.outcome == "failed" and r.reason is FailureReason.NO_PROGRESS
    assert r.message == (
        f"no progress: subtask 'sort b_box' started 'pick b_box' {ATTEMPTS} times without b_box coming "
        "closer to its goal"
    )
    # loaded at tick 1; from tick 2 a pick and a place every tick (instant skills end at once); the first
    # place brings b_box as close as it ever gets (tick 3 senses it): 5 more picks, far before the budget
    assert r.ticks == ATTEMPTS + 2
    ((tick, failed),) = events(r, "failed")
    assert tick == r.ticks and failed["subtask"] == "sort b_box"


def test_a_knocked_off_box_is_not_a_stall(load_shipped) -> None:  # type: ignore[no-untyped-def]
    sc, index = load_shipped("knocked-off", kind="instant")
    r = run(sc, index)
    assert r.outcome == "goal"


def test_progress_is_a_postcondition_gained_or_the_goal_coming_closer() -> None:
    from rbt_cli.tree.context import SubtaskState
    from rbt_cli.tree.spec import Stimulus, SubtaskSpec

    spec = SubtaskSpec("s", "t", (("a", "x"),), (), ("x placed",), Stimulus())
    st = SubtaskState(spec, 0, None, 1, lambda bb: 0.0, (), ("x placed",), objects=("x",),  # type: ignore[arg-type]
                      goal_value="distance x to target")  # fmt: skip
    watch = ProgressWatch([st], attempts=3)
    far = {"distance x to target": 0.5}
    assert watch.update("s", ["pick x"], "", {}, far) is None
    assert watch.update("s", ["pick x"], "", {}, far) is None
    # 2 cm closer than ever: progress, the count starts again
    assert watch.update("s", ["pick x"], "", {}, {"distance x to target": 0.48}) is None
    assert watch.update("s", ["pick x"], "pick x: grasp slipped", {}, far) is None
    stall = watch.update("s", ["pick x"], "pick x: grasp slipped", {}, far)
    assert stall is not None and stall.attempts == 3
    assert stall.message.endswith("what kept failing: pick x: grasp slipped (x2)")
    watch.disturbed("x")  # a person moved x: legitimately undone, count afresh
    assert watch.update("s", ["pick x"], "", {}, far) is None


def test_a_subtree_that_succeeds_without_its_subtasks_post_is_a_stall_after_idle_s() -> None:
    from rbt_cli.runtime.progress import IDLE_S
    from rbt_cli.tree.context import SubtaskState
    from rbt_cli.tree.spec import Stimulus, SubtaskSpec

    spec = SubtaskSpec("s", "t", (("a", "x"),), (), ("y placed",), Stimulus())
    st = SubtaskState(spec, 0, None, 1, lambda bb: 0.0, (), ("y placed",), objects=("x",))  # type: ignore[arg-type]
    watch = ProgressWatch([st])
    dt = 1 / 30
    assert watch.update("s", ["pick x"], "", {}, {}, 0.0, succeeded=False) is None
    t = dt
    while t < IDLE_S:  # its subtree succeeds, nothing starts, 'y placed' does not hold: not yet
        assert watch.update("s", [], "", {}, {}, t, succeeded=True) is None
        t += dt
    stall = watch.update("s", [], "", {}, {}, t + dt, succeeded=True)
    assert stall is not None and stall.missing == ("y placed",)
    assert stall.message == (
        "no progress: the subtree of subtask 's' succeeds but its postcondition 'y placed' does not hold, "
        f"and nothing is left to start ({round(t, 3):g} s); does its 'post' name what its template does?"
    )
    # the world settling (post holds a moment later) or a skill starting again is no stall
    watch = ProgressWatch([st])
    assert watch.update("s", [], "", {}, {}, 0.0, succeeded=True) is None
    assert watch.update("s", ["pick x"], "", {}, {}, IDLE_S, succeeded=True) is None
    assert watch.update("s", [], "", {"y placed": True}, {}, 2 * IDLE_S, succeeded=True) is None


def test_a_post_its_template_never_makes_true_ends_the_run_soon_not_at_the_budget(load_shipped) -> None:  # type: ignore[no-untyped-def]
    from rbt_cli.runtime.progress import IDLE_S

    sc, index = load_shipped("case1", kind="instant")
    first = replace(sc.subtasks[0], post=("g_box placed",))  # sort_box_root{b_box} places b_box only
    r = run(replace(sc, subtasks=(first, *sc.subtasks[1:])), index)
    assert r.outcome == "failed" and r.reason is FailureReason.NO_PROGRESS
    assert r.message.startswith(
        "no progress: the subtree of subtask 'sort b_box' succeeds but its postcondition 'g_box placed' "
        "does not hold, and nothing is left to start"
    )
    # b_box is placed at tick 3 (pick at 2, place at 3); then IDLE_S of success without the post
    assert r.ticks == 3 + round(IDLE_S * sc.world.tick_hz) + 1


def test_a_disturbance_the_run_never_reached_is_said_not_dropped(load_shipped) -> None:  # type: ignore[no-untyped-def]
    sc, index = load_shipped("case1", kind="instant")
    sc = replace(sc, disturbances=(Disturbance("move", "r_box", (0.4, 0.3, 0.025), at=60.0, label="late"),))
    r = run(sc, index)
    assert r.outcome == "goal" and r.ticks == 7
    assert r.summary()["unfired"] == [{"action": "move", "object": "r_box", "label": "late"}]
