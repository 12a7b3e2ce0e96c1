"""A scenario's ``subtasks`` and ``disturbances``: templates, bindings, conditions and stimuli checked
against the LTM and against what the world senses (its vocabulary), every problem located."""

from __future__ import annotations

import collections
import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from collections.abc import Set as AbstractSet
from typing import Any

import numpy as np

from rbt_cli.errors import Problem
from rbt_cli.ltm.model import ActionRef, LtmIndex
from rbt_cli.ltm.syntax import did_you_mean
from rbt_cli.ltm.template import compile_pattern, substitute
from rbt_cli.scenario import random_draws
from rbt_cli.scenario.world import floor_under, resting_problem, spawn_overlaps
from rbt_cli.tree.registry import SensedKind
from rbt_cli.tree.spec import SLOT_LABEL, Stimulus, SubtaskSpec
from rbt_cli.worlds import geometry, tabletop
from rbt_cli.worlds.base import Disturbance, Region, Vec3, Vocabulary, WorldConfig

Senses = Callable[[SensedKind, str], bool]
#: What a person does to the scene (SPEC §5): exactly one of these per disturbance.
DISTURBANCES = ("move", "knock", "spawn", "remove")
#: Up to this many labels, an unknown one's message lists them all; beyond, the patterns and the names.
MAX_LISTED = 12


def listed(names: Sequence[str]) -> str:
    shown = ", ".join(names[:MAX_LISTED])
    return shown + (f" and {len(names) - MAX_LISTED} more" if len(names) > MAX_LISTED else "")


def known_labels(keys: AbstractSet[str], patterns: Sequence[str], vocabulary: Vocabulary) -> str:
    """`` (known: ...)``: every label when there are few, else the patterns and what they may name."""
    if len(keys) <= MAX_LISTED:
        return f" (known: {', '.join(sorted(keys))})"
    parts = [f"sensed: {', '.join(patterns)}"] if patterns else []
    places = set(vocabulary.places)
    containers = [c for c in vocabulary.places if c not in vocabulary.regions]
    for title, names in (
        ("objects", list(vocabulary.objects)),
        ("containers", containers),
        ("regions", [r for r in vocabulary.regions if r in places]),
    ):
        if names:
            parts.append(f"{title}: {listed(names)}")
    return f" ({'; '.join(parts)})"


def holds_slot(index: LtmIndex, task: str) -> bool:
    """Whether ``task``'s tree holds the ``A(execute subtree)`` slot that subtasks are loaded into."""
    seen: set[str] = set()
    todo = [task]
    while todo:
        name = todo.pop()
        if name in seen or name not in index.nodes:
            continue
        seen.add(name)
        for child in index.nodes[name].children:
            if isinstance(child, ActionRef):
                if child.label == SLOT_LABEL:
                    return True
            else:
                todo.append(child.name)
    return False


def _near_misses(label: str, keys: AbstractSet[str]) -> str:
    """A "did you mean" among ``keys``; among those sharing a word with ``label`` when there are many (a
    scene of N objects has N² pair labels: difflib over a million would take minutes)."""
    if len(keys) <= MAX_SUGGESTED:
        return did_you_mean(label, sorted(keys))
    words = set(label.split(" "))
    return did_you_mean(
        label, sorted(k for k in itertools.islice(keys, MAX_SCANNED) if words & set(k.split(" ")))
    )


#: up to how many labels a "did you mean" compares with all of them, and how many it scans at most
MAX_SUGGESTED = 2000
MAX_SCANNED = 200_000


def _not_sensed(
    label: str, keys: AbstractSet[str], patterns: Sequence[str] = (), vocabulary: Vocabulary | None = None
) -> str:
    hint = _near_misses(label, keys)
    if not hint:
        hint = (
            known_labels(keys, patterns, vocabulary)
            if vocabulary is not None
            else f" (known: {', '.join(sorted(keys))})"
        )
    return f"'{label}' is not a sensed condition" + hint


def condition_problem(label: str, world: WorldConfig) -> str | None:
    """What is wrong with condition ``label`` in ``world`` beyond not being sensed, if anything: an
    object on itself, ``{a} placed`` of an object without a target."""
    names = world.names
    m = compile_pattern(tabletop.ON).match(label)
    if m is not None and m.group("a") == m.group("b") and m.group("a") in names:
        return f"'{label}': an object cannot be on itself"
    m = compile_pattern(tabletop.PLACED).match(label)
    if m is not None and m.group("a") in names:
        a = m.group("a")
        if world.object(a).target is None:
            return f"'{label}': '{a}' has no target (give world.objects[{names.index(a)}].target)"
    return None


