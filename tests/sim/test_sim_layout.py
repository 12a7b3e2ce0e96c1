"""Seeded layouts and reach checks: pure Python, no physics."""

from __future__ import annotations

import math
import subprocess
import sys

import pytest

from rbt_cli.sim.kind import default_config
from rbt_cli.tabletop import layout
from rbt_cli.tabletop.layout import DEFAULT_OBJECTS, DEFAULT_REGION
from rbt_cli.tabletop.reach import reachable
from rbt_cli.worlds.base import Region

NAMES = ("r_box", "g_box", "b_box")


def random_layout(region: Region, names: tuple[str, ...], seed: int, **kw: object) -> dict[str, layout.Pose]:
    """The paper's layouts within the Panda's reach from the origin."""
    return layout.random_layout(region, names, seed, accept=reachable, **kw)  # type: ignore[arg-type]


def test_same_seed_same_layout_and_different_seeds_differ() -> None:
    a = random_layout(DEFAULT_REGION, NAMES, seed=3)
    assert a == random_layout(DEFAULT_REGION, NAMES, seed=3)
    assert a != random_layout(DEFAULT_REGION, NAMES, seed=4)


@pytest.mark.parametrize("seed", range(10))
def test_layout_is_in_region_separated_and_reachable(seed: int) -> None:
    poses = random_layout(DEFAULT_REGION, NAMES, seed=seed, min_separation=0.1)
    assert list(poses) == list(NAMES)
    (x0, y0), (x1, y1) = DEFAULT_REGION.low, DEFAULT_REGION.high
    for pose in poses.values():
        x, y, z = pose.position
        assert x0 <= x <= x1 and y0 <= y <= y1
        assert z == pytest.approx(0.025)
        assert pose.yaw == 0.0
        assert reachable(pose.position)
    points = [p.position for p in poses.values()]
    assert all(math.dist(a[:2], b[:2]) >= 0.1 for i, a in enumerate(points) for b in points[i + 1 :])


def test_layout_draws_yaw_when_asked() -> None:
    poses = random_layout(DEFAULT_REGION, NAMES, seed=1, max_yaw=0.5)
    assert all(abs(p.yaw) <= 0.5 for p in poses.values())
    assert any(p.yaw != 0.0 for p in poses.values())


def test_layout_that_cannot_fit_is_an_error() -> None:
    tiny = Region(low=(0.5, 0.0), high=(0.52, 0.02))
    with pytest.raises(ValueError, match="cannot fit 3 boxes"):
        random_layout(tiny, NAMES, seed=0, max_tries=200)
    with pytest.raises(ValueError, match="empty"):
        random_layout(Region(low=(0.6, 0.0), high=(0.5, 0.1)), NAMES, seed=0)


@pytest.mark.parametrize(
    ("point", "expected"),
    [
        ((0.5, 0.0, 0.025), True),
        ((0.0, 0.6, 0.025), True),
        ((0.95, 0.0, 0.025), False),  # beyond the arm
        ((0.1, 0.0, 0.025), False),  # inside the base's footprint
        ((0.5, 0.0, 1.3), False),  # far above the shoulder
        ((math.nan, 0.0, 0.0), False),
    ],
)
def test_reachable(point: tuple[float, float, float], expected: bool) -> None:
    assert reachable(point, (0.0, 0.0, 0.0)) is expected


def test_reachable_is_relative_to_the_base() -> None:
    assert reachable((1.5, 0.0, 0.025), (1.0, 0.0, 0.0))
    assert not reachable((0.5, 0.0, 0.025), (1.5, 0.0, 0.0))


def test_default_scene_is_reachable_and_separated() -> None:
    config = default_config()
    assert config.objects == DEFAULT_OBJECTS
    for o in config.objects:
        assert reachable(o.position, config.robot_base) and reachable(o.target, config.robot_base)
    targets = [o.target for o in config.objects]
    assert all(math.dist(a, b) >= 0.1 - 1e-9 for i, a in enumerate(targets) for b in targets[i + 1 :])


@pytest.mark.slow
def test_tabletop_package_and_sim_kind_do_not_import_pybullet() -> None:
    code = (
        "import sys, rbt_cli.tabletop.layout, rbt_cli.tabletop.reach, rbt_cli.tabletop.instant, "
        "rbt_cli.sim.kind, rbt_cli.sim; print('pybullet' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
