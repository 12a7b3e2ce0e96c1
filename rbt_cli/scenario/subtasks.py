"""A scenario's ``subtasks`` and ``disturbances``: templates, bindings, conditions and stimuli checked
against the LTM and against what the world senses (its vocabulary), every problem located."""

from __future__ import annotations

from typing import Any

from rbt_cli.errors import Problem
from rbt_cli.ltm.model import LtmIndex
from rbt_cli.ltm.syntax import did_you_mean
from rbt_cli.ltm.template import substitute
from rbt_cli.tree.spec import Stimulus, SubtaskSpec
from rbt_cli.worlds.base import Disturbance, Vocabulary


def _not_sensed(label: str, keys: frozenset[str]) -> str:
    hint = did_you_mean(label, sorted(keys))
    return f"'{label}' is not a sensed condition" + (hint or f" (known: {', '.join(sorted(keys))})")


def parse_subtasks(
    shown: str, raw: list[dict[str, Any]], index: LtmIndex | None, vocabulary: Vocabulary
) -> tuple[tuple[SubtaskSpec, ...], list[Problem]]:
    from rbt_cli.tree.instantiate import Instantiator

    errors: list[Problem] = []

    def err(node: str, where: str, message: str) -> None:
        errors.append(Problem(shown, node, where, message))

    names = set(vocabulary.objects)
    keys = vocabulary.conditions
    inst = Instantiator(index) if index is not None else None
    out: list[SubtaskSpec] = []
    seen: dict[str, int] = {}
    for i, s in enumerate(raw):
        name = s["name"]
        where = f"subtasks[{i}]"
        if name in seen:
            err(name, f"{where}.name", f"subtask name '{name}' is already used by subtasks[{seen[name]}]")
        seen.setdefault(name, i)
        template = s["template"]
        bindings = {k: str(v) for k, v in s.get("bind", {}).items()}
        post_default: list[str] = []
        template_ok = index is not None and template in index.nodes
        if inst is not None and index is not None:
            if not template_ok:
                hint = did_you_mean(template, list(index.nodes))
                err(name, f"{where}.template", f"no template '{template}' in the LTM{hint}")
            else:
                params = inst.parameters(template)
                for p in params:
                    if p not in bindings:
                        err(name, f"{where}.bind", f"template '{template}' needs a binding for {{{p}}}")
                for k in bindings:
                    if k not in params:
                        err(name, f"{where}.bind.{k}", f"template '{template}' has no placeholder {{{k}}}")
                root = index.nodes[template]
                try:
                    post_default = [substitute(lbl, bindings) for group in root.post for lbl in group]
                except KeyError:
                    post_default = []
        pre = list(s.get("pre", []))
        post = list(s.get("post", post_default))
        if not post and template_ok:  # an unknown template is reported already; no follow-on error
            message = "a subtask needs postconditions (none given, and its template root has no goals)"
            err(name, f"{where}.post", message)
        for field_name, labels in (("pre", pre), ("post", post)):
            for j, lbl in enumerate(labels):
                if lbl not in keys:
                    err(name, f"{where}.{field_name}[{j}]", _not_sensed(lbl, keys))
        st = s.get("stimulus", {})
        default_obj = next(iter(bindings.values()), "") if len(bindings) == 1 else ""
        obj = st.get("object", default_obj)
        kind = st.get("kind", "gripper_distance")
        if kind == "gripper_distance" and obj not in names:
            message = (
                f"no object '{obj}' in the world"
                if obj
                else "the stimulus needs an object (the template has several bindings)"
            )
            err(name, f"{where}.stimulus.object", message)
        tmin, tmax = float(st.get("theta_min", 0.05)), float(st.get("theta_max", 1.0))
        if not tmin < tmax:
            err(name, f"{where}.stimulus", f"theta_min ({tmin:g}) must be below theta_max ({tmax:g})")
        stimulus = Stimulus(kind, obj, tmin, tmax)
        spec = SubtaskSpec(
            name,
            template,
            tuple(bindings.items()),
            tuple(pre),
            tuple(post),
            stimulus,
            int(s.get("retries", 0)),
        )
        out.append(spec)
    return tuple(out), errors


def parse_disturbances(
    shown: str, raw: list[dict[str, Any]], vocabulary: Vocabulary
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
        if "when" in d and d["when"] not in vocabulary.conditions:
            errors.append(Problem(shown, "", f"{where}.when", f"'{d['when']}' is not a sensed condition"))
        to = (float(d["to"][0]), float(d["to"][1]), float(d["to"][2])) if "to" in d else None
        out.append(
            Disturbance(
                kind, obj, to, d.get("at"), d.get("when"), float(d.get("delay", 0.0)), d.get("label", "")
            )
        )
    return tuple(out), errors
