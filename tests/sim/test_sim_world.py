"""The pybullet Panda world: skills, sensing, disturbances, failures, rendering, lifetime."""

from __future__ import annotations

import math
import subprocess
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest

from rbt_cli.events import FailureReason
from rbt_cli.sim.kind import default_config
from rbt_cli.worlds.base import Disturbance, SkillState, WorldConfig

pytestmark = pytest.mark.sim

SUCCEEDED = SkillState.SUCCEEDED
FAILED = SkillState.FAILED


def _pick_and_place(world: Any, drive: Any, name: str) -> list[Any]:
    status, picking = drive(world, world.skill("pick", {"a": name}))
    assert status.state is SUCCEEDED, status.reason
    status, placing = drive(world, world.skill("place", {"a": name}))
    assert status.state is SUCCEEDED, status.reason
    return picking + placing


def test_pick_then_place_one_box(make_world: Any, drive: Any) -> None:
    world = make_world()
    status, picking = drive(world, world.skill("pick", {"a": "g_box"}))
    assert status.state is SUCCEEDED, status.reason
    # Pick succeeds on exactly the tick the world senses the box as picked, never before.
    assert picking[-1].conditions["g_box picked"] and not any(
        o.conditions["g_box picked"] for o in picking[:-1]
    )
    assert picking[-1].holding == "g_box"
    assert picking[-1].values["distance g_box"] < 0.01

    status, placing = drive(world, world.skill("place", {"a": "g_box"}))
    assert status.state is SUCCEEDED, status.reason
    # No tick of the place has the box neither picked nor placed (a memoryless tree would restart pick).
    assert all(o.conditions["g_box picked"] or o.conditions["g_box placed"] for o in placing)
    last = world.sense()
    assert last.conditions["g_box placed"] and not last.conditions["g_box picked"] and last.holding is None
    assert not last.conditions["r_box placed"] and not last.conditions["b_box placed"]
    x, y, z = world.positions()["g_box"]
    tx, ty, tz = world.config.object("g_box").target
    assert math.hypot(x - tx, y - ty) <= world.config.place_tolerance
    assert z == pytest.approx(tz, abs=0.003)


def test_three_boxes_end_placed(make_world: Any, drive: Any) -> None:
    world = make_world()
    for name in ("b_box", "g_box", "r_box"):
        _pick_and_place(world, drive, name)
    obs = world.sense()
    assert all(obs.conditions[f"{n} placed"] for n in world.config.names)
    assert not any(obs.conditions[f"{n} picked"] for n in world.config.names)
    for name, (x, y, _) in world.positions().items():
        tx, ty, _ = world.config.object(name).target
        assert math.hypot(x - tx, y - ty) <= world.config.place_tolerance
    stats = world.stats
    assert stats.ticks > 0 and stats.physics_steps == 8 * stats.ticks
    assert stats.sim_time_s == pytest.approx(world.time)


def test_same_config_same_observations(make_world: Any, drive: Any) -> None:
    config = replace(default_config(), seed=5)
    runs = [_pick_and_place(make_world(config), drive, "r_box") for _ in range(2)]
    assert runs[0] == runs[1]


def test_cancel_holds_the_arm_and_keeps_the_box(make_world: Any, drive: Any) -> None:
    world = make_world()
    status, _ = drive(world, world.skill("pick", {"a": "g_box"}))
    assert status.state is SUCCEEDED
    place = world.skill("place", {"a": "g_box"})
    place.start()
    for _ in range(15):  # well into the move toward the storage area
        world.sense()
        place.poll()
        world.step()
    assert max(abs(v) for v in world.joint_velocities()) > 0.05
    place.cancel()
    for _ in range(6):
        world.step()
    held_at = world.gripper_position()
    for _ in range(4):
        world.step()
    assert max(abs(v) for v in world.joint_velocities()) < 0.01
    assert math.dist(held_at, world.gripper_position()) < 0.002
    assert world.sense().holding == "g_box" and world.sense().conditions["g_box picked"]
    assert place.poll().state is FAILED


def test_knock_makes_placed_false(make_world: Any, drive: Any) -> None:
    world = make_world()
    _pick_and_place(world, drive, "b_box")
    assert world.sense().conditions["b_box placed"]
    world.disturb(Disturbance("knock", "b_box"))
    obs = world.sense()
    assert not obs.conditions["b_box placed"] and not obs.conditions["b_box picked"]
    assert world.positions()["b_box"] == pytest.approx(world.config.object("b_box").position, abs=1e-6)
    world.step()
    assert not world.sense().conditions["b_box placed"]


