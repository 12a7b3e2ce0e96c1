"""The agreement benchmark (rbt_cli.bench.agreement): its generator (the same task for the same seed,
every kind of task), what validate refuses it for, the checks' switch, and the judge of final poses."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from rbt_cli.bench import agreement
from rbt_cli.tabletop import geometry, places, reach, unchecked
from rbt_cli.tabletop.config import ContainerConfig, TabletopObject
from rbt_cli.tabletop.vocabulary import COLORS

ONE_PER_KIND = range(len(agreement.KINDS))


def test_the_same_seed_gives_the_same_task() -> None:
    for seed in (0, 7, 13, 199):
        assert json.dumps(agreement.generate(seed)) == json.dumps(agreement.generate(seed))
    assert agreement.generate(0) != agreement.generate(len(agreement.KINDS))  # same kind, new task


def test_the_seeds_make_every_kind_of_task() -> None:
    docs = [agreement.generate(seed) for seed in range(4 * len(agreement.KINDS))]
    assert {agreement.kind_of(d["world"]["seed"]) for d in docs} == set(agreement.KINDS)
    objects = [o for d in docs for o in d["world"]["objects"]]
    assert {o.get("shape", "box") for o in objects} == {"box", "cylinder"}
    assert any(isinstance(o.get("size"), list) for o in objects)  # bricks as well as cubes
    templates = {s["template"] for d in docs for s in d["subtasks"]}
    assert templates == {"put_in_root", "stack_root", "push_into_root", "sort_box_root"}
    assert any(d["world"].get("containers") for d in docs)
    assert any(d["world"].get("regions") for d in docs)
    assert any(o.get("target") for o in objects)
    actions = {k for d in docs for x in d.get("disturbances", []) for k in ("spawn", "remove") if k in x}
    assert actions == {"spawn", "remove"}
    assert any("past the reach boundary" in d["description"] for d in docs)


@pytest.mark.slow  # a refusal's message measures how big the bin would have to be: a second or so
def test_one_task_of_each_kind_checks_as_validate_says(tmp_path: Path) -> None:
    got = {}
    for seed in (*ONE_PER_KIND, 50):  # 50: a push that validate accepts (clear of o0 as it comes down)
        _, report = agreement.check(seed, tmp_path)
        got[seed] = sorted({agreement.refusal_kind(p.message) for p in report.errors})
    assert got == {
        0: [], 1: [], 3: [], 4: [], 5: [], 50: [], 6: ["reach"], 7: ["room"],
        2: ["other"],  # its slab's every push meets o0, which 'o0 into bin' moves: the push must wait
    }  # fmt: skip


@pytest.mark.slow
def test_with_the_checks_off_validate_accepts_the_refusals(tmp_path: Path) -> None:
    for seed in (6, 7):  # reach, room
        _, report = agreement.check(seed, tmp_path)
        assert report.errors
        _, report = agreement.check(seed, tmp_path, checks_off=True)
        assert report.errors == []
    _, report = agreement.check(7, tmp_path)
    assert report.errors, "the switch is back on after the block"


def test_what_a_refusal_is_for() -> None:
    assert agreement.refusal_kind("[0.9, 0.0, 0.02] is beyond the Panda's reach from its base") == "reach"
    assert (
        agreement.refusal_kind("3 objects are bound for it (a, b and c), but only 2 fit: no room left")
        == "room"
    )
    message = "2 objects are bound for it, but only 1 fits within the robot's reach: no room left for b"
    assert agreement.refusal_kind(message) == "reach"
    assert agreement.refusal_kind("overlaps 'slab' at [0.5, 0.0, 0.02]") == "other"


def test_the_switch_turns_each_check_off_and_back_on() -> None:
    far = (0.95, 0.0, 0.025)
    assert reach.reach_problem(far) is not None
    with unchecked.off(reach=True):
        assert reach.reach_problem(far) is None and reach.reachable(far)
        assert reach.reach_problem((float("nan"), 0.0, 0.0)) == "not a finite point"
    assert reach.reach_problem(far) is not None
    with pytest.raises(RuntimeError), unchecked.off(reach=True, room=True):
        raise RuntimeError
    assert unchecked.Checks() == unchecked.CHECKS


def test_with_room_off_a_full_place_still_gives_a_spot() -> None:
    from rbt_cli.sim.kind import default_config

    cube = TabletopObject("a", (0.45, 0.1, 0.025), size=0.05, color=COLORS["red"])
    bin_ = ContainerConfig("bin", (0.45, -0.3), (0.09, 0.09, 0.06))  # room for one cube
    config = default_config(objects=(cube,), containers=(bin_,))
    taken = [places.resting(cube, (0.45, -0.3, 0.035), 0.0)]
    assert places.spot(config, cube, "bin", taken) is None
    with unchecked.off(room=True):
        found = places.spot(config, cube, "bin", taken)
    assert found is not None and found.centre[:2] == pytest.approx((0.45, -0.3), abs=0.006)  # on the cube
    tiny = ContainerConfig("tiny", (0.45, -0.3), (0.05, 0.05, 0.06))  # narrower than the cube
    config = default_config(objects=(cube,), containers=(tiny,))
    with unchecked.off(room=True):
        found = places.spot(config, cube, "tiny", ())
    assert found is not None and found.centre[:2] == pytest.approx((0.45, -0.3))  # its centre, exactly


def test_with_room_off_the_spot_keeps_the_most_room_from_the_neighbours() -> None:
    """A fair trial: a cube already in one corner of a bin too small for two (11 cm inside: not even
    let go over the walls as a drop); with the room check off the second goes against it, the most
    room there is (the first such spot of the grid), not onto it (the grid's first spot is the near
    corner, where it stands)."""
    from rbt_cli.sim.kind import default_config

    cube = TabletopObject("a", (0.45, 0.1, 0.025), size=0.05, color=COLORS["red"])
    bin_ = ContainerConfig("bin", (0.45, -0.3), (0.13, 0.13, 0.06))
    config = default_config(objects=(cube,), containers=(bin_,))
    taken = [places.resting(cube, (0.425, -0.325, 0.035), 0.0)]  # the corner nearest the robot
    assert places.spot(config, cube, "bin", taken) is None
    with unchecked.off(room=True):
        found = places.spot(config, cube, "bin", taken)
    assert found is not None and found.centre[:2] == pytest.approx((0.425, -0.275))
    assert geometry.gap(geometry.footprint(cube, found.centre, 0.0), taken[0].footprint) == pytest.approx(
        0.0, abs=1e-9
    )


def _bins_task(tmp_path: Path) -> tuple[dict[str, Any], Any]:
    """A bins task with a spawn and a remove: o0, o1 and late into bins."""
    for seed in range(0, 200, len(agreement.KINDS)):
        doc = agreement.generate(seed)
        actions = {k for d in doc.get("disturbances", []) for k in ("spawn", "remove") if k in d}
        if actions == {"spawn", "remove"}:
            doc, report = agreement.check(seed, tmp_path)
            scenario, _ = report.loaded()
            return doc, scenario
    raise AssertionError("no bins task with a spawn and a remove")


def _inside(doc: dict[str, Any], name: str, c: str, dx: float = 0.0) -> dict[str, Any]:
    """``name`` resting on the floor of container ``c``'s centre, moved ``dx`` along x."""
    container = next(x for x in doc["world"]["containers"] if x["name"] == c)
    o = next(x for x in doc["world"]["objects"] if x["name"] == name)
    x, y = container["position"]
    return {
        "position": [x + dx, y, 0.01 + agreement.height_of(o) / 2],
        "orientation": [0, 0, 0, 1],
        "present": True,
    }


