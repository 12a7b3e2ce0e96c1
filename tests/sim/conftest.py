"""Fixtures for the simulated world: worlds that are always disconnected, and a skill driver."""

from __future__ import annotations

import struct
import zlib
from collections.abc import Callable, Iterator
from typing import Any

import pytest

from rbt_cli.worlds.base import Observation, Skill, SkillState, SkillStatus, WorldConfig

MakeWorld = Callable[..., Any]
Drive = Callable[..., tuple[SkillStatus, list[Observation]]]


@pytest.fixture
def make_world() -> Iterator[MakeWorld]:
    """``make_world(config=None, **overrides)`` -> a PandaWorld, closed at teardown whatever happens."""
    from rbt_cli.sim.kind import default_config
    from rbt_cli.sim.world import PandaWorld

    worlds: list[PandaWorld] = []

    def make(config: WorldConfig | None = None, **overrides: Any) -> PandaWorld:
        world = PandaWorld(config if config is not None else default_config(**overrides))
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