def test_moving_a_held_box_releases_it(make_world: Any, drive: Any) -> None:
    world = make_world()
    status, _ = drive(world, world.skill("pick", {"a": "r_box"}))
    assert status.state is SUCCEEDED
    place = world.skill("place", {"a": "r_box"})
    place.start()
    world.disturb(Disturbance("move", "r_box", to=(0.45, 0.2, 0.025)))
    obs = world.sense()
    assert obs.holding is None and not obs.conditions["r_box picked"]
    assert place.poll() == replace(place.poll(), state=FAILED)
    assert place.poll().reason == "r_box taken from the gripper"


def test_picking_another_box_drops_the_held_one(make_world: Any, drive: Any) -> None:
    world = make_world()
    status, _ = drive(world, world.skill("pick", {"a": "g_box"}))
    assert status.state is SUCCEEDED
    status, _ = drive(world, world.skill("pick", {"a": "b_box"}))
    assert status.state is SUCCEEDED, status.reason
    obs = world.sense()
    assert obs.holding == "b_box" and obs.conditions["b_box picked"] and not obs.conditions["g_box picked"]


def _far_box_config() -> WorldConfig:
    config = default_config()
    far = replace(config.objects[0], position=(0.97, 0.0, 0.025))
    return replace(config, objects=(far, *config.objects[1:]))


def test_box_out_of_reach_is_unreachable(make_world: Any, drive: Any) -> None:
    world = make_world(_far_box_config())
    status, _ = drive(world, world.skill("pick", {"a": "r_box"}))
    assert (status.state, status.code) == (FAILED, FailureReason.UNREACHABLE)
    assert status.reason == (
        "unreachable: r_box at [0.970, 0.000, 0.025] is 0.970 m from the base's axis and 0.025 m above the "
        "base: farther than the arm reaches pointing down (the map stops at 0.90 m out and 0.70 m up)"
    )


