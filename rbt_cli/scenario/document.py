"""Reading a scenario file: strict JSON (the LTM's own file-safety rules), then the scenario JSON
Schema, with every problem located (file, subtask or object, JSON path) and worded for a person.

The schema is the file ``rbt_cli/schemas/scenario.schema.json`` plus, under ``world``, the settings
of every registered world kind (a kind's own settings, e.g. the simulator's ``physics_hz``), and the
colour names of the kinds' scenario checks (``WorldKind.scenario.COLORS``; the tabletop's are their
one home). A schema fragment may carry
``"x-messages": {validator: text}``: what to say when that validator fails there, instead of
jsonschema's own words (``oneOf`` failures, say, which name no field).
"""

from __future__ import annotations

import copy
import json
import re
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from rbt_cli import schemas
from rbt_cli.errors import Problem
from rbt_cli.ltm.syntax import did_you_mean
from rbt_cli.text import shorten
from rbt_cli.worlds.base import WorldKind

SCHEMA_FILE = Path(__file__).resolve().parents[1] / "schemas" / "scenario.schema.json"
MAX_BYTES = 10 * 1024 * 1024


def base_schema() -> dict[str, Any]:
    """The scenario schema as shipped: the fields every world kind reads (the one parse of the file,
    :func:`rbt_cli.schemas.load`: the tabletop's bounds are read from it too)."""
    return schemas.load(SCHEMA_FILE.name)


def scenario_schema(kinds: Mapping[str, WorldKind]) -> dict[str, Any]:
    """The schema with the world settings of ``kinds`` added under ``world.properties``."""
    schema = copy.deepcopy(base_schema())
    colors = {name: None for k in kinds.values() if k.scenario is not None for name in k.scenario.COLORS}
    schema["$defs"]["color"]["then"]["enum"] = list(colors)
    props = schema["properties"]["world"]["properties"]
    for kind in kinds.values():
        for key, fragment in kind.settings.items():
            props.setdefault(key, fragment)
    return schema


_validators: dict[str, Any] = {}
_gates: dict[str, Callable[[Any], bool]] = {}


def _key(schema: dict[str, Any]) -> str:
    return json.dumps([schema["properties"]["world"]["properties"], schema["$defs"]["color"]], sort_keys=True)


def _validator(kinds: Mapping[str, WorldKind]) -> Any:
    from jsonschema import Draft202012Validator

    schema = scenario_schema(kinds)
    key = _key(schema)
    if key not in _validators:  # compiled once per set of world settings
        _validators[key] = Draft202012Validator(schema)
    return _validators[key]


def _gate(kinds: Mapping[str, WorldKind]) -> Callable[[Any], bool]:
    """A fast yes to "does this document pass the schema of ``kinds``?" (``jsonschema-rs``, compiled
    once): ``jsonschema`` itself, which words every violation, is asked only when the answer is no."""
    import jsonschema_rs

    schema = scenario_schema(kinds)
    key = _key(schema)
    if key not in _gates:
        _gates[key] = jsonschema_rs.validator_for(schema).is_valid
    return _gates[key]


def json_path(parts: Any) -> str:
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out


def read(path: Path) -> tuple[Any, list[Problem]]:
    """Read and parse strictly, with the LTM's own file-safety and JSON rules."""
    from rbt_cli.ltm.jsontext import parse_document
    from rbt_cli.ltm.source import read_regular_file

    doc = read_regular_file(path, str(path), max_bytes=MAX_BYTES, noun="a scenario file")
    if doc.data is None:
        return None, [doc.problem] if doc.problem else [Problem(str(path), message="cannot be read")]
    parsed = parse_document(str(path), doc.data, noun="a scenario file", holds="one JSON object")
    return parsed.value, list(parsed.problems)


def schema_problems(shown: str, data: Any, kinds: Mapping[str, WorldKind]) -> list[Problem]:
    """Every schema violation of ``data``, located and in a stable order (``jsonschema``'s, asked only
    when :func:`_gate` does not pass the document)."""
    if _gate(kinds)(data):
        return []
    errs = sorted(_validator(kinds).iter_errors(data), key=lambda e: (json_path(e.absolute_path), e.message))
    return [
        Problem(shown, node_of(data, list(e.absolute_path)), json_path(e.absolute_path), _message(e))
        for e in errs
    ]


