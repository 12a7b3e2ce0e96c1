"""The checks of big, crowded scenes answer as one-by-one checks do.

The scene checks find overlaps, supports and stacked targets through a grid of cells and test a
cell's queries together (:class:`rbt_cli.tabletop.scene.Near`); the schema is passed by a fast gate
(``jsonschema-rs``) before ``jsonschema``. Here both are held to the plain answers: every
object tried against every other with the exact tests of one pair, and ``jsonschema`` alone.
"""

from __future__ import annotations

import copy
import json
import math
import random
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from test_scenario_fuzz import _paths  # every JSON path of a document: one home, beside the fuzz tests

from rbt_cli.bench.crowd import crowd
from rbt_cli.builtin import builtin_registry
from rbt_cli.scenario import check_scenario, document
from rbt_cli.tabletop import scene
from rbt_cli.tabletop.config import TabletopConfig, TabletopObject
from rbt_cli.tabletop.scene import Near

ROOT = Path(__file__).resolve().parents[2]
REGISTRY = builtin_registry()


def _mixed(n: int, seed: int) -> dict[str, Any]:
    """A small crowd of cubes, cuboids at any yaw and cylinders, some a level up, some in a bin."""
    rng = random.Random(seed)
    doc = crowd(n, seed)
    doc["world"]["containers"] = [{"name": "bin", "position": [0.45, -0.3], "size": [0.2, 0.2, 0.08]}]
    for o in doc["world"]["objects"]:
        for key in ("position", "target"):  # crowd them into 30 x 30 cm, so most overlap
            p = o[key]
            p[0], p[1] = round(0.35 + rng.uniform(0, 0.3), 4), round(-0.25 + rng.uniform(0, 0.3), 4)
            if rng.random() < 0.2:
                p[2] = round(p[2] + rng.choice([0.0, 0.01, 0.06, 0.07]), 4)
        shape = rng.choice(["cube", "cuboid", "cylinder"])
        if shape == "cuboid":
            o["size"] = [0.04, 0.07, 0.05]
            o["yaw"] = rng.choice([0.0, math.pi / 2, round(rng.uniform(-3, 3), 3)])
        elif shape == "cylinder":
            o.update(shape="cylinder", radius=0.025, height=0.05)
    return doc


class _OneByOne(Near):
    """A :class:`Near` that tries every item for every query, each pair with the one-pair tests."""

    def _rows_of(self, key: tuple[int, int]) -> np.ndarray:
        return np.arange(len(self.items), dtype=np.int64)

    def overlaps_of(
        self,
        queries: Any,
        *,
        before: bool = False,
        limit: int | None = None,
    ) -> list[tuple[int, list[tuple[int, TabletopObject, Any]]]]:
        out = []
        for i, o, p in queries:
            hits = [
                it
                for it in self.items
                if (it[0] < i if before else it[0] != i) and scene._overlap(o, p, it[1], it[2])
            ]
            out.append((len(hits), hits if limit is None else hits[:limit]))
        return out

    def tops_of(self, queries: Any, tolerance: float) -> list[list[tuple[int, TabletopObject, Any]]]:
        return [[it for it in self.items if it[0] != skip] for skip, _, _ in queries]


def _report(path: Path, kind: str) -> list[tuple[str, str, str, str, str]]:
    r = check_scenario(path, REGISTRY, kind=kind)
    return [(p.severity, p.file, p.node, p.path, p.message) for p in (*r.errors, *r.warnings)]


@pytest.mark.parametrize("seed", range(6))
def test_crowded_scenes_get_the_answers_of_one_by_one_checks(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, seed: int
) -> None:
    path = tmp_path / "crowd.json"
    path.write_text(json.dumps(_mixed(60, seed)), encoding="utf-8")
    fast = _report(path, "instant")
    for module in ("rbt_cli.tabletop.scene", "rbt_cli.tabletop.tasks"):
        monkeypatch.setattr(f"{module}.Near", _OneByOne)
    slow = _report(path, "instant")
    assert fast == slow
    said = " ".join(m for *_, m in fast)
    # the scenes hold what is being compared: overlaps of several, shared targets, supports
    assert "overlaps 3 objects" in said or "overlaps 4 objects" in said
    assert "shares its target" in said and "is airborne" in said


