"""The pure-Python PNG writer."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from rbt_cli.sim.png import encode_png, write_png


def test_rgb_round_trip(tmp_path: Path, png_info: Any) -> None:
    image = np.arange(4 * 3 * 3, dtype=np.uint8).reshape(4, 3, 3)
    path = write_png(tmp_path / "sub" / "a.png", image)
    width, height, color, raw = png_info(path.read_bytes())
    assert (width, height, color) == (3, 4, 2)
    rows = np.frombuffer(raw, dtype=np.uint8).reshape(4, 1 + 3 * 3)
    assert (rows[:, 0] == 0).all()
    assert (rows[:, 1:].reshape(4, 3, 3) == image).all()


def test_rgba_colour_type(png_info: Any) -> None:
    assert png_info(encode_png(np.zeros((2, 2, 4))))[2] == 6


@pytest.mark.parametrize("shape", [(4, 4), (4, 4, 2), (0, 4, 3)])
def test_bad_shapes_are_refused(shape: tuple[int, ...]) -> None:
    with pytest.raises(ValueError, match="expected an"):
        encode_png(np.zeros(shape))
