"""A scene for ``drop {a} into {c}``: a cube and a bin too deep to lower it into, with an LTM of the
shipped generic RBT plus one template that picks the cube and drops it into the bin."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

#: the bin: its centre, and its outer size (the walls 0.2 m high: deeper than the hand's fingers)
BIN_AT = (0.45, -0.3)
BIN_SIZE = (0.2, 0.2, 0.2)


@pytest.fixture
def drop_scenario(tmp_path: Path) -> Path:
    """``tmp_path/drop.json``: drop ``cube`` into ``deep_bin``."""
    ltm = tmp_path / "ltm"
    ltm.mkdir()
    shutil.copy(ROOT / "ltm" / "rbt.json", ltm / "rbt.json")
    templates = [
        {"name": "drop_in_root", "type": "fallback", "children": ["drop_in_sequence"],
         "params": ["G_11", "{a} in {c}"]},
        {"name": "drop_in_sequence", "type": "sequence", "children": ["A(pick {a})", "A(drop {a} into {c})"],
         "params": ["G_11", "{a} picked"]},
    ]  # fmt: skip
    (ltm / "drop.json").write_text(json.dumps(templates))
    doc = {
        "ltm": "ltm",
        "world": {
            "containers": [{"name": "deep_bin", "position": list(BIN_AT), "size": list(BIN_SIZE)}],
            "regions": {"zone": {"low": [0.3, 0.2], "high": [0.45, 0.35]}},
            "objects": [{"name": "cube", "color": "red", "position": [0.5, 0.05]}],
        },
        "subtasks": [
            {"name": "cube to deep_bin", "template": "drop_in_root", "bind": {"a": "cube", "c": "deep_bin"}}
        ],
    }  # fmt: skip
    path = tmp_path / "drop.json"
    path.write_text(json.dumps(doc))
    return path
