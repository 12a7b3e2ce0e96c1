"""The four shipped tasks beyond the paper, run in the simulator and judged from the final poses the
world reports (the run's ``objects``), not from the run's own word. A few seeds here; the note of the
issue states all 20 (``rbt sweep scenarios/TASK.json --seeds 20``)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pytest

from rbt_cli.builtin import builtin_registry
from rbt_cli.runtime import RunOptions, run_scenario
from rbt_cli.scenario import Scenario, load_scenario
from rbt_cli.tabletop import geometry
from rbt_cli.worlds.base import WorldConfig

pytestmark = pytest.mark.sim
SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def _run(name: str, seed: int) -> tuple[Scenario, dict[str, Any]]:
    registry = builtin_registry()
    sc, index = load_scenario(SCENARIOS / f"{name}.json", registry, kind="sim", seed=seed)
    return sc, run_scenario(sc, index, registry, RunOptions()).summary()


def _in_container(world: WorldConfig, obj: str, place: str, pos: list[float]) -> bool:
    c = world.container(place)
    assert c is not None
    inner = geometry.container_inner(c)
    return geometry.inside(inner, pos) and world.table_height < pos[2] < world.table_height + c.size[2]


def _resting_on(world: WorldConfig, top: str, below: str, objects: dict[str, Any]) -> bool:
    a, b = world.object(top), world.object(below)
    pa, pb = objects[top]["position"], objects[below]["position"]
    touching = abs((pa[2] - a.height / 2) - (pb[2] + b.height / 2)) < 0.01
    return touching and math.hypot(pa[0] - pb[0], pa[1] - pb[1]) < min(b.dims[0], b.dims[1]) / 2


@pytest.mark.parametrize("seed", [0, 7])
def test_stack_builds_a_tower_of_three(seed: int) -> None:
    sc, s = _run("stack", seed)
    assert s["outcome"] == "goal" and s["order"] == ["mid_box", "top_box"]
    objects = s["objects"]
    assert _resting_on(sc.world, "mid_box", "base_box", objects)
    assert _resting_on(sc.world, "top_box", "mid_box", objects)


@pytest.mark.parametrize("seed", [0])
def test_bins_sorts_by_colour_and_the_spawned_object_too(seed: int) -> None:
    sc, s = _run("bins", seed)
    assert s["outcome"] == "goal"
    objects = s["objects"]
    assert objects["red_late"]["present"] is True
    for o in sc.world.objects:
        place = "red_bin" if o.name.startswith("red") else "blue_bin"
        assert _in_container(sc.world, o.name, place, objects[o.name]["position"]), o.name
    assert "red_late" in s["order"]


@pytest.mark.parametrize("seed", [0, 3])
def test_push_slides_the_slab_into_the_dock_and_bins_the_cubes(seed: int) -> None:
    sc, s = _run("push", seed)
    assert s["outcome"] == "goal"
    objects = s["objects"]
    assert geometry.inside(sc.world.regions["dock"], objects["slab"]["position"])
    assert objects["slab"]["position"][2] == pytest.approx(0.02, abs=0.005)  # on the table, not lifted
    for cube in ("cube_a", "cube_b"):
        assert _in_container(sc.world, cube, "bin", objects[cube]["position"])


@pytest.mark.parametrize("seed", [0])
def test_clear_table_ends_with_everything_in_the_bin_despite_the_person(seed: int) -> None:
    sc, s = _run("clear-table", seed)
    assert s["outcome"] == "goal"
    assert s["unfired"] == []  # the move and the knock both happened
    assert s["order"].count("cube") == 2  # knocked back out of the bin once, binned again
    for o in sc.world.objects:
        assert _in_container(sc.world, o.name, "bin", s["objects"][o.name]["position"]), o.name
