"""The JSON Schema of an LTM file (``rbt_cli/schemas/node.schema.json``) and friendly schema messages.

The schema is what editors use; the validator runs it on every node, then turns each jsonschema error
into one located message ("unknown field 'chidren' (did you mean 'children'?)"). Rules that need
more than one field, or give better messages in Python (name rules, ``decorator``, and the schema's
cross-field ``allOf``), are left to :mod:`rbt_cli.ltm.semantics`, so each problem is reported once.
"""

from __future__ import annotations

import functools
import json
import re
from collections.abc import Iterable, Sequence
from importlib import resources
from typing import Any

from rbt_cli.ltm.syntax import did_you_mean, quote

SCHEMA_FILE = "node.schema.json"

NODE_FIELDS = ("name", "type", "children", "params", "description", "policy", "decorator")
REQUIRED_FIELDS = ("name", "type", "children")
NODE_TYPES = ("sequence", "fallback", "selector", "parallel", "decorator")

# What a field must hold, for "must be ..." messages.
_EXPECTED = {
    "name": "a string",
    "type": "a string",
    "children": "a non-empty list of strings",
    "params": "a list of strings",
    "description": "a string",
}


def schema_text() -> str:
    """The schema file as shipped (pretty-printed JSON)."""
    return resources.files("rbt_cli.schemas").joinpath(SCHEMA_FILE).read_text(encoding="utf-8")


def file_schema() -> dict[str, Any]:
    """A fresh copy of the schema of an LTM file (a node, or an array of nodes)."""
    data: dict[str, Any] = json.loads(schema_text())
    return data


@functools.cache
def _node_validator() -> Any:
    """The compiled validator for one node; built once per process (the only module-level state)."""
    from jsonschema import Draft202012Validator  # imported late: it is slow to import

    schema = file_schema()
    return Draft202012Validator(
        {"$schema": schema["$schema"], "$defs": schema["$defs"], "$ref": "#/$defs/node"}
    )


_ARGLESS = ("inverter", "success_is_failure", "failure_is_success")


def _strings(value: object, *, non_empty: bool) -> bool:
    return isinstance(value, list) and all(isinstance(v, str) and (v or not non_empty) for v in value)


def _positive_int(value: object) -> bool:
    return type(value) is int and value >= 1


def _decorator_ok(value: object) -> bool:
    if isinstance(value, str):
        return value in _ARGLESS
    if not isinstance(value, dict):
        return False
    kind = value.get("kind")
    if kind in _ARGLESS:
        return len(value) == 1
    if kind == "retry":
        return len(value) == 2 and _positive_int(value.get("attempts"))
    if kind == "timeout":
        seconds = value.get("seconds")
        return len(value) == 2 and type(seconds) in (int, float) and seconds > 0  # type: ignore[operator]
    return False


@functools.cache
def _name_pattern() -> re.Pattern[str]:
    pattern: str = file_schema()["$defs"]["node"]["properties"]["name"]["pattern"]
    return re.compile(pattern)


def surely_valid(node: dict[str, Any]) -> bool:
    """A quick check that says ``True`` only for nodes the schema certainly accepts.

    jsonschema costs about 0.3 ms a node; this keeps a 10,000-node LTM fast. It may say ``False``
    for a valid node (then the real validator decides), never ``True`` for an invalid one: a
    property test holds it to that.
    """
    if not all(k in NODE_FIELDS for k in node) or not all(k in node for k in REQUIRED_FIELDS):
        return False
    name, kind, children = node["name"], node["type"], node["children"]
    if not (isinstance(name, str) and name and _name_pattern().search(name)):
        return False
    if kind not in NODE_TYPES or not (_strings(children, non_empty=True) and children):
        return False
    if "params" in node and not _strings(node["params"], non_empty=False):
        return False
    if "description" in node and not isinstance(node["description"], str):
        return False
    if "policy" in node and not (
        kind == "parallel" and (node["policy"] in ("all", "one") or _positive_int(node["policy"]))
    ):
        return False
    if kind == "decorator":
        return "decorator" in node and len(children) == 1 and _decorator_ok(node["decorator"])
    return "decorator" not in node


def json_path(parts: Iterable[str | int]) -> str:
    """``children[1]``, ``decorator.kind``: a JSON path inside a node."""
    out = ""
    for part in parts:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else part
    return out


def describe(value: object) -> str:
    """A short description of a JSON value for messages; never the repr of a large value."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        text = repr(value)
        return f"the number {text}" if len(text) <= 20 else "a number"
    if isinstance(value, str):
        return f"the string {quote(value)}" if len(value) <= 40 else "a string"
    if isinstance(value, list):
        return "a list"
    return "an object"


def _type_message(field: str, value: object) -> str:
    return f"{field} must be {_EXPECTED.get(field, 'of another type')}, not {describe(value)}"


def _enum_message(value: object) -> str:
    allowed = ", ".join(NODE_TYPES[:-1]) + " or " + NODE_TYPES[-1]
    if isinstance(value, str):
        return f"unknown type {quote(value)}{did_you_mean(value, NODE_TYPES)}; a type is {allowed}"
    return f"type must be one of {allowed}, not {describe(value)}"


def schema_problems(node: dict[str, Any]) -> list[tuple[str, str]]:
    """``(path, message)`` for every schema violation of one node object, in a stable order."""
    if surely_valid(node):
        return []
    errors = sorted(_node_validator().iter_errors(node), key=lambda e: json_path(e.absolute_path))
    if not errors:
        return []
    out: list[tuple[str, str]] = []
    unknown = [k for k in node if k not in NODE_FIELDS]
    for key in unknown:
        out.append((key, f"unknown field {quote(key)}{did_you_mean(key, NODE_FIELDS)}"))
    for key in REQUIRED_FIELDS:
        if key not in node:
            typo = [u for u in unknown if did_you_mean(u, [key])]
            tail = f" ({quote(typo[0])} looks like a typo for it)" if typo else ""
            out.append(("", f"missing required field {quote(key)}{tail}"))
    for error in errors:
        message = _map_error(error, node)
        if message is not None:
            out.append((json_path(error.absolute_path), message))
    return out


def _map_error(error: Any, node: dict[str, Any]) -> str | None:
    """One friendly message for a jsonschema error, or ``None`` if another check reports it."""
    path: Sequence[str | int] = list(error.absolute_path)
    keyword: str = error.validator
    schema_path = list(error.relative_schema_path)
    if keyword in ("additionalProperties", "required") and not path:
        return None  # reported above, one message per field
    if "allOf" in schema_path[:1]:
        return None  # cross-field rules: semantics.py says it better
    field = path[0] if path and isinstance(path[0], str) else ""
    if field == "decorator" or (field == "name" and keyword != "type"):
        return None  # name rules and decorators are checked in Python, rule by rule
    value = error.instance
    if keyword == "type":
        if len(path) == 2:
            return f"must be a string, not {describe(value)}"
        return _type_message(field, value)
    if field == "type" and keyword == "enum":
        return _enum_message(value)
    if field == "children" and keyword == "minItems":
        return "children must not be empty: a node needs at least one child"
    if field == "children" and keyword == "minLength":
        return "child reference must not be empty"
    if field == "policy":
        return f'policy must be "all", "one" or an integer M >= 1, not {describe(value)}'
    # Every keyword of the schema is mapped above; this keeps a future keyword visible, not lost.
    return f"does not match the node schema ({keyword})"
