"""The Panda's reach, without a physics engine: the one reach model that the kinds' checks, random
layouts, free spots and the skills all ask, for a top-down grasp at a point and (optionally) a yaw.

It reads a map (:data:`MAP_FILE`, shipped in the package) computed from the arm's kinematics
(:mod:`rbt_cli.tabletop.kinematics`) by ``python -m rbt_cli.tabletop.reachmap``: for a grasp at radius
``r`` from the base's axis, height ``z`` above the base and yaw ``psi`` relative to the direction from
the base, whether the arm holds the hand there pointing down with every joint within its limits and
the hand clear of the robot and the table, and else why not. The arm's first joint turns the whole
arm round the base, so a point's angle round the base only adds to it (and must stay within that
joint's limits). A point is within reach when the map holds at every corner of its cell (so the model
errs inside its boundary by up to one cell); close to the base, where the arm folds, it must also
hold all the way up to :data:`APPROACH` above the point, which the hand comes straight down from.

Coordinates are world coordinates in metres. The robot stands at ``base`` on the table top; ``+x``
points away from the robot, over the table. Yaws are radians about ``+z``, the gripper's as
:func:`rbt_cli.tabletop.kinematics.down` has them (the fingers close across it).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from rbt_cli.tabletop import geometry, kinematics, unchecked

#: The map, written by ``python -m rbt_cli.tabletop.reachmap``.
MAP_FILE = Path(__file__).with_name("reachmap.npz")
#: The grasp's yaw relative to the direction from the base runs over a full turn from this (radians):
#: centred on the yaw at which joint 7 is mid-range (0.785 rad relative), so that the turn the wrist
#: cannot make (past its limits, about 0.6 rad of the circle) lies at the ends.
PSI_LOW = math.pi / 4 - math.pi
#: The map's cells: radius from the base's axis and height above the base (m), relative yaw (radians).
GRID_R = np.round(np.arange(91) * 0.01, 6)
GRID_Z = np.round(np.arange(71) * 0.01, 6)
GRID_PSI = PSI_LOW + np.radians(np.arange(0, 360, 15, dtype=float))
#: A joint this close (rad) to its limit is at it: the simulator's skills say so too.
JOINT_MARGIN = 0.02
#: A cell holds when the inverse kinematics gets the grasp point this close (m) to it (at full stretch
#: the hand falls short pointing straight down; the skills take a grasp point within 2 cm of its goal
#: as there, and open the fingers 1 cm wider than the object a side), and the hand this close (rad) to
#: pointing down at the yaw.
POSITION_TOLERANCE = 0.015
ORIENTATION_TOLERANCE = 0.02
#: How far (rad) from its limits joint 7 should stay: a yaw closer is turned a half turn if that helps
#: (the simulator's inverse kinematics lands within a few tenths of a radian of the map's).
FLANGE_ROOM = 0.5
#: The map's codes beyond the joints' (:func:`at_limit_code`).
TOUCHES_ROBOT, TOUCHES_TABLE, NO_SOLUTION = 20, 21, 22
#: What each arm joint moves, for the messages.
JOINT_NAMES = (
    "the base",
    "the shoulder",
    "the upper arm",
    "the elbow",
    "the forearm",
    "the wrist",
    "the flange",
)

_PSI_STEP = float(GRID_PSI[1] - GRID_PSI[0])
# The relative yaw at which joint 7 sits mid-range (the hand's natural turn): the map's reason for a
# point out of reach at every yaw is this slice's.
_NATURAL_PSI = round((math.pi / 4 - PSI_LOW) / _PSI_STEP)


def relative_yaw(yaw: float, angle: float) -> float:
    """Gripper ``yaw`` relative to ``angle`` round the base, in ``[0, 2 pi)`` from :data:`PSI_LOW`."""
    return (yaw - angle - PSI_LOW) % (2 * math.pi)


def arm_yaw(point: Sequence[float], base: Sequence[float], yaw: float) -> float:
    """``yaw`` (any turn of it) as the arm takes it at ``point``: the turn whose yaw relative to the
    direction from the base lies in the map's range (from :data:`PSI_LOW`), the wrist within its limits
    wherever the map holds. The arm turns round the base without crossing the back (its base joint
    cannot), so the wrist then goes straight from its turn at the start to this one."""
    angle = math.atan2(point[1] - base[1], point[0] - base[0])
    turns = math.floor((yaw - angle - PSI_LOW) / (2 * math.pi))
    return yaw - turns * 2 * math.pi if turns else yaw  # exactly ``yaw`` when it is the turn already


def at_limit_code(joint: int, upper: bool) -> int:
    """The map's code for joint ``joint`` (0-based) at its upper or lower limit."""
    return 1 + 2 * joint + int(upper)


