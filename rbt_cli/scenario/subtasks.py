"""A scenario's ``subtasks`` and ``disturbances``: templates, bindings, conditions and stimuli checked
against the LTM and against what the world senses (its vocabulary), every problem located; and the
scenario's ``task``. World-neutral: what a world kind checks beyond this (the tabletop: an object on
itself, a disturbance of a held object) it passes in (``condition_problem``, ``disturbance_problem``)."""

from __future__ import annotations

import collections
import itertools
from collections.abc import Callable, Mapping, Sequence
from collections.abc import Set as AbstractSet
from typing import Any

import numpy as np

from rbt_cli.errors import Problem
from rbt_cli.ltm.model import ActionRef, LtmIndex
from rbt_cli.ltm.syntax import did_you_mean
from rbt_cli.ltm.template import substitute
from rbt_cli.scenario import random_draws
from rbt_cli.tree.instantiate import Instantiator
from rbt_cli.tree.registry import SensedKind
from rbt_cli.tree.spec import SLOT_LABEL, Stimulus, SubtaskSpec
from rbt_cli.worlds.base import Disturbance, Region, Vec3, Vocabulary, WorldConfig

Senses = Callable[[SensedKind, str], bool]
#: what a world kind says is wrong with a condition label beyond not being sensed, if anything
ConditionProblem = Callable[[str, WorldConfig], "str | None"]
#: what a world kind says is wrong with a disturbance (its kind, object, ``when`` and ``delay``)
DisturbanceProblem = Callable[[str, str, "str | None", "float | None"], "str | None"]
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
    for title, names in (vocabulary.names or {"objects": vocabulary.objects}).items():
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


def task_problem(index: LtmIndex, task: str) -> str | None:
    """What makes ``task`` (in the LTM) no scenario task, if anything: a scenario task is a root of the
    LTM without placeholders (nothing binds them): ``rbt_root``, which holds the slot the subtasks are
    loaded into, or a standard BT (a baseline) that runs as it is."""
    if task not in index.nodes:
        return None  # reported as unknown
    inst = Instantiator(index)
    fine = [r for r in index.roots if not inst.parameters(r)]
    fine.sort(key=lambda r: (not holds_slot(index, r), r))
    slot = [r for r in fine if holds_slot(index, r)]
    kinds = f"{', '.join(slot) or 'none'} (with the slot subtasks are loaded into)"
    others = [r for r in fine if r not in slot]
    if others:
        kinds += f", or a standard BT: {listed(others)}"
    what = f"a scenario task is a root of the LTM without placeholders: {kinds}"
    if task not in index.roots:
        return f"'{task}' is not a root of the LTM but a step inside another node; {what}"
    params = inst.parameters(task)
    if params:
        slot_word = "" if holds_slot(index, task) else " and no 'A(execute subtree)' slot"
        shown = ", ".join("{" + p + "}" for p in params)
        return (
            f"'{task}' has placeholders ({shown}){slot_word}: nothing binds a scenario's task; {what} "
            f"(use '{task}' as a subtask's template, with \"bind\")"
        )
    return None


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


