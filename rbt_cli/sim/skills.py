"""The ``pick`` and ``place`` skills of the simulated Panda, shaped like ROS 2 action goals.

A skill object serves one goal: :meth:`~_ArmSkill.start` once, :meth:`~_ArmSkill.poll` once per tick
(it never blocks; the arm moves in :meth:`PandaWorld.step`), :meth:`~_ArmSkill.cancel` when preempted.
Phases (rise, approach, descend, grasp, lift, ...) live inside the skill, so the tree above stays
memoryless. Every motion starts by rising straight up to a safe travel height from wherever the gripper
is, so no move sweeps a box across the table.

``poll`` returns:

- ``RUNNING`` while the arm moves or waits (a place waits for the released box to settle);
- ``SUCCEEDED`` for ``pick`` on the tick the world senses the box as picked (exactly the ``picked``
  predicate of :meth:`PandaWorld.sense`, so the condition ``box picked`` and the skill agree), and for
  ``place`` once the box rests on its target, released, and the gripper has retreated upwards;
- ``FAILED`` with a reason: ``"unreachable"`` (the goal is outside the conservative workspace, or the
  grasp point is still more than 2 cm from it after the waypoint has waited there
  :data:`CONVERGE_S`), ``"grasp missed"`` (the fingers closed without both touching the box),
  ``"grasp slipped"`` (a held box lost finger contact), ``"box taken from the gripper"`` (a person
  moved it), ``"not holding <box>"`` (place without the box), ``"box settled N cm from its target"``,
  ``"timeout after T s"`` (``skill_timeout_s`` of sim time), ``"cancelled"``, ``"halted"`` or
  ``"superseded by another skill"``. A failing skill holds the arm where it is.
"""

from __future__ import annotations

import enum
import math
from typing import TYPE_CHECKING

from rbt_cli.events import FailureReason
from rbt_cli.sim import panda
from rbt_cli.sim.layout import reachable
from rbt_cli.worlds.base import RUNNING, SUCCEEDED, SkillInfo, SkillState, SkillStatus, Vec3

if TYPE_CHECKING:
    from rbt_cli.sim.world import PandaWorld

SAFE_HEIGHT = 0.18  # m of the grasp point above the highest resting surface while travelling
LIFT_HEIGHT = 0.06  # m a picked box is lifted; picked needs PICK_CLEARANCE (3 cm) of it
LOWER_HEIGHT = 0.03  # m above the resting height where place slows down for the touch-down
ARRIVE_TOLERANCE = 0.005  # m: the grasp point is at the goal
UNREACHABLE_TOLERANCE = 0.02  # m: still this far after converging means the goal cannot be reached
CONVERGE_S = 1.0  # s the waypoint may wait at a goal for the arm to catch up
CLOSE_S = 1.0  # s for the fingers to close on the box
RETRACK_DISTANCE = 0.02  # m a box may move during the descent before the pick starts over
SETTLE_TICKS = 2  # consecutive ticks at rest before a released box counts as settled


class _Phase(enum.Enum):
    RISE = "rise"
    ABOVE = "above"
    DESCEND = "descend"
    CLOSE = "close"
    LIFT = "lift"
    OVER = "over"
    LOWER = "lower"
    TOUCH = "touch"
    RELEASE = "release"
    SETTLE = "settle"
    RETREAT = "retreat"


class _Move(enum.Enum):
    MOVING = "moving"
    ARRIVED = "arrived"
    UNREACHABLE = "unreachable"


def _failed(reason: str, code: FailureReason) -> SkillStatus:
    return SkillStatus(SkillState.FAILED, reason, code)


