"""Strict JSON (RFC 8259) for LTM files: UTF-8 only, no NaN/Infinity, no duplicate keys, finite numbers.

:func:`parse_document` never raises for bad input: it returns the value, or the located problems that
kept the file from parsing. Problems about text positions use the path ``line L, column C``.
"""

from __future__ import annotations

import codecs
import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from rbt_cli.errors import Problem
from rbt_cli.ltm.syntax import quote
from rbt_cli.text import escape

LISTING_HINT = (
    "this is several JSON values one after another, not one: wrap the node objects in [ ] to make "
    "one array, with a comma between objects (the paper's Listing 1 is printed this way)"
)


class _Rejected(ValueError):
    """A token that Python's json accepts but RFC 8259 (or a finite float) does not."""

    def __init__(self, token: str, message: str) -> None:
        super().__init__(message)
        self.token = token


class _DuplicateKeys(dict[str, Any]):
    """An object that repeated a key; remembers which, so the problem can name node and path."""

    duplicates: tuple[str, ...] = ()


def _reject_constant(token: str) -> Any:
    raise _Rejected(token, f"{token} is not allowed (JSON has no NaN or Infinity)")


def _finite_float(token: str) -> float:
    value = float(token)
    if not math.isfinite(value):
        raise _Rejected(token, f"the number {escape(token[:30])} is too large")
    return value


@dataclass(frozen=True)
class ParsedDocument:
    """One document after parsing: ``ok`` with its ``value``, or not ``ok`` with ``problems``."""

    name: str
    value: Any
    problems: tuple[Problem, ...] = ()

    @property
    def ok(self) -> bool:
        return not self.problems


def _line_col(text: str, pos: int) -> str:
    line = text.count("\n", 0, pos) + 1
    column = pos - (text.rfind("\n", 0, pos) + 1) + 1
    return f"line {line}, column {column}"


def _find_bare(text: str, token: str) -> int:
    """Index of the first ``token`` outside any JSON string (for tokens json reports without position)."""
    in_string = False
    i = 0
    n = len(text)
    while i < n:
        ch = text[i]
        if in_string:
            if ch == "\\":
                i += 2
                continue
            if ch == '"':
                in_string = False
        elif ch == '"':
            in_string = True
        elif text.startswith(token, i):
            return i
        i += 1
    return 0


def _decode_hint(text: str, error: json.JSONDecodeError) -> str:
    """A hint for the common ways hand-written JSON goes wrong at ``error.pos``."""
    rest = text[error.pos : error.pos + 2]
    if rest in ("//", "/*"):
        return " (JSON has no comments)"
    before = text[: error.pos].rstrip()
    if before.endswith(",") and rest[:1] in ("}", "]"):
        return " (JSON allows no comma before a closing bracket)"
    if rest[:1] == "'":
        return " (JSON strings use double quotes)"
    return ""


def _decode_problem(name: str, text: str, error: json.JSONDecodeError, nodes: bool = True) -> list[Problem]:
    if error.msg.startswith("Extra data") and not nodes:
        return [
            Problem(
                name,
                path=_line_col(text, error.pos),
                message="invalid JSON: more after the end of the first value (a file holds one)",
            )
        ]
    if error.msg.startswith("Extra data") and text.lstrip().startswith("{"):
        message = LISTING_HINT
        # Say at once what else the wrapped text still needs (Listing 1 also misses a comma).
        try:
            json.loads("[" + text + "\n]")
        except json.JSONDecodeError as again:
            pos = again.pos - 1  # the position in the unwrapped text
            if 0 <= pos < len(text):
                message += f"; once wrapped, {_line_col(text, pos)} still fails: {again.msg}"
        except (ValueError, RecursionError):
            pass  # anything else is reported after the user has wrapped the objects
        return [Problem(name, path=_line_col(text, error.pos), message=message)]
    said = error.msg.removesuffix(" at")  # "Invalid control character at": the position is the path
    if said == "Invalid control character":
        said += " in a string (write it escaped, e.g. \\n or \\u0000)"
    message = f"invalid JSON: {said}{_decode_hint(text, error)}"
    return [Problem(name, path=_line_col(text, error.pos), message=message)]


def _locate_duplicates(name: str, value: Any, label_of: Callable[[Any, int | None], str]) -> list[Problem]:
    """Walk the parsed value (iteratively: it may be deep) and name each object that repeated a key."""
    out: list[Problem] = []
    roots: list[tuple[Any, int | None]] = (
        [(v, i) for i, v in enumerate(value)] if isinstance(value, list) else [(value, None)]
    )
    for element, index in roots:
        label = label_of(element, index)
        stack: list[tuple[Any, str]] = [(element, "")]
        while stack:
            item, path = stack.pop()
            if isinstance(item, dict):
                for key in getattr(item, "duplicates", ()):
                    out.append(Problem(name, label, path, f"duplicate key {quote(key)}"))
                for key, child in item.items():
                    stack.append((child, f"{path}.{key}" if path else key))
            elif isinstance(item, list):
                stack.extend((child, f"{path}[{i}]") for i, child in enumerate(item))
    return out


