"""The Franka Panda's kinematics in plain numpy, engine-independent: forward kinematics from the joint
origins of ``pybullet_data/franka_panda/panda.urdf`` (:data:`JOINT_ORIGINS`, copied from it by
``python -m rbt_cli.tabletop.reachmap --urdf``), and a batched damped-least-squares inverse kinematics
for a top-down grasp at a point and a grasp yaw, with the joint limits and a sphere model of the arm
and hand (:data:`ARM_SPHERES`, :data:`HAND_SPHERES`) for the hand clear of the robot and the table.

The reach model (:mod:`rbt_cli.tabletop.reach`) reads a map computed from these by
:mod:`rbt_cli.tabletop.reachmap`; any physics engine that loads the same URDF shares it.

Frames: the robot's base frame (``panda_link0``) at the base, ``z`` up; the grasp frame is
``panda_grasptarget`` between the fingertips. A top-down grasp at yaw ``psi`` has the grasp frame's
orientation ``Rz(psi) @ Rx(pi)`` (pybullet's ``getQuaternionFromEuler((pi, 0, psi))``): its ``z`` axis
points down and the fingers close along its ``y`` axis.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

#: ``(xyz, rpy)`` of each arm joint's origin in its parent link (panda.urdf, joints 1-7), then the
#: fixed joints to the flange (``panda_joint8``), the hand (``panda_hand_joint``) and the grasp target
#: (``panda_grasptarget_hand``). Every arm joint turns about its own ``z`` axis.
JOINT_ORIGINS: tuple[tuple[tuple[float, float, float], tuple[float, float, float]], ...] = (
    ((0.0, 0.0, 0.333), (0.0, 0.0, 0.0)),
    ((0.0, 0.0, 0.0), (-1.57079632679, 0.0, 0.0)),
    ((0.0, -0.316, 0.0), (1.57079632679, 0.0, 0.0)),
    ((0.0825, 0.0, 0.0), (1.57079632679, 0.0, 0.0)),
    ((-0.0825, 0.384, 0.0), (-1.57079632679, 0.0, 0.0)),
    ((0.0, 0.0, 0.0), (1.57079632679, 0.0, 0.0)),
    ((0.088, 0.0, 0.0), (1.57079632679, 0.0, 0.0)),
)
FLANGE_ORIGIN = ((0.0, 0.0, 0.107), (0.0, 0.0, 0.0))
HAND_ORIGIN = ((0.0, 0.0, 0.0), (0.0, 0.0, -0.785398163397))
GRASP_ORIGIN = ((0.0, 0.0, 0.105), (0.0, 0.0, 0.0))

#: The arm joints' limits (panda.urdf ``<limit>``), radians.
LOWER = (-2.9671, -1.8326, -2.9671, -3.1416, -2.9671, -0.0873, -2.9671)
UPPER = (2.9671, 1.8326, 2.9671, 0.0, 2.9671, 3.8223, 2.9671)

#: The "ready" configuration the arm starts from (elbow up, hand pointing down).
READY = (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785)

#: Spheres ``(link, centre in that link's frame, radius)`` bounding the arm's links from the elbow
#: out (link indices: 1-7 the arm links after their joints, 8 the hand), for the clearance checks.
ARM_SPHERES: tuple[tuple[int, tuple[float, float, float], float], ...] = (
    (3, (0.0, 0.0, 0.0), 0.075),  # the elbow
    (4, (0.0, 0.0, 0.0), 0.075),
    (4, (-0.04, 0.19, 0.0), 0.06),  # the forearm
    (5, (0.0, 0.0, -0.1), 0.06),
    (5, (0.0, 0.0, 0.0), 0.065),  # the wrist
    (6, (0.088, 0.0, 0.0), 0.06),
    (7, (0.0, 0.0, 0.05), 0.06),  # the flange
)
#: The hand's spheres in the hand frame (``z`` along the fingers, ``y`` across them): the palm is a
#: 21 cm long bar across the fingers, its bottom 4.6 cm above the fingertips' root.
HAND_SPHERES: tuple[tuple[tuple[float, float, float], float], ...] = (
    ((0.0, 0.0, 0.03), 0.04),
    ((0.0, 0.07, 0.03), 0.035),
    ((0.0, -0.07, 0.03), 0.035),
    ((0.0, 0.0, 0.08), 0.02),  # the fingers' root
)
#: The base's column: links 0-2 round the base's axis, this radius (m) up to :data:`COLUMN_TOP`.
COLUMN_RADIUS = 0.11
COLUMN_TOP = 0.45


#: The IK stops early once every error (m, rad) is below this.
CONVERGED = 1e-9


def _origin(xyz: tuple[float, float, float], rpy: tuple[float, float, float]) -> Array:
    """The 4x4 transform of a URDF ``<origin>``: translate, then roll-pitch-yaw (``Rz Ry Rx``)."""
    r, p, y = rpy
    cx, sx, cy, sy, cz, sz = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    t = np.eye(4)
    t[:3, :3] = (
        np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
        @ np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
        @ np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    )
    t[:3, 3] = xyz
    return t


_JOINTS = np.stack([_origin(*o) for o in JOINT_ORIGINS])
_TO_HAND = _origin(*FLANGE_ORIGIN) @ _origin(*HAND_ORIGIN)
_HAND_TO_GRASP = _origin(*GRASP_ORIGIN)
# the joint origins' columns, as :func:`links` turns them (x, y) or keeps them (z, translation)
_JOINT_X, _JOINT_Y, _JOINT_ZT = _JOINTS[None, :, :, 0], _JOINTS[None, :, :, 1], _JOINTS[None, :, :, 2:]


def links(q: Array) -> Array:
    """World transforms ``(n, 9, 4, 4)`` of links 1-7 (after their joints), the hand and the grasp
    frame, for joint vectors ``q`` of shape ``(n, 7)``, the base at the origin."""
    n = q.shape[0]
    c, s = np.cos(q)[:, :, None], np.sin(q)[:, :, None]
    # each joint's origin, then its turn about its own z axis: the origin's first two columns rotate
    local = np.empty((n, 7, 4, 4))
    local[:, :, :, 0] = _JOINT_X * c + _JOINT_Y * s
    local[:, :, :, 1] = _JOINT_Y * c - _JOINT_X * s
    local[:, :, :, 2:] = _JOINT_ZT
    out = np.empty((n, 9, 4, 4))
    out[:, 0] = local[:, 0]
    for i in range(1, 7):
        np.matmul(out[:, i - 1], local[:, i], out=out[:, i])
    np.matmul(out[:, 6], _TO_HAND, out=out[:, 7])
    np.matmul(out[:, 7], _HAND_TO_GRASP, out=out[:, 8])
    return out


def grasp_frame(q: Array) -> Array:
    """The grasp frame's world transforms ``(n, 4, 4)`` for joint vectors ``(n, 7)``."""
    return links(q)[:, 8]


