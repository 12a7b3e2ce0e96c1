"""The Panda as a MuJoCo model, made from the URDF and meshes pybullet_data ships (nothing downloaded).

``python -m rbt_cli.mujoco.model`` writes :data:`MJCF` (committed; a test re-runs it and compares):
MuJoCo compiles ``franka_panda/panda.urdf`` once its mesh file names are unique (the collision and
visual folders hold meshes of the same names), with the URDF's fixed links kept as bodies (the hand,
``panda_grasptarget``) and its ``mimic`` made an equality that couples the two fingers. To that this
module adds what the URDF has no words for: a position actuator on each of the seven arm joints and
one on the first finger (the second follows it), force-limited to the URDF's efforts, joint armature,
and gravity compensation of the arm's links (pybullet's position motors hold the arm without sagging;
a plain position servo would sag by torque / kp). The model names its meshes by their paths under
``pybullet_data/franka_panda``; :func:`load_spec` points MuJoCo there.

Only the collision meshes are kept (MuJoCo's default for URDF): they are what the pybullet arm
collides with too. No ``mujoco`` import at module level: :func:`pybullet_panda` is usable without it.
"""

from __future__ import annotations

import argparse
import importlib.util
import re
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Any

from rbt_cli.sim import panda

#: The committed model, written by :func:`main`.
MJCF = Path(__file__).with_name("panda.xml")
URDF = "panda.urdf"
PROG = "python -m rbt_cli.mujoco.model"
ARM_JOINTS = tuple(f"panda_joint{i}" for i in range(1, 8))
FINGER_JOINTS = ("panda_finger_joint1", "panda_finger_joint2")
#: Position gains (N·m/rad; the finger's N/m), with damping kv = 2 sqrt(kp), force-limited to the
#: URDF's efforts (:data:`rbt_cli.sim.panda.ARM_FORCES`). The hand follows a pick's waypoint within
#: 2.9 mm (median; at most 9.3 mm; pybullet's arm 0.4 mm, at most 2.2 mm), a pick taking two ticks
#: more than pybullet's. Four times stiffer follows within 1.3 mm but holds the arm less steadily and
#: tilts a held object against its support, which then flops when let go: not these.
ARM_KP = (4500.0, 4500.0, 3500.0, 3500.0, 2000.0, 2000.0, 2000.0)
FINGER_KP = 1000.0
FINGER_KV = 40.0
ARMATURE = 0.1  # kg·m² of rotor inertia on each arm joint: keeps the stiff wrist servos stable at 240 Hz
FINGER_ARMATURE = 0.01
#: Collision bits: the robot's geoms are of type 2 and collide with type 1 (the scene's, MuJoCo's
#: default), so never with each other (pybullet's arm has no self-collision either).
ROBOT_CONTYPE, SCENE_CONTYPE = 2, 1


def pybullet_panda() -> Path:
    """The ``franka_panda`` folder of the installed pybullet_data (found without importing it)."""
    spec = importlib.util.find_spec("pybullet_data")
    if spec is None or not spec.submodule_search_locations:
        raise FileNotFoundError("pybullet_data is not installed (it comes with pybullet)")
    return Path(next(iter(spec.submodule_search_locations))) / "franka_panda"


def _unique_meshes(urdf: str) -> tuple[str, dict[str, str]]:
    """The URDF with each mesh file named ``<folder>_<file>`` (``collision_link1.obj``), and those names
    -> the original paths under ``franka_panda``; fixed links kept as bodies."""
    files: dict[str, str] = {}

    def rename(m: re.Match[str]) -> str:
        path = m.group(1).removeprefix("package://")
        parts = Path(path)
        name = f"{parts.parent.name}_{parts.name}"
        files[name] = path
        return f'filename="{name}"'

    text = re.sub(r'filename="([^"]+)"', rename, urdf)
    keep = '<mujoco><compiler fusestatic="false" discardvisual="true"/></mujoco>'
    text = re.sub(r"(<robot [^>]*>)", lambda m: m.group(1) + keep, text, count=1)
    return text, files


def mjcf(source: Path | None = None) -> str:
    """The MJCF text of the Panda of ``source`` (default: the installed pybullet_data's franka_panda)."""
    import mujoco

    source = source or pybullet_panda()
    text, files = _unique_meshes((source / URDF).read_text(encoding="utf-8"))
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for name, path in files.items():
            shutil.copyfile(source / path, folder / name)
        (folder / URDF).write_text(text, encoding="utf-8")
        spec = mujoco.MjSpec.from_file(str(folder / URDF))
        _drives(spec)
        xml = str(spec.to_xml())  # compiles, reading the meshes
    # each mesh by its path under franka_panda again (load_spec's meshdir)
    xml = re.sub(r'file="([^"]+)"', lambda m: f'file="{files[m.group(1)]}"', xml)
    header = (
        f"<!-- {MJCF.name}: written by `python -m rbt_cli.mujoco.model` from pybullet_data's {URDF}. -->\n"
    )
    return header + xml


def _drives(spec: Any) -> None:
    """The actuators, armature and gravity compensation the URDF has no words for."""
    spec.modelname = "panda"
    for body in spec.bodies:
        if body.name.startswith("panda_"):
            body.gravcomp = 1.0
    # the arm collides with the scene (contype 1, MuJoCo's default) but not with itself, as in pybullet
    for geom in spec.geoms:
        geom.contype, geom.conaffinity = ROBOT_CONTYPE, SCENE_CONTYPE
    for joint, kp, force in zip(ARM_JOINTS, ARM_KP, panda.ARM_FORCES, strict=True):
        spec.joint(joint).armature = ARMATURE
        _actuator(spec, joint, kp, 2.0 * kp**0.5, force)
    # each finger its own drive to the same target, as in pybullet (which ignores the URDF's mimic): a
    # coupling equality would push a held object sideways by the difference of the two squeezes
    for equality in list(spec.equalities):
        spec.delete(equality)
    for joint in FINGER_JOINTS:
        spec.joint(joint).armature = FINGER_ARMATURE
        _actuator(spec, joint, FINGER_KP, FINGER_KV, panda.FINGER_FORCE)


def _actuator(spec: Any, joint: str, kp: float, kv: float, force: float) -> None:
    import mujoco

    actuator = spec.add_actuator(name=joint, target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    actuator.set_to_position(kp=kp, kv=kv)
    actuator.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    actuator.forcerange = [-force, force]


def load_spec() -> Any:
    """The committed model as a ``mujoco.MjSpec``, its meshes read from the installed pybullet_data."""
    import mujoco

    spec = mujoco.MjSpec.from_string(MJCF.read_text(encoding="utf-8"))
    spec.meshdir = str(pybullet_panda())
    return spec


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m rbt_cli.mujoco.model", description=__doc__.split("\n")[0]
    )
    parser.add_argument(
        "--check", action="store_true", help="only say whether the committed model is current"
    )
    args = parser.parse_args(argv)
    text = mjcf()
    if args.check:
        current = MJCF.is_file() and MJCF.read_text(encoding="utf-8") == text
        print(f"{MJCF}: {'current' if current else f'out of date: run {PROG}'}")
        return 0 if current else 1
    MJCF.write_text(text, encoding="utf-8")
    print(f"wrote {MJCF}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
