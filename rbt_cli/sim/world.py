"""The headless pybullet world: a fixed-base Franka Panda sorting boxes into a storage area.

:class:`PandaWorld` implements :class:`rbt_cli.worlds.base.World`. The runtime drives it once per tick::

    obs = world.sense()           # cheap: the cached state of the last step, plus distances
    world.disturb(d)              # sometimes: a person moves a box
    s = world.skill("pick", {"obj": "r_box"}); s.start(); s.poll() ...; s.cancel()
    world.step()                  # exactly physics_hz / tick_hz physics steps (240 / 30 = 8)

Grasping. Friction-only grasps slip in pybullet, so the world models the gripper: while the fingers are
commanded closed and *both* fingertips touch the same box, a fixed constraint ties the box to the hand.
It is removed when the fingers are commanded open, when a person takes the box (a disturbance), or when
either finger has lost contact for :data:`SLIP_TICKS` ticks in a row, which is reported as "grasp
slipped". The fingers still squeeze the box with their motors, so what is seen matches what is held.

Sensing (every tick, from the world, never from skill flags; computed at the end of :meth:`step` so that
a skill's ``poll`` and the tree's conditions see the same state within a tick):

- ``distances[box]``: grasp point (``panda_grasptarget``, between the fingertips) to box centre, metres.
- ``picked[box]``: the box is held (constrained between both fingers) and has been lifted at least
  :data:`PICK_CLEARANCE` clear of the surface below it. Once true it stays true while the box stays
  held, even when the arm lowers it onto the storage plate: that latch closes the gap that would
  otherwise open during the last centimetres of ``place`` (a memoryless tree would restart ``pick``).
  It falls the moment the box is released.
- ``placed[box]``: not held and touching no part of the robot, at rest (speed below
  :data:`REST_SPEED`), upright, within ``place_tolerance`` (xy) of its target and at the target's
  height (resting on the storage surface).
- ``holding``: the name of the box tied to the hand, or None.

Remaining gaps where a box is neither picked nor placed, and why they are short: ``place`` lowers the
box until it rests on the plate and the arm is still, then releases; the box is already at rest, so
``placed`` is normally true on the very next tick (0 ticks of gap, measured in the tests). A box that
is released off its target, dropped, or taken by a person is neither, which is the truth.
"""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any

from rbt_cli.errors import Problem, RbtError
from rbt_cli.sim import panda, scene
from rbt_cli.sim._bullet import import_pybullet, quiet_fds
from rbt_cli.sim.png import write_png
from rbt_cli.sim.settings import SimSettings, ratio_problem
from rbt_cli.worlds import tabletop
from rbt_cli.worlds.base import Disturbance, Observation, Poses, Skill, Vec3, WorldConfig

if TYPE_CHECKING:
    from rbt_cli.sim.skills import _ArmSkill

PICK_CLEARANCE = 0.03  # m between a held box's bottom and the surface below it before it counts as picked
REST_SPEED = 0.01  # m/s: a box slower than this is at rest
REST_SPIN = 0.2  # rad/s
PLACE_HEIGHT_TOLERANCE = 0.005  # m between a box's centre height and its target's: resting on the plate
UPRIGHT_COS = math.cos(math.radians(10.0))  # a box tilted more than this is not "placed"
SLIP_TICKS = 2  # ticks without contact on one finger before a held box counts as slipped
CONSTRAINT_FORCE = 200.0  # N, the fixed grasp constraint's strength
# pybullet's default is 50 solver iterations; 20 holds a fixed-base arm and a 0.1 kg box as well, in
# about half the physics time (20/20 seeds sorted either way).
SOLVER_ITERATIONS = 20


class SimError(RbtError):
    """The simulated world cannot be built from this configuration."""


