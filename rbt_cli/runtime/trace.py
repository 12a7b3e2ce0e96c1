"""``rbt run --trace FILE.jsonl``: the trace, one JSON object per line (JSON Lines), format version 2.

Every line is a record with a ``"record"`` field (the JSON Schema: ``rbt schema trace``,
``rbt_cli/schemas/trace.schema.json``):

- line 1, ``"header"``: ``format_version`` (2), ``rbt`` (its version), ``scenario`` (the path as given),
  ``name`` (the scenario's), ``mode``, ``seed``, ``task``, ``subtasks`` (names, in scenario order) and
  ``tree``: the static tree before any load, depth first, each node ``{"path", "name", "kind"}``
  (kind: sequence, fallback, parallel, decorator, condition, action);
- one ``"tick"`` record per tick: the fields of :meth:`TickRecord.as_dict` (``statuses`` keyed by
  node paths, below), ``world`` (what was sensed at the start of the tick: ``objects`` {name:
  {position, orientation}}, ``gripper``, ``holding``, ``skill`` {verb, params, phase} or null; lengths
  rounded to 0.1 mm, quaternions to 1e-4) and ``skill_events`` (below);
- last, ``"summary"``: the ``--format json`` summary (:meth:`RunResult.summary`; its ``format_version``
  is the summary's own). Written whenever the run ends with a result, Ctrl-C included; a run that
  stops with an error has no summary line.

Each line is written with one ``write`` and flushed at once, so a killed run leaves whole lines.

**Reading.** A trace is data from anyone (traces are shared for review): every reader decodes a line
with :func:`decode_line` and checks it with :func:`record_problems` (the schema of its kind, numbers
finite and below :data:`MAX_NUMBER`, a header's trees), and reports :func:`located` problems: file,
line, the field's JSON path. Nothing a trace names is opened here. The readers are here too, beside
the writer: :func:`read_trace` (a whole format-2 trace, for ``rbt report``), :func:`read_tick` and
:func:`read_header` (one tick, format 1 or 2, for ``rbt show --trace``); a file that is no trace is a
:class:`TraceError`.

**Node paths.** A node's path is its steps from the root joined by ``/``; a step is the node's name
with ``\\`` , ``/`` and ``#`` escaped by a backslash (``\\\\``, ``\\/``, ``\\#``), followed by ``#k``
when it is the (k+1)-th of its siblings with that name (k >= 1; the first has no suffix). So
``rbt_root/parallel_1/A(execute subtree)`` and ``rbt_root/seq/pick#1`` (the second ``pick`` under
``seq``); a name ``a/b`` is the step ``a\\/b``. :func:`node_path` builds one, :func:`split_path` reads
one back.

**Skill events**, derived from consecutive observations (``time``: the sim time of the observation
that saw it): ``grasped`` (holding went from nothing, or another object, to the object),
``released`` (holding went from the object to nothing or another one), ``slipped`` (a release in a
tick whose events give a reason mentioning "slipped"), and ``settled`` (a released or slipped
object's position moved less than :data:`SETTLE_M` since the previous tick; reported once per
release).
"""

from __future__ import annotations

import contextlib
import fcntl
import functools
import json
import math
import os
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

from rbt_cli.errors import Problem, RbtError, RunError
from rbt_cli.files import destination, is_descriptor, open_output, refusal
from rbt_cli.ltm.jsontext import TOO_DEEP, too_deep
from rbt_cli.runtime.observers import Observer
from rbt_cli.runtime.records import RunResult, TickRecord
from rbt_cli.scenario.model import Scenario
from rbt_cli.text import shorten
from rbt_cli.tree.instantiate import PlanNode, find_slot, replace_at
from rbt_cli.worlds.base import Observation

if TYPE_CHECKING:
    from py_trees.behaviour import Behaviour

#: The trace's line format (the header's ``format_version``); format 1 had tick lines only, no
#: ``record`` field, and dotted child-index paths ("0.1.0") in ``statuses``.
TRACE_FORMAT_VERSION = 2
#: A released object has settled when it moved less than this (metres) from one tick to the next.
SETTLE_M = 1e-4
_ESCAPES = str.maketrans({"\\": "\\\\", "/": "\\/", "#": "\\#"})


