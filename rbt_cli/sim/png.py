"""A minimal PNG writer (zlib + struct), so snapshots need no imaging library."""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np
import numpy.typing as npt

from rbt_cli.files import write_atomic


def _chunk(kind: bytes, data: bytes) -> bytes:
    body = kind + data
    return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body) & 0xFFFFFFFF)


def encode_png(pixels: npt.ArrayLike) -> bytes:
    """Encode an ``(height, width, 3|4)`` array of 0..255 values as an 8-bit RGB or RGBA PNG."""
    image = np.asarray(pixels)
    if image.ndim != 3 or image.shape[2] not in (3, 4) or image.shape[0] < 1 or image.shape[1] < 1:
        raise ValueError(f"expected an (height, width, 3|4) image, got shape {image.shape}")
    image = np.ascontiguousarray(np.clip(image, 0, 255).astype(np.uint8))
    height, width, channels = image.shape
    color_type = 6 if channels == 4 else 2
    # Each scanline starts with filter type 0 (None); zlib does the compressing.
    rows = np.concatenate([np.zeros((height, 1), dtype=np.uint8), image.reshape(height, width * channels)], 1)
    header = struct.pack(">IIBBBBB", width, height, 8, color_type, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + _chunk(b"IHDR", header)
        + _chunk(b"IDAT", zlib.compress(rows.tobytes(), 6))
        + _chunk(b"IEND", b"")
    )


def write_png(path: str | Path, pixels: npt.ArrayLike) -> Path:
    """Write ``pixels`` (see :func:`encode_png`) to ``path``, creating parent folders; returns the path."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(target, encode_png(pixels))  # a picture is whole or not there
    return target
