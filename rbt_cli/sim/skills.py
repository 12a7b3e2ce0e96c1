"""The simulator's skills (SPEC §5), shaped like ROS 2 actions: ``start``, ``poll`` once per tick,
``cancel``.

A skill only sets goals for the arm (:class:`rbt_cli.sim.panda.PandaArm`); the world's :meth:`step`
moves it. Every decision reads the world's sensing of the last step, the same the tree sees. Verbs and
parameters are those of :data:`rbt_cli.tabletop.vocabulary.SKILLS`:

- ``pick`` {a}: rise, move above ``a``, open the fingers to its width (plus a margin), descend (a tall
  object is grasped near its top, so the palm never touches it; where every grasp's hand meets a
  neighbour, from the least higher up that clears them: :func:`_grasp_lift`), close, lift; succeeds on
  the tick ``{a} picked`` holds. A held other object is dropped first.
- ``place`` {a} (to its target), ``place_on`` {a, b} (on top of object ``b``), ``place_in`` {a, c} (a
  free spot of container or region ``c`` within reach and the hand's yaw there, chosen together and
  deterministically by :func:`rbt_cli.tabletop.places.spot`; none: fails "full"): rise, move over the
  goal (turning to that yaw, or to its half turn where that keeps the wrist clearer of its limits:
  :func:`rbt_cli.tabletop.reach.wrist_yaw`, as every put does with the yaw it holds), lower until
  the object rests on its support (the target plate, the top of ``b``, a bin's floor), release (the
  fingers open to the object, not fully), wait for it to settle, retreat upwards. No skill's rise
  starts while the fingers are still opening off an object they let go of. Stays RUNNING from the
  release until the object has settled (so a memoryless tree keeps ticking it rather than
  restarting ``pick``); succeeds after the retreat, with the goal condition (``{a} placed``, ``{a} on
  {b}``, ``{a} in {c}``) true.
- ``drop`` {a, c}: as ``place_in`` into container ``c``, but the object is let go above the rim (its
  bottom 2 cm over it: :func:`rbt_cli.tabletop.places.drop_point`) and falls onto the free spot: for
  bins too deep to lower it into. Succeeds after the retreat, with ``{a} in {c}`` true.
- ``push`` {a, r}: slide ``a`` along the table to a free spot of region ``r``: the closed fingers come
  down low (their tips about 1 cm above the table) on the side away from the goal, turned so that
  their broad side faces the object, and move slowly along the line from the object through the goal,
  re-aimed every tick; when the object turns or drifts off that line the hand backs off, rises and
  comes down behind it again (at most :data:`MAX_REAIMS` times). Then it backs off and rises, and
  succeeds once ``{a} in {r}`` holds. Objects up to 0.15 m wide.
- ``retreat``: rise clear of everything, then return to ``gripper_start``.

Travel height: the grasp point moves between places :data:`TRAVEL_CLEARANCE` above the tallest thing
on the table (objects, container walls, the storage plate) plus what the held object hangs below the
hand. Coming down from it (a pick's descent, a put's lowering), the arm takes a posture that keeps
every link clear of what stands on the table where the usual one would not
(:func:`rbt_cli.tabletop.clearance.clear_posture`: the forearm turned away from a tower beside the
object), and a rise from there goes up the same way, in the next skill too (:data:`RISE_ON_WAY`).

Timeouts (sim seconds from ``start``), per verb (:data:`TIMEOUTS`): ``pick`` 15, ``place`` 15,
``place_on`` 20, ``place_in`` 20, ``drop`` 20, ``push`` 40, ``retreat`` 10. A scenario's ``skill_timeout_s``
overrides them all when given.

Results of ``poll``: ``RUNNING`` while the arm moves or waits; ``SUCCEEDED`` as above; ``FAILED`` with a
reason and its :class:`~rbt_cli.events.FailureReason`: ``"unreachable..."`` (UNREACHABLE: the goal is
outside the conservative workspace, saying which limit; or the grasp point is still more than 2 cm
from a goal after waiting there :data:`CONVERGE_S`, saying how far short and which joints are at their
limits), ``"grasp missed"`` (MISSED), ``"grasp slipped"`` (SLIPPED), ``"<a>
taken from the gripper"`` (TAKEN), ``"not holding <a>"`` (NOT_HOLDING), ``"<a> settled N cm from its
target"`` / ``"... not on <b>"`` / ``"... outside <c>"`` (MISPLACED), ``"no free spot for <a> in <c>"``
(FULL), ``"<a> is not in the scene"`` (ABSENT), ``"timeout after T s"`` (TIMEOUT), ``"cancelled"``,
``"halted"`` or ``"superseded by another skill"`` (CANCELLED). A failing skill holds the arm where it
is.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, ClassVar

from rbt_cli.events import FailureReason
from rbt_cli.sim import panda
from rbt_cli.tabletop import clearance, geometry, places, vocabulary
from rbt_cli.tabletop.reach import APPROACH, choose_yaw, reach_problem, reachable, wrist_yaw
from rbt_cli.worlds.base import RUNNING, SUCCEEDED, SkillInfo, SkillState, SkillStatus, Vec3

if TYPE_CHECKING:
    from rbt_cli.sim.world import PandaWorld

#: Sim seconds each verb may take by default (``skill_timeout_s`` overrides them all).
TIMEOUTS: dict[str, float] = {
    "pick": 15.0,
    "place": 15.0,
    "place_on": 20.0,
    "place_in": 20.0,
    "drop": 20.0,
    "push": 40.0,
    "retreat": 10.0,
}

#: m from where the arm last came down with a posture within which a rise goes up the same way
RISE_ON_WAY = 0.01
TRAVEL_CLEARANCE = APPROACH  # m of the grasp point (or the held object's bottom) above the tallest thing
LIFT_HEIGHT = 0.06  # m a picked object is lifted; picked needs PICK_CLEARANCE (3 cm) of it
GRASP_DEPTH = places.GRASP_DEPTH  # m at most between an object's top and the grasp point
TIP_CLEARANCE = places.TIP_CLEARANCE  # m at least between the grasp point and the support
LOWER_HEIGHT = 0.03  # m above the resting height where a place slows down for the touch-down
TOUCH_NEAR = 0.015  # m: a held object touching something this close to its rest is down
ARRIVE_TOLERANCE = 0.005  # m: the grasp point is at the goal
UNREACHABLE_TOLERANCE = 0.02  # m: still this far after converging means the goal cannot be reached
CONVERGE_S = 1.0  # s the waypoint may wait at a goal for the arm to catch up
CLOSE_S = 1.0  # s for the fingers to close on the object
RETRACK_DISTANCE = 0.02  # m an object may move during the descent before the pick starts over
SETTLE_TICKS = 2  # consecutive ticks at rest before a released object counts as settled
PUSH_SPEED = 0.08  # m/s along the push
PUSH_DONE = 0.01  # m: the object's centre is this close to the goal spot
PUSH_LEAD = 0.03  # m the hand aims ahead of where it touches the object
PUSH_NEAR = 0.04  # m from the spot: the last stretch of a push
BACK_OFF = 0.03  # m the hand backs away from a pushed object before rising
REAIM_LATERAL = 0.02  # m the object may drift off the pushing line before the push re-aims
REAIM_ANGLE = math.radians(25.0)  # the line to the goal may turn this much before the push re-aims
MAX_REAIMS = 4
JOINT_LIMIT_NEAR = 0.02  # rad: a joint this close to its limit is at it (an "unreachable" names it)
HOVER_CLEARANCE = 0.04  # m over the tallest thing while a push comes round the object again


class _Phase(enum.Enum):
    RISE = "rise"
    ABOVE = "above"
    DESCEND = "descend"
    CLOSE = "close"
    LIFT = "lift"
    OVER = "over"
    LOWER = "lower"
    TOUCH = "touch"
    SETTLE = "settle"
    PUSH = "push"
    BACK = "back"
    RETREAT = "retreat"
    HOME = "home"


class _Move(enum.Enum):
    MOVING = "moving"
    ARRIVED = "arrived"
    UNREACHABLE = "unreachable"


def _failed(reason: str, code: FailureReason) -> SkillStatus:
    return SkillStatus(SkillState.FAILED, reason, code)


class _ArmSkill:
    """What every skill shares: the lifecycle, timeouts, arm ownership and guarded moves."""

    verb = ""
    needs: ClassVar[tuple[str, ...]] = ("a",)

    def __init__(self, world: PandaWorld, obj: str, params: Mapping[str, str] | None = None) -> None:
        self._world = world
        self._obj = obj
        self._params = dict(params) if params else ({"a": obj} if obj else {})
        self._status: SkillStatus | None = None
        self._started_at: float | None = None
        self._phase = _Phase.RISE
        self._phase_since = 0.0
        self._at_goal_since: float | None = None
        self._goal: Vec3 | None = None
        self._posture: clearance.Posture | None = None  # the arm's posture the moves are drawn toward

    def __repr__(self) -> str:
        if self._status is not None:
            state = self._status.state.value
        else:
            state = "running" if self._started_at is not None else "new"
        return f"<{self.verb} {self._obj}: {state}, {self._phase.value}>"

    @property
    def phase(self) -> str:
        """The current phase's name (for traces and tests)."""
        return self._phase.value

    @property
    def timeout(self) -> float:
        """Sim seconds this skill may take: ``skill_timeout_s`` when given, else :data:`TIMEOUTS`."""
        given = self._world.settings.skill_timeout_s
        return given if given is not None else TIMEOUTS[self.verb]

    def info(self) -> SkillInfo:
        """What the observation reports of the skill commanding the arm."""
        keys = ("a", *self.needs[1:]) if self._obj else ()
        return SkillInfo(
            self.verb, tuple((k, self._params[k]) for k in keys if k in self._params), self._phase.value
        )

    # -- Skill protocol ----------------------------------------------------------------------------

    def start(self) -> None:
        """Send the goal: take over the arm. Calling it again is a no-op (one goal per skill)."""
        if self._started_at is not None:
            return
        world = self._world
        self._started_at = world.time
        world.claim(self)
        # Continue from where the gripper actually is, not from a previous skill's waypoint.
        world.arm.rebase()
        if self._obj and not world.state(self._obj).present:
            self._end(_failed(f"{self._obj} is not in the scene", FailureReason.ABSENT))
            return
        self._begin()

    def poll(self) -> SkillStatus:
        """Advance this skill by one tick's worth of decisions; see the module docstring for results."""
        if self._status is not None:
            return self._status
        if self._started_at is None:
            self.start()
            if self._status is not None:
                return self._status
        world = self._world
        elapsed = world.time - (self._started_at or 0.0)
        if elapsed > self.timeout:
            return self._fail(f"timeout after {elapsed:.1f} s", FailureReason.TIMEOUT)
        if self._obj and not world.state(self._obj).present:
            return self._fail(f"{self._obj} is not in the scene", FailureReason.ABSENT)
        return self._advance()

    def cancel(self) -> None:
        """Stop: hold the arm where it is. A held object stays held (the fingers stay closed)."""
        if self._status is None:
            self._world.arm.hold()
            self._status = _failed("cancelled", FailureReason.CANCELLED)
            self._world.disown(self)

    # -- called by the world -----------------------------------------------------------------------

    def superseded(self) -> None:
        if self._status is None:
            self._status = _failed("superseded by another skill", FailureReason.CANCELLED)

    def halted(self) -> None:
        if self._status is None:
            self._status = _failed("halted", FailureReason.CANCELLED)

    # -- for subclasses ----------------------------------------------------------------------------

    def _begin(self) -> None:
        raise NotImplementedError

    def _advance(self) -> SkillStatus:
        raise NotImplementedError

    def _enter(self, phase: _Phase) -> None:
        self._phase = phase
        self._phase_since = self._world.time
        self._at_goal_since = None
        self._goal = None

    def _end(self, status: SkillStatus) -> None:
        """End before any move (from ``_begin``)."""
        self._status = status
        self._world.disown(self)

    def _fail(self, reason: str, code: FailureReason) -> SkillStatus:
        self._world.arm.hold()
        self._status = _failed(reason, code)
        self._world.disown(self)
        return self._status

    def _succeed(self) -> SkillStatus:
        self._status = SUCCEEDED
        self._world.disown(self)
        return SUCCEEDED

    def _unreachable(self, point: Vec3, what: str, yaw: float | None = None) -> SkillStatus | None:
        """A failure when a top-down grasp at ``point`` (at gripper ``yaw``, or any) is beyond the
        Panda's reach (:mod:`rbt_cli.tabletop.reach`), else None."""
        base = self._world.config.robot_base
        if reachable(point, base, yaw):
            return None
        return _failed(
            f"unreachable: {what} at {geometry.fmt(point)} is {reach_problem(point, base, yaw)}",
            FailureReason.UNREACHABLE,
        )

    def _stuck(self) -> str:
        """Why the grasp point did not get to its goal (the reach model said it could): how far short it
        stayed, and the arm's joints that are at their limits, or else the reach model's own word."""
        arm = self._world.arm
        goal = arm.goal or arm.waypoint
        short = arm.error_to_goal()
        joints = arm.joint_positions()
        at_limit = [
            f"joint {j + 1} at {'its lower' if q - lo < hi - q else 'its upper'} limit ({q:.2f} rad)"
            for j, (q, lo, hi) in enumerate(zip(joints, panda.ARM_LOWER, panda.ARM_UPPER, strict=False))
            if min(q - lo, hi - q) <= JOINT_LIMIT_NEAR
        ]
        why = (
            ", ".join(at_limit)
            or reach_problem(goal, self._world.config.robot_base, arm.yaw)
            or (
                "no joint is at its limit: something holds the arm back, or the motors cannot follow at this "
                "physics rate"
            )
        )
        return f"unreachable: the hand stayed {short * 100:.1f} cm short of {geometry.fmt(goal)} ({why})"

    def _travel_z(self, clearance: float = TRAVEL_CLEARANCE) -> float:
        """The grasp point's height for moving between places: ``clearance`` over the tallest thing on the
        table, and over it by the held object's overhang below the hand."""
        world = self._world
        held = world.holding
        hanging = 0.0
        if held is not None:
            offset = world.grasp_offset() or (0.0, 0.0, 0.0)
            s = world.state(held)
            hanging = max(0.0, geometry.vertical_half(world.object(held), s.orientation) - offset[2])
        return world.tallest(exclude=held) + clearance + hanging

    def _rise(self, height: float | None = None) -> _Move:
        """Straight up from where the grasp point was when the phase began, to the travel height (or
        ``height``)."""
        if self._goal is None and self._world.letting_go():
            return _Move.MOVING  # the fingers open off what they let go of before the hand rises
        arm = self._world.arm
        if self._goal is None:
            x, y, z = arm.waypoint
            self._goal = (x, y, max(z, self._travel_z() if height is None else height))
            came = arm.came_down
            if self._posture is None and came is not None and math.dist(came[0], (x, y)) <= RISE_ON_WAY:
                # up the way the arm came down (a pick's, for the place after it): clear of what stands
                # beside it, where the reach model's pose up there, which the arm would be drawn to,
                # may bring the forearm onto a tower while the hand is still low
                self._posture = came[1]
        return self._move(self._goal, None, panda.TRAVEL_SPEED)

    def _move(self, goal: Vec3, yaw: float | None, speed: float) -> _Move:
        """Command a move toward ``goal`` and report whether the grasp point has got there."""
        world, arm = self._world, self._world.arm
        if self._posture is None:
            arm.move_to(goal, yaw, speed)
            came = arm.came_down
            if came is not None and math.dist(came[0], goal[:2]) > RISE_ON_WAY:
                arm.came_down = None  # gone elsewhere: that way is not this move's
        else:
            arm.move_to(goal, yaw, speed, self._posture.at(arm.waypoint[2]))
            arm.came_down = ((goal[0], goal[1]), self._posture)
        if not arm.waypoint_at_goal():
            self._at_goal_since = None
            return _Move.MOVING
        if self._at_goal_since is None:
            self._at_goal_since = world.time
        error = arm.error_to_goal()
        if error <= ARRIVE_TOLERANCE:
            return _Move.ARRIVED
        if world.time - self._at_goal_since >= CONVERGE_S:
            return _Move.ARRIVED if error <= UNREACHABLE_TOLERANCE else _Move.UNREACHABLE
        return _Move.MOVING

    def _clear_posture(self, point: Vec3, yaw: float, exclude: str) -> clearance.Posture | None:
        """The arm's posture for coming straight down from the travel height to a top-down grasp at
        ``point`` and ``yaw`` with every link of the arm clear of what stands on the table but
        ``exclude`` (:func:`rbt_cli.tabletop.clearance.clear_posture`); None: the usual posture is."""
        world = self._world
        base, top = world.config.robot_base, max(point[2], self._travel_z())
        return clearance.clear_posture(
            point, yaw, world.arm.joint_positions(), solids(world, exclude), base, top
        )

    def _lost_grip(self) -> SkillStatus:
        if self._world.slipped(self._obj):
            return self._fail("grasp slipped", FailureReason.SLIPPED)
        return self._fail(f"{self._obj} taken from the gripper", FailureReason.TAKEN)