#: One line of a trace; a tree of 100,000 nodes stays well below.
MAX_LINE = 16 * 1024 * 1024
#: No number of a trace reaches this magnitude (a tick's nanoseconds stay below it for 292 years): a
#: reader refuses a line with a larger one, or a JSON number a parser reads as infinity (1e400).
MAX_NUMBER = 2**63
#: The shape of each record kind: the trace's JSON Schema (``rbt schema trace``), the summary's own
#: (``rbt schema run``).
_SCHEMAS = {"header": "trace", "tick": "trace", "summary": "run"}


def _no_constant(token: str) -> Any:
    raise ValueError(f"{token} is not a number a trace holds (JSON has no NaN or Infinity)")


def decode_line(raw: bytes | str) -> Any:
    """One trace line, read strictly, as the writer writes them: UTF-8 JSON with finite numbers.
    ValueError says what is wrong (not UTF-8, not JSON, NaN, nested too deeply to be a record, an
    integer too long to read). What the line holds is checked by :func:`record_problems`."""
    try:
        text = raw.decode("utf-8") if isinstance(raw, bytes) else raw
    except UnicodeDecodeError:
        raise ValueError("is not UTF-8 text") from None
    try:
        value = json.loads(text, parse_constant=_no_constant)
    except RecursionError:
        raise ValueError(f"is {TOO_DEEP}") from None
    except json.JSONDecodeError as e:
        raise ValueError(f"is not JSON ({e.msg} at column {e.colno})") from None
    except ValueError as e:  # Python's limit on the digits of an integer read from text
        if "digits" not in str(e):
            raise
        raise ValueError("holds an integer too long to be a number a trace holds") from None
    if (deep := too_deep(value)) is not None:
        raise ValueError(f"is {TOO_DEEP}" + (f" (field '{deep}')" if deep else ""))
    return value


def _schema_file(name: str) -> dict[str, Any]:
    from importlib import resources

    text = resources.files("rbt_cli.schemas").joinpath(f"{name}.schema.json").read_text(encoding="utf-8")
    data: dict[str, Any] = json.loads(text)
    return data


def _inlined(node: Any, defs: Mapping[str, Any]) -> Any:
    """``node`` with every local ``$ref`` replaced by what it names: the schemas have no cycles, and
    jsonschema checks an inlined schema about twice as fast (a trace has a record per tick)."""
    if isinstance(node, dict):
        ref = node.get("$ref")
        rest = {k: _inlined(v, defs) for k, v in node.items() if k not in ("$ref", "$defs")}
        if isinstance(ref, str) and ref.startswith("#/$defs/"):
            return {**_inlined(defs[ref.removeprefix("#/$defs/")], defs), **rest}
        return rest
    if isinstance(node, list):
        return [_inlined(v, defs) for v in node]
    return node


@functools.cache
def _validator(kind: str) -> Any:
    """The compiled validator of one record kind, built once per process."""
    from jsonschema import Draft202012Validator  # imported late: it is slow to import

    schema = _schema_file(_SCHEMAS.get(kind, "trace"))
    defs = schema.get("$defs", {})
    if kind == "summary":  # the run summary, and the trace's "record" field
        body = _inlined(schema, defs)
        body["properties"]["record"] = {"const": "summary"}
    elif kind == "tick1":  # format 1: a tick record of fewer fields, statuses by dotted child indices
        body = _inlined(defs["tick"], defs)
        body["required"] = ["tick", "status"]
        del body["properties"]["record"]
        body["properties"]["statuses"]["propertyNames"] = {"type": "string", "pattern": r"^0(\.[0-9]+)*$"}
    else:
        body = _inlined(defs[kind], defs)
    return Draft202012Validator(body)


@functools.lru_cache(maxsize=4096)
def _object_problems(state: str) -> tuple[tuple[tuple[str | int, ...], str], ...]:
    """``(path inside it, message)`` of one ``world.objects`` entry of a tick, given as sorted JSON."""
    schema = _validator("tick").schema["properties"]["world"]["properties"]["objects"]
    check = _validator("tick").evolve(schema=schema["additionalProperties"])
    return tuple((tuple(e.absolute_path), _message(e)) for e in check.iter_errors(json.loads(state)))


