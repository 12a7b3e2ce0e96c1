"""Text from users, files and plugins, made fit for one line a person reads: control characters (and
lone surrogates) escaped, a huge value shortened in its middle, saying how much was left out. The
error family (:mod:`rbt_cli.errors`) renders every problem with these; rich markup's own escape is
:func:`rbt_cli.markup.plain`."""

from __future__ import annotations


def escape(text: str) -> str:
    """Render a user-supplied name or path with control characters (and lone surrogates) escaped."""
    out = []
    for ch in text:
        code = ord(ch)
        if code < 0x20 or code == 0x7F or 0x80 <= code < 0xA0 or 0xD800 <= code <= 0xDFFF:
            out.append(f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}")
        else:
            out.append(ch)
    return "".join(out)


def shorten(text: str, limit: int) -> str:
    """``text``, or its start and its end with how many characters were left out between them when it
    is longer than ``limit``: the end of a message (``... is not defined``) survives a huge value in it.
    The one home of shortening: every rendered problem and fault line goes through it."""
    if len(text) <= limit:
        return text
    keep = max(limit - 30, 2)
    head, tail = keep * 2 // 5, keep - keep * 2 // 5
    return f"{text[:head]}… ({len(text) - head - tail} more characters) …{text[len(text) - tail :]}"


def short_value(value: object, limit: int = 60) -> str:
    """``repr(value)``, shortened in the middle (a 400-digit number, a 5 MB string) to quote it in a
    message whose explanation must survive."""
    try:
        text = repr(value)
    except BaseException:  # plugin code's repr() may raise anything, SystemExit too: never ours to raise
        text = f"<{type(value).__name__} object>"
    return shorten(escape(text), limit)


def escape_quoted(name: str) -> str:
    """``'name'`` for names, but ``#3`` (an element index) stays bare."""
    if name.startswith("#") and name[1:].isdigit():
        return name
    return f"'{escape(name)}'"
