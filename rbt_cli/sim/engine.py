"""The engine seam: what the Panda's controller, the skills and the world's sensing ask of a physics
engine. Nothing here imports an engine.

:class:`~rbt_cli.sim.world.PandaWorld` (sensing, the grasp model, the picked latch, disturbances),
:class:`~rbt_cli.sim.panda.PandaArm` (Cartesian motion over the tabletop's IK) and the skills
(:mod:`rbt_cli.sim.skills`) are written against these two protocols alone; an engine is a class that
builds the scene of a :class:`~rbt_cli.tabletop.config.TabletopConfig` and answers them. Two do:
:class:`rbt_cli.sim.bullet.BulletEngine` (pybullet, ``--mode sim``) and
:class:`rbt_cli.mujoco.engine.MujocoEngine` (MuJoCo, ``--mode mujoco``).

Bodies are named by opaque integer handles the engine gives out (:class:`~rbt_cli.sim.scene.Scene`
holds those of the built scene, :meth:`Engine.spawn` one more); links of the robot too (the hand's,
the fingers'). What the world reads of a body is its pose, its velocity, what it touches and its lowest
point; what it does to one is weld it to the hand, put it somewhere at rest, take it out or bring it in.
An engine that lets resting bodies sleep puts the still ones to sleep (:meth:`Engine.sleep`; a
sleeping body's velocities read zero), says which bodies are near something awake
(:meth:`Engine.near`, :meth:`Engine.around`) and wakes them (:meth:`Engine.wake`); one that does not
sleeps and wakes nothing and answers every body as near (each is then read every tick).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, Protocol

from rbt_cli.worlds.base import Quat, Vec3

if TYPE_CHECKING:
    from rbt_cli.sim.scene import Scene
    from rbt_cli.tabletop.config import TabletopObject


class Joints(Protocol):
    """What :class:`~rbt_cli.sim.panda.PandaArm` needs: the Panda's joint states and position drives,
    its base and its grasp point. Arm joints are the seven revolute ones in order, fingers the two
    prismatic ones (metres from the middle, driven alike)."""

    #: the robot's handle: what :meth:`Engine.touching` names it by
    robot: int

    @property
    def origin(self) -> Vec3:
        """The base link's frame in the world: the origin of :mod:`rbt_cli.tabletop.kinematics`."""
        ...

    def reset_joints(self, arm: Sequence[float], fingers: float) -> None:
        """Set the joints (not drive them; construction only)."""
        ...

    def arm_positions(self) -> list[float]: ...
    def arm_velocities(self) -> list[float]: ...
    def finger_positions(self) -> tuple[float, float]: ...

    def grasp_pose(self) -> tuple[Vec3, Quat]:
        """World position and orientation (x, y, z, w) of the grasp point between the fingertips."""
        ...

    def drive_arm(self, targets: Sequence[float]) -> None:
        """Position targets for the seven arm joints, held until the next call."""
        ...

    def drive_fingers(self, target: float) -> None:
        """The position target of both fingers."""
        ...


class Engine(Joints, Protocol):
    """A physics engine holding one built tabletop scene (see the module docstring)."""

    scene: Scene
    #: the links of the left and right finger, as :meth:`robot_contacts` names them
    finger_links: tuple[int, int]

    @property
    def client(self) -> Any:
        """The engine's own handle (pybullet's client; MuJoCo's model and data), for measurements."""
        ...

    def step(self, steps: int) -> None:
        """Advance ``steps`` physics steps."""
        ...

    def pose(self, body: int) -> tuple[Vec3, Quat]:
        """The body's centre and orientation (x, y, z, w)."""
        ...

    def velocity(self, body: int) -> tuple[Vec3, Vec3]:
        """The body's linear (m/s) and angular (rad/s) velocity."""
        ...

    def robot_contacts(self) -> Mapping[int, set[int]]:
        """Each body the robot touches now -> the robot's links that touch it."""
        ...

    def touching(self, body: int) -> Iterable[int]:
        """The handles of what ``body`` touches now (the robot's, the table's, ...), one per contact."""
        ...

    def bottom(self, body: int) -> float:
        """The height of the body's lowest point (its bounding box's bottom)."""
        ...

    def weld(self, body: int) -> int:
        """Tie ``body`` to the hand where it is now (a grasp); a handle for :meth:`unweld`."""
        ...

    def unweld(self, weld: int) -> None: ...

    def spawn(self, o: TabletopObject, position: Vec3, yaw: float) -> int:
        """A new body for object ``o`` at ``position``, turned by ``yaw``, at rest."""
        ...

    def remove(self, body: int) -> None: ...

    def put(self, body: int, position: Vec3, yaw: float) -> None:
        """Move the body to ``position``, upright and turned by ``yaw``, at rest."""
        ...

    def collide(self) -> None:
        """Find the contacts of the poses as they are now (after :meth:`put`, :meth:`spawn`, ...)."""
        ...

    def near(self, margin: float, moving: Sequence[tuple[int, float]]) -> set[int]:
        """The bodies within ``margin`` of the robot, or within its own margin of each ``(body,
        margin)`` of ``moving``."""
        ...

    def around(self, body: int, margin: float) -> set[int]:
        """The bodies within ``margin`` of ``body``."""
        ...

    def sleep(self, body: int) -> None:
        """Let a still body sleep (as soon as what it touches sleeps too, in Bullet's islands)."""
        ...

    def wake(self, body: int) -> None:
        """Wake a sleeping body (it moves again when touched or moved)."""
        ...

    def image(self, width: int, height: int) -> Any:
        """An ``(height, width, 3)`` uint8 RGB picture of the scene."""
        ...

    def close(self) -> None:
        """Release the engine; safe to call more than once."""
        ...