def _where(parts: Iterable[str | int]) -> str:
    """``priorities['sort b_box']``, ``events[0].to``: a JSON path inside a record."""
    out = ""
    for part in parts:
        if isinstance(part, int):
            out += f"[{part}]"
        elif part.isidentifier():
            out += f".{part}" if out else part
        else:
            out += f"[{json.dumps(part, ensure_ascii=False)}]"
    return out


def spelled(value: Any) -> str:
    """A value as the file spells it (JSON), shortened: a message never quotes a huge value whole."""
    if isinstance(value, (dict, list)):
        return "an object" if isinstance(value, dict) else "a list"
    return shorten(json.dumps(value, ensure_ascii=False), 60)


_TYPES = {
    "integer": "an integer",
    "number": "a number",
    "string": "a string",
    "boolean": "true or false",
    "array": "a list",
    "object": "an object",
    "null": "null",
}


def _message(e: Any) -> str:
    """One jsonschema error in words, naming the value as JSON."""
    value, keyword = e.instance, e.validator
    if keyword == "type":
        wanted = e.validator_value if isinstance(e.validator_value, list) else [e.validator_value]
        return f"{spelled(value)} is not {' or '.join(_TYPES.get(str(t), str(t)) for t in wanted)}"
    if keyword == "required":  # one error per missing field
        return str(e.message).replace(" is a required property", " is missing")
    if keyword == "additionalProperties":
        known = set(e.schema.get("properties", {}))
        extra = [k for k in value if k not in known] if isinstance(value, dict) else []
        return "unknown field " + ", ".join(f"'{shorten(k, 60)}'" for k in extra)
    if keyword == "enum":
        return f"{spelled(value)} is not one of {', '.join(str(a) for a in e.validator_value)}"
    if keyword == "const":
        return f"{spelled(value)} is not {json.dumps(e.validator_value)}"
    if keyword == "minimum":
        return f"{spelled(value)} is below {e.validator_value}"
    if keyword in ("minItems", "maxItems"):
        shape = {3: "[x, y, z]", 4: "[x, y, z, w]"}.get(e.schema.get("maxItems"))
        if shape and e.schema.get("minItems") == e.schema.get("maxItems"):
            return f"a list of {len(value)} is not {shape}"
        return f"a list of {len(value)} is " + ("empty" if not value else "too long")
    if keyword == "pattern":
        what = "a node path" if "/" in str(e.validator_value) else "a dotted path of child indices"
        return f"{spelled(value)} is not {what} (see rbt schema trace)"
    if keyword == "propertyNames":
        return "a key " + _message(e.context[0]) if e.context else "a key is not a node path"
    if keyword == "anyOf" and e.context:
        return _message(min(e.context, key=lambda c: c.validator == "type"))
    return shorten(str(e.message), 200)


def _numbers(value: Any, path: list[str | int]) -> Iterator[tuple[list[str | int], str]]:
    """Every number of ``value`` the writer never writes: not finite (1e400), or beyond MAX_NUMBER."""
    if isinstance(value, float) and not (math.isfinite(value) and abs(value) < MAX_NUMBER):
        said = (
            "is too large a number (it reads as infinity)" if math.isinf(value) else f"{value:g} is too large"
        )
        yield path, f"{said}: a trace's numbers stay below 2^63"
    elif isinstance(value, int) and not isinstance(value, bool) and abs(value) >= MAX_NUMBER:
        yield path, f"{shorten(str(value), 40)} is too large: a trace's numbers stay below 2^63"
    elif isinstance(value, dict):
        for k, v in value.items():
            yield from _numbers(v, [*path, k])
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from _numbers(v, [*path, i])


def _tree_problems(nodes: Sequence[Any], where: str) -> list[tuple[str, str]]:
    """A header's node list that is not one tree, depth first (the schema checked each node): each
    node's parent comes before it, one root first, no path twice."""
    seen: set[str] = set()
    for i, n in enumerate(nodes):
        steps = split_path(n["path"])
        if i == 0 and len(steps) != 1:
            return [(f"{where}[0].path", f"{spelled(n['path'])} is not a root (the first node is the root)")]
        if i > 0 and (len(steps) == 1 or node_path(steps[:-1]) not in seen):
            said = "a second root" if len(steps) == 1 else "comes before its parent (or has none)"
            return [(f"{where}[{i}].path", f"{spelled(n['path'])}: {said}")]
        if n["path"] in seen:
            return [(f"{where}[{i}].path", f"{spelled(n['path'])} is there twice")]
        seen.add(n["path"])
    return []


