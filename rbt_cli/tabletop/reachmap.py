"""Compute the Panda's reach map (:data:`rbt_cli.tabletop.reach.MAP_FILE`) from its kinematics:
``python -m rbt_cli.tabletop.reachmap`` (about ten minutes of one core; ``--urdf PATH`` first checks
the constants of :mod:`rbt_cli.tabletop.kinematics` against a ``panda.urdf``, pybullet_data's:
``$(python -c 'import pybullet_data as d; print(d.getDataPath())')/franka_panda/panda.urdf``).

For a top-down grasp at radius ``r`` from the base's axis, height ``z`` above the base and yaw ``psi``
relative to the direction from the base (the arm turned so the point lies on ``+x``), it solves the
inverse kinematics from a few seeds and keeps why the best solution fails: a joint at its limit, the
hand against the robot, the arm or hand against the table, or no solution; and the base and wrist
joints' angles of a solution (the reach model adds the point's angle round the base to the first).
"""

from __future__ import annotations

import argparse
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from rbt_cli.tabletop import kinematics as k
from rbt_cli.tabletop.reach import (
    GRID_PSI,
    GRID_R,
    GRID_Z,
    ITERATIONS,
    MAP_FILE,
    search,
    verdicts,
)

#: How far (rad) joint 1 is turned either way from a cell's solution, the rest of the arm making up
#: for it: where that holds, a point that far round past the base joint's limit is within reach.
BASE_SLACK = 0.2


def urdf_origins(path: Path) -> list[tuple[str, tuple[float, ...], tuple[float, ...]]]:
    """``(joint name, xyz, rpy)`` of every joint in the URDF at ``path``, in file order."""
    out = []
    for joint in ET.parse(path).getroot().iter("joint"):
        origin = joint.find("origin")
        xyz = tuple(float(v) for v in (origin.get("xyz", "0 0 0") if origin is not None else "0 0 0").split())
        rpy = tuple(float(v) for v in (origin.get("rpy", "0 0 0") if origin is not None else "0 0 0").split())
        out.append((joint.get("name", ""), xyz, rpy))
    return out


def check_urdf(path: Path) -> list[str]:
    """Where :mod:`rbt_cli.tabletop.kinematics` differs from the Panda's URDF at ``path`` (empty: it
    agrees)."""
    origins = {name: (xyz, rpy) for name, xyz, rpy in urdf_origins(path)}
    expected = {f"panda_joint{i + 1}": o for i, o in enumerate(k.JOINT_ORIGINS)}
    expected |= {
        "panda_joint8": k.FLANGE_ORIGIN,
        "panda_hand_joint": k.HAND_ORIGIN,
        "panda_grasptarget_hand": k.GRASP_ORIGIN,
    }
    limits = {}
    for joint in ET.parse(path).getroot().iter("joint"):
        limit = joint.find("limit")
        if limit is not None:
            limits[joint.get("name", "")] = (float(limit.get("lower", 0)), float(limit.get("upper", 0)))
    for i in range(7):
        expected_limit = (k.LOWER[i], k.UPPER[i])
        if limits.get(f"panda_joint{i + 1}") != expected_limit:
            found = limits.get(f"panda_joint{i + 1}")
            return [f"panda_joint{i + 1}: limits {found}, expected {expected_limit}"]
    return [
        f"{name}: origin {origins.get(name)}, expected {value}"
        for name, value in expected.items()
        if origins.get(name) is None or not np.allclose(np.r_[origins[name]], np.r_[value], atol=1e-9)
    ]


def compute(progress: bool = True) -> dict[str, np.ndarray]:
    """The reach map's arrays: ``code`` (uint8, :func:`rbt_cli.tabletop.reach.search`'s); ``q1lo``,
    ``q1hi`` (the range joint 1 may take, the rest of the arm making up for it, when the point lies on
    ``+x``) and ``q7`` (int16, milliradians), each of shape ``(len(GRID_R), len(GRID_Z), len(GRID_PSI))``."""
    r, z = np.meshgrid(GRID_R, GRID_Z, indexing="ij")
    points = np.stack([r.ravel(), np.zeros(r.size), z.ravel()], axis=1)
    shape = (len(GRID_R), len(GRID_Z), len(GRID_PSI))
    code = np.zeros(shape, dtype=np.uint8)
    q1lo = np.zeros(shape, dtype=np.int16)
    q1hi = np.zeros(shape, dtype=np.int16)
    q7 = np.zeros(shape, dtype=np.int16)
    for i, psi in enumerate(GRID_PSI):
        best_code, best_q = search(points, np.full(len(points), psi))
        # how far joint 1 may turn either way from the solution, the rest of the arm making up for it
        low, high = best_q[:, 0].copy(), best_q[:, 0].copy()
        ok = np.flatnonzero(best_code == 0)
        for sign, bound in ((-1.0, low), (1.0, high)):
            seeds = best_q[ok].copy()
            seeds[:, 0] += sign * BASE_SLACK
            q, position, orientation = k.solve(
                points[ok], np.full(len(ok), psi), seeds, ITERATIONS, pinned=(0,)
            )
            turned = verdicts(q, position, orientation) == 0
            bound[ok[turned]] = q[turned, 0]
        code[:, :, i] = best_code.reshape(shape[:2])
        q1lo[:, :, i] = np.round(low * 1000).reshape(shape[:2])
        q1hi[:, :, i] = np.round(high * 1000).reshape(shape[:2])
        q7[:, :, i] = np.round(best_q[:, 6] * 1000).reshape(shape[:2])
        if progress:
            held = np.mean(best_code == 0)
            print(f"psi {np.degrees(psi):6.1f}: {held:.1%} of the cells hold", file=sys.stderr)
    return {"code": code, "q1lo": q1lo, "q1hi": q1hi, "q7": q7}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m rbt_cli.tabletop.reachmap", description=__doc__)
    parser.add_argument(
        "--urdf", type=Path, help="check the kinematics' constants against this panda.urdf first"
    )
    parser.add_argument(
        "-o", "--output", type=Path, default=MAP_FILE, help="where to write (default: the package's)"
    )
    args = parser.parse_args(argv)
    if args.urdf:
        differences = check_urdf(args.urdf)
        for d in differences:
            print(d, file=sys.stderr)
        if differences:
            return 1
        print("the kinematics' constants agree with panda.urdf", file=sys.stderr)
    arrays = compute()
    np.savez_compressed(
        args.output, code=arrays["code"], q1lo=arrays["q1lo"], q1hi=arrays["q1hi"], q7=arrays["q7"]
    )
    print(f"wrote {args.output}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