def down(yaw: Array) -> Array:
    """Rotations ``(n, 3, 3)`` of a top-down grasp at ``yaw``: ``Rz(yaw) @ Rx(pi)``."""
    c, s = np.cos(yaw), np.sin(yaw)
    r = np.zeros((yaw.shape[0], 3, 3))
    r[:, 0, 0], r[:, 0, 1] = c, s
    r[:, 1, 0], r[:, 1, 1] = s, -c
    r[:, 2, 2] = -1.0
    return r


def _jacobian(frames: Array) -> Array:
    """The grasp frame's geometric Jacobians ``(n, 6, 7)`` (linear rows first) from :func:`links`."""
    p = frames[:, 8, :3, 3]
    z = frames[:, :7, :3, 2]
    d = p[:, None, :] - frames[:, :7, :3, 3]
    j = np.empty((frames.shape[0], 6, 7))
    # the cross products z x d, written out (np.cross is slow on small arrays)
    j[:, 0] = z[:, :, 1] * d[:, :, 2] - z[:, :, 2] * d[:, :, 1]
    j[:, 1] = z[:, :, 2] * d[:, :, 0] - z[:, :, 0] * d[:, :, 2]
    j[:, 2] = z[:, :, 0] * d[:, :, 1] - z[:, :, 1] * d[:, :, 0]
    j[:, 3:] = z.transpose(0, 2, 1)
    return j


def _rotation_error(r: Array, goal: Array) -> Array:
    """The axis-angle vectors ``(n, 3)`` (world frame) turning ``r`` toward ``goal`` (small angles)."""
    e = goal @ r.transpose(0, 2, 1)
    out = np.empty((len(e), 3))
    out[:, 0] = e[:, 2, 1] - e[:, 1, 2]
    out[:, 1] = e[:, 0, 2] - e[:, 2, 0]
    out[:, 2] = e[:, 1, 0] - e[:, 0, 1]
    return 0.5 * out


