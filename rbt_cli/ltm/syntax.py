"""The small languages inside LTM strings: child references, condition ids, placeholders, node names.

Every checker here is a pure function of one string that returns messages (never raises), so the
validator can attach them to a file, node and JSON path. :func:`parse_child` is the raising variant
for callers outside the validator (e.g. a scenario naming ``sort_box_root{box=b_box}``).

Child references::

    A(pick {box})                  an action leaf; the label is everything between "A(" and the final ")"
    sort_box_sequence              another node of the LTM
    sort_box_root{box=b_box}       a node, binding its placeholder {box} to the literal "b_box"
    sort_box_root{box={item}}      ... passing the parent's own binding {item} through
    pick_place{obj=red box, to=bin_2}   several bindings, comma-separated; white space around is ignored

A binding value is either exactly ``{param}`` or a literal holding no ``{``, ``}``, ``,`` or ``=``.
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Literal

from rbt_cli.errors import LtmError, Problem
from rbt_cli.ltm.model import ActionRef, ChildRef, NodeRef
from rbt_cli.ltm.template import IDENT, PLACEHOLDER
from rbt_cli.text import escape

ROOT_WORD = "root"
_ROOT_SPLIT = re.compile(r"[_\- ]")


def quote(text: str) -> str:
    """``'text'`` with control characters escaped, for use inside messages."""
    return f"'{escape(text)}'"


def did_you_mean(word: str, candidates: Iterable[str], *, wrap: str = "'{}'", cutoff: float = 0.6) -> str:
    """`` (did you mean 'x'?)`` for the closest candidate, or ``""`` when nothing is close."""
    pool = list(candidates)
    if word in pool:
        return ""
    lowered = {c.lower(): c for c in pool}
    best = lowered.get(word.lower())
    if best is None:
        matches = difflib.get_close_matches(word, pool, n=1, cutoff=cutoff)
        if not matches:
            return ""
        best = matches[0]
    return f" (did you mean {wrap.format(escape(best))}?)"


def is_root(name: str) -> bool:
    """A root holds the word ``root`` as a token (split on ``_``, ``-``, space; any case).

    ``rbt_root``, ``Sort-Box-ROOT`` and ``root`` are roots; ``uproot_weeds`` and ``rooted`` are not.
    """
    return any(token.casefold() == ROOT_WORD for token in _ROOT_SPLIT.split(name))


# -- names ---------------------------------------------------------------------------------------


_CONTROL = re.compile("[\x00-\x1f\x7f-\x9f]")  # exactly Unicode category Cc
_SURROGATE = re.compile("[\ud800-\udfff]")
# Names most LTMs use (words joined by _ - . or one space): no rule can fail for them.
_PLAIN_NAME = re.compile(r"[A-Za-z0-9_\-]+(?:[ .][A-Za-z0-9_\-]+)*\Z")


def name_problems(name: str) -> list[str]:
    """Every rule a node name breaks (SPEC §1), one message each; ``[]`` for a good name."""
    if _PLAIN_NAME.match(name):
        return []
    if name == "":
        return ["name must not be empty"]
    out: list[str] = []
    if name != name.strip():
        out.append("name has leading or trailing white space")
    control = _CONTROL.search(name)
    if control is not None:
        out.append(f"name contains a control character ({escape(control.group())})")
    surrogate = _SURROGATE.search(name)
    if surrogate is not None:
        out.append(f"name contains a lone surrogate ({escape(surrogate.group())})")
    for bad in ("/", "\\", ".."):
        if bad in name:
            out.append(f"name must not contain '{bad}'")
    if name.startswith("A(") and name.endswith(")"):
        out.append("name must not have the form A(...), which writes an action")
    if "{" in name or "}" in name:
        out.append("name must not contain '{' or '}' (braces hold the bindings of a child reference)")
    return out


# -- placeholders --------------------------------------------------------------------------------


def brace_problems(text: str) -> list[str]:
    """Messages for every ``{`` or ``}`` in ``text`` that is not ``{ident}``, ``{{`` or ``}}``.

    Scans exactly as :data:`rbt_cli.ltm.template.PLACEHOLDER` does, so what passes here is what the
    Instantiator will substitute.
    """
    out: list[str] = []
    i = 0
    n = len(text)
    while i < n:
        ch = text[i]
        if ch not in "{}":
            i += 1
            continue
        m = PLACEHOLDER.match(text, i)
        if m is not None:
            i = m.end()
            continue
        if ch == "}":
            out.append(f"unmatched '}}' at character {i + 1} (write '}}}}' for a literal brace)")
            i += 1
            continue
        close = text.find("}", i + 1)
        if close == -1:
            out.append(f"unmatched '{{' at character {i + 1} (write '{{{{' for a literal brace)")
            break
        snippet = text[i : close + 1]
        if len(snippet) > 40:
            snippet = snippet[:37] + "..."
        out.append(
            f"malformed placeholder {quote(snippet)} at character {i + 1}: write {{name}} with a name of "
            "letters, digits and _ not starting with a digit (write '{{' and '}}' for literal braces)"
        )
        i = close + 1
    return out


def text_problems(text: str, what: str) -> tuple[list[str], list[str]]:
    """(errors, warnings) for a label that will become a tree node: braces, surrogates, controls."""
    errors = brace_problems(text) if ("{" in text or "}" in text) else []
    warnings: list[str] = []
    surrogate = _SURROGATE.search(text)
    if surrogate is not None:
        errors.append(
            f"{what} contains a lone surrogate ({escape(surrogate.group())}), which cannot be printed"
        )
    control = _CONTROL.search(text)
    if control is not None:
        warnings.append(f"{what} contains a control character ({escape(control.group())})")
    return errors, warnings


# -- child references ----------------------------------------------------------------------------


@dataclass(frozen=True)
class ChildParse:
    """The outcome of reading one child reference: the reference (``None`` when unusable) and messages."""

    ref: ChildRef | None
    errors: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()


def _action(text: str) -> ChildParse:
    label = text[2:-1]
    if not label.strip():
        return ChildParse(None, ("action label must not be blank: write A(label), e.g. A(pick box)",))
    errors, warnings = text_problems(label, "action label")
    if label != label.strip():
        warnings.append("action label has leading or trailing white space")
    depth = 0
    for ch in label:
        depth += 1 if ch == "(" else -1 if ch == ")" else 0
        if depth < 0:
            break
    if depth != 0:
        warnings.append(
            "action label has unbalanced parentheses (the label runs from 'A(' to the final ')'; "
            "is this two actions in one string?)"
        )
    return ChildParse(None if errors else ActionRef(label), tuple(errors), tuple(warnings))


def _bindings(body: str) -> tuple[tuple[tuple[str, str], ...], list[str]]:
    if not body.strip():
        return (), ["empty bindings '{}': write name{key=value} or just the name"]
    errors: list[str] = []
    out: list[tuple[str, str]] = []
    seen: set[str] = set()
    for part in body.split(","):
        item = part.strip()
        if not item:
            errors.append("empty binding between commas")
            continue
        key, eq, value = (s.strip() for s in item.partition("="))
        if not eq:
            errors.append(f"binding {quote(item)} needs the form key=value")
            continue
        if not IDENT.match(key):
            errors.append(
                f"binding key {quote(key)} is not a placeholder name (letters, digits and _, "
                "not starting with a digit)"
            )
            continue
        if key in seen:
            errors.append(f"binding {quote(key)} is given twice")
            continue
        seen.add(key)
        if not value:
            errors.append(f"binding {quote(key)} has no value")
            continue
        if "{" in value or "}" in value:
            inner = value[1:-1]
            if not (value.startswith("{") and value.endswith("}") and IDENT.match(inner)):
                errors.append(
                    f"binding value {quote(value)} must be a literal without braces, or exactly {{param}} "
                    "to pass the parent's binding through"
                )
                continue
        elif "=" in value:
            errors.append(f"binding value {quote(value)} must not contain '='")
            continue
        out.append((key, value))
    return tuple(out), errors


def read_child(text: str) -> ChildParse:
    """Read one entry of ``children``: ``A(label)``, ``name`` or ``name{key=value, ...}``."""
    if text == "":
        return ChildParse(None, ("child reference must not be empty",))
    if text.startswith("A(") and text.endswith(")"):
        return _action(text)
    if text != text.strip():
        return ChildParse(None, (f"child reference {quote(text)} has leading or trailing white space",))
    brace = text.find("{")
    if brace == -1:
        if "}" in text:
            return ChildParse(None, (f"unmatched '}}' in child reference {quote(text)}",))
        return ChildParse(NodeRef(text))
    name = text[:brace]
    if not name:
        return ChildParse(None, (f"child reference {quote(text)} has bindings but no node name",))
    if name != name.rstrip():
        return ChildParse(None, (f"no white space allowed between the node name and '{{' in {quote(text)}",))
    if not text.endswith("}"):
        return ChildParse(None, (f"bindings in {quote(text)} must end with '}}'",))
    bindings, errors = _bindings(text[brace + 1 : -1])
    if errors:
        return ChildParse(None, tuple(errors))
    return ChildParse(NodeRef(name, bindings))


def parse_child(text: str) -> ChildRef:
    """Parse a child reference; raise :class:`LtmError` (no file, no path) listing what is wrong.

    >>> parse_child("A(pick {box})")
    ActionRef(label='pick {box}')
    >>> parse_child("sort_box_root{box=b_box}")
    NodeRef(name='sort_box_root', bindings=(('box', 'b_box'),))
    """
    result = read_child(text)
    if result.ref is None:
        raise LtmError([Problem(file="", message=m) for m in result.errors])
    return result.ref


def format_child(ref: ChildRef) -> str:
    """The text that :func:`parse_child` reads back as ``ref``."""
    if isinstance(ref, ActionRef):
        return f"A({ref.label})"
    if not ref.bindings:
        return ref.name
    return ref.name + "{" + ", ".join(f"{k}={v}" for k, v in ref.bindings) + "}"


def child_placeholders(ref: NodeRef) -> tuple[str, ...]:
    """The parent placeholders a reference passes through (binding values written ``{param}``)."""
    return tuple(v[1:-1] for _, v in ref.bindings if v.startswith("{"))


# -- condition ids -------------------------------------------------------------------------------

ConditionKind = Literal["C", "G"]


@dataclass(frozen=True)
class ConditionId:
    """``C_ij`` (precondition j of child i) or ``G_ij`` (postcondition j of child i); 1-based."""

    kind: ConditionKind
    child: int
    j: int

    def __str__(self) -> str:
        if self.child < 10 and self.j < 10:
            return f"{self.kind}_{self.child}{self.j}"
        return f"{self.kind}_{self.child}_{self.j}"


_COMPACT_FAST = re.compile(r"([CG])_([1-9])([1-9])\Z")
_COMPACT = re.compile(r"([CG])_([0-9]+)\Z")
_SPLIT = re.compile(r"([CG])_([0-9]+)_([0-9]+)\Z")
_MAX_INDEX_DIGITS = 6  # no node has a million children; keeps int() away from huge strings
_ID_HELP = "C_ij is precondition j of child i, G_ij postcondition j of child i"


def _splits(kind: str, digits: str) -> list[str]:
    return [
        f"{kind}_{digits[:k]}_{digits[k:]}"
        for k in range(1, len(digits))
        if not digits[:k].startswith("0") and not digits[k:].startswith("0")
    ]


def _or_list(items: Sequence[str]) -> str:
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " or " + items[-1]


def read_condition_id(text: str) -> ConditionId | str:
    """A :class:`ConditionId`, or the message saying why ``text`` is not one."""
    m = _COMPACT_FAST.match(text)
    if m is not None:  # the common case, C_ij with digits 1-9
        kind, i, j = m.groups()
        return ConditionId("C" if kind == "C" else "G", int(i), int(j))
    shown = quote(text)
    m = _SPLIT.match(text)
    if m is not None:
        kind, si, sj = m.groups()
        if len(si) > _MAX_INDEX_DIGITS or len(sj) > _MAX_INDEX_DIGITS:
            return f"{shown}: index too large"
        if (si.startswith("0") and si != "0") or (sj.startswith("0") and sj != "0"):
            return f"{shown}: indices must not have leading zeros"
        i, j = int(si), int(sj)
        if i == 0 or j == 0:
            return f"{shown}: indices count from 1"
        return ConditionId("C" if kind == "C" else "G", i, j)
    m = _COMPACT.match(text)
    if m is not None:
        kind, digits = m.groups()
        if len(digits) == 1:
            return f"{shown} needs two indices, child and condition: e.g. {kind}_{digits}1 ({_ID_HELP})"
        if len(digits) > 2:
            options = _splits(kind, digits)
            if len(digits) > _MAX_INDEX_DIGITS * 2 or not options:
                return f"{shown} is ambiguous: separate the two indices with an underscore, {kind}_i_j"
            if len(options) > 3:
                options = [*options[:3], "..."]
            return f"{shown} is ambiguous: write {_or_list(options)}"
        if "0" in digits:
            return (
                f"{shown}: indices count from 1 (the compact form {kind}_ij takes digits 1 to 9; "
                f"write {kind}_i_j for an index of 10 or more)"
            )
        return ConditionId("C" if kind == "C" else "G", int(digits[0]), int(digits[1]))
    upper = text.upper()
    if upper != text and not isinstance(read_condition_id(upper), str):
        return f"{shown} is not a condition id (did you mean {quote(upper)}?)"
    return f"{shown} is not a condition id ({_ID_HELP})"


def looks_like_condition_id(text: str) -> bool:
    return isinstance(read_condition_id(text), ConditionId)
