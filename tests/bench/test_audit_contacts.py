"""What the contacts audit counts (:class:`rbt_cli.bench.audit.ContactWatch`): the hand still at the
object it pushed on the tick after the tree ended the push is the push's, not a touch of something
it does not hold (push seed 12: the fingers at the slab for one tick). No physics: a stand-in world."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace
from typing import Any

from rbt_cli.bench.audit import ContactWatch, watched_run
from rbt_cli.worlds.base import SkillInfo


class _Physics:
    def __init__(self) -> None:
        self.touching: dict[int, list[int]] = {}  # body -> robot links touching it

    def getContactPoints(self, bodyA: int, bodyB: int) -> list[tuple[Any, ...]]:
        return [
            (0, bodyA, bodyB, link, -1, (0, 0, 0), (0, 0, 0), (0, 0, 1), -0.001)
            for link in self.touching.get(bodyB, [])
        ]


class _World:
    """As much of a PandaWorld as the watch reads."""

    def __init__(self) -> None:
        self.physics = _Physics()
        self.arm = SimpleNamespace(body=1)
        self.scene = SimpleNamespace(bodies={"slab": 2, "box": 3})
        self.config = SimpleNamespace(names=("slab", "box"))
        self.holding = None
        self.time = 0.0
        self.skill: SkillInfo | None = None

    def sense(self) -> Any:
        return SimpleNamespace(skill=self.skill)

    def state(self, name: str) -> Any:
        return SimpleNamespace(present=True)


def test_the_hand_at_what_it_pushed_after_the_push_ends_is_the_push() -> None:
    world = _World()
    watch = ContactWatch(world)  # type: ignore[arg-type]
    world.skill = SkillInfo("push", (("a", "slab"), ("r", "goal")), "push")
    world.physics.touching = {2: [9, 10]}
    watch()
    world.skill, world.time = None, 0.033  # the tree ended the push on the tick its goal held
    world.physics.touching = {2: [10]}
    watch()
    assert [(e["kind"], e["object"], e["skill"]) for e in watch.events] == [
        ("push", "slab", "push"),
        ("push", "slab", ""),
    ]
    # anything else the hand meets then is not the push's; nor is the slab once another skill ran
    world.physics.touching = {3: [8]}
    watch()
    world.skill = SkillInfo("pick", (("a", "box"),), "rise")
    watch()
    world.skill, world.physics.touching = None, {2: [10]}
    watch()
    assert [(e["kind"], e["object"]) for e in watch.events[2:]] == [
        ("other", "box"),
        ("other", "box"),
        ("other", "slab"),
    ]


def test_a_push_meeting_anything_but_what_it_pushes_touches_what_it_does_not_hold() -> None:
    """The agreement benchmark's seed 50: the hand coming down behind the slab knocked a can off the
    table. A push has only the object it pushes to itself."""
    world = _World()
    watch = ContactWatch(world)  # type: ignore[arg-type]
    world.skill = SkillInfo("push", (("a", "slab"), ("r", "goal")), "descend")
    world.physics.touching = {2: [10], 3: [9]}
    watch()
    assert [(e["kind"], e["object"], e["phase"]) for e in watch.events] == [
        ("push", "slab", "descend"),
        ("other", "box", "descend"),
    ]


def test_a_seed_whose_draws_validate_refuses_is_a_refused_row_not_a_crash(tmp_path: Path) -> None:
    """The audit runs shipped tasks over seeds it does not choose: a seed whose random draws make the
    task invalid is reported as such (with validate's located message), and the survey goes on."""
    root = Path(__file__).resolve().parents[2]
    doc = json.loads((root / "scenarios" / "push.json").read_text())
    doc["ltm"] = str(root / "ltm")
    doc["world"]["region"] = {"low": [0.34, -0.145], "high": [0.62, -0.14]}  # cubes where the push comes down
    path = tmp_path / "push.json"
    path.write_text(json.dumps(doc))
    row = watched_run(path, 1)
    assert (row["outcome"], row["goal"], row["ticks"], row["contacts"]) == ("refused", False, 0, [])
    assert row["message"].startswith(f"{path}: node 'push slab into dock': subtasks[0]: pushes 'slab'")