def solve(
    points: Array,
    yaws: Array,
    seeds: Array,
    iterations: int = 200,
    damping: float = 0.05,
    pinned: tuple[int, ...] = (),
    rest: Array | None = None,
    rest_gain: float = 0.2,
) -> tuple[Array, Array, Array]:
    """Top-down grasps at ``points`` ``(n, 3)`` and ``yaws`` ``(n,)``, from joint ``seeds`` ``(n, 7)``,
    by damped least squares with the joints kept within their limits (and the ``pinned`` joints, by
    index, at their seeds' values). With ``rest`` ``(n, 7)``, each step also moves the arm toward that
    posture in the null space of the grasp (``rest_gain`` of the way a step), the hand unmoved: the
    arm's one redundant turn (its elbow round the line from shoulder to wrist) goes to ``rest``'s.

    Returns ``(q, position error m, orientation error rad)``, each per point.
    """
    lo, hi = np.array(LOWER), np.array(UPPER)
    q = np.minimum(np.maximum(seeds.astype(float), lo), hi)
    goal = down(yaws)
    eye = np.eye(6) * damping**2
    # the rows still moving (without a rest pose, a row stops once its errors are all below CONVERGED);
    # a slice while that is all of them (indexing by one copies nothing)
    active: slice | NDArray[np.intp] = slice(None)
    for _ in range(iterations):
        frames = links(q[active])
        g = frames[:, 8]
        err = np.empty((len(frames), 6))
        err[:, :3] = points[active] - g[:, :3, 3]
        err[:, 3:] = _rotation_error(g[:, :3, :3], goal[active])
        if rest is None:
            moving = np.abs(err).max(axis=1) >= CONVERGED
            if not moving.all():
                if not moving.any():
                    break
                active = np.arange(len(q))[active][moving]
                frames, err = frames[moving], err[moving]
        step = np.minimum(np.maximum(err, -0.1), 0.1)
        j = _jacobian(frames)
        if pinned:
            j[:, :, list(pinned)] = 0.0
        jt = j.transpose(0, 2, 1)
        # the damped pseudo-inverse J^T (J J^T + damping^2 I)^-1
        pinv = jt @ np.linalg.inv(j @ jt + eye)
        dq = (pinv @ step[:, :, None])[:, :, 0]
        if rest is not None:
            pull = rest_gain * (rest[active] - q[active])
            dq += pull - (pinv @ (j @ pull[:, :, None]))[:, :, 0]
        q[active] = np.minimum(np.maximum(q[active] + dq, lo), hi)
    g = grasp_frame(q)
    position = np.linalg.norm(points - g[:, :3, 3], axis=1)
    orientation = np.linalg.norm(_rotation_error(g[:, :3, :3], goal), axis=1)
    return q, position, orientation


def clearances(q: Array, table: float = 0.0) -> tuple[Array, Array]:
    """``(hand to robot, lowest arm or hand sphere to the table)`` in metres per joint vector ``(n, 7)``:
    the smallest gap between the hand's spheres and the arm's spheres or the base's column, and the
    smallest height of an arm sphere's or the palm's bottom above ``table`` (negative: touching)."""
    frames = links(q)
    hand = frames[:, 7]
    hs = np.stack([hand[:, :3, :3] @ np.array(c) + hand[:, :3, 3] for c, _ in HAND_SPHERES], axis=1)
    hr = np.array([r for _, r in HAND_SPHERES])
    arm = np.stack(
        [frames[:, i, :3, :3] @ np.array(c) + frames[:, i, :3, 3] for i, c, _ in ARM_SPHERES], axis=1
    )
    ar = np.array([r for _, _, r in ARM_SPHERES])
    # the hand against the elbow and forearm (the wrist and flange carry it: not against those)
    d = (
        np.linalg.norm(hs[:, :, None, :] - arm[:, None, :3, :], axis=3)
        - hr[None, :, None]
        - ar[None, None, :3]
    )
    gap = d.min(axis=(1, 2))
    radial = np.linalg.norm(hs[:, :, :2], axis=2) - hr - COLUMN_RADIUS
    column = np.where(hs[:, :, 2] - hr < COLUMN_TOP, radial, np.inf).min(axis=1)
    gap = np.minimum(gap, column)
    low = np.minimum((arm[:, :, 2] - ar).min(axis=1), (hs[:, :3, 2] - hr[:3]).min(axis=1)) - table
    return gap, low
