"""A scenario fuzzer (hypothesis, as for the LTM) and a seeded corpus of bad and tricky scenario files.

Whatever a scenario file holds: checking it never raises (no internal error); every error line names
the file and a JSON path, is at most a few hundred characters and has its control characters escaped;
a valid scenario runs to an end within a bounded budget, and ends as a reached goal only when the goal
holds in the world's own final poses (every subtask's postconditions, sensed again from the world).
"""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rbt_cli.builtin import builtin_registry
from rbt_cli.errors import RbtError
from rbt_cli.runtime import RunOptions, run_scenario
from rbt_cli.scenario import check_scenario
from rbt_cli.tabletop.instant import InstantWorld

ROOT = Path(__file__).resolve().parents[2]
BASES = {name: json.loads((ROOT / "scenarios" / f"{name}.json").read_text()) for name in
         ("case1", "case2", "bins", "push", "stack", "clear-table", "knocked-off")}  # fmt: skip
MAX_LINE = 700
#: the share of the valid README tasks that must reach their goal. Measured: in instant mode every one
#: of the 87 valid tasks of the "ci" profile does; in the simulator 11 of 12 (the other: a push that
#: stays 2 cm short, "unreachable"; earlier drafts of the test drew a push stopping short of its region
#: and a pick making no progress)
INSTANT_SHARE = 0.95
SIM_SHARE = 0.75

TRICKY: list[Any] = [
    None, True, 0, -1, 1, 0.5, -0.5, 1e-9, 1e-6, 5, 1e6, 1e300, -1e300, 10**400, float("inf"), "",
    "random", "x" * 5000, "a\x00b", "\x1b[31mred\x1b[0m", "é\u202e", [], [0], [0, 0], [0, 0, 0], [1e9, 0, 0],
    [0.5, 0.0], [0.5, 0.0, 0.025, 9], {}, {"uniform": [1, 0]}, {"uniform": [0, 1]}, ["a"], "../ltm",
    "rbt:shipped",
]  # fmt: skip