def first_object(bindings: Mapping[str, str], objects: Sequence[str]) -> str:
    """The subtask's first bound object: the first binding that names an object (else the first
    binding, else '')."""
    known = set(objects)
    values = list(bindings.values())
    return next((v for v in values if v in known), values[0] if values else "")


class _Subtasks:
    """Checks one subtask after another; ``errors`` collects every problem, located."""

    def __init__(
        self,
        shown: str,
        index: LtmIndex | None,
        vocabulary: Vocabulary,
        senses: Senses,
        world: WorldConfig | None,
        patterns: Mapping[str, Sequence[str]],
        task: str = "rbt_root",
    ) -> None:
        from rbt_cli.tree.instantiate import Instantiator

        self.shown, self.index, self.vocabulary, self.senses = shown, index, vocabulary, senses
        self.world, self.patterns, self.task = world, patterns, task
        self.inst = Instantiator(index) if index is not None else None
        self.errors: list[Problem] = []
        self.seen: dict[str, int] = {}

    def err(self, node: str, where: str, message: str) -> None:
        self.errors.append(Problem(self.shown, node, where, message))

    def template_goals(
        self, name: str, where: str, template: str, bindings: dict[str, str]
    ) -> list[str] | None:
        """The template root's goals, bound (the default ``post``); None when the template is unknown."""
        index, inst = self.index, self.inst
        if index is None or inst is None:
            return None
        if template not in index.nodes:
            self.err(
                name,
                f"{where}.template",
                f"no template '{template}' in the LTM{did_you_mean(template, list(index.nodes))}",
            )
            return None
        if template not in index.roots:  # an inner node: its goals are a step's, not the subtask's
            roots = [r for r in index.roots if r != self.task]
            self.err(
                name, f"{where}.template",
                f"'{template}' is not a task of the LTM (a template is a root: {', '.join(roots)})",
            )  # fmt: skip
            return None
        if template == self.task and holds_slot(index, template):
            message = (
                f"'{template}' is the scenario's task itself (it holds the slot subtasks are loaded into)"
            )
            self.err(name, f"{where}.template", message)
            return None
        params = inst.parameters(template)
        for p in params:
            if p not in bindings:
                self.err(name, f"{where}.bind", f"template '{template}' needs a binding for {{{p}}}")
        for k in bindings:
            if k not in params:
                self.err(name, f"{where}.bind.{k}", f"template '{template}' has no placeholder {{{k}}}")
        try:
            return [substitute(lbl, bindings) for group in index.nodes[template].post for lbl in group]
        except KeyError:  # an unbound placeholder, reported above
            return []

    def stimulus(
        self, name: str, where: str, st: dict[str, Any], bindings: dict[str, str], post: Sequence[str]
    ) -> Stimulus:
        obj = st.get("object", first_object(bindings, self.vocabulary.objects))
        kind = st.get("kind", "gripper_distance")
        if kind in ("gripper_distance", "goal_distance") and obj not in self.vocabulary.objects:
            message = (
                f"no object '{obj}' in the world" if obj else "the stimulus needs an object (none bound)"
            )
            self.err(name, f"{where}.stimulus.object", message)
        key = st.get("key", "")
        if kind == "value" and not key:
            self.err(
                name, f"{where}.stimulus", "the 'value' stimulus needs a key: the name of a sensed value"
            )
        elif key and kind != "value":
            self.err(name, f"{where}.stimulus.key", f"only the 'value' stimulus reads a key, not '{kind}'")
        elif key and not self.senses("value", key):
            values = self.vocabulary.values
            hint = _near_misses(key, values) or known_labels(
                values, self.patterns.get("value", ()), self.vocabulary
            )
            self.err(name, f"{where}.stimulus.key", f"'{key}' is not a sensed value{hint}")
        if kind == "goal_distance" and not key and obj in self.vocabulary.objects:
            key = next((v for v in (tabletop.goal_value(lbl, obj) for lbl in post) if v is not None), "")
            if not key:
                wants = f"'{obj} placed', '{obj} on B' or '{obj} in C'"
                message = f"goal_distance needs a postcondition about '{obj}': {wants}"
                self.err(name, f"{where}.stimulus", message)
        tmin, tmax = float(st.get("theta_min", 0.05)), float(st.get("theta_max", 1.0))
        if not tmin < tmax:
            self.err(name, f"{where}.stimulus", f"theta_min ({tmin:g}) must be below theta_max ({tmax:g})")
        return Stimulus(kind, obj, tmin, tmax, key)

    def subtask(self, i: int, s: dict[str, Any]) -> SubtaskSpec:
        name, where = s["name"], f"subtasks[{i}]"
        if name in self.seen:
            self.err(
                name, f"{where}.name", f"subtask name '{name}' is already used by subtasks[{self.seen[name]}]"
            )
        self.seen.setdefault(name, i)
        template = s["template"]
        bindings = {k: str(v) for k, v in s.get("bind", {}).items()}
        goals = self.template_goals(name, where, template, bindings)
        pre = list(s.get("pre", []))
        post = list(s.get("post", goals or []))
        if not post and goals is not None:  # an unknown template is reported already; no follow-on error
            message = "a subtask needs postconditions (none given, and its template root has no goals)"
            self.err(name, f"{where}.post", message)
        for field_name, labels in (("pre", pre), ("post", post)):
            for j, lbl in enumerate(labels):
                problem = condition_problem(lbl, self.world) if self.world is not None else None
                if problem is None and not self.senses("condition", lbl):
                    known = self.vocabulary.conditions
                    problem = _not_sensed(lbl, known, self.patterns.get("condition", ()), self.vocabulary)
                if problem is not None:
                    self.err(name, f"{where}.{field_name}[{j}]", problem)
        stimulus = self.stimulus(name, where, s.get("stimulus", {}), bindings, post)
        retries = int(s.get("retries", 0))
        return SubtaskSpec(
            name, template, tuple(bindings.items()), tuple(pre), tuple(post), stimulus, retries
        )