def test_the_judge_reads_the_goal_from_the_final_poses(tmp_path: Path) -> None:
    doc, scenario = _bins_task(tmp_path)
    removed = agreement.removed_objects(doc)
    (gone,) = removed
    wanted = {s["bind"]["a"]: s["bind"]["c"] for s in doc["subtasks"]}
    # each object on its own spot: side by side along x, in the bin's middle
    order = sorted(n for n in wanted if n != gone)
    final = {n: _inside(doc, n, wanted[n], 0.07 * (i - (len(order) - 1) / 2)) for i, n in enumerate(order)}
    final[gone] = {"position": None, "orientation": None, "present": False}
    assert agreement.judge(scenario, final, removed) == []
    # one left on the table, in front of the robot
    left = order[0]
    final[left] = {**final[left], "position": [0.45, 0.0, 0.03]}
    assert agreement.judge(scenario, final, removed) == [f"{left} in {wanted[left]}"]
    # the late object never came: its goal is missed (only a removed object's does not count)
    final[left] = _inside(doc, left, wanted[left], 0.07 * (0 - (len(order) - 1) / 2))
    final["late"] = {"position": None, "orientation": None, "present": False}
    assert agreement.judge(scenario, final, removed) == [f"late in {wanted['late']}"]
    # once it came and was put in, the goal holds
    final["late"] = _inside(doc, "late", wanted["late"], 0.07 * (order.index("late") - (len(order) - 1) / 2))
    assert agreement.judge(scenario, final, removed) == []


