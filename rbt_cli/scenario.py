"""Scenario files: load, check against the scenario JSON Schema, then check the meaning, before any
physics starts. Every problem names the file, the subtask or object, and the JSON path.

A scenario names its LTM (``"ltm"``, relative to the scenario file; default: the usual LTM lookup),
the task (default ``rbt_root``), the world (objects, targets, rates, seed) and the subtasks the
Emphasizer arbitrates. See README "Scenario format".
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any, Literal

from rbt_cli.errors import Problem, ScenarioError
from rbt_cli.ltm.model import LtmIndex
from rbt_cli.ltm.template import substitute
from rbt_cli.scenario_model import Budget, Preemption, Scenario, Stimulus, SubtaskSpec
from rbt_cli.sim.layout import random_layout, reachable
from rbt_cli.tree.blackboard import Sensors
from rbt_cli.world import Disturbance, ObjectConfig, Region, Vec3, WorldConfig

SCHEMA_FILE = Path(__file__).parent / "schemas" / "scenario.schema.json"
MAX_BYTES = 10 * 1024 * 1024

COLORS: dict[str, tuple[float, float, float, float]] = {
    "red": (0.85, 0.1, 0.1, 1.0),
    "green": (0.1, 0.7, 0.15, 1.0),
    "blue": (0.1, 0.25, 0.9, 1.0),
    "yellow": (0.95, 0.85, 0.1, 1.0),
    "orange": (1.0, 0.5, 0.0, 1.0),
    "purple": (0.55, 0.2, 0.75, 1.0),
    "cyan": (0.0, 0.75, 0.8, 1.0),
    "magenta": (0.9, 0.1, 0.7, 1.0),
    "white": (0.95, 0.95, 0.95, 1.0),
    "black": (0.1, 0.1, 0.1, 1.0),
}


@cache
def scenario_schema() -> dict[str, Any]:
    data: dict[str, Any] = json.loads(SCHEMA_FILE.read_text(encoding="utf-8"))
    return data


@cache
def _validator() -> Any:
    from jsonschema import Draft202012Validator

    return Draft202012Validator(scenario_schema())


@dataclass
class ScenarioReport:
    """The result of checking a scenario (never raises for a bad scenario)."""

    path: str
    scenario: Scenario | None
    index: LtmIndex | None
    errors: list[Problem] = field(default_factory=list)
    warnings: list[Problem] = field(default_factory=list)

    @property
    def valid(self) -> bool:
        return not self.errors


def _json_path(parts: Any) -> str:
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out


def _strict_load(path: Path) -> tuple[Any, list[Problem]]:
    """Read and parse strictly, with the LTM's own file-safety and JSON rules."""
    from rbt_cli.ltm.jsontext import parse_document
    from rbt_cli.ltm.source import read_regular_file

    doc = read_regular_file(path, str(path), max_bytes=MAX_BYTES)
    if doc.data is None:
        return None, [doc.problem] if doc.problem else [Problem(str(path), message="cannot be read")]
    parsed = parse_document(str(path), doc.data)
    return parsed.value, list(parsed.problems)


def check_scenario(
    path: str | Path,
    *,
    seed: int | None = None,
    ltm_override: str | Path | None = None,
    plugins: Sequence[str] = (),
) -> ScenarioReport:
    """Check a scenario file and its LTM, and compile its task and subtasks against the leaf registry
    (built-ins, entry-point plugins and ``plugins`` modules). Runs nothing."""
    path = Path(path)
    shown = str(path)
    report = ScenarioReport(shown, None, None)
    data, problems = _strict_load(path)
    if problems:
        report.errors.extend(problems)
        return report
    errs = sorted(_validator().iter_errors(data), key=lambda e: (_json_path(e.absolute_path), e.message))
    for e in errs:
        report.errors.append(
            Problem(
                shown, _node_of(data, list(e.absolute_path)), _json_path(e.absolute_path), _schema_message(e)
            )
        )
    if report.errors:
        return report
    b = _Builder(shown, path, data, seed, ltm_override)
    scenario = b.build()
    report.errors.extend(b.errors)
    report.warnings.extend(b.warnings)
    report.index = b.index
    if not report.errors and scenario is not None and b.index is not None:
        report.errors.extend(_dry_compile(scenario, b.index, plugins))
    if not report.errors:
        report.scenario = scenario
    report.errors.sort()
    return report