def parse_subtasks(
    shown: str,
    raw: list[dict[str, Any]],
    index: LtmIndex | None,
    vocabulary: Vocabulary,
    senses: Senses,
    *,
    world: WorldConfig | None = None,
    patterns: Mapping[str, Sequence[str]] | None = None,
    task: str = "rbt_root",
) -> tuple[tuple[SubtaskSpec, ...], list[Problem]]:
    """The subtasks of a schema-valid ``subtasks`` array, and every problem found. ``senses(kind,
    label)``: whether a condition or value is sensed (by the world or a plugin). ``patterns``: the
    sensed condition and value patterns, by kind, for the message of an unknown label among many.
    ``task``: the scenario's task (a template must be another root of the LTM).

    A ``goal_distance`` stimulus gets its ``key`` here: the value that says how far its object is from
    the first of the subtask's postconditions about it (:func:`rbt_cli.worlds.tabletop.goal_value`)."""
    checker = _Subtasks(shown, index, vocabulary, senses, world, patterns or {}, task)
    specs = tuple(checker.subtask(i, s) for i, s in enumerate(raw))
    return specs, checker.errors


def parse_disturbances(
    shown: str,
    raw: list[dict[str, Any]],
    vocabulary: Vocabulary,
    senses: Senses,
    *,
    world: WorldConfig,
    region: Region | None = None,
    accept: Callable[[WorldConfig, Vec3], bool] | None = None,
) -> tuple[tuple[Disturbance, ...], list[Problem]]:
    """The disturbances of a schema-valid ``disturbances`` array, and every problem found.

    ``{"uniform": [low, high]}`` times (``at``, ``delay``) and ``"to": "random"`` points are drawn from
    the seed of ``world`` (its resolved seed: the scenario's or ``--seed``), in a stream of each
    disturbance's own (:mod:`rbt_cli.scenario.random_draws`). A random point lies in ``region`` on the
    table (``world.table_height`` + the object's size / 2), 0.1 m from every object's initial position
    in ``world`` and every target, where ``accept(world, point)`` holds (the world kind's, if any).
    """
    errors: list[Problem] = []
    names = set(vocabulary.objects)
    absent = {o.name for o in world.objects if not o.present}
    spawned = {d["spawn"] for d in raw if "spawn" in d}
    spawns = collections.Counter(d["spawn"] for d in raw if "spawn" in d)
    out = []
    for i, d in enumerate(raw):
        where = f"disturbances[{i}]"
        kind = next(k for k in DISTURBANCES if k in d)
        obj = d[kind]
        err = _located(shown, where, errors, obj)
        if obj not in names:
            err(kind, f"no object '{obj}' in the world")
        elif kind == "spawn" and obj not in absent:
            err(kind, f"'{obj}' is in the scene from the start (a spawned object has \"present\": false)")
        elif kind != "spawn" and obj in absent and obj not in spawned:
            err(kind, f"'{obj}' never appears: it is not present and no disturbance spawns it")
        if kind == "move" and "to" not in d:
            err(kind, "a move needs a 'to': where the object goes")
        if kind == "remove" and "to" in d:
            err("to", "a remove takes no 'to': the object leaves the scene")
        if "when" in d and not senses("condition", d["when"]):
            err("when", f"'{d['when']}' is not a sensed condition")
        if "at" in d and "when" in d:
            err(
                "when",
                "give 'at' (a sim time) or 'when' (a condition, with an optional 'delay'), not both: "
                "the disturbance would fire at 'at' whatever 'when' says",
            )
        elif "delay" in d and "when" not in d:
            err("delay", "'delay' counts from when 'when' first holds: with 'at', add it to 'at' instead")
        when = d.get("when")
        if kind == "spawn" and when is not None and obj in when.split(" ") and spawns.get(obj, 0) == 1:
            err(
                "when",
                f"spawns '{obj}' when '{when}' first holds, but '{obj}' is not in the scene until this "
                f"spawn: '{when}' can never hold, and the run would idle until its budget runs out (give "
                f"'at' a time, or a 'when' about other objects)",
            )
        draws = _Draws(shown, where, world, i, errors)
        at = draws.seconds("at", d.get("at"))
        delay = draws.seconds("delay", d.get("delay", 0.0))
        if (
            kind in ("move", "knock")
            and when == tabletop.picked(obj)
            and not (delay is not None and delay > 0)
        ):
            err(
                "when",
                f"{kind}s '{obj}' while it is held ('{when}'): a person cannot take an object out of "
                f"the hand here, and the instant world never senses it picked; disturb it at rest instead "
                f"(e.g. 'when': '{obj} placed' or an object 'in' a place, 'at' a time, or a 'delay' after "
                f"the grasp)",
            )
        to: Vec3 | None = None
        if d.get("to") == "random":
            to = draws.point(kind, obj, region, accept)
        elif "to" in d:
            to = (float(d["to"][0]), float(d["to"][1]), float(d["to"][2]))
        out.append(
            Disturbance(kind, obj, to, at, d.get("when"), 0.0 if delay is None else delay, d.get("label", ""))
        )
    return tuple(out), errors


