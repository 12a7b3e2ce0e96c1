"""One error family for the whole tool. Every problem carries where it is: file, node and JSON path.

The CLI catches :class:`RbtError` at its edge, prints each :class:`Problem` on one line to stderr and
exits 1. Nothing else should reach a user as a traceback.
"""

from __future__ import annotations

import math
import re
import signal
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from types import CodeType, TracebackType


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


_MARKUP_TAG = re.compile(r"(\\*)(\[[a-z#/@][^[]*?])")


def markup_escape(text: str) -> str:
    """``text`` as rich markup that prints it verbatim (rich's own ``rich.markup.escape``, here so that
    the layers under the CLI need no rich): ``[red]`` and ``[/]`` stay text."""
    out = _MARKUP_TAG.sub(lambda m: f"{m.group(1)}{m.group(1)}\\{m.group(2)}", text)
    return out + "\\" if out.endswith("\\") and not out.endswith("\\\\") else out


#: the longest file, node or path, and the longest message, that one rendered problem shows
MAX_NAME = 200
MAX_MESSAGE = 400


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


def _natural(text: str) -> tuple[tuple[int, int | str], ...]:
    """Sort key that orders digit runs as numbers: ``children[2]`` before ``children[10]``."""
    return tuple((0, int(t)) if t.isascii() and t.isdigit() else (1, t) for t in _DIGITS.split(text) if t)


_DIGITS = re.compile(r"([0-9]+)")


@dataclass(frozen=True)
class Problem:
    """One located problem. ``node`` is a node name, or ``#index`` when the node has no usable name.

    ``path`` is a JSON-pointer-like path inside the node (``children[1]``, ``params[2]``), or ``""``.
    """

    file: str
    node: str = ""
    path: str = ""
    message: str = ""
    severity: str = field(default="error", compare=False)

    def sort_key(self) -> tuple[tuple[tuple[int, int | str], ...], ...]:
        return (_natural(self.file), _natural(self.node), _natural(self.path), _natural(self.message))

    def __lt__(self, other: Problem) -> bool:
        return self.sort_key() < other.sort_key()

    def render(self) -> str:
        """One line: control characters escaped, and no part so long that it buries the rest (a
        5 MB value echoed back is shortened, saying how much was left out)."""
        parts = [shorten(escape(self.file), MAX_NAME)] if self.file else []
        if self.node:
            parts.append(f"node {shorten(escape_quoted(self.node), MAX_NAME)}")
        if self.path:
            parts.append(shorten(escape(self.path), MAX_NAME))
        head = ": ".join(parts)
        message = shorten(escape(self.message), MAX_MESSAGE)
        return f"{head}: {message}" if head else message

    def as_dict(self) -> dict[str, str]:
        return {"file": self.file, "node": self.node, "path": self.path, "message": self.message}


def escape_quoted(name: str) -> str:
    """``'name'`` for names, but ``#3`` (an element index) stays bare."""
    if name.startswith("#") and name[1:].isdigit():
        return name
    return f"'{escape(name)}'"


class RbtError(Exception):
    """Base of every error the tool raises on purpose. Holds one or more located problems."""

    exit_code = 1

    def __init__(self, problems: Problem | str | Sequence[Problem], *, hint: str | None = None) -> None:
        if isinstance(problems, str):
            problems = [Problem(file="", message=problems)]
        elif isinstance(problems, Problem):
            problems = [problems]
        self.problems: tuple[Problem, ...] = tuple(sorted(problems))
        self.hint = hint
        super().__init__("\n".join(p.render() for p in self.problems))


class LtmError(RbtError):
    """The LTM (a folder or a database) is unreadable or invalid."""


class ScenarioError(RbtError):
    """A scenario file is unreadable or invalid, or names things that do not exist."""


class InstantiationError(RbtError):
    """A task cannot be turned into a tree: unbound placeholder, unknown leaf, node limit exceeded."""


class RunError(RbtError):
    """A run could not start or was aborted by a fault outside the tree (e.g. the simulator)."""


class PluginFault(RunError):
    """A plugin's code failed, or gave what it must not (a sensed condition that is not a bool, a
    leaf's update() that is not a Status): which plugin, which hook, doing what, and what went wrong.
    The run's fault handling adds the tick (``rbt_cli.runtime.faults``)."""

    def __init__(self, plugin: str, hook: str, text: str, *, what: str = "", path: str = "") -> None:
        self.plugin, self.hook, self.text, self.what, self.path = plugin, hook, text, what, path
        super().__init__(Problem("", "", path, plugin_failed(plugin, hook, what, None, text)))

    def at(self, tick: int, leaf: str = "") -> str:
        """The message, at tick ``tick`` (in leaf ``leaf`` when the fault names no other context)."""
        what = self.what or (f"of leaf '{leaf}'" if leaf else "")
        return plugin_failed(self.plugin, self.hook, what, tick, self.text)