def _grasp(world: PandaWorld, name: str) -> tuple[float, float]:
    """``(gripper yaw, width across the fingers)`` for grasping object ``name`` as it stands: a cube on
    two opposite faces (the nearest quarter turn, or the other one when the hand would hit a neighbour
    there), a cuboid across its narrow side (or its other side, if that fits the hand, when a neighbour
    is in the way), a cylinder at the yaw nearest the hand's own whose palm and
    fingers clear the neighbours (the palm is 21 cm long: turned the wrong way it knocks over a tall
    object next to a short one)."""
    o = world.object(name)
    sx, sy, _ = o.dims
    yaw = geometry.yaw_of(world.state(name).orientation)
    if o.shape == "cylinder":
        here = geometry.half_turn(world.arm.yaw)
        turns = sorted(
            (geometry.half_turn(k * math.pi / HAND_TURNS) for k in range(HAND_TURNS)),
            key=lambda a: abs(geometry.half_turn(a - here)),
        )
        return _within_reach(world, name, _clear_yaw(world, name, sx, [here, *turns]), turns), sx
    if abs(sx - sy) < 1e-6:
        base = panda.grasp_yaw(yaw)
        yaws = [base, geometry.half_turn(base + math.pi / 2)]
        return _within_reach(world, name, _clear_yaw(world, name, sx, yaws), yaws), sx
    # a cuboid across its narrow side; across the other one too when the hand would hit a neighbour
    # and that side still fits the hand
    sides = sorted(((sx, yaw), (sy, yaw + math.pi / 2)))
    options = [(w, panda.closing_yaw(a)) for w, a in sides if w <= vocabulary.GRASP_WIDTH] or [
        (sides[0][0], panda.closing_yaw(sides[0][1]))
    ]
    chosen = _clear_yaw(world, name, options[-1][0], [a for _, a in options])
    width = next(w for w, a in options if a == chosen)
    return _within_reach(world, name, chosen, [a for w, a in options if w == width]), width