def _located(shown: str, where: str, errors: list[Problem], node: str = "") -> Callable[[str, str], None]:
    def err(field_name: str, message: str) -> None:
        errors.append(Problem(shown, node, f"{where}.{field_name}", message))

    return err


class _Draws:
    """The random parts of one disturbance, drawn in a fixed order (``at``, ``delay``, ``to``) from its
    own stream, made when first needed; problems go to ``errors``, located."""

    def __init__(self, shown: str, where: str, world: WorldConfig, index: int, errors: list[Problem]) -> None:
        self.shown, self.where, self.world, self.index, self.errors = shown, where, world, index, errors
        self._rng: np.random.Generator | None = None

    def err(self, field_name: str, message: str) -> None:
        self.errors.append(Problem(self.shown, "", f"{self.where}.{field_name}", message))

    def rng(self, field_name: str) -> np.random.Generator | None:
        if self._rng is None:
            try:
                self._rng = random_draws.disturbance_rng(self.world.seed, self.index)
            except (TypeError, ValueError):
                self.err(
                    field_name, f"cannot draw from the seed {self.world.seed!r}: it must be an integer >= 0"
                )
        return self._rng

    def seconds(self, field_name: str, spec: Any) -> float | None:
        if spec is None:
            return None
        if not random_draws.is_uniform(spec):
            return float(spec)
        problem = random_draws.uniform_problem(spec)
        if problem is not None:
            self.err(field_name, problem)
            return None
        rng = self.rng(field_name)
        return random_draws.draw_seconds(rng, spec) if rng is not None else None

    def point(
        self, kind: str, obj: str, region: Region | None, accept: Callable[[WorldConfig, Vec3], bool] | None
    ) -> Vec3 | None:
        if region is None:
            self.err("to", '"to": "random" needs a world.region to draw the point in')
            return None
        rng = self.rng("to")
        if rng is None:
            return None
        world = self.world
        height = next((o.height for o in world.objects if o.name == obj), 0.05)
        avoid = [(p[0], p[1]) for o in world.objects for p in (o.position, o.target) if p is not None]
        z = world.table_height + height / 2
        inside = (lambda p: accept(world, p)) if accept is not None else None
        try:
            return random_draws.draw_point(rng, region, z, avoid, inside)
        except ValueError as e:
            self.err("to", f"cannot draw a random point for {kind} '{obj}': {e}")
            return None


