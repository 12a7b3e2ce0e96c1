"""The pybullet engine (:class:`~rbt_cli.sim.engine.Engine`): its own client, headless DIRECT or a GUI
window, the scene of :mod:`rbt_cli.sim.scene` and the Panda of ``pybullet_data``.

Grasps are fixed constraints from the hand link to the object, :data:`CONSTRAINT_FORCE` strong; the
motors are pybullet's position controllers with the gains and efforts of :mod:`rbt_cli.sim.panda`.
Resting objects sleep (:data:`rbt_cli.sim.scene.SLEEP_THRESHOLD`).
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import Any

from rbt_cli.sim import panda, scene
from rbt_cli.sim._bullet import divert_c_stdout, import_pybullet, quiet_fds
from rbt_cli.tabletop.config import TabletopConfig, TabletopObject
from rbt_cli.worlds.base import Quat, Vec3

CONSTRAINT_FORCE = 200.0  # N, the fixed grasp constraint's strength
# pybullet's default is 50 solver iterations; 20 holds a fixed-base arm and a 0.1 kg box as well, in
# about half the physics time (20/20 seeds sorted either way).
SOLVER_ITERATIONS = 20
#: m: Bullet's contact breaking threshold (pybullet's default 0.02): how far a contact point may drift
#: before it is dropped, and how much every body's bounding box is grown (``btCollisionWorld::
#: updateSingleAabb``). Bullet's islands, the sets of bodies that sleep and wake together, join every two
#: bodies whose grown boxes overlap (``btSimulationIslandManager::findUnions``), touching or not, and an
#: island sleeps only when all of it is still (``buildIslands``). At 0.02 every object within 4 cm of
#: another was in one island with it: a crowd 3 cm apart was one island, and the moving arm kept all of it
#: awake. At 0.01, objects 2 cm apart are islands of their own. The shipped tasks run the same ticks,
#: orders and outcomes at either (final poses within 0.1 mm).
CONTACT_DISTANCE = 0.01
GUI_SETTLE_S = 0.5  # wall seconds the GUI window gets to come up (and say what it says) before the run


def _bullet_client(cls: Any, mode: int) -> Any:
    """A ``BulletClient`` whose ``__del__`` holds if its ``__init__`` never ends: a Ctrl-C landing while
    it connects leaves it without ``_client``, and its ``__del__`` then asks pybullet for a
    ``_client`` attribute (AttributeError, said as an exception ignored after rbt's "interrupted")."""
    client = cls.__new__(cls)
    client._client = -1  # nothing to disconnect until connect() has answered
    client.__init__(connection_mode=mode)
    return client


class BulletEngine:
    """One pybullet client holding the scene of ``config`` (``gui``: in pybullet's own window, which
    needs a display). Use :meth:`close` (idempotent), also when construction fails."""

    def __init__(self, config: TabletopConfig, physics_hz: float, *, gui: bool = False) -> None:
        self._config = config
        self._p: Any = None
        self._restore_stdout: Callable[[], None] | None = None  # a GUI run: where C's fd 1 went
        try:
            self._build(physics_hz, gui)
        except BaseException:
            self.close()
            raise

    def _build(self, physics_hz: float, gui: bool) -> None:
        pb, data = import_pybullet()
        if gui:  # the window's thread prints its OpenGL details on fd 1 whenever it first draws
            # (later on a busy machine): for as long as the window is open, C's fd 1 goes to stderr
            self._restore_stdout = divert_c_stdout()
        with quiet_fds():
            from pybullet_utils.bullet_client import BulletClient  # type: ignore[import-untyped]

            self._p = _bullet_client(BulletClient, pb.GUI if gui else pb.DIRECT)
            p = self._p
            if gui:  # the scene alone, seen as the snapshots see it; no side panels, no shadows
                p.configureDebugVisualizer(p.COV_ENABLE_GUI, 0)
                p.configureDebugVisualizer(p.COV_ENABLE_RENDERING, 0)
            p.resetSimulation()
            p.setPhysicsEngineParameter(
                fixedTimeStep=1.0 / physics_hz,
                numSolverIterations=SOLVER_ITERATIONS,
                deterministicOverlappingPairs=1,
                contactBreakingThreshold=CONTACT_DISTANCE,
            )
            p.setGravity(0.0, 0.0, -9.81)
            self.scene = scene.build(p, data.getDataPath(), self._config)
            if gui:
                scene.aim_window(p, self._config)
                p.configureDebugVisualizer(p.COV_ENABLE_RENDERING, 1)
                p.getDebugVisualizerCamera()
                time.sleep(GUI_SETTLE_S)
        body = self.robot = self.scene.robot
        names = {p.getJointInfo(body, j)[12].decode(): j for j in range(p.getNumJoints(body))}
        expected = {
            panda.HAND_LINK_NAME: panda.HAND_LINK,
            panda.GRASP_LINK_NAME: panda.GRASP_LINK,
            panda.FINGER_LINK_NAMES[0]: panda.FINGER_JOINTS[0],
            panda.FINGER_LINK_NAMES[1]: panda.FINGER_JOINTS[1],
        }
        for name, index in expected.items():
            if names.get(name) != index:
                raise RuntimeError(
                    f"{panda.URDF}: link {name!r} is at index {names.get(name)}, expected {index}"
                )
        self.finger_links = panda.FINGER_JOINTS
        # the base link's frame (pybullet's base pose is its centre of mass's): the kinematics' origin
        inertial = p.getDynamicsInfo(body, -1)
        position, _ = p.multiplyTransforms(
            *p.getBasePositionAndOrientation(body), *p.invertTransform(inertial[3], inertial[4])
        )
        self._origin: Vec3 = (float(position[0]), float(position[1]), float(position[2]))

    @property
    def client(self) -> Any:
        return self._p

    def close(self) -> None:
        p, self._p = self._p, None
        if p is not None:
            # Already gone (e.g. the physics server died): then there is nothing left to release. The
            # GUI's C code says goodbye on stdout, which a --format json reader must not get.
            with contextlib.suppress(Exception), quiet_fds():
                p.disconnect()
        restore, self._restore_stdout = self._restore_stdout, None
        if restore is not None:
            restore()

    # -- the arm (Joints) ----------------------------------------------------------------------------

    @property
    def origin(self) -> Vec3:
        return self._origin

    def reset_joints(self, arm: Sequence[float], fingers: float) -> None:
        p, body = self._p, self.robot
        for j, value in zip(panda.ARM_JOINTS, arm, strict=True):
            p.resetJointState(body, j, value)
        for j in panda.FINGER_JOINTS:
            p.resetJointState(body, j, fingers)

    def arm_positions(self) -> list[float]:
        return [s[0] for s in self._p.getJointStates(self.robot, panda.ARM_JOINTS)]

    def arm_velocities(self) -> list[float]:
        return [s[1] for s in self._p.getJointStates(self.robot, panda.ARM_JOINTS)]

    def finger_positions(self) -> tuple[float, float]:
        a, b = self._p.getJointStates(self.robot, panda.FINGER_JOINTS)
        return a[0], b[0]

    def grasp_pose(self) -> tuple[Vec3, Quat]:
        state = self._p.getLinkState(self.robot, panda.GRASP_LINK, computeForwardKinematics=1)
        pos, orn = state[4], state[5]
        return (pos[0], pos[1], pos[2]), (orn[0], orn[1], orn[2], orn[3])

    def drive_arm(self, targets: Sequence[float]) -> None:
        self._p.setJointMotorControlArray(
            self.robot,
            panda.ARM_JOINTS,
            self._p.POSITION_CONTROL,
            targetPositions=targets,
            forces=panda.ARM_FORCES,
            positionGains=[panda.POSITION_GAIN] * len(panda.ARM_JOINTS),
        )

    def drive_fingers(self, target: float) -> None:
        self._p.setJointMotorControlArray(
            self.robot,
            panda.FINGER_JOINTS,
            self._p.POSITION_CONTROL,
            targetPositions=[target] * 2,
            forces=[panda.FINGER_FORCE] * 2,
            positionGains=[panda.FINGER_GAIN] * 2,
        )

    # -- the scene -----------------------------------------------------------------------------------

    def step(self, steps: int) -> None:
        p = self._p
        for _ in range(steps):
            p.stepSimulation()

    def pose(self, body: int) -> tuple[Vec3, Quat]:
        pos, orn = self._p.getBasePositionAndOrientation(body)
        return (pos[0], pos[1], pos[2]), (orn[0], orn[1], orn[2], orn[3])

    def velocity(self, body: int) -> tuple[Vec3, Vec3]:
        lin, ang = self._p.getBaseVelocity(body)
        return (lin[0], lin[1], lin[2]), (ang[0], ang[1], ang[2])

    def robot_contacts(self) -> Mapping[int, set[int]]:
        touching: dict[int, set[int]] = {}
        for c in self._p.getContactPoints(bodyA=self.robot):
            touching.setdefault(c[2], set()).add(c[3])
        return touching

    def touching(self, body: int) -> Iterator[int]:
        for c in self._p.getContactPoints(bodyA=body):
            yield c[2]

    def bottom(self, body: int) -> float:
        return float(self._p.getAABB(body)[0][2])

    def weld(self, body: int) -> int:
        p = self._p
        # createConstraint's parent frame is relative to the link's centre of mass (state[0:2]), not to
        # its URDF frame (state[4:6]); the hand's centre of mass is 4 cm down its axis.
        hand = p.getLinkState(self.robot, panda.HAND_LINK, computeForwardKinematics=1)
        hand_pos, hand_orn = hand[0], hand[1]
        box_pos, box_orn = p.getBasePositionAndOrientation(body)
        inv_pos, inv_orn = p.invertTransform(hand_pos, hand_orn)
        rel_pos, rel_orn = p.multiplyTransforms(inv_pos, inv_orn, box_pos, box_orn)
        constraint = int(
            p.createConstraint(
                self.robot,
                panda.HAND_LINK,
                body,
                -1,
                p.JOINT_FIXED,
                (0.0, 0.0, 0.0),
                rel_pos,
                (0.0, 0.0, 0.0),
                rel_orn,
                (0.0, 0.0, 0.0, 1.0),
            )
        )
        p.changeConstraint(constraint, maxForce=CONSTRAINT_FORCE)
        return constraint

    def unweld(self, weld: int) -> None:
        self._p.removeConstraint(weld)

    def spawn(self, o: TabletopObject, position: Vec3, yaw: float) -> int:
        return scene.make_object(self._p, o, position, yaw)

    def remove(self, body: int) -> None:
        self._p.removeBody(body)

    def put(self, body: int, position: Vec3, yaw: float) -> None:
        p = self._p
        p.resetBasePositionAndOrientation(body, position, p.getQuaternionFromEuler((0.0, 0.0, yaw)))
        p.resetBaseVelocity(body, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))

    def collide(self) -> None:
        self._p.performCollisionDetection()

    def near(self, margin: float, moving: Sequence[tuple[int, float]]) -> set[int]:
        p, robot = self._p, self.robot
        boxes = [(p.getAABB(robot, link), margin) for link in range(-1, p.getNumJoints(robot))]
        boxes += [(p.getAABB(body), m) for body, m in moving]
        found: set[int] = set()
        for (low, high), m in boxes:
            found |= self._overlapping(low, high, m)
        return found

    def around(self, body: int, margin: float) -> set[int]:
        low, high = self._p.getAABB(body)
        return self._overlapping(low, high, margin)

    def _overlapping(self, low: Sequence[float], high: Sequence[float], m: float) -> set[int]:
        lo, hi = (low[0] - m, low[1] - m, low[2] - m), (high[0] + m, high[1] + m, high[2] + m)
        return {body for body, _ in self._p.getOverlappingObjects(lo, hi) or ()}

    def sleep(self, body: int) -> None:
        self._p.changeDynamics(body, -1, activationState=self._p.ACTIVATION_STATE_SLEEP)

    def wake(self, body: int) -> None:
        self._p.changeDynamics(body, -1, activationState=self._p.ACTIVATION_STATE_WAKE_UP)

    def image(self, width: int, height: int) -> Any:
        return scene.render(self._p, self._config, width, height)