def _dry_compile(scenario: Scenario, index: LtmIndex, plugins: Sequence[str]) -> list[Problem]:
    """Compile the task and every subtask against the leaf registry (with the instant world: no
    physics), so an unknown action, condition or priority function is found before anything runs."""
    from rbt_cli.errors import RbtError
    from rbt_cli.instant import InstantWorld
    from rbt_cli.tree.rbt import Rbt, make_registry

    shown = str(scenario.path)
    try:
        # plugins first: they may add actions, conditions, priority functions and stimuli
        registry = make_registry(scenario.preemption, scenario.priority, plugins, where=shown)
        problems = []
        for i, st in enumerate(scenario.subtasks):
            if st.stimulus.kind not in registry.stimuli:
                known = ", ".join(sorted(registry.stimuli))
                message = f"unknown stimulus '{st.stimulus.kind}' (known: {known})"
                problems.append(Problem(shown, st.name, f"subtasks[{i}].stimulus.kind", message))
        if problems:
            return problems
        world = InstantWorld(scenario.world)
        Rbt(index, scenario.task, scenario.subtasks, world, mode="instant", registry=registry,
            preemption=scenario.preemption, priority=scenario.priority)  # fmt: skip
    except RbtError as e:
        return list(e.problems)
    return []


def load_scenario(
    path: str | Path,
    *,
    seed: int | None = None,
    ltm_override: str | Path | None = None,
    plugins: Sequence[str] = (),
) -> tuple[Scenario, LtmIndex]:
    """Load and check a scenario; raise ScenarioError (or LtmError) with every problem."""
    report = check_scenario(path, seed=seed, ltm_override=ltm_override, plugins=plugins)
    if report.errors or report.scenario is None or report.index is None:
        raise ScenarioError(report.errors or [Problem(str(path), message="invalid scenario")])
    return report.scenario, report.index


def _node_of(data: Any, parts: list[Any]) -> str:
    """The named thing a JSON path is inside: a subtask or object name, else ''."""
    if len(parts) >= 2 and parts[0] == "subtasks" and isinstance(parts[1], int):
        item = data.get("subtasks", [])[parts[1]] if isinstance(data, dict) else None
        return str(item.get("name", f"#{parts[1]}")) if isinstance(item, dict) else f"#{parts[1]}"
    if len(parts) >= 3 and parts[:2] == ["world", "objects"] and isinstance(parts[2], int):
        objs = data.get("world", {}).get("objects", [])
        item = objs[parts[2]] if parts[2] < len(objs) else None
        return str(item.get("name", f"#{parts[2]}")) if isinstance(item, dict) else f"#{parts[2]}"
    return ""


def _schema_message(e: Any) -> str:
    if e.validator == "additionalProperties":
        import difflib
        import re

        extra = re.findall(r"'([^']+)'", e.message)
        allowed = list(e.schema.get("properties", {}))
        msgs = []
        for x in extra:
            if x in allowed:
                continue
            close = difflib.get_close_matches(x, allowed, n=1)
            msgs.append(f"unknown field '{x}'" + (f" (did you mean '{close[0]}'?)" if close else ""))
        return "; ".join(msgs) or str(e.message)
    if e.validator == "required":
        return str(e.message).replace("is a required property", "is required")
    return str(e.message)


def _vec3(v: Any) -> Vec3:
    return (float(v[0]), float(v[1]), float(v[2]))


def _rgba(v: Any) -> tuple[float, float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]), float(v[3]) if len(v) > 3 else 1.0)


