"""One error family for the whole tool. Every problem carries where it is: file, node and JSON path.

The CLI catches :class:`RbtError` at its edge, prints each :class:`Problem` on one line to stderr and
exits 1. Nothing else should reach a user as a traceback.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

from rbt_cli.text import escape, escape_quoted, shorten

#: the longest file, node or path, and the longest message, that one rendered problem shows
MAX_NAME = 200
MAX_MESSAGE = 400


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
    The run's fault handling adds the tick (``rbt_cli.host.faults``)."""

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


# -- what stops a command -------------------------------------------------------------------------------


class Interrupted(KeyboardInterrupt):
    """Ctrl-C, SIGTERM or SIGHUP, as the signal ``signum`` it was (None: Ctrl-C): what ends a command
    outside a run's tick loop (the CLI's handler) or a sweep whose run was stopped (the run's own
    handler took it); the command exits 128 + the signal."""

    def __init__(self, signum: int | None) -> None:
        super().__init__()
        self.signum = signum


class Abort(BaseException):
    """Abandon what runs now: a second stop signal while plugin code blocks (``rbt_cli.runtime.loop``).
    No guard of plugin code catches it (``rbt_cli.host.PluginHost.not_a_fault``)."""