def test_ik_that_cannot_converge_is_unreachable(
    make_world: Any, drive: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Without the geometric pre-check, the arm tries, IK falls short, and the error check catches it.
    from rbt_cli.sim import skills

    monkeypatch.setattr(skills, "reachable", lambda point, base, yaw=None: True)
    world = make_world(_far_box_config())
    status, _ = drive(world, world.skill("pick", {"a": "r_box"}))
    # the reason says how far short the hand stayed, and which limit (here the reach model's own word)
    assert status.state == FAILED
    assert status.reason == (
        "unreachable: the hand stayed 18.5 cm short of [0.970, 0.000, 0.150] (0.970 m from the base's axis "
        "and 0.150 m above the base: farther than the arm reaches pointing down (the map stops at 0.90 m "
        "out and 0.70 m up))"
    )
    assert max(abs(v) for v in world.joint_velocities()) < 0.05


def test_place_without_the_box_fails(make_world: Any, drive: Any) -> None:
    world = make_world()
    status, _ = drive(world, world.skill("place", {"a": "r_box"}))
    assert (status.state, status.reason) == (FAILED, "not holding r_box")


def test_timeout_on_sim_time(make_world: Any, drive: Any) -> None:
    world = make_world(skill_timeout_s=0.5)
    status, _ = drive(world, world.skill("pick", {"a": "r_box"}))
    assert (status.state, status.reason) == (FAILED, "timeout after 0.5 s")


def test_slipping_grasp_is_reported(make_world: Any, drive: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    world = make_world()
    status, _ = drive(world, world.skill("pick", {"a": "g_box"}))
    assert status.state is SUCCEEDED
    place = world.skill("place", {"a": "g_box"})
    place.start()
    # A failing gripper: the fingers open while the world still commands them closed.
    p, arm = world.physics, world.arm

    def fingers_fail() -> None:
        p.setJointMotorControlArray(arm.body, [9, 10], p.POSITION_CONTROL, targetPositions=[0.04, 0.04])

    monkeypatch.setattr(arm, "_command_fingers", fingers_fail)
    fingers_fail()
    for _ in range(10):
        world.sense()
        if place.poll().state is not SkillState.RUNNING:
            break
        world.step()
    assert (place.poll().state, place.poll().reason) == (FAILED, "grasp slipped")
    assert world.sense().holding is None


def test_render_writes_a_png(make_world: Any, tmp_path: Path, png_info: Any) -> None:
    world = make_world()
    path = world.render(tmp_path / "snap.png", width=160, height=120)
    width, height, color, raw = png_info(path.read_bytes())
    assert (width, height, color) == (160, 120, 2)
    assert len(set(raw[1 : 1 + 160 * 3])) > 1 or len(set(raw)) > 10  # not a blank image
    assert world.stats.render_s > 0 and world.stats.physics_s == 0


def test_invalid_config_names_the_field() -> None:
    from rbt_cli.sim.world import PandaWorld, SimError

    config = default_config()
    bad = replace(config.objects[1], target=(0.5, math.nan, 0.035))
    with pytest.raises(SimError, match=r"objects\[1\]\.target"):
        PandaWorld(replace(config, objects=(config.objects[0], bad, config.objects[2])))
    with pytest.raises(SimError, match="tick_hz"):
        PandaWorld(replace(config, tick_hz=70.0))
    with pytest.raises(SimError, match="gripper_start: out of the arm's reach"):
        PandaWorld(replace(config, gripper_start=(1.5, 0.0, 0.5)))


def test_close_is_idempotent_and_construction_errors_disconnect(monkeypatch: pytest.MonkeyPatch) -> None:
    import pybullet

    from rbt_cli.sim import scene
    from rbt_cli.sim.world import PandaWorld, SimError

    def connected() -> set[int]:
        return {i for i in range(64) if pybullet.isConnected(physicsClientId=i)}

    before = connected()
    with PandaWorld(default_config()) as world:
        assert len(connected()) == len(before) + 1
    world.close()
    assert connected() == before
    with pytest.raises(SimError, match="closed"):
        world.sense()

    def broken(*args: object) -> None:
        raise RuntimeError("scene failed")

    monkeypatch.setattr(scene, "build", broken)
    with pytest.raises(RuntimeError, match="scene failed"):
        PandaWorld(default_config())
    assert connected() == before


def test_no_banner_on_stdout_or_stderr() -> None:
    code = (
        "from rbt_cli.sim.world import PandaWorld\n"
        "from rbt_cli.sim.kind import default_config\n"
        "PandaWorld(default_config()).close()\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert (out.stdout, out.stderr) == ("", "")


def test_retreat_clears_the_hand_after_a_cancelled_place(make_world: Any, drive: Any) -> None:
    world = make_world()
    status, _ = drive(world, world.skill("pick", {"a": "r_box"}))
    assert status.state is SUCCEEDED
    place = world.skill("place", {"a": "r_box"})
    place.start()
    while not world.sense().conditions["r_box placed"]:  # as the tree does: cancel on the tick the goal holds
        place.poll()
        world.step()
    place.cancel()
    low = world.gripper_position()[2]
    status, _ = drive(world, world.retreat())
    assert status.state is SUCCEEDED, status.reason
    assert world.gripper_position()[2] > low + 0.1
    assert world.sense().conditions["r_box placed"]


def test_a_box_moved_during_the_descent_is_followed(make_world: Any, drive: Any) -> None:
    world = make_world()
    pick = world.skill("pick", {"a": "g_box"})
    pick.start()
    while pick.phase != "descend":  # type: ignore[attr-defined]
        world.sense()
        pick.poll()
        world.step()
    world.disturb(Disturbance("move", "g_box", to=(0.45, 0.12, 0.025)))
    status, _ = drive(world, pick)
    assert status.state is SUCCEEDED, status.reason
    assert world.sense().conditions["g_box picked"]


def test_the_observation_names_the_running_skill_and_its_phase(make_world: Any) -> None:
    from rbt_cli.worlds.base import SkillInfo

    world = make_world()
    assert world.sense().skill is None
    pick = world.skill("pick", {"a": "g_box"})
    pick.start()
    phases = []
    while True:
        info = world.sense().skill
        assert info is not None and (info.verb, info.params) == ("pick", (("a", "g_box"),))
        phases.append(info.phase)
        if pick.poll().state is not SkillState.RUNNING:
            break
        world.step()
    assert pick.poll().state is SUCCEEDED
    assert phases[0] == "rise" and phases[-1] == "lift"
    assert list(dict.fromkeys(phases)) == [
        "rise",
        "above",
        "descend",
        "close",
        "lift",
    ]  # the phases, in order
    assert world.sense().skill is None  # a finished skill no longer commands the arm
    obs = world.sense()
    assert set(obs.objects) == {"r_box", "g_box", "b_box"}
    assert obs.objects["g_box"].position == pytest.approx(world.positions()["g_box"], abs=1e-9)
    assert SkillInfo("pick").phase == ""


def test_a_ctrl_c_while_pybullet_connects_leaves_nothing_for_the_collector_to_complain_of(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Seen in a pty: "interrupted", then "warning: an exception was ignored (AttributeError: module
    'pybullet' has no attribute '_client')": BulletClient's ``__del__`` of a client whose ``__init__``
    a KeyboardInterrupt ended while it connected."""
    import gc

    import pybullet

    from rbt_cli.sim.world import PandaWorld

    def interrupted(*args: Any, **kwargs: Any) -> int:
        raise KeyboardInterrupt

    ignored: list[BaseException | None] = []
    monkeypatch.setattr(pybullet, "connect", interrupted)
    monkeypatch.setattr(sys, "unraisablehook", lambda u: ignored.append(u.exc_value))
    with pytest.raises(KeyboardInterrupt):
        PandaWorld(default_config())
    gc.collect()
    assert ignored == []