def _within_reach(world: PandaWorld, name: str, chosen: float, equivalents: list[float]) -> float:
    """The grasp yaw for ``name`` among ``chosen`` (clear of the neighbours) and its ``equivalents``
    (each with its half turn): :func:`rbt_cli.tabletop.reach.choose_yaw` at the grasp point, so that
    no joint, the wrist's above all, is at its limit."""
    x, y, _ = world.state(name).position
    others = [a for a in equivalents if abs(geometry.half_turn(a - chosen)) > 1e-9]
    return choose_yaw((x, y, _grasp_height(world, name)), world.config.robot_base, [chosen, *others])


#: yaws a cylinder may be grasped at, over a half turn (the hand is symmetric under a half turn)
HAND_TURNS = 12
#: m of the object's side the finger pads hold at least, when a grasp is raised over a neighbour
PAD_HOLD = 0.025


def _grasp_lift(world: PandaWorld, name: str, width: float, yaw: float) -> float:
    """How far (m) above :func:`_grasp_height` the hand grasps ``name`` at ``yaw`` so that its palm and
    fingers pass over the neighbours they would meet (by :data:`~rbt_cli.tabletop.places.HAND_GAP`),
    the pads still holding :data:`PAD_HOLD` of the object's side; 0 when none is met or rising that
    far would not clear them all."""
    s = world.state(name)
    xy = (s.position[0], s.position[1])
    grasp_z = _grasp_height(world, name)
    highest = s.position[2] + geometry.vertical_half(world.object(name), s.orientation)
    highest += places.FINGER_BELOW - PAD_HOLD
    hand = places.Hand(yaw, panda.finger_opening(width))
    lift = 0.0
    for other, st in world.states().items():
        if other == name or not st.present or st.held or math.dist(xy, st.position[:2]) > 0.3:
            continue
        o = world.object(other)
        f = geometry.footprint(o, st.position, geometry.yaw_of(st.orientation))
        top = st.position[2] + geometry.vertical_half(o, st.orientation) + places.HAND_GAP
        if geometry.gap(hand.palm(xy), f) < places.HAND_GAP:
            lift = max(lift, top - (grasp_z + places.PALM_LOW))
        if min(geometry.gap(finger, f) for finger in hand.fingers(xy)) < places.HAND_GAP:
            lift = max(lift, top - (grasp_z - places.FINGER_BELOW))
    return lift if grasp_z + lift <= highest else 0.0