def initially(world: WorldConfig, labels: AbstractSet[str]) -> dict[str, bool]:
    """Which of ``labels`` hold in the initial scene: every object at rest where it starts, nothing held
    (sensed as the worlds sense them, :class:`rbt_cli.worlds.tabletop.Senses`)."""
    senses = tabletop.Senses(world)
    senses.focus(labels, frozenset())
    states = {o.name: tabletop.BodyState(o.position, present=o.present) for o in world.objects}
    cond, _ = senses.sense(states, world.gripper_start, None)
    return {lbl: cond.get(lbl, False) for lbl in labels}


def goal_problems(
    shown: str,
    subtasks: Sequence[SubtaskSpec],
    disturbances: Sequence[Disturbance],
    world: WorldConfig,
    sim_time_s: float,
) -> tuple[list[Problem], list[Problem]]:
    """``(errors, warnings)`` of goals that can never all be reached: preconditions in a cycle (error);
    a precondition that no subtask's postcondition, no disturbance and no initial state makes true
    (warning); an object bound to two goals that cannot both hold (error); a subtask binding an object
    that is never present (error); a timed disturbance after the sim-time budget (warning). Also: two
    objects on one top, ``on`` goals in a cycle of any length, ``a placed`` on the table with ``a on b``
    (errors); a spawn onto another object's start (an error, a warning when a subtask moves that object
    away); a ``remove`` of what a remaining subtask's precondition needs (warning; a remove never counts
    as making a precondition true); a disturbance keyed on ``X picked`` (warning: instant mode never
    senses it)."""
    errors: list[Problem] = []
    warnings: list[Problem] = []
    names = set(world.names)
    spawned = {d.object for d in disturbances if d.kind == "spawn"}
    touched = {d.object for d in disturbances if d.kind != "remove"}  # a remove only takes away
    absent = {o.name for o in world.objects if not o.present}
    for i, st in enumerate(subtasks):
        for key, value in st.bindings:
            if value in absent and value not in spawned:
                message = (
                    f"'{value}' never appears: it is \"present\": false and no disturbance spawns it (add a "
                    f'spawn disturbance, or drop "present": false)'
                )
                errors.append(Problem(shown, st.name, f"subtasks[{i}].bind.{key}", message))
    moves = _movers(subtasks, world)
    problems, said = spawn_overlaps(shown, world, disturbances, moves)
    errors.extend(problems)
    warnings.extend(said)
    if any(not st.post for st in subtasks):  # a template not known (reported): what it makes true is not
        subtasks = ()  # known either, so no word on preconditions
    labels = {lbl for st in subtasks for lbl in (*st.pre, *st.post)}
    start = initially(world, frozenset(labels))
    providers: dict[str, list[int]] = {}
    for i, st in enumerate(subtasks):
        for lbl in st.post:
            providers.setdefault(lbl, []).append(i)
    # a label only one subtask makes true, and nothing else: that subtask must come first
    needs: dict[int, list[tuple[int, str]]] = {}
    for i, st in enumerate(subtasks):
        for j, lbl in enumerate(st.pre):
            words = set(lbl.split(" "))
            other = (
                start.get(lbl, False)
                or bool(words & touched)
                or (lbl.endswith(" present") and lbl.split(" ")[0] in spawned)
            )
            if lbl not in providers and not other:
                message = (
                    f"'{lbl}' may never hold: no subtask's post makes it true, no disturbance touches its "
                    "objects and it does not hold at the start (add a subtask whose post is it)"
                )
                warnings.append(
                    Problem(shown, st.name, f"subtasks[{i}].pre[{j}]", message, severity="warning")
                )
            elif not other and len(providers.get(lbl, ())) == 1:
                needs.setdefault(i, []).append((providers[lbl][0], lbl))
    for cycle in _cycles(needs):
        first = cycle[0]
        lbl = next(lbl for k, lbl in needs[first] if k == (cycle[1] if len(cycle) > 1 else first))
        j = subtasks[first].pre.index(lbl)
        if len(cycle) == 1:
            message = f"needs its own postcondition '{lbl}' to start: it can never start (drop it from pre)"
        else:
            steps = []
            for a, b in zip(cycle, [*cycle[1:], cycle[0]], strict=True):
                need = next(x for k, x in needs[a] if k == b)
                steps.append(f"'{subtasks[a].name}' needs '{need}' (only '{subtasks[b].name}' makes it true)")
            message = (
                "the preconditions form a cycle, so none of these can ever start: "
                + "; ".join(steps)
                + " (drop one of these preconditions)"
            )
        errors.append(Problem(shown, subtasks[first].name, f"subtasks[{first}].pre[{j}]", message))
    errors.extend(_contradictions(shown, subtasks, world, names))
    warnings.extend(_removed_needs(shown, subtasks, disturbances, providers))
    picked = compile_pattern(tabletop.PICKED)
    for i, d in enumerate(disturbances):
        m = picked.match(d.when or "")
        if m is not None and m.group("a") in names and (d.delay > 0 or d.kind in ("spawn", "remove")):
            after = (
                f"{d.delay:g} s after '{d.when}' first holds"
                if d.delay > 0
                else f"when '{d.when}' first holds"
            )
            message = (
                f"fires {after}: the simulator senses '{m.group('a')}' picked while the hand holds it, but "
                "the instant world's pick and place finish within one tick, so it never senses it picked "
                "and in --mode instant this never fires (key it on a condition at rest, e.g. "
                f"'{m.group('a')} placed', for both worlds to agree)"
            )
            warnings.append(Problem(shown, d.object, f"disturbances[{i}].when", message, severity="warning"))
        if d.at is not None and d.at > sim_time_s:
            message = (
                f"fires at {d.at:g} s of sim time, after the budget's {sim_time_s:g} s: it never happens "
                "(fire it earlier, or raise budget.sim_time_s)"
            )
            warnings.append(Problem(shown, d.object, f"disturbances[{i}].at", message, severity="warning"))
    return errors, warnings