def record_problems(record: Any, version: int = TRACE_FORMAT_VERSION) -> list[tuple[str, str]]:
    """``(JSON path, message)`` of what is wrong with one decoded line of a trace, in a stable order,
    or ``[]``: its shape and types against the schema of its kind, numbers the writer never writes, a
    header's trees. The one checker every trace reader runs on what it reads. ``version`` 1: a line
    of a format-1 trace (tick records only, statuses by dotted child indices)."""
    if not isinstance(record, dict):
        return [("", f"{spelled(record)} is not a trace record (a JSON object)")]
    kind = record.get("record") if version >= 2 else "tick1"
    if kind not in (*_SCHEMAS, "tick1"):
        return [("record", f'{spelled(kind)} is not "header", "tick" or "summary"')]
    found = [(p, m) for p, m in _numbers(record, [])]
    said = {tuple(p) for p, _ in found}  # a number too large is not also "not an integer"
    world = record.get("world") if kind == "tick" else None
    objects = world.get("objects") if isinstance(world, dict) else None
    if isinstance(objects, dict):  # each checked once per distinct state: most rest most of the time
        record = {**record, "world": {**record["world"], "objects": {}}}
        for name, state in objects.items():
            for p, m in _object_problems(json.dumps(state, sort_keys=True)):
                found += [] if (where := ("world", "objects", name, *p)) in said else [(list(where), m)]
    errors = _validator(kind).iter_errors(record)
    found += [(list(e.absolute_path), _message(e)) for e in errors if tuple(e.absolute_path) not in said]
    out = [(_where(p), m) for p, m in found]
    if kind == "header" and not out:
        out += _tree_problems(record["tree"], "tree")
        for name, nodes in record["subtrees"].items():
            if nodes:
                out += _tree_problems(nodes, _where(["subtrees", name]))
    return sorted(dict.fromkeys(out))


#: The problems of one line shown at most (a tick of 100,000 bad statuses is not 100,000 lines).
MAX_SHOWN = 10


def located(shown: str, number: int, problems: Sequence[tuple[str, str]]) -> list[Problem]:
    """``problems`` of line ``number`` of the trace ``shown`` (from :func:`record_problems`), one
    :class:`Problem` each, at most :data:`MAX_SHOWN` and then how many more there are."""
    out = [
        Problem(shown, path=f"line {number}", message=f"{where}: {said}" if where else said)
        for where, said in problems[:MAX_SHOWN]
    ]
    if len(problems) > MAX_SHOWN:
        out.append(
            Problem(shown, path=f"line {number}", message=f"and {len(problems) - MAX_SHOWN} more problems")
        )
    return out


# -- reading a trace file --------------------------------------------------------------------------------


class TraceError(RbtError):
    """A trace file is unreadable, is not a trace, or has no record where one is asked for."""


def _fail(shown: str, message: str, line: int | None = None) -> TraceError:
    return TraceError(Problem(shown, path=f"line {line}" if line is not None else "", message=message))


def _open(path: Path, shown: str) -> IO[bytes]:
    """The trace at ``path`` open for reading; a folder, a FIFO, a device or a file bigger than rbt
    writes is refused unopened (``rbt_cli.files.refusal``)."""
    if path.is_dir():
        raise _fail(shown, "is a folder, not a trace file (rbt run --trace FILE.jsonl writes one)")
    why = refusal(path, "a trace file")
    if why:
        there = not why.startswith(("does not exist", "cannot be read"))
        raise _fail(shown, why + ("; refused unread" if there else ""))
    try:
        return open(path, "rb")
    except FileNotFoundError:
        raise _fail(shown, "does not exist") from None
    except OSError as e:
        raise _fail(shown, f"cannot be read: {e.strerror}") from None