class _ArmSkill:
    """What pick and place share: the lifecycle, timeouts, arm ownership and guarded moves."""

    verb = ""

    def __init__(self, world: PandaWorld, obj: str) -> None:
        self._world = world
        self._obj = obj
        self._status: SkillStatus | None = None
        self._started_at: float | None = None
        self._phase = _Phase.RISE
        self._phase_since = 0.0
        self._at_goal_since: float | None = None
        self._goal: Vec3 | None = None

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

    def info(self) -> SkillInfo:
        """What the observation reports of the skill commanding the arm."""
        return SkillInfo(self.verb, (("a", self._obj),) if self._obj else (), self._phase.value)

    # -- Skill protocol ----------------------------------------------------------------------------

    def start(self) -> None:
        """Send the goal: take over the arm. Calling it again is a no-op (one goal per object)."""
        if self._started_at is not None:
            return
        world = self._world
        self._started_at = world.time
        world.claim(self)
        # Continue from where the gripper actually is, not from a previous skill's waypoint.
        world.arm.rebase()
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
        if elapsed > world.settings.skill_timeout_s:
            return self._fail(f"timeout after {elapsed:.1f} s", FailureReason.TIMEOUT)
        return self._advance()

    def cancel(self) -> None:
        """Stop: hold the arm where it is. A held box stays held (the fingers stay closed)."""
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

    def _fail(self, reason: str, code: FailureReason) -> SkillStatus:
        self._world.arm.hold()
        self._status = _failed(reason, code)
        self._world.disown(self)
        return self._status

    def _succeed(self) -> SkillStatus:
        self._status = SUCCEEDED
        self._world.disown(self)
        return SUCCEEDED

    def _safe_z(self) -> float:
        w = self._world
        return max(w.scene.table_area.top, w.scene.storage_area.top) + SAFE_HEIGHT

    def _rise(self) -> _Move:
        """Straight up from where the grasp point was when the phase began, to the travel height."""
        if self._goal is None:
            x, y, z = self._world.arm.waypoint
            self._goal = (x, y, max(z, self._safe_z()))
        return self._move(self._goal, None, panda.TRAVEL_SPEED)

    def _move(self, goal: Vec3, yaw: float | None, speed: float) -> _Move:
        """Command a move toward ``goal`` and report whether the grasp point has got there."""
        world, arm = self._world, self._world.arm
        arm.move_to(goal, yaw, speed)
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

    def _lost_grip(self) -> SkillStatus:
        if self._world.slipped(self._obj):
            return self._fail("grasp slipped", FailureReason.SLIPPED)
        return self._fail("box taken from the gripper", FailureReason.TAKEN)


class PickSkill(_ArmSkill):
    """``pick OBJ``: rise, move above the box, open, descend, close (the grasp attaches), lift.

    Succeeds on the tick ``picked[OBJ]`` holds. If another box is held at start, it is released first
    (it drops where it is). If OBJ is already held, only the lift remains.
    """

    verb = "pick"

    def __init__(self, world: PandaWorld, obj: str) -> None:
        super().__init__(world, obj)
        self._lift_from = 0.0  # grasp point height when the fingers closed
        self._descend_xy = (0.0, 0.0)  # where the box was when the descent began

    def _begin(self) -> None:
        world = self._world
        holding = world.holding
        if holding is not None and holding != self._obj:
            world.release()
        if world.holding == self._obj:
            self._enter(_Phase.LIFT)
            self._lift_from = world.arm.waypoint[2]
        else:
            world.arm.open_fingers()
            self._enter(_Phase.RISE)

    def _advance(self) -> SkillStatus:
        world, arm = self._world, self._world.arm
        if world.is_picked(self._obj):
            return self._succeed()
        (x, y, z), yaw = world.box_pose(self._obj)
        phase = self._phase
        if phase is _Phase.RISE:
            move = self._rise()
            if move is _Move.ARRIVED:
                self._enter(_Phase.ABOVE)
        elif phase is _Phase.ABOVE:
            if not reachable((x, y, z), world.config.robot_base):
                return self._fail("unreachable", FailureReason.UNREACHABLE)
            move = self._move((x, y, self._safe_z()), panda.grasp_yaw(yaw), panda.TRAVEL_SPEED)
            if move is _Move.ARRIVED:
                self._enter(_Phase.DESCEND)
                self._descend_xy = (x, y)
        elif phase is _Phase.DESCEND:
            if math.dist(self._descend_xy, (x, y)) > RETRACK_DISTANCE:
                # A person moved the box while we came down: go up and start over.
                self._enter(_Phase.RISE)
                return RUNNING
            move = self._move((x, y, z), panda.grasp_yaw(yaw), panda.APPROACH_SPEED)
            if move is _Move.ARRIVED:
                arm.close_fingers()
                self._enter(_Phase.CLOSE)
        elif phase is _Phase.CLOSE:
            if world.holding == self._obj:
                self._lift_from = arm.waypoint[2]
                self._enter(_Phase.LIFT)
            elif world.time - self._phase_since > CLOSE_S or max(arm.finger_positions()) < 0.004:
                arm.open_fingers()
                return self._fail("grasp missed", FailureReason.MISSED)
            return RUNNING
        else:  # LIFT
            if world.holding != self._obj:
                return self._lost_grip()
            x0, y0, _ = arm.waypoint
            move = self._move((x0, y0, self._lift_from + LIFT_HEIGHT), None, panda.APPROACH_SPEED)
            if move is _Move.ARRIVED:
                # Lifted the full height and still not clear: the box must be caught on something.
                return self._fail("grasp slipped", FailureReason.SLIPPED)
        if move is _Move.UNREACHABLE:
            return self._fail("unreachable", FailureReason.UNREACHABLE)
        return RUNNING


