"""The registry of everything a run can be made of: leaves, priority functions, stimuli and kinds of
world, filled by the built-ins (``rbt_cli.builtin``), then by plugins (``rbt_cli.host.loading``). It
resolves leaf labels to behaviour builders (``A(pick b_box)`` -> a pick skill).

Resolution happens once, when a tree is compiled (an unknown action is an error at load time, never at
tick time). Patterns use the LTM's placeholder syntax: ``"pick {obj}"`` matches ``"pick b_box"`` and
passes ``obj="b_box"`` to the builder. Registered patterns are tried most recent first (so a plugin
overrides a built-in); then the world's own vocabulary: its skill patterns for actions, its sensed
condition labels for conditions. Every entry remembers who registered it (``provider``).

Priority functions, stimuli and world kinds live here too, by name. What a plugin registers is
wrapped by its :class:`~rbt_cli.host.PluginHost` (``rbt_cli.host.guard``), which each registry owns.
"""

from __future__ import annotations

import contextlib
import functools
import re
from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, Literal

from py_trees.behaviour import Behaviour

from rbt_cli.errors import InstantiationError, Problem, UsageError
from rbt_cli.host import PluginHost, guard
from rbt_cli.host.attribution import function_hook
from rbt_cli.ltm.syntax import did_you_mean
from rbt_cli.ltm.template import PLACEHOLDER, compile_pattern, placeholders
from rbt_cli.text import short_value
from rbt_cli.tree.context import LeafContext, PriorityFunction, RunContext
from rbt_cli.tree.spec import Stimulus
from rbt_cli.worlds.base import SkillPattern, Vocabulary, WorldKind

if TYPE_CHECKING:
    from rbt_cli.tree.blackboard import Blackboard

LeafKind = Literal["action", "condition"]
#: what a plugin sensor senses: a condition (bool) or a value (float)
SensedKind = Literal["condition", "value"]
LeafFactory = Callable[[], Behaviour]
#: builder(ctx, label, **params) -> a fresh behaviour. ``ctx`` is a LeafContext for plugins.
Builder = Callable[..., Behaviour]
#: check(ctx, **params) -> an error message, or None when the parameters are fine
Check = Callable[..., "str | None"]
#: stimulus factory: (the subtask's Stimulus) -> (blackboard -> theta); built once, called every tick
StimulusFactory = Callable[[Stimulus], Callable[["Blackboard"], float]]
#: how the world's own leaves are built: a skill pattern's action, a sensed condition
SkillBuilder = Callable[[RunContext, str, SkillPattern, dict[str, str]], Behaviour]
SensedBuilder = Callable[[RunContext, str], Behaviour]

BUILTIN = "built-in"


@dataclass(frozen=True)
class Entry:
    pattern: str
    regex: re.Pattern[str]
    builder: Builder
    check: Check | None = None
    provider: str = BUILTIN


@dataclass(frozen=True)
class Sensor:
    """A condition or value a plugin senses from each tick's observation: ``function(obs, **params)``
    for labels matching ``pattern`` (``"{a} pushed"``); parameters in ``objects`` must name objects."""

    kind: SensedKind
    pattern: str
    regex: re.Pattern[str]
    function: Callable[..., Any]
    objects: tuple[str, ...]
    provider: str = BUILTIN
    description: str = ""


@dataclass(frozen=True)
class Named:
    """A registered priority function or stimulus, with who registered it."""

    value: Any
    provider: str = BUILTIN
    #: a stimulus: the sensed value its theta reads for a subtask, ``reads(spec)`` (a world that
    #: focuses senses it), or None
    reads: Callable[[Stimulus], str] | None = None


