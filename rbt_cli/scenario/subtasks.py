"""A scenario's ``subtasks`` and ``disturbances``: templates, bindings, conditions and stimuli checked
against the LTM and against what the world senses (its vocabulary), every problem located."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rbt_cli.errors import Problem
from rbt_cli.ltm.model import LtmIndex
from rbt_cli.ltm.syntax import did_you_mean
from rbt_cli.ltm.template import substitute
from rbt_cli.tree.registry import SensedKind
from rbt_cli.tree.spec import Stimulus, SubtaskSpec
from rbt_cli.worlds.base import Disturbance, Vocabulary

Senses = Callable[[SensedKind, str], bool]


def _not_sensed(label: str, keys: frozenset[str]) -> str:
    hint = did_you_mean(label, sorted(keys))
    return f"'{label}' is not a sensed condition" + (hint or f" (known: {', '.join(sorted(keys))})")


class _Subtasks:
    """Checks one subtask after another; ``errors`` collects every problem, located."""

    def __init__(self, shown: str, index: LtmIndex | None, vocabulary: Vocabulary, senses: Senses) -> None:
        from rbt_cli.tree.instantiate import Instantiator

        self.shown, self.index, self.vocabulary, self.senses = shown, index, vocabulary, senses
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

    def stimulus(self, name: str, where: str, st: dict[str, Any], bindings: dict[str, str]) -> Stimulus:
        default_obj = next(iter(bindings.values()), "") if len(bindings) == 1 else ""
        obj = st.get("object", default_obj)
        kind = st.get("kind", "gripper_distance")
        if kind == "gripper_distance" and obj not in self.vocabulary.objects:
            message = (
                f"no object '{obj}' in the world"
                if obj
                else "the stimulus needs an object (the template has several bindings)"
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
            known = ", ".join(sorted(self.vocabulary.values))
            hint = did_you_mean(key, sorted(self.vocabulary.values)) or f" (known: {known})"
            self.err(name, f"{where}.stimulus.key", f"'{key}' is not a sensed value{hint}")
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
                if not self.senses("condition", lbl):
                    self.err(name, f"{where}.{field_name}[{j}]", _not_sensed(lbl, self.vocabulary.conditions))
        stimulus = self.stimulus(name, where, s.get("stimulus", {}), bindings)
        retries = int(s.get("retries", 0))
        return SubtaskSpec(
            name, template, tuple(bindings.items()), tuple(pre), tuple(post), stimulus, retries
        )


def parse_subtasks(
    shown: str, raw: list[dict[str, Any]], index: LtmIndex | None, vocabulary: Vocabulary, senses: Senses
) -> tuple[tuple[SubtaskSpec, ...], list[Problem]]:
    """The subtasks of a schema-valid ``subtasks`` array, and every problem found. ``senses(kind,
    label)``: whether a condition or value is sensed (by the world or a plugin)."""
    checker = _Subtasks(shown, index, vocabulary, senses)
    specs = tuple(checker.subtask(i, s) for i, s in enumerate(raw))
    return specs, checker.errors


def parse_disturbances(
    shown: str, raw: list[dict[str, Any]], vocabulary: Vocabulary, senses: Senses
) -> tuple[tuple[Disturbance, ...], list[Problem]]:
    errors: list[Problem] = []
    names = set(vocabulary.objects)
    out = []
    for i, d in enumerate(raw):
        where = f"disturbances[{i}]"
        kind = "move" if "move" in d else "knock"
        obj = d[kind]
        if obj not in names:
            errors.append(Problem(shown, "", f"{where}.{kind}", f"no object '{obj}' in the world"))
        if "when" in d and not senses("condition", d["when"]):
            errors.append(Problem(shown, "", f"{where}.when", f"'{d['when']}' is not a sensed condition"))
        to = (float(d["to"][0]), float(d["to"][1]), float(d["to"][2])) if "to" in d else None
        out.append(
            Disturbance(
                kind, obj, to, d.get("at"), d.get("when"), float(d.get("delay", 0.0)), d.get("label", "")
            )
        )
    return tuple(out), errors
