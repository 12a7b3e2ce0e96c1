"""Whose code raised an exception: the plugin whose file holds the innermost frame of its traceback,
and the function there (``update()``, ``a lambda (line 12)``), and what it raised on one line."""

from __future__ import annotations

import os
from collections.abc import Mapping
from types import CodeType, TracebackType

from rbt_cli.errors import PluginFault, RbtError
from rbt_cli.text import escape, short_value, shorten

#: the longest exception text a fault line quotes (shortened in the middle: its end survives)
MAX_TEXT = 300


def fault_text(e: BaseException) -> str:
    """What plugin code raised, on one line: ``ValueError: ...``; SystemExit and KeyboardInterrupt
    said for what they are (plugin code must not end the process)."""
    if isinstance(e, SystemExit):
        text = f"SystemExit({short_value(e.code)}): plugin code must not end the process"
    elif isinstance(e, KeyboardInterrupt):
        text = "KeyboardInterrupt raised by plugin code"
    elif isinstance(e, PluginFault):
        text = e.text
    elif isinstance(e, RbtError):
        text = "; ".join(p.render() for p in e.problems)
    else:
        try:
            said = str(e)
        except BaseException:  # its __str__ raised (SystemExit, KeyboardInterrupt...): not ours to raise
            said = "(its message cannot be shown)"
        text = f"{type(e).__name__}: {said}" if said else type(e).__name__
    return shorten(escape(text.replace("\n", " ")), MAX_TEXT)


def hook_name(code: CodeType | None, line: int = 0) -> str:
    """A plugin function as a fault names it: ``update()``, ``a lambda (line 12)``, ``its module code``."""
    if code is None:
        return ""
    name = code.co_name
    if name == "<module>":
        return "its module code"
    if name == "<lambda>":
        return f"a lambda (line {line or code.co_firstlineno})"
    if name.startswith("<"):
        return f"{name} (line {line or code.co_firstlineno})"
    return f"{getattr(code, 'co_qualname', name).split('.')[-1]}()"


def function_hook(function: object) -> str:
    """:func:`hook_name` of a plugin's callable (a function, a lambda, a bound method)."""
    code = getattr(getattr(function, "__func__", function), "__code__", None)
    if code is not None:
        return hook_name(code)
    name = getattr(function, "__name__", "") or type(function).__name__
    return f"{name}()"


def owner(filename: str, files: Mapping[str, str]) -> str:
    """The plugin whose code ``filename`` is (``files``: plugin -> its file or package folder), or ''."""
    if not files:
        return ""
    try:
        path = os.path.realpath(filename)
    except (OSError, ValueError):
        return ""
    for name, where in files.items():
        if path == where or path.startswith(where.rstrip(os.sep) + os.sep):
            return name
    return ""


def frames(tb: TracebackType | None) -> list[TracebackType]:
    out = []
    while tb is not None:
        out.append(tb)
        tb = tb.tb_next
    return out


def plugin_frame(e: BaseException, files: Mapping[str, str]) -> tuple[str, str]:
    """(plugin, hook) of the innermost frame of ``e``'s traceback that is a plugin's code; ('', '')
    when none is. A StopIteration that a generator turned into RuntimeError is traced through."""
    for error in (e, e.__cause__ if isinstance(e.__cause__, StopIteration) else None):
        if error is None:
            continue
        found: tuple[str, str] | None = None
        for tb in reversed(frames(error.__traceback__)):
            code = tb.tb_frame.f_code
            plugin = owner(code.co_filename, files)
            if not plugin:
                if found:
                    break
                continue
            found = found or (plugin, hook_name(code, tb.tb_lineno))
            # a generator expression or comprehension: name the function it is in, if the plugin's
            if not code.co_name.startswith("<") or code.co_name in ("<lambda>", "<module>"):
                return plugin, hook_name(code, tb.tb_lineno)
        if found:
            return found
    return "", ""