class Registry:
    """Actions and conditions by label pattern; priority functions, stimuli and world kinds (``worlds``)
    by name; the plugins loaded into it and their host. What a plugin's ``register(registry)`` gets."""

    def __init__(self, host: PluginHost | None = None) -> None:
        #: the host of the plugins loaded into this registry: their files, warnings, the signals
        self.host = host if host is not None else PluginHost()
        self._entries: dict[LeafKind, list[Entry]] = {"action": [], "condition": []}
        self.priorities: dict[str, Named] = {}
        self.stimuli: dict[str, Named] = {}
        self.worlds: dict[str, WorldKind] = {}
        #: the plugins loaded, by name, in the order they were
        self.plugins: list[str] = []
        #: who registers now: "built-in", or the plugin being loaded (see rbt_cli.host.loading)
        self.provider = BUILTIN
        self.sensors: dict[SensedKind, list[Sensor]] = {"condition": [], "value": []}
        self._skill_builder: SkillBuilder | None = None
        self._sensed_builder: SensedBuilder | None = None

    @contextlib.contextmanager
    def providing(self, name: str) -> Iterator[None]:
        """Everything registered inside the block is credited to ``name``."""
        previous, self.provider = self.provider, name
        try:
            yield
        finally:
            self.provider = previous

    # -- registering ----------------------------------------------------------------------------------
    def add(self, kind: LeafKind, pattern: str, builder: Builder, check: Check | None = None) -> None:
        if self.provider != BUILTIN:
            _plugin_callable(f"the builder of {kind} '{pattern}'", builder)
            if check is not None:
                _plugin_callable(f"the check of {kind} '{pattern}'", check)
        entry = Entry(pattern, _compile(pattern), builder, check, self.provider)
        self._entries[kind].insert(0, entry)

    def action(self, pattern: str, builder: Builder, check: Check | None = None) -> None:
        """Register ``builder(ctx, label, **params)`` for action labels matching ``pattern``."""
        self.add("action", pattern, builder, check)

    def condition(self, pattern: str, builder: Builder, check: Check | None = None) -> None:
        """Register ``builder(ctx, label, **params)`` for condition labels matching ``pattern``."""
        self.add("condition", pattern, builder, check)

    def priority(self, name: str, function: PriorityFunction) -> None:
        """Register a priority function: ``f(theta, theta_min, theta_max) -> [0, 1]``."""
        if self.provider != BUILTIN:
            _plugin_callable(f"the priority function '{name}'", function)
        self.priorities[name] = Named(function, self.provider)

    def stimulus(
        self, kind: str, factory: StimulusFactory, reads: Callable[[Stimulus], str] | None = None
    ) -> None:
        """Register a stimulus: ``factory(spec) -> (lambda blackboard: theta)``, built once per subtask;
        ``reads(spec)``: the sensed value it reads, if it names one the key does not (built-ins)."""
        if self.provider != BUILTIN:
            _plugin_callable(f"the stimulus '{kind}'", factory)
        self.stimuli[kind] = Named(factory, self.provider, reads if self.provider == BUILTIN else None)

    def sensed_condition(
        self,
        pattern: str,
        function: Callable[..., bool],
        objects: tuple[str, ...] | None = None,
        description: str = "",
    ) -> None:
        """A condition sensed every tick: ``function(observation, **params) -> bool`` for labels matching
        ``pattern``. Usable as a subtask's ``pre``/``post``, in an LTM's conditions and in a disturbance's
        ``when``. ``objects``: the placeholders that must name objects (default: all of them)."""
        self._sensor("condition", pattern, function, objects, description)

    def sensed_value(
        self,
        pattern: str,
        function: Callable[..., float],
        objects: tuple[str, ...] | None = None,
        description: str = "",
    ) -> None:
        """A number sensed every tick, ``function(observation, **params) -> float``, for names matching
        ``pattern``; the ``value`` stimulus reads it (``"stimulus": {"kind": "value", "key": ...}``)."""
        self._sensor("value", pattern, function, objects, description)

    def _sensor(
        self,
        kind: SensedKind,
        pattern: str,
        function: Callable[..., Any],
        objects: tuple[str, ...] | None,
        description: str,
    ) -> None:
        if self.provider != BUILTIN:
            _plugin_callable(f"the sensed {kind} '{pattern}'", function)
        regex = _compile(pattern)
        names = placeholders(pattern) if objects is None else objects
        sensor = Sensor(kind, pattern, regex, function, names, self.provider, description)
        self.sensors[kind].insert(0, sensor)

    def find_sensor(
        self, kind: SensedKind, label: str, objects: tuple[str, ...]
    ) -> tuple[Sensor, dict[str, str]] | None:
        """The plugin sensor of ``kind`` that senses ``label``, its object parameters among ``objects``."""
        for sensor in self.sensors[kind]:
            m = sensor.regex.match(label)
            if m is not None and all(m.group(p) in objects for p in sensor.objects):
                return sensor, m.groupdict()
        return None

    def senses(self, kind: SensedKind, label: str, vocabulary: Vocabulary) -> bool:
        """Whether ``label`` is a sensed condition (or value) in a world of ``vocabulary``: the world's
        own, or a plugin sensor's."""
        own = vocabulary.conditions if kind == "condition" else vocabulary.values
        return label in own or self.find_sensor(kind, label, vocabulary.objects) is not None

    def sensed_patterns(self, kind: SensedKind) -> list[str]:
        return [s.pattern for s in self.sensors[kind]]

    def require_value(self, key: str, ctx: RunContext) -> None:
        """Make sure the value ``key`` is sensed every tick (the world's, or a plugin sensor's)."""
        if key in ctx.vocabulary.values:
            ctx.reads_values.add(key)
            return
        found = self.find_sensor("value", key, ctx.vocabulary.objects)
        if found is None:
            known = sorted(ctx.vocabulary.values) + self.sensed_patterns("value")
            hint = did_you_mean(key, known)
            message = f"no sensed value '{key}'{hint or ' (known: ' + ', '.join(known) + ')'}"
            raise InstantiationError(Problem(ctx.source, "", "", message))
        ctx.add_sensor("value", key, found[0], found[1], self.host)

    def world(self, kind: WorldKind) -> None:
        """A kind of world, as ``--mode NAME`` names it (a later one replaces an earlier one)."""
        if self.provider != BUILTIN:  # a plugin's: its code guarded, its results checked
            kind = guard.world_kind(self.host, kind, self.provider)
        self.worlds[kind.name] = replace(kind, provider=self.provider)

    def world_leaves(self, skill: SkillBuilder, sensed: SensedBuilder) -> None:
        """How a world's skill patterns and sensed conditions become leaves (set by the built-ins)."""
        self._skill_builder, self._sensed_builder = skill, sensed

    # -- reading --------------------------------------------------------------------------------------
    def world_kind(self, name: str) -> WorldKind:
        """The world kind ``name``, or a usage error listing the known ones."""
        kind = self.worlds.get(name)
        if kind is None:
            known = ", ".join(sorted(self.worlds))
            hint = did_you_mean(name, self.worlds)
            raise UsageError(f"--mode: unknown world '{name}'{hint} (known: {known})")
        return kind

    def entries(self, kind: LeafKind) -> list[Entry]:
        return list(self._entries[kind])

    def patterns(self, kind: LeafKind) -> list[str]:
        return [e.pattern for e in self._entries[kind]]

    def priority_function(self, name: str, where: str = "") -> PriorityFunction:
        """The priority function ``name``, or a located error listing the known ones."""
        named = self.priorities.get(name)
        if named is None:
            known = ", ".join(sorted(self.priorities))
            message = f"unknown priority function '{name}' (known: {known})"
            raise InstantiationError(Problem(where, "", "priority.function", message))
        function: PriorityFunction = named.value
        return function

    def resolve(self, kind: LeafKind, label: str, ctx: RunContext) -> LeafFactory:
        """A factory of fresh behaviours for ``label``, or InstantiationError naming the label."""
        for entry in self._entries[kind]:
            m = entry.regex.match(label)
            if m is None:
                continue
            params: dict[str, Any] = m.groupdict()
            builder = entry.builder
            if entry.provider == BUILTIN:
                if entry.check is not None:
                    problem = entry.check(ctx, **params)
                    if problem:
                        raise InstantiationError(
                            Problem(ctx.source, label, "", f"{kind} '{label}': {problem}")
                        )
                return lambda: builder(ctx, label, **params)
            view = LeafContext(ctx)  # a plugin's: its check and builder are guarded (rbt_cli.host.guard)
            if entry.check is not None:
                what = f"checking {kind} '{label}'"
                found = guard.call(self.host, entry.provider, entry.check, what, view, **params)
                problem = guard.check_result(entry.provider, function_hook(entry.check), what, found)
                if problem:
                    raise InstantiationError(Problem(ctx.source, label, "", f"{kind} '{label}': {problem}"))
            return guard.builder(
                self.host,
                entry.provider,
                kind,
                label,
                functools.partial(builder, view, label, **params),
                function_hook(builder),
            )
        vocabulary = ctx.vocabulary
        if kind == "action" and self._skill_builder is not None:
            # every skill whose pattern matches: "place c0 in bin" matches "place {a}" too (a = "c0 in
            # bin"), so the first whose parameters name what the world has wins
            first_problem = ""
            for skill in vocabulary.skills:
                m = compile_pattern(skill.pattern).match(label)
                if m is None:
                    continue
                params = m.groupdict()
                problem = _skill_params_problem(skill, params, vocabulary)
                if problem:
                    first_problem = first_problem or problem
                    continue
                make_skill, chosen = self._skill_builder, skill
                return lambda: make_skill(ctx, label, chosen, params)
            if first_problem:
                raise InstantiationError(Problem(ctx.source, label, "", f"{kind} '{label}': {first_problem}"))
        if kind == "condition" and self._sensed_builder is not None:
            make_sensed = self._sensed_builder
            if label in vocabulary.conditions:
                ctx.reads_conditions.add(label)
                return lambda: make_sensed(ctx, label)
            found = self.find_sensor("condition", label, vocabulary.objects)
            if found is not None:
                ctx.add_sensor("condition", label, found[0], found[1], self.host)
                return lambda: make_sensed(ctx, label)
        known = self.patterns(kind)
        if kind == "action":
            known += [s.pattern for s in vocabulary.skills]
        else:
            known += sorted(vocabulary.conditions) + self.sensed_patterns("condition")
        hint = did_you_mean(label, known, cutoff=0.5)
        raise InstantiationError(
            Problem(ctx.source, label, "", f"unknown {kind} '{label}' in mode '{ctx.mode}'{hint}")
        )