def _paths(doc: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [prefix]
    if isinstance(doc, dict):
        for k, v in doc.items():
            out.extend(_paths(v, (*prefix, k)))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out.extend(_paths(v, (*prefix, i)))
    return out


def _set(doc: Any, path: tuple[Any, ...], value: Any) -> Any:
    if not path:
        return value
    node = doc
    for p in path[:-1]:
        node = node[p]
    node[path[-1]] = value
    return doc


def _delete(doc: Any, path: tuple[Any, ...]) -> Any:
    if not path:
        return doc
    node = doc
    for p in path[:-1]:
        node = node[p]
    del node[path[-1]]
    return doc


@st.composite
def scenarios(draw: st.DrawFn) -> Any:
    base = draw(st.sampled_from(sorted(BASES)))
    doc = copy.deepcopy(BASES[base])
    doc["ltm"] = str(ROOT / "ltm")
    for _ in range(draw(st.integers(1, 4))):
        paths = _paths(doc)[1:]
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        action = draw(st.sampled_from(["set", "set", "set", "delete", "extra"]))
        try:
            if action == "set":
                doc = _set(doc, path, draw(st.sampled_from(TRICKY)))
            elif action == "delete":
                doc = _delete(doc, path)
            else:  # an unknown field where a dict is
                node = doc
                for p in path[:-1]:
                    node = node[p]
                if isinstance(node, dict):
                    node[draw(st.sampled_from(["chidren", "sizee", "x\u0007", "z" * 300]))] = 1
        except (KeyError, IndexError, TypeError):
            continue
    return doc


def _write(tmp: Path, doc: Any) -> Path:
    path = tmp / "fuzz.json"
    text = json.dumps(doc, allow_nan=True) if not isinstance(doc, str) else doc
    path.write_text(text, encoding="utf-8")
    return path


def _judge(path: Path, kind: str = "instant", max_ticks: int = 3000) -> str | None:
    """Check and run the scenario at ``path``; None when it did not run (invalid, or a located error at
    run time), else how it ended: ``"goal"``, or ``"outcome/reason: message"``."""
    registry = builtin_registry()
    report = check_scenario(path, registry, kind=kind)  # never raises for a bad scenario
    for problem in report.errors:
        line = problem.render()
        assert line.startswith(str(path)), line
        assert len(line) <= MAX_LINE, line[:200]
        assert not any(ord(c) < 0x20 or ord(c) == 0x7F for c in line), line
        assert problem.path or problem.file, line
    if report.errors or report.scenario is None or report.index is None:
        return None
    sc = report.scenario
    world: Any = InstantWorld(sc.world) if kind == "instant" else registry.world_kind(kind).open(sc.world)
    try:
        result = run_scenario(sc, report.index, registry, RunOptions(max_ticks=max_ticks), world=world)
    except RbtError:
        return None  # a located error at run time (e.g. an LTM node that cannot be built): not a crash
    assert result.ticks <= max_ticks
    if result.goal_reached:
        if kind != "instant":  # run_scenario closed it; the summary holds the world's final poses
            _judge_poses(sc, result.summary())
            return "goal"
        obs = world.sense()  # the world's own poses, sensed again after the run
        dropped = {name for e in result.records for ev in e.events if ev.get("kind") == "disturbance"
                   for name in ev.get("dropped", [])}  # fmt: skip
        for spec in sc.subtasks:
            if spec.name in dropped:
                continue
            for label in spec.post:
                assert obs.conditions.get(label, False), (spec.name, label)
    for value in result.summary()["objects"].values():
        if value["position"] is not None:
            assert all(math.isfinite(v) for v in value["position"])
    if result.goal_reached:
        return "goal"
    summary = result.summary()
    return f"{summary['outcome']}/{summary['reason']}: {summary['message']}"


class Tally:
    """How the valid tasks of a fuzz test ended: ``require(share)`` fails unless at least that share of
    them reached the goal (and at least ``runs`` ran at all), naming every task that did not."""

    def __init__(self) -> None:
        self.ended: dict[str, tuple[str, str]] = {}  # the task's JSON -> (how it ended, its subtasks)
        self.invalid = 0

    def add(self, doc: Any, verdict: str | None) -> None:
        if verdict is None:
            self.invalid += 1
            return
        names = ", ".join(
            f"{s.get('template')}{s.get('bind')}" for s in doc.get("subtasks", []) if isinstance(s, dict)
        )
        self.ended[json.dumps(doc, sort_keys=True)] = (verdict, f"seed {doc['world'].get('seed')}: {names}")

    def require(self, share: float, runs: int) -> None:
        failed = [f"{how} [{task}]" for how, task in self.ended.values() if how != "goal"]
        total = len(self.ended)
        assert total >= runs, f"only {total} tasks ran ({self.invalid} invalid); the fuzzer needs {runs}"
        reached = total - len(failed)
        assert reached >= share * total, (
            f"{reached}/{total} valid tasks reached their goal, below {share:.0%}; not reached:\n"
            + "\n".join(failed)
        )


@pytest.mark.slow
@settings(
    max_examples=settings().max_examples * 3, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(doc=scenarios())
def test_no_scenario_file_crashes_hangs_or_fakes_success(tmp_path: Path, doc: Any) -> None:
    _judge(_write(tmp_path, doc))


@st.composite
def tasks(draw: st.DrawFn) -> Any:
    """Plausible tasks written from the README's names: objects of every shape and allowed size, bins,
    regions, the shipped templates, spawns, removals, moves and knocks; many are valid and run."""
    n = draw(st.integers(1, 5))
    size = st.floats(0.03, 0.07)
    objects, subtasks = [], []
    containers = [
        {"name": "bin", "position": [0.42, -0.38], "size": [0.28, 0.26, draw(st.sampled_from([0.04, 0.08]))]}
    ]
    regions = {"dock": {"low": [0.36, 0.14], "high": [0.6, 0.34]}}
    for i in range(n):
        o: dict[str, Any] = {
            "name": f"o{i}",
            "position": draw(st.sampled_from(["random", [0.4 + 0.05 * i, 0.0]])),
        }
        shape = draw(st.sampled_from(["box", "cuboid", "cylinder", "wide"]))
        if shape == "box":
            o["size"] = draw(size)
        elif shape == "cuboid":
            o["size"] = [draw(size), draw(size), draw(st.floats(0.02, 0.12))]
        elif shape == "cylinder":
            o.update(
                shape="cylinder", radius=draw(st.floats(0.015, 0.035)), height=draw(st.floats(0.02, 0.12))
            )
        else:
            o["size"] = [draw(st.floats(0.08, 0.12)), draw(st.floats(0.08, 0.12)), 0.04]
        goal = draw(st.sampled_from(["bin", "dock", "target", "on", "push"]))
        if goal == "target":
            o["target"] = [0.35 + 0.08 * i, -0.36]
            subtasks.append({"name": f"s{i}", "template": "sort_box_root", "bind": {"box": o["name"]}})
        elif goal == "on" and i > 0:
            subtasks.append({"name": f"s{i}", "template": "stack_root", "bind": {"a": o["name"], "b": "o0"}})
        elif goal == "push":
            subtasks.append(
                {"name": f"s{i}", "template": "push_into_root", "bind": {"a": o["name"], "r": "dock"}}
            )
        else:
            place = "bin" if goal != "dock" else "dock"
            subtasks.append(
                {"name": f"s{i}", "template": "put_in_root", "bind": {"a": o["name"], "c": place}}
            )
        if draw(st.booleans()) and i == n - 1:
            o["present"] = False
        subtasks[-1]["stimulus"] = {
            "kind": draw(st.sampled_from(["gripper_distance", "goal_distance", "none"]))
        }
        objects.append(o)
    disturbances = []
    for o in objects:
        if o.get("present") is False:
            disturbances.append({"at": draw(st.floats(0.0, 5.0)), "spawn": o["name"]})
    if draw(st.booleans()):
        kind = draw(st.sampled_from(["remove", "knock", "move"]))
        d: dict[str, Any] = {"at": draw(st.floats(0.0, 2.0)), kind: "o0"}
        if kind == "move":
            d["to"] = "random"
        disturbances.append(d)
    return {
        "format_version": 1, "ltm": str(ROOT / "ltm"),
        "world": {"seed": draw(st.integers(0, 50)), "region": {"low": [0.35, -0.15], "high": [0.6, 0.1]},
                  "objects": objects, "containers": containers, "regions": regions},
        "subtasks": subtasks, "disturbances": disturbances, "budget": {"ticks": 3000},
    }  # fmt: skip


@pytest.mark.slow
def test_tasks_from_the_readme_run_to_a_true_end(tmp_path: Path) -> None:
    tally = Tally()

    @settings(max_examples=settings().max_examples * 2)
    @given(doc=tasks())
    def one(doc: Any) -> None:
        tally.add(doc, _judge(_write(tmp_path, doc)))

    one()
    tally.require(INSTANT_SHARE, runs=settings().max_examples * 2 // 5)


def _judge_poses(sc: Any, summary: dict[str, Any]) -> None:
    """A reached goal in the simulator, judged from the final poses it reported, geometrically."""
    from rbt_cli.tabletop import geometry

    objects = summary["objects"]
    for spec in sc.subtasks:
        bound = dict(spec.bindings)
        a = bound.get("a") or bound.get("box")
        if a is None or not objects[a]["present"]:
            continue
        pos = objects[a]["position"]
        if "c" in bound or "r" in bound:
            place = bound.get("c") or bound["r"]
            c = sc.world.container(place)
            area = geometry.container_inner(c) if c is not None else sc.world.regions[place]
            assert geometry.inside(area, pos), (spec.name, pos)
        elif "b" in bound:
            pb = objects[bound["b"]]["position"]
            assert math.hypot(pos[0] - pb[0], pos[1] - pb[1]) < 0.05 and pos[2] > pb[2], (spec.name, pos, pb)
        else:
            t = sc.world.object(a).target
            assert math.hypot(pos[0] - t[0], pos[1] - t[1]) <= sc.world.place_tolerance + 1e-6, (
                spec.name,
                pos,
            )


@pytest.mark.sim
def test_tasks_from_the_readme_in_the_simulator_end_true(tmp_path: Path) -> None:
    tally = Tally()

    @settings(
        max_examples=40, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.filter_too_much]
    )
    @given(doc=tasks())
    def one(doc: Any) -> None:
        tally.add(doc, _judge(_write(tmp_path, doc), kind="sim", max_ticks=900))

    one()
    tally.require(SIM_SHARE, runs=8)


def _case1(**world: Any) -> dict[str, Any]:
    doc = copy.deepcopy(BASES["case1"])
    doc["ltm"] = str(ROOT / "ltm")
    doc["world"].update(world)
    return doc


def _object(doc: dict[str, Any], i: int, **fields: Any) -> dict[str, Any]:
    doc["world"]["objects"][i].update(fields)
    return doc


#: the issue's cases, each a class: the fuzzer's seeds, and each with the error it must give
CORPUS: list[tuple[str, Any, str]] = [
    ("place tolerance of 5 m", _case1(place_tolerance=5), "world.place_tolerance: 5 is greater than the"),
    ("a tick every 11 days", _case1(tick_hz=1e-6), "world.tick_hz: 1e-06 is less than the minimum of 5"),
    ("an integer beyond float range", _case1(seed=10**400), "world.seed: "),
    ("a box inside the table", _object(_case1(), 0, position=[0.5, 0.1, -0.01]), "is inside the table"),
    ("an airborne target", _object(_case1(), 0, target=[0.4, -0.38, 0.3]), "is airborne"),
    ("an unknown colour", _object(_case1(), 0, color="blu"), "did you mean 'blue'"),
    ("a name with an escape sequence", _object(_case1(), 0, name="b\x1b[2Jbox"), "world.objects[0].name"),
    ("a 5 MB string", _object(_case1(), 0, color="x" * 5_000_000), "more characters"),
    ("rbt_root as a subtask template", None, "subtasks[0]"),
    ("move without to", None, "disturbances[0]"),
    ("a scenario that is not JSON", "{not json", "fuzz.json"),
    ("an empty file", "", "fuzz.json"),
]  # fmt: skip


def _corpus_doc(name: str, doc: Any) -> Any:
    if name == "rbt_root as a subtask template":
        doc = _case1()
        doc["subtasks"][0]["template"] = "rbt_root"
    elif name == "move without to":
        doc = _case1()
        doc["disturbances"] = [{"at": 0.5, "move": "r_box"}]
    return doc


@pytest.mark.slow
@pytest.mark.parametrize(("name", "doc", "said"), CORPUS, ids=[c[0] for c in CORPUS])
def test_the_seeded_corpus_gives_located_errors(tmp_path: Path, name: str, doc: Any, said: str) -> None:
    path = _write(tmp_path, _corpus_doc(name, doc))
    _judge(path)
    lines = [p.render() for p in check_scenario(path, builtin_registry(), kind="sim").errors]
    assert lines, f"{name}: no error"
    assert any(said in line for line in lines), (name, lines)