def _lines(path: Path, shown: str) -> Iterator[tuple[int, bytes]]:
    """The non-blank lines of the trace at ``path``, numbered; a line over :data:`MAX_LINE` is refused."""
    with _open(path, shown) as f:
        number = 0
        while True:
            raw = f.readline(MAX_LINE + 1)
            if not raw:
                return
            number += 1
            if len(raw) > MAX_LINE:
                raise _fail(shown, f"is longer than {MAX_LINE:,} bytes (not a trace line)", number)
            if raw.strip():
                yield number, raw


def _decoded(raw: bytes, shown: str, number: int) -> Any:
    try:
        return decode_line(raw)
    except ValueError as e:
        said = str(e)
        if said.startswith("is not JSON") and number == 1:
            said = "is not a trace: its first line " + said
        elif said == "is not UTF-8 text":
            said += ": not a JSON Lines trace"
        raise _fail(shown, said, number) from None


def _is_header(record: Any) -> bool:
    return isinstance(record, dict) and record.get("record") == "header"


def _version(record: Any, shown: str, formats: tuple[int, ...]) -> int:
    """The format of a trace whose first line is ``record``: 2 with a header, 1 without one (when
    ``formats`` allows it)."""
    if not _is_header(record):
        if isinstance(record, dict) and isinstance(record.get("tick"), int):
            if 1 in formats:
                return 1
            raise _fail(
                shown,
                "is a format-1 trace (no header line): the report needs format 2; "
                "record it again with this rbt (rbt run --trace)",
                1,
            )
        raise _fail(shown, 'is not a trace: its first line is not a header ({"record": "header", ...})', 1)
    version = record.get("format_version")
    if version != TRACE_FORMAT_VERSION:
        readable = " or ".join(str(f) for f in formats)
        raise _fail(
            shown, f"trace format {spelled(version)} is not supported (this rbt reads format {readable})", 1
        )
    return TRACE_FORMAT_VERSION


def _check(record: Any, version: int, shown: str, number: int) -> None:
    """Every problem the one trace checker finds on line ``number``, located."""
    problems = record_problems(record, version)
    if problems:
        raise TraceError(located(shown, number, problems))


@dataclass
class Trace:
    """A trace read whole: ``ticks`` are the tick records in file order, ``summary`` None when the run
    was interrupted (no summary line); ``notes`` say what was dropped or odd."""

    path: Path
    header: dict[str, Any]
    ticks: list[dict[str, Any]]
    summary: dict[str, Any] | None
    notes: list[str] = field(default_factory=list)

    @property
    def interrupted(self) -> bool:
        """No summary line, or a summary that says the run was stopped (Ctrl-C)."""
        return self.summary is None or self.summary.get("outcome") == "interrupted"


def read_trace(path: str | os.PathLike[str]) -> Trace:
    """The format-2 trace at ``path``, every line checked. A trace without its summary line is an
    interrupted run: read up to its last whole tick; a last line cut mid-way (a killed writer) is
    dropped with a note. :class:`TraceError` (file, line, what) when it is not a trace."""
    path = Path(path)
    shown = os.fspath(path)
    header: dict[str, Any] | None = None
    ticks: list[dict[str, Any]] = []
    summary: dict[str, Any] | None = None
    notes: list[str] = []
    for number, raw in _lines(path, shown):
        try:
            record = _decoded(raw, shown, number)
        except TraceError as e:
            if "is not JSON" in e.problems[0].message and not raw.endswith(b"\n") and ticks:
                notes.append(f"line {number} is cut off (the run was killed while writing it): dropped")
                break
            raise
        if header is None:
            _version(record, shown, (TRACE_FORMAT_VERSION,))
            _check(record, TRACE_FORMAT_VERSION, shown, 1)
            header = record
            continue
        kind = record.get("record") if isinstance(record, dict) else None
        _check(record, TRACE_FORMAT_VERSION, shown, number)
        if kind == "tick":
            if summary is not None:
                raise _fail(shown, "a tick record after the summary line", number)
            ticks.append(record)
        elif kind == "summary":
            if summary is not None:
                raise _fail(shown, "a second summary line", number)
            summary = record
        elif kind == "header":
            raise _fail(shown, "a second header line (two traces in one file?)", number)
        else:
            raise _fail(shown, f"is not a trace record (record {kind!r})", number)
    if header is None:
        raise _fail(shown, "is empty: not a trace")
    if not ticks:
        raise _fail(shown, "holds no tick records (the run stopped before its first tick)")
    return Trace(path, header, ticks, summary, notes)


