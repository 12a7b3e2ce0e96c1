"""The Panda in MuJoCo: the committed model is what its script makes of pybullet_data's URDF, its
kinematics are the tabletop's (the IK the checks use), and its drives hold the arm as pybullet's do."""

from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")
mujoco = pytest.importorskip(
    "mujoco", reason="the mujoco extra is not installed (pip install 'rbt-cli[mujoco]')"
)

from rbt_cli.mujoco import model  # noqa: E402
from rbt_cli.sim import panda  # noqa: E402
from rbt_cli.tabletop import kinematics  # noqa: E402

pytestmark = pytest.mark.sim


def test_the_committed_model_is_what_the_script_writes() -> None:
    assert model.MJCF.read_text(encoding="utf-8") == model.mjcf()
    assert model.main(["--check"]) == 0


def _compiled() -> tuple[object, object]:
    m = model.load_spec().compile()
    return m, mujoco.MjData(m)


def test_the_drives_are_the_urdfs_efforts() -> None:
    m, _ = _compiled()
    names = [m.actuator(i).name for i in range(m.nu)]
    assert names == [*model.ARM_JOINTS, *model.FINGER_JOINTS]
    limits = [float(m.actuator(i).forcerange[1]) for i in range(m.nu)]
    assert limits == [*panda.ARM_FORCES, panda.FINGER_FORCE, panda.FINGER_FORCE]
    assert m.neq == 0  # the fingers are driven alike, not coupled (as pybullet drives them)


def test_its_grasp_point_is_the_kinematics_one() -> None:
    m, d = _compiled()
    grasp = m.body(panda.GRASP_LINK_NAME).id
    rng = np.random.default_rng(0)
    low, high = np.array(kinematics.LOWER), np.array(kinematics.UPPER)
    for q in rng.uniform(low, high, size=(20, 7)):
        d.qpos[:7] = q
        mujoco.mj_kinematics(m, d)
        frame = kinematics.grasp_frame(q[None, :])[0]
        assert np.allclose(d.xpos[grasp], frame[:3, 3], atol=1e-6)
        assert np.allclose(d.xmat[grasp].reshape(3, 3), frame[:3, :3], atol=1e-6)


def test_the_drives_hold_the_ready_pose() -> None:
    m, d = _compiled()
    m.opt.timestep = 1 / 240
    d.qpos[:7] = d.ctrl[:7] = kinematics.READY
    d.ctrl[7:9] = panda.FINGER_OPEN
    mujoco.mj_step(m, d, nstep=480)
    assert np.abs(d.qpos[:7] - kinematics.READY).max() < 1e-4  # gravity compensated: no sag
    assert d.qpos[7:9] == pytest.approx([panda.FINGER_OPEN] * 2, abs=1e-3)