@dataclass(frozen=True)
class SimStats:
    """Cumulative wall seconds spent in the simulator, by kind, and counts.

    ``physics_s`` is ``stepSimulation``; ``ik_s`` the inverse kinematics; ``sense_s`` contact queries
    and state reads after each step and in :meth:`PandaWorld.sense`; ``render_s`` snapshots (to be
    left out of step timing and real-time factors).
    """

    physics_s: float
    ik_s: float
    sense_s: float
    render_s: float
    physics_steps: int
    ticks: int
    sim_time_s: float

    def as_dict(self) -> dict[str, float]:
        return {f.name: float(getattr(self, f.name)) for f in fields(self)}


@dataclass
class _Box:
    name: str
    body: int
    size: float
    target: Vec3
    initial: Vec3
    initial_yaw: float
    # Cached at the end of each step (see PandaWorld._refresh).
    position: Vec3 = (0.0, 0.0, 0.0)
    orientation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    speed: float = 0.0
    spin: float = 0.0
    touches_left: bool = False
    touches_right: bool = False
    touches_robot: bool = False
    picked: bool = False
    placed: bool = False


@dataclass
class _Grasp:
    name: str
    constraint: int
    offset: Vec3  # box centre minus grasp point, in world axes, when it was attached
    lost_ticks: int = 0


def _check_config(config: WorldConfig, settings: SimSettings) -> list[Problem]:
    problems: list[Problem] = []

    def bad(path: str, message: str) -> None:
        problems.append(Problem(file="", path=path, message=message))

    def finite(values: Sequence[float], path: str) -> bool:
        if len(values) != 3 or not all(isinstance(v, int | float) and math.isfinite(v) for v in values):
            bad(path, f"expected three finite numbers, got {values!r}")
            return False
        return True

    for key, value in (
        ("physics_hz", settings.physics_hz),
        ("tick_hz", config.tick_hz),
        ("place_tolerance", config.place_tolerance),
        ("skill_timeout_s", settings.skill_timeout_s),
    ):
        if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
            bad(key, f"must be a positive number, got {value!r}")
    message = None if problems else ratio_problem(settings.physics_hz, config.tick_hz)
    if message:
        bad("tick_hz", message)
    finite(config.robot_base, "robot_base")
    finite(config.gripper_start, "gripper_start")
    if not math.isfinite(config.table_height):
        bad("table_height", "must be finite")
    if not config.objects:
        bad("objects", "at least one box is needed")
    seen: set[str] = set()
    for i, o in enumerate(config.objects):
        where = f"objects[{i}]"
        if not o.name or o.name in seen:
            bad(f"{where}.name", f"box names must be non-empty and unique, got {o.name!r}")
        seen.add(o.name)
        finite(o.position, f"{where}.position")
        finite(o.target, f"{where}.target")
        if not (math.isfinite(o.size) and 0.01 <= o.size <= 0.075):
            bad(f"{where}.size", f"must be 0.01-0.075 m to fit the 8 cm gripper, got {o.size!r}")
        if len(o.color) != 4 or not all(math.isfinite(c) and 0.0 <= c <= 1.0 for c in o.color):
            bad(f"{where}.color", f"expected RGBA values in 0..1, got {o.color!r}")
        if not math.isfinite(o.yaw):
            bad(f"{where}.yaw", "must be finite")
    return problems