def read_tick(path: str | os.PathLike[str], tick: int) -> dict[str, Any]:
    """The record of ``tick`` in the trace at ``path`` (format 1 or 2), with ``format_version`` added.
    Every line read up to it is checked: a bad one is a :class:`TraceError` naming the line and the
    field."""
    path = Path(path)
    shown = os.fspath(path)
    seen: list[int] = []
    version = 1
    for number, raw in _lines(path, shown):
        record = _decoded(raw, shown, number)
        if number == 1 and _is_header(record):
            version = _version(record, shown, (1, TRACE_FORMAT_VERSION))
        _check(record, version, shown, number)
        if version >= 2 and record["record"] != "tick":
            if record["record"] == "header" and number > 1:
                raise _fail(shown, "a second header line (two traces in one file?)", number)
            continue
        if record["tick"] == tick:
            return {**record, "format_version": version}
        seen.append(record["tick"])
    if not seen:
        raise _fail(shown, "holds no trace records")
    raise _fail(shown, f"has no record of tick {tick} (it holds ticks {min(seen)} to {max(seen)})")


def read_header(path: str | os.PathLike[str]) -> dict[str, Any] | None:
    """The header record of a format-2 trace (its first line, checked), or None for a format-1 trace
    (or a first line that is not JSON: :func:`read_tick` says what is wrong with it)."""
    path = Path(path)
    shown = os.fspath(path)
    for number, raw in _lines(path, shown):
        try:
            record = decode_line(raw)
        except ValueError:
            return None
        if number > 1 or not _is_header(record):
            return None
        _version(record, shown, (1, TRACE_FORMAT_VERSION))
        _check(record, TRACE_FORMAT_VERSION, shown, 1)
        return dict(record)
    return None


# -- node paths -------------------------------------------------------------------------------------------


def node_step(name: str, k: int) -> str:
    """One step of a node path: ``name`` escaped, plus ``#k`` for the (k+1)-th same-named sibling."""
    step = name.translate(_ESCAPES)
    return f"{step}#{k}" if k else step


def node_path(steps: Iterable[tuple[str, int]]) -> str:
    """The path of ``[(name, k), ...]`` from the root (see the module docstring)."""
    return "/".join(node_step(name, k) for name, k in steps)


def split_path(path: str) -> list[tuple[str, int]]:
    """The ``[(name, k), ...]`` steps of a node path; ValueError if it is not one."""
    steps: list[tuple[str, int]] = []
    name: list[str] = []
    index: str | None = None  # the digits after an unescaped '#', if one was seen
    i = 0
    while i <= len(path):
        c = path[i] if i < len(path) else "/"
        if c == "/":
            if index is not None and (not index.isdigit() or int(index) < 1 or index != str(int(index))):
                raise ValueError(f"bad sibling index '#{index}' in node path {path!r}")
            steps.append(("".join(name), int(index) if index else 0))
            name, index = [], None
        elif index is not None:
            index += c
        elif c == "\\":
            if i + 1 >= len(path) or path[i + 1] not in "\\/#":
                raise ValueError(f"bad escape at {i} in node path {path!r}")
            name.append(path[i + 1])
            i += 1
        elif c == "#":
            index = ""
        else:
            name.append(c)
        i += 1
    return steps


def _named_children(children: Sequence[Any]) -> Iterator[tuple[int, Any, int]]:
    """``(child index, child, k)``: k counts the earlier siblings with the same name."""
    seen: dict[str, int] = {}
    for i, child in enumerate(children):
        k = seen.get(child.name, 0)
        seen[child.name] = k + 1
        yield i, child, k


