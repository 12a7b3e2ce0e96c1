"""The simulated world is one world over two engines (rbt_cli.sim.engine): the same scene, sensing and
tasks in pybullet (``--mode sim``) and MuJoCo (``--mode mujoco``), judged by the same checks. Every test
runs in each engine (MuJoCo skipped, saying why, without the extra)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from rbt_cli.cli import app
from rbt_cli.tabletop.config import ContainerConfig, TabletopConfig, TabletopObject
from rbt_cli.tabletop.vocabulary import COLORS
from rbt_cli.worlds.base import Region

pytestmark = [pytest.mark.sim, pytest.mark.parametrize("mode", ["sim", "mujoco"], indirect=True)]

ROOT = Path(__file__).resolve().parents[2]


def _object(name: str, at: tuple[float, float], **kw: Any) -> TabletopObject:
    dims = kw.pop("extent", (0.05, 0.05, 0.05))
    return TabletopObject(name, (at[0], at[1], dims[2] / 2), None, size=dims[0], extent=dims, **kw)


SCENE = TabletopConfig(
    objects=(
        _object("cube", (0.45, 0.12), color=COLORS["red"]),
        _object("can", (0.40, -0.10), shape="cylinder", extent=(0.06, 0.06, 0.10), color=COLORS["blue"]),
        _object("later", (0.55, 0.0), present=False),
    ),
    containers=(ContainerConfig("bin", (0.5, -0.35), (0.2, 0.2, 0.08), COLORS["gray"]),),
    regions={"zone": Region((0.25, 0.25), (0.4, 0.4))},
)


def test_the_scene_has_its_bodies_and_they_rest(make_world: Any, mode: str) -> None:
    world = make_world(SCENE)
    assert set(world.scene.bodies) == {"cube", "can"}
    assert set(world.scene.containers) == {"bin"} and set(world.scene.regions) == {"zone"}
    assert math.dist(world.gripper_position(), SCENE.gripper_start) < 1e-3
    for _ in range(30):  # a second
        world.step()
    obs = world.sense()
    assert obs.conditions["cube present"] and obs.conditions["can present"]
    assert not obs.conditions["later present"] and obs.conditions["gripper empty"]
    for o in SCENE.objects[:2]:
        assert world.positions()[o.name] == pytest.approx(o.position, abs=1e-3), o.name
        assert world.state(o.name).at_rest and not world.state(o.name).touches_robot
    # what stands on the table touches it: the world's contacts say so in either engine
    assert world.touches_any("cube") and world.contacts("cube") == frozenset()


def test_case1_loads_its_subtrees_in_the_papers_order(mode: str) -> None:
    result = CliRunner().invoke(
        app, ["run", str(ROOT / "scenarios/case1.json"), "--mode", mode, "--format", "json"]
    )
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert summary["mode"] == mode and summary["outcome"] == "goal"
    assert summary["order"] == ["b_box", "g_box", "r_box"] and summary["preemptions"] == 0
    assert all(box["placed"] for box in summary["boxes"].values())


def test_objects_may_be_named_as_the_scene_and_the_robot_are(make_world: Any) -> None:
    names = ("table", "panda_hand", "storage")
    world = make_world(
        TabletopConfig(objects=tuple(_object(n, (0.40 + 0.1 * i, 0.1)) for i, n in enumerate(names)))
    )
    assert set(world.scene.bodies) == set(names)
    for _ in range(10):
        world.step()
    obs = world.sense()
    assert all(obs.conditions[f"{n} present"] and world.state(n).at_rest for n in names)
    assert not any(world.state(n).touches_robot for n in names)