class PlaceSkill(_ArmSkill):
    """``place OBJ``: rise, move over the target, lower until the box rests, release, wait, retreat.

    Stays RUNNING from the release until the box has settled (so a memoryless tree keeps ticking it
    rather than restarting ``pick``); succeeds after the retreat, with the box placed.
    """

    verb = "place"

    def __init__(self, world: PandaWorld, obj: str) -> None:
        super().__init__(world, obj)
        self._settled_ticks = 0

    def _begin(self) -> None:
        world = self._world
        if world.holding != self._obj:
            self._status = _failed(f"not holding {self._obj}", FailureReason.NOT_HOLDING)
            world.disown(self)
        elif not reachable(world.target(self._obj), world.config.robot_base):
            self._status = _failed("unreachable", FailureReason.UNREACHABLE)
            world.disown(self)
        else:
            self._enter(_Phase.RISE)

    def _grasp_goal(self, height_above_rest: float) -> Vec3:
        """Where the grasp point goes so the held box's centre is ``height_above_rest`` over its target."""
        tx, ty, tz = self._world.target(self._obj)
        ox, oy, oz = self._world.grasp_offset() or (0.0, 0.0, 0.0)
        return (tx - ox, ty - oy, tz - oz + height_above_rest)

    def _advance(self) -> SkillStatus:
        world = self._world
        phase = self._phase
        if phase in (_Phase.RISE, _Phase.OVER, _Phase.LOWER, _Phase.TOUCH) and world.holding != self._obj:
            return self._lost_grip()
        move = _Move.MOVING
        if phase is _Phase.RISE:
            move = self._rise()
            if move is _Move.ARRIVED:
                self._enter(_Phase.OVER)
        elif phase is _Phase.OVER:
            x, y, _ = self._grasp_goal(0.0)
            move = self._move((x, y, self._safe_z()), None, panda.TRAVEL_SPEED)
            if move is _Move.ARRIVED:
                self._enter(_Phase.LOWER)
        elif phase is _Phase.LOWER:
            move = self._move(self._grasp_goal(LOWER_HEIGHT), None, panda.TRAVEL_SPEED)
            if move is _Move.ARRIVED:
                self._enter(_Phase.TOUCH)
        elif phase is _Phase.TOUCH:
            move = self._move(self._grasp_goal(0.0), None, panda.TOUCH_SPEED)
            if move is _Move.ARRIVED:
                world.release()
                self._enter(_Phase.SETTLE)
        elif phase is _Phase.SETTLE:
            if world.is_placed(self._obj):
                self._enter(_Phase.RETREAT)
                return RUNNING
            (x, y, _), speed, touching = world.box_state(self._obj)
            self._settled_ticks = self._settled_ticks + 1 if speed < 0.01 and not touching else 0
            if self._settled_ticks >= SETTLE_TICKS:
                tx, ty, _ = world.target(self._obj)
                return self._fail(
                    f"box settled {math.hypot(x - tx, y - ty) * 100:.1f} cm from its target",
                    FailureReason.MISPLACED,
                )
        elif phase is _Phase.RETREAT:
            move = self._rise()
            if move is _Move.ARRIVED:
                return self._succeed()
        if move is _Move.UNREACHABLE:
            return self._fail("unreachable", FailureReason.UNREACHABLE)
        return RUNNING


class RetreatSkill(_ArmSkill):
    """``retreat``: rise straight up to the travel height; succeeds there. Holds or releases nothing.

    Not a task action: it clears the view before a final snapshot, since the tree cancels ``place``
    (and its own retreat) on the very tick ``placed`` comes true, leaving the open hand around the box.
    """

    verb = "retreat"

    def _begin(self) -> None:
        self._enter(_Phase.RETREAT)

    def _advance(self) -> SkillStatus:
        move = self._rise()
        if move is _Move.ARRIVED:
            return self._succeed()
        if move is _Move.UNREACHABLE:
            return self._fail("unreachable", FailureReason.UNREACHABLE)
        return RUNNING
