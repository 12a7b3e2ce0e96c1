"""A fast yes to "does this document pass the schema?", for the scenario schema's keywords.

``jsonschema`` finds and words every violation, at about half a millisecond an object; a scene of
thousands of objects spent seconds there before any check of its own. :func:`compile_gate` turns a
JSON Schema (draft 2020-12) into plain Python closures that answer only whether an instance is valid.
It is a gate, not a second validator: when it says yes the document has no schema errors; when it
says no (or the schema uses a keyword it does not know, or a value it cannot compare for sure),
``jsonschema`` checks the document and words what is wrong. So the messages have one home, and the
gate may only ever be stricter than ``jsonschema``, never looser.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping
from typing import Any

Check = Callable[[Any], bool]

#: keywords that only annotate: they never make an instance invalid
_ANNOTATIONS = frozenset(
    {"$id", "$schema", "$defs", "$comment", "title", "description", "default", "examples", "x-messages"}
)


class Unsupported(Exception):
    """The schema uses what the gate does not evaluate: every document goes to ``jsonschema``."""


def _number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


_TYPES: dict[str, Check] = {
    "object": lambda v: isinstance(v, dict),
    "array": lambda v: isinstance(v, list),
    "string": lambda v: isinstance(v, str),
    "boolean": lambda v: isinstance(v, bool),
    "null": lambda v: v is None,
    "number": _number,
    "integer": lambda v: (
        (isinstance(v, int) and not isinstance(v, bool)) or (isinstance(v, float) and v.is_integer())
    ),
}


def _plain(v: Any) -> bool:
    """A value whose equality with another the gate decides for sure: a string, a boolean, null."""
    return v is None or isinstance(v, str | bool)


def _equal(expected: Any) -> Check:
    """JSON equality with ``expected``: a number equals a number of the same value (1 is 1.0, never
    true); a string, boolean or null only its like."""
    if _number(expected):
        return lambda v: _number(v) and v == expected
    if not _plain(expected):
        raise Unsupported(f"const or enum of {type(expected).__name__}")
    return lambda v: _plain(v) and type(v) is type(expected) and v == expected


def _count(alternatives: list[Check], count: Callable[[int, int], bool]) -> Check:
    """Valid when ``count(how many alternatives hold, how many there are)``."""
    return lambda v: count(sum(1 for a in alternatives if a(v)), len(alternatives))


def compile_gate(schema: Mapping[str, Any]) -> Check | None:
    """The gate of ``schema`` (its ``$ref``s local: ``#/$defs/NAME``), or None when the schema uses a
    keyword or value the gate does not evaluate."""
    defs: dict[str, Check] = {}
    sources: dict[str, Mapping[str, Any]] = dict(schema.get("$defs", {}))

    def ref(target: str) -> Check:
        prefix = "#/$defs/"
        name = target[len(prefix) :]
        if not target.startswith(prefix) or name not in sources:
            raise Unsupported(f"$ref {target}")
        if name not in defs:
            defs[name] = lambda v: False  # a reference to itself, while compiled: never valid by the gate
            defs[name] = build(sources[name])
        return defs[name]

    def build(s: Any) -> Check:
        if s is True:
            return lambda v: True
        if s is False:
            return lambda v: False
        if not isinstance(s, Mapping):
            raise Unsupported("a schema that is not an object")
        unknown = set(s) - _ANNOTATIONS - _KEYWORDS
        if unknown:
            raise Unsupported(", ".join(sorted(unknown)))
        if "patternProperties" in s or (isinstance(s.get("items"), list)):
            raise Unsupported("patternProperties or an array of items")
        kinds = s.get("type")
        tests = None if kinds is None else [_TYPES[k] for k in ([kinds] if isinstance(kinds, str) else kinds)]
        lo, hi = float(s.get("minimum", -math.inf)), float(s.get("maximum", math.inf))
        above, below = float(s.get("exclusiveMinimum", -math.inf)), float(s.get("exclusiveMaximum", math.inf))
        numeric = any(k in s for k in ("minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum"))
        shortest, longest = int(s.get("minLength", 0)), s.get("maxLength")
        rx = re.compile(s["pattern"]) if "pattern" in s else None
        fewest, most = int(s.get("minItems", 0)), s.get("maxItems")
        firsts = [build(x) for x in s.get("prefixItems", ())]
        each = build(s["items"]) if "items" in s else None
        required = list(s.get("required", ()))
        props = {k: build(x) for k, x in s.get("properties", {}).items()}
        extra = build(s["additionalProperties"]) if "additionalProperties" in s else None
        key_ok = build(s["propertyNames"]) if "propertyNames" in s else None
        others: list[Check] = []
        if "const" in s:
            others.append(_equal(s["const"]))
        if "enum" in s:
            options = [_equal(e) for e in s["enum"]]
            others.append(lambda v: any(o(v) for o in options))
        counts: dict[str, Callable[[int, int], bool]] = {
            "oneOf": lambda n, k: n == 1,
            "anyOf": lambda n, k: n >= 1,
            "allOf": lambda n, k: n == k,
        }
        for key, count in counts.items():
            if key in s:
                others.append(_count([build(x) for x in s[key]], count))
        if "not" in s:
            inner = build(s["not"])
            others.append(lambda v: not inner(v))
        if "if" in s:
            cond, then, other = build(s["if"]), build(s.get("then", True)), build(s.get("else", True))
            others.append(lambda v: then(v) if cond(v) else other(v))
        if "$ref" in s:
            target = s["$ref"]
            others.append(lambda v: ref(target)(v))

        def check(v: Any) -> bool:
            if tests is not None and not any(t(v) for t in tests):
                return False
            if isinstance(v, dict):
                for k in required:
                    if k not in v:
                        return False
                for k, x in v.items():
                    c = props.get(k)
                    if c is None:
                        c = extra
                    if c is not None and not c(x):
                        return False
                    if key_ok is not None and not key_ok(k):
                        return False
            elif isinstance(v, list):
                if len(v) < fewest or (most is not None and len(v) > most):
                    return False
                for c, x in zip(firsts, v, strict=False):
                    if not c(x):
                        return False
                if each is not None:
                    for x in v[len(firsts) :]:
                        if not each(x):
                            return False
            elif isinstance(v, str):
                if len(v) < shortest or (longest is not None and len(v) > longest):
                    return False
                if rx is not None and rx.search(v) is None:
                    return False
            elif numeric and _number(v) and not (lo <= v <= hi and above < v < below):
                return False
            for c in others:  # noqa: SIM110 (a loop: a generator per value costs twice as much)
                if not c(v):
                    return False
            return True

        return check

    try:
        return build(schema)
    except (Unsupported, KeyError, TypeError, ValueError, re.error):
        return None


#: the keywords the gate evaluates (with "then" and "else" under "if")
_KEYWORDS = frozenset(
    {
        "type", "const", "enum", "minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum",
        "minLength", "maxLength", "pattern", "minItems", "maxItems", "prefixItems", "items",
        "required", "properties", "additionalProperties", "propertyNames", "oneOf", "anyOf", "allOf",
        "not", "if", "then", "else", "$ref",
    }
)  # fmt: skip
