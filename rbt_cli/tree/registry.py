"""Registries that resolve leaf labels to behaviours: ``A(pick b_box)`` -> a pick skill behaviour.

Resolution happens once, when a tree is compiled (an unknown action is an error at load time, never at
tick time). Patterns use the LTM's placeholder syntax: ``"pick {obj}"`` matches ``"pick b_box"`` and
passes ``obj="b_box"`` to the builder.

Plugins add their own entries: a module with ``def register(registry: LeafRegistry) -> None``, named on
the command line with ``--plugin module`` or declared under the ``rbt.plugins`` entry-point group.
"""

from __future__ import annotations

import difflib
import functools
import importlib
import re
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from importlib import metadata
from typing import TYPE_CHECKING, Any

from py_trees.behaviour import Behaviour

from rbt_cli.errors import InstantiationError, Problem, RunError
from rbt_cli.ltm.template import PLACEHOLDER

if TYPE_CHECKING:
    from rbt_cli.tree.instantiate import LeafFactory, LeafKind
    from rbt_cli.tree.rbt import RunContext

#: builder(ctx, label, **params) -> a fresh behaviour
Builder = Callable[..., Behaviour]


@dataclass(frozen=True)
class Entry:
    pattern: str
    regex: re.Pattern[str]
    builder: Builder
    check: Callable[..., str | None] | None = None  # (ctx, **params) -> error message or None


def _compile(pattern: str) -> re.Pattern[str]:
    out, pos = [], 0
    for m in PLACEHOLDER.finditer(pattern):
        out.append(re.escape(pattern[pos : m.start()]))
        out.append(f"(?P<{m.group(1)}>.+?)" if m.group(1) else re.escape(m.group(0)[0]))
        pos = m.end()
    out.append(re.escape(pattern[pos:]))
    return re.compile("".join(out) + r"\Z")


class LeafRegistry:
    """Actions and conditions by label pattern, the most recently added first (so a plugin can
    override a built-in). Condition labels that no entry matches may still be blackboard keys that a
    sensor provides (``ctx.condition_keys``)."""

    def __init__(self) -> None:
        self._entries: dict[str, list[Entry]] = {"action": [], "condition": []}
        #: priority function name -> f(theta, theta_min, theta_max) in [0, 1] (scenario "priority")
        self.priorities: dict[str, Callable[[float, float, float], float]] = {}
        #: stimulus kind -> (Stimulus spec) -> (blackboard) -> theta (scenario "stimulus.kind")
        self.stimuli: dict[str, Callable[..., Callable[..., float]]] = {}

    def priority(self, name: str, function: Callable[[float, float, float], float]) -> None:
        """Register a priority function: ``f(theta, theta_min, theta_max) -> [0, 1]``."""
        self.priorities[name] = function

    def stimulus(self, kind: str, factory: Callable[..., Callable[..., float]]) -> None:
        """Register a stimulus: ``factory(spec) -> (lambda blackboard: theta)``, built once per subtask."""
        self.stimuli[kind] = factory

    def add(
        self,
        kind: LeafKind,
        pattern: str,
        builder: Builder,
        check: Callable[..., str | None] | None = None,
    ) -> None:
        self._entries[kind].insert(0, Entry(pattern, _compile(pattern), builder, check))

    def action(self, pattern: str, builder: Builder, check: Callable[..., str | None] | None = None) -> None:
        self.add("action", pattern, builder, check)

    def condition(
        self, pattern: str, builder: Builder, check: Callable[..., str | None] | None = None
    ) -> None:
        self.add("condition", pattern, builder, check)

    def patterns(self, kind: LeafKind) -> list[str]:
        return [e.pattern for e in self._entries[kind]]

    def resolve(self, kind: LeafKind, label: str, ctx: RunContext) -> LeafFactory:
        for entry in self._entries[kind]:
            m = entry.regex.match(label)
            if m is None:
                continue
            params: dict[str, Any] = m.groupdict()
            if entry.check is not None:
                problem = entry.check(ctx, **params)
                if problem:
                    raise InstantiationError(Problem(ctx.source, label, "", f"{kind} '{label}': {problem}"))
            builder = entry.builder
            return lambda: builder(ctx, label, **params)
        if kind == "condition" and label in ctx.condition_keys:
            from rbt_cli.tree.rbt import BlackboardCondition

            return lambda: BlackboardCondition(label, ctx.bb)
        known = self.patterns(kind) + (sorted(ctx.condition_keys) if kind == "condition" else [])
        close = difflib.get_close_matches(label, known, n=1, cutoff=0.5)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise InstantiationError(
            Problem(ctx.source, label, "", f"unknown {kind} '{label}' in mode '{ctx.mode}'{hint}")
        )


@functools.cache
def _entry_points() -> tuple[metadata.EntryPoint, ...]:
    """The installed ``rbt.plugins`` entry points (scanning them costs milliseconds: once per process)."""
    return tuple(metadata.entry_points(group="rbt.plugins"))


def load_plugins(
    registry: LeafRegistry, modules: Iterable[str] = (), *, entry_points: bool = True
) -> list[str]:
    """Let plugins add to ``registry``: every ``rbt.plugins`` entry point, then each ``--plugin`` module.
    Returns the names loaded. A plugin that fails to import is a RunError naming it."""
    loaded: list[str] = []
    targets: list[tuple[str, Callable[[], Any]]] = []
    if entry_points:
        targets.extend((ep.name, ep.load) for ep in _entry_points())
    for name in modules:
        targets.append((name, functools.partial(importlib.import_module, name)))
    for name, load in targets:
        try:
            obj = load()
        except Exception as e:  # a third-party import can fail in any way; report it, don't crash
            raise RunError(f"plugin '{name}' could not be loaded: {type(e).__name__}: {e}") from None
        register = getattr(obj, "register", obj)
        if not callable(register):
            raise RunError(f"plugin '{name}' has no register(registry) function")
        register(registry)
        loaded.append(name)
    return loaded
