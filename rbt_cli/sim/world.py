"""The simulated world: a fixed-base Franka Panda on a table with boxes, cylinders and bins.

:class:`PandaWorld` implements :class:`rbt_cli.worlds.base.World` over a physics engine, through the
seam of :mod:`rbt_cli.sim.engine`: pybullet by default (:mod:`rbt_cli.sim.bullet`, headless DIRECT),
MuJoCo with ``--mode mujoco`` (:mod:`rbt_cli.mujoco`). Everything below is the world's, whichever the
engine. The runtime drives it once per tick::

    obs = world.sense()           # cheap: the cached state of the last step, plus distances
    world.disturb(d)              # sometimes: a person moves, knocks, brings or takes an object
    s = world.skill("pick", {"a": "r_box"}); s.start(); s.poll() ...; s.cancel()
    world.step()                  # exactly physics_hz / tick_hz physics steps (240 / 30 = 8)

Grasping. Friction-only grasps slip in pybullet, so the world models the gripper: while the fingers are
commanded closed on an object (a pick names it) and *both* fingertips touch it, a weld (the engine's
fixed constraint) ties it to the hand. It is removed when the fingers are commanded open, when a person
takes the object (a disturbance), or when either finger has lost contact for :data:`SLIP_TICKS` ticks
in a row, which is reported as "grasp slipped". The fingers still squeeze the object with their motors,
so what is seen matches what is held. Closed fingers that push an object never grasp it.

Sensing (every tick, from the world, never from skill flags; read at the end of :meth:`step` so that a
skill's ``poll`` and the tree's conditions see the same state within a tick). Each object's
:class:`~rbt_cli.tabletop.vocabulary.BodyState` is read from the engine: its pose, whether it is present and
held, ``lifted`` (the picked latch below), ``at_rest`` (slower than :data:`REST_SPEED` and
:data:`REST_SPIN`) and ``touches_robot`` (from the robot's contact points with it); what else it
touches (:meth:`PandaWorld.contacts`, the objects and containers) is read only when a condition needs
it. The conditions and values are then those of one :class:`~rbt_cli.tabletop.vocabulary.Senses`, the
same as in the instant world (``{a} placed``, ``{a} on {b}``, ``{a} in {c}``, ``{a} present``,
``gripper empty`` and the distances); they are computed once per tick, when first asked for.

``lifted`` (``{a} picked``): held and at least :data:`PICK_CLEARANCE` clear of the surface below it
(the table, the storage plate, a bin's floor or wall, or the top of another object). Once true it stays
true while the object stays held, even when the arm lowers it onto its support: that latch closes the
gap that would otherwise open during the last centimetres of a place (a memoryless tree would restart
``pick``). It falls the moment the object is released; the place waits for the released object to
settle, and its goal condition normally holds on the very next tick (0 ticks of gap, measured in the
tests).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from collections.abc import Set as AbstractSet
from dataclasses import dataclass, fields
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any

from rbt_cli.errors import Problem, RbtError, RunError
from rbt_cli.sim import panda, scene
from rbt_cli.sim.engine import Engine
from rbt_cli.sim.png import write_png
from rbt_cli.sim.settings import SimSettings, ratio_problem
from rbt_cli.tabletop import geometry, vocabulary
from rbt_cli.tabletop.bounds import OBJECT
from rbt_cli.tabletop.config import SHAPES, WALL, TabletopConfig, TabletopObject, tabletop_config
from rbt_cli.tabletop.vocabulary import BodyState
from rbt_cli.worlds.base import Disturbance, Observation, Poses, Quat, Skill, Vec3, WorldConfig

if TYPE_CHECKING:
    from rbt_cli.sim.skills import _ArmSkill

PICK_CLEARANCE = 0.03  # m between a held object's bottom and the surface below it before it counts as picked
REST_SPEED = 0.01  # m/s: an object slower than this is at rest
REST_SPIN = 0.2  # rad/s
SLIP_TICKS = 2  # ticks without contact on one finger before a held object counts as slipped
# What the simulator can build (the scenario schema's bounds; graspability is the scenario's check).
MIN_SIDE, MAX_NARROW, MAX_SIDE = OBJECT.min_side, OBJECT.max_narrow, OBJECT.max_side
MAX_HEIGHT, MIN_MASS, MAX_MASS = OBJECT.max_height, OBJECT.min_mass, OBJECT.max_mass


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
class _Body:
    """One configured object and what was read of it after the last step or change."""

    config: TabletopObject
    body: int | None  # None: not in the scene
    position: Vec3
    orientation: Quat
    speed: float = 0.0
    spin: float = 0.0
    touches_left: bool = False
    touches_right: bool = False
    touches_robot: bool = False
    # (touches anything but the robot, the named objects and bins it touches); None: not read since the
    # last refresh (PandaWorld._others reads it when asked)
    others: tuple[bool, frozenset[str]] | None = None
    picked: bool = False
    # sim seconds it has been still (scene.SLEEP_THRESHOLD); asleep: Bullet sleeps it (the world asks it
    # to after scene.ASLEEP_AFTER_S), so it is not read each tick until something awake comes near it or
    # it is woken
    still_s: float = 0.0
    asleep: bool = False

    @property
    def name(self) -> str:
        return self.config.name


@dataclass
class _Grasp:
    name: str
    constraint: int  # the engine's weld
    offset: Vec3  # object centre minus grasp point, in world axes, when it was attached
    yaw: float  # the hand's yaw then (the offset turns with the hand)
    lost_ticks: int = 0


_NOTHING: frozenset[str] = frozenset()
_NO_LINKS: frozenset[int] = frozenset()
#: How near (m) a sleeping object's bounding box must come to something awake's to be read that tick
#: (an object moves at most about 2 cm in a tick: 0.5 m/s, 30 ticks a second).
NEAR = 0.03


def _quat(yaw: float) -> Quat:
    return (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))


def _check_config(config: TabletopConfig, settings: SimSettings) -> list[Problem]:
    problems: list[Problem] = []

    def bad(path: str, message: str) -> None:
        problems.append(Problem(file="", path=path, message=message))

    def finite(values: Sequence[float], path: str, n: int = 3) -> bool:
        if len(values) != n or not all(isinstance(v, int | float) and math.isfinite(v) for v in values):
            bad(path, f"expected {n} finite numbers, got {values!r}")
            return False
        return True

    for key, value in (
        ("physics_hz", settings.physics_hz),
        ("tick_hz", config.tick_hz),
        ("place_tolerance", config.place_tolerance),
        ("skill_timeout_s", settings.skill_timeout_s),
    ):
        if key == "skill_timeout_s" and value is None:
            continue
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
        bad("objects", "at least one object is needed")
    seen: set[str] = set()
    for i, o in enumerate(config.objects):
        where = f"objects[{i}]"
        if not o.name or o.name in seen:
            bad(f"{where}.name", f"object names must be non-empty and unique, got {o.name!r}")
        seen.add(o.name)
        finite(o.position, f"{where}.position")
        if o.target is not None:
            finite(o.target, f"{where}.target")
        if o.shape not in SHAPES:
            bad(f"{where}.shape", f"must be one of {', '.join(SHAPES)}, got {o.shape!r}")
        dims = o.dims
        if not (len(dims) == 3 and all(math.isfinite(d) for d in dims)):
            bad(f"{where}.size", f"expected three finite sides, got {dims!r}")
        elif (
            min(dims) < MIN_SIDE - 1e-9
            or min(dims[0], dims[1]) > MAX_NARROW + 1e-9
            or max(dims[0], dims[1]) > MAX_SIDE + 1e-9
            or dims[2] > MAX_HEIGHT + 1e-9
        ):
            bad(
                f"{where}.size",
                f"sides must be at least {MIN_SIDE} m, the narrower horizontal one at most {MAX_NARROW} m, "
                f"the other at most {MAX_SIDE} m, the height at most {MAX_HEIGHT} m; got {tuple(dims)!r}",
            )
        if not (math.isfinite(o.mass) and MIN_MASS - 1e-9 <= o.mass <= MAX_MASS + 1e-9):
            bad(f"{where}.mass", f"must be {MIN_MASS}-{MAX_MASS} kg, got {o.mass!r}")
        if len(o.color) != 4 or not all(math.isfinite(c) and 0.0 <= c <= 1.0 for c in o.color):
            bad(f"{where}.color", f"expected RGBA values in 0..1, got {o.color!r}")
        if not math.isfinite(o.yaw):
            bad(f"{where}.yaw", "must be finite")
    for i, c in enumerate(config.containers):
        where = f"containers[{i}]"
        if c.name in seen:
            bad(f"{where}.name", f"names must be unique across objects and containers, got {c.name!r}")
        seen.add(c.name)
        if finite(c.position, f"{where}.position", 2) and finite(c.size, f"{where}.size"):
            sx, sy, sz = c.size
            if sx <= 2 * WALL + MIN_SIDE or sy <= 2 * WALL + MIN_SIDE or sz <= WALL:
                bad(f"{where}.size", f"too small for walls {WALL} m thick, got {c.size!r}")
    return problems


#: What makes an engine for a world: ``(config, physics_hz)`` -> the engine holding its scene.
EngineFactory = Callable[[TabletopConfig, float], Engine]


class PandaWorld:
    """A headless pybullet world with its own DIRECT client: the Panda, a table, objects, their targets,
    containers and regions.

    Use as a context manager, or call :meth:`close` (idempotent). Abilities beyond
    :class:`rbt_cli.worlds.base.World`: :meth:`render`, :meth:`frame`, :meth:`retreat`,
    :meth:`time_breakdown`; for tests and tools also :attr:`stats`, :meth:`positions`,
    :meth:`joint_velocities`, :meth:`gripper_position`, :meth:`box_pose`, :attr:`scene`, :attr:`arm`.

    Raises :class:`SimError` (naming the field) for an invalid configuration, before connecting.
    """

    def __init__(
        self,
        scene: WorldConfig,
        *,
        gui: bool = False,
        checked: bool = False,
        engine: EngineFactory | None = None,
    ) -> None:
        """``gui``: show pybullet's own window (needs a display) instead of running headless (DIRECT);
        the physics is the same. ``checked``: the scenario checks passed ``scene`` (the ``sim`` kind
        opens what they passed): trusted, not checked again; else checked here. ``engine``: what builds
        the physics (default pybullet's, :class:`~rbt_cli.sim.bullet.BulletEngine`;
        :mod:`rbt_cli.sim.engine`)."""
        self.gui = gui
        self._make_engine = engine
        config = tabletop_config(scene)
        settings = SimSettings.of(config.settings)
        problems = [] if checked else _check_config(config, settings)
        if problems:
            raise SimError(problems)
        self.config: TabletopConfig = config
        self.settings = settings
        self._steps_per_tick = round(settings.physics_hz / config.tick_hz)
        self._tick_period = self._steps_per_tick / settings.physics_hz
        self._senses = vocabulary.Senses(config)
        self._physics_steps = 0
        self._ticks = 0
        self._timing = panda.Timing()
        self._engine: Engine | None = None
        self._grasp: _Grasp | None = None
        self._close_on: str | None = None  # the object closing fingers may grasp (a pick's)
        self.grasp_width: float | None = None  # the width across the fingers of the pick that closed them
        self._slipped: set[str] = set()
        self._owner: _ArmSkill | None = None
        self._sensed: tuple[dict[str, bool], dict[str, float]] | None = None
        self._states: dict[str, BodyState] = {}
        self._poses: Poses = Poses({})
        self._tallest: dict[str | None, float] = {}
        try:
            self._build()
        except BaseException:
            self.close()
            raise

    def _build(self) -> None:
        if self._make_engine is None:
            from rbt_cli.sim.bullet import BulletEngine

            self._engine = BulletEngine(self.config, self.settings.physics_hz, gui=self.gui)
        else:
            self._engine = self._make_engine(self.config, self.settings.physics_hz)
        engine = self._engine
        self.scene = engine.scene
        self.arm = panda.PandaArm(engine, self._tick_period, self._timing)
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
        self._bodies = {
            o.name: _Body(o, self.scene.bodies.get(o.name), o.position, _quat(o.yaw))
            for o in self.config.objects
        }
        self._names: dict[int, str] = {b.body: n for n, b in self._bodies.items() if b.body is not None}
        for name, ids in self.scene.containers.items():
            self._names.update(dict.fromkeys(ids, name))
        self._refresh()

    # -- context manager and lifetime --------------------------------------------------------------

    def __enter__(self) -> PandaWorld:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, error: BaseException | None, trace: TracebackType | None
    ) -> None:
        self.close()

    def close(self) -> None:
        """Release the engine (disconnect pybullet's client). Safe to call more than once."""
        engine, self._engine = self._engine, None
        if engine is not None:
            engine.close()

    @property
    def physics(self) -> Any:
        """The engine's own client (pybullet's), for measurements that query it
        (:mod:`rbt_cli.bench.audit`); a run never needs it."""
        return self._client().client

    @property
    def engine(self) -> Engine:
        """The engine the world runs in (:mod:`rbt_cli.sim.engine`)."""
        return self._client()

    def _client(self) -> Engine:
        if self._engine is None:
            raise SimError("the simulated world is closed")
        return self._engine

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
        conditions, values = self._sense()
        owner = self._owner
        obs = Observation(
            time=self.time,
            conditions=conditions,
            values=values,
            holding=self._grasp.name if self._grasp else None,
            objects=self._poses,
            skill=owner.info() if owner is not None else None,
            gripper=self._gripper,
        )
        self._timing.sense_s += time.perf_counter() - start
        return obs

    def step(self) -> None:
        """Advance one tick: IK and motor commands once, then ``physics_hz / tick_hz`` physics steps."""
        engine = self._client()
        self.arm.update()
        start = time.perf_counter()
        engine.step(self._steps_per_tick)
        self._timing.physics_s += time.perf_counter() - start
        self._physics_steps += self._steps_per_tick
        self._ticks += 1
        self._timing.physics_steps = self._physics_steps
        self._timing.ticks = self._ticks
        self._refresh(tick=True)

    def focus(self, conditions: AbstractSet[str], values: AbstractSet[str]) -> None:
        """Sense only the pair labels the run reads (the :class:`~rbt_cli.worlds.base.Focuses` ability)."""
        self._senses.focus(conditions, values)
        self._sensed = None

    def skill(self, verb: str, params: Mapping[str, str]) -> Skill:
        """A new skill of ``vocabulary.SKILLS`` (see :mod:`rbt_cli.sim.skills`): ``pick`` {a}, ``place``
        {a}, ``place_on`` {a, b}, ``place_in`` {a, c}, ``drop`` {a, c}, ``push`` {a, r}, ``retreat``."""
        from rbt_cli.sim import skills

        if verb == "retreat":
            return skills.RetreatSkill(self, "")
        kind = skills.SKILLS.get(verb)
        if kind is None:
            raise SimError(f"unknown skill {verb!r}; expected one of {', '.join(skills.SKILLS)}, retreat")
        obj = params.get("a", "")
        if obj not in self._bodies:
            raise SimError(f"unknown object {obj!r}; the world has {', '.join(self._bodies)}")
        for key in kind.needs:
            if key not in params:
                raise SimError(f"skill {verb!r} needs parameter {key!r}")
        return kind(self, obj, params)

    def retreat(self) -> Skill:
        """A skill that lifts the hand clear of everything and back to ``gripper_start`` (e.g. before a
        final snapshot); see :class:`rbt_cli.sim.skills.RetreatSkill`."""
        from rbt_cli.sim.skills import RetreatSkill

        self._client()
        return RetreatSkill(self, "")

    def disturb(self, disturbance: Disturbance) -> None:
        """Apply a person's action. ``move`` puts an object at ``to`` (keeping its yaw); ``knock`` at
        ``to`` or its initial pose; ``spawn`` brings an absent object in at ``to`` or its configured
        position; ``remove`` takes it out of the scene. A held object is released first. Whatever is
        put down stands upright and starts at rest. An object that appears (a spawn) where another one
        is at that moment would be thrown about by the physics: the run fails instead (RunError,
        naming both), before anything moves."""
        engine = self._client()
        b = self._bodies.get(disturbance.object)
        if b is None:
            raise SimError(f"disturbance names unknown object {disturbance.object!r}")
        kind, o = disturbance.kind, b.config
        if kind not in ("move", "knock", "spawn", "remove"):
            raise SimError(f"unknown disturbance {kind!r}; expected 'move', 'knock', 'spawn' or 'remove'")
        if kind == "move" and disturbance.to is None:
            raise SimError(f"move {b.name}: needs a destination 'to'")
        to = disturbance.to if disturbance.to is not None else o.position
        if len(to) != 3 or not all(math.isfinite(v) for v in to):
            raise SimError(f"{kind} {b.name}: 'to' must be three finite numbers, got {to!r}")
        if self._grasp is not None and self._grasp.name == b.name:
            self._detach()
            self.arm.open_fingers()
        self._wake_around(b)
        if kind == "remove":
            if b.body is not None:
                engine.remove(b.body)
                del self._names[b.body]
                self.scene.bodies.pop(b.name, None)
                b.body = None
        elif b.body is None:  # a spawn, or a move of an object not in the scene: it appears
            busy = self._in_the_way(o, to)
            if busy is not None:  # appearing inside it would throw both about: the run fails, saying so
                other, at = busy
                raise RunError(
                    f"{kind} {b.name}: cannot put {b.name} at {geometry.fmt(to)}: '{other}' is there (at "
                    f"{geometry.fmt(at)}); a {kind} needs a free spot at that moment"
                )
            b.body = engine.spawn(o, to, o.yaw)
            self._names[b.body] = b.name
            self.scene.bodies[b.name] = b.body
        else:
            yaw = geometry.yaw_of(b.orientation) if kind == "move" else o.yaw
            engine.put(b.body, to, yaw)
        self._wake_around(b)  # and what it now stands on or against
        b.picked = False
        # Contact points are otherwise those of the last step, from before the object was moved.
        engine.collide()
        self._refresh()

    def _in_the_way(self, o: TabletopObject, at: Vec3) -> tuple[str, Vec3] | None:
        """The first object in the scene (by name) that ``o`` standing upright at ``at`` would share some
        volume with, and where that object is; None when the spot is free."""
        f = geometry.footprint(o, at, o.yaw)
        half = o.height / 2
        for name in sorted(self._bodies):
            other = self._bodies[name]
            if other.body is None or name == o.name:
                continue
            s = self.state(name)
            q = s.position
            reach = geometry.vertical_half(other.config, s.orientation)
            if abs(q[2] - at[2]) >= half + reach - 1e-6:
                continue
            g = geometry.footprint(other.config, q, geometry.yaw_of(s.orientation))
            if geometry.gap(f, g) < -1e-6:
                return name, q
        return None

    def halt(self) -> None:
        """Stop the arm where it is (hold the joints) and end any running skill; a held object stays held."""
        self._client()
        owner, self._owner = self._owner, None
        if owner is not None:
            owner.halted()
        self.arm.hold()

    def positions(self) -> dict[str, Vec3]:
        """Every object's centre, read from the simulator (an absent object: where it was last, or
        will appear)."""
        engine = self._client()
        out: dict[str, Vec3] = {}
        for name, b in self._bodies.items():
            if b.body is None:
                out[name] = b.position
                continue
            x, y, z = engine.pose(b.body)[0]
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
        return self._client().image(width, height)

    def joint_velocities(self) -> list[float]:
        """The seven arm joints' velocities (rad/s)."""
        self._client()
        return self.arm.joint_velocities()

    def gripper_position(self) -> Vec3:
        """World position of the grasp point between the fingertips."""
        self._client()
        return self.arm.grasp_position()

    def box_pose(self, name: str) -> tuple[Vec3, float]:
        """Object ``name``'s centre and yaw (radians), as read after the last step or change."""
        self._client()
        b = self._bodies[name]
        return b.position, geometry.yaw_of(b.orientation)

    # -- for the skills (rbt_cli.sim.skills) -------------------------------------------------------

    @property
    def holding(self) -> str | None:
        return self._grasp.name if self._grasp else None

    def conditions(self) -> dict[str, bool]:
        """This instant's conditions (the same the tree senses)."""
        return self._sense()[0]

    def state(self, name: str) -> BodyState:
        """Object ``name``'s state as sensed now."""
        return self._states[name]

    def states(self) -> Mapping[str, BodyState]:
        """Every object's state as sensed now (read-only use)."""
        return self._states

    def object(self, name: str) -> TabletopObject:
        return self._bodies[name].config

    def touches_any(self, name: str) -> bool:
        """Whether ``name`` touches anything but the robot (its support, say)."""
        return self._others(name)[0]

    def contacts(self, name: str) -> frozenset[str]:
        """The objects and containers ``name`` touches, as sensed now (``Senses`` asks when it needs)."""
        return self._others(name)[1]

    def _others(self, name: str) -> tuple[bool, frozenset[str]]:
        """``(touches anything but the robot, the named things it touches)``, read once per refresh."""
        b = self._bodies[name]
        if b.others is None:
            touched: set[str] = set()
            other = False
            if b.body is not None:
                robot, names = self.arm.body, self._names
                for touched_body in self._client().touching(b.body):
                    if touched_body != robot:
                        other = True
                        n = names.get(touched_body)
                        if n is not None:
                            touched.add(n)
            b.others = (other, frozenset(touched) if touched else _NOTHING)
        return b.others

    def grasp_offset(self) -> Vec3 | None:
        """The held object's centre minus the grasp point (world axes), as attached and turned with the
        hand since; None when empty."""
        if self._grasp is None:
            return None
        (x, y, z), turn = self._grasp.offset, self.arm.yaw - self._grasp.yaw
        c, s = math.cos(turn), math.sin(turn)
        return (c * x - s * y, s * x + c * y, z)

    def is_picked(self, name: str) -> bool:
        return self._bodies[name].picked

    def slipped(self, name: str) -> bool:
        """Whether ``name``'s last grasp ended by slipping (rather than by release or a person)."""
        return name in self._slipped

    def close_on(self, name: str | None, width: float | None = None) -> None:
        """Name the object closing fingers may grasp (None: they grasp nothing, e.g. when pushing), and
        the width across the fingers they close on (what a place opens them to again)."""
        self._close_on = name
        self.grasp_width = width

    def release(self, width: float | None = None) -> None:
        """Open the fingers (to ``width`` m, default fully) and let go of the held object (if any) now."""
        self._client()
        self._detach()
        self._close_on = None
        self.arm.open_fingers(width)
        self._refresh()

    def letting_go(self) -> bool:
        """Whether the fingers are still opening off an object they touch and no longer hold: the hand
        must not rise yet, or it lifts what it let go of."""
        if self.arm.fingers_closing or self.arm.fingers_opened():
            return False
        held = self._grasp.name if self._grasp is not None else None
        return any(b.touches_left or b.touches_right for n, b in self._bodies.items() if n != held)

    def top(self, name: str) -> float:
        """The height of object ``name``'s highest point, as sensed now."""
        s = self._states[name]
        return s.position[2] + geometry.vertical_half(self._bodies[name].config, s.orientation)

    def tallest(self, exclude: str | None = None) -> float:
        """The height of the highest thing on the table: the table, the storage plate, container walls and
        the present objects (but ``exclude``, e.g. the held one). Kept until the next change."""
        memo = self._tallest
        if exclude in memo:
            return memo[exclude]
        z = self.scene.table_area.top
        if self.scene.storage_area is not None:
            z = max(z, self.scene.storage_area.top)
        for c in self.config.containers:
            z = max(z, self.config.table_height + c.size[2])
        for name, b in self._bodies.items():
            if b.body is not None and name != exclude:
                z = max(z, self.top(name))
        memo[exclude] = z
        return z

    def surface_below(
        self, point: Sequence[float], exclude: str | None = None, below: float = math.inf
    ) -> float:
        """The height of the highest surface under ``point`` (x, y) that is no higher than ``below``:
        the table, the storage plate, a container's floor or wall, the top of an object (not
        ``exclude``)."""
        x, y = point[0], point[1]
        top = self.config.table_height
        z = self.scene.table_area.top
        storage = self.scene.storage_area
        if storage is not None and storage.contains(x, y):
            z = max(z, storage.top)
        for c in self.config.containers:
            if geometry.inside(geometry.container_inner(c), (x, y)):
                z = max(z, top + WALL)
            elif (
                geometry.gap(geometry.container_rect(c), geometry.Footprint((x, y))) <= 0
                and top + c.size[2] <= below
            ):
                z = max(z, top + c.size[2])
        for name, b in self._bodies.items():
            if b.body is None or name == exclude:
                continue
            s = self._states[name]
            t = self.top(name)
            if t <= below and geometry.over_top(b.config, s.position, geometry.yaw_of(s.orientation), (x, y)):
                z = max(z, t)
        return z

    def claim(self, skill: _ArmSkill) -> None:
        """Make ``skill`` the one commanding the arm; a previous owner is told it was superseded."""
        previous, self._owner = self._owner, skill
        if previous is not None and previous is not skill:
            previous.superseded()

    def disown(self, skill: _ArmSkill) -> None:
        if self._owner is skill:
            self._owner = None

    # -- internals ---------------------------------------------------------------------------------

    def _sense(self) -> tuple[dict[str, bool], dict[str, float]]:
        sensed = self._sensed
        if sensed is None:
            holding = self._grasp.name if self._grasp else None
            sensed = self._sensed = self._senses.sense(self._states, self._gripper, holding, self.contacts)
        return sensed

    def _detach(self) -> None:
        if self._grasp is not None:
            self._client().unweld(self._grasp.constraint)
            self._grasp = None

    def _attach(self, b: _Body) -> None:
        engine = self._client()
        assert b.body is not None
        constraint = engine.weld(b.body)
        box_pos = engine.pose(b.body)[0]
        grasp = self.arm.grasp_position()
        offset = (box_pos[0] - grasp[0], box_pos[1] - grasp[1], box_pos[2] - grasp[2])
        self._grasp = _Grasp(b.name, constraint, offset, self.arm.yaw)
        self._slipped.discard(b.name)

    def _refresh(self, *, tick: bool = False) -> None:
        """Read the world after a step (``tick``) or a change: poses, contacts, the grasp model, the
        picked latch, and every object's :class:`BodyState`.

        The grasp model (attach, slip) advances only on ticks, so its slip count is in ticks.
        """
        start = time.perf_counter()
        engine = self._client()
        # the robot's contacts now (the grasp model needs them every tick), in one query; the others
        # only when asked (what touches what: a few conditions need it, and most ticks none does)
        touching = engine.robot_contacts()
        held = self._grasp.name if self._grasp is not None else None
        awake = [b for b in self._bodies.values() if b.body is not None and (not b.asleep or not tick)]
        moved = {b.body: self._read(b, touching, held, tick) for b in awake}
        if tick:  # what sleeps near something awake (the arm, or an object that moved) is read too
            woken = self._near_awake(engine, [b for b in awake if moved[b.body]])
            for b in self._bodies.values():
                if b.asleep and (b.body in woken or b.body in touching):
                    self._read(b, touching, held, tick)
        for b in self._bodies.values():
            b.others = None

        if tick:
            self._update_grasp()
        held = self._grasp.name if self._grasp is not None else None
        states: dict[str, BodyState] = {}
        positions: dict[str, Vec3] = {}
        orientations: dict[str, Quat] = {}
        absent: list[str] = []
        for name, b in self._bodies.items():
            if b.body is None:
                absent.append(name)
            positions[name], orientations[name] = b.position, b.orientation
            states[name] = BodyState(
                b.position,
                b.orientation,
                present=b.body is not None,
                held=held == name,
                at_rest=b.speed < REST_SPEED and b.spin < REST_SPIN,
                touches_robot=b.touches_robot,
            )
        self._states = states
        if held is not None:
            b = self._bodies[held]
            b.picked = b.picked or self._clearance(b) >= PICK_CLEARANCE
            states[held].lifted = b.picked
        for name, b in self._bodies.items():
            if name != held:
                b.picked = False
        self._poses = Poses(positions, orientations, frozenset(absent))
        self._gripper = self.arm.grasp_position()
        self._sensed = None
        self._tallest = {}
        self._timing.sense_s += time.perf_counter() - start

    def _read(self, b: _Body, touching: Mapping[int, set[int]], held: str | None, tick: bool) -> bool:
        """Read ``b``'s pose, speed and robot contacts from the engine; whether it is moving (not still).
        An object still for :data:`scene.ASLEEP_AFTER_S` is put to sleep in the engine, and once the
        engine sleeps it (its velocities are then zero: Bullet's
        ``btMultiBodyDynamicsWorld::integrateMultiBodyTransforms`` zeroes those of a sleeping body every
        step) it is not read on the next ticks; one moving, touching the robot or held is awake again."""
        engine, body = self._client(), b.body
        if body is None:
            return False
        b.position, b.orientation = engine.pose(body)
        lin, ang = engine.velocity(body)
        speed2, spin2 = lin[0] ** 2 + lin[1] ** 2 + lin[2] ** 2, ang[0] ** 2 + ang[1] ** 2 + ang[2] ** 2
        b.speed, b.spin = math.sqrt(speed2), math.sqrt(spin2)
        links = touching.get(body, _NO_LINKS)
        left, right = engine.finger_links
        b.touches_left, b.touches_right = left in links, right in links
        b.touches_robot = bool(links)
        if speed2 + spin2 >= scene.SLEEP_THRESHOLD or links or held == b.name:
            b.still_s, b.asleep = 0.0, False
            return True
        if tick and not b.asleep:
            b.still_s += self._tick_period
            if b.still_s >= scene.ASLEEP_AFTER_S - 1e-9:  # (a sum of tick periods)
                if speed2 + spin2 == 0.0:  # Bullet sleeps it: it zeroes a sleeping body's velocities
                    b.asleep = True
                else:  # until its island sleeps, Bullet still moves it: it is read on
                    engine.sleep(body)
        return False

    def _near_awake(self, engine: Engine, moving: Sequence[_Body]) -> set[int]:
        """The bodies whose bounding boxes come within :data:`NEAR` of the robot's links or of an object
        that moved this tick: those something awake may have touched."""
        margins = [(b.body, NEAR + b.speed * self._tick_period) for b in moving if b.body is not None]
        return engine.near(NEAR, margins)

    def _wake_around(self, b: _Body) -> None:
        """Wake ``b`` and what sleeps near it, before a person moves, knocks or removes it: what rests on
        or against it must fall as it would (a sleeping body stays where it is, even in the air, and a
        velocity set on it does nothing, until it is woken)."""
        engine = self._client()
        if b.body is None:
            return
        near = engine.around(b.body, NEAR) | {b.body}
        for other in self._bodies.values():
            if other.body is not None and other.body in near:
                engine.wake(other.body)
                other.still_s, other.asleep = 0.0, False

    def _update_grasp(self) -> None:
        grasp = self._grasp
        if grasp is not None:
            b = self._bodies[grasp.name]
            if not self.arm.fingers_closing or b.body is None:
                self._detach()
            elif b.touches_left and b.touches_right:
                grasp.lost_ticks = 0
            else:
                grasp.lost_ticks += 1
                if grasp.lost_ticks >= SLIP_TICKS:
                    self._detach()
                    self._slipped.add(b.name)
        if self._grasp is None and self.arm.fingers_closing and self._close_on is not None:
            b = self._bodies[self._close_on]
            if b.body is not None and b.touches_left and b.touches_right:
                self._attach(b)

    def _clearance(self, b: _Body) -> float:
        """Height of the object's lowest point above the surface beneath it."""
        if b.body is None:
            return 0.0
        low = self._client().bottom(b.body)
        return low - self.surface_below(b.position, exclude=b.name, below=low + 0.005)