def test_the_judge_of_a_tower(tmp_path: Path) -> None:
    seed = agreement.KINDS.index("stack")
    doc, report = agreement.check(seed, tmp_path)
    scenario, _ = report.loaded()
    objects = doc["world"]["objects"]
    base = objects[0]
    x, y = base["position"]
    z = agreement.height_of(base) / 2
    final = {base["name"]: {"position": [x, y, z], "orientation": [0, 0, 0, 1], "present": True}}
    top = z + agreement.height_of(base) / 2
    for o in objects[1:]:
        h = agreement.height_of(o)
        final[o["name"]] = {"position": [x, y, top + h / 2], "orientation": [0, 0, 0, 1], "present": True}
        top += h
    assert agreement.judge(scenario, final, set()) == []
    last = objects[-1]["name"]
    final[last]["position"] = [x + 0.2, y, agreement.height_of(objects[-1]) / 2]  # beside the tower
    assert agreement.judge(scenario, final, set()) == [f"{last} on {objects[-2]['name']}"]


@pytest.mark.sim
def test_two_seeds_end_to_end() -> None:
    # seed 0: bins (accepted, run as it is); seed 7: room (refused, run with the checks off, where the
    # five objects set down with the most room between them all fit: an exception, bench/agreement.json)
    doc = agreement.agreement([0, 7], refusals=5, jobs=1, progress=False)
    assert (doc["accepted"], doc["refused"], doc["refused_for_room_or_reach"]) == (1, 1, 1)
    assert doc["accepted_reached_goal"] == 1 and doc["failures"] == []
    assert doc["refusals_sampled"] == 1 and doc["refusals_failing_with_checks_off"] == 0
    assert [e["seed"] for e in doc["exceptions"]] == [7] and doc["seeds"] == [0, 7]
    (run,) = doc["runs"]
    assert run["seed"] == 0 and run["goal"] and run["tree_goal"] and run["unmet"] == []
    (off,) = doc["checks_off_runs"]
    assert off["seed"] == 7 and off["checks_off"] and off["goal"] and off["unmet"] == []
    assert off["refused_for"] == ["room"]
    # and whether cleanly: seed 7's unchecked run touched nothing it did not hold; seed 0's let go of o2
    # in bin0 and, on the tick the tree moved on to o0 (the place cancelled before its retreat), a
    # finger was still at o2 and nudged it ("o2 in bin0" false for two ticks, o2's subtree loaded
    # again). Since the contact breaking threshold went from 2 cm to 1 cm (resting objects sleeping in
    # islands of their own, rbt_cli.sim.bullet.CONTACT_DISTANCE); with 2 cm the run is clean. The
    # benchmark counts it: an accepted task that reached its goal, but not cleanly.
    assert off["touched"] == [] and off["clean"] and doc["exceptions"][0]["touched"] == []
    assert [(t["object"], t["time"], t["skill"]) for t in run["touched"]] == [("o2", 4.4, "")]
    assert not run["clean"] and [r["seed"] for r in doc["accepted_touching"]] == [0]
    clean = doc["figures"]["goal_and_clean"]
    assert (clean["accepted_reached_goal"], clean["refusals_failing_with_checks_off"]) == (0, 0)


def test_a_run_is_clean_when_the_robot_touched_nothing_it_did_not_hold() -> None:
    """The contacts audit's events (rbt_cli.bench.audit.ContactWatch): only ``other`` ones count, the
    first of each object, in the order they happened."""

    def event(t: float, name: str, kind: str) -> dict[str, Any]:
        return {"time": t, "object": name, "links": [10], "kind": kind, "hand": True, "skill": "push",
                "phase": "descend", "a": "slab"}  # fmt: skip

    contacts = [event(1.0, "slab", "push"), event(1.5, "can", "other"), event(1.6, "can", "other"),
                event(2.0, "box", "release"), event(3.0, "cube", "other")]  # fmt: skip
    assert [(t["object"], t["time"]) for t in agreement.touches(contacts)] == [("can", 1.5), ("cube", 3.0)]
    assert agreement.touches(contacts[:1] + contacts[3:4]) == []


def test_the_table_shows_both_definitions_side_by_side() -> None:
    def figures(a: int, r: int) -> dict[str, Any]:
        return {"accepted_reached_goal": a, "accepted": 10, "accepted_success_rate": a / 10,
                "refusals_failing_with_checks_off": r, "refusals_sampled": 4,
                "refusal_true_rate": r / 4}  # fmt: skip

    text = agreement.table({"figures": {"goal": figures(10, 3), "goal_and_clean": figures(9, 4)}})
    assert text.splitlines() == [
        "                                      goal             goal and clean  wanted",
        "accepted tasks reaching their goal    10/10 = 100.0 %  9/10 = 90.0 %   >= 98 %",
        "refusals failing with the checks off  3/4 = 75.0 %     4/4 = 100.0 %   >= 90 %",
    ]