class _Builder:
    """Turns checked-against-schema JSON into a :class:`Scenario`, collecting every semantic problem."""

    def __init__(
        self, shown: str, path: Path, data: dict[str, Any], seed: int | None, ltm: str | Path | None
    ):
        self.shown, self.path, self.data = shown, path, data
        self.seed_override, self.ltm_override = seed, ltm
        self.errors: list[Problem] = []
        self.warnings: list[Problem] = []
        self.index: LtmIndex | None = None

    def err(self, node: str, where: str, message: str) -> None:
        self.errors.append(Problem(self.shown, node, where, message))

    # -- ltm ----------------------------------------------------------------------------------------
    def _ltm_path(self) -> Path:
        from rbt_cli.commands._common import default_ltm

        if self.ltm_override is not None:
            return Path(self.ltm_override)
        if "ltm" in self.data:
            return (
                (self.path.parent / self.data["ltm"]).resolve()
                if not Path(self.data["ltm"]).is_absolute()
                else Path(self.data["ltm"])
            )
        return default_ltm(None)

    def _load_ltm(self, ltm: Path) -> LtmIndex | None:
        from rbt_cli.ltm.loader import check_ltm

        if not ltm.exists():
            self.err("", "ltm", f"the LTM '{ltm}' does not exist")
            return None
        rep = check_ltm(ltm)
        if rep.errors or rep.index is None:
            self.err(
                "", "ltm", f"the LTM '{ltm}' is invalid ({len(rep.errors)} errors; run: rbt validate {ltm})"
            )
            self.errors.extend(rep.errors)
            return None
        return rep.index

    # -- world --------------------------------------------------------------------------------------
    def _world(self) -> WorldConfig:
        w = self.data.get("world", {})
        seed = self.seed_override if self.seed_override is not None else int(w.get("seed", 0))
        base = _vec3(w.get("robot", {}).get("base", [0.0, 0.0, 0.0]))
        table_h = float(w.get("table_height", 0.0))
        objects: list[ObjectConfig] = []
        randoms: list[int] = []
        raw = w.get("objects", [])
        for i, o in enumerate(raw):
            if o.get("position") == "random":
                randoms.append(i)
        drawn: list[tuple[float, float, float]] = []
        if randoms:
            region = w.get("region")
            if region is None:
                self.err("", "world.region", 'objects with "position": "random" need a world.region')
            else:
                reg = Region((region["low"][0], region["low"][1]), (region["high"][0], region["high"][1]))
                names = [raw[i]["name"] for i in randoms]
                try:
                    poses = random_layout(reg, names, seed, base=base, table_height=table_h)
                except ValueError as e:
                    self.err("", "world.region", f"cannot place {len(names)} boxes in the region: {e}")
                else:
                    drawn = [poses[n].position for n in names]
        names_seen: dict[str, int] = {}
        for i, o in enumerate(raw):
            name = o["name"]
            where = f"world.objects[{i}]"
            if name in names_seen:
                self.err(
                    name,
                    f"{where}.name",
                    f"object name '{name}' is already used by world.objects[{names_seen[name]}]",
                )
            names_seen.setdefault(name, i)
            size = float(o.get("size", 0.05))
            pos = drawn[randoms.index(i)] if i in randoms and drawn else o["position"]
            if pos == "random":
                pos = (0.0, 0.0, table_h + size / 2)
            color = o.get("color", "white")
            rgba = COLORS[color] if isinstance(color, str) else _rgba(color)
            objects.append(
                ObjectConfig(name, rgba, _vec3(pos), _vec3(o["target"]), float(o.get("yaw", 0.0)), size)
            )
        cfg = WorldConfig(
            objects=tuple(objects),
            robot_base=base,
            gripper_start=_vec3(w.get("gripper_start", [0.3, 0.0, table_h + 0.45])),
            physics_hz=float(w.get("physics_hz", 240.0)),
            tick_hz=float(w.get("tick_hz", 30.0)),
            seed=seed,
            table_height=table_h,
            place_tolerance=float(w.get("place_tolerance", 0.02)),
            skill_timeout_s=float(w.get("skill_timeout_s", 20.0)),
        )
        self._check_world(cfg)
        return cfg

    def _check_world(self, cfg: WorldConfig) -> None:
        ratio = cfg.physics_hz / cfg.tick_hz
        if ratio < 1 or abs(ratio - round(ratio)) > 1e-9:  # one tick is a whole number of physics steps
            message = f"physics_hz / tick_hz must be a whole number >= 1, got {ratio:g}"
            self.err("", "world.tick_hz", f"{message} ({cfg.physics_hz:g} / {cfg.tick_hz:g} Hz)")
        if not reachable(cfg.gripper_start, cfg.robot_base):
            where = f"from its base at {_fmt(cfg.robot_base)}"
            self.err(
                "", "world.gripper_start", f"{_fmt(cfg.gripper_start)} is beyond the Panda's reach {where}"
            )
        objs = cfg.objects
        for i, o in enumerate(objs):
            for field_name, p in (("position", o.position), ("target", o.target)):
                if not all(math.isfinite(v) for v in p):
                    self.err(o.name, f"world.objects[{i}].{field_name}", "is not a finite [x, y, z]")
                elif not reachable(p, cfg.robot_base):
                    self.err(
                        o.name,
                        f"world.objects[{i}].{field_name}",
                        f"{_fmt(p)} is beyond the Panda's reach from its base at {_fmt(cfg.robot_base)}",
                    )
            for j in range(i):
                q = objs[j]
                gap = (o.size + q.size) / 2 * math.sqrt(2)
                if (
                    math.dist(o.position[:2], q.position[:2]) < gap
                    and abs(o.position[2] - q.position[2]) < (o.size + q.size) / 2
                ):
                    self.err(
                        o.name, f"world.objects[{i}].position", f"overlaps '{q.name}' at {_fmt(q.position)}"
                    )
                if math.dist(o.target, q.target) < (o.size + q.size) / 2:
                    self.err(
                        o.name,
                        f"world.objects[{i}].target",
                        f"shares its target with '{q.name}' ({_fmt(q.target)}); each box needs its own spot",
                    )

    # -- subtasks -----------------------------------------------------------------------------------
    def _subtasks(self, index: LtmIndex | None, cfg: WorldConfig) -> tuple[SubtaskSpec, ...]:
        from rbt_cli.tree.instantiate import Instantiator

        raw = self.data["subtasks"]
        names = set(cfg.names)
        keys = Sensors(cfg.names).condition_keys
        inst = Instantiator(index) if index is not None else None
        out: list[SubtaskSpec] = []
        seen: dict[str, int] = {}
        for i, s in enumerate(raw):
            name = s["name"]
            where = f"subtasks[{i}]"
            if name in seen:
                self.err(
                    name, f"{where}.name", f"subtask name '{name}' is already used by subtasks[{seen[name]}]"
                )
            seen.setdefault(name, i)
            template = s["template"]
            bindings = {k: str(v) for k, v in s.get("bind", {}).items()}
            post_default: list[str] = []
            template_ok = inst is not None and template in index.nodes  # type: ignore[union-attr]
            if inst is not None:
                if template not in index.nodes:  # type: ignore[union-attr]
                    import difflib

                    close = difflib.get_close_matches(template, list(index.nodes), n=1)  # type: ignore[union-attr]
                    self.err(
                        name,
                        f"{where}.template",
                        f"no template '{template}' in the LTM"
                        + (f" (did you mean '{close[0]}'?)" if close else ""),
                    )
                else:
                    params = inst.parameters(template)
                    for p in params:
                        if p not in bindings:
                            self.err(
                                name, f"{where}.bind", f"template '{template}' needs a binding for {{{p}}}"
                            )
                    for k in bindings:
                        if k not in params:
                            self.err(
                                name, f"{where}.bind.{k}", f"template '{template}' has no placeholder {{{k}}}"
                            )
                    root = index.nodes[template]  # type: ignore[union-attr]
                    try:
                        post_default = [substitute(lbl, bindings) for group in root.post for lbl in group]
                    except KeyError:
                        post_default = []
            pre = list(s.get("pre", []))
            post = list(s.get("post", post_default))
            if not post and template_ok:  # an unknown template is reported already; no follow-on error
                self.err(
                    name,
                    f"{where}.post",
                    "a subtask needs postconditions (none given, and its template root has no goals)",
                )
            for field_name, labels in (("pre", pre), ("post", post)):
                for j, lbl in enumerate(labels):
                    if lbl not in keys:
                        import difflib

                        close = difflib.get_close_matches(lbl, sorted(keys), n=1)
                        self.err(
                            name,
                            f"{where}.{field_name}[{j}]",
                            f"'{lbl}' is not a sensed condition"
                            + (
                                f" (did you mean '{close[0]}'?)"
                                if close
                                else f" (known: {', '.join(sorted(keys))})"
                            ),
                        )
            st = s.get("stimulus", {})
            default_obj = next(iter(bindings.values()), "") if len(bindings) == 1 else ""
            obj = st.get("object", default_obj)
            kind = st.get("kind", "gripper_distance")
            if kind == "gripper_distance" and obj not in names:
                self.err(
                    name,
                    f"{where}.stimulus.object",
                    f"no object '{obj}' in the world"
                    if obj
                    else "the stimulus needs an object (the template has several bindings)",
                )
            tmin, tmax = float(st.get("theta_min", 0.05)), float(st.get("theta_max", 1.0))
            if not tmin < tmax:
                self.err(
                    name, f"{where}.stimulus", f"theta_min ({tmin:g}) must be below theta_max ({tmax:g})"
                )
            out.append(
                SubtaskSpec(
                    name,
                    template,
                    tuple(bindings.items()),
                    tuple(pre),
                    tuple(post),
                    Stimulus(kind, obj, tmin, tmax),
                    int(s.get("retries", 0)),
                )
            )
        return tuple(out)

    def _disturbances(self, cfg: WorldConfig) -> tuple[Disturbance, ...]:
        names = set(cfg.names)
        keys = Sensors(cfg.names).condition_keys
        out = []
        for i, d in enumerate(self.data.get("disturbances", [])):
            where = f"disturbances[{i}]"
            kind = "move" if "move" in d else "knock"
            obj = d[kind]
            if obj not in names:
                self.err("", f"{where}.{kind}", f"no object '{obj}' in the world")
            if "when" in d and d["when"] not in keys:
                self.err("", f"{where}.when", f"'{d['when']}' is not a sensed condition")
            to = _vec3(d["to"]) if "to" in d else None
            if to is not None and not reachable(to, cfg.robot_base):
                self.warnings.append(
                    Problem(self.shown, "", f"{where}.to", f"{_fmt(to)} is beyond the Panda's reach")
                )
            action: Literal["move", "knock"] = "move" if kind == "move" else "knock"
            delay = float(d.get("delay", 0.0))
            out.append(Disturbance(action, obj, to, d.get("at"), d.get("when"), delay, d.get("label", "")))
        return tuple(out)

    def build(self) -> Scenario | None:
        ltm = self._ltm_path()
        self.index = self._load_ltm(ltm)
        task = self.data.get("task", "rbt_root")
        if self.index is not None and task not in self.index.nodes:
            self.err("", "task", f"no task '{task}' in the LTM '{ltm}'")
        cfg = self._world()
        subtasks = self._subtasks(self.index, cfg)
        disturbances = self._disturbances(cfg)
        pre = self.data.get("preemption", {})
        budget = self.data.get("budget", {})
        return Scenario(
            path=self.path,
            name=self.data.get("name", self.path.stem),
            ltm=ltm,
            task=task,
            world=cfg,
            subtasks=subtasks,
            priority=self.data.get("priority", {}).get("function", "eps"),
            preemption=Preemption(
                pre.get("policy", "hysteresis"),
                float(pre.get("margin", 0.1)),
                bool(pre.get("while_holding", False)),
            ),
            budget=Budget(int(budget.get("ticks", 20_000)), float(budget.get("sim_time_s", 600.0))),
            disturbances=disturbances,
            description=self.data.get("description", ""),
        )


def _fmt(p: tuple[float, ...]) -> str:
    return "[" + ", ".join(f"{v:.3f}" for v in p) + "]"