def element_label(element: Any, index: int | None) -> str:
    """The node's name when usable (a non-empty string), else ``#index`` (``#0`` for a lone object)."""
    if isinstance(element, dict):
        candidate = element.get("name")
        if isinstance(candidate, str) and candidate:
            return candidate
    return f"#{index or 0}"


#: what an LTM file holds, in messages
LTM_HOLDS = "one node object or an array of node objects"


def parse_document(
    name: str, data: bytes, *, noun: str = "an LTM file", holds: str = LTM_HOLDS
) -> ParsedDocument:
    """Parse one document strictly. ``name`` is how the file is shown in problems; ``noun`` and
    ``holds`` say what the file is and what it holds ("a scenario file", "one JSON object")."""
    offset = 0
    if data.startswith(codecs.BOM_UTF8):
        data = data[len(codecs.BOM_UTF8) :]
        offset = len(codecs.BOM_UTF8)
    elif data[:2] in (codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE) or json.detect_encoding(data) != "utf-8":
        files = noun.split(" ", 1)[1] + "s"
        return _fail(name, f"is UTF-16 or UTF-32 encoded; {files} must be UTF-8 (save the file as UTF-8)")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        return _fail(
            name, f"invalid UTF-8 at byte offset {e.start + offset} (byte 0x{data[e.start]:02x}, {e.reason})"
        )
    if not text.strip():
        return _fail(name, f"is empty: {noun} holds {holds}")

    found_duplicates = False

    def pairs_hook(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
        nonlocal found_duplicates
        obj = dict(pairs)
        if len(obj) == len(pairs):
            return obj
        found_duplicates = True
        seen: set[str] = set()
        repeated: dict[str, None] = {}
        for key, _ in pairs:
            if key in seen:
                repeated.setdefault(key)
            seen.add(key)
        marked = _DuplicateKeys(obj)
        marked.duplicates = tuple(repeated)
        return marked

    try:
        value = json.loads(
            text, object_pairs_hook=pairs_hook, parse_constant=_reject_constant, parse_float=_finite_float
        )
    except _Rejected as e:
        return _fail(name, str(e), path=_line_col(text, _find_bare(text, e.token)))
    except json.JSONDecodeError as e:
        return ParsedDocument(name, None, tuple(_decode_problem(name, text, e, holds == LTM_HOLDS)))
    except RecursionError:
        return _fail(name, f"invalid JSON: {TOO_DEEP}")
    except ValueError as e:  # e.g. an integer beyond Python's digit limit
        reason = "a number has too many digits" if "digits" in str(e) else escape(str(e))
        return _fail(name, f"invalid JSON: {reason}")
    if (deep := too_deep(value)) is not None:
        return _fail(name, TOO_DEEP, path=deep)
    if found_duplicates:
        return ParsedDocument(name, None, tuple(_locate_duplicates(name, value, element_label)))
    return ParsedDocument(name, value)


#: how deeply a JSON value rbt reads may nest (arrays and objects in one another). rbt's own files
#: nest a few levels; a deeper value would exhaust Python's recursion in the checks that walk it
#: (JSON Schema, the located messages), which a file must never make rbt do
MAX_DEPTH = 100
TOO_DEEP = f"nested more than {MAX_DEPTH} levels deep (arrays and objects in one another): not read"


def too_deep(value: Any, limit: int = MAX_DEPTH) -> str | None:
    """The top-level field (``""``: the value itself) under which ``value`` nests deeper than
    ``limit`` levels, or None. Walked without recursion."""
    stack: list[tuple[Any, int, str]] = [(value, 1, "")]
    while stack:
        item, depth, top = stack.pop()
        if isinstance(item, dict):
            children: Any = item.items()
        elif isinstance(item, list):
            children = enumerate(item)
        else:
            continue
        if depth > limit:
            return top
        for key, child in children:
            if isinstance(child, (dict, list)):
                at = top if depth > 1 else (f"[{key}]" if isinstance(item, list) else str(key))
                stack.append((child, depth + 1, at))
    return None


def _fail(name: str, message: str, *, path: str = "") -> ParsedDocument:
    return ParsedDocument(name, None, (Problem(name, path=path, message=message),))
