"""Fixtures for the simulated world: worlds that are always disconnected, and a skill driver."""

from __future__ import annotations

import os
import struct
import zlib
from collections.abc import Callable, Iterator
from typing import Any

import pytest

from rbt_cli.worlds.base import Observation, Skill, SkillState, SkillStatus, WorldConfig

# MuJoCo chooses its OpenGL when first imported (importorskip below imports it): headless EGL
os.environ.setdefault("MUJOCO_GL", "egl")

MakeWorld = Callable[..., Any]
Drive = Callable[..., tuple[SkillStatus, list[Observation]]]


#: The physics engines of the simulated world, as ``--mode`` names them. A module whose tests hold in
#: every engine says ``pytestmark = [pytest.mark.sim, pytest.mark.parametrize("mode", ["sim",
#: "mujoco"], indirect=True)]``: one suite, run in each.
ENGINES = ("sim", "mujoco")
NO_MUJOCO = "the mujoco extra is not installed (pip install 'rbt-cli[mujoco]')"


@pytest.fixture
def mode(request: pytest.FixtureRequest) -> str:
    """The world kind :func:`make_world` opens: ``sim`` (pybullet) unless the test is parametrised over
    :data:`ENGINES`; a MuJoCo test is skipped, saying why, where the extra is not installed."""
    name = str(getattr(request, "param", "sim"))
    if name == "mujoco":
        pytest.importorskip("mujoco", reason=NO_MUJOCO)
    return name


@pytest.fixture
def engine(mode: str) -> Any:
    """The engine factory of ``mode`` for ``PandaWorld(config, engine=...)`` (None: pybullet's)."""
    if mode == "mujoco":
        from rbt_cli.mujoco.engine import MujocoEngine

        return MujocoEngine
    return None


@pytest.fixture
def make_world(mode: str) -> Iterator[MakeWorld]:
    """``make_world(config=None, **overrides)`` -> a PandaWorld in the engine of ``mode``, opened as
    ``rbt run --mode`` opens one, closed at teardown whatever happens."""
    from rbt_cli.builtin import builtin_registry
    from rbt_cli.sim.kind import default_config
    from rbt_cli.sim.world import PandaWorld

    kind = builtin_registry().world_kind(mode)
    worlds: list[PandaWorld] = []

    def make(config: WorldConfig | None = None, **overrides: Any) -> PandaWorld:
        world = kind.open(config if config is not None else default_config(**overrides))
        assert isinstance(world, PandaWorld)
        worlds.append(world)
        return world

    try:
        yield make
    finally:
        for world in worlds:
            world.close()


def _drive(world: Any, skill: Skill, max_ticks: int = 900) -> tuple[SkillStatus, list[Observation]]:
    """Run ``skill`` the way the runtime does (sense, poll, step) until it ends; returns its final
    status and the observation of every tick, the last one sensed after it ended."""
    observations: list[Observation] = []
    skill.start()
    for _ in range(max_ticks):
        observations.append(world.sense())
        status = skill.poll()
        if status.state is not SkillState.RUNNING:
            return status, observations
        world.step()
    raise AssertionError(f"{skill!r} still running after {max_ticks} ticks")


@pytest.fixture
def drive() -> Drive:
    return _drive


def decode_png(data: bytes) -> tuple[int, int, int, bytes]:
    """(width, height, color type, raw scanlines) of a PNG of one IDAT chunk; checks every CRC."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, chunks = 8, {}
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos : pos + 4])
        kind, body = data[pos + 4 : pos + 8], data[pos + 8 : pos + 8 + length]
        (crc,) = struct.unpack(">I", data[pos + 8 + length : pos + 12 + length])
        assert crc == zlib.crc32(kind + body) & 0xFFFFFFFF
        chunks[kind] = body
        pos += 12 + length
    assert set(chunks) == {b"IHDR", b"IDAT", b"IEND"}
    width, height, depth, color, *_ = struct.unpack(">IIBBBBB", chunks[b"IHDR"])
    assert depth == 8
    return width, height, color, zlib.decompress(chunks[b"IDAT"])


@pytest.fixture
def png_info() -> Callable[[bytes], tuple[int, int, int, bytes]]:
    return decode_png