def _movers(subtasks: Sequence[SubtaskSpec], world: WorldConfig) -> dict[str, str]:
    """object -> the first subtask that binds it with a postcondition putting it somewhere (placed, in
    a place, on another object): that subtask moves it away from its start."""
    names = set(world.names)
    out: dict[str, str] = {}
    for st in subtasks:
        bound = {v for _, v in st.bindings}
        for lbl in st.post:
            a = _goal_object(lbl)
            if a is not None and a in names and a in bound:
                out.setdefault(a, st.name)
    return out


def _goal_object(label: str) -> str | None:
    """The object a goal label puts somewhere (``a placed``, ``a on b``, ``a in c``), if it is one."""
    for pattern in (tabletop.PLACED, tabletop.ON, tabletop.IN):
        m = compile_pattern(pattern).match(label)
        if m is not None:
            return m.group("a")
    return None


def _removed_needs(
    shown: str,
    subtasks: Sequence[SubtaskSpec],
    disturbances: Sequence[Disturbance],
    providers: Mapping[str, Sequence[int]],
) -> list[Problem]:
    """A ``remove`` of an object that a precondition of a subtask that stays (it does not bind the
    object) needs: the label names the object, or only subtasks binding it (dropped with it) make it
    true. A warning at the disturbance: unless that subtask is done by then, it can never start."""
    out: list[Problem] = []
    for k, d in enumerate(disturbances):
        if d.kind != "remove":
            continue
        x = d.object
        for i, st in enumerate(subtasks):
            if x in {v for _, v in st.bindings}:
                continue  # dropped with it
            for j, lbl in enumerate(st.pre):
                givers = providers.get(lbl, ())
                names_it = x in lbl.split(" ")
                if not names_it and not (
                    givers and all(x in {v for _, v in subtasks[g].bindings} for g in givers)
                ):
                    continue
                why = "" if names_it else f" (only subtasks binding '{x}', dropped with it, make it true)"
                message = (
                    f"removes '{x}': '{lbl}', which '{st.name}' needs (subtasks[{i}].pre[{j}]), can then "
                    f"never hold{why}; unless '{st.name}' is done by then, it never starts or its subtree "
                    f"fails (remove '{x}' later, or drop the precondition)"
                )
                out.append(Problem(shown, x, f"disturbances[{k}].remove", message, severity="warning"))
    return out