@dataclass(frozen=True)
class Pattern:
    """One label pattern a run can resolve, for listing (``rbt plugins``) and export (BT.CPP node types).

    ``kind``: "action" or "condition" (a leaf), or "value" (a sensed number). ``origin``: "leaf" (a
    registered builder), "skill" (a world's skill), "sensed" (sensed by the world or a plugin sensor).
    ``world``: the world kind that serves it, for skills and world-sensed conditions.
    """

    kind: str
    pattern: str
    params: tuple[str, ...]
    provider: str
    origin: str
    world: str = ""
    description: str = ""


def patterns(registry: Registry, world: str | None = None) -> list[Pattern]:
    """Every pattern of ``registry`` (leaves, plugin sensors) and of its world kinds (``world``: one)."""
    leaves = registry
    out: list[Pattern] = []
    for kind in ("action", "condition"):
        for e in reversed(leaves.entries(kind)):  # registration order: built-ins first
            out.append(Pattern(kind, e.pattern, placeholders(e.pattern), e.provider, "leaf"))
    for sensed in ("condition", "value"):
        for sensor in reversed(leaves.sensors[sensed]):
            p = sensor.pattern
            out.append(Pattern(sensed, p, placeholders(p), sensor.provider, "sensed", "", sensor.description))
    for kind_ in registry.worlds.values():
        if world is not None and kind_.name != world:
            continue
        for skill in kind_.skills:
            p = skill.pattern
            out.append(
                Pattern("action", p, placeholders(p), kind_.provider, "skill", kind_.name, skill.description)
            )
        for p in kind_.conditions:
            out.append(Pattern("condition", p, placeholders(p), kind_.provider, "sensed", kind_.name))
        for p in kind_.values:
            out.append(Pattern("value", p, placeholders(p), kind_.provider, "sensed", kind_.name))
    return out


