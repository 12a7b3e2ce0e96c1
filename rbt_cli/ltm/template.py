"""Template placeholders: ``{name}`` in labels and binding values, bound at instantiation.

Syntax: ``{ident}`` where ident matches ``[A-Za-z_][A-Za-z0-9_]*``. ``{{`` and ``}}`` are literal braces.
Anything else in braces is left as text (and flagged by the validator).
"""

from __future__ import annotations

import functools
import re
from collections.abc import Mapping

PLACEHOLDER = re.compile(r"\{\{|\}\}|\{([A-Za-z_][A-Za-z0-9_]*)\}")
IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


def placeholders(text: str) -> tuple[str, ...]:
    """The placeholder names in ``text``, in order of first appearance."""
    seen: dict[str, None] = {}
    for m in PLACEHOLDER.finditer(text):
        if m.group(1):
            seen.setdefault(m.group(1))
    return tuple(seen)


def substitute(text: str, bindings: Mapping[str, str]) -> str:
    """Replace each ``{name}`` by its binding. Unbound names raise ``KeyError(name)``."""
    if "{" not in text and "}" not in text:
        return text

    def repl(m: re.Match[str]) -> str:
        tok = m.group(0)
        if tok == "{{":
            return "{"
        if tok == "}}":
            return "}"
        return bindings[m.group(1)]

    return PLACEHOLDER.sub(repl, text)


def substitute_partial(text: str, bindings: Mapping[str, str]) -> str:
    """Like :func:`substitute` but leaves unbound placeholders as they are (for ``rbt show``)."""
    if "{" not in text:
        return text

    def repl(m: re.Match[str]) -> str:
        tok = m.group(0)
        if tok in ("{{", "}}"):
            return tok
        return bindings.get(m.group(1), tok)

    return PLACEHOLDER.sub(repl, text)


@functools.cache
def compile_pattern(pattern: str) -> re.Pattern[str]:
    """A regex that matches the labels ``pattern`` gives: each placeholder a named group (``"pick {a}"``
    matches ``"pick b_box"`` with ``a="b_box"``)."""
    out, pos = [], 0
    for m in PLACEHOLDER.finditer(pattern):
        out.append(re.escape(pattern[pos : m.start()]))
        out.append(f"(?P<{m.group(1)}>.+?)" if m.group(1) else re.escape(m.group(0)[0]))
        pos = m.end()
    out.append(re.escape(pattern[pos:]))
    return re.compile("".join(out) + r"\Z")
