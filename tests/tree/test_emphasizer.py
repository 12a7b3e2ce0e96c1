"""The Emphasizer against the paper's eq. (1), with hand-computed values, and the preemption it causes.

eq. (1): eps(theta) = 1 for theta <= theta_min, (theta - theta_max) / (theta_min - theta_max) between,
0 for theta >= theta_max. With theta_min = 0.05 m and theta_max = 1 m (the defaults), the denominator is
-0.95, so theta = 0.24 gives 0.76 / 0.95 = 0.8, 0.43 gives 0.6, 0.335 gives 0.7, 0.3825 gives 0.65,
0.1925 gives 0.85, 0.81 gives 0.2.

The tree is the shipped generic RBT (``rbt_root``) over two sort-box subtasks, ``sort a`` and ``sort b``,
each with the ``value`` stimulus reading ``distance a`` / ``distance b``, ticked against a world whose
sensed values the test sets by hand and whose skills run until cancelled.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import pytest

from rbt_cli.events import EventKind
from rbt_cli.tree.builtins import builtin_registry
from rbt_cli.tree.emphasizer import eps
from rbt_cli.tree.rbt import Rbt
from rbt_cli.tree.spec import Preemption, Stimulus, SubtaskSpec
from rbt_cli.worlds.base import RUNNING, Observation, SkillPattern, SkillStatus, Vocabulary

OBJECTS = ("a", "b")


@pytest.mark.parametrize(
    ("theta", "expected"),
    [
        (0.0, 1.0),  # below theta_min: saturates at 1
        (0.05, 1.0),  # at theta_min
        (0.24, 0.8),
        (0.43, 0.6),
        (0.81, 0.2),
        (1.0, 0.0),  # at theta_max
        (3.0, 0.0),  # beyond theta_max: saturates at 0
    ],
)
def test_eps_is_equation_1_at_the_bounds_and_between(theta: float, expected: float) -> None:
    assert eps(theta, 0.05, 1.0) == pytest.approx(expected, abs=1e-12)


def test_eps_is_linear_between_other_bounds() -> None:
    # theta_min 0.1, theta_max 0.5: the slope is -1 / 0.4 = -2.5 per metre
    assert [eps(t, 0.1, 0.5) for t in (0.1, 0.2, 0.3, 0.4, 0.5)] == pytest.approx([1.0, 0.75, 0.5, 0.25, 0.0])


class Held:
    """A skill that runs until it is cancelled; the world remembers each start and each cancel."""

    def __init__(self, world: ValueWorld, label: str) -> None:
        self.world, self.label = world, label

    def start(self) -> None:
        self.world.started.append(self.label)

    def poll(self) -> SkillStatus:
        return RUNNING

    def cancel(self) -> None:
        self.world.cancelled.append(self.label)


class ValueWorld:
    """A world whose conditions, values and held object the test sets before each tick."""

    def __init__(self) -> None:
        self.values: dict[str, float] = {}
        self.conditions: dict[str, bool] = {}
        self.holding: str | None = None
        self.started: list[str] = []
        self.cancelled: list[str] = []

    def sense(self) -> Observation:
        return Observation(0.0, dict(self.conditions), dict(self.values), self.holding)

    def skill(self, verb: str, params: Mapping[str, str]) -> Held:
        return Held(self, f"{verb} {params['a']}")

    def halt(self) -> None: ...
    def close(self) -> None: ...


def vocabulary() -> Vocabulary:
    conditions = frozenset(f"{o} {c}" for o in OBJECTS for c in ("picked", "placed"))
    skills = (SkillPattern("pick {a}", "pick", ("a",)), SkillPattern("place {a}", "place", ("a",)))
    return Vocabulary(conditions, frozenset(f"distance {o}" for o in OBJECTS), skills, OBJECTS)


def subtask(obj: str, pre: tuple[str, ...] = ()) -> SubtaskSpec:
    return SubtaskSpec(
        f"sort {obj}", "sort_box_root", (("box", obj),), pre, (f"{obj} placed",),
        Stimulus("value", obj, 0.05, 1.0, f"distance {obj}"),
    )  # fmt: skip


class Driver:
    """The RBT of two subtasks, ticked by hand: ``tick(a=..., b=...)`` sets the distances first."""

    def __init__(
        self, shipped_index: Any, preemption: Preemption = Preemption(), **pre: tuple[str, ...]
    ) -> None:
        self.world = ValueWorld()
        subtasks = [subtask(o, pre.get(o, ())) for o in OBJECTS]
        self.rbt = Rbt(shipped_index, "rbt_root", subtasks, builtin_registry(), vocabulary(), mode="test",
                       preemption=preemption, presence_changes=False)  # fmt: skip
        self.rbt.attach(self.world)  # type: ignore[arg-type]
        self.world.conditions = dict.fromkeys(vocabulary().conditions, False)

    def tick(self, **distances: float) -> list[tuple[str, str, str]]:
        """One tick; returns its events as (kind, subtask, by)."""
        self.world.values.update({f"distance {o}": d for o, d in distances.items()})
        self.rbt.sense()
        self.rbt.tick()
        return [(e.kind.value, e.subtask, e.detail.get("by", "")) for e in self.rbt.take_events()]

    @property
    def priorities(self) -> dict[str, float | None]:
        return dict(self.rbt.bb.priorities)

    @property
    def loaded(self) -> str | None:
        return self.rbt.loaded.name if self.rbt.loaded is not None else None


def test_the_emphasizer_writes_each_subtasks_eq_1_priority(shipped_index: Any) -> None:
    d = Driver(shipped_index)
    for (a, b), expected in [
        ((0.24, 0.81), (0.8, 0.2)),
        ((0.0, 1.0), (1.0, 0.0)),  # at and beyond the bounds
        ((0.05, 5.0), (1.0, 0.0)),
        ((0.43, 0.335), (0.6, 0.7)),
    ]:
        d.tick(a=a, b=b)
        assert d.priorities == pytest.approx({"sort a": expected[0], "sort b": expected[1]}, abs=1e-12)


def test_an_inactive_subtask_has_no_priority(shipped_index: Any) -> None:
    d = Driver(shipped_index, b=("a placed",))  # b waits for a
    d.tick(a=0.43, b=0.05)
    assert d.priorities == pytest.approx({"sort a": 0.6, "sort b": None})
    assert d.loaded == "sort a"  # the only active subtask, though b is closer
    d.world.conditions["a placed"] = True  # a is done: inactive; b's precondition now holds
    d.tick(a=0.43, b=0.24)
    assert d.priorities == pytest.approx({"sort a": None, "sort b": 0.8})
    assert d.loaded == "sort b"


def test_the_highest_priority_is_loaded_first(shipped_index: Any) -> None:
    d = Driver(shipped_index)
    assert d.tick(a=0.81, b=0.24) == [("loaded", "sort b", "")]
    assert d.world.started == []  # the slot is ticked from the next tick on
    assert d.tick(a=0.81, b=0.24) == []
    assert d.world.started == ["pick b"]


def test_ties_break_by_raw_theta_then_by_declaration_order(shipped_index: Any) -> None:
    # both beyond theta_max: eps saturates at 0 for both, and the closer one wins
    d = Driver(shipped_index)
    d.tick(a=3.0, b=1.5)
    assert d.priorities == {"sort a": 0.0, "sort b": 0.0}
    assert d.loaded == "sort b"
    # both within theta_min: eps saturates at 1 for both, and the closer one wins
    d = Driver(shipped_index)
    d.tick(a=0.04, b=0.01)
    assert d.priorities == {"sort a": 1.0, "sort b": 1.0}
    assert d.loaded == "sort b"
    # the same theta: the first declared wins
    d = Driver(shipped_index)
    d.tick(a=0.43, b=0.43)
    assert d.loaded == "sort a"


def test_hysteresis_preempts_only_beyond_the_margin(shipped_index: Any) -> None:
    d = Driver(shipped_index)  # hysteresis, margin 0.1
    assert d.tick(a=0.43, b=0.81) == [("loaded", "sort a", "")]  # 0.6 against 0.2
    assert d.tick(a=0.43, b=0.81) == []  # pick a starts
    # b now wins by 0.65 - 0.6 = 0.05, not by more than the margin: a stays
    assert d.tick(a=0.43, b=0.3825) == []
    assert d.loaded == "sort a" and d.world.cancelled == []
    # b wins by 0.8 - 0.6 = 0.2 > 0.1: the Emphasizer raises 'priority changed', a is preempted, its
    # running pick cancelled, and the Instantiator loads b in the same tick
    assert d.tick(a=0.43, b=0.24) == [("preempted", "sort a", "sort b"), ("loaded", "sort b", "")]
    assert d.loaded == "sort b"
    assert d.world.cancelled == ["pick a"]
    # back within the margin of b (0.8 against 0.85): no switch back; b's pick starts
    assert d.tick(a=0.1925, b=0.24) == []
    assert d.loaded == "sort b"
    assert d.world.started == ["pick a", "pick b"] and d.world.cancelled == ["pick a"]


def test_hysteresis_never_preempts_while_an_object_is_held(shipped_index: Any) -> None:
    d = Driver(shipped_index)
    d.tick(a=0.81, b=3.0)  # a loaded at 0.2
    d.world.holding = "a"
    assert d.tick(a=0.81, b=0.0) == []  # b at 1.0: a lead of 0.8, but a is held
    assert d.loaded == "sort a"
    d.world.holding = None
    assert d.tick(a=0.81, b=0.0) == [("preempted", "sort a", "sort b"), ("loaded", "sort b", "")]


def test_while_holding_lets_hysteresis_preempt_a_held_object(shipped_index: Any) -> None:
    d = Driver(shipped_index, Preemption("hysteresis", 0.1, while_holding=True))
    d.tick(a=0.81, b=3.0)
    d.world.holding = "a"
    assert d.tick(a=0.81, b=0.0) == [("preempted", "sort a", "sort b"), ("loaded", "sort b", "")]


def test_a_wider_margin_holds_a_switch_that_the_default_makes(shipped_index: Any) -> None:
    d = Driver(shipped_index, Preemption("hysteresis", 0.3))
    d.tick(a=0.43, b=0.81)  # a at 0.6
    assert d.tick(a=0.43, b=0.24) == []  # b at 0.8: 0.2 is not more than 0.3
    assert d.tick(a=0.43, b=0.05) == [("preempted", "sort a", "sort b"), ("loaded", "sort b", "")]  # 0.4


def test_always_switches_on_any_lead_and_never_does_not_switch(shipped_index: Any) -> None:
    d = Driver(shipped_index, Preemption("always"))
    d.tick(a=0.43, b=0.81)
    assert d.tick(a=0.43, b=0.3825) == [("preempted", "sort a", "sort b"), ("loaded", "sort b", "")]
    d = Driver(shipped_index, Preemption("never"))
    d.tick(a=0.43, b=0.81)
    assert d.tick(a=0.43, b=0.0) == []
    assert d.loaded == "sort a"


def test_a_finished_subtask_gives_way_at_once(shipped_index: Any) -> None:
    d = Driver(shipped_index)
    d.tick(a=0.24, b=0.335)  # a at 0.8, b at 0.7
    d.world.conditions["a placed"] = True
    events = d.tick(a=0.24, b=0.335)
    assert events == [("loaded", "sort b", "")]  # a load, not a preemption: a is done
    assert EventKind.PREEMPTED.value not in {k for k, _, _ in events}
