"""The "ci" Hypothesis profile of tests/conftest.py: derandomized examples are the same every run,
whatever other tests imported before (Hypothesis would otherwise draw the literals of every module of
the checkout loaded so far)."""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st


def _draws() -> list[float]:
    out: list[float] = []

    @settings(max_examples=60, derandomize=True, database=None)
    @given(st.floats(0.0, 1.0))
    def one(x: float) -> None:
        out.append(x)

    one()
    return out


def test_derandomized_examples_do_not_depend_on_the_modules_loaded(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    before = _draws()
    (tmp_path / "rbt_odd_constants.py").write_text(
        "VALUES = (0.123457, 0.234568, 0.345679, 0.456791, 0.567891, 0.678912, 0.789123)\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "rbt_odd_constants", raising=False)
    importlib.import_module("rbt_odd_constants")
    try:
        assert _draws() == before
    finally:
        sys.modules.pop("rbt_odd_constants", None)