def test_a_crowd_finds_what_stacks_of_targets_need(tmp_path: Path) -> None:
    """``_target_below`` (now through the grid): a target resting on another's target asks for it first."""
    objects = [
        {"name": "a", "position": [0.45, 0.1], "target": [0.45, -0.3, 0.075]},
        *({"name": f"x{i}", "position": [0.3 + 0.06 * i, 0.25]} for i in range(5)),
        {"name": "b", "position": [0.55, 0.1], "target": [0.45, -0.3]},
    ]
    doc = {
        "ltm": "rbt:shipped",
        "world": {"objects": objects},
        "subtasks": [
            {"name": f"sort {n}", "template": "sort_box_root", "bind": {"box": n}} for n in ("a", "b")
        ],
    }
    path = tmp_path / "s.json"
    path.write_text(json.dumps(doc), encoding="utf-8")
    r = check_scenario(path, REGISTRY, kind="instant")
    assert [(p.node, p.path, p.message) for p in r.errors] == [
        (
            "sort a",
            "subtasks[0]",
            "places 'a' on its target, which rests on 'b''s target: 'b' must be placed first "
            '(add "pre": ["b placed"])',
        )
    ]


def test_the_first_of_two_objects_of_one_name_is_the_one_looked_up() -> None:
    a, b = TabletopObject("a", (0.4, 0.0, 0.025)), TabletopObject("a", (0.5, 0.0, 0.025))
    world = TabletopConfig((a, b, TabletopObject("c", (0.6, 0.0, 0.025))))
    assert world.object("a") is a and world.indices == {"a": 0, "c": 2}
    with pytest.raises(KeyError):
        world.object("nope")


# -- the schema gate -----------------------------------------------------------------------------------


def _validator() -> Any:
    return document._validator(REGISTRY.worlds)


TRICKY: list[Any] = [None, True, 1, 1.0, 0.5, -1e9, "", "random", [], [0.4], [0.4, 0.1], [0.4, 0.1, 0.02],
                     [True, 0, 0], {}, {"x": 1}, "x" * 200, 7, "blue", [0.1, 0.2, 0.3, 0.4, 0.5]]  # fmt: skip


@pytest.mark.parametrize("name", ["case2", "bins", "push", "stack", "disturbance", "clear-table"])
def test_the_gate_passes_exactly_what_jsonschema_passes(name: str) -> None:
    base = json.loads((ROOT / "scenarios" / f"{name}.json").read_text(encoding="utf-8"))
    gate = document._gate(REGISTRY.worlds)
    rng = random.Random(name)
    paths = _paths(base)
    docs = [base]
    for _ in range(100):
        doc = copy.deepcopy(base)
        path = rng.choice(paths[1:])
        node = doc
        for part in path[:-1]:
            node = node[part]
        if rng.random() < 0.15 and isinstance(node, dict):
            node[f"extra{rng.randrange(3)}"] = rng.choice(TRICKY)  # an unknown field
        else:
            node[path[-1]] = copy.deepcopy(rng.choice(TRICKY))
        docs.append(doc)
    for doc in docs:
        valid = not any(True for _ in _validator().iter_errors(doc))
        assert gate(doc) is valid, json.dumps(doc)[:300]


def test_an_invalid_document_still_gets_every_jsonschema_message(tmp_path: Path) -> None:
    doc = crowd(3)
    doc["world"]["objects"][1]["position"] = [0.4]
    doc["world"]["objects"][2]["size"] = 9
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc), encoding="utf-8")
    r = check_scenario(path, REGISTRY, kind="instant")
    assert [(p.node, p.path) for p in r.errors[:2]] == [
        ("o1", "world.objects[1].position"),
        ("o2", "world.objects[2].size"),
    ]