def _clear_yaw(world: PandaWorld, name: str, width: float, yaws: list[float]) -> float:
    """The first of ``yaws`` at which the hand, come down to grasp ``name``, keeps clear of every
    neighbour tall enough to meet it; else the one at which it clears them from the least higher up
    (:func:`_grasp_lift`); else the one that comes closest to clear."""
    s = world.state(name)
    xy = (s.position[0], s.position[1])
    grasp_z = _grasp_height(world, name)
    palm_z, tips_z = grasp_z + places.PALM_LOW, grasp_z - places.FINGER_BELOW
    near: list[tuple[geometry.Footprint, float]] = []
    for other, st in world.states().items():
        if other == name or not st.present or st.held:
            continue
        if math.dist(xy, st.position[:2]) > 0.3:
            continue
        top = st.position[2] + geometry.vertical_half(world.object(other), st.orientation)
        if top > tips_z:
            near.append(
                (geometry.footprint(world.object(other), st.position, geometry.yaw_of(st.orientation)), top)
            )
    if not near:
        return yaws[0]
    best, best_gap = yaws[0], -math.inf
    for yaw in yaws:
        hand = places.Hand(yaw, panda.finger_opening(width))
        gap = math.inf
        for f, top in near:
            if top > palm_z:
                gap = min(gap, geometry.gap(hand.palm(xy), f))
            gap = min(gap, *(geometry.gap(finger, f) for finger in hand.fingers(xy)))
        if gap >= places.HAND_GAP:
            return yaw
        if gap > best_gap:
            best, best_gap = yaw, gap
    # none is clear: the one the hand clears from least higher up, if any does
    lifts = [(lift, yaw) for yaw in yaws if (lift := _grasp_lift(world, name, width, yaw)) > 0]
    return min(lifts)[1] if lifts else best


def _grasp_height(world: PandaWorld, name: str) -> float:
    """The grasp point's height for picking ``name``: its centre, or higher for a tall object (at most
    :data:`GRASP_DEPTH` below its top, so the palm stays clear of it), never closer than
    :data:`TIP_CLEARANCE` to what it stands on."""
    s = world.state(name)
    return places.grasp_height(s.position[2], geometry.vertical_half(world.object(name), s.orientation))


class PickSkill(_ArmSkill):
    """``pick {a}``: rise, move above the object, open, descend, close (the grasp attaches), lift.

    Succeeds on the tick ``{a} picked`` holds. If another object is held at start, it is released first
    (it drops where it is). If ``a`` is already held, only the lift remains.
    """

    verb = "pick"

    def __init__(self, world: PandaWorld, obj: str, params: Mapping[str, str] | None = None) -> None:
        super().__init__(world, obj, params)
        self._lift_from = 0.0  # grasp point height when the fingers closed
        self._opened = -1.0  # the width the fingers were last opened to
        self._descend_xy = (0.0, 0.0)  # where the object was when the descent began
        self._chosen = (0.0, 0.0, 0.0)  # (yaw, width, height) the descent grasps at
        self._choice: tuple[tuple[object, ...], tuple[float, float, float]] | None = None  # (where, grasp)
        self._posture_for: tuple[tuple[float, ...], clearance.Posture | None] | None = None

    def _grasp_choice(self, x: float, y: float, orientation: tuple[float, ...]) -> tuple[float, float, float]:
        """:func:`_grasp` for the object where it is now, and the grasp point's height (raised over a
        neighbour the hand would meet there: :func:`_grasp_lift`), worked out again only when it has
        moved or turned (it looks at every neighbour: not once per tick while the arm travels above it)."""
        key = (round(x, 3), round(y, 3), tuple(round(q, 3) for q in orientation))
        if self._choice is None or self._choice[0] != key:
            world = self._world
            yaw, width = _grasp(world, self._obj)
            height = _grasp_height(world, self._obj) + _grasp_lift(world, self._obj, width, yaw)
            self._choice = (key, (yaw, width, height))
        return self._choice[1]

    def _posture_choice(self, x: float, y: float, z: float, yaw: float) -> clearance.Posture | None:
        """:meth:`_clear_posture` for the grasp at ``(x, y, z)`` and ``yaw``, worked out again only when
        the object has moved or the grasp turned (it looks at every neighbour)."""
        key = (round(x, 3), round(y, 3), round(z, 3), round(yaw, 3))
        if self._posture_for is None or self._posture_for[0] != key:
            self._posture_for = (key, self._clear_posture((x, y, z), yaw, self._obj))
        return self._posture_for[1]

    def _begin(self) -> None:
        world = self._world
        holding = world.holding
        if holding is not None and holding != self._obj:
            world.release()
        if world.holding == self._obj:
            self._enter(_Phase.LIFT)
            self._lift_from = world.arm.waypoint[2]
        else:
            world.close_on(None)
            # the fingers stay as they are while rising: what the last place let go of may still be
            # between them (the tree moves on as soon as it rests), and opening wider would brush its
            # neighbours; they open to this object's width above it (ABOVE)
            self._enter(_Phase.RISE)

    def _advance(self) -> SkillStatus:
        world, arm = self._world, self._world.arm
        if world.is_picked(self._obj):
            return self._succeed()
        s = world.state(self._obj)
        x, y, _ = s.position
        phase = self._phase
        move = _Move.MOVING
        if phase is _Phase.RISE:
            move = self._rise()
            if move is _Move.ARRIVED:
                self._enter(_Phase.ABOVE)
        elif phase is _Phase.ABOVE:
            yaw, width, height = self._grasp_choice(x, y, s.orientation)
            far = self._unreachable((x, y, height), self._obj, yaw)
            if far is not None:
                return self._fail(far.reason, FailureReason.UNREACHABLE)
            if self._opened != width:
                arm.open_fingers(width)
                self._opened = width
            self._posture = self._posture_choice(x, y, height, yaw)
            move = self._move((x, y, self._travel_z()), yaw, panda.TRAVEL_SPEED)
            if move is _Move.ARRIVED:
                self._enter(_Phase.DESCEND)
                self._descend_xy = (x, y)
                self._chosen = (
                    yaw,
                    width,
                    height,
                )  # kept for the descent: the fingers are open to this width
        elif phase is _Phase.DESCEND:
            if math.dist(self._descend_xy, (x, y)) > RETRACK_DISTANCE:
                # A person moved the object while we came down: go up and start over.
                self._enter(_Phase.RISE)
                return RUNNING
            yaw, width, height = self._chosen
            move = self._move((x, y, height), yaw, panda.APPROACH_SPEED)
            if move is _Move.ARRIVED:
                world.close_on(self._obj, width)
                arm.close_fingers()
                self._enter(_Phase.CLOSE)
        elif phase is _Phase.CLOSE:
            if world.holding == self._obj:
                self._lift_from = arm.waypoint[2]
                self._enter(_Phase.LIFT)
            elif world.time - self._phase_since > CLOSE_S or max(arm.finger_positions()) < 0.004:
                world.close_on(None)
                arm.open_fingers(_grasp(world, self._obj)[1])
                return self._fail("grasp missed", FailureReason.MISSED)
            return RUNNING
        else:  # LIFT
            if world.holding != self._obj:
                return self._lost_grip()
            x0, y0, _ = arm.waypoint
            move = self._move((x0, y0, self._lift_from + LIFT_HEIGHT), None, panda.APPROACH_SPEED)
            if move is _Move.ARRIVED:
                # Lifted the full height and still not clear: the object must be caught on something.
                return self._fail("grasp slipped", FailureReason.SLIPPED)
        if move is _Move.UNREACHABLE:
            return self._fail(self._stuck(), FailureReason.UNREACHABLE)
        return RUNNING