def _compile(pattern: str) -> re.Pattern[str]:
    """The regex of a label pattern; a pattern that is not text, or names a placeholder twice, is
    refused in words (not in the regex engine's)."""
    if not isinstance(pattern, str):
        raise TypeError(f"a label pattern is text, got {short_value(pattern)}")
    seen: set[str] = set()
    for m in PLACEHOLDER.finditer(pattern):
        name = m.group(1)
        if name and name in seen:
            raise ValueError(f"placeholder {{{name}}} appears twice in pattern '{pattern}'")
        if name:
            seen.add(name)
    try:
        return compile_pattern(pattern)
    except re.error as e:  # a placeholder name that is no identifier: {a-b}
        raise ValueError(f"pattern '{pattern}' cannot be matched: {e}") from None


def _plugin_callable(what: str, function: object) -> None:
    """A plugin registers a plain function for ``what``: not a value, not a coroutine function (whose
    call would only make a coroutine, never run)."""
    import inspect

    if not callable(function):
        raise TypeError(f"{what} must be a function, got {short_value(function)}")
    if inspect.iscoroutinefunction(function) or inspect.isasyncgenfunction(function):
        raise TypeError(f"{what} must be a plain function, not async")


def _skill_params_problem(skill: SkillPattern, params: dict[str, str], vocabulary: Vocabulary) -> str:
    """Why the parameters of a world skill's label name nothing the world has, or ''."""
    for p in skill.objects:
        if params.get(p) not in vocabulary.objects:
            return f"no object '{params.get(p)}' in the world (objects: {', '.join(vocabulary.objects)})"
    if vocabulary.skill_problem is not None:
        return vocabulary.skill_problem(skill, params)
    return ""
