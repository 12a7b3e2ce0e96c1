"""Where things fit (issue 23): the one placement planner (:mod:`rbt_cli.tabletop.places`) lets
validate promise what the simulator then does. Each case runs the simulator and judges the final
poses the world reports: every object upright, resting on the floor, its whole footprint inside, no
two overlapping."""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path
from typing import Any

import pytest

from rbt_cli.builtin import builtin_registry
from rbt_cli.runtime import RunOptions, run_scenario
from rbt_cli.scenario import load_scenario
from rbt_cli.tabletop import geometry
from rbt_cli.tabletop.config import WALL, TabletopConfig, TabletopObject

pytestmark = pytest.mark.sim

ROOT = Path(__file__).resolve().parents[2]
CUBE = {"size": 0.05}
CAN = {"shape": "cylinder", "radius": 0.025, "height": 0.07}


def _bin_task(tmp_path: Path, size: list[float], objects: list[dict[str, Any]]) -> Path:
    doc = {
        "ltm": str(ROOT / "ltm"),
        "world": {
            "region": {"low": [0.3, -0.1], "high": [0.62, 0.3]},
            "containers": [{"name": "bin", "position": [0.45, -0.3], "size": size}],
            "objects": [{"name": f"o{i}", "position": "random", **o} for i, o in enumerate(objects)],
        },
        "subtasks": [
            {"name": f"o{i} in bin", "template": "put_in_root", "bind": {"a": f"o{i}", "c": "bin"}}
            for i in range(len(objects))
        ],
    }
    path = tmp_path / "task.json"
    path.write_text(json.dumps(doc))
    return path


def _run(path: Path, seed: int = 0) -> tuple[TabletopConfig, dict[str, Any]]:
    registry = builtin_registry()
    sc, index = load_scenario(path, registry, kind="sim", seed=seed)  # validate accepts it
    assert isinstance(sc.world, TabletopConfig)
    return sc.world, run_scenario(sc, index, registry, RunOptions()).summary()


def _footprint(o: TabletopObject, state: dict[str, Any]) -> geometry.Footprint:
    q = tuple(state["orientation"])
    return geometry.footprint(o, state["position"], geometry.yaw_of((q[0], q[1], q[2], q[3])))


def _upright(state: dict[str, Any]) -> bool:
    x, y, _, _ = state["orientation"]
    return x * x + y * y < 1e-3


def _all_in_the_bin(world: TabletopConfig, objects: dict[str, Any]) -> None:
    c = world.container("bin")
    assert c is not None
    inner = geometry.container_inner(c)
    prints = {}
    for o in world.objects:
        s = objects[o.name]
        assert _upright(s), o.name
        assert s["position"][2] == pytest.approx(world.table_height + WALL + o.height / 2, abs=0.003), o.name
        prints[o.name] = f = _footprint(o, s)
        assert geometry.within(f, inner), (o.name, s["position"])
    for (a, fa), (b, fb) in itertools.combinations(prints.items(), 2):
        assert geometry.gap(fa, fb) >= 0.0, (a, b)


@pytest.mark.parametrize(
    ("size", "objects"),
    [
        ([0.20, 0.20, 0.06], [CUBE] * 3),
        ([0.20, 0.20, 0.06], [CAN] * 3),
        ([0.28, 0.28, 0.06], [CUBE] * 6),
    ],
    ids=["three cubes, 20 cm bin", "three cans, 20 cm bin", "six cubes, 28 cm bin"],
)
def test_a_bin_takes_what_a_careful_person_fits(
    tmp_path: Path, size: list[float], objects: list[Any]
) -> None:
    world, s = _run(_bin_task(tmp_path, size, objects))
    assert s["outcome"] == "goal", s["message"]
    _all_in_the_bin(world, s["objects"])


def test_a_released_object_stays_where_it_was_put(tmp_path: Path) -> None:
    """Nothing the hand let go of rises with it: every object ends on the floor, and stays there while
    the hand goes home (the final snapshot's retreat)."""
    path = _bin_task(tmp_path, [0.20, 0.20, 0.06], [CUBE] * 3)
    registry = builtin_registry()
    sc, index = load_scenario(path, registry, kind="sim")
    from rbt_cli.runtime.loop import open_world
    from rbt_cli.runtime.observers import Observer
    from rbt_cli.sim.world import PandaWorld
    from rbt_cli.worlds.base import SkillState

    world = open_world(sc, registry)
    assert isinstance(world, PandaWorld)
    highest: dict[str, float] = {}

    class GoHome(Observer):
        def ending(self, outcome: Any) -> None:
            skill = world.retreat()
            skill.start()
            for _ in range(90):
                if skill.poll().state is not SkillState.RUNNING:
                    break
                world.step()
                for n in world.config.names:
                    highest[n] = max(highest.get(n, 0.0), world.state(n).position[2])

    s = run_scenario(sc, index, registry, RunOptions(), world=world, observers=[GoHome()]).summary()
    assert s["outcome"] == "goal"
    assert highest == {n: pytest.approx(WALL + 0.025, abs=0.002) for n in ("o0", "o1", "o2")}


def test_a_10_cm_box_is_pushed_until_its_whole_footprint_is_in_a_15_cm_region(tmp_path: Path) -> None:
    doc = {
        "ltm": str(ROOT / "ltm"),
        "world": {
            "regions": {"dock": {"low": [0.4, 0.15], "high": [0.55, 0.30]}},
            "objects": [{"name": "box", "size": [0.1, 0.1, 0.04], "mass": 0.3, "position": [0.5, -0.05]}],
        },
        "subtasks": [{"name": "push", "template": "push_into_root", "bind": {"a": "box", "r": "dock"}}],
    }
    path = tmp_path / "push.json"
    path.write_text(json.dumps(doc))
    world, s = _run(path)
    assert s["outcome"] == "goal", s["message"]
    state = s["objects"]["box"]
    assert _upright(state) and state["position"][2] == pytest.approx(0.02, abs=0.003)
    assert geometry.within(_footprint(world.object("box"), state), world.regions["dock"])
    assert math.dist(state["position"][:2], (0.5, -0.05)) > 0.2  # it was pushed, not carried