class _PutSkill(_ArmSkill):
    """What ``place``, ``place_on`` and ``place_in`` share: rise, move over the goal, lower until the
    object rests on its support, release, wait for it to settle, retreat.

    A subclass says where the object's centre comes to rest (:meth:`_rest`), which condition says it is
    done (:attr:`_done`) and how to say where it ended otherwise (:meth:`_missed`).
    """

    def __init__(self, world: PandaWorld, obj: str, params: Mapping[str, str] | None = None) -> None:
        super().__init__(world, obj, params)
        self._settled_ticks = 0
        self._done = ""
        self._floor: tuple[tuple[float, float], float] | None = None  # hand_floor at a goal, kept
        self._release_yaw: float | None = None  # the hand's yaw over the goal and at the release

    def _choose(self) -> SkillStatus | None:
        """Decide the goal at start; a failure ends the skill before it moves."""
        return None

    def _rest(self) -> Vec3:
        """Where the object's centre rests when the skill is done (read every tick)."""
        raise NotImplementedError

    def _missed(self, position: Vec3) -> str:
        raise NotImplementedError

    def _begin(self) -> None:
        world = self._world
        if world.holding != self._obj:
            self._end(_failed(f"not holding {self._obj}", FailureReason.NOT_HOLDING))
            return
        problem = self._choose()
        if problem is None:
            # the held object turns with the hand: a half turn leaves a box's or cylinder's footprint as
            # it is, and may keep the wrist from its limit over the goal
            rest = self._rest()
            ox, oy, oz = world.grasp_offset() or (0.0, 0.0, 0.0)
            grasp = (rest[0] - ox, rest[1] - oy, rest[2] - oz)
            base, now = world.config.robot_base, world.arm.yaw
            self._release_yaw = wrist_yaw(grasp, base, self._wanted_yaw(), now)
            problem = self._unreachable(grasp, f"the spot for {self._obj}", self._release_yaw)
        if problem is not None:
            self._end(problem)
        else:
            self._enter(_Phase.RISE)

    def _grasp_goal(self, height_above_rest: float) -> Vec3:
        """Where the grasp point goes so the held object's centre is ``height_above_rest`` over its rest,
        or over where the hand must stop above walls and other objects (:func:`hand_floor`)."""
        tx, ty, tz = self._rest()
        ox, oy, oz = self._world.grasp_offset() or (0.0, 0.0, 0.0)
        x, y = tx - ox, ty - oy
        cached = self._floor
        if cached is None or math.dist(cached[0], (x, y)) > 0.001:
            cached = self._floor = ((x, y), hand_floor(self._world, (x, y), self._hand(), self._obj))
        return (x, y, max(tz - oz, cached[1]) + height_above_rest)

    def _hand(self) -> places.Hand:
        """The hand as it holds the object: its yaw at the release, and its fingers as they open there."""
        yaw = self._yaw()
        return places.Hand(self._world.arm.yaw if yaw is None else yaw, panda.finger_opening(self._width()))

    def _yaw(self) -> float | None:
        """The hand's yaw over the goal and where it lets go, chosen at start (None: not yet)."""
        return self._release_yaw

    def _wanted_yaw(self) -> float:
        """The hand's yaw the skill lets go at, up to a half turn (:func:`rbt_cli.tabletop.reach.wrist_yaw`
        chooses between the two): as it holds the object."""
        return self._world.arm.yaw

    def _width(self) -> float:
        """The width across the fingers: what the pick closed on, while it is held."""
        world = self._world
        held = world.grasp_width if world.holding == self._obj else None
        return held if held is not None else _grasp(world, self._obj)[1]

    def _advance(self) -> SkillStatus:
        world = self._world
        phase = self._phase
        if phase in (_Phase.RISE, _Phase.OVER, _Phase.LOWER, _Phase.TOUCH) and world.holding != self._obj:
            return self._lost_grip()
        width = self._width()
        move = _Move.MOVING
        if phase is _Phase.RISE:
            move = self._rise()
            if move is _Move.ARRIVED:
                self._enter(_Phase.OVER)
                yaw = self._yaw()
                self._posture = self._clear_posture(
                    self._grasp_goal(0.0), world.arm.yaw if yaw is None else yaw, self._obj
                )
        elif phase is _Phase.OVER:
            x, y, _ = self._grasp_goal(0.0)
            z = max(self._travel_z(), self._grasp_goal(LOWER_HEIGHT)[2])
            move = self._move((x, y, z), self._yaw(), panda.TRAVEL_SPEED)
            if move is _Move.ARRIVED:
                self._enter(_Phase.LOWER)
        elif phase is _Phase.LOWER:
            move = self._move(self._grasp_goal(LOWER_HEIGHT), self._yaw(), panda.TRAVEL_SPEED)
            if move is _Move.ARRIVED:
                self._enter(_Phase.TOUCH)
        elif phase is _Phase.TOUCH:
            # Let go once the hand has come to rest with the object at its rest height (or on something
            # near it): it is settled on the very next tick. Where the hand must stop above walls or
            # other objects, it lets go there. After CONVERGE_S at the goal it lets go anyway.
            s = world.state(self._obj)
            move = self._move(self._grasp_goal(0.0), self._yaw(), panda.TOUCH_SPEED)
            near = move is _Move.ARRIVED or (
                world.touches_any(self._obj) and world.arm.error_to_goal() <= TOUCH_NEAR
            )
            waited = self._at_goal_since is not None and world.time - self._at_goal_since >= CONVERGE_S
            if (near and s.at_rest) or (waited and move is not _Move.UNREACHABLE):
                world.release(width)
                self._enter(_Phase.SETTLE)
                return RUNNING
        elif phase is _Phase.SETTLE:
            if world.conditions()[self._done]:
                self._enter(_Phase.RETREAT)
                return RUNNING
            s = world.state(self._obj)
            self._settled_ticks = self._settled_ticks + 1 if s.at_rest and not s.touches_robot else 0
            if self._settled_ticks >= SETTLE_TICKS:
                return self._fail(self._missed(s.position), FailureReason.MISPLACED)
        elif phase is _Phase.RETREAT:
            move = self._rise()
            if move is _Move.ARRIVED:
                return self._succeed()
        if move is _Move.UNREACHABLE:
            return self._fail(self._stuck(), FailureReason.UNREACHABLE)
        return RUNNING


