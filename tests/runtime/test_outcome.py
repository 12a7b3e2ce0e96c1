"""When a run ends, as a pure function of one tick: goal, retry, failure, deadlock, budget."""

from __future__ import annotations

from py_trees.common import Status

from rbt_cli.events import Event, EventKind, FailureReason, Outcome
from rbt_cli.runtime.outcome import GO_ON, Budget, TickResult, decide

BUDGET = Budget(ticks=100, sim_time_s=10.0)


def tick(status: Status = Status.RUNNING, **kw: object) -> TickResult:
    fields: dict[str, object] = {
        "tick": 5,
        "time": 1.0,
        "status": status,
        "events": (),
        "loaded": "sort b_box",
    }
    fields.update({"retries_left": 0, **kw})
    return TickResult(**fields)  # type: ignore[arg-type]


def test_a_running_tree_within_budget_goes_on() -> None:
    assert decide(tick(), BUDGET) is GO_ON


def test_success_is_the_goal() -> None:
    v = decide(tick(Status.SUCCESS), BUDGET)
    assert (v.outcome, v.message, v.reason) == (Outcome.GOAL, "goal reached after 5 ticks", None)
    assert [e.as_dict() for e in v.events] == [{"kind": "goal"}]


def test_a_failure_with_retries_left_is_retried_and_the_run_goes_on() -> None:
    v = decide(tick(Status.FAILURE, retries_left=2, failure="pick b_box: grasp slipped"), BUDGET)
    assert v.outcome is None and v.retry
    assert [e.as_dict() for e in v.events] == [
        {"kind": "retry", "subtask": "sort b_box", "reason": "pick b_box: grasp slipped", "retries_left": 1}
    ]


def test_a_failure_without_retries_fails_the_run_with_its_reason() -> None:
    t = tick(Status.FAILURE, failure="pick b_box: grasp slipped", failure_code=FailureReason.SLIPPED)
    v = decide(t, BUDGET)
    assert (v.outcome, v.reason) == (Outcome.FAILED, FailureReason.SLIPPED)
    assert v.message == "subtask 'sort b_box' failed: pick b_box: grasp slipped"
    assert [e.kind for e in v.events] == [EventKind.FAILED]


def test_a_failure_outside_any_subtask_names_the_tree() -> None:
    v = decide(tick(Status.FAILURE, loaded=None), BUDGET)
    assert (
        v.message == "subtask 'the tree' failed: a subtree returned FAILURE"
        and v.reason is FailureReason.OTHER
    )


def test_a_deadlock_event_ends_the_run_listing_unmet_preconditions() -> None:
    unmet = {"sort g_box": ["b_box placed"], "sort r_box": []}
    v = decide(tick(events=(Event(EventKind.DEADLOCK, detail={"unmet": unmet}),)), BUDGET)
    assert (v.outcome, v.reason) == (Outcome.DEADLOCK, FailureReason.DEADLOCK)
    assert v.message == (
        "deadlock: no subtask is active and the goal is not reached; 'sort g_box' needs 'b_box placed'"
    )


def test_the_budget_ends_the_run_on_ticks_or_sim_time() -> None:
    for t in (tick(tick=100), tick(time=10.0)):
        v = decide(t, BUDGET)
        assert (v.outcome, v.reason) == (Outcome.BUDGET, FailureReason.BUDGET)
    assert decide(tick(tick=100), BUDGET).message == (
        "budget exhausted after 100 ticks (1.0 s of sim time) without reaching the goal"
    )


def test_a_retry_on_the_last_tick_of_the_budget_still_ends_it() -> None:
    v = decide(tick(Status.FAILURE, tick=100, retries_left=1), BUDGET)
    assert v.outcome is Outcome.BUDGET and v.retry and [e.kind for e in v.events] == [EventKind.RETRY]
