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
    JOINT_MARGIN,
    MAP_FILE,
    NO_SOLUTION,
    ORIENTATION_TOLERANCE,
    POSITION_TOLERANCE,
    TOUCHES_ROBOT,
    TOUCHES_TABLE,
    at_limit_code,
)

#: Seeds of the inverse kinematics (the wrist's joint 7 set for the yaw): the ready pose, the elbow
#: stretched (far points) and folded (close to the base).
SEEDS = (
    k.READY,
    (0.0, 0.3, 0.0, -1.5, 0.0, 1.9, 0.785),
    (0.0, -1.2, 0.0, -2.9, 0.0, 1.8, 0.785),
    (0.0, -0.3, 0.9, -2.7, -0.9, 2.6, 0.785),
    (0.0, -0.3, -0.9, -2.7, 0.9, 2.6, 0.785),
)
#: Seeds from the fourth on (the elbow swung out sideways) are tried only this close (m) to the base.
SIDEWAYS_WITHIN = 0.45
ITERATIONS = 100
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


def _verdicts(q: np.ndarray, position: np.ndarray, orientation: np.ndarray) -> np.ndarray:
    """The map's code per solution: 0 when it holds, else why not (:func:`at_limit_code` and the rest)."""
    lo, hi = np.array(k.LOWER), np.array(k.UPPER)
    code = np.zeros(len(q), dtype=np.uint8)
    gap, low = k.clearances(q)
    code[low <= 0] = TOUCHES_TABLE
    code[gap <= 0] = TOUCHES_ROBOT
    code[(position > POSITION_TOLERANCE) | (orientation > ORIENTATION_TOLERANCE)] = NO_SOLUTION
    # joint 1 is left to the reach model (it adds the point's angle round the base)
    for j in range(6, 0, -1):
        code[q[:, j] - lo[j] < JOINT_MARGIN] = at_limit_code(j, upper=False)
        code[hi[j] - q[:, j] < JOINT_MARGIN] = at_limit_code(j, upper=True)
    return code


def compute(progress: bool = True, cache: Path | None = None) -> dict[str, np.ndarray]:
    """The reach map's arrays: ``code`` (uint8); ``q1lo``, ``q1hi`` (the range joint 1 may take, the rest of
    the arm making up for it, when the point lies on ``+x``) and ``q7`` (int16, milliradians), each of shape
    ``(len(GRID_R), len(GRID_Z), len(GRID_PSI))``. ``cache``: an ``.npz`` of the inverse kinematics'
    solutions, read when it exists and written after (so a change of the clearance model alone is quick)."""
    r, z = np.meshgrid(GRID_R, GRID_Z, indexing="ij")
    points = np.stack([r.ravel(), np.zeros(r.size), z.ravel()], axis=1)
    shape = (len(GRID_R), len(GRID_Z), len(GRID_PSI))
    # per seed, yaw and cell: the joints, the position and the orientation errors
    solved = np.full((len(SEEDS), len(GRID_PSI), len(points), 9), np.nan)
    if cache is not None and cache.exists():
        with np.load(cache) as data:
            if data["solved"].shape == solved.shape:
                solved = data["solved"]
    code = np.zeros(shape, dtype=np.uint8)
    q1lo = np.zeros(shape, dtype=np.int16)
    q1hi = np.zeros(shape, dtype=np.int16)
    q7 = np.zeros(shape, dtype=np.int16)
    for i, psi in enumerate(GRID_PSI):
        best_code = np.full(len(points), 255, dtype=np.uint8)
        best_q = np.zeros((len(points), 7))
        for s, seed in enumerate(SEEDS):
            todo = best_code != 0
            if not todo.any():
                break
            if s >= 3:
                todo &= points[:, 0] < SIDEWAYS_WITHIN
                if not todo.any():
                    continue
            missing = todo & np.isnan(solved[s, i, :, 0])
            if missing.any():
                seeds = np.tile(seed, (int(missing.sum()), 1))
                # the wrist turned for psi
                seeds[:, 6] = np.clip(0.785 - psi, k.LOWER[6] + 0.1, k.UPPER[6] - 0.1)
                yaws = np.full(int(missing.sum()), psi)
                q, position, orientation = k.solve(points[missing], yaws, seeds, ITERATIONS)
                solved[s, i, missing] = np.column_stack([q, position, orientation])
            got = solved[s, i, todo]
            verdict = _verdicts(got[:, :7], got[:, 7], got[:, 8])
            # keep the first seed's reason unless a later seed does better (holds)
            better = (best_code[todo] == 255) | (verdict == 0)
            idx = np.flatnonzero(todo)[better]
            best_code[idx] = verdict[better]
            best_q[idx] = got[better, :7]
        # how far joint 1 may turn either way from the solution, the rest of the arm making up for it
        low, high = best_q[:, 0].copy(), best_q[:, 0].copy()
        ok = np.flatnonzero(best_code == 0)
        for sign, bound in ((-1.0, low), (1.0, high)):
            seeds = best_q[ok].copy()
            seeds[:, 0] += sign * BASE_SLACK
            q, position, orientation = k.solve(
                points[ok], np.full(len(ok), psi), seeds, ITERATIONS, pinned=(0,)
            )
            turned = _verdicts(q, position, orientation) == 0
            bound[ok[turned]] = q[turned, 0]
        code[:, :, i] = best_code.reshape(shape[:2])
        q1lo[:, :, i] = np.round(low * 1000).reshape(shape[:2])
        q1hi[:, :, i] = np.round(high * 1000).reshape(shape[:2])
        q7[:, :, i] = np.round(best_q[:, 6] * 1000).reshape(shape[:2])
        if progress:
            held = np.mean(best_code == 0)
            print(f"psi {np.degrees(psi):6.1f}: {held:.1%} of the cells hold", file=sys.stderr)
    if cache is not None:
        np.savez_compressed(cache, solved=solved)
    return {"code": code, "q1lo": q1lo, "q1hi": q1hi, "q7": q7}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m rbt_cli.tabletop.reachmap", description=__doc__)
    parser.add_argument(
        "--urdf", type=Path, help="check the kinematics' constants against this panda.urdf first"
    )
    parser.add_argument(
        "-o", "--output", type=Path, default=MAP_FILE, help="where to write (default: the package's)"
    )
    parser.add_argument("--cache", type=Path, help="an .npz of the IK solutions to reuse and update")
    args = parser.parse_args(argv)
    if args.urdf:
        differences = check_urdf(args.urdf)
        for d in differences:
            print(d, file=sys.stderr)
        if differences:
            return 1
        print("the kinematics' constants agree with panda.urdf", file=sys.stderr)
    arrays = compute(cache=args.cache)
    np.savez_compressed(
        args.output, code=arrays["code"], q1lo=arrays["q1lo"], q1hi=arrays["q1hi"], q7=arrays["q7"]
    )
    print(f"wrote {args.output}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