class PlaceSkill(_PutSkill):
    """``place {a}``: put the held object down on its target."""

    verb = "place"

    def _choose(self) -> SkillStatus | None:
        o = self._world.object(self._obj)
        if o.target is None:
            return _failed(f"{self._obj} has no target", FailureReason.OTHER)
        self._done = vocabulary.placed(self._obj)
        return None

    def _rest(self) -> Vec3:
        target = self._world.object(self._obj).target
        assert target is not None
        return target

    def _missed(self, position: Vec3) -> str:
        tx, ty, _ = self._rest()
        x, y, _ = position
        return f"{self._obj} settled {math.hypot(x - tx, y - ty) * 100:.1f} cm from its target"


class PlaceOnSkill(_PutSkill):
    """``place {a} on {b}``: put the held object on top of object ``b``, centre over centre."""

    verb = "place_on"
    needs = ("a", "b")

    def _choose(self) -> SkillStatus | None:
        b = self._params["b"]
        world = self._world
        if b == self._obj or b not in world.config.names:
            return _failed(f"cannot place {self._obj} on {b}", FailureReason.OTHER)
        s = world.state(b)
        if not s.present or s.held:
            return _failed(f"{b} is not on the table to place {self._obj} on", FailureReason.ABSENT)
        self._done = vocabulary.on(self._obj, b)
        return None

    def _rest(self) -> Vec3:
        world, b = self._world, self._params["b"]
        s = world.state(b)
        half = geometry.vertical_half(world.object(self._obj), world.state(self._obj).orientation)
        return (s.position[0], s.position[1], world.top(b) + half)

    def _advance(self) -> SkillStatus:
        b = self._params["b"]
        if not self._world.state(b).present:
            return self._fail(f"{b} is not in the scene", FailureReason.ABSENT)
        return super()._advance()

    def _missed(self, position: Vec3) -> str:
        return f"{self._obj} settled at {geometry.fmt(position)}, not on {self._params['b']}"


class PlaceInSkill(_PutSkill):
    """``place {a} in {c}``: put the held object on a free spot of container or region ``c`` (chosen at
    start, within reach)."""

    verb = "place_in"
    needs = ("a", "c")

    def __init__(self, world: PandaWorld, obj: str, params: Mapping[str, str] | None = None) -> None:
        super().__init__(world, obj, params)
        self._spot: Vec3 = (0.0, 0.0, 0.0)
        self._release: Vec3 = (0.0, 0.0, 0.0)  # a drop's: where the object is let go
        self._spot_yaw = 0.0  # the hand's yaw there, chosen with the spot (up to a half turn)

    def _choose(self) -> SkillStatus | None:
        c = self._params["c"]
        world = self._world
        if c not in world.config.places:
            return _failed(f"{c} is neither a container nor a region", FailureReason.OTHER)
        found = free_spot(world, self._obj, c, held=True, hand=self.verb != "drop")  # drop: above the rim
        if found is None:
            return _failed(f"no free spot for {self._obj} in {c}", FailureReason.FULL)
        spot, self._spot_yaw = found.centre, found.yaw
        # The centre rests at the spot; the surface there decides the height (the floor of a bin).
        o, s = world.object(self._obj), world.state(self._obj)
        half = geometry.vertical_half(o, s.orientation)
        self._spot = (spot[0], spot[1], world.surface_below(spot, exclude=self._obj) + half)
        self._done = vocabulary.in_(self._obj, c)
        return None

    def _rest(self) -> Vec3:
        return self._spot

    def _wanted_yaw(self) -> float:
        return self._spot_yaw

    def _missed(self, position: Vec3) -> str:
        return f"{self._obj} settled at {geometry.fmt(position)}, outside {self._params['c']}"


class DropSkill(PlaceInSkill):
    """``drop {a} into {c}``: let the held object fall onto a free spot of container ``c``'s floor
    (chosen at start, within reach), let go above it at :func:`rbt_cli.tabletop.places.drop_point`:
    for bins too deep for the hand to lower the object into. Done when ``{a} in {c}`` holds."""

    verb = "drop"

    def _choose(self) -> SkillStatus | None:
        c = self._params["c"]
        world = self._world
        container = world.config.container(c)
        if container is None:
            return _failed(f"{c} is not a container", FailureReason.OTHER)
        problem = super()._choose()
        if problem is None:
            self._release = places.drop_point(world.config, world.object(self._obj), container, self._spot)
        return problem

    def _rest(self) -> Vec3:
        """Where the held object's centre is let go (it comes to rest on the floor below)."""
        return self._release


def free_spot(
    world: PandaWorld,
    name: str,
    place: str,
    *,
    held: bool = False,
    hand: bool = True,
    room: float | None = None,
    also: Callable[[tuple[float, float]], bool] | None = None,
) -> places.Placement | None:
    """Where ``name`` goes in container or region ``place`` now, and the hand's yaw there
    (:func:`rbt_cli.tabletop.places.spot`): clear of every other object on the table that reaches into
    it, within reach, with room for the hand (``hand``; ``held``: as it holds the object now, else as a
    pick would), ``room`` from the edges and passing ``also``, if given; None when full."""
    occupied = occupants(world, name, place)
    o, grip, prefer = world.object(name), None, world.arm.yaw
    if held and world.holding == name and world.grasp_width is not None:
        grip = places.Grip(world.grasp_width, geometry.yaw_of(world.state(name).orientation) - prefer)
    return places.spot(world.config, o, place, occupied, grip, prefer=prefer, room=room, hand=hand, also=also)


