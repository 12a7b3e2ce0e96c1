"""``drop {a} into {c}`` (SPEC §5): release above a container's rim, for bins too deep to lower into;
the goal is ``{a} in {c}``, as for ``place {a} in {c}``. In the instant world, tick by tick; in the
simulator (marked ``sim``), where the cube falls."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from rbt_cli.builtin import builtin_registry
from rbt_cli.cli import app
from rbt_cli.runtime import RunOptions, run_scenario
from rbt_cli.scenario import build_rbt, load_scenario
from rbt_cli.tabletop import geometry, places
from rbt_cli.tabletop.config import WALL
from rbt_cli.tabletop.instant import InstantWorld
from rbt_cli.tabletop.vocabulary import SKILLS


def test_drop_is_a_tabletop_skill_whose_c_names_a_container() -> None:
    (drop,) = [s for s in SKILLS if s.verb == "drop"]
    assert (drop.pattern, drop.objects, drop.containers) == ("drop {a} into {c}", ("a",), ("c",))
    assert (drop.places, drop.regions) == ((), ())


def test_drop_picks_then_drops_the_cube_onto_the_bin_floor_tick_by_tick(drop_scenario: Path) -> None:
    registry = builtin_registry()
    sc, index = load_scenario(drop_scenario, registry, kind="instant")
    rbt, world = build_rbt(sc, index, registry), InstantWorld(sc.world)
    rbt.attach(world)
    bin_ = sc.world.container("deep_bin")
    assert bin_ is not None
    seen = []
    for _ in range(3):
        obs = rbt.sense()
        status = rbt.tick()
        seen.append(
            (status.value, obs.conditions["cube in deep_bin"], world.holding, world.states["cube"].position)
        )
        world.step()
    # tick 1 loads the subtask; tick 2 picks and drops (instant skills succeed at once); tick 3 senses it in
    (s1, in1, held1, at1), (s2, in2, held2, at2), (s3, in3, held3, at3) = seen
    assert (s1, in1, held1, at1) == ("RUNNING", False, None, (0.5, 0.05, 0.025))
    assert (s2, in2, held2) == ("RUNNING", False, None)
    assert (s3, in3, held3, at3) == ("SUCCESS", True, None, at2)
    inner = geometry.container_inner(bin_)
    assert geometry.inside(inner, at2, 0.025 + places.OBJECT_GAP)  # the whole cube inside, room kept
    assert at2[2] == WALL + 0.025  # resting on the floor
    # the hand let go over the rim, 2 cm above it, not down in the bin
    assert world.gripper == places.drop_point(sc.world, sc.world.object("cube"), bin_, at2)
    assert world.gripper[2] == pytest.approx(bin_.size[2] + places.DROP_CLEARANCE + 0.025)


def test_a_run_that_drops_reaches_its_goal(drop_scenario: Path) -> None:
    registry = builtin_registry()
    sc, index = load_scenario(drop_scenario, registry, kind="instant")
    r = run_scenario(sc, index, registry, RunOptions())
    assert (r.outcome, r.ticks, r.subtasks[0].goal) == ("goal", 3, {"cube in deep_bin": True})


def test_the_instant_world_refuses_to_drop_into_a_region(drop_scenario: Path) -> None:
    sc, _ = load_scenario(drop_scenario, builtin_registry(), kind="instant")
    world = InstantWorld(sc.world)
    world.act("pick", {"a": "cube"})
    status = world.act("drop", {"a": "cube", "c": "zone"})
    assert (status.state.value, status.reason) == ("failed", "zone is not a container")
    assert world.holding == "cube"


def test_drop_into_a_region_is_refused_naming_the_action_and_the_containers(drop_scenario: Path) -> None:
    doc = json.loads(drop_scenario.read_text())
    doc["subtasks"][0]["bind"]["c"] = "zone"
    drop_scenario.write_text(json.dumps(doc))
    result = CliRunner().invoke(app, ["validate", str(drop_scenario), "--mode", "instant"])
    assert result.exit_code == 1
    ltm = drop_scenario.parent / "ltm" / "drop.json"
    assert result.output.splitlines() == [
        f"{ltm}: node 'drop_in_sequence': children[1]: action 'drop cube into zone': 'zone' is a region, "
        "not a container of the world (containers: deep_bin)",
        f"{drop_scenario}: 1 error",
    ]


@pytest.mark.sim
def test_in_the_simulator_the_dropped_cube_comes_to_rest_inside_the_deep_bin(drop_scenario: Path) -> None:
    pytest.importorskip("pybullet")
    registry = builtin_registry()
    sc, index = load_scenario(drop_scenario, registry, kind="sim")
    r = run_scenario(sc, index, registry, RunOptions())
    assert r.outcome == "goal", r.message
    assert r.subtasks[0].goal == {"cube in deep_bin": True}
    bin_ = sc.world.container("deep_bin")
    assert bin_ is not None
    cube = r.summary()["objects"]["cube"]
    x, y, z = cube["position"]
    assert geometry.inside(geometry.container_inner(bin_), (x, y), 0.025)  # the whole cube inside
    assert z == pytest.approx(WALL + 0.025, abs=0.003)  # on the floor, not on a wall or in the air
    qx, qy, _, _ = cube["orientation"]
    assert qx * qx + qy * qy < 0.01  # landed upright