def without_invalid(data: Any, kinds: Mapping[str, WorldKind]) -> Any | None:
    """``data`` with every value the schema refuses taken out (unknown fields, a wrong value of an
    optional field, a bad element of a list), when what is left is valid: the checks beyond the schema
    then still run on the rest, so a file's problems are all reported at once. None when nothing valid
    is left to check (a required field missing or wrong, the file not an object)."""
    validator = _validator(kinds)
    doc = copy.deepcopy(data)
    cuts: set[tuple[Any, ...]] = set()
    for e in validator.iter_errors(doc):
        path = tuple(e.absolute_path)
        if e.validator == "additionalProperties" and isinstance(e.instance, dict):
            allowed = set(e.schema.get("properties", {}))
            cuts.update((*path, k) for k in e.instance if k not in allowed)
        elif path[:1] == ("disturbances",) and len(path) >= 2:
            cuts.add(path[:2])  # a disturbance is checked whole: without its bad 'to' it would need one
        elif e.validator == "required" or not path:
            return None
        else:
            cuts.add(path)
    for path in sorted(cuts, reverse=True):  # deepest and last first: list indices stay right
        parent = doc
        for part in path[:-1]:
            parent = parent[part]
        del parent[path[-1]]
    if any(True for _ in validator.iter_errors(doc)):
        return None
    return doc


def node_of(data: Any, parts: list[Any]) -> str:
    """The named thing a JSON path is inside: a subtask, object, container or region name, else ''."""
    if len(parts) >= 2 and parts[0] == "subtasks" and isinstance(parts[1], int):
        item = data.get("subtasks", [])[parts[1]] if isinstance(data, dict) else None
        return str(item.get("name", f"#{parts[1]}")) if isinstance(item, dict) else f"#{parts[1]}"
    world = data.get("world", {}) if isinstance(data, dict) else {}
    if (
        len(parts) >= 3
        and parts[0] == "world"
        and parts[1] in ("objects", "containers")
        and isinstance(parts[2], int)
    ):
        items = world.get(parts[1], []) if isinstance(world, dict) else []
        item = items[parts[2]] if isinstance(items, list) and parts[2] < len(items) else None
        return str(item.get("name", f"#{parts[2]}")) if isinstance(item, dict) else f"#{parts[2]}"
    if len(parts) >= 3 and parts[:2] == ["world", "regions"]:
        return str(parts[2])
    return ""


#: validators that say a value has the wrong shape for one alternative of a oneOf/anyOf (not what is
#: wrong with a value of the right shape)
_SHAPE = frozenset({"type", "const", "maxItems", "minItems", "required", "additionalProperties"})


def _message(e: Any) -> str:
    custom = e.schema.get("x-messages", {}) if isinstance(e.schema, dict) else {}
    if e.validator in ("oneOf", "anyOf") and e.context:
        # what is wrong with the value in the alternatives of its shape: "[1e308, 0, 0] ... (the
        # maximum of 10)" rather than the bare "must be [x, y, z] or ..."
        found = sorted(
            {(json_path(c.relative_path), _message(c)) for c in e.context if c.validator not in _SHAPE}
        )
        detail = "; ".join(f"{where}: {said}" if where else said for where, said in found)
        base = str(custom.get(e.validator, "")) if e.validator in custom else ""
        if base or detail:
            return f"{base} ({detail})" if base and detail else base or detail
    if e.validator in custom:
        return str(custom[e.validator])
    if e.validator == "enum":
        known = [str(v) for v in e.validator_value]
        hint = did_you_mean(str(e.instance), known) if isinstance(e.instance, str) else ""
        return f"{_shown(e.instance)} is not one of {', '.join(known)}{hint}"
    if e.validator == "additionalProperties":
        extra = re.findall(r"'([^']+)'", e.message)
        allowed = list(e.schema.get("properties", {}))
        msgs = [f"unknown field '{x}'" + did_you_mean(x, allowed) for x in extra if x not in allowed]
        return "; ".join(msgs) or str(e.message)
    if e.validator == "required":
        return str(e.message).replace("is a required property", "is required")
    said, spelled = str(e.message), repr(e.instance)
    if said.startswith(spelled):  # jsonschema spells the value in Python (None, True, {'a': 1}): JSON
        said = _shown(e.instance) + said[len(spelled) :]
    return said


def _shown(value: Any) -> str:
    """A value as the file spells it (JSON), shortened."""
    try:
        text = json.dumps(value, ensure_ascii=False)
    except (TypeError, ValueError):
        text = repr(value)
    return shorten(text, 80)