def _cycles(needs: Mapping[int, Sequence[tuple[int, str]]]) -> list[list[int]]:
    """The cycles of the graph ``needs`` (subtask -> the subtasks it must wait for), each once, found by
    a depth-first search (iterative), each starting at its lowest subtask."""
    found: dict[frozenset[int], list[int]] = {}
    done: set[int] = set()
    for root in sorted(needs):
        if root in done:
            continue
        path: list[int] = [root]
        on_path = {root: 0}
        todo = [iter([k for k, _ in needs.get(root, ())])]
        while todo:
            k = next(todo[-1], None)
            if k is None:
                todo.pop()
                done.add(path.pop())
                on_path = {n: i for i, n in enumerate(path)}
                continue
            if k in on_path:
                cycle = path[on_path[k] :]
                low = cycle.index(min(cycle))
                cycle = cycle[low:] + cycle[:low]
                found.setdefault(frozenset(cycle), cycle)
            elif k not in done:
                path.append(k)
                on_path[k] = len(path) - 1
                todo.append(iter([n for n, _ in needs.get(k, ())]))
    return sorted(found.values())


def _contradictions(
    shown: str, subtasks: Sequence[SubtaskSpec], world: WorldConfig, names: AbstractSet[str]
) -> list[Problem]:
    """An object bound to two goals that cannot both hold: in two places apart, on ``b`` and ``b`` on
    it, placed on a target outside the place it is also to be in."""
    on_re, in_re, placed_re = (compile_pattern(p) for p in (tabletop.ON, tabletop.IN, tabletop.PLACED))
    goals: list[tuple[int, int, str, str, str]] = []  # (subtask, post index, object, relation, other)
    for i, st in enumerate(subtasks):
        for j, lbl in enumerate(st.post):
            for regex, rel in ((on_re, "on"), (in_re, "in"), (placed_re, "placed")):
                m = regex.match(lbl)
                if m is not None and m.group("a") in names:
                    other = m.groupdict().get("b") or m.groupdict().get("c") or ""
                    goals.append((i, j, m.group("a"), rel, other))
    inside = {(a, o): (i, j) for i, j, a, rel, o in goals if rel == "in"}
    place_of: dict[str, str] = {a: o for (a, o) in inside}

    def area(place: str) -> Region | None:
        c = world.container(place)
        if c is not None:
            return geometry.container_inner(c)
        return world.regions.get(place)

    def apart(p: str, q: str) -> bool:
        a, b = area(p), area(q)
        if a is None or b is None or p == q:
            return False
        return (
            a.high[0] <= b.low[0] or b.high[0] <= a.low[0] or a.high[1] <= b.low[1] or b.high[1] <= a.low[1]
        )

    out: list[Problem] = []
    on_goals: dict[tuple[str, str], tuple[int, int]] = {}
    for i, j, a, rel, o in goals:
        if rel == "on" and a != o and o in names:
            on_goals.setdefault((a, o), (i, j))
    in_cycle = _on_cycles(shown, subtasks, on_goals, out)
    tops: dict[str, tuple[str, int, int]] = {}  # top -> the first object bound on it, and where
    for (a, o), (i, j) in on_goals.items():
        if (a, o) in in_cycle:
            continue
        if o in tops and tops[o][0] != a:
            b, k, n = tops[o]
            message = (
                f"'{subtasks[i].post[j]}' cannot hold with '{subtasks[k].post[n]}' "
                f"(subtasks[{k}].post[{n}]): '{o}''s top holds one object ('place A on B' centres each on "
                f"it, so '{a}' and '{b}' would take the same spot)"
            )
            out.append(Problem(shown, subtasks[i].name, f"subtasks[{i}].post[{j}]", message))
        tops.setdefault(o, (a, i, j))
    out.extend(_taken_tops(shown, subtasks, world, {k: v for k, v in on_goals.items() if k not in in_cycle}))
    first: dict[str, tuple[int, int, str]] = {}  # object -> where its first place goal is, and the place
    for i, j, a, rel, o in goals:
        place = o if rel == "in" else (place_of.get(o, "") if rel == "on" else "")
        where = f"subtasks[{i}].post[{j}]"
        label = subtasks[i].post[j]
        if rel == "on" and (a, o) in in_cycle:
            continue
        if rel == "placed":
            oa = world.object(a)
            t = oa.target
            for (x, b), (k, n) in on_goals.items():
                if (
                    x != a
                    or t is None
                    or not all(math.isfinite(v) for v in t)
                    or resting_problem(world, oa, t, ()) is not None
                ):
                    continue  # (a target resting on objects, or a bad one: reported elsewhere)
                floor = floor_under(oa, t, oa.yaw, world.containers)
                on = "the table" if floor is None else f"the floor of '{floor.name}'"
                message = (
                    f"'{label}' cannot hold with '{subtasks[k].post[n]}' (subtasks[{k}].post[{n}]): '{a}''s "
                    f"target {fmt(t)} rests on {on}, not on '{b}''s top"
                )
                out.append(Problem(shown, subtasks[i].name, where, message))
            for (x, c), (k, n) in inside.items():
                ar = area(c)
                if x == a and t is not None and ar is not None and not geometry.inside(ar, t):
                    message = (
                        f"'{label}' cannot hold with '{subtasks[k].post[n]}' (subtasks[{k}].post[{n}]): "
                        f"'{a}''s target {fmt(t)} is not in '{c}'"
                    )
                    out.append(Problem(shown, subtasks[i].name, where, message))
            continue
        if not place:
            continue
        if a in first and apart(first[a][2], place):
            k, n, _ = first[a]
            message = (
                f"'{label}' cannot hold with '{subtasks[k].post[n]}' (subtasks[{k}].post[{n}]): "
                f"'{a}' can be in one place at a time"
            )
            out.append(Problem(shown, subtasks[i].name, where, message))
        first.setdefault(a, (i, j, place))
    return out