def first_object(bindings: Mapping[str, str], objects: AbstractSet[str]) -> str:
    """The subtask's first bound object: the first binding that names one of ``objects`` (else the first
    binding, else '')."""
    values = list(bindings.values())
    return next((v for v in values if v in objects), values[0] if values else "")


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
        condition_problem: ConditionProblem | None = None,
        goal_hint: Callable[[str], str] | None = None,
    ) -> None:
        from rbt_cli.tree.instantiate import Instantiator

        self.shown, self.index, self.vocabulary, self.senses = shown, index, vocabulary, senses
        self.world, self.patterns, self.task = world, patterns, task
        self.condition_problem, self.goal_hint = condition_problem, goal_hint
        self.inst = Instantiator(index) if index is not None else None
        self.errors: list[Problem] = []
        self.seen: dict[str, int] = {}
        #: the world's objects, looked up once per subtask (not searched: a scene may have thousands)
        self.objects = frozenset(vocabulary.objects)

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
        obj = st.get("object", first_object(bindings, self.objects))
        kind = st.get("kind", "gripper_distance")
        if kind in ("gripper_distance", "goal_distance") and obj not in self.objects:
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
        goal_of = self.vocabulary.goal_value  # the world's: how far an object is from a postcondition
        if kind == "goal_distance" and not key and obj in self.objects:
            found = (goal_of(lbl, obj) for lbl in post) if goal_of is not None else iter(())
            key = next((v for v in found if v is not None), "")
            if not key:
                wants = "one whose distance the world names" + (
                    "" if goal_of is not None else " (it names none)"
                )
                if self.goal_hint is not None:
                    wants = self.goal_hint(obj)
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
                problem = (
                    self.condition_problem(lbl, self.world)
                    if self.condition_problem is not None and self.world is not None
                    else None
                )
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
    condition_problem: ConditionProblem | None = None,
    goal_hint: Callable[[str], str] | None = None,
) -> tuple[tuple[SubtaskSpec, ...], list[Problem]]:
    """The subtasks of a schema-valid ``subtasks`` array, and every problem found. ``senses(kind,
    label)``: whether a condition or value is sensed (by the world or a plugin). ``patterns``: the
    sensed condition and value patterns, by kind, for the message of an unknown label among many.
    ``task``: the scenario's task (a template must be another root of the LTM). The world kind's:
    ``condition_problem(label, world)``, what is wrong with a condition beyond not being sensed;
    ``goal_hint(obj)``, the postconditions a ``goal_distance`` stimulus of ``obj`` may follow.

    A ``goal_distance`` stimulus gets its ``key`` here: the value that says how far its object is from
    the first of the subtask's postconditions about it (the vocabulary's ``goal_value``)."""
    checker = _Subtasks(
        shown, index, vocabulary, senses, world, patterns or {}, task, condition_problem, goal_hint
    )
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
    disturbance_problem: DisturbanceProblem | None = None,
    rest_z: Callable[[WorldConfig, str], float] | None = None,
) -> tuple[tuple[Disturbance, ...], list[Problem]]:
    """The disturbances of a schema-valid ``disturbances`` array, and every problem found.

    ``{"uniform": [low, high]}`` times (``at``, ``delay``) and ``"to": "random"`` points are drawn from
    the seed of ``world`` (its resolved seed: the scenario's or ``--seed``), in a stream of each
    disturbance's own (:mod:`rbt_cli.scenario.random_draws`). A random point lies in ``region`` at the
    height ``rest_z(world, obj)`` (the kind's: a tabletop's, on the table; without it, the object's own
    height), 0.1 m from every object's initial position in ``world`` and every target, where
    ``accept(world, point)`` holds (the world kind's, if any). ``disturbance_problem(kind, obj, when,
    delay)``: the world kind's own check of one, if any.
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
        draws = _Draws(shown, where, world, i, errors, rest_z)
        at = draws.seconds("at", d.get("at"))
        delay = draws.seconds("delay", d.get("delay", 0.0))
        problem = disturbance_problem(kind, obj, when, delay) if disturbance_problem is not None else None
        if problem is not None:
            err("when", problem)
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

    def __init__(
        self,
        shown: str,
        where: str,
        world: WorldConfig,
        index: int,
        errors: list[Problem],
        rest_z: Callable[[WorldConfig, str], float] | None,
    ) -> None:
        self.shown, self.where, self.world, self.index, self.errors = shown, where, world, index, errors
        self.rest_z = rest_z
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
        avoid = [(p[0], p[1]) for o in world.objects for p in (o.position, o.target) if p is not None]
        if self.rest_z is not None:  # the kind's: where the object rests there (a tabletop: on the table)
            z = self.rest_z(world, obj)
        else:  # at its own height
            z = next((o.position[2] for o in world.objects if o.name == obj), 0.0)
        inside = (lambda p: accept(world, p)) if accept is not None else None
        try:
            return random_draws.draw_point(rng, region, z, avoid, inside)
        except ValueError as e:
            self.err("to", f"cannot draw a random point for {kind} '{obj}': {e}")
            return None