#: Seeds of the inverse kinematics, for a point on ``+x`` (the base joint is turned by the point's angle
#: round the base, the wrist's joint 7 set for the yaw), tried in order: the ready pose, the elbow
#: stretched (far points) and folded (close to the base); then, close to the base only
#: (:data:`SIDEWAYS_WITHIN`), the elbow swung out sideways either way, and folded tight with the base
#: joint turned against the upper arm (the postures a damped-least-squares IK tracking from the ready
#: pose comes to there).
SEEDS = (
    kinematics.READY,
    (0.0, 0.3, 0.0, -1.5, 0.0, 1.9, 0.785),
    (0.0, -1.2, 0.0, -2.9, 0.0, 1.8, 0.785),
    (0.0, -0.3, 0.9, -2.7, -0.9, 2.6, 0.785),
    (0.0, -0.3, -0.9, -2.7, 0.9, 2.6, 0.785),
    (0.5, -1.3, -0.8, -3.0, -0.8, 1.8, 0.785),
    (-0.5, -1.3, 0.8, -3.0, 0.8, 1.8, 0.785),
    (0.9, -1.5, -1.5, -3.0, -1.5, 1.6, 0.785),
    (-0.9, -1.5, 1.5, -3.0, 1.5, 1.6, 0.785),
    (0.4, -0.5, -0.6, -3.05, -0.6, 2.5, 0.785),
    (-0.4, -0.5, 0.6, -3.05, 0.6, 2.5, 0.785),
)
#: Seeds from the fourth on are tried only this close (m) to the base's axis.
SIDEWAYS_WITHIN = 0.45
#: m above a top-down grasp that the hand comes straight down from, at the least (the skills' travel
#: clearance, :data:`rbt_cli.sim.skills.TRAVEL_CLEARANCE`). Close to the base
#: (:data:`SIDEWAYS_WITHIN`) the arm folds, and the posture that holds at a low grasp need not be the
#: one the arm can turn to from the posture above it, coming down: there a point is within reach only
#: where the map holds all the way up this far above it too. Farther out the arm stretches one way
#: only, and comes down into reach from a point above it just out of reach.
APPROACH = 0.10
#: Iterations of the inverse kinematics per seed.
ITERATIONS = 100
#: :func:`search` tries every seed at once for up to this many rows (points times seeds).
BATCH_ROWS = 64


def verdicts(q: np.ndarray, position: np.ndarray, orientation: np.ndarray) -> np.ndarray:
    """The map's code per arm pose ``q`` ``(n, 7)`` with its IK errors: 0 when it holds, else why not
    (:func:`at_limit_code`, :data:`TOUCHES_ROBOT`, :data:`TOUCHES_TABLE`, :data:`NO_SOLUTION`)."""
    lo, hi = np.array(kinematics.LOWER), np.array(kinematics.UPPER)
    code = np.zeros(len(q), dtype=np.uint8)
    gap, low = kinematics.clearances(q)
    code[low <= 0] = TOUCHES_TABLE
    code[gap <= 0] = TOUCHES_ROBOT
    code[(position > POSITION_TOLERANCE) | (orientation > ORIENTATION_TOLERANCE)] = NO_SOLUTION
    for j in range(6, -1, -1):
        code[q[:, j] - lo[j] < JOINT_MARGIN] = at_limit_code(j, upper=False)
        code[hi[j] - q[:, j] < JOINT_MARGIN] = at_limit_code(j, upper=True)
    return code