def occupants(world: PandaWorld, name: str, place: str) -> list[places.Obstacle]:
    """Every object on the table but ``name`` that reaches into container or region ``place``."""
    states = world.states()
    bodies = [
        (world.object(n), s.position, s.orientation)
        for n, s in states.items()
        if n != name and s.present and not s.held
    ]
    return places.occupants(world.config, place, bodies)


def hand_floor(world: PandaWorld, xy: tuple[float, float], hand: places.Hand, held: str) -> float:
    """The lowest the grasp point may go at ``xy`` (:func:`rbt_cli.tabletop.places.hand_floor`): the palm
    above the container walls and objects under it, the fingertips above those under the fingers."""
    obstacles = places.wall_obstacles(world.config)
    for n in world.config.names:
        s = world.state(n)
        if n != held and s.present and not s.held:
            f = geometry.footprint(world.object(n), s.position, geometry.yaw_of(s.orientation))
            obstacles.append(places.Obstacle(f, world.top(n)))
    return places.hand_floor(xy, hand, obstacles)


class PushSkill(_ArmSkill):
    """``push {a} into {r}``: slide the object along the table onto a free spot of region ``r``."""

    verb = "push"
    needs = ("a", "r")

    def __init__(self, world: PandaWorld, obj: str, params: Mapping[str, str] | None = None) -> None:
        super().__init__(world, obj, params)
        self._spot = (0.0, 0.0)
        self._dir = (1.0, 0.0)  # the push direction of this stroke
        self._yaw = 0.0
        self._reaims = 0
        self._after_back = _Phase.RETREAT
        self._region = self._params.get("r", "")

    def _begin(self) -> None:
        world, r = self._world, self._region
        if r not in world.config.regions:
            self._end(_failed(f"{r} is not a region", FailureReason.OTHER))
            return
        if world.holding is not None:
            self._end(_failed(f"cannot push {self._obj} while holding {world.holding}", FailureReason.OTHER))
            return
        if world.conditions()[vocabulary.in_(self._obj, r)]:
            self._end(SUCCEEDED)
            return

        # Aim a little deeper into the region than a place would, where there is room: a pushed object
        # may slide on a little once the hand stops.
        spot = self._choose_spot()
        if spot is None:
            self._end(_failed(f"no free spot for {self._obj} in {r}", FailureReason.FULL))
            return
        self._spot = (spot[0], spot[1])
        problem = self._aim()
        if problem is not None:
            self._end(problem)
            return
        world.close_on(None)
        # the fingers close once the hand has risen (ABOVE): what the last place let go of may still be
        # between them
        self._enter(_Phase.RISE)

    def _choose_spot(self) -> tuple[float, float] | None:
        """The spot of the region to push toward: a little deeper in than a place would go, where there
        is room (a pushed object may slide on once the hand stops), one the hand can push toward from
        behind the object within reach, where there is one, and one whose straight push meets nothing
        else standing (:func:`rbt_cli.tabletop.places.in_the_way`), where there is one, else the
        nearest anyway (validate refuses a push with none; what stands may have moved since)."""
        world, r = self._world, self._region

        def behind(q: tuple[float, float]) -> bool:
            return reachable(self._start_point(self._toward(q)), world.config.robot_base)

        # the closed fingers push from behind: no pads open around the object where it stops
        occupied = occupants(world, self._obj, r)
        s = world.state(self._obj)
        yaw = geometry.yaw_of(s.orientation)
        o, at = world.object(self._obj), s.position
        states = world.states().items()
        bodies = [
            (world.object(n), t.position, t.orientation)
            for n, t in states
            if n != self._obj and t.present and not t.held
        ]
        around = places.standing(world.config, bodies)
        found = places.push_spot(world.config, o, r, occupied, at, yaw, behind, around=around)
        if found is None and around:
            found = places.push_spot(world.config, o, r, occupied, at, yaw, behind)
        return None if found is None else (found.centre[0], found.centre[1])

    def _aim(self) -> SkillStatus | None:
        """Set the stroke's direction, from the object to the goal; a failure when the hand could not
        come down behind the object."""
        self._dir = self._toward(self._spot)
        # The closed fingers side by side across the push: the gripper's x axis along it (either way).
        start, base = self._start_point(), self._world.config.robot_base
        self._yaw = choose_yaw(start, base, [geometry.half_turn(math.atan2(self._dir[1], self._dir[0]))])
        return self._unreachable(start, f"the place to push {self._obj} from", self._yaw)

    def _hover_z(self) -> float:
        """The travel height, or just clear of everything when coming round the object again."""
        return self._travel_z() if self._reaims == 0 else self._travel_z(HOVER_CLEARANCE)

    def _toward(self, q: tuple[float, float]) -> tuple[float, float]:
        """The unit direction from the object to ``q`` (this stroke's, when it is there already)."""
        x, y, _ = self._world.state(self._obj).position
        dx, dy = q[0] - x, q[1] - y
        d = math.hypot(dx, dy)
        return (dx / d, dy / d) if d > 1e-9 else self._dir

    def _reach(self, direction: tuple[float, float] | None = None) -> float:
        """How far the object reaches from its centre toward the hand (against the push)."""
        o, s = self._world.object(self._obj), self._world.state(self._obj)
        return places.support(o, geometry.yaw_of(s.orientation), direction or self._dir)

    def _start_point(self, direction: tuple[float, float] | None = None) -> Vec3:
        """Where the hand comes down behind the object to push it along ``direction`` (this stroke's)."""
        ux, uy = direction or self._dir
        x, y, _ = self._world.state(self._obj).position
        back = self._reach((ux, uy)) + places.FINGER_HALF + places.PUSH_GAP
        z = self._world.config.table_height + places.PUSH_HEIGHT
        return (x - ux * back, y - uy * back, z)

    def _advance(self) -> SkillStatus:
        world = self._world
        phase = self._phase
        move = _Move.MOVING
        if phase is _Phase.RISE:
            move = self._rise(self._hover_z())
            if move is _Move.ARRIVED:
                problem = self._aim()
                if problem is not None and self._reaims:  # the object has moved: another spot may do
                    self._spot = self._choose_spot() or self._spot
                    problem = self._aim()
                if problem is not None:
                    return self._fail(problem.reason, FailureReason.UNREACHABLE)
                world.arm.close_fingers()
                self._enter(_Phase.ABOVE)
        elif phase is _Phase.ABOVE:
            sx, sy, _ = self._start_point()
            move = self._move((sx, sy, self._hover_z()), self._yaw, panda.TRAVEL_SPEED)
            if move is _Move.ARRIVED:
                self._enter(_Phase.DESCEND)
        elif phase is _Phase.DESCEND:
            move = self._move(self._start_point(), self._yaw, panda.APPROACH_SPEED)
            if move is _Move.ARRIVED:
                self._enter(_Phase.PUSH)
        elif phase is _Phase.PUSH:
            return self._push()
        elif phase is _Phase.BACK:
            if self._goal is None:
                x, y, z = world.arm.waypoint
                self._goal = (x - self._dir[0] * BACK_OFF, y - self._dir[1] * BACK_OFF, z)
            move = self._move(self._goal, None, panda.APPROACH_SPEED)
            if move is _Move.ARRIVED:
                self._enter(self._after_back)
        elif phase is _Phase.RETREAT:
            move = self._rise()
            if move is _Move.ARRIVED:
                self._enter(_Phase.SETTLE)
        elif phase is _Phase.SETTLE:
            if world.conditions()[vocabulary.in_(self._obj, self._region)]:
                return self._succeed()
            s = world.state(self._obj)
            if s.at_rest and not s.touches_robot and self._reaims < MAX_REAIMS:
                # it slid or turned on past the edge once the hand let go: push it in again
                self._reaims += 1
                self._spot = self._choose_spot() or self._spot
                self._enter(_Phase.RISE)
            elif s.at_rest and not s.touches_robot:
                x, y, _ = s.position
                d = math.dist((x, y), self._spot)
                return self._fail(
                    f"{self._obj} stopped at {geometry.fmt(s.position)}, {d * 100:.1f} cm from its spot, "
                    f"outside {self._region}",
                    FailureReason.MISPLACED,
                )
        if move is _Move.UNREACHABLE:
            return self._fail(self._stuck(), FailureReason.UNREACHABLE)
        return RUNNING

    def _pushed(self) -> SkillStatus:
        """The object is where it should be: back off, rise, and wait for it to rest."""
        self._after_back = _Phase.RETREAT
        self._enter(_Phase.BACK)
        return RUNNING

    def _push(self) -> SkillStatus:
        world = self._world
        x, y, _ = world.state(self._obj).position
        dx, dy = self._spot[0] - x, self._spot[1] - y
        remaining = math.hypot(dx, dy)
        # Its whole footprint inside the region is as good as on the spot once the push would have to
        # start over, or in its last centimetres.
        o, yaw = world.object(self._obj), geometry.yaw_of(world.state(self._obj).orientation)
        inside = geometry.within(geometry.footprint(o, (x, y), yaw), world.config.regions[self._region])
        if remaining <= PUSH_DONE or (inside and remaining <= PUSH_NEAR):
            return self._pushed()
        ux, uy = self._dir
        gx, gy, _ = world.arm.grasp_position()
        # Where the object is relative to the hand, along and across this stroke's direction.
        vx, vy = x - gx, y - gy
        ahead = vx * ux + vy * uy
        lateral = -vx * uy + vy * ux
        turned = abs(math.atan2(ux * dy - uy * dx, ux * dx + uy * dy)) if remaining > PUSH_NEAR else 0.0
        if ahead < 0 or abs(lateral) > REAIM_LATERAL or turned > REAIM_ANGLE:
            if inside:
                return self._pushed()
            if self._reaims >= MAX_REAIMS:
                return self._fail(
                    f"could not push {self._obj} into {self._region}: it kept turning off the line "
                    f"({remaining * 100:.1f} cm to go)",
                    FailureReason.MISPLACED,
                )
            self._reaims += 1
            self._after_back = _Phase.RISE
            self._enter(_Phase.BACK)
            self._goal = None
            # After backing off and rising, come down behind the object again, on a fresh line.
            return RUNNING
        # Stay right behind the object on the line from it through the spot (re-aimed every tick), a
        # little ahead of where it touches: the object is pushed along the line, and a drift sideways
        # is taken up at once. The last centimetres head for where the hand is with the object there.
        wx, wy = (dx / remaining, dy / remaining) if remaining > 2 * PUSH_DONE else (ux, uy)
        back = self._reach() + places.FINGER_HALF
        lead = min(PUSH_LEAD, remaining)
        z = world.config.table_height + places.PUSH_HEIGHT
        goal = (x + wx * (lead - back), y + wy * (lead - back), z)
        move = self._move(goal, self._yaw, PUSH_SPEED)
        if move is _Move.UNREACHABLE:
            return self._fail(self._stuck(), FailureReason.UNREACHABLE)
        if move is _Move.ARRIVED:
            # The hand got there and the object did not follow all the way: push again from behind.
            if inside:
                return self._pushed()
            self._after_back = _Phase.RISE
            self._reaims += 1
            if self._reaims > MAX_REAIMS:
                return self._fail(
                    f"could not push {self._obj} into {self._region} ({remaining * 100:.1f} cm to go)",
                    FailureReason.MISPLACED,
                )
            self._enter(_Phase.BACK)
        return RUNNING