class PriorityFault(RunError):
    """A priority function (or the stimulus feeding it) gave something that is not a number in [0, 1]."""


def plugin_failed(
    plugin: str, hook: str = "", what: str = "", tick: int | None = None, text: str = ""
) -> str:
    """The one wording of a plugin's fault: ``plugin 'P' failed in update() of leaf 'pick b_box' at tick
    4: ValueError: ...`` (``hook``: the plugin function, ``what``: what it was doing)."""
    out = f"plugin '{plugin}' failed" if plugin else "failed"
    if hook:
        out += f" in {hook}"
    if what:
        out += f" in {what[3:]}" if not hook and what.startswith("of ") else f" {what}"
    if tick is not None:
        out += f" at tick {tick}"
    return f"{out}: {text}"


class UsageError(RbtError):
    """Bad command-line usage that typer cannot see (e.g. a malformed --bind). Exit code 2."""

    exit_code = 2


def collect(problems: Iterable[Problem], error: type[RbtError] = LtmError) -> None:
    """Raise ``error`` with every problem at once, if there are any (errors only, not warnings)."""
    errors = [p for p in problems if p.severity == "error"]
    if errors:
        raise error(errors)


# -- plugin code: what it raised, where, and what is never its fault -------------------------------------

#: the longest exception text a fault line quotes (shortened in the middle: its end survives)
MAX_TEXT = 300


class Interrupted(KeyboardInterrupt):
    """Ctrl-C, SIGTERM or SIGHUP, as the signal ``signum`` it was (None: Ctrl-C): what ends a command
    outside a run's tick loop (the CLI's handler) or a sweep whose run was stopped (the run's own
    handler took it); the command exits 128 + the signal."""

    def __init__(self, signum: int | None) -> None:
        super().__init__()
        self.signum = signum


class Abort(BaseException):
    """Abandon what runs now: a second stop signal while plugin code blocks (``rbt_cli.runtime.loop``).
    No guard of plugin code catches it (:func:`not_a_fault`)."""


_signals: list[int] = []

#: every plugin's file (or package folder) loaded in this process, by plugin name: for the CLI's edge,
#: which has no registry at hand (``rbt_cli.registry`` fills it)
PLUGIN_FILES: dict[str, str] = {}


def note_signal(signum: int) -> None:
    """A real signal arrived (the CLI's and the run loop's handlers say so): a KeyboardInterrupt after
    it is the user's Ctrl-C, not plugin code's."""
    _signals.append(signum)


def last_signal() -> int | None:
    """The last stop signal that came (None: none since :func:`forget_signals`)."""
    return _signals[-1] if _signals else None


def forget_signals() -> None:
    _signals.clear()


def not_a_fault(e: BaseException) -> bool:
    """``e`` must go on up, whoever's code it passed through: an :class:`Abort`, or a KeyboardInterrupt
    of a real Ctrl-C (a SIGINT arrived, or nothing records SIGINT, as in a library use of rbt). A
    KeyboardInterrupt that no signal explains was raised by plugin code."""
    if isinstance(e, Abort):
        return True
    if isinstance(e, KeyboardInterrupt):
        return bool(_signals) or signal.getsignal(signal.SIGINT) is signal.default_int_handler
    return False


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
    import os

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


def is_real(value: object) -> bool:
    """A finite real number, not a bool (a condition where a number belongs): int, float, numpy's.
    Judged by what ``float(value)`` gives (a float subclass may convert to NaN); callers keep that
    plain float, never the object itself (numpy scalars do not go into JSON)."""
    if type(value) is float:
        return math.isfinite(value)
    if isinstance(value, bool) or _is_numpy_bool(value):
        return False
    import numbers

    if not isinstance(value, numbers.Real):
        return False
    try:
        return math.isfinite(float(value))
    except BaseException:  # a plugin's __float__ may raise anything
        return False


def is_bool(value: object) -> bool:
    """A bool, or numpy's: what a sensed condition must be (``"false"``, NaN or 1.0 is not; nor a class
    that merely calls itself ``bool_``)."""
    return value is True or value is False or _is_numpy_bool(value)


def _is_numpy_bool(value: object) -> bool:
    kind = type(value)
    return kind.__module__ == "numpy" and kind.__name__ in ("bool", "bool_")