def search(points: np.ndarray, yaws: np.ndarray, seeds: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The model's arm pose for a top-down grasp at each of ``points`` ``(n, 3)`` (relative to the base)
    and ``yaws`` ``(n,)``: the inverse kinematics from each of :data:`SEEDS` (the first ``seeds`` of them
    when given) turned round the base to the point, the first pose that holds, else the first seed's.
    Returns ``(code, q)``: :func:`verdicts`' code and the pose per point. The reach map is this at its
    cells; the simulator's arm holds this pose at its goals."""
    n = len(points)
    theta = np.arctan2(points[:, 1], points[:, 0])
    radius = np.hypot(points[:, 0], points[:, 1])
    lo, hi = np.array(kinematics.LOWER), np.array(kinematics.UPPER)
    best_code = np.full(n, 255, dtype=np.uint8)
    best_q = np.zeros((n, 7))
    tried = SEEDS[:seeds]
    # a few points: every seed at once (the IK's rows are independent, so the result is the same as
    # seed after seed, which skips the points already held and suits the map's thousands)
    rounds = (
        [range(len(tried))] if n * len(tried) <= BATCH_ROWS else [range(s, s + 1) for s in range(len(tried))]
    )
    for round_ in rounds:
        rows = [
            (s, np.flatnonzero((best_code != 0) & ((radius < SIDEWAYS_WITHIN) | (s < 3)))) for s in round_
        ]
        rows = [(s, idx) for s, idx in rows if len(idx)]
        if not rows:
            continue
        which = np.concatenate([idx for _, idx in rows])
        start = np.concatenate([np.tile(tried[s], (len(idx), 1)) for s, idx in rows])
        # a point round past the base joint's limit: the joint held just inside it, the rest of the arm
        # making up for it (as the map's range for the base joint has it)
        turn = start[:, 0] + theta[which]
        past = np.abs(turn) > hi[0] - 2 * JOINT_MARGIN
        start[:, 0] = np.clip(turn, lo[0] + 2 * JOINT_MARGIN, hi[0] - 2 * JOINT_MARGIN)
        start[:, 6] = np.clip(0.785 - (yaws[which] - theta[which]), lo[6] + 0.1, hi[6] - 0.1)
        q, position, orientation = start.copy(), np.zeros(len(which)), np.zeros(len(which))
        for rows_, pinned in ((~past, ()), (past, (0,))):
            if rows_.any():
                q[rows_], position[rows_], orientation[rows_] = kinematics.solve(
                    points[which][rows_], yaws[which][rows_], start[rows_], ITERATIONS, pinned=pinned
                )
        verdict = verdicts(q, position, orientation)
        for r in range(len(which)):  # in seed order: the first seed's reason unless a later one holds
            i = which[r]
            if best_code[i] == 255 or (verdict[r] == 0 and best_code[i] != 0):
                best_code[i], best_q[i] = verdict[r], q[r]
    return best_code, best_q


@functools.cache
def _map() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The map's ``code``, ``q1lo``, ``q1hi`` and ``q7`` (radians), as
    :func:`rbt_cli.tabletop.reachmap.compute` makes them."""
    with np.load(MAP_FILE) as data:
        code, lo, hi, q7 = (data[k] for k in ("code", "q1lo", "q1hi", "q7"))
        return code, lo.astype(float) / 1000, hi.astype(float) / 1000, q7.astype(float) / 1000


@functools.cache
def _approach() -> np.ndarray:
    """The map's code per cell for coming straight down to it (:data:`APPROACH`): close to the base, the
    code of the lowest cell above it, up to :data:`APPROACH` (the map's top at most), that does not
    hold; else, and wherever the whole way holds, the cell's own."""
    code = _map()[0]
    out = code.copy()
    near = GRID_R < SIDEWAYS_WITHIN
    for k in range(round(APPROACH / float(GRID_Z[1] - GRID_Z[0])), 0, -1):  # the lowest failing wins
        above = np.zeros_like(code)
        above[:, :-k] = code[:, k:]
        fails = near[:, None, None] & (code == 0) & (above != 0)
        out[fails] = above[fails]
    return out


def reachable(
    point: Sequence[float], base: Sequence[float] = (0.0, 0.0, 0.0), yaw: float | None = None
) -> bool:
    """Whether the Panda at ``base`` can grasp top-down at ``point`` with gripper ``yaw`` (any yaw
    when None): :func:`reach_problem` is None. Non-finite coordinates are never reachable."""
    return reach_problem(point, base, yaw) is None


def reach_problem(
    point: Sequence[float], base: Sequence[float] = (0.0, 0.0, 0.0), yaw: float | None = None
) -> str | None:
    """Why a top-down grasp at ``point`` (at gripper ``yaw``, or at any yaw when None) is beyond the
    Panda's reach, naming the limit it breaks (``"0.85 m from the base's axis and 0.03 m above the
    base: a top-down grasp there puts joint 4 (the elbow) at its upper limit (0.00 rad)"``), or None
    when it is within reach."""
    if len(point) != 3 or len(base) != 3 or not all(math.isfinite(v) for v in (*point, *base)):
        return "not a finite point"
    if yaw is not None and not math.isfinite(yaw):
        return "not a finite yaw"
    if not unchecked.CHECKS.reach:  # the agreement benchmark's refusals, tried anyway
        return None
    where = _Where(point, base)
    if where.outside is not None:
        return where.outside
    if where.z < 0:  # inside the table the robot stands on: the table's own check refuses it
        return None
    held = where.held()
    if yaw is None:
        if held.any():
            return None
        reason, at = where.problem(_NATURAL_PSI, _NATURAL_PSI), ""
    else:
        i0, i1 = where.yaw_slices(yaw)
        if held[i0] and held[i1]:
            return None
        reason, at = where.problem(i0, i1), f" at yaw {math.degrees(yaw):.0f} degrees"
    return f"{where.name}: a top-down grasp there{at} {reason}"


def choose_yaw(point: Sequence[float], base: Sequence[float], yaws: Iterable[float]) -> float:
    """The first of ``yaws`` (equivalent grasps, in order of preference) within reach at ``point``, or
    its half turn (a parallel gripper grasps alike at ``yaw`` and ``yaw + pi``) where that is within
    reach and keeps joint 7 (the flange) further from its limits than :data:`FLANGE_ROOM`; the first
    yaw, unchanged, when none is within reach (the caller's :func:`reach_problem` then says why)."""
    candidates = list(yaws)
    for y in candidates:
        turns = [t for t in (y, y + math.pi if y <= 0 else y - math.pi) if reachable(point, base, t)]
        if turns:
            return max(turns, key=lambda t: min(_flange_margin(point, base, t), FLANGE_ROOM))
    return candidates[0]


def wrist_yaw(point: Sequence[float], base: Sequence[float], yaw: float, now: float) -> float:
    """The hand yaw for a top-down grasp at ``point`` equivalent to ``yaw`` under a half turn: the one
    nearer the hand's yaw ``now``, unless the other keeps joint 7 clear of its limits there
    (:func:`choose_yaw`). The one choice among equivalent yaws for a pick's, a place's and a push's."""
    near = now + geometry.half_turn(yaw - now)
    return choose_yaw(point, base, [near])


def _flange_margin(point: Sequence[float], base: Sequence[float], yaw: float) -> float:
    """How far (rad) joint 7 stays from its nearer limit for a grasp at ``point`` and ``yaw``."""
    where = _Where(point, base)
    i0, i1 = where.yaw_slices(yaw)
    q7 = _map()[3][where.cells(i0, i1)]
    return float(min(np.min(q7 - kinematics.LOWER[6]), np.min(kinematics.UPPER[6] - q7)))


class _Where:
    """A point in the map's terms: radius, height, angle round the base, and its cell."""

    def __init__(self, point: Sequence[float], base: Sequence[float]) -> None:
        dx, dy = point[0] - base[0], point[1] - base[1]
        self.r = math.hypot(dx, dy)
        self.z = point[2] - base[2]
        self.theta = math.atan2(dy, dx) if self.r > 1e-9 else 0.0
        self.outside: str | None = None
        self.name = f"{self.r:.3f} m from the base's axis and {self.z:.3f} m above the base"
        if self.r > GRID_R[-1] or self.z > GRID_Z[-1]:
            self.outside = (
                f"{self.name}: farther than the arm reaches pointing down (the map stops at "
                f"{GRID_R[-1]:.2f} m out and {GRID_Z[-1]:.2f} m up)"
            )
        step = float(GRID_R[1] - GRID_R[0])
        self._ri = min(int(self.r / step), len(GRID_R) - 2)
        self._zi = min(int(max(self.z, 0.0) / step), len(GRID_Z) - 2)

    def yaw_slices(self, yaw: float) -> tuple[int, int]:
        """The two yaw slices either side of ``yaw`` relative to the direction from the base."""
        i0 = int(relative_yaw(yaw, self.theta) / _PSI_STEP) % len(GRID_PSI)
        return i0, (i0 + 1) % len(GRID_PSI)

    def cells(self, i0: int, i1: int) -> tuple[slice, slice, list[int]]:
        return slice(self._ri, self._ri + 2), slice(self._zi, self._zi + 2), sorted({i0, i1})

    def held(self) -> np.ndarray:
        """Per yaw slice: whether the map holds at every corner of this point's cell (and, close to the
        base, on the way down to it: :data:`APPROACH`), and joint 1 can turn the arm round to it."""
        _, lo, hi, _ = _map()
        cell = (slice(self._ri, self._ri + 2), slice(self._zi, self._zi + 2))
        turn = self._least_turn(lo[cell], hi[cell]).max(axis=(0, 1))
        way = (_approach()[cell] == 0).all(axis=(0, 1))
        result: np.ndarray = way & (turn <= kinematics.UPPER[0] - JOINT_MARGIN)
        return result

    def _least_turn(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """The least turn (rad, either way) of joint 1 that brings the arm round to this point, per cell."""
        low, high = lo + self.theta, hi + self.theta
        return np.where(low > 0, low, np.where(high < 0, -high, 0.0))

    def problem(self, i0: int, i1: int) -> str:
        """Why the map does not hold at every corner of this point's cell in slices ``i0`` and ``i1``
        (the nearest corner's reason), or why joint 1 cannot turn the arm round to it, or else why the
        way down to it does not hold (:data:`APPROACH`)."""
        code, lo, hi, _ = _map()
        at = self.cells(i0, i1)
        if code[at].any():
            return _reason(self._nearest(code[at]))
        worst = float(self._least_turn(lo[at], hi[at]).max())
        if worst > kinematics.UPPER[0] - JOINT_MARGIN:
            return (
                f"({math.degrees(self.theta):.0f} degrees round the base from +x) needs joint 1 "
                f"({JOINT_NAMES[0]}) to turn {worst:.2f} rad, past its limit of {kinematics.UPPER[0]:.2f} rad"
            )
        return (
            f"holds, but the arm comes down to it from {APPROACH:.2f} m above, close to the base, where a "
            f"top-down grasp {_reason(self._nearest(_approach()[at]))}"
        )

    def _nearest(self, corners: np.ndarray) -> int:
        """The code of the failing corner (of :meth:`cells`) nearest this point."""
        step = float(GRID_R[1] - GRID_R[0])
        weights = np.abs(self._ri + np.arange(2) - self.r / step)[:, None, None]
        weights = weights + np.abs(self._zi + np.arange(2) - self.z / step)[None, :, None]
        failing = np.where(corners != 0, np.broadcast_to(weights, corners.shape), np.inf)
        return int(corners.flat[int(np.argmin(failing))])


def _reason(code: int) -> str:
    if code == TOUCHES_ROBOT:
        return "puts the hand against the robot's own arm or base"
    if code == TOUCHES_TABLE:
        return "puts the arm or the hand against the table"
    if code == NO_SOLUTION:
        return "has no arm pose that reaches it with the hand pointing down"
    joint, upper = divmod(code - 1, 2)
    limit = (kinematics.UPPER if upper else kinematics.LOWER)[joint]
    side = "upper" if upper else "lower"
    return f"puts joint {joint + 1} ({JOINT_NAMES[joint]}) at its {side} limit ({limit:.2f} rad)"