class RetreatSkill(_ArmSkill):
    """``retreat``: rise straight up clear of everything, then return to ``gripper_start``; succeeds
    there. Holds or releases nothing.

    Also used before a final snapshot, since the tree cancels ``place`` (and its own retreat) on the very
    tick the goal holds, leaving the open hand around the object.
    """

    verb = "retreat"
    needs = ()

    def _begin(self) -> None:
        self._enter(_Phase.RETREAT)

    def _advance(self) -> SkillStatus:
        world = self._world
        phase = self._phase
        if phase is _Phase.RETREAT:
            move = self._rise()
            if move is _Move.ARRIVED:
                self._enter(_Phase.OVER)
        elif phase is _Phase.OVER:
            sx, sy, sz = world.config.gripper_start
            move = self._move((sx, sy, max(sz, self._travel_z())), None, panda.TRAVEL_SPEED)
            if move is _Move.ARRIVED:
                self._enter(_Phase.HOME)
        else:
            move = self._move(world.config.gripper_start, None, panda.TRAVEL_SPEED)
            if move is _Move.ARRIVED:
                return self._succeed()
        if move is _Move.UNREACHABLE:
            return self._fail(self._stuck(), FailureReason.UNREACHABLE)
        return RUNNING


#: The skills a world serves, by verb (``retreat`` too, with no parameters).
SKILLS: dict[str, type[_ArmSkill]] = {
    "pick": PickSkill,
    "place": PlaceSkill,
    "place_on": PlaceOnSkill,
    "place_in": PlaceInSkill,
    "drop": DropSkill,
    "push": PushSkill,
}


def solids(world: PandaWorld, exclude: str) -> list[clearance.Solid]:
    """What stands on the table for the arm to keep clear of: every present object but ``exclude`` and
    the held one, and the containers' walls."""
    table = world.config.table_height
    out = [clearance.Solid(w.footprint, table, w.top) for w in places.wall_obstacles(world.config)]
    for n in world.config.names:
        s = world.state(n)
        if n == exclude or not s.present or s.held:
            continue
        o = world.object(n)
        f = geometry.footprint(o, s.position, geometry.yaw_of(s.orientation))
        out.append(clearance.Solid(f, s.position[2] - geometry.vertical_half(o, s.orientation), world.top(n)))
    return out