class PandaWorld:
    """A headless pybullet world with its own DIRECT client: the Panda, a table, boxes and their targets.

    Use as a context manager, or call :meth:`close` (idempotent). Abilities beyond
    :class:`rbt_cli.worlds.base.World`: :meth:`render`, :meth:`retreat`, :meth:`time_breakdown`; for
    tests and tools also :attr:`stats`, :meth:`positions`, :meth:`joint_velocities`,
    :meth:`gripper_position`, :meth:`box_pose`, :attr:`scene`, :attr:`arm`.

    Raises :class:`SimError` (naming the field) for an invalid configuration, before connecting.
    """

    def __init__(self, config: WorldConfig) -> None:
        settings = SimSettings.of(config.settings)
        problems = _check_config(config, settings)
        if problems:
            raise SimError(problems)
        self.config = config
        self.settings = settings
        self._steps_per_tick = round(settings.physics_hz / config.tick_hz)
        self._tick_period = self._steps_per_tick / settings.physics_hz
        self._keys = [(o, tabletop.picked(o), tabletop.placed(o), tabletop.distance(o)) for o in config.names]
        self._physics_steps = 0
        self._ticks = 0
        self._timing = panda.Timing()
        self._p: Any = None
        self._grasp: _Grasp | None = None
        self._slipped: set[str] = set()
        self._owner: _ArmSkill | None = None
        try:
            self._build()
        except BaseException:
            self.close()
            raise

    def _build(self) -> None:
        pb, data = import_pybullet()
        with quiet_fds():
            from pybullet_utils.bullet_client import BulletClient  # type: ignore[import-untyped]

            self._p = BulletClient(connection_mode=pb.DIRECT)
            p = self._p
            p.resetSimulation()
            p.setPhysicsEngineParameter(
                fixedTimeStep=1.0 / self.settings.physics_hz,
                numSolverIterations=SOLVER_ITERATIONS,
                deterministicOverlappingPairs=1,
            )
            p.setGravity(0.0, 0.0, -9.81)
            self.scene = scene.build(p, data.getDataPath(), self.config)
        self.arm = panda.PandaArm(p, self.scene.robot, self._tick_period, self._timing)
        self.arm.reset_to(self.config.gripper_start)
        error = self.arm.error_to_goal()
        if error > 0.02:
            raise SimError(
                Problem(
                    file="",
                    path="gripper_start",
                    message=f"out of the arm's reach (IK misses it by {error:.2f} m)",
                )
            )
        self._boxes = {
            o.name: _Box(o.name, self.scene.boxes[o.name], o.size, o.target, o.position, o.yaw)
            for o in self.config.objects
        }
        self._refresh()

    # -- context manager and lifetime --------------------------------------------------------------

    def __enter__(self) -> PandaWorld:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, error: BaseException | None, trace: TracebackType | None
    ) -> None:
        self.close()

    def close(self) -> None:
        """Disconnect the pybullet client. Safe to call more than once."""
        p, self._p = self._p, None
        if p is not None:
            # Already gone (e.g. the physics server died): then there is nothing left to release.
            with contextlib.suppress(Exception):
                p.disconnect()

    def _client(self) -> Any:
        if self._p is None:
            raise SimError("the simulated world is closed")
        return self._p

    # -- World protocol ----------------------------------------------------------------------------

    @property
    def time(self) -> float:
        """Simulated seconds since construction."""
        return self._physics_steps / self.settings.physics_hz

    @property
    def tick_period(self) -> float:
        return self._tick_period

    def sense(self) -> Observation:
        """This tick's observation; see the module docstring for what each field means."""
        start = time.perf_counter()
        self._client()
        grasp = self.arm.grasp_position()
        boxes = self._boxes
        conditions: dict[str, bool] = {}
        values: dict[str, float] = {}
        for name, k_picked, k_placed, k_distance in self._keys:
            b = boxes[name]
            conditions[k_picked] = b.picked
            conditions[k_placed] = b.placed
            values[k_distance] = math.dist(grasp, b.position)
        owner = self._owner
        skill = owner.info() if owner is not None else None
        obs = Observation(
            time=self.time,
            conditions=conditions,
            values=values,
            holding=self._grasp.name if self._grasp else None,
            objects=Poses(
                {n: b.position for n, b in boxes.items()}, {n: b.orientation for n, b in boxes.items()}
            ),
            skill=skill,
            gripper=grasp,
        )
        self._timing.sense_s += time.perf_counter() - start
        return obs

    def step(self) -> None:
        """Advance one tick: IK and motor commands once, then ``physics_hz / tick_hz`` physics steps."""
        p = self._client()
        self.arm.update()
        start = time.perf_counter()
        for _ in range(self._steps_per_tick):
            p.stepSimulation()
        self._timing.physics_s += time.perf_counter() - start
        self._physics_steps += self._steps_per_tick
        self._ticks += 1
        self._timing.physics_steps = self._physics_steps
        self._timing.ticks = self._ticks
        self._refresh(tick=True)

    def skill(self, verb: str, params: Mapping[str, str]) -> Skill:
        """A new ``pick`` or ``place`` skill for box ``params["obj"]`` (see :mod:`rbt_cli.sim.skills`)."""
        from rbt_cli.sim.skills import PickSkill, PlaceSkill

        obj = params.get("a", "")
        if obj not in self._boxes:
            raise SimError(f"unknown box {obj!r}; the world has {', '.join(self._boxes)}")
        if verb == "pick":
            return PickSkill(self, obj)
        if verb == "place":
            return PlaceSkill(self, obj)
        raise SimError(f"unknown skill {verb!r}; expected 'pick' or 'place'")

    def retreat(self) -> Skill:
        """A skill that lifts the gripper straight up to the travel height (e.g. before a final snapshot).

        Driven like the others (start, poll per tick, step); see :class:`rbt_cli.sim.skills.RetreatSkill`.
        """
        from rbt_cli.sim.skills import RetreatSkill

        self._client()
        return RetreatSkill(self, "")

    def disturb(self, disturbance: Disturbance) -> None:
        """Apply a person's action: ``move`` puts a box at ``to``; ``knock`` at ``to`` or its initial pose.

        A held box is released first. The box keeps upright with its current (move) or initial (knock)
        yaw, and starts at rest.
        """
        p = self._client()
        box = self._boxes.get(disturbance.object)
        if box is None:
            raise SimError(f"disturbance names unknown box {disturbance.object!r}")
        if disturbance.kind == "move":
            if disturbance.to is None:
                raise SimError(f"move {box.name}: needs a destination 'to'")
            to = disturbance.to
            yaw = p.getEulerFromQuaternion(p.getBasePositionAndOrientation(box.body)[1])[2]
        elif disturbance.kind == "knock":
            to = disturbance.to if disturbance.to is not None else box.initial
            yaw = box.initial_yaw
        else:
            raise SimError(f"unknown disturbance {disturbance.kind!r}; expected 'move' or 'knock'")
        if len(to) != 3 or not all(math.isfinite(v) for v in to):
            raise SimError(f"{disturbance.kind} {box.name}: 'to' must be three finite numbers, got {to!r}")
        if self._grasp is not None and self._grasp.name == box.name:
            self._detach()
            self.arm.open_fingers()
        p.resetBasePositionAndOrientation(box.body, to, p.getQuaternionFromEuler((0.0, 0.0, yaw)))
        p.resetBaseVelocity(box.body, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        # Contact points are otherwise those of the last step, from before the box was moved.
        p.performCollisionDetection()
        self._refresh()

    def halt(self) -> None:
        """Stop the arm where it is (hold the joints) and end any running skill; a held box stays held."""
        self._client()
        owner, self._owner = self._owner, None
        if owner is not None:
            owner.halted()
        self.arm.hold()

    def positions(self) -> dict[str, Vec3]:
        """Every box's centre, read from the simulator."""
        p = self._client()
        out: dict[str, Vec3] = {}
        for name, b in self._boxes.items():
            x, y, z = p.getBasePositionAndOrientation(b.body)[0]
            out[name] = (x, y, z)
        return out

    # -- extras ------------------------------------------------------------------------------------

    def time_breakdown(self) -> dict[str, float]:
        """:attr:`stats` as plain numbers (the :class:`~rbt_cli.worlds.base.ReportsTimes` ability)."""
        return self.stats.as_dict()

    @property
    def stats(self) -> SimStats:
        """Cumulative wall time by kind (physics, IK, sensing, rendering), steps, ticks and sim time."""
        t = self._timing
        return SimStats(t.physics_s, t.ik_s, t.sense_s, t.render_s, t.physics_steps, t.ticks, self.time)

    def render(self, path: str | Path, width: int = 640, height: int = 480) -> Path:
        """Write a PNG of the scene (tiny renderer, headless) to ``path``; returns the path.

        Its wall time is counted in ``stats.render_s`` only.
        """
        start = time.perf_counter()
        image = self._image(width, height)
        written = write_png(path, image)
        self._timing.render_s += time.perf_counter() - start
        return written

    def frame(self, width: int = 640, height: int = 480) -> Any:
        """The scene as an ``(height, width, 3)`` uint8 RGB array (the :class:`Films` ability, for
        videos); its wall time is counted in ``stats.render_s`` only."""
        start = time.perf_counter()
        image = self._image(width, height)
        self._timing.render_s += time.perf_counter() - start
        return image

    def _image(self, width: int, height: int) -> Any:
        return scene.render(self._client(), self.config, width, height)

    def joint_velocities(self) -> list[float]:
        """The seven arm joints' velocities (rad/s)."""
        self._client()
        return self.arm.joint_velocities()

    def gripper_position(self) -> Vec3:
        """World position of the grasp point between the fingertips."""
        self._client()
        return self.arm.grasp_position()

    def box_pose(self, name: str) -> tuple[Vec3, float]:
        """Box ``name``'s centre and yaw (radians), as read after the last step or change.

        Skills call this every tick; the cache :meth:`_refresh` keeps after each step, disturbance and
        release is the world's current state, so nothing is read from pybullet again here."""
        self._client()
        b = self._boxes[name]
        x, y, z, w = b.orientation
        return b.position, math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))

    # -- for the skills (rbt_cli.sim.skills) -------------------------------------------------------

    @property
    def holding(self) -> str | None:
        return self._grasp.name if self._grasp else None

    def grasp_offset(self) -> Vec3 | None:
        """The held box's centre minus the grasp point (world axes), as attached; None when empty."""
        return self._grasp.offset if self._grasp else None

    def is_picked(self, name: str) -> bool:
        return self._boxes[name].picked

    def is_placed(self, name: str) -> bool:
        return self._boxes[name].placed

    def box_state(self, name: str) -> tuple[Vec3, float, bool]:
        """Box ``name``'s cached centre, speed (m/s) and whether any part of the robot touches it."""
        b = self._boxes[name]
        return b.position, b.speed, b.touches_robot

    def target(self, name: str) -> Vec3:
        return self._boxes[name].target

    def slipped(self, name: str) -> bool:
        """Whether ``name``'s last grasp ended by slipping (rather than by release or a person)."""
        return name in self._slipped

    def release(self) -> None:
        """Open the fingers and let go of the held box (if any) now."""
        self._client()
        self._detach()
        self.arm.open_fingers()
        self._refresh()

    def claim(self, skill: _ArmSkill) -> None:
        """Make ``skill`` the one commanding the arm; a previous owner is told it was superseded."""
        previous, self._owner = self._owner, skill
        if previous is not None and previous is not skill:
            previous.superseded()

    def disown(self, skill: _ArmSkill) -> None:
        if self._owner is skill:
            self._owner = None

    # -- internals ---------------------------------------------------------------------------------

    def _detach(self) -> None:
        if self._grasp is not None:
            self._client().removeConstraint(self._grasp.constraint)
            self._grasp = None

    def _attach(self, box: _Box) -> None:
        p = self._client()
        # createConstraint's parent frame is relative to the link's centre of mass (state[0:2]), not to
        # its URDF frame (state[4:6]); the hand's centre of mass is 4 cm down its axis.
        hand = p.getLinkState(self.arm.body, self.arm.hand_link, computeForwardKinematics=1)
        hand_pos, hand_orn = hand[0], hand[1]
        box_pos, box_orn = p.getBasePositionAndOrientation(box.body)
        inv_pos, inv_orn = p.invertTransform(hand_pos, hand_orn)
        rel_pos, rel_orn = p.multiplyTransforms(inv_pos, inv_orn, box_pos, box_orn)
        constraint = p.createConstraint(
            self.arm.body,
            self.arm.hand_link,
            box.body,
            -1,
            p.JOINT_FIXED,
            (0.0, 0.0, 0.0),
            rel_pos,
            (0.0, 0.0, 0.0),
            rel_orn,
            (0.0, 0.0, 0.0, 1.0),
        )
        p.changeConstraint(constraint, maxForce=CONSTRAINT_FORCE)
        grasp = self.arm.grasp_position()
        offset = (box_pos[0] - grasp[0], box_pos[1] - grasp[1], box_pos[2] - grasp[2])
        self._grasp = _Grasp(box.name, constraint, offset)
        self._slipped.discard(box.name)

    def _refresh(self, *, tick: bool = False) -> None:
        """Read the world after a step (``tick``) or a change: contacts, the grasp model, picked, placed.

        The grasp model (attach, slip) advances only on ticks, so its slip count is in ticks.
        """
        start = time.perf_counter()
        p = self._client()
        robot = self.arm.body
        left, right = self.arm.finger_links
        for b in self._boxes.values():
            pos, orn = p.getBasePositionAndOrientation(b.body)
            b.position = (pos[0], pos[1], pos[2])
            lin, ang = p.getBaseVelocity(b.body)
            b.speed = math.sqrt(lin[0] ** 2 + lin[1] ** 2 + lin[2] ** 2)
            contacts = p.getContactPoints(bodyA=robot, bodyB=b.body)
            links = {c[3] for c in contacts}
            b.touches_left, b.touches_right = left in links, right in links
            b.touches_robot = bool(links)
            b.orientation = (orn[0], orn[1], orn[2], orn[3])
            b.spin = math.sqrt(ang[0] ** 2 + ang[1] ** 2 + ang[2] ** 2)

        if tick:
            self._update_grasp()

        for b in self._boxes.values():
            held = self._grasp is not None and self._grasp.name == b.name
            b.picked = held and (b.picked or self._clearance(b) >= PICK_CLEARANCE)
            b.placed = not held and self._rests_on_target(b)
        self._timing.sense_s += time.perf_counter() - start

    def _update_grasp(self) -> None:
        grasp = self._grasp
        if grasp is not None:
            b = self._boxes[grasp.name]
            if not self.arm.fingers_closing:
                self._detach()
            elif b.touches_left and b.touches_right:
                grasp.lost_ticks = 0
            else:
                grasp.lost_ticks += 1
                if grasp.lost_ticks >= SLIP_TICKS:
                    self._detach()
                    self._slipped.add(b.name)
        if self._grasp is None and self.arm.fingers_closing:
            for b in self._boxes.values():
                if b.touches_left and b.touches_right:
                    self._attach(b)
                    break

    def _clearance(self, b: _Box) -> float:
        """Height of the box's lowest point above the surface beneath it (storage plate or table)."""
        low = self._client().getAABB(b.body)[0][2]
        x, y = b.position[0], b.position[1]
        storage = self.scene.storage_area
        surface = storage.top if storage.contains(x, y) else self.scene.table_area.top
        return float(low - surface)

    def _rests_on_target(self, b: _Box) -> bool:
        if b.touches_robot or b.speed >= REST_SPEED or b.spin >= REST_SPIN:
            return False
        tx, ty, tz = b.target
        x, y, z = b.position
        if math.hypot(x - tx, y - ty) > self.config.place_tolerance or abs(z - tz) > PLACE_HEIGHT_TOLERANCE:
            return False
        # A cube rests flat on any face: one of its local axes must be (nearly) vertical. These are the
        # z components of the local x, y and z axes (the rotation matrix's bottom row).
        qx, qy, qz, qw = b.orientation
        vertical = (2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), 1 - 2 * (qx * qx + qy * qy))
        return max(abs(v) for v in vertical) >= UPRIGHT_COS