def plan_paths(root: PlanNode) -> list[tuple[str, str, PlanNode]]:
    """``(dotted child-index path, node path, node)`` of every node of a plan, depth first."""
    out: list[tuple[str, str, PlanNode]] = []
    stack: list[tuple[PlanNode, str, str]] = [(root, "0", node_step(root.name, 0))]
    while stack:
        node, dotted, path = stack.pop()
        out.append((dotted, path, node))
        kids = [
            (c, f"{dotted}.{i}", f"{path}/{node_step(c.name, k)}")
            for i, c, k in _named_children(node.children)
        ]
        stack.extend(reversed(kids))
    return out


def tree_paths(root: Behaviour) -> dict[str, str]:
    """``{dotted child-index path: node path}`` of every node of a live py_trees tree."""
    out: dict[str, str] = {}
    stack: list[tuple[Behaviour, str, str]] = [(root, "0", node_step(root.name, 0))]
    while stack:
        node, dotted, path = stack.pop()
        out[dotted] = path
        stack.extend(
            (c, f"{dotted}.{i}", f"{path}/{node_step(c.name, k)}")
            for i, c, k in _named_children(node.children)
        )
    return out


# -- world state and skill events ---------------------------------------------------------------------------


def _vec(v: Sequence[float], digits: int = 4) -> list[float]:
    return [round(x, digits) for x in v]


def world_state(obs: Observation) -> dict[str, Any]:
    """The ``world`` field of a tick record but its objects (the writer serialises those itself, only
    when they moved): the gripper, what is held, the running skill."""
    skill = obs.skill
    return {
        "gripper": _vec(obs.gripper) if obs.gripper is not None else None,
        "holding": obs.holding,
        "skill": None
        if skill is None
        else {"verb": skill.verb, "params": dict(skill.params), "phase": skill.phase},
    }