def _taken_tops(
    shown: str,
    subtasks: Sequence[SubtaskSpec],
    world: WorldConfig,
    on_goals: Mapping[tuple[str, str], tuple[int, int]],
) -> list[Problem]:
    """``a on b`` goals whose top another object rests on from the start (sensed as the worlds sense
    it) that no subtask moves away: a top holds one object, so the goal can never hold."""
    moved = _movers(subtasks, world)
    present = [o.name for o in world.objects if o.present]
    tops = {b for _, b in on_goals}
    start = initially(world, frozenset(tabletop.on(c, b) for b in tops for c in present if c != b))
    out: list[Problem] = []
    for (a, b), (i, j) in on_goals.items():
        c = next((c for c in present if c not in (a, b) and start.get(tabletop.on(c, b))), None)
        if c is None or c in moved:
            continue
        message = (
            f"'{subtasks[i].post[j]}' cannot hold: '{c}' rests on '{b}''s top from the start and no subtask "
            f"moves it ('{b}''s top holds one object, so '{a}' and '{c}' would take the same spot)"
        )
        out.append(Problem(shown, subtasks[i].name, f"subtasks[{i}].post[{j}]", message))
    return out


def _on_cycles(
    shown: str,
    subtasks: Sequence[SubtaskSpec],
    on_goals: Mapping[tuple[str, str], tuple[int, int]],
    out: list[Problem],
) -> set[tuple[str, str]]:
    """The ``a on b`` goals that form a cycle of any length (``a on b``, ``b on c``, ``c on a``): one
    error per cycle, at its goal of the alphabetically first object, into ``out``; the goals in a cycle
    are returned (no further word on them)."""
    objects = sorted({x for pair in on_goals for x in pair})
    number = {n: k for k, n in enumerate(objects)}
    needs: dict[int, list[tuple[int, str]]] = {}
    for a, b in on_goals:
        needs.setdefault(number[a], []).append((number[b], f"{a} on {b}"))
    found: set[tuple[str, str]] = set()
    for cycle in _cycles(needs):
        names = [objects[k] for k in cycle]
        pairs = list(zip(names, [*names[1:], names[0]], strict=True))
        found.update(pairs)
        i, j = on_goals[pairs[0]]
        label = subtasks[i].post[j]
        if len(pairs) == 2:
            other = f"{pairs[1][0]} on {pairs[1][1]}"
            message = f"'{label}' cannot hold with '{other}': two objects cannot each be on the other"
        else:
            rest = [f"'{subtasks[k].post[n]}'" for k, n in (on_goals[p] for p in pairs[1:])]
            chain = " on ".join([*names, names[0]])
            message = (
                f"'{label}' cannot hold with {', '.join(rest[:-1])} and {rest[-1]}: the 'on' goals form a "
                f"cycle ({chain}), and no object can rest on one that rests on it"
            )
        out.append(Problem(shown, subtasks[i].name, f"subtasks[{i}].post[{j}]", message))
    return found


def fmt(p: Sequence[float]) -> str:
    return "[" + ", ".join(f"{v:.3f}" for v in p) + "]"
