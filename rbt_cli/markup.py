"""The one escaper of text put into rich markup (the CLI's consoles, the report's renderers)."""

from __future__ import annotations

from rich.markup import escape as _markup_escape

from rbt_cli.text import escape


def plain(text: str) -> str:
    """User or plugin text as rich prints it verbatim: control characters escaped, never markup
    (``[red]`` and ``pip install 'rbt-cli[plot]'`` keep their brackets)."""
    return _markup_escape(escape(text))