class SkillEvents:
    """Derives grasped / released / slipped / settled from consecutive observations."""

    def __init__(self) -> None:
        self.holding: str | None = None
        self.falling: dict[str, tuple[float, float, float]] = {}  # released, not settled: last position

    def update(self, obs: Observation, events: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
        out: list[dict[str, Any]] = []
        t = round(obs.time, 6)
        before, now = self.holding, obs.holding
        for name, last in list(self.falling.items()):
            state = obs.objects.get(name)
            if state is None or name == now:
                del self.falling[name]
                continue
            p = state.position
            if max(abs(a - b) for a, b in zip(p, last, strict=True)) < SETTLE_M:
                out.append({"kind": "settled", "object": name, "time": t})
                del self.falling[name]
            else:
                self.falling[name] = p
        if before != now:
            if before is not None:
                slipped = any("slipped" in str(e.get("reason", "")) for e in events)
                out.append({"kind": "slipped" if slipped else "released", "object": before, "time": t})
                state = obs.objects.get(before)
                if state is not None:
                    self.falling[before] = state.position
            if now is not None:
                out.append({"kind": "grasped", "object": now, "time": t})
            self.holding = now
        return out


# -- the writer ---------------------------------------------------------------------------------------------


def _node(path: str, node: PlanNode) -> dict[str, Any]:
    """A header's entry for one node; ``ltm``: the node is an LTM node (not a wrapper or a leaf)."""
    out: dict[str, Any] = {"path": path, "name": node.name, "kind": str(node.kind)}
    if node.origin:
        out["ltm"] = True
    return out


def _dumps(record: dict[str, Any]) -> str:
    return json.dumps(record, separators=(",", ":"), ensure_ascii=False) + "\n"


class TraceWriter(Observer):
    """``--trace FILE.jsonl``: header, one record per tick, summary; each line flushed when written.

    It is given the plans the RBT was compiled from (the static tree and each subtask's), never the
    live tree: the header lists them, and a tick's statuses are named by the tree those plans make with
    the loaded subtask in the slot (worked out once per subtask, not per tick)."""

    def __init__(
        self, path: Path, plan: PlanNode | None = None, subtask_plans: Mapping[str, PlanNode] | None = None
    ) -> None:
        self.plan, self.subtask_plans = plan, dict(subtask_plans or {})
        self.slot = find_slot(plan) if plan is not None else None
        self.names: dict[str | None, dict[str, str]] = {}  # loaded subtask -> {dotted path: node path}
        self.events = SkillEvents()
        self.poses: dict[str, tuple[Any, str]] = {}  # name -> (pose, its JSON)
        self.path = path
        self.file: IO[str] = _open_locked(path)

    def _write(self, record: dict[str, Any]) -> None:
        self._put(_dumps(record))

    def _put(self, line: str) -> None:
        try:
            self.file.write(line)
            self.file.flush()
        except OSError as e:  # a full disk, a vanished mount: say which file, never a traceback
            raise RunError(Problem(str(self.path), message=f"cannot write the trace: {e.strerror}")) from None

    def _named(self, loaded: str | None) -> dict[str, str]:
        """``{dotted path: node path}`` of the tree with ``loaded`` in the slot."""
        names = self.names.get(loaded)
        if names is None and self.plan is not None:
            root = self.plan
            if self.slot is not None and loaded in self.subtask_plans:
                root = replace_at(root, self.slot, self.subtask_plans[loaded])
            names = self.names[loaded] = {dotted: path for dotted, path, _ in plan_paths(root)}
        return names or {}

    def started(self, scenario: Scenario) -> None:
        from rbt_cli import __version__

        tree = [_node(path, node) for _, path, node in plan_paths(self.plan)] if self.plan is not None else []
        self._write(
            {
                "record": "header",
                "format_version": TRACE_FORMAT_VERSION,
                "rbt": __version__,
                "scenario": str(scenario.path),
                "name": scenario.name,
                "mode": scenario.kind,
                "seed": scenario.world.seed,
                "task": scenario.task,
                "tree": tree,
                "subtasks": [s.name for s in scenario.subtasks],
                "subtrees": {
                    name: [_node(path, node) for _, path, node in plan_paths(plan)]
                    for name, plan in self.subtask_plans.items()
                },
                "slot": self._named(None).get(self.slot) if self.slot is not None else None,
            }
        )

    def _world(self, obs: Observation) -> str:
        """``world_state(obs)`` as JSON; an object's pose is serialised again only when it changed
        (most objects rest most of the time: this keeps the trace cheap)."""
        parts = []
        for name, s in obs.objects.items():
            key = (s.position, s.orientation, s.present)
            cached = self.poses.get(name)
            if cached is None or cached[0] != key:
                pose: dict[str, Any] = {"position": _vec(s.position), "orientation": _vec(s.orientation)}
                if not s.present:  # not in the scene (yet, or any more): where it was or will appear
                    pose["present"] = False
                cached = (key, json.dumps(name, ensure_ascii=False) + ":" + _dumps(pose)[:-1])
                self.poses[name] = cached
            parts.append(cached[1])
        rest = world_state(obs)
        return '{"objects":{' + ",".join(parts) + "}," + _dumps(rest)[1:-1]

    def ticked(self, record: TickRecord) -> None:
        out: dict[str, Any] = {"record": "tick", **record.as_dict()}
        if record.statuses is not None:
            paths = self._named(record.loaded)
            out["statuses"] = {paths[k]: v for k, v in record.statuses.items() if k in paths}
        obs = record.observation
        if obs is None:
            out["world"], out["skill_events"] = None, []
            self._write(out)
            return
        out["skill_events"] = self.events.update(obs, out["events"])
        line = _dumps(out)
        self._put(line[:-2] + ',"world":' + self._world(obs) + "}\n")

    def finished(self, result: RunResult) -> None:
        self._write({"record": "summary", **result.summary()})

    def close(self) -> None:
        with contextlib.suppress(OSError):  # the lock goes with the file
            self.file.close()


def _open_locked(path: Path) -> IO[str]:
    """``path`` opened for writing a trace, locked against a second writer (another run given the same
    ``--trace``): taken before the file is truncated, so the other run's trace stays whole."""
    try:
        fd = open_output(path, os.O_CREAT)  # a FIFO nobody reads: refused, not waited on
    except OSError as e:
        raise RunError(Problem(str(path), message=f"cannot write the trace: {e.strerror}")) from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        raise RunError(
            Problem(str(path), message="another run is writing this trace; give each its own")
        ) from None
    if not is_descriptor(destination(path)):  # /dev/stdout is written as it is open (>> appends)
        with contextlib.suppress(OSError):  # a pipe or a device: nothing to truncate
            os.ftruncate(fd, 0)
    return os.fdopen(fd, "w", encoding="utf-8")
